import pytest

from hem_cli.errors import InputError
from hem_cli.params import (ParameterSet, dump_json, dump_params, entry, load_params, merge, parse_params,
                            parse_params_text, write_atomic)

FULL = """\
schema: hem.params/1
mount: {name: example}
rubber:
  ogden:
    convention: ogden
    mu:    {value: [6.3e5, 1.2e3, -1.0e4], unit: Pa, stderr: [1.0e3, 10.0, 100.0], provenance: fit-ogden-1}
    alpha: {value: [1.3, 5.0, -2.0], unit: "1"}
    mu0:   {value: 4.225e5, unit: Pa}
  Ks: "290.3 N/mm"
  Kr: {value: 406.42, unit: N/mm}
  Br: {value: 500.0, unit: N*s/m}
fluid: {density: {value: 1070, unit: kg/m^3}, viscosity: {value: 5, unit: mPa*s}}
chamber:
  C1: 1.6e5 mm^5/N
  C2: {value: 1.6e8, unit: mm^5/N, note: assumed 1000 C1}
  Ap: {value: 8000, unit: mm^2}
inertia_track: {Ii: "1.9084e6 kg/m^4", Ri1: "1.02e8 N*s/m^5", Ri2: "1e11 N*s^2/m^8"}
decoupler:
  Id: "1.32e4 kg/m^4"
  Rd1: "3.8e6 N*s/m^5"
  Rd2: "5e9 N*s^2/m^8"
  Ad: "10 cm^2"
  gap: "1 mm"
  E: "1e10 N*s/m^5"
  gamma: 10
  contact: resistance
provenance:
  fit-ogden-1: {command: "hem fit-ogden --uniaxial u.csv", inputs: [{path: u.csv, sha256: abc}], method: varpro}
"""


def test_units_are_converted_to_si():
    p = parse_params_text(FULL)
    assert p.value("rubber.Ks") == 290300.0
    assert p.value("chamber.C1") == 1.6e-10
    assert p.value("chamber.Ap") == 8e-3
    assert p.value("decoupler.Ad") == 1e-3
    assert p.value("fluid.viscosity") == 0.005
    assert p.entries["chamber.C2"].note == "assumed 1000 C1"
    assert p.entries["rubber.ogden.mu"].stderr == (1000.0, 10.0, 100.0)


def test_load_dump_load_is_identity(tmp_path):
    p = parse_params_text(FULL)
    text = dump_params(p)
    q = parse_params_text(text)
    assert q == p
    assert dump_params(q) == text
    import json

    assert parse_params(json.loads(dump_json(p))) == p


def test_abaqus_convention_is_converted():
    p = parse_params_text("rubber:\n  ogden:\n    convention: abaqus\n    mu: {value: [409500.0], unit: Pa}\n    alpha: {value: [1.3], unit: '1'}\n")
    assert p.value("rubber.ogden.mu") == pytest.approx((630000.0,))
    assert p.text["rubber.ogden.convention"] == "ogden"


@pytest.mark.parametrize(
    "text,where,match,hint",
    [
        ("chamber:\n  C3: 1 m^5/N\n", "m.yaml:2", "chamber.C3: unknown key", "chamber.C2"),
        ("rubber:\n  C1: 1 m^5/N\n", "m.yaml:2", "rubber.C1: unknown key", "chamber.C1"),
        ("chambr:\n  C1: 1\n", "m.yaml:1", "unknown key", "chamber"),
        ("chamber:\n  C1: {value: 1, unti: m}\n", "m.yaml:2", "unti: unknown key", "unit"),
        ("chamber:\n  C1: 1 N/m\n", "m.yaml:2", "chamber.C1: unit 'N/m' has dimension", None),
        ("chamber:\n  C1: [1\n", "m.yaml:3", "YAML syntax error", None),
        ("inertia_track:\n  Ri2: 1\n", "m.yaml:2", "has no unit", "N*s^2/m^8"),
        ("schema: hem.params/9\n", "m.yaml:1", "not a schema", "hem.params/1"),
        ("decoupler:\n  contact: glue\n", "m.yaml:2", "'glue' is not allowed", "resistance"),
        ("chamber:\n  C1: {value: 1, unit: m^5/N, provenance: nowhere}\n", "m.yaml:2", "no record", None),
        ("- 1\n", "m.yaml", "YAML mapping", None),
    ],
)
def test_errors_name_key_and_line(text, where, match, hint):
    with pytest.raises(InputError, match=match) as err:
        parse_params_text(text, source="m.yaml")
    assert err.value.where == where
    if hint:
        assert hint in err.value.hint


def test_e_unit_follows_contact():
    p = parse_params_text("decoupler:\n  E: 2 kPa\n  contact: spring\n  gamma: 9\n")
    assert p.value("decoupler.E") == 2000.0
    assert parse_params_text("decoupler:\n  E: 2 kPa\n  gamma: 1\n  contact: stop\n").value("decoupler.E") == 2000.0
    with pytest.raises(InputError, match="dimension"):
        parse_params_text("decoupler:\n  E: 2 kPa\n  gamma: 9\n  contact: resistance\n")
    # E and gamma mean different things in each law: without the law named they are refused
    for body in ("  E: 2 kPa\n", "  gamma: 9\n"):
        with pytest.raises(InputError, match="contact") as err:
            parse_params_text("decoupler:\n" + body)
        assert "stop" in err.value.hint


def test_decoupler_without_contact_law_gets_the_stop_with_defaults():
    """No contact, E or gamma: the stop, with E = Ap (1 mm) / C1 / 0.001 and gamma = 1."""
    from hem_cli.core.lp_model import stop_defaults
    from hem_cli.params import lp_params

    text = FULL.replace('  E: "1e10 N*s/m^5"\n  gamma: 10\n  contact: resistance\n', "")
    assert "contact" not in text
    d = lp_params(parse_params_text(text)).decoupler
    assert d.contact == "stop"
    assert d.E == pytest.approx(8e-3 * 1e-3 / 1.6e-10 / 1e-3) and d.gamma == 1.0
    assert (d.E, d.gamma) == stop_defaults(8e-3, 1.6e-10)
    assert "contact: stop" in dump_params(parse_params_text(text))


def test_merge_keeps_everything_else_and_prunes_orphans():
    p = parse_params_text(FULL)
    new = merge(p, {"rubber.ogden.mu": entry((1.0,), "rubber.ogden.mu"), "rubber.ogden.alpha": entry((2.0,), "rubber.ogden.alpha")},
                record={"command": "hem fit-ogden x", "method": "m"}, record_prefix="fit-ogden")
    assert new.value("chamber.C1") == p.value("chamber.C1")
    assert new.entries["rubber.ogden.mu"].provenance == "fit-ogden-1"
    assert new.provenance["fit-ogden-1"]["command"] == "hem fit-ogden x"
    again = merge(new, {"rubber.Ks": entry(1.0, "rubber.Ks")}, record={"command": "hem stiffness"}, record_prefix="stiffness")
    assert set(again.provenance) == {"fit-ogden-1", "stiffness-1"}
    assert again.entries["rubber.Ks"].unit == "N/m"


def test_write_atomic_replaces_whole_file(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("old")
    write_atomic(path, "new")
    assert path.read_text() == "new"
    assert [f.name for f in tmp_path.iterdir()] == ["x.yaml"]


def test_missing_file():
    with pytest.raises(InputError, match="not found"):
        load_params("/nonexistent/mount.yaml")


def test_empty_document_is_empty_set():
    assert parse_params_text("") == ParameterSet()


def test_contact_constants_are_both_or_neither():
    """A contact law takes E and gamma together (the stop: neither, for its defaults); a decoupler
    section holding only its contact law is a decoupler with everything missing, not none."""
    from hem_cli.params import lp_params

    for body, needs in (("  E: 2 kPa\n  contact: stop\n", "decoupler.gamma"),
                        ("  gamma: 1\n  contact: stop\n", "decoupler.E"),
                        ("  E: 1e8 N*s/m^5\n  contact: resistance\n", "decoupler.gamma")):
        with pytest.raises(InputError, match=f"needs {needs}") as err:
            parse_params_text("decoupler:\n" + body)
        assert err.value.where.endswith(":2")  # the file and line of the one given
    p = parse_params_text(FULL.replace('  E: "1e10 N*s/m^5"\n  gamma: 10\n  contact: resistance\n', "")
                          .replace('  Id: "1.32e4 kg/m^4"\n', ""))
    with pytest.raises(InputError, match="missing") as err:
        lp_params(p)
    assert err.value.where == "decoupler.Id"
    only = parse_params_text("decoupler:\n  contact: stop\n")
    assert only.has_decoupler


def test_validate_and_diff_know_the_stop():
    from hem_cli.sanity import physical_findings

    p = parse_params_text(FULL.replace('  E: "1e10 N*s/m^5"\n  gamma: 10\n  contact: resistance\n',
                                       '  E: 0 Pa\n  gamma: 1\n  contact: stop\n'))
    assert any(f.key == "decoupler.E" and f.level == "error" for f in physical_findings(p))
