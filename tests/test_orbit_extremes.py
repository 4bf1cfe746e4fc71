"""The orbit's lowest chamber pressure and the plate's time at its stop (SweepResult.P1_min,
decoupler_contact), against an independent integrator and a closed form; cavitation warnings and
flags from the CLI; Kd over amplitude through the decoupler's closing (continuous, reported)."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hem_cli.core.cavitation import ATMOSPHERE, absolute_minimum, cavitates, static_pressure
from hem_cli.core.lp_model import rhs
from hem_cli.core.orbits import periodic_orbit
from hem_cli.core.sweep import sweep
from hem_cli.synthetic.measured import hysteretic_params
from helpers import example_set


def radau_cycle(p, f, X, y0):
    """P1 and xd over one cycle marched by Radau (rtol 1e-7) from the orbit's state y0."""
    w, T = 2 * np.pi * f, 1 / f
    state = [y0[0], -p.C1 * y0[0] / p.C2, y0[1], y0[2], y0[3]]
    sol = solve_ivp(lambda t, y: rhs(p, t, y, X, w), (0, T), state, method="Radau", rtol=1e-7,
                    atol=1e-16, dense_output=True)
    assert sol.success
    Y = sol.sol(np.arange(40000) * T / 40000)
    return Y[0], Y[4]


@pytest.mark.slow
@pytest.mark.parametrize("f, X", [(10.0, 0.2e-3), (10.0, 1e-3), (30.0, 0.1e-3)])
def test_extremes_equal_an_independent_integrator(f, X):
    p = hysteretic_params()
    r = sweep(p, [f], [X])
    o = periodic_orbit(p, [f], [X])
    P1, xd = radau_cycle(p, f, X, o.y0[0])
    swing = P1.max() - P1.min()
    assert r.P1_min[0] == pytest.approx(P1.min(), abs=2e-3 * swing)
    # the fraction on the sweep's grid (512 error-adapted steps) to 1 % of the period: the plate
    # meets its stop nearly tangentially at small amplitudes
    assert r.decoupler_contact[0] == pytest.approx(np.mean(np.abs(xd) >= p.decoupler.gap), abs=1e-2)


def test_a_free_plate_has_the_linear_pressure_and_no_contact():
    """Without quadratic terms and with the plate far from its stop the model is linear: the
    lowest P1 is minus the closed-form phasor's amplitude, and the plate never reaches its stop."""
    from dataclasses import replace

    p = hysteretic_params()
    p = replace(p, Ri2=0.0, decoupler=replace(p.decoupler, Rd2=0.0))
    f, X = np.array([5.0, 20.0, 80.0]), 0.02e-3
    r = sweep(p, f, [X])
    lin = sweep(p, f, [X], linear=True)
    assert r.P1_min == pytest.approx(lin.P1_min, rel=2e-3)
    assert np.all(r.decoupler_contact == 0) and np.all(lin.decoupler_contact == 0)
    nodec = sweep(replace(p, decoupler=None), [10.0], [X])
    assert np.isnan(nodec.decoupler_contact).all() and np.isfinite(nodec.P1_min).all()


def test_static_pressure_solves_the_static_balance():
    """F0 = Ks x0 + Ap p and Ap x0 = (C1 + C2) p, solved as a linear system."""
    Ks, Ap, C1, C2, F0 = 3e5, 6e-3, 2e-10, 2e-7, 1500.0
    x0, p = np.linalg.solve([[Ks, Ap], [Ap, -(C1 + C2)]], [F0, 0.0])
    assert static_pressure(F0, Ks, Ap, C1, C2) == pytest.approx(p, rel=1e-12)
    assert absolute_minimum(-100e3, p) == pytest.approx(ATMOSPHERE + p - 100e3)
    assert list(cavitates([-50e3, -100e3, np.nan], 0.0)) == [False, True, False]


def test_cli_flags_cavitation_and_warns_once(run, tmp_path):
    path, p = example_set(tmp_path)
    out = tmp_path / "s.csv"
    res = run(["sweep", path, "--freq", "10", "--amplitude", "1mm", "--amplitude", "2mm", "-o", out])
    assert res.exit_code == 0, res.stderr
    lib = sweep(p, [10.0], [1e-3, 2e-3])
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    assert [float(r[13]) for r in rows] == pytest.approx(absolute_minimum(lib.P1_min) / 1e3, rel=1e-9)
    assert [r[14] for r in rows] == ["false", "true"]
    assert [float(r[12]) for r in rows] == pytest.approx(lib.decoupler_contact, rel=1e-9)
    assert res.stderr.count("cavitation at 1 point (10 Hz at 2 mm)") == 1
    # a vapour pressure the 1 mm point also falls below, from the set; JSON writes the flags too
    high = tmp_path / "high.yaml"
    high.write_text(path.read_text() + "fluid: {vapour_pressure: 50 kPa}\n")
    res = run(["sweep", high, "--freq", "10", "--amplitude", "1mm", "--amplitude", "2mm", "--format", "json"])
    assert res.exit_code == 0, res.stderr
    assert [d["cavitation"] for d in json.loads(res.stdout)] == [True, True]
    assert "vapour pressure 50 kPa" in res.stderr


def test_simulate_warns_below_the_vapour_pressure(run, tmp_path):
    path, _ = example_set(tmp_path)
    res = run(["simulate", path, "--freq", "10", "--amplitude", "2mm", "-o", tmp_path / "h.csv"])
    assert res.exit_code == 0 and "cavitation: the upper chamber's absolute pressure falls to" in res.stderr
    res = run(["simulate", path, "--freq", "10", "--amplitude", "1mm", "-o", tmp_path / "h.csv"])
    assert res.exit_code == 0 and "cavitation" not in res.stderr


def test_a_preload_raises_the_static_pressure(run, tmp_path):
    """mount.preload enters as the static pressure of the closed form, with rubber.Kr standing for
    Ks where the set has no Ks: the absolute minimum rises by exactly that pressure."""
    path, p = example_set(tmp_path)
    loaded = tmp_path / "loaded.yaml"
    loaded.write_text(path.read_text() + "mount: {preload: 50 kN}\n")
    cells = []
    for src in (path, loaded):
        res = run(["sweep", src, "--freq", "10", "--amplitude", "2mm", "-o", "-"])
        assert res.exit_code == 0, res.stderr
        cells.append(float(res.stdout.splitlines()[1].split(",")[13]))
    assert cells[1] - cells[0] == pytest.approx(static_pressure(50e3, p.Kr, p.Ap, p.C1, p.C2) / 1e3, abs=1e-6)


def test_kd_over_amplitude_is_continuous_through_the_decoupler_closing():
    """At 10 Hz the example mount's Kd rises steeply where the plate starts to reach its stop
    (decoupler_contact rising from 0): the largest relative step between neighbouring amplitudes
    halves when the step does (a continuous curve; a jump would not shrink), and lies where the
    contact fraction has left 0."""
    p = hysteretic_params()
    steps = {}
    for ratio in (1.10, 1.05):
        a = 0.1e-3 * ratio ** np.arange(int(np.log(5) / np.log(ratio)) + 1)
        r = sweep(p, [10.0], a)
        assert r.converged.all() and set(r.state) == {"centred"}
        dk = np.diff(r.K_dyn) / r.K_dyn[:-1]
        steps[ratio] = dk.max()
        assert np.all(np.diff(r.decoupler_contact) >= -1e-3)  # the plate stays longer at its stop
        assert r.decoupler_contact[np.argmax(dk)] > 0 and r.decoupler_contact[0] == 0
    assert 0.40 < steps[1.05] / steps[1.10] < 0.60
    assert steps[1.10] < 0.10


@pytest.mark.parametrize("entry", ["fluid: {vapour_pressure: -2 kPa}", "mount: {preload: -1 kN}"])
def test_a_negative_vapour_pressure_or_preload_is_refused(run, tmp_path, entry):
    path, _ = example_set(tmp_path)
    bad = tmp_path / "bad.yaml"
    bad.write_text(path.read_text() + entry + "\n")
    for argv in (["sweep", bad, "--freq", "10", "--amplitude", "1mm", "-o", tmp_path / "s.csv"],
                 ["simulate", bad, "--freq", "10", "--amplitude", "1mm", "-o", tmp_path / "h.csv"]):
        res = run(argv)
        assert res.exit_code == 3 and "must not be negative" in res.stderr and not (tmp_path / argv[-1].name).exists()

