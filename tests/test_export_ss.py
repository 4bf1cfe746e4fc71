"""`hem export ss`: vector fitting recovers the known poles of the linear model, the example
mount's fits meet the error rule and are stable and passive, the realisation with inputs
(x, dx/dt) is right (python-control's frequency response and a time-domain run), and the CLI
writes the library's models as JSON and .mat (exit 4 with the reason where the rule is missed)."""

import dataclasses
import json

import numpy as np
import pytest

from conftest import digest
from export_mounts import CHAIN, EXAMPLE, write_set
from hem_cli.core.lp_model import closed_form_stiffness
from hem_cli.core.sweep import sweep
from hem_cli.export.statespace import ERROR_RULE, fit_state_space, state_space_model


def test_linear_mount_without_decoupler_gives_its_two_poles():
    """K* = Kr + s Br + (Ap^2/C1)(1/C2 + Ri1 s + Ii s^2)/(1/C1 + 1/C2 + Ri1 s + Ii s^2): two poles,
    the roots of Ii s^2 + Ri1 s + 1/C1 + 1/C2, D = [Kr + Ap^2/C1, Br]."""
    p = dataclasses.replace(EXAMPLE, decoupler=None, Ri2=0.0)
    f = np.geomspace(1, 200, 40)
    fit = fit_state_space(f, closed_form_stiffness(p, f))
    assert fit.order == 2 and fit.meets_rule and fit.stable and fit.passive
    roots = np.roots([p.Ii, p.Ri1, 1 / p.C1 + 1 / p.C2])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(fit.A)), np.sort_complex(roots), rtol=1e-6)
    np.testing.assert_allclose(fit.D[0], [p.Kr + p.Ap ** 2 / p.C1, p.Br], rtol=1e-6)
    f_out = np.array([0.3, 700.0])  # outside the band: the model is the closed form there too
    np.testing.assert_allclose(fit.stiffness(f_out), closed_form_stiffness(p, f_out), rtol=1e-6)


@pytest.mark.parametrize("amplitude,band", [(1e-3, (2.0, 200.0)), (1e-4, (1.0, 50.0))])
def test_example_mount_fit_meets_the_rule_and_its_realisation_is_right(amplitude, band):
    import control

    fit = state_space_model(EXAMPLE, amplitude, band_hz=band)
    assert fit.meets_rule and fit.stable and fit.passive
    assert fit.kd_error <= ERROR_RULE[0] and fit.phase_error <= ERROR_RULE[1]
    assert np.all(np.linalg.eigvals(fit.A).real < 0)
    f_new = np.array([band[0] * 1.13, np.sqrt(band[0] * band[1]) * 0.93, band[1] * 0.97])  # neither fitted nor checked
    r = sweep(EXAMPLE, f_new, [amplitude])
    K = r.K_storage + 1j * r.K_loss
    Kf = fit.stiffness(f_new)
    assert np.max(np.abs(Kf / K - 1)) <= ERROR_RULE[0]
    assert np.max(np.abs(np.degrees(np.angle(Kf / K)))) <= ERROR_RULE[1]

    sys = fit.to_control()
    assert sys.ninputs == 2 and sys.noutputs == 1 and sys.nstates == fit.order
    w = 2 * np.pi * f_new
    H = np.asarray(control.frequency_response(sys, w).complex)  # (outputs, inputs, frequencies)
    np.testing.assert_allclose(H[0, 0] + 1j * w * H[0, 1], Kf, rtol=1e-9)
    # the time domain: x = X sin(wt), xdot = X w cos(wt) marched to steady state, K* = F1/X1
    fm = f_new[1]
    wm = 2 * np.pi * fm
    t = np.linspace(0, 40 / fm, 40 * 400 + 1)
    u = np.vstack([amplitude * np.sin(wm * t), amplitude * wm * np.cos(wm * t)])
    F = np.asarray(control.forced_response(sys, t, u).outputs).ravel()
    last = t >= t[-1] - 5 / fm
    tl, Fl = t[last][:-1], F[last][:-1]
    K_time = 2 * np.mean(Fl * np.exp(-1j * wm * tl)) / (-1j * amplitude)  # x1 = -j X for X sin
    np.testing.assert_allclose(K_time, fit.stiffness([fm])[0], rtol=2e-4)


def test_cli_writes_the_models_and_exits_4_across_the_plate_jump(run, tmp_path):
    from scipy.io import loadmat

    params = write_set(tmp_path / "mount.yaml", EXAMPLE)
    out, mat = tmp_path / "ss.json", tmp_path / "ss.mat"
    res = run(["export", "ss", params, "--amplitude", "0.1mm", "--band", "1:50", "-o", out, "--mat", mat])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(out.read_text())
    fit = state_space_model(EXAMPLE, 1e-4, band_hz=(1.0, 50.0))
    (model,) = doc["models"]
    np.testing.assert_allclose(model["A"], fit.A, rtol=1e-12)
    assert model["inputs"] == [{"name": "x", "unit": "m"}, {"name": "xdot", "unit": "m/s"}] and model["meets_rule"]
    m = loadmat(mat)
    np.testing.assert_allclose(m["A"], fit.A, rtol=1e-12)
    np.testing.assert_allclose(m["models"][0, 0]["D"][0, 0], fit.D, rtol=1e-12)
    assert doc["provenance"]["inputs"][0]["sha256"] == digest(params)

    # 1-200 Hz at 0.1 mm: K* jumps by ~20 % near 115 Hz, where the plate stops reaching its cage
    res = run(["export", "ss", params, "--amplitude", "0.1mm", "-o", out])
    assert res.exit_code == 4 and "jumps by" in res.stderr and "Hz" in res.stderr, res.stderr
    (model,) = json.loads(out.read_text())["models"]
    assert not model["meets_rule"] and model["stable"] and model["passive"] and model["kd_error"] > 0.01


@pytest.mark.parametrize("args,where", [
    (["--amplitude", "1"], "--amplitude"),
    (["--amplitude", "1mm", "--band", "50:10"], "--band"),
    (["--amplitude", "1mm", "--mat", "ss.txt"], "--mat"),
])
def test_bad_options_exit_3(run, tmp_path, args, where):
    params = write_set(tmp_path / "mount.yaml", EXAMPLE)
    res = run(["export", "ss", params, *args, "-o", tmp_path / "ss.json"])
    assert res.exit_code == 3 and res.stderr.startswith(f"hem: error: {where}"), res.stderr
    assert not (tmp_path / "ss.json").exists()


def test_an_input_is_never_overwritten(run, tmp_path):
    params = write_set(tmp_path / "mount.yaml", EXAMPLE)
    before = digest(params)
    res = run(["export", "ss", params, "--amplitude", "1mm", "--mat", params])
    assert res.exit_code == 3 and "an input is never overwritten" in res.stderr and digest(params) == before


def test_chain_mount_takes_the_chain_exactly_and_meets_the_rule(run, tmp_path):
    """The example mount with the 4 deg Maxwell chain at 0.1 mm over 1-50 Hz: the model's poles
    include every -1/tau_j of the chain exactly; it meets the rule, stable and passive, at
    frequencies neither fitted nor checked too; the CLI writes the library's model and exits 0."""
    fit = state_space_model(CHAIN, 1e-4, band_hz=(1.0, 50.0))
    assert fit.meets_rule and fit.stable and fit.passive
    eig = np.linalg.eigvals(fit.A)
    for tau in CHAIN.chain.tau:
        assert np.min(np.abs(eig + 1 / tau)) <= 1e-12 / tau
    f_new = np.array([1.13, 7.3, 48.0])
    r = sweep(CHAIN, f_new, [1e-4])
    K = r.K_storage + 1j * r.K_loss
    Kf = fit.stiffness(f_new)
    assert np.max(np.abs(Kf / K - 1)) <= ERROR_RULE[0] and np.max(np.abs(np.degrees(np.angle(Kf / K)))) <= ERROR_RULE[1]
    params = write_set(tmp_path / "chain.yaml", CHAIN)
    res = run(["export", "ss", params, "--amplitude", "0.1mm", "--band", "1:50", "-o", tmp_path / "ss.json"])
    assert res.exit_code == 0, res.stderr
    (model,) = json.loads((tmp_path / "ss.json").read_text())["models"]
    np.testing.assert_allclose(model["A"], fit.A, rtol=1e-9, atol=1e-9 * np.abs(fit.A).max())
    assert model["meets_rule"] and model["stable"] and model["passive"]
