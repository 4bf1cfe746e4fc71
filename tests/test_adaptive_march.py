"""The error-controlled march of the marched tests (parallel.march_adaptive) against an independent
integrator (solve_ivp Radau on the five-state ODE), and its step sequence: a function of each
cycle's initial state, so that a march reaching a periodic orbit repeats it exactly."""

import numpy as np
import pytest

from hem_cli.core.orbits import IRREGULAR, OrbitModel, kstar
from helpers import radau_protocol, stepped_mount as mount


@pytest.mark.parametrize("contact", ["stop", "resistance", "spring"])
def test_adaptive_march_equals_radau(contact):
    """The example mount with each contact law, 20 Hz at 1 mm (the plate at its cage), 4 cycles
    from rest: K* over them within 0.05 % in Kd and 0.03 deg of Radau (rtol 1e-7), at the
    marched test's tolerance (the sweep's ktol, 1e-3) and at ten times it."""
    p = mount(contact)
    Kref = radau_protocol(p, [(20.0, 1e-3)], dwell=4, measure=4)[0]
    mod = OrbitModel(p, np.array([20.0]), np.array([1e-3]))
    errs = []
    for rtol in (1e-2, 1e-3):
        _, Fk, steps, ok = mod.run_adaptive(np.arange(1), np.zeros((1, 4)), np.array([4]), rtol,
                                            mod.T / 256)
        assert ok[0] and steps[0] > 0
        K = kstar(Fk, False)[0][0]
        errs.append((abs(abs(K) / abs(Kref) - 1), abs(np.degrees(np.angle(K / Kref)))))
        assert errs[-1][0] < 5e-4 and errs[-1][1] < 0.03


@pytest.mark.parametrize("f, X, most", [(10.0, 1e-4, 1e-14), (10.0, 1e-3, 1e-4), (20.0, 1e-3, 1e-4),
                                         (50.0, 1e-3, 1e-4), (100.0, 1e-3, 1e-4)])
def test_a_stable_orbit_repeats_to_well_below_the_irregular_threshold(f, X, most):
    """The example mount's stable centred orbits, marched 100 cycles and then 10 more at the
    marched test's tolerance (1e-3): each cycle's steps depend on its initial state alone, so
    without contact (0.1 mm) the cycles repeat to rounding; with the plate on its stop (1 mm)
    steps rejected near the impact leave a noise of 3e-6..6e-5 of the scales, well below the
    marched test's IRREGULAR (1e-3), so a stable orbit is not read as a non-periodic motion
    (at ten times the tolerance the noise reaches 2.4e-3: that tolerance would not do)."""
    mod = OrbitModel(mount("stop"), np.array([f]), np.array([X]))
    y, _, _, ok = mod.run_adaptive(np.arange(1), mod.guess, np.array([100]), 1e-3, mod.T / 256)
    y2, _, _, ok2 = mod.run_adaptive(np.arange(1), y, np.array([10]), 1e-3, mod.T / 256)
    assert ok[0] and ok2[0]
    assert np.max(np.abs(y2 - y)[:, :3] / mod.sc[:, :3]) < most < IRREGULAR


def test_the_recorded_grid_is_the_march_of_one_cycle():
    """adaptive_grids: one period's nodes, 0 to T increasing, as many steps as the march takes."""
    p = mount("stop")
    mod = OrbitModel(p, np.array([20.0, 80.0]), np.array([1e-3, 1e-4]))
    TG, NS, ok = mod.adaptive_grids(np.arange(2), mod.guess, 1e-3, mod.T / 256, 4096)
    _, _, steps, _ = mod.run_adaptive(np.arange(2), mod.guess, np.ones(2, np.int64), 1e-3, mod.T / 256)
    assert ok.all() and np.array_equal(NS, steps)
    for i in range(2):
        t = TG[i, :NS[i] + 1]
        assert t[0] == 0.0 and t[-1] == pytest.approx(mod.T[i], rel=1e-14) and np.all(np.diff(t) > 0)
    _, NS_small, ok_small = mod.adaptive_grids(np.arange(2), mod.guess, 1e-3, mod.T / 256, 8)
    assert not ok_small.any()  # more steps than the grid has room for: failed, not truncated
