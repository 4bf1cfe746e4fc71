"""The rubber's damping, hysteretic (rubber.loss_factor, the default of a loss angle) or viscous
(rubber.Br, the paper's), through every path of the LP model: closed forms of the rubber alone,
and the rubber's exact share of the nonlinear sweep, the stepped test and the time histories."""

import dataclasses
import math

import numpy as np
import pytest

from hem_cli.core.lp_model import LPParams
from hem_cli.core.stepped import Protocol, stepped_sweep
from hem_cli.core.sweep import simulate, sweep
from hem_cli.synthetic import EXAMPLE_MOUNT as M
from hem_cli.synthetic.measured import generate, hysteretic_params

ETA = M["loss_factor"]  # tan(4 deg)
BR = M["Br_viscous"]  # the viscous Br of the same 4 deg at 10 Hz
F = np.geomspace(1.0, 200.0, 12)


def rubber_alone(**rubber):
    """The example mount's rubber with a vanishing piston (Ap^2/C1 ~ 1e-8 N/m): the fluid carries no force."""
    return LPParams(Kr=M["Kr"], Ap=1e-9, C1=M["C1"], C2=M["C2"], Ii=M["Ii"], Ri1=M["Ri1"], **rubber)


def test_rubber_alone_hysteretic_has_one_loss_angle():
    """Loss factor eta: loss angle atan(eta) and Kd = Kr sqrt(1 + eta^2) at every frequency, by the
    nonlinear solver (the time-domain Br = eta Kr / w per frequency)."""
    r = sweep(rubber_alone(Br=0.0, loss_factor=ETA), F, [1e-4])
    assert r.converged.all()
    np.testing.assert_allclose(r.loss_angle, math.degrees(math.atan(ETA)), atol=1e-3)  # 4 deg
    np.testing.assert_allclose(r.K_dyn, M["Kr"] * math.sqrt(1 + ETA**2), rtol=1e-5)


def test_rubber_alone_viscous_loss_angle_grows_with_frequency():
    """Viscous Br: loss angle atan(w Br / Kr), 4 deg at 10 Hz and 54.43 deg at 200 Hz; Kd =
    Kr sqrt(1 + (w Br / Kr)^2), 1.72 Kr at 200 Hz."""
    r = sweep(rubber_alone(Br=BR), F, [1e-4])
    w = 2 * np.pi * F
    np.testing.assert_allclose(r.loss_angle, np.degrees(np.arctan(w * BR / M["Kr"])), atol=1e-3)
    np.testing.assert_allclose(r.K_dyn, M["Kr"] * np.hypot(1, w * BR / M["Kr"]), rtol=1e-5)
    at = sweep(rubber_alone(Br=BR), [10.0, 200.0], [1e-4])
    assert at.loss_angle == pytest.approx([4.0, 54.43], abs=0.01)
    assert np.all(np.diff(r.loss_angle) > 0)


@pytest.mark.parametrize("amplitude", [1e-4, 1e-3])
def test_rubber_share_of_the_nonlinear_sweep_is_exact(amplitude):
    """The example mount (decoupler at its stop, nonlinear): the fluid does not feel the rubber, so
    K*(loss factor eta) - K*(no rubber damping) = j eta Kr exactly at every point, and with the
    viscous Br the difference is j w Br."""
    truth = hysteretic_params()
    bare = sweep(dataclasses.replace(truth, loss_factor=None, Br=0.0), F, [amplitude])
    hyst = sweep(truth, F, [amplitude])
    visc = sweep(dataclasses.replace(truth, loss_factor=None, Br=BR), F, [amplitude])
    K0, Kh, Kv = (r.K_storage + 1j * r.K_loss for r in (bare, hyst, visc))
    scale = np.abs(K0)
    assert np.max(np.abs(Kh - K0 - 1j * ETA * M["Kr"]) / scale) < 2e-4
    assert np.max(np.abs(Kv - K0 - 2j * np.pi * F * BR) / scale) < 2e-4


def test_rubber_share_of_the_stepped_test_is_exact():
    """The stepped protocol marches each step at its frequency with that frequency's Br = eta Kr /
    w; K* over the measured cycles differs from the undamped rubber's by j eta Kr (to the
    protocol's step tolerance)."""
    truth = hysteretic_params()
    f = np.geomspace(20.0, 200.0, 4)
    proto = Protocol(dwell=6, measure=2)
    bare = stepped_sweep(dataclasses.replace(truth, loss_factor=None, Br=0.0), f, [1e-4], proto)
    hyst = stepped_sweep(truth, f, [1e-4], proto)
    K0, Kh = (r.K_storage + 1j * r.K_loss for r in (bare, hyst))
    assert np.max(np.abs(Kh - K0 - 1j * ETA * M["Kr"]) / np.abs(K0)) < 1e-3


def test_time_history_of_a_hysteretic_rubber():
    """`simulate`: for x = X sin(wt) the hysteretic rubber's force is Br(w) dx/dt with
    Br = eta Kr / w, on top of the undamped history; its first harmonic over the cycles is
    j eta Kr X."""
    truth = hysteretic_params()
    f, X = 150.0, 1e-4
    h = simulate(truth, f, X, cycles=2)
    h0 = simulate(dataclasses.replace(truth, loss_factor=None, Br=0.0), f, X, cycles=2)
    w = 2 * np.pi * f
    np.testing.assert_allclose(h.t, h0.t)
    xdot = X * w * np.cos(w * h.t)
    np.testing.assert_allclose(h.F - h0.F, ETA * M["Kr"] / w * xdot, atol=1e-9 * np.ptp(h.F))
    assert h.K - h0.K == pytest.approx(1j * ETA * M["Kr"], rel=1e-6)


def test_validate_names_a_br_the_loss_factor_overrides(run, tmp_path):
    """A set with both forms: `params validate` says Br is not used (lp_params takes the loss
    factor), and judges the loss factor's angle as it judges Br's."""
    from hem_cli.params import lp_params, load_params

    path = tmp_path / "both.yaml"
    path.write_text("schema: hem.params/1\nrubber: {Kr: 4e5 N/m, Br: 450 N*s/m, loss_factor: 0.2}\n"
                    "chamber: {C1: 1.6e-10 m^5/N, C2: 1.6e-7 m^5/N, Ap: 8e-3 m^2}\n"
                    "inertia_track: {Ii: 1.9e6 kg/m^4, Ri1: 1e8 N*s/m^5}\n")
    res = run(["params", "validate", path])
    assert res.exit_code == 0
    assert "rubber.Br: is not used: the rubber's damping is the hysteretic rubber.loss_factor" in res.stderr
    assert "rubber.loss_factor: gives a rubber loss angle of 11.31 deg" in res.stderr
    assert lp_params(load_params(path)).loss_factor == 0.2


def test_calibrate_frees_the_loss_factor():
    """`calibrate --free loss_factor` on the example's synthetic sweep with the hysteretic truth
    (synthetic.measured.generate, as data/measured_sweep.csv was made before the chain; 1 % noise),
    started at 0.04: recovers tan(4 deg) within 3 standard errors, the fit at the noise floor."""
    from hem_cli.core.calibrate import calibrate
    from hem_cli.core.compare import measured_sweep

    rows = generate(params=hysteretic_params())
    m = measured_sweep(rows[:, 0], rows[:, 1], K_dyn=rows[:, 2], loss_angle=rows[:, 3], source="synthetic")
    r = calibrate(dataclasses.replace(hysteretic_params(), loss_factor=0.04), m, ["loss_factor"])
    (e,) = r.estimates
    assert e.determined and abs(e.value - ETA) < 3 * e.stderr and e.stderr < 0.05 * ETA
    assert not r.far_above_noise
