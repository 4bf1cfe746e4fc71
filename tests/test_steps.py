"""The steps of the chain as library functions (hem_cli.steps) give what their commands write:
each command's output set equals its step's `StepResult.params`, byte for byte once written
(`hem.write_params`), the step recording the same command line; and the rest of the API parity
(`SweepResult.to_frame`, `hem.read_measured`, the executors as context managers)."""

from __future__ import annotations

import numpy as np
import pytest

import hem_cli as hem
from conftest import DATA, ROOT
from hem_cli.params import load_params

D = "data"  # paths as a user in the repository types them (provenance records them as given)
BASE = load_params(ROOT / "configs" / "example-mount-base.yaml")


def command_and_step(run, tmp_path, monkeypatch, argv, step, pset, before_step=None, **inputs):
    """The set `hem ARGV --params SET -o FILE` writes, and the step's result on the same set
    (before_step: the (path, bytes) of files the command wrote, which the step must write again)."""
    monkeypatch.chdir(ROOT)
    start = tmp_path / "start.yaml"
    hem.write_params(pset, start)
    out = tmp_path / "command.yaml"
    result = run([*argv, "--params", start, "-o", out])
    assert result.exit_code == 0, result.stderr
    files = before_step() if before_step else []  # what the command wrote besides the set, before the step rewrites it
    made = step(load_params(start), **inputs)
    for path, data in files:
        assert path.read_bytes() == data, path
    mine = tmp_path / "step.yaml"
    hem.write_params(made.params, mine)
    assert mine.read_bytes() == out.read_bytes()
    return made, load_params(out)


def test_fit_ogden_step_is_the_command(run, tmp_path, monkeypatch):
    made, written = command_and_step(
        run, tmp_path, monkeypatch, ["fit-ogden", "--uniaxial", f"{D}/treloar1944_uniaxial.csv", "--terms", "1"],
        hem.steps.fit_ogden, BASE, uniaxial=f"{D}/treloar1944_uniaxial.csv", terms=1)
    assert made.provenance["command"] == f"hem fit-ogden --uniaxial {D}/treloar1944_uniaxial.csv --terms 1"
    assert made.record == "fit-ogden-1" and made.params.provenance["fit-ogden-1"] == made.provenance
    fit, cases = made.detail
    # mu0 = 1/2 sum mu_n alpha_n (the Ogden convention), as written
    assert written.value("rubber.ogden.mu0") == pytest.approx(0.5 * sum(m * a for m, a in zip(fit.mu, fit.alpha)))
    assert made.quality.values["r2"] == min(c.r2 for c in fit.cases)
    assert f"{fit.mu0 / 1e6:.5g} MPa" in made.quality.report()


def test_stiffness_step_is_the_command_and_reports_its_gate(run, tmp_path, monkeypatch):
    made, written = command_and_step(
        run, tmp_path, monkeypatch,
        ["stiffness", f"{D}/spring_fd.csv", "--loss-angle", "4deg", "--at-frequency", "10Hz", "--factor", "1.4"],
        hem.steps.stiffness, BASE, fd=f"{D}/spring_fd.csv", loss_angle="4deg", at_frequency="10Hz", factor=1.4)
    assert made.provenance["command"] == f"hem stiffness {D}/spring_fd.csv --loss-angle 4deg --at-frequency 10Hz"
    ks, dyn, x, f = made.detail
    slope = np.polyfit(x[: int(np.argmax(x)) + 1], f[: int(np.argmax(x)) + 1], 1)[0]  # the loading branch's line
    assert written.value("rubber.Ks") == pytest.approx(slope, rel=1e-9)
    assert written.value("rubber.Kr") == pytest.approx(1.4 * slope, rel=1e-9)
    assert made.quality.passed and f"{ks.Ks * 1e-3:.5g}" in made.quality.report()
    gated = hem.steps.stiffness(BASE, fd=str(DATA / "spring_fd.csv"), min_r2=0.99999999)
    assert not gated.quality.passed and "failed: R^2 of the line" in gated.quality.report()
    assert gated.params.value("rubber.Ks") == ks.Ks  # the result is still there (the command writes it, exit 4)


def test_chamber_step_is_the_command(run, tmp_path, monkeypatch):
    made, written = command_and_step(
        run, tmp_path, monkeypatch, ["chamber", "--pv", f"{D}/chamber_pv.csv", "--piston", f"{D}/chamber_piston.csv"],
        hem.steps.chamber, BASE, pv=f"{D}/chamber_pv.csv", piston=f"{D}/chamber_piston.csv")
    m = made.detail
    p, v = m.upper
    assert written.value("chamber.C1") == pytest.approx(np.polyfit(p, v, 1)[0], rel=1e-9)  # dV/dP, the line
    assert written.value("chamber.C2") == pytest.approx(1000 * written.value("chamber.C1"))  # the default ratio
    assert made.provenance["uncertainty"]["chamber.C2"].startswith("C2 = 1000 x C1 of this run")


def test_identify_steps_are_the_commands(run, tmp_path, monkeypatch):
    track = [f"{D}/track_level{i}.csv" for i in (1, 2)]
    made, written = command_and_step(run, tmp_path, monkeypatch, ["identify", "inertia-track", *track],
                                     hem.steps.identify_track, BASE, records=track)
    assert made.provenance["command"] == "hem identify inertia-track " + " ".join(track)
    assert written.value("inertia_track.Ii") == pytest.approx(1.9e6, rel=0.01)  # the example mount's (synthetic)
    plate = [f"{D}/decoupler_level{i}.csv" for i in (1, 2)]
    made, written = command_and_step(run, tmp_path, monkeypatch, ["identify", "decoupler", *plate, "--fix", "Rd2=0"],
                                     hem.steps.identify_decoupler, BASE, records=plate, fix=["Rd2=0"])
    assert written.value("decoupler.Rd2") == 0.0 and made.record == "identify-decoupler-1"


def test_a_step_refuses_bad_input_as_the_command_does(run):
    from hem_cli.errors import InputError

    with pytest.raises(InputError) as caught:
        hem.steps.stiffness(BASE, fd=str(DATA / "spring_fd.csv"), at="2")  # units are never guessed
    result = run(["stiffness", DATA / "spring_fd.csv", "--at", "2"])
    assert caught.value.where == "--at" and result.exit_code == 3
    assert result.stderr.startswith(f"hem: error: --at: {caught.value.what}")


def test_sweep_to_frame_is_the_sweep_csv_in_si(run, tmp_path):
    from hem_cli.tables import read_table

    mount = ROOT / "tests" / "fixtures" / "study-mount.yaml"
    params = hem.lp_params(load_params(mount))
    frame = hem.sweep(params, [5.0, 12.0], [1e-3]).to_frame()
    out = tmp_path / "s.csv"
    assert run(["sweep", mount, "--freq", "5,12", "--amplitude", "1mm", "-o", out]).exit_code == 0
    table = read_table(str(out))
    assert list(frame["frequency [Hz]"]) == [5.0, 12.0] and list(frame["amplitude [m]"]) == [1e-3, 1e-3]
    np.testing.assert_allclose(frame["K_dyn [N/m]"], table.get("K_dyn"), rtol=1e-9)  # the table reads SI; the CSV has 10 digits
    np.testing.assert_allclose(frame["loss_angle [deg]"], table.get("loss_angle"), rtol=1e-9)
    assert list(frame["state"]) == [str(s) for s in table.get("state")] if table.has("state") else len(frame) == 2


def test_read_measured_is_the_csv_in_si():
    import pandas as pd

    sweep = hem.read_measured(str(DATA / "measured_sweep.csv"))
    raw = pd.read_csv(DATA / "measured_sweep.csv", comment="#")
    kd = raw[[c for c in raw.columns if c.startswith("K_dyn")][0]].to_numpy()
    phi = raw[[c for c in raw.columns if c.startswith("loss_angle")][0]].to_numpy()
    assert "N/mm" in [c for c in raw.columns if c.startswith("K_dyn")][0]
    np.testing.assert_allclose(np.abs(sweep.K), kd * 1e3, rtol=1e-12)
    np.testing.assert_allclose(np.degrees(np.angle(sweep.K)), phi, rtol=1e-9)


def test_write_params_writes_what_load_params_reads(tmp_path):
    hem.write_params(BASE, tmp_path / "a.yaml")
    hem.write_params(BASE, tmp_path / "a.json")
    assert load_params(tmp_path / "a.yaml") == BASE == load_params(tmp_path / "a.json")
    assert (tmp_path / "a.yaml").read_text() == hem.dump_params(BASE)


def test_executors_close_as_context_managers():
    closed = []

    class Recording(hem.SerialExecutor):
        def close(self, interrupted=False):
            closed.append(interrupted)

    with Recording() as executor:
        assert isinstance(executor, hem.Executor)
    with pytest.raises(KeyboardInterrupt):
        with Recording():
            raise KeyboardInterrupt
    assert closed == [False, True]
    assert all(issubclass(e, hem.Executor) for e in (hem.SerialExecutor, hem.PoolExecutor, hem.DaskExecutor))


@pytest.mark.slow  # the five steps of the example chain, and the pipeline to hold them against (about 12 s)
def test_the_manuals_chain_step_by_step_writes_what_the_pipeline_writes(tmp_path, monkeypatch):
    """The manual's notebook example (docs/python-api.md, the python block under "The chain step by
    step") runs, and its mount.yaml is the pipeline's after the same five steps, byte for byte."""
    import re

    text = (ROOT / "docs" / "python-api.md").read_text(encoding="utf-8")
    section = text[text.index("## The chain step by step"):]
    block = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    import shutil

    for name in ("data", "configs"):  # copies: the pipeline names its inputs by their real paths
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("*.py"))
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(block, "docs/python-api.md", "exec"), scope)
    assert scope["frame"].shape == (3, 14) and len(scope["measured"].frequency) > 10
    run = hem.pipeline("configs/example-mount.yaml", "out", plots=False)
    assert (tmp_path / "mount.yaml").read_bytes() == run.mount.read_bytes()


def test_calibrate_step_is_the_command(run, tmp_path):
    """The linear closed form, 30 % off in four parameters: the step's set is the command's, byte
    for byte, and recovers the truth within three standard errors."""
    from hem_cli.core.calibrate import FREE_KEYS, get_value
    from helpers import FREE4, TRUE, linear_measured, off, set_text

    start = tmp_path / "start.yaml"
    start.write_text(set_text(off(TRUE, FREE4)))
    m = linear_measured()
    m = type(m)(m.frequency[::4], m.amplitude[::4], m.K[::4])  # 25 points: enough for four parameters
    measured = tmp_path / "m.csv"
    measured.write_text("frequency [Hz],amplitude [mm],K_storage [N/mm],K_loss [N/mm]\n" + "".join(
        f"{f:.17g},{a * 1e3:.17g},{k.real / 1e3:.17g},{k.imag / 1e3:.17g}\n" for f, a, k in zip(m.frequency, m.amplitude, m.K)))
    out = tmp_path / "command.yaml"
    result = run(["calibrate", start, "--measured", measured, "--free", "Kr,Ap,Ii,Ri1", "--linear", "-o", out])
    assert result.exit_code == 0, result.stderr
    made = hem.steps.calibrate(load_params(start), measured=[str(measured)], free=["Kr,Ap,Ii,Ri1"], linear=True)
    written = load_params(out)
    hem.write_params(made.params, tmp_path / "step.yaml")
    assert (tmp_path / "step.yaml").read_bytes() == out.read_bytes()
    for name in FREE4:
        entry = written.entries[FREE_KEYS[name]]
        assert abs(entry.value - get_value(TRUE, name)) < 3 * entry.stderr, name
    assert made.quality.passed and made.quality.values["converged"]


def test_fe_track_step_is_the_command(run, tmp_path, monkeypatch):
    """By FE on the track's section (coarse mesh, one frequency): the step's set is the command's,
    byte for byte; Ii is at least rho L / A (the duct's plug-flow inertance, plus end corrections)."""
    pytest.importorskip("skfem")
    options = ["--at", "10Hz", "--mesh", "coarse", "--velocity", "1m/s"]
    made, written = command_and_step(run, tmp_path, monkeypatch, ["fe", "track", "configs/example-track.yaml", *options],
                                     hem.steps.fe_track, BASE, track="configs/example-track.yaml", at="10Hz",
                                     mesh="coarse", velocity="1m/s")
    fit, _ = made.detail
    q = made.quality.values
    assert written.value("inertia_track.Ii") == fit.Ii > q["I_rho_L_over_A"] > 0
    assert made.provenance["command"] == "hem fe track configs/example-track.yaml --at 10Hz --velocity 1m/s --mesh coarse"


def test_fe_chamber_step_is_the_command(run, tmp_path, monkeypatch):
    """By FE on the example spring (coarse mesh of four-node quads, two pressure steps, three
    piston steps, at a preload): the step's set is the command's, byte for byte, and so are its P-V and piston CSVs;
    C1 is the least-squares dV/dP of the FE P-V curve it wrote, the set's C2 is kept, and the wall's
    chain is the rubber chain scaled to 1/C1 (k_wj = k_j / (K_inf C1))."""
    pytest.importorskip("felupe")
    from hem_cli.tables import read_table

    pset = load_params(ROOT / "configs" / "example-design-mount.yaml")  # Treloar's Ogden fit, a rubber chain
    pv, piston = tmp_path / "pv.csv", tmp_path / "piston.csv"
    options = dict(stroke="1mm", pressure_steps=2, steps=3, mesh="coarse", order=1, preload="300N", pv_csv=str(pv),
                   piston_csv=str(piston))
    made, written = command_and_step(
        run, tmp_path, monkeypatch,
        ["fe", "chamber", "configs/example-spring.yaml", *[w for k, v in options.items()
                                                          for w in (f"--{k.replace('_', '-')}", str(v))]],
        hem.steps.fe_chamber, pset, geometry="configs/example-spring.yaml", **options, before_step=lambda: [
            (p, p.read_bytes()) for p in (pv, piston)])
    assert made.provenance["command"] == ("hem fe chamber configs/example-spring.yaml --stroke 1mm --pressure-steps 2 "
                                          f"--steps 3 --mesh coarse --order 1 --preload 300N --pv-csv {pv} --piston-csv {piston}")
    table = read_table(str(pv))
    p, v = table.get("pressure"), table.get("volume")
    assert written.value("chamber.C1") == pytest.approx(np.polyfit(p, v, 1)[0], rel=1e-9)
    assert written.value("chamber.C2") == pset.value("chamber.C2")  # a C2 this run does not measure is kept
    assert made.quality.values["C2"] == {"kept": "from the input set"}
    K_inf, k = pset.value("rubber.chain.K_inf"), np.asarray(pset.value("rubber.chain.k"))
    np.testing.assert_allclose(written.value("chamber.C1_chain.k"), k / (K_inf * written.value("chamber.C1")),
                               rtol=1e-12)
    assert made.quality.passed and made.quality.values["preload"]["force"] == 300.0
