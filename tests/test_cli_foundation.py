"""CLI rules and `hem fit-ogden` end to end: output equals the core, exit codes, files left alone."""

import json

import numpy as np
import pytest
import yaml

from conftest import DATA, digest
from hem_cli.core.ogden import LoadCase, fit_ogden
from hem_cli.params import load_params, parse_params_text

TRELOAR = ["--uniaxial", DATA / "treloar1944_uniaxial.csv", "--biaxial", DATA / "treloar1944_equibiaxial.csv",
           "--shear", DATA / "treloar1944_pureshear.csv"]


def _case(name, mode):
    raw = np.loadtxt(DATA / name, delimiter=",", skiprows=1)
    return LoadCase(mode, raw[:, 0], raw[:, 1] * 1e6)


@pytest.fixture(scope="module")
def core_fit():
    return fit_ogden([_case("treloar1944_uniaxial.csv", "uniaxial"), _case("treloar1944_equibiaxial.csv", "biaxial"),
                      _case("treloar1944_pureshear.csv", "shear")])


def test_yaml_output_equals_core(run, core_fit):
    result = run(["fit-ogden", *TRELOAR])
    assert result.exit_code == 0, result.stderr
    pset = parse_params_text(result.stdout)
    assert pset.value("rubber.ogden.mu") == core_fit.mu
    assert pset.value("rubber.ogden.alpha") == core_fit.alpha
    assert pset.value("rubber.ogden.mu0") == core_fit.mu0
    record = pset.provenance[pset.entries["rubber.ogden.mu"].provenance]
    assert record["quality"]["cost"] == core_fit.cost <= 0.150
    assert [i["sha256"] for i in record["inputs"]] == [digest(p) for p in TRELOAR[1::2]]


def test_json_output_and_determinism(run, core_fit, tmp_path):
    first = run(["fit-ogden", *TRELOAR, "--format", "json"])
    second = run(["fit-ogden", *TRELOAR, "--format", "json"])
    assert first.exit_code == 0 and first.stdout == second.stdout
    doc = json.loads(first.stdout)
    assert doc["rubber"]["ogden"]["mu"]["value"] == list(core_fit.mu)
    out = tmp_path / "m.yaml"
    assert run(["fit-ogden", *TRELOAR, "-o", out]).exit_code == 0
    assert load_params(out).value("rubber.ogden.alpha") == core_fit.alpha


def test_pipe_into_params_show(run):
    fitted = run(["fit-ogden", *TRELOAR])
    shown = run(["params", "show", "-"], input=fitted.stdout)
    assert shown.exit_code == 0
    assert "rubber.ogden.mu0" in shown.stdout and "0.4127" in shown.stdout


def test_merge_into_existing_set_keeps_other_values(run, existing_out):
    result = run(["fit-ogden", *TRELOAR, "--params", existing_out, "-o", existing_out])
    assert result.exit_code == 0
    merged = load_params(existing_out)
    assert merged.value("chamber.C1") == 1.6e-10 and merged.text["mount.name"] == "keep-me"
    assert merged.has("rubber.ogden.mu")


def test_uniaxial_only_warns(run):
    result = run(["fit-ogden", "--uniaxial", DATA / "treloar1944_uniaxial.csv"])
    assert result.exit_code == 0
    assert "unconstrained" in result.stderr


def test_min_r2_gate_exits_4_and_still_writes(run, tmp_path):
    out = tmp_path / "m.yaml"
    result = run(["fit-ogden", *TRELOAR, "--min-r2", "0.9999", "-o", out])
    assert result.exit_code == 4
    assert "--min-r2" in result.stderr
    record = next(iter(load_params(out).provenance.values()))
    assert any("min-r2" in w for w in record["warnings"])


def test_abaqus_export(run, core_fit):
    result = run(["fit-ogden", *TRELOAR, "--export", "abaqus"])
    assert "*HYPERELASTIC, OGDEN, N=3" in result.stderr
    mu_i = core_fit.mu[0] * core_fit.alpha[0] / 2
    assert f"{mu_i:.6g}" in result.stderr


def test_plot_is_written(run, tmp_path):
    png = tmp_path / "fit.png"
    assert run(["fit-ogden", *TRELOAR, "--plot", png]).exit_code == 0
    assert png.read_bytes()[:4] == b"\x89PNG"


def _write(tmp_path, text, name="u.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


BAD_CSV = [
    ("missing", None, "file not found"),
    ("empty", "", "empty"),
    ("header only", "stretch,stress [MPa]\n", "no data rows"),
    ("missing unit", "stretch,stress\n1.1,0.1\n1.2,0.2\n", "no unit"),
    ("wrong columns", "a,b\n1,2\n", "no stretch or strain column"),
    ("text in numbers", "stretch,stress [MPa]\n1.1,0.1\n1.2,x\n", "is not a number"),
    ("nan", "stretch,stress [MPa]\n1.1,0.1\n1.2,nan\n", "NaN"),
    ("stretch <= 0", "stretch,stress [MPa]\n1.1,0.1\n-0.2,0.2\n1.3,0.3\n1.4,0.4\n1.5,0.5\n1.6,0.6\n1.7,0.7\n", "stretch"),
    ("too few points", "stretch,stress [MPa]\n1.1,0.1\n1.2,0.2\n", "points"),
    ("compression positive", "stretch,stress [MPa]\n0.5,0.3\n0.7,0.2\n1.2,0.2\n1.4,0.3\n1.6,0.4\n1.8,0.5\n2.0,0.6\n", "compression"),
]


@pytest.mark.parametrize("label,text,match", BAD_CSV, ids=[b[0] for b in BAD_CSV])
def test_bad_csv_exits_3_and_leaves_out_unchanged(run, tmp_path, existing_out, label, text, match):
    path = tmp_path / "u.csv" if text is None else _write(tmp_path, text)
    before = digest(existing_out)
    result = run(["fit-ogden", "--uniaxial", path, "--params", existing_out, "-o", existing_out])
    assert result.exit_code == 3, result.stderr
    assert result.stderr.startswith("hem: error: ")
    assert match in result.stderr
    assert str(path) in result.stderr
    assert "Traceback" not in result.stderr
    assert digest(existing_out) == before


@pytest.mark.parametrize(
    "args,match",
    [
        (["--terms", "0"], "--terms"),
        (["--terms", "7"], "--terms"),
        (["--stability-range", "8:0.2"], "empty"),
    ],
)
def test_bad_options_exit_3(run, existing_out, args, match):
    before = digest(existing_out)
    result = run(["fit-ogden", *TRELOAR, *args, "-o", existing_out])
    assert result.exit_code == 3 and match in result.stderr
    assert digest(existing_out) == before


@pytest.mark.parametrize(
    "text,match",
    [("chamber:\n  C3: 1 m^5/N\n", "did you mean 'chamber.C2'"), ("chamber: [1,\n", "YAML syntax error")],
)
def test_bad_parameter_file_exits_3_unchanged(run, tmp_path, text, match):
    bad = _write(tmp_path, text, "bad.yaml")
    before = digest(bad)
    result = run(["fit-ogden", *TRELOAR, "--params", bad, "-o", bad])
    assert result.exit_code == 3 and match in result.stderr and str(bad) in result.stderr
    assert digest(bad) == before


def test_no_load_case_is_an_error(run):
    result = run(["fit-ogden"])
    assert result.exit_code == 3 and "at least one load case" in result.stderr


def test_usage_error_exits_2(run):
    assert run(["fit-ogden", "--no-such-option"]).exit_code == 2


def test_debug_shows_traceback(run, tmp_path):
    result = run(["params", "show", tmp_path / "nope.yaml", "--debug"])
    assert result.exit_code == 3 and "Traceback" in result.stderr


def test_version_and_help(run):
    from hem_cli import __version__

    assert run(["--version"]).stdout.strip() == f"hem {__version__}"
    for cmd in (["--help"], ["fit-ogden", "--help"], ["params", "show", "--help"]):
        result = run(cmd)
        assert result.exit_code == 0 and "Usage" in result.stdout


def test_params_validate_and_diff(run, tmp_path):
    a = _write(tmp_path, "chamber:\n  C1: 1.6e5 mm^5/N\n  C2: 1.6e8 mm^5/N\n", "a.yaml")
    b = _write(tmp_path, "chamber:\n  C1: 1.7e5 mm^5/N\n  C2: 1.6e8 mm^5/N\n", "b.yaml")
    neg = _write(tmp_path, "chamber:\n  C1: -1.6e5 mm^5/N\n", "neg.yaml")
    assert run(["params", "validate", a]).exit_code == 0
    bad = run(["params", "validate", neg])
    assert bad.exit_code == 3 and "chamber.C1" in bad.stderr and "positive" in bad.stderr
    assert run(["params", "diff", a, a]).exit_code == 0
    differ = run(["params", "diff", a, b, "--rtol", "0.01"])
    assert differ.exit_code == 4 and "chamber.C1" in differ.stdout
    assert run(["params", "diff", a, b, "--rtol", "0.1"]).exit_code == 0


def test_validate_flags_negligible_quadratic_resistance(run, tmp_path):
    p = _write(tmp_path, "chamber: {Ap: 8000 mm^2}\ninertia_track: {Ri1: 1.02e8 N*s/m^5, Ri2: 0.314 N*s^2/m^8}\n", "p.yaml")
    result = run(["params", "validate", p])
    assert result.exit_code == 0 and "too small to have any effect" in result.stderr
    assert run(["params", "validate", p, "--strict"]).exit_code == 4
