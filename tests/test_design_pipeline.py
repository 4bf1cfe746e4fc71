"""The example mount from its drawing: `hem pipeline configs/example-design.yaml` (every LP parameter
by `hem fe`, no rig record), the plan's `drawing:` and report.md's table of drawing against the set."""

from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, digest
from hem_cli.errors import InputError
from hem_cli.params import load_params

DESIGN = ROOT / "configs" / "example-design.yaml"
DRAWN = ROOT / "configs" / "example-design-mount.yaml"
FE_STEPS = ["fit-ogden", "fe stiffness", "fe chamber", "fe track", "fe decoupler"]
LP_KEYS = ("rubber.Ks", "rubber.Kr", "rubber.chain.K_inf", "chamber.C1", "chamber.C2", "chamber.Ap", "inertia_track.Ii",
           "inertia_track.Ri1", "inertia_track.Ri2", "decoupler.Id", "decoupler.Rd1", "decoupler.Rd2", "decoupler.Ad",
           "decoupler.gap")


def test_design_plan_runs_every_fe_step_on_no_rig_record(monkeypatch):
    """The design plan's steps are the fe commands (their options checked against the commands),
    and nothing it reads is a rig record: its inputs are the drawings and Treloar's rubber data."""
    from hem_cli.cli.pipeline import load_plan

    monkeypatch.chdir(ROOT)
    plan = load_plan("configs/example-design.yaml")
    assert [s.command for s in plan.steps] == FE_STEPS
    words = [w for s in plan.steps for w in s.argv]
    files = [w for w in words if w.endswith((".csv", ".yaml"))]
    assert sorted(files) == sorted(["data/treloar1944_uniaxial.csv", "data/treloar1944_equibiaxial.csv",
                                    "data/treloar1944_pureshear.csv", "configs/example-design-spring.yaml",
                                    "configs/example-design-spring.yaml", "configs/example-design-track.yaml",
                                    "configs/example-design-decoupler.yaml"])
    assert all(s.argv[s.argv.index("--mesh") + 1] == "coarse" for s in plan.steps if s.command.startswith("fe "))
    assert load_params(plan.base).value("mount.preload") == 600.0


def test_report_holds_the_set_against_the_drawing(run, tmp_path):
    """A plan that names a drawing: report.md gets one row per scalar parameter, drawing against the
    set; here the set is the drawing itself (no steps), so every ratio is 1."""
    config = tmp_path / "p.yaml"
    config.write_text(f"pipeline: hem.pipeline/1\nparams: {DRAWN}\ndrawing: {DRAWN}\nsteps: []\n")
    result = run(["pipeline", config, "--out", tmp_path / "out", "--no-plots"])
    assert result.exit_code == 0, result.stderr
    report = (tmp_path / "out" / "report.md").read_text()
    table = report.split("## Drawing against this set")[1].split("##")[0]
    rows = [r for r in table.splitlines() if r.startswith("| `")]
    drawn = load_params(DRAWN)
    scalars = [k for k, e in drawn.entries.items() if isinstance(e.value, float)]
    assert [r.split("`")[1] for r in rows] == scalars and "chamber.C1" in scalars
    assert all(r.split("|")[4].strip() == "1.0000" for r in rows)


def test_a_drawing_that_does_not_load_is_refused_before_anything_runs(run, tmp_path):
    config = tmp_path / "p.yaml"
    config.write_text("pipeline: hem.pipeline/1\ndrawing: missing.yaml\nsteps: []\n")
    with pytest.raises(InputError, match="missing.yaml"):
        from hem_cli.io.plan import load_plan

        load_plan(str(config))
    result = run(["pipeline", config, "--out", tmp_path / "out"])
    assert result.exit_code == 3 and "missing.yaml" in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()


def test_drawing_rows_hold_each_common_scalar_against_the_drawing(tmp_path):
    """One row per scalar both sets hold, the ratio this/drawing computed by hand; a key only one
    set has and a list-valued key are left out."""
    from hem_cli.cli.report import drawing_rows

    drawn, mine = tmp_path / "drawn.yaml", tmp_path / "mine.yaml"
    drawn.write_text("schema: hem.params/1\nchamber:\n  C1: {value: 2.0e-11, unit: m^5/N}\n  Ap: {value: 4.0e-3, unit: m^2}\n"
                     "inertia_track:\n  Ii: {value: 2.0e6, unit: kg/m^4}\n")
    mine.write_text("schema: hem.params/1\nchamber:\n  C1: {value: 2.1e-11, unit: m^5/N, stderr: 1.0e-13}\n"
                    "  Ap: {value: 3.9e-3, unit: m^2}\n  C2: {value: 2.0e-8, unit: m^5/N}\n")
    rows = drawing_rows(load_params(drawn), load_params(mine))
    assert len(rows) == 4  # header, rule, C1, Ap
    c1 = [r for r in rows if r.startswith("| `chamber.C1`")][0].split("|")
    assert c1[4].strip() == "1.0500" and c1[2].strip() == "20000" and c1[3].strip() == "21000"
    ap = [r for r in rows if r.startswith("| `chamber.Ap`")][0].split("|")
    assert ap[4].strip() == "0.9750"


@pytest.fixture(scope="module")
def design_run(tmp_path_factory):
    from helpers import run_pipeline

    return run_pipeline("configs/example-design.yaml", tmp_path_factory.mktemp("design") / "design")


@pytest.mark.slow  # the FE of the spring at its preload (two coarse felupe runs) and the two sweeps
def test_design_pipeline_derives_every_lp_parameter_from_the_drawing(design_run):
    result, out = design_run
    assert result.exit_code == 0, result.stderr
    assert {"mount.yaml", "report.md", "sweep-1.csv", "sweep-2.csv", "amplitude.csv", "02-fe-stiffness.png",
            "04-fe-track.png", "05-fe-decoupler.png"} <= {p.name for p in out.iterdir()}
    pset = load_params(out / "mount.yaml")
    for key in LP_KEYS:
        record = pset.provenance[pset.entries[key].provenance]
        assert record["command"].startswith("hem fe "), (key, record["command"])
        assert not any(i["path"].startswith("data/") for i in record.get("inputs", [])), key
    report = (out / "report.md").read_text()
    assert "## Design targets" in report and "FAIL" not in report and "CAVITATION" not in report
    # the FE curves the steps wrote are recorded where they are once the run is done (not in the
    # staging folder, which is gone), with the digest of the file there
    written = [d for r in pset.provenance.values() for d in r.get("data", [])]
    assert {Path(d["path"]).name for d in written} == {"mount-fe-pv.csv", "mount-fe-piston.csv", "mount-fe-stiffness.csv"}
    for d in written:
        assert Path(d["path"]).parent == out and digest(ROOT / d["path"]) == d["sha256"], d
    assert ".partial" not in (out / "mount.yaml").read_text()


@pytest.mark.slow
def test_design_loss_angle_peak_is_a_passenger_car_mounts(design_run):
    """The 1 mm loss-angle peak of the drawn mount lies at 8-14 Hz with 40-60 deg, and the
    pipeline's sweep there equals the library's sweep of the set it wrote."""
    from hem_cli.core.spec import extremum
    from hem_cli.core.sweep import sweep
    from hem_cli.params import lp_params
    from hem_cli.tables import read_table

    _, out = design_run
    t = read_table(out / "sweep-1.csv")
    f, phi = t.get("frequency"), t.get("loss_angle")
    f_peak, phi_peak = extremum(f, phi, "max")
    assert 8.0 <= f_peak <= 14.0 and 40.0 <= phi_peak <= 60.0, (f_peak, phi_peak)
    grid = np.geomspace(1.0, 50.0, 50)  # the sweep's grid (freq 1:50, points 50, log spacing)
    assert f == pytest.approx(grid, rel=1e-9)
    k = slice(int(np.argmax(phi)) - 1, int(np.argmax(phi)) + 2)  # the peak and its neighbours
    # the same sweep line (the whole grid): the solver's continuation follows it from point to point
    lib = sweep(lp_params(load_params(out / "mount.yaml")), grid, np.array([1e-3]))
    assert lib.loss_angle.ravel()[k] == pytest.approx(phi[k], abs=1e-6)
    assert lib.K_dyn.ravel()[k] == pytest.approx(t.get("K_dyn")[k], rel=1e-8)


@pytest.mark.slow
def test_the_committed_drawn_set_is_what_the_design_pipeline_writes(design_run):
    """configs/example-design-mount.yaml (a plan's `drawing:`) holds the design pipeline's values."""
    _, out = design_run
    made, kept = load_params(out / "mount.yaml"), load_params(DRAWN)
    for key in LP_KEYS:
        assert kept.value(key) == pytest.approx(made.value(key), rel=1e-6), key
