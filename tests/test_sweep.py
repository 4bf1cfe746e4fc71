"""Nonlinear periodic steady state: closed-form oracle, Radau reference runs, drift, bad input."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hem_cli.core.lp_model import Decoupler, LPParams, closed_form_stiffness, force, rhs
from hem_cli.core.sweep import periodic_orbit, simulate, sweep
from hem_cli.errors import InputError
from hem_cli.synthetic import EXAMPLE_MOUNT as M

F30 = np.geomspace(1, 200, 30)


def mount(decoupler=True, linear=False, contact="resistance"):
    d = None
    if decoupler:
        if linear:
            d = Decoupler(M["Id"], M["Rd1"], 0.0, M["Ad"], 1.0, 0.0, M["gamma"])
        elif contact == "spring":
            d = Decoupler(M["Id"], M["Rd1"], M["Rd2"], M["Ad"], M["gap"], 2e5, 9.0, "spring")
        else:
            d = Decoupler(M["Id"], M["Rd1"], M["Rd2"], M["Ad"], M["gap"], M["E"], M["gamma"])
    return LPParams(M["Kr"], M["Br"], M["Ap"], M["C1"], M["C2"], M["Ii"], M["Ri1"],
                    0.0 if linear else M["Ri2"], decoupler=d)


@pytest.mark.parametrize("decoupler", [False, True])
def test_linear_matches_closed_form(decoupler):
    p = mount(decoupler, linear=True)
    r = sweep(p, F30, [1e-3])
    K = closed_form_stiffness(p, F30)
    assert r.converged.all() and not r.centred_unstable.any()
    np.testing.assert_array_less(np.abs(r.K_dyn / np.abs(K) - 1), 1e-3)
    np.testing.assert_array_less(np.abs(r.loss_angle - np.degrees(np.angle(K))), 0.05)


def reference(p, f, X, y0, cycles):
    """Radau rtol 1e-10 from the shooting orbit's state; K* over the last cycle, drift of xd."""
    w = 2 * np.pi * f
    P1 = y0[0]
    state = [P1, -p.C1 * P1 / p.C2, y0[1]] + ([y0[2], y0[3]] if p.decoupler else [])
    T = 1 / f
    sol = solve_ivp(lambda t, y: rhs(p, t, y, X, w), (0, cycles * T), state, method="Radau",
                    rtol=1e-10, atol=1e-16, dense_output=True)
    assert sol.success
    t = (cycles - 1) * T + np.arange(4000) * T / 4000
    Y = sol.sol(t)
    x = X * np.sin(w * t)
    Qd, xd = (Y[3], Y[4]) if p.decoupler else (None, None)
    F = force(p, t, x, X * w * np.cos(w * t), Y[0], Y[1], Qd, xd)
    e = np.exp(-1j * w * t)
    K = np.mean(F * e) / np.mean(x * e)
    end = sol.sol(cycles * T)
    return K, end, (Y[4].mean() / p.decoupler.gap if p.decoupler else np.nan)


def check_against_reference(p, pts, cycles=2):
    f = np.array([q[0] for q in pts]); X = np.array([q[1] for q in pts])
    o = periodic_orbit(p, f, X)
    assert o["converged"].all(), o["notes"]
    for i in range(f.size):
        K, end, off = reference(p, f[i], X[i], o["y0"][i], cycles)
        Ks = o["K"][i]
        assert abs(abs(Ks) / abs(K) - 1) < 2e-3, (f[i], X[i], abs(Ks), abs(K))
        assert abs(np.degrees(np.angle(Ks) - np.angle(K))) < 0.1
        if p.decoupler:
            assert abs(off - o["offset"][i]) < 2e-3  # the reference stays on the orbit
    return o


def test_nonlinear_resistance_against_radau():
    # cage hit at 1 mm, 1 Hz (drifted); free at 0.1 mm, 100 Hz; track loss Ri2 at 200 Hz, 1 mm;
    # drifted plate at 0.1 mm, 10 Hz and 1 mm, 2 Hz; 0.1 mm, 50 Hz
    # cage hit at 1 mm, 10 and 30 Hz; free at 0.1 mm, 5, 20 and 100 Hz; track loss Ri2 at 200 Hz, 1 mm
    pts = [(10.0, 1e-3), (100.0, 1e-4), (200.0, 1e-3), (5.0, 1e-4), (30.0, 1e-3), (20.0, 1e-4)]
    check_against_reference(mount(), pts)


def test_nonlinear_spring_against_radau():
    # (200 Hz, 1 mm) with the spring contact: centred multiplier 2.5 and no drifted orbit found,
    # reported converged=False (a known gap, see report); not in this list
    pts = [(1.0, 1e-3), (100.0, 1e-4), (150.0, 1e-4), (10.0, 1e-4), (2.0, 1e-3), (50.0, 1e-4)]
    check_against_reference(mount(contact="spring"), pts)


def test_no_decoupler_nonlinear_against_radau():
    check_against_reference(mount(decoupler=False), [(3.0, 1e-3), (150.0, 1e-3)], cycles=2)


def test_unresolved_point_is_reported_not_crashed():
    # 49.6 Hz, 0.1 mm: the centred orbit drifts (multiplier ~1.008; a Radau run from 0.02 gap
    # reaches offset 0.6 in 400 cycles); the drifted orbit is not yet found: it must be reported
    r = sweep(mount(), [49.6016], [1e-4])
    assert r.centred_unstable[0] and r.floquet_max[0] > 1.005
    assert not r.converged[0] and "49.6016 Hz" in r.warnings[0]


@pytest.mark.parametrize("f, a, word", [([0.0], [1e-3], "frequency"), ([10.0], [-1e-3], "amplitude"),
                                        ([np.nan], [1e-3], "frequency"), ([10.0], [0.0], "amplitude")])
def test_bad_input(f, a, word):
    with pytest.raises(InputError, match=word):
        sweep(mount(), f, a)


def test_bad_params_named():
    p = mount()
    bad = LPParams(p.Kr, p.Br, p.Ap, -p.C1, p.C2, p.Ii, p.Ri1)
    with pytest.raises(InputError, match="C1"):
        sweep(bad, [10.0], [1e-3])
