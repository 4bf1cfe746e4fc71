"""The README's main job: `hem pipeline configs/example-mount.yaml --out DIR` on the bundled data."""

import numpy as np
import pytest

from conftest import ROOT
from hem_cli.params import load_params
from hem_cli.tables import read_table

pytestmark = pytest.mark.slow  # one run of the whole chain on the example data (the README's first command)


@pytest.fixture(scope="module")
def main_job(tmp_path_factory):
    import os

    from typer.testing import CliRunner

    from hem_cli.cli import app

    out = tmp_path_factory.mktemp("main") / "out"
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        result = CliRunner().invoke(app, ["pipeline", "configs/example-mount.yaml", "--out", str(out)])
    finally:
        os.chdir(cwd)
    return result, out


def test_main_job_succeeds_and_writes_every_output(main_job):
    result, out = main_job
    assert result.exit_code == 0, result.stderr
    expected = {"mount.yaml", "report.md", "sweep-1.csv", "sweep-1.png", "sweep-2.csv", "sweep-2.png",
                "01-fit-ogden.png", "02-stiffness.png", "03-chamber.png", "04-identify-inertia-track.png",
                "05-identify-decoupler.png", "amplitude.csv", "amplitude.png"}
    assert expected <= {p.name for p in out.iterdir()}
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png.name
    pset = load_params(out / "mount.yaml")
    assert not pset.has("rubber.Br")  # the loss angle gives the hysteretic loss factor
    for key in ("rubber.Kr", "rubber.loss_factor", "chamber.C1", "chamber.C2", "chamber.Ap", "inertia_track.Ii",
                "inertia_track.Ri1", "inertia_track.Ri2", "decoupler.Id", "decoupler.Rd1", "decoupler.Rd2"):
        assert pset.has(key) and pset.entries[key].provenance in pset.provenance, key
    report = (out / "report.md").read_text()
    assert all(f"`{key}`" in report for key in pset.entries)
    assert "## Design targets" in report and "FAIL" not in report


def test_example_mount_looks_like_a_hydraulic_mount(main_job):
    """Loss-angle peak in 5-15 Hz at 1 mm; at 0.1 mm the free decoupler bypasses the track, so at
    20 Hz (above the track resonance) Kd stays near Kr where the 1 mm test is much stiffer."""
    _, out = main_job
    large = read_table(out / "sweep-1.csv")
    f, phi = large.get("frequency"), large.get("loss_angle")
    assert 5.0 <= f[np.argmax(phi)] <= 15.0
    assert phi.max() > 20.0
    small = read_table(out / "sweep-2.csv")
    kd_small_20 = small.get("K_dyn")[np.argmin(abs(small.get("frequency") - 20.0))]
    kd_large_20 = np.interp(20.0, f, large.get("K_dyn"))
    assert kd_small_20 < 0.6 * kd_large_20
    for table in (large, small):
        assert np.all(table.get("residual") < 1e-3)


def test_amplitude_sweep_at_the_loss_angle_peak(main_job):
    """The pipeline's amplitude sweep runs at the first sweep's loss-angle peak over 0.05-2 mm and
    equals the library's sweep of the written set there; with the stop, Kd rises monotonically
    (the plate reaches its grids) and every point is centred."""
    from hem_cli.core.sweep import sweep
    from hem_cli.params import lp_params

    _, out = main_job
    from hem_cli.core.spec import extremum

    large = read_table(out / "sweep-1.csv")
    fg, phi, ag = large.get("frequency"), large.get("loss_angle"), large.get("amplitude")
    i = int(np.argmax(phi))
    rows = np.flatnonzero(ag == ag[i])
    f_peak = extremum(fg[rows], phi[rows], "max")[0]  # between the grid's neighbours of its largest
    assert fg[i - 1] < f_peak < fg[i + 1] and f_peak != fg[i]
    amp = read_table(out / "amplitude.csv")
    f = float(f"{f_peak:.4g}")
    assert np.all(amp.get("frequency") == f)
    a = np.geomspace(0.05e-3, 2e-3, 20)
    assert amp.get("amplitude") == pytest.approx(a, rel=1e-9)
    r = sweep(lp_params(load_params(out / "mount.yaml")), [f], a)
    assert amp.get("K_dyn") == pytest.approx(r.K_dyn, rel=1e-8)
    assert np.all(r.state == "centred") and np.all(np.diff(r.K_dyn) > 0)
    assert "Amplitude sweep at the loss-angle peak" in (out / "report.md").read_text()


def test_hysteretic_and_viscous_rubber_at_200_hz(main_job, run, tmp_path):
    """The README's two rubbers on the example mount at 0.1 mm (its `hem stiffness` section): the
    pipeline's hysteretic set gives Kd 890 N/mm and 4.3 deg at 200 Hz, the same set made viscous
    (4 deg at 10 Hz) 1075 N/mm and 34.3 deg; both 406 N/mm and 6.3 deg at 10 Hz. Their K* differ
    by exactly j (w Br - eta Kr), the rubbers' difference (the fluid does not feel the rubber)."""
    import math

    _, out = main_job
    viscous = tmp_path / "viscous.yaml"
    res = run(["stiffness", ROOT / "data/spring_fd.csv", "--factor", "1.4", "--loss-angle", "4deg", "--at-frequency",
               "10Hz", "--damping", "viscous", "--params", out / "mount.yaml", "-o", viscous])
    assert res.exit_code == 0 and "rubber.loss_factor = 0.06993 (from stiffness-1) is dropped" in res.stderr
    rows = {}
    for name, path in (("hysteretic", out / "mount.yaml"), ("viscous", viscous)):
        csv = tmp_path / f"{name}.csv"
        assert run(["sweep", path, "--freq", "10,200", "--amplitude", "0.1mm", "-o", csv]).exit_code == 0
        rows[name] = read_table(csv)
    kd = {k: t.get("K_dyn") / 1e3 for k, t in rows.items()}  # N/mm
    phi = {k: t.get("loss_angle") for k, t in rows.items()}
    assert np.round(kd["hysteretic"]).tolist() == [406, 890] and np.round(phi["hysteretic"], 1).tolist() == [6.3, 4.3]
    assert np.round(kd["viscous"]).tolist() == [406, 1075] and np.round(phi["viscous"], 1).tolist() == [6.3, 34.3]
    h, v = load_params(out / "mount.yaml"), load_params(viscous)
    eta, kr, br = h.value("rubber.loss_factor"), h.value("rubber.Kr"), v.value("rubber.Br")
    assert eta == pytest.approx(math.tan(math.radians(4)), rel=1e-12) and not h.has("rubber.Br")
    K = {k: t.get("K_storage") + 1j * t.get("K_loss") for k, t in rows.items()}  # SI (N/m)
    w = 2 * np.pi * np.array([10.0, 200.0])
    np.testing.assert_allclose(K["viscous"] - K["hysteretic"], 1j * (w * br - eta * kr), atol=1e-4 * 890e3)
