"""`hem identify inertia-track|decoupler` end to end: the YAML equals the core on the same records,
the truth of the SYNTHETIC example files is recovered, the options (--fix, --method, --strict,
--flow-from, cross-checks, --resample) do what they say, chaining keeps earlier values, and every bad
input exits 3 with a message naming the file or option and leaves --out untouched."""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import DATA, digest
from hem_cli.core.identify import Record, decoupler_mass_estimate, identify, track_geometry_estimate
from hem_cli.params import load_params, parse_params_text
from hem_cli.synthetic import EXAMPLE_MOUNT
from hem_cli.synthetic import identify as syn

HEADER = "time [s],p1 [kPa],p2 [kPa],q [cm^3/s]"
FILES = {"inertia-track": [DATA / f"track_level{i}.csv" for i in (1, 2, 3)],
         "decoupler": [DATA / f"decoupler_level{i}.csv" for i in (1, 2, 3)]}
SECTION = {"inertia-track": "inertia_track", "decoupler": "decoupler"}
TOL = (0.02, 0.05, 0.10)  # I, R1, R2 relative tolerances of the issue


def _raw(path):
    return np.loadtxt(path, delimiter=",", comments="#", skiprows=2)


def _core_records(paths):
    """The same records read independently of hem (numpy), in SI."""
    out = []
    for p in paths:
        a = _raw(p)
        out.append(Record.from_pressures(a[:, 0], a[:, 1] * 1e3, a[:, 2] * 1e3, a[:, 3] * 1e-6, str(p)))
    return out


def _truth_of(path) -> dict[str, float]:
    """The true values stated in the file's first comment line."""
    with open(path) as fh:
        first = fh.readline()
    assert first.startswith("# SYNTHETIC")
    return {k: float(v) for k, v in re.findall(r"(\w+)=([-+0-9.e]+)", first.split("truth")[1].split("(SI)")[0])}


def _set(result):
    assert result.exit_code == 0, result.stderr
    return parse_params_text(result.stdout)


def _record(pset, key):
    return pset.provenance[pset.entries[key].provenance]


def _write_csv(path, header, cols, fmt="%.9g"):
    body = "\n".join(",".join(fmt % v for v in row) for row in np.column_stack(cols))
    path.write_text(f"# test record\n{header}\n{body}\n")
    return path


# ------------------------------------------------------------------ equals the core, truth


@pytest.mark.parametrize("kind", ["inertia-track", "decoupler"])
def test_yaml_equals_core_and_recovers_truth(run, kind):
    paths = FILES[kind]
    pset = _set(run(["identify", kind, *paths]))
    core = identify(_core_records(paths), kind=kind)
    sec = SECTION[kind]
    truth = _truth_of(paths[0])
    assert list(truth) == [e.name for e in core.estimates]
    for e, tol in zip(core.estimates, TOL):
        key = f"{sec}.{e.name}"
        assert pset.value(key) == pytest.approx(e.value, rel=1e-9)
        assert pset.entries[key].stderr == pytest.approx(e.stderr, rel=1e-6)
        assert abs(pset.value(key) / truth[e.name] - 1) < tol, (e.name, pset.value(key), truth[e.name])
        assert truth[e.name] == pytest.approx(EXAMPLE_MOUNT[e.name], rel=1e-5)
    record = _record(pset, f"{sec}.{core.estimates[0].name}")
    q = record["quality"]
    assert q["r2"] == pytest.approx(core.r2, rel=1e-9) and q["n"] == core.n_samples == 60000
    assert q["records"] == 3 and q["condition_number"] == pytest.approx(core.condition_number, rel=1e-6)
    assert np.allclose(q["correlation"], core.correlation, rtol=1e-6, atol=1e-9)
    assert record["command"].startswith(f"hem identify {kind} ")
    assert [i["sha256"] for i in record["inputs"]] == [digest(p) for p in paths]
    assert "integral least squares" in record["method"] and "3 records jointly" in record["method"]
    assert "warnings" not in record


def test_fix_ri2_zero_fits_the_rest(run):
    paths = FILES["inertia-track"]
    pset = _set(run(["identify", "inertia-track", *paths, "--fix", "Ri2=0"]))
    core = identify(_core_records(paths), fixed={"Ri2": 0.0})
    assert pset.value("inertia_track.Ri2") == 0.0 and pset.entries["inertia_track.Ri2"].stderr is None
    for name in ("Ii", "Ri1"):
        assert pset.value(f"inertia_track.{name}") == pytest.approx(core[name].value, rel=1e-9)
    record = _record(pset, "inertia_track.Ri2")
    assert record["quality"]["estimates"]["Ri2"]["fixed"] is True
    assert "fixed with --fix" in record["uncertainty"]["inertia_track.Ri2"]
    # with the quadratic loss dropped, Ri1 absorbs it and grows well above the truth
    assert pset.value("inertia_track.Ri1") > 1.3 * EXAMPLE_MOUNT["Ri1"]
    # fixed at the truth (with a unit), the rest comes back within 1 %
    at_truth = _set(run(["identify", "inertia-track", *paths, "--fix", "Ri2=1e11 N*s^2/m^8"]))
    assert at_truth.value("inertia_track.Ri2") == 1e11
    for name in ("Ii", "Ri1"):
        assert at_truth.value(f"inertia_track.{name}") == pytest.approx(EXAMPLE_MOUNT[name], rel=0.01)


def test_derivative_method_gives_visibly_worse_inertia(run):
    paths = FILES["inertia-track"]
    ii = EXAMPLE_MOUNT["Ii"]
    integral = _set(run(["identify", "inertia-track", *paths])).value("inertia_track.Ii")
    deriv = _set(run(["identify", "inertia-track", *paths, "--method", "derivative"]))
    err_i, err_d = abs(integral / ii - 1), abs(deriv.value("inertia_track.Ii") / ii - 1)
    assert err_d > 0.02 and err_d > 10 * err_i
    core = identify(_core_records(paths), method="derivative")
    assert deriv.value("inertia_track.Ii") == pytest.approx(core["Ii"].value, rel=1e-9)
    assert "derivative least squares" in _record(deriv, "inertia_track.Ii")["method"]


@pytest.fixture(scope="module")
def sine_csv(tmp_path_factory):
    c = syn.simulate_sine("inertia-track", 50e3, 10.0)
    n = syn.add_noise(c, np.random.default_rng(0))
    return _write_csv(tmp_path_factory.mktemp("sine") / "sine.csv", HEADER,
                      [c.t, n["p1"] / 1e3, n["p2"] / 1e3, n["q"] * 1e6])


def test_strict_exits_4_on_single_sine_and_still_writes(run, sine_csv, tmp_path):
    out = tmp_path / "m.yaml"
    result = run(["identify", "inertia-track", sine_csv, "--strict", "-o", out])
    assert result.exit_code == 4, result.stderr
    assert "hem: not trustworthy" in result.stderr and "--strict" in result.stderr
    assert "Ri1 is not identifiable" in result.stderr and "amplitude diversity" in result.stderr
    pset = load_params(out)
    record = _record(pset, "inertia_track.Ri1")
    assert any("Ri2 is not identifiable" in w for w in record["warnings"])
    assert record["quality"]["estimates"]["Ri1"]["identifiable"] is False
    assert record["quality"]["estimates"]["Ii"]["identifiable"] is True
    assert pset.value("inertia_track.Ii") == pytest.approx(EXAMPLE_MOUNT["Ii"], rel=0.02)
    lax = run(["identify", "inertia-track", sine_csv])
    assert lax.exit_code == 0 and "hem: warning: Ri1 is not identifiable" in lax.stderr


@pytest.fixture(scope="module")
def flow_from_csv(tmp_path_factory):
    """Blocked-decoupler record without a flow column: x = (V + C1 P1) / Ap, so that
    Ap dx/dt - C1 dP1/dt = dV/dt = Qi exactly."""
    d = tmp_path_factory.mktemp("flowfrom")
    c = syn.simulate("inertia-track", syn.TRACK_LEVELS[2], seed=2)
    x = (c.v + EXAMPLE_MOUNT["C1"] * c.p1) / EXAMPLE_MOUNT["Ap"]
    rng = np.random.default_rng(3)
    p2 = c.p2 + 0.01 * np.sqrt(np.mean(c.p2**2)) * rng.standard_normal(c.p2.size)
    path = _write_csv(d / "blocked.csv", "time [s],x [mm],p1 [kPa],p2 [kPa]",
                      [c.t, x * 1e3, c.p1 / 1e3, p2 / 1e3], fmt="%.12g")
    params = d / "chamber.yaml"
    params.write_text(f"schema: hem.params/1\nchamber:\n  C1: {{value: {EXAMPLE_MOUNT['C1']!r}, unit: m^5/N}}\n"
                      f"  Ap: {{value: {EXAMPLE_MOUNT['Ap']!r}, unit: m^2}}\n")
    return path, params


def test_flow_from_displacement_recovers_inertia(run, flow_from_csv):
    path, params = flow_from_csv
    pset = _set(run(["identify", "inertia-track", path, "--flow-from", "x,p1", "--params", params, "--fix", "Ri2=1e11"]))
    assert pset.value("inertia_track.Ii") == pytest.approx(EXAMPLE_MOUNT["Ii"], rel=0.02)
    assert pset.value("inertia_track.Ri1") == pytest.approx(EXAMPLE_MOUNT["Ri1"], rel=0.05)
    assert pset.value("chamber.C1") == EXAMPLE_MOUNT["C1"]  # the input set is kept
    assert "--flow-from x,p1" in _record(pset, "inertia_track.Ii")["command"]
    # without the chamber in the set, the flow cannot be reconstructed
    bad = run(["identify", "inertia-track", path, "--flow-from", "x,p1", "--params", "-"],
              input="schema: hem.params/1\nmount: {name: x}\n")
    assert bad.exit_code == 3 and "chamber." in bad.stderr
    other = run(["identify", "inertia-track", path, "--flow-from", "x,p2", "--params", params])
    assert other.exit_code == 3 and "--flow-from" in other.stderr


def test_track_geometry_cross_check_in_provenance(run):
    paths = FILES["inertia-track"]
    pset = _set(run(["identify", "inertia-track", *paths, "--length", "200mm", "--area", "1cm^2",
                     "--density", "1070kg/m^3", "--viscosity", "5mPa*s"]))
    est = track_geometry_estimate(0.2, 1e-4, 1070.0, 0.005)
    check = _record(pset, "inertia_track.Ii")["cross_check"]
    assert check["Ii"]["value"] == pytest.approx(est.Ii, rel=1e-12) == 1070 * 0.2 / 1e-4
    assert check["Ri1"]["value"] == pytest.approx(est.Ri1, rel=1e-12)
    assert "rho L / A" in check["Ii"]["method"] and "Poiseuille" in check["Ri1"]["method"]
    # density and viscosity default to the set's fluid
    fluid = "schema: hem.params/1\nfluid: {density: {value: 1070, unit: kg/m^3}, viscosity: {value: 0.005, unit: Pa*s}}\n"
    from_set = _set(run(["identify", "inertia-track", *paths, "--length", "0.2m", "--area", "1e-4m^2"], input=fluid))
    assert _record(from_set, "inertia_track.Ii")["cross_check"] == check
    half = run(["identify", "inertia-track", *paths, "--length", "0.2m"])
    assert half.exit_code == 3 and "--length and --area" in half.stderr


def test_decoupler_mass_cross_check_in_provenance(run):
    paths = FILES["decoupler"]
    pset = _set(run(["identify", "decoupler", *paths, "--mass", "13g", "--area", "10cm^2"]))
    check = _record(pset, "decoupler.Id")["cross_check"]
    assert check["Id"]["value"] == pytest.approx(decoupler_mass_estimate(0.013, 1e-3).Id, rel=1e-12) == 1.3e4
    assert "plate mass" in check["Id"]["method"]


def test_dp_column_equals_p1_p2_columns(run, tmp_path):
    paths = FILES["inertia-track"]
    dp_paths = []
    for p in paths:
        a = _raw(p)
        dp_paths.append(_write_csv(tmp_path / p.name, "time [s],dp [kPa],q [cm^3/s]",
                                   [a[:, 0], a[:, 1] - a[:, 2], a[:, 3]], fmt="%.17g"))
    a = _set(run(["identify", "inertia-track", *paths]))
    b = _set(run(["identify", "inertia-track", *dp_paths]))
    for name in ("Ii", "Ri1", "Ri2"):
        key = f"inertia_track.{name}"
        assert b.value(key) == pytest.approx(a.value(key), rel=1e-8)
        assert b.entries[key].stderr == pytest.approx(a.entries[key].stderr, rel=1e-6)


def test_chain_keeps_earlier_values(run):
    first = run(["identify", "inertia-track", *FILES["inertia-track"]])
    second = run(["identify", "decoupler", *FILES["decoupler"]], input=first.stdout)
    a, b = _set(first), _set(second)
    for name in ("Ii", "Ri1", "Ri2"):
        key = f"inertia_track.{name}"
        assert b.value(key) == a.value(key) and b.entries[key].provenance == "identify-inertia-track-1"
    assert b.entries["decoupler.Id"].provenance == "identify-decoupler-1"
    assert b.value("decoupler.Id") == pytest.approx(EXAMPLE_MOUNT["Id"], rel=0.02)
    assert set(b.provenance) == {"identify-inertia-track-1", "identify-decoupler-1"}


def test_resample_fixes_non_uniform_time(run, tmp_path, existing_out):
    """Rows dropped here and there (a logger that missed samples): exit 3, then --resample works."""
    a = _raw(FILES["inertia-track"][2])
    keep = np.ones(len(a), bool)
    keep[1000::97] = False
    path = _write_csv(tmp_path / "gappy.csv", HEADER, a[keep].T, fmt="%.9g")
    _fails(run, ["identify", "inertia-track", path], existing_out, "sampling is not uniform", path)
    result = run(["identify", "inertia-track", path, "--resample", "--fix", "Ri2=1e11"])
    pset = _set(result)
    assert f"{path}: resampled onto a uniform grid of 20000 samples" in result.stderr
    assert pset.value("inertia_track.Ii") == pytest.approx(EXAMPLE_MOUNT["Ii"], rel=0.02)


def test_plot_and_help(run, tmp_path):
    png = tmp_path / "id.png"
    assert run(["identify", "decoupler", *FILES["decoupler"], "--plot", png]).exit_code == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    for kind in ("inertia-track", "decoupler"):
        result = run(["identify", kind, "--help"])
        assert result.exit_code == 0 and f"hem identify {kind} " in result.stdout


# ------------------------------------------------------------------ bad input


def _fails(run, args, existing_out, match, names):
    before = digest(existing_out)
    result = run([*args, "--params", existing_out, "-o", existing_out])
    assert result.exit_code == 3, (result.exit_code, result.stderr)
    assert result.stderr.startswith("hem: error: ") and "Traceback" not in result.stderr
    assert match in result.stderr, result.stderr
    assert str(names) in result.stderr, result.stderr
    assert digest(existing_out) == before


def _good_rows(n=20000):
    return _raw(FILES["inertia-track"][2])[:n]


def _text(rows, header=HEADER):
    return f"{header}\n" + "".join(f"{r[0]:.6f},{r[1]:.6g},{r[2]:.6g},{r[3]:.6g}\n" for r in rows)


def _bad_texts():
    rows = _good_rows()
    out = {}
    out["missing"] = (None, "file not found")
    out["empty"] = ("", "empty")
    out["header only"] = (HEADER + "\n", "no data rows")
    out["missing unit"] = (_text(rows, "time,p1 [kPa],p2 [kPa],q [cm^3/s]"), "column 'time' has no unit")
    out["wrong pressure names"] = (_text(rows, "time [s],pa [kPa],pb [kPa],q [cm^3/s]"), "needs a dp column, or p1 and p2")
    out["no flow column"] = (_text(rows, "time [s],p1 [kPa],p2 [kPa],flux [cm^3/s]"), "no q (flow) column")
    text = _text(rows).splitlines(keepends=True)
    text[500] = "0.099800,1.5,abc,2.0\n"
    out["text in numbers"] = ("".join(text), "'abc' in column 'p2 [kPa]' is not a number")
    text = _text(rows).splitlines(keepends=True)
    text[500] = "0.099800,nan,0.1,2.0\n"
    out["nan"] = ("".join(text), "NaN")
    t = rows.copy()
    t[:, 0] = t[:, 0] * (1 + 0.2 * t[:, 0])
    out["non-uniform time"] = (_text(t), "sampling is not uniform")
    t = rows.copy()
    t[[100, 101], 0] = t[[101, 100], 0]
    out["decreasing time"] = (_text(t), "time decreases at sample 101")
    t = rows.copy()
    t[51, 0] = t[50, 0]
    out["duplicated time"] = (_text(t), "time is duplicated at sample 51")
    out["too short"] = (_text(rows[:10000]), "shorter than 3 periods of the lowest band frequency 1 Hz")
    t = rows.copy()
    t[:, 3] = 0.0
    out["zero flow"] = (_text(t), "flow q is zero throughout")
    return out


BAD = _bad_texts()


@pytest.mark.parametrize("label", list(BAD))
def test_bad_record(run, tmp_path, existing_out, label):
    text, match = BAD[label]
    path = tmp_path / "rec.csv"
    if text is not None:
        path.write_text(text)
    _fails(run, ["identify", "inertia-track", path], existing_out, match, path)


def test_bad_record_is_named_among_good_ones(run, tmp_path, existing_out):
    text, _ = BAD["zero flow"]
    path = tmp_path / "level9.csv"
    path.write_text(text)
    _fails(run, ["identify", "inertia-track", *FILES["inertia-track"], path], existing_out, "zero throughout", path)


def test_too_short_passes_with_higher_min_frequency(run, tmp_path):
    path = tmp_path / "short.csv"
    path.write_text(BAD["too short"][0])
    assert run(["identify", "inertia-track", path, "--min-frequency", "5Hz"]).exit_code == 0


@pytest.mark.parametrize("label", ["decreasing time", "duplicated time"])
def test_bad_time_is_named_with_resample_too(run, tmp_path, existing_out, label):
    path = tmp_path / "rec.csv"
    path.write_text(BAD[label][0])
    _fails(run, ["identify", "inertia-track", path, "--resample"], existing_out, "time must increase strictly", path)


@pytest.mark.parametrize(
    "args,match,names",
    [
        (["--fix", "Rd2=0"], "'Rd2' is not a parameter here; one of Ii, Ri1, Ri2", "--fix"),
        (["--fix", "Ri2"], "is not NAME=VALUE", "--fix"),
        (["--fix", "Ri2=3kg"], "unit", "--fix Ri2"),
        (["--fix", "Ii=1", "--fix", "Ri1=1", "--fix", "Ri2=1"], "all three parameters are fixed", "fixed"),
        (["--min-frequency", "abc"], "not a number", "--min-frequency"),
        (["--length", "0.2m", "--area", "1e-4m^2", "--density", "1000kg/m^3"], "missing", "fluid.viscosity"),
        (["--length", "-0.2m", "--area", "1e-4m^2", "--density", "1000kg/m^3", "--viscosity", "0.005Pa*s"],
         "'-0.2m' must be positive", "--length"),
    ],
    ids=["fix-unknown", "fix-no-value", "fix-unit", "fix-all", "min-frequency-text", "no-viscosity", "negative-length"],
)
def test_bad_options(run, existing_out, args, match, names):
    _fails(run, ["identify", "inertia-track", *FILES["inertia-track"], *args], existing_out, match, names)


def test_decoupler_fix_unknown_names_its_parameters(run, existing_out):
    _fails(run, ["identify", "decoupler", *FILES["decoupler"], "--fix", "Ri2=0"], existing_out,
           "one of Id, Rd1, Rd2", "--fix")


@pytest.mark.parametrize(
    "text,match",
    [("inertia_track:\n  Ij: 1 kg/m^4\n", "did you mean 'inertia_track.Ii'"), ("chamber: [1,\n", "YAML syntax error")],
    ids=["unknown-key", "yaml-syntax"],
)
def test_bad_parameter_file(run, tmp_path, text, match):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    before = digest(bad)
    result = run(["identify", "inertia-track", *FILES["inertia-track"], "--params", bad, "-o", bad])
    assert result.exit_code == 3 and match in result.stderr and str(bad) in result.stderr, result.stderr
    assert digest(bad) == before
