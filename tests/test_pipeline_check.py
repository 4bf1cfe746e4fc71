"""`hem pipeline` and `hem check`: same code paths as the commands, byte-identical re-runs, spec targets."""

import numpy as np
import pytest

from conftest import ROOT, digest
from hem_cli.params import dump_params, load_params

STEPS = """\
pipeline: hem.pipeline/1
params: {root}/configs/example-mount-base.yaml
steps:
  - fit-ogden: {{uniaxial: {root}/data/treloar1944_uniaxial.csv, biaxial: {root}/data/treloar1944_equibiaxial.csv, shear: {root}/data/treloar1944_pureshear.csv}}
  - stiffness: {{fd: {root}/data/spring_fd.csv, loss-angle: 4deg, at-frequency: 10Hz}}
  - chamber: {{pv: {root}/data/chamber_pv.csv, piston: {root}/data/chamber_piston.csv}}
  - identify inertia-track: {{records: [{root}/data/track_level1.csv, {root}/data/track_level2.csv, {root}/data/track_level3.csv]}}
"""


@pytest.fixture
def in_root(monkeypatch):
    monkeypatch.chdir(ROOT)


def _config(tmp_path, text, name="pipe.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _pipe(run, commands, first_input=None):
    text = first_input
    for args in commands:
        result = run(args, input=text)
        assert result.exit_code == 0, result.stderr
        text = result.stdout
    return text


@pytest.fixture(scope="module")
def linear_pipeline(tmp_path_factory):
    """One pipeline run with a linear sweep (Ri2 fixed to 0 so the closed form applies)."""
    import os

    from typer.testing import CliRunner

    from hem_cli.cli import app

    tmp = tmp_path_factory.mktemp("pipe")
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        text = STEPS.format(root=ROOT) + (
            "      fix: [Ri2=0]\n"
            "sweeps:\n  - {freq: '1:50', points: 20, amplitude: 1mm, linear: true}\n"
        )
        text = text.replace("  - identify inertia-track: {records:", "  - identify inertia-track:\n      records:").replace(
            f"{ROOT}/data/track_level3.csv]}}", f"{ROOT}/data/track_level3.csv]")
        config = _config(tmp, text.replace("params: ", "params: ").replace(f"{ROOT}/configs/example-mount-base.yaml",
                                                                                f"{ROOT}/tests/fixtures/no-decoupler-base.yaml"))
        out = tmp / "out"
        digests = []
        for _ in (1, 2):
            result = CliRunner().invoke(app, ["pipeline", str(config), "--out", str(out)])
            assert result.exit_code == 0, result.stderr
            digests.append({p.name: digest(p) for p in out.iterdir()})
        return config, out, digests
    finally:
        os.chdir(cwd)


@pytest.mark.slow
def test_pipeline_writes_every_output(linear_pipeline):
    _, out, _ = linear_pipeline
    names = sorted(p.name for p in out.iterdir())
    assert names == ["01-fit-ogden.png", "02-stiffness.png", "03-chamber.png", "04-identify-inertia-track.png",
                     "amplitude.csv", "amplitude.png", "mount.yaml", "report.md", "sweep-1.csv", "sweep-1.png"]
    pset = load_params(out / "mount.yaml")
    for key in ("rubber.ogden.mu", "rubber.Ks", "rubber.Kr", "rubber.chain.k", "chamber.C1", "chamber.C2", "chamber.Ap",
                "inertia_track.Ii", "inertia_track.Ri1", "inertia_track.Ri2"):
        assert pset.has(key), key
    assert abs(pset.value("rubber.Ks") / 2.903e5 - 1) < 0.01
    assert abs(pset.value("inertia_track.Ii") / 1.9084e6 - 1) < 0.05


@pytest.mark.slow
def test_pipeline_reruns_are_byte_identical(linear_pipeline):
    _, _, (first, second) = linear_pipeline
    assert first == second


@pytest.mark.slow
def test_report_lists_every_parameter_with_provenance(linear_pipeline):
    _, out, _ = linear_pipeline
    report = (out / "report.md").read_text()
    pset = load_params(out / "mount.yaml")
    for key, entry in pset.entries.items():
        line = next(l for l in report.splitlines() if l.startswith(f"| `{key}` |"))
        if entry.provenance:
            assert f"`{entry.provenance}`" in line
    for rid, record in pset.provenance.items():
        assert record["command"] in report
    assert "![sweep 1](sweep-1.png)" in report


@pytest.mark.slow
def test_sweep_in_report_matches_hem_sweep(run, linear_pipeline, tmp_path, in_root):
    _, out, _ = linear_pipeline
    again = tmp_path / "again.csv"
    result = run(["sweep", out / "mount.yaml", "--freq", "1:50", "--points", "20", "--amplitude", "1mm", "--linear", "-o", again])
    assert result.exit_code == 0, result.stderr
    assert again.read_bytes() == (out / "sweep-1.csv").read_bytes()


@pytest.mark.slow
def test_shell_pipe_gives_the_identical_parameter_set(run, linear_pipeline, in_root):
    config, out, _ = linear_pipeline
    d = ROOT / "data"
    import os

    rel = os.path.relpath
    base = rel(ROOT / "tests/fixtures/no-decoupler-base.yaml")
    text = _pipe(run, [
        ["fit-ogden", "--uniaxial", rel(d / "treloar1944_uniaxial.csv"), "--biaxial", rel(d / "treloar1944_equibiaxial.csv"),
         "--shear", rel(d / "treloar1944_pureshear.csv"), "--params", base],
        ["stiffness", rel(d / "spring_fd.csv"), "--loss-angle", "4deg", "--at-frequency", "10Hz"],
        ["chamber", "--pv", rel(d / "chamber_pv.csv"), "--piston", rel(d / "chamber_piston.csv")],
        ["identify", "inertia-track", rel(d / "track_level1.csv"), rel(d / "track_level2.csv"), rel(d / "track_level3.csv"),
         "--fix", "Ri2=0"],
    ])
    assert text == (out / "mount.yaml").read_text()


def test_broken_step_names_the_step_and_keeps_a_valid_set(run, tmp_path, in_root):
    text = STEPS.format(root=ROOT).replace("chamber_pv.csv", "no_such_file.csv")
    config = _config(tmp_path, text)
    out = tmp_path / "out"
    result = run(["pipeline", config, "--out", out])
    assert result.exit_code == 3
    assert "step 3 (chamber)" in result.stderr and "no_such_file.csv" in result.stderr
    assert not out.exists()  # DIR is only ever a complete run; the steps before it are in DIR.partial
    pset = load_params(tmp_path / "out.partial" / "mount.yaml")
    assert pset.has("rubber.Ks") and not pset.has("chamber.C1")


def test_failed_quality_gate_exits_4(run, tmp_path, in_root):
    text = STEPS.format(root=ROOT).replace("{fd:", "{min-r2: 0.99999999, fd:")
    result = run(["pipeline", _config(tmp_path, text), "--out", tmp_path / "out"])
    assert result.exit_code == 4 and "step 2 (stiffness)" in result.stderr
    pset = load_params(tmp_path / "out.partial" / "mount.yaml")  # the set of the steps before it
    assert pset.has("rubber.ogden.mu") and not pset.has("rubber.Ks")


@pytest.mark.parametrize(
    "edit,match",
    [
        (("  - chamber:", "  - chambr:"), "did you mean 'chamber'"),
        (("{fd:", "{bogus: 1, fd:"), "'bogus' is not an option of hem stiffness"),
        (("pipeline: hem.pipeline/1", "pipeline: hem.pipeline/1\nstep: []"), "step: unknown key"),
    ],
)
def test_bad_config_exits_3(run, tmp_path, in_root, edit, match):
    text = STEPS.format(root=ROOT).replace(*edit)
    result = run(["pipeline", _config(tmp_path, text), "--out", tmp_path / "out"])
    assert result.exit_code == 3 and match in result.stderr, result.stderr


# ------------------------------------------------------------------ hem check

SPEC = """\
spec: hem.spec/1
targets:
  peak:  {{quantity: loss_angle, statistic: max, band: "2:20Hz", amplitude: 1mm, min: {peak_min}}}
  kd100: {{quantity: K_dyn, at: 40Hz, amplitude: 1mm, max: {kd_max}}}
  kd1:   {{quantity: K_dyn, at: 1Hz, amplitude: 1mm, target: {kd1}, tolerance: 5%}}
"""


@pytest.fixture(scope="module")
def closed_form_sweep(tmp_path_factory):
    """A linear sweep CSV of the Shangguan set and the closed-form values it must hold."""
    from typer.testing import CliRunner

    from hem_cli.cli import app
    from hem_cli.core.lp_model import closed_form_stiffness
    from hem_cli.params import lp_params

    tmp = tmp_path_factory.mktemp("check")
    pset = load_params(ROOT / "configs/shangguan2006.yaml")
    csv = tmp / "sweep.csv"
    result = CliRunner().invoke(app, ["sweep", str(ROOT / "configs/shangguan2006.yaml"), "--freq", "1:50", "--points", "200",
                                      "--amplitude", "1mm", "--linear", "-o", str(csv)])
    assert result.exit_code == 0, result.stderr
    f = np.geomspace(1, 50, 200)
    K = closed_form_stiffness(lp_params(pset), f, force_linear=True)
    return csv, f, K


def test_check_passes_and_fails_per_target(run, tmp_path, closed_form_sweep):
    csv, f, K = closed_form_sweep
    phi = np.degrees(np.angle(K))
    band = (f >= 2) & (f <= 20)
    peak = phi[band].max()
    kd40 = np.interp(np.log(40), np.log(f), np.abs(K))
    kd1 = abs(K[0])
    spec = tmp_path / "spec.yaml"
    spec.write_text(SPEC.format(peak_min=f"{peak - 1:.6g} deg", kd_max=f"{kd40 / 1e3 * 1.01:.6g} N/mm", kd1=f"{kd1 / 1e3:.6g} N/mm"))
    ok = run(["check", csv, "--spec", spec, "--format", "json"])
    assert ok.exit_code == 0, ok.stderr
    import json

    doc = {d["target"]: d for d in json.loads(ok.stdout)}
    assert doc["peak"]["value"] == pytest.approx(peak, rel=1e-6)
    assert doc["kd100"]["value"] == pytest.approx(kd40, rel=1e-4)
    assert doc["kd1"]["value"] == pytest.approx(kd1, rel=1e-6)
    # each kind of target fails on its own
    for fmt in (dict(peak_min=f"{peak + 1:.6g} deg", kd_max="1e6 N/mm", kd1=f"{kd1 / 1e3:.6g} N/mm"),
                dict(peak_min="0 deg", kd_max=f"{kd40 / 1e3 * 0.99:.6g} N/mm", kd1=f"{kd1 / 1e3:.6g} N/mm"),
                dict(peak_min="0 deg", kd_max="1e6 N/mm", kd1=f"{kd1 / 1e3 * 1.2:.6g} N/mm")):
        spec.write_text(SPEC.format(**fmt))
        failed = run(["check", csv, "--spec", spec])
        assert failed.exit_code == 4 and "1 of 3 targets missed" in failed.stderr


@pytest.mark.parametrize(
    "spec,match",
    [
        ("spec: hem.spec/1\ntargets:\n  a: {quantity: K_dyn, at: 1Hz, amplitude: 0.5mm, max: 1 N/mm}\n", "no sweep points at amplitude 0.5 mm"),
        ("spec: hem.spec/1\ntargets:\n  a: {quantity: K_dyn, at: 500Hz, amplitude: 1mm, max: 1 N/mm}\n", "outside the sweep"),
        ("spec: hem.spec/1\ntargets:\n  a: {quantity: Kdyn, at: 1Hz, amplitude: 1mm, max: 1 N/mm}\n", "is not one of"),
        ("spec: hem.spec/1\ntargets:\n  a: {quantity: K_dyn, at: 1Hz, amplitude: 1mm, maxx: 1 N/mm}\n", "did you mean 'max'"),
        ("spec: hem.spec/1\ntargets:\n  a: {quantity: K_dyn, at: 1Hz, amplitude: 1mm}\n", "needs a bound"),
        ("spec: hem.spec/1\ntargets:\n  a: {quantity: K_dyn, at: 1Hz, amplitude: 1mm, max: 1 N}\n", "dimension"),
    ],
)
def test_check_bad_spec_exits_3(run, tmp_path, closed_form_sweep, spec, match):
    path = tmp_path / "spec.yaml"
    path.write_text(spec)
    result = run(["check", closed_form_sweep[0], "--spec", path])
    assert result.exit_code == 3 and match in result.stderr, result.stderr
