"""`hem fe stiffness|chamber` end to end: output equals the FE core followed by the hem stiffness /
hem chamber core on the same options, the written CSVs give the same values through `hem stiffness`
and `hem chamber`, the mesh study's Richardson values, the pipeline steps, and every bad input
exits 3 (Newton failure 4) naming the file or key and leaving --out untouched.

Coarse meshes and few load steps keep this file fast (about 15 s)."""

import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, digest
from hem_cli.params import load_params, parse_params_text

pytest.importorskip("felupe")
from hem_cli.core.chamber import chamber_compliance, lower_compliance, piston_area  # noqa: E402
from hem_cli.core.stiffness import rubber_dynamics, static_stiffness  # noqa: E402
from hem_cli.fe.convergence import richardson  # noqa: E402
from hem_cli.fe.geometry import load_geometry  # noqa: E402
from hem_cli.fe.model import fe_chamber, fe_stiffness  # noqa: E402

GEOMETRY = ROOT / "configs" / "example-spring.yaml"
MU, ALPHA = (6.3e5, 1.2e3, -1.0e4), (1.3, 5.0, -2.0)  # Ogden (1972)
# Richardson-extrapolated values of the example spring (tests/test_fe.py, benchmarks/bench_fe.py)
REF = {"Ks": 232.08e3, "C1": 1.7233e-11, "Ap": 4.8164e-3}
OGDEN = ("rubber:\n  ogden:\n    convention: ogden\n    mu: {value: [6.3e5, 1.2e3, -1.0e4], unit: Pa}\n"
         "    alpha: {value: [1.3, 5.0, -2.0], unit: '1'}\n")
FAST = ["--mesh", "coarse", "--steps", "2"]


@pytest.fixture(scope="module")
def params(tmp_path_factory):
    path = tmp_path_factory.mktemp("fe") / "ogden.yaml"
    path.write_text("schema: hem.params/1\nmount: {name: fe-test}\n" + OGDEN)
    return path


@pytest.fixture(scope="module")
def geom():
    return load_geometry(GEOMETRY)


def _set(result):
    assert result.exit_code == 0, result.stderr
    return parse_params_text(result.stdout)


def _record(pset, key):
    return pset.provenance[pset.entries[key].provenance]


# ------------------------------------------------------------------ equals the core


@pytest.mark.parametrize("args,kwargs", [([], {}), (["--bulk", "0.5GPa", "--order", "1"], {"bulk": 0.5e9, "order": 1})],
                         ids=["default", "bulk-order1"])
def test_fe_stiffness_equals_core(run, params, geom, tmp_path, args, kwargs):
    csv = tmp_path / "fd.csv"
    pset = _set(run(["fe", "stiffness", GEOMETRY, "--params", params, "--stroke", "4mm", *FAST, "--csv", csv, *args]))
    fe = fe_stiffness(geom, MU, ALPHA, 4e-3, mesh="coarse", steps=2, **kwargs)
    core = static_stiffness(fe.displacement, fe.force)
    assert pset.value("rubber.Ks") == pytest.approx(core.Ks, rel=1e-9)
    assert pset.entries["rubber.Ks"].stderr == pytest.approx(core.Ks_stderr, rel=1e-6)
    assert pset.value("rubber.Kr") == pytest.approx(rubber_dynamics(core.Ks).Kr, rel=1e-9)
    assert pset.value("rubber.ogden.mu") == MU  # the rest of the set is kept
    record = _record(pset, "rubber.Ks")
    q = record["quality"]["fe"]
    assert q["nodes"] == fe.mesh.nodes and q["elements"] == fe.mesh.elements == 81
    assert q["element_size"] == pytest.approx(geom.size) and q["bulk_modulus"] == kwargs.get("bulk", 2e9)
    assert q["newton_iterations"] == list(fe.convergence.iterations) and q["cutbacks"] == 0
    assert record["method"].startswith("FE (felupe) of example-spring")
    assert record["inputs"] == [{"path": str(GEOMETRY), "sha256": digest(GEOMETRY)}]
    assert record["data"] == [{"path": str(csv), "sha256": digest(csv)}]
    # the CSV is what hem stiffness reads, and gives the same Ks
    assert csv.read_text().splitlines()[1] == "displacement [mm],force [N]"
    again = _set(run(["stiffness", csv]))
    assert again.value("rubber.Ks") == pytest.approx(core.Ks, rel=1e-12)
    if not args:  # an independent oracle: the mesh-converged value of the example spring
        assert core.Ks == pytest.approx(REF["Ks"], rel=0.02)  # REF is the secant over 0..4 mm too


def test_fe_stiffness_options_of_hem_stiffness(run, params, geom):
    pset = _set(run(["fe", "stiffness", GEOMETRY, "--params", params, "--stroke", "4mm", *FAST, "--at", "1mm",
                     "--factor", "1.5", "--loss-angle", "4deg", "--at-frequency", "10Hz"]))
    fe = fe_stiffness(geom, MU, ALPHA, 4e-3, mesh="coarse", steps=2)
    core = static_stiffness(fe.displacement, fe.force, at=1e-3)
    dyn = rubber_dynamics(core.Ks, factor=1.5, loss_angle=np.radians(4.0), at_frequency=10.0)
    assert pset.value("rubber.Ks") == pytest.approx(core.Ks, rel=1e-9)
    assert pset.value("rubber.chain.k") == pytest.approx(dyn.chain.chain.k, rel=1e-12) and not pset.has("rubber.Br")
    assert pset.text["rubber.damping"] == "chain" and not pset.has("rubber.loss_factor")
    assert _record(pset, "rubber.Ks")["quality"]["method"] == "tangent"


def test_fe_chamber_equals_core_and_default_csv(run, params, geom, tmp_path):
    out = tmp_path / "mount.yaml"
    result = run(["fe", "chamber", GEOMETRY, "--params", params, "--pressure", "0.1MPa", "--stroke", "4mm",
                  "--mesh", "coarse", "--pressure-steps", "2", "--steps", "4", "-o", out])
    assert result.exit_code == 0, result.stderr
    assert result.stdout == ""
    pset = load_params(out)
    pv, piston = fe_chamber(geom, MU, ALPHA, pressure=1e5, stroke=4e-3, mesh="coarse", steps=2, piston_steps=4)
    c1 = chamber_compliance(pv.pressure, pv.volume)
    ap = piston_area(piston.displacement, piston.displaced_volume, min_displacement=0.0)
    assert pset.value("chamber.C1") == pytest.approx(c1.C, rel=1e-9)
    assert pset.value("chamber.C2") == pytest.approx(lower_compliance(c1.C, 1000.0), rel=1e-9)
    assert pset.value("chamber.Ap") == pytest.approx(ap.Ap, rel=1e-9)
    assert pset.entries["chamber.C2"].stderr is None
    q = _record(pset, "chamber.C1")["quality"]
    assert q["fe"]["pv"]["final_pressure"] == 1e5 and q["fe"]["piston"]["final_displacement"] == 4e-3
    assert q["Ap"]["force_route"] == pytest.approx(ap.Ap, rel=0.02)  # reciprocity (Betti)
    assert ap.Ap == pytest.approx(REF["Ap"], rel=0.02)  # coarse mesh vs the converged value
    assert 1.0 < c1.C / REF["C1"] < 1.3  # coarse meshes over-estimate C1 (from above)
    # the CSVs next to -o are what hem chamber reads, and give the same values
    pv_csv, ap_csv = tmp_path / "mount-fe-pv.csv", tmp_path / "mount-fe-piston.csv"
    assert pv_csv.read_text().splitlines()[1] == "pressure [kPa],volume [mm^3]"
    assert ap_csv.read_text().splitlines()[1] == "displacement [mm],volume [mm^3]"
    again = _set(run(["chamber", "--pv", pv_csv, "--piston", ap_csv, "--min-displacement", "0mm"]))
    assert again.value("chamber.C1") == pytest.approx(c1.C, rel=1e-9)
    assert again.value("chamber.Ap") == pytest.approx(ap.Ap, rel=1e-9)


def test_convergence_records_richardson_values_and_errors(run, params, geom):
    result = run(["fe", "stiffness", GEOMETRY, "--params", params, "--stroke", "2mm", *FAST, "--convergence"])
    pset = _set(result)
    study = _record(pset, "rubber.Ks")["quality"]["convergence"]["Ks"]
    h = geom.size
    # coarse is level 0, so the study nests 2h (level 0) and 2h split once: the finest has size h
    assert study["element_sizes"] == pytest.approx([2 * h, h])
    runs = [fe_stiffness(geom, MU, ALPHA, 2e-3, mesh=(2 * h, k), steps=2) for k in (0, 1)]
    values = [static_stiffness(r.displacement, r.force).Ks for r in runs]
    assert study["values"] == pytest.approx(values, rel=1e-9)
    assert pset.value("rubber.Ks") == pytest.approx(values[-1], rel=1e-9)  # the finest mesh is written
    ex = richardson(values)
    assert study["richardson"] == pytest.approx(ex.value, rel=1e-12) and study["order_assumed"]
    # Richardson with p = 2 by hand, and the error of each level
    inf = values[1] + (values[1] - values[0]) / 3.0
    assert study["richardson"] == pytest.approx(inf, rel=1e-12)
    assert study["errors"] == pytest.approx([abs(v - inf) / inf for v in values], rel=1e-9)
    assert study["error"] == study["errors"][-1]
    assert abs(inf - REF["Ks"]) < abs(values[-1] - REF["Ks"])  # extrapolation moves towards the limit
    assert "Richardson" in result.stderr and "Ks" in result.stderr


# ------------------------------------------------------------------ pipeline steps


@pytest.mark.slow
def test_pipeline_runs_fe_steps(run, tmp_path):
    (tmp_path / "base.yaml").write_text("schema: hem.params/1\nmount: {name: fe-pipeline}\n" + OGDEN)
    config = tmp_path / "fe.yaml"
    config.write_text(
        "pipeline: hem.pipeline/1\nparams: base.yaml\nsteps:\n"
        f"  - fe stiffness: {{geometry: {GEOMETRY}, stroke: 4mm, mesh: coarse, steps: 2}}\n"
        f"  - fe chamber: {{geometry: {GEOMETRY}, stroke: 4mm, mesh: coarse, steps: 4, pressure-steps: 2,"
        " convergence: true}\n")
    out = tmp_path / "out"
    result = run(["pipeline", config, "--out", out])
    assert result.exit_code == 0, result.stderr
    pset = load_params(out / "mount.yaml")
    assert pset.value("rubber.Ks") == pytest.approx(REF["Ks"], rel=0.02)
    assert pset.value("chamber.Ap") == pytest.approx(REF["Ap"], rel=0.02)
    # the config's geometry is the positional argument, as a path relative to the working directory
    assert _record(pset, "rubber.Ks")["command"].startswith(f"hem fe stiffness {os.path.relpath(GEOMETRY)} --steps 2 --mesh coarse")
    conv = _record(pset, "chamber.C1")["quality"]["convergence"]
    assert set(conv) == {"C1", "Ap"} and len(conv["C1"]["values"]) == 2
    for name in ("01-fe-stiffness.png", "01-fe-stiffness-curves.png", "02-fe-chamber.png", "02-fe-chamber-curves.png",
                 "mount-fe-stiffness.csv", "mount-fe-pv.csv", "mount-fe-piston.csv", "report.md"):
        assert (out / name).stat().st_size > 0, name


# ------------------------------------------------------------------ bad input


def _polygon(tmp_path, tags, name="g.yaml"):
    path = tmp_path / name
    path.write_text("schema: hem.spring/1\npolygon:\n"
                    "  points: [[10 mm, 0 mm], [40 mm, 0 mm], [40 mm, 30 mm], [10 mm, 30 mm]]\n"
                    f"  tags: [{', '.join(tags)}]\n")
    return path


def _fails(run, args, out, code, *fragments):
    before = digest(out)
    result = run([*args, "-o", out])
    assert result.exit_code == code, result.stderr
    assert result.stdout == ""
    for fragment in fragments:
        assert fragment in result.stderr, (fragment, result.stderr)
    assert digest(out) == before
    assert not list(out.parent.glob("mount-fe-*.csv"))
    return result


@pytest.mark.parametrize("command", ["stiffness", "chamber"])
def test_missing_geometry_file(run, params, existing_out, tmp_path, command):
    missing = tmp_path / "nope.yaml"
    _fails(run, ["fe", command, missing, "--params", params], existing_out, 3,
           f"hem: error: {missing}: spring geometry not found")


def test_open_outline(run, params, existing_out, tmp_path):
    g = _polygon(tmp_path, ["cavity", "housing", "free"])
    _fails(run, ["fe", "stiffness", g, "--params", params], existing_out, 3, f"{g}: polygon: the outline is open")


@pytest.mark.parametrize("command,missing", [("stiffness", "insert"), ("stiffness", "housing"), ("chamber", "cavity")])
def test_missing_edge_tags(run, params, existing_out, tmp_path, command, missing):
    g = _polygon(tmp_path, [t if t != missing else "free" for t in ("cavity", "housing", "free", "insert")])
    _fails(run, ["fe", command, g, "--params", params], existing_out, 3, f"hem: error: {g}: no edge is tagged '{missing}'")


def test_stiffness_needs_no_cavity(run, params, tmp_path):
    g = _polygon(tmp_path, ["free", "housing", "free", "insert"])
    pset = _set(run(["fe", "stiffness", g, "--params", params, "--stroke", "0.5mm", *FAST]))
    assert pset.value("rubber.Ks") > 0


@pytest.mark.parametrize("command", ["stiffness", "chamber"])
def test_no_ogden_constants(run, existing_out, tmp_path, command):
    p = tmp_path / "bare.yaml"
    p.write_text("schema: hem.params/1\nmount: {name: bare}\n")
    _fails(run, ["fe", command, GEOMETRY, "--params", p], existing_out, 3,
           "hem: error: rubber.ogden: missing", "hint: hem fit-ogden")


def test_malformed_params(run, existing_out, tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("schema: hem.params/1\nrubber:\n  ogdn: {}\n")
    _fails(run, ["fe", "stiffness", GEOMETRY, "--params", p], existing_out, 3, str(p), "ogdn")
    p.write_text("schema: hem.params/1\nrubber: [unclosed\n")
    _fails(run, ["fe", "chamber", GEOMETRY, "--params", p], existing_out, 3, str(p))


@pytest.mark.parametrize("args,where", [(["--mesh", "huge"], "--mesh"), (["--stroke", "0mm"], "--stroke"),
                                        (["--bulk", "-1GPa"], "--bulk"), (["--levels", "4", "--convergence"], "--levels"),
                                        (["--order", "3"], "--order")])
def test_bad_options(run, params, existing_out, args, where):
    _fails(run, ["fe", "stiffness", GEOMETRY, "--params", params, *args], existing_out, 3, f"hem: error: {where}:")


def test_newton_failure_exits_4_naming_the_step(run, params, existing_out):
    _fails(run, ["fe", "stiffness", GEOMETRY, "--params", params, "--stroke", "80mm", "--mesh", "coarse", "--steps", "1",
                 "--max-cutbacks", "1", "--order", "1"], existing_out, 4,
           "hem: not trustworthy: example-spring: Newton failed in load step 1 of 1 (stiffness, x = 80 mm)", "hint:")


# ------------------------------------------------------------------ help, and felupe missing


@pytest.mark.parametrize("command", ["stiffness", "chamber"])
def test_help_has_an_example(run, command):
    result = run(["fe", command, "--help"])
    assert result.exit_code == 0
    assert "Example:" in result.stdout and f"hem fe {command} configs/example-spring.yaml" in result.stdout


def test_without_felupe_the_cli_works_and_fe_says_how_to_install(params):
    code = ("import sys; sys.modules['felupe'] = None\n"
            "from typer.testing import CliRunner\nfrom hem_cli.cli import app\n"
            "r = CliRunner()\n"
            "h = r.invoke(app, ['--help']); s = r.invoke(app, ['stiffness', '--help'])\n"
            f"f = r.invoke(app, ['fe', 'stiffness', {str(GEOMETRY)!r}, '--params', {str(params)!r}])\n"
            "print(h.exit_code, s.exit_code, f.exit_code, repr(f.stderr))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    assert out.startswith("0 0 3 "), out
    assert "felupe is not installed" in out and "pip install 'hem-cli[fe]'" in out


def test_cli_import_does_not_load_felupe():
    code = "import sys, hem_cli.cli, hem_cli.cli.fe; print('felupe' in sys.modules, 'numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    assert out.split()[0] == "False"
