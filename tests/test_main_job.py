"""The README's main job: `hem pipeline configs/example-mount.yaml --out DIR` on the bundled data."""

import numpy as np
import pytest

from conftest import ROOT
from hem_cli.params import load_params
from hem_cli.tables import read_table

pytestmark = pytest.mark.slow  # one run of the whole chain on the example data (the README's first command)


@pytest.fixture(scope="module")
def main_job(tmp_path_factory):
    from helpers import run_pipeline

    return run_pipeline("configs/example-mount.yaml", tmp_path_factory.mktemp("main") / "out")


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
    assert not pset.has("rubber.Br") and pset.text["rubber.damping"] == "chain"  # the loss angle gives the chain
    for key in ("rubber.Kr", "rubber.chain.K_inf", "rubber.chain.k", "chamber.C1", "chamber.C2", "chamber.Ap", "inertia_track.Ii",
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


def test_chain_viscous_and_hysteretic_rubber_at_200_hz(main_job, run, tmp_path):
    """The README's three rubbers on the example mount at 0.1 mm (its `hem stiffness` section): the
    pipeline's chain set gives Kd 405 N/mm, 6.3 deg at 10 Hz and 947 N/mm, 4.3 deg at 200 Hz; the
    same set made viscous (4 deg at 10 Hz) 406 N/mm, 6.3 deg and 1075 N/mm, 34.3 deg; hysteretic
    406 N/mm, 6.3 deg and 890 N/mm, 4.3 deg. Their K* differ by exactly the rubbers' difference,
    K_chain(w) - Kr (1 + j eta) and j (w Br - eta Kr) (the fluid does not feel the rubber)."""
    import math

    from hem_cli.core.lp_model import rubber_form
    from hem_cli.params import lp_params

    _, out = main_job
    other = {}
    for form, extra in (("viscous", ["--at-frequency", "10Hz"]), ("hysteretic", [])):
        other[form] = tmp_path / f"{form}.yaml"
        res = run(["stiffness", ROOT / "data/spring_fd.csv", "--factor", "1.4", "--loss-angle", "4deg", *extra,
                   "--damping", form, "--params", out / "mount.yaml", "-o", other[form]])
        assert res.exit_code == 0 and "rubber.chain (K_inf = 2.803e+05 N/m, 10 branches) (from stiffness-1) is dropped" \
            in res.stderr, res.stderr
    rows = {}
    for name, path in (("chain", out / "mount.yaml"), *other.items()):
        csv = tmp_path / f"{name}.csv"
        assert run(["sweep", path, "--freq", "10,200", "--amplitude", "0.1mm", "-o", csv]).exit_code == 0
        rows[name] = read_table(csv)
    kd = {k: np.round(t.get("K_dyn") / 1e3).tolist() for k, t in rows.items()}  # N/mm
    phi = {k: np.round(t.get("loss_angle"), 1).tolist() for k, t in rows.items()}
    assert kd == {"chain": [405, 947], "viscous": [406, 1075], "hysteretic": [406, 890]}
    assert phi == {"chain": [6.3, 4.3], "viscous": [6.3, 34.3], "hysteretic": [6.3, 4.3]}
    c, v, h = (load_params(p) for p in (out / "mount.yaml", other["viscous"], other["hysteretic"]))
    eta, kr, br = h.value("rubber.loss_factor"), h.value("rubber.Kr"), v.value("rubber.Br")
    assert eta == pytest.approx(math.tan(math.radians(4)), rel=1e-12) and not c.has("rubber.Br")
    assert c.text["rubber.damping"] == "chain" and not c.has("rubber.loss_factor")
    K = {k: t.get("K_storage") + 1j * t.get("K_loss") for k, t in rows.items()}  # SI (N/m)
    w = 2 * np.pi * np.array([10.0, 200.0])
    np.testing.assert_allclose(K["viscous"] - K["hysteretic"], 1j * (w * br - eta * kr), atol=1e-4 * 890e3)
    chain = rubber_form(lp_params(c)).K(w)
    np.testing.assert_allclose(K["chain"] - K["hysteretic"], chain - kr * (1 + 1j * eta), atol=1e-4 * 890e3)

@pytest.mark.slow
def test_the_pipelines_mount_exports_with_no_option(main_job, run, tmp_path):
    """Its rubber a chain: `hem export fmu out/mount.yaml -o mount.fmu` exits 0 with no option, and
    the FMU from rest reproduces `hem sweep --protocol stepped` of the same run (200 communication
    steps a period; 1 and 200 Hz at 1 and 0.1 mm here, the rest in test_export_fmu) within 0.5 % and
    0.2 deg; `hem export ss out/mount.yaml --amplitude 0.1mm --band 1:50` meets its rule, stable and passive."""
    import json
    import sys

    pytest.importorskip("fmpy")
    sys.path.insert(0, str(ROOT / "tests"))
    from helpers import run_sine

    from hem_cli.core.stepped import Protocol, stepped_sweep
    from hem_cli.params import lp_params

    _, out = main_job
    fmu = tmp_path / "mount.fmu"
    res = run(["export", "fmu", out / "mount.yaml", "-o", fmu])
    assert res.exit_code == 0, res.stderr
    p = lp_params(load_params(out / "mount.yaml"))
    for f, X, cycles in ((1.0, 1e-3, 4), (200.0, 1e-4, 60)):
        K = run_sine(str(fmu), f, X, cycles, 200)
        rig = stepped_sweep(p, [f], [X], Protocol(dwell=cycles, measure=2))
        K_rig = rig.K_storage[0] + 1j * rig.K_loss[0]
        assert abs(abs(K) / abs(K_rig) - 1) < 5e-3 and abs(np.degrees(np.angle(K / K_rig))) < 0.2, (f, X)
    res = run(["export", "ss", out / "mount.yaml", "--amplitude", "0.1mm", "--band", "1:50", "-o", tmp_path / "ss.json"])
    assert res.exit_code == 0, res.stderr
    (model,) = json.loads((tmp_path / "ss.json").read_text())["models"]
    assert model["meets_rule"] and model["stable"] and model["passive"]
    assert model["kd_error"] <= 0.01 and model["phase_error_deg"] <= 0.5


def test_the_library_pipeline_writes_what_the_command_writes(main_job, tmp_path, monkeypatch):
    """hem.pipeline(config, out) is `hem pipeline config --out out`: into the same folder, every
    file (set, sweeps, PNGs, report) byte for byte."""
    import shutil

    import hem_cli as hem

    result, out = main_job
    assert result.exit_code == 0, result.stderr
    command = tmp_path / "command"
    shutil.copytree(out, command)
    monkeypatch.chdir(ROOT)
    run = hem.pipeline("configs/example-mount.yaml", str(out), plots=True)
    names = sorted(p.name for p in command.iterdir())
    assert sorted(p.name for p in out.iterdir()) == names and len(names) == 13
    for name in names:
        assert (out / name).read_bytes() == (command / name).read_bytes(), name
    assert run.mount == out / "mount.yaml" and run.failed_targets == [] and len(run.targets) > 0
    assert run.params == load_params(out / "mount.yaml")
    assert [p.name for p in run.sweeps] == ["sweep-1.csv", "sweep-2.csv"] and run.amplitude.name == "amplitude.csv"
