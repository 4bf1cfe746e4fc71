"""Nonlinear periodic steady state: closed-form oracle, Radau reference runs, drift, bad input."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hem_cli.core.lp_model import Decoupler, LPParams, closed_form_stiffness, rhs
from hem_cli.core.orbits import OrbitOptions, periodic_orbit
from hem_cli.core.sweep import simulate, sweep
from hem_cli.errors import InputError
from hem_cli.synthetic import EXAMPLE_MOUNT as M, RESISTANCE_CONTACT as RC
from helpers import check_against_reference, reference

F30 = np.geomspace(1, 200, 30)


def mount(decoupler=True, linear=False, contact="resistance"):
    d = None
    if decoupler:
        if linear:
            d = Decoupler(M["Id"], M["Rd1"], 0.0, M["Ad"], 1.0, 0.0, RC["gamma"], "resistance")
        elif contact == "spring":
            d = Decoupler(M["Id"], M["Rd1"], M["Rd2"], M["Ad"], M["gap"], 2e5, 9.0, "spring")
        else:
            d = Decoupler(M["Id"], M["Rd1"], M["Rd2"], M["Ad"], M["gap"], RC["E"], RC["gamma"], "resistance")
    return LPParams(M["Kr"], 0.0, M["Ap"], M["C1"], M["C2"], M["Ii"], M["Ri1"],
                    0.0 if linear else M["Ri2"], loss_factor=M["loss_factor"], decoupler=d)


@pytest.mark.parametrize("decoupler", [False, True])
def test_linear_matches_closed_form(decoupler):
    p = mount(decoupler, linear=True)
    r = sweep(p, F30, [1e-3])
    K = closed_form_stiffness(p, F30)
    assert r.converged.all() and not r.centred_unstable.any()
    np.testing.assert_array_less(np.abs(r.K_dyn / np.abs(K) - 1), 1e-3)
    np.testing.assert_array_less(np.abs(r.loss_angle - np.degrees(np.angle(K))), 0.05)





@pytest.mark.slow
def test_nonlinear_resistance_against_radau():
    # cage hit at 1 mm, 10 and 30 Hz; free at 0.1 mm, 5, 20 and 100 Hz; track loss Ri2 at 200 Hz, 1 mm
    pts = [(10.0, 1e-3), (100.0, 1e-4), (200.0, 1e-3), (5.0, 1e-4), (30.0, 1e-3), (20.0, 1e-4)]
    check_against_reference(mount(), pts)


@pytest.mark.slow
def test_nonlinear_spring_against_radau():
    # (200 Hz, 1 mm) with the spring contact: centred multiplier 2.5 and no drifted orbit found,
    # reported converged=False (a known gap, see report); not in this list
    pts = [(1.0, 1e-3), (100.0, 1e-4), (150.0, 1e-4), (10.0, 1e-4), (2.0, 1e-3), (50.0, 1e-4)]
    check_against_reference(mount(contact="spring"), pts)


def test_no_decoupler_nonlinear_against_radau():
    check_against_reference(mount(decoupler=False), [(3.0, 1e-3), (150.0, 1e-3)], cycles=2)


def radau_offsets(p, f, X, state, cycles):
    """Radau rtol 1e-8 from a 5-state start; mean xd / gap over each cycle and K* of the last."""
    w = 2 * np.pi * f
    T = 1 / f
    sol = solve_ivp(lambda t, y: rhs(p, t, y, X, w), (0, cycles * T), state, method="Radau",
                    rtol=1e-8, atol=1e-16, dense_output=True)
    assert sol.success
    t = np.arange(cycles * 400) * T / 400
    xd = sol.sol(t)[4].reshape(cycles, 400).mean(axis=1) / p.decoupler.gap
    return xd


def five(p, y0):
    return [y0[0], -p.C1 * y0[0] / p.C2, y0[1], y0[2], y0[3]]


@pytest.mark.slow
def test_drifted_orbit_attracts_and_centred_one_repels():
    # 51.19 Hz, 0.1 mm: centred multiplier 1.008 (a test of 1000 cycles drifts); the reported
    # orbit sits at offset 0.63 with multiplier 0.975
    p, f, X = mount(), 51.190958453990724, 1e-4
    o = periodic_orbit(p, [f], [X])
    assert o.converged[0] and o.centred_unstable[0]
    assert 0.55 < o.offset[0] < 0.7 and o.floquet_max[0] < 0.99
    # the reported orbit is periodic for Radau, and K* agrees
    check_against_reference(p, [(f, X)], cycles=3)
    # started 0.1 gap nearer the centre, Radau returns toward the reported offset
    y = o.y0[0].copy()
    y[3] -= 0.1 * p.decoupler.gap
    off = radau_offsets(p, f, X, five(p, y), 40)
    assert o.offset[0] - 0.06 < off[-1] < o.offset[0] - 0.01
    assert off[-1] > off[5]
    # the centred orbit, perturbed by 0.05 gap, drifts away from the centre
    c = periodic_orbit(p, [f], [X], OrbitOptions(test_cycles=1.0))  # threshold 10: the centred orbit counts as stable
    assert abs(c.offset[0]) < 1e-6
    y = c.y0[0].copy()
    y[3] += 0.05 * p.decoupler.gap
    off = radau_offsets(p, f, X, five(p, y), 40)
    assert off[-1] > off[3] * 1.1


@pytest.mark.slow
def test_low_frequency_plate_held_in_cage():
    # 1.5 Hz, 1 mm: the centred orbit drifts (multiplier ~1.006 on resolved grids); the reported
    # orbit holds the plate beyond the gap (neutral multiplier 1 or just below); Radau keeps it
    p = mount()
    o = check_against_reference(p, [(1.4906108776881208, 1e-3)], cycles=3)
    assert o.centred_unstable[0] and o.offset[0] > 1.0


@pytest.fixture(scope="module")
def example_sweeps():
    """The pipeline's two sweeps on the example mount with the paper's resistance contact."""
    p = mount()
    return sweep(p, np.geomspace(1, 50, 50), [1e-3]), sweep(p, np.geomspace(20, 200, 50), [1e-4])


def test_example_pipeline_sweeps_converge_everywhere(example_sweeps):
    r1, r2 = example_sweeps
    for r in (r1, r2):
        assert r.converged.all(), r.warnings
        assert np.all(r.residual < 1e-8) and np.all(r.k_change < 1e-3)
        assert np.all(np.isfinite(r.K_dyn)) and np.all(r.K_dyn > 0)
    # the drift region at 0.1 mm: offsets vary smoothly with frequency
    off = r2.decoupler_offset[r2.centred_unstable]
    assert off.size >= 5 and np.all(np.abs(np.diff(off)) < 0.1)


def test_example_sweeps_smooth_except_at_the_drift_boundary(example_sweeps):
    # 1 mm: the plate is held beyond its gap (a neutral set) up to ~3 Hz. Each drift region is
    # one run of frequencies (the state changes once, where the centred multiplier crosses the
    # test-length threshold; no isolated centred points inside it), the held offset varies
    # slowly, and Kd and the loss angle have no zig-zag (second differences of neighbours in one
    # state): a shooting that chose each point's offset by itself would jump between held orbits
    # (by up to 3 deg of loss angle between neighbouring frequencies).
    for r, n_runs in zip(example_sweeps, (1, 2)):
        u = r.centred_unstable
        assert np.count_nonzero(np.diff(u.astype(int))) == n_runs, u.astype(int)
        same = (u[2:] == u[1:-1]) & (u[1:-1] == u[:-2])
        d2 = np.abs(np.diff(r.loss_angle, 2))[same]
        k2 = np.abs(np.diff(np.log(r.K_dyn), 2))[same]
        assert d2.max() < 1.0 and k2.max() < 0.02, (d2.max(), k2.max())
    off = example_sweeps[0].decoupler_offset[example_sweeps[0].centred_unstable]
    assert off.size >= 10 and np.all(off > 1.0) and np.all(np.abs(np.diff(off)) < 0.01)


def test_simulate_returns_the_swept_state():
    p, f, X = mount(), 51.190958453990724, 1e-4
    r = sweep(p, [f], [X])
    h = simulate(p, f, X, cycles=2)
    assert h.converged and r.converged[0]
    assert abs(h.K - (r.K_storage[0] + 1j * r.K_loss[0])) < 1e-9 * abs(h.K)
    assert h.decoupler_offset == pytest.approx(r.decoupler_offset[0], abs=1e-9)
    # the history is periodic and its mean plate position is the reported offset
    n = (h.t.size - 1) // 2
    np.testing.assert_allclose(h.xd[n:], h.xd[:n + 1], atol=1e-6 * p.decoupler.gap)
    t = h.t[:n + 1]
    assert np.trapezoid(h.xd[:n + 1], t) / (t[-1] - t[0]) / p.decoupler.gap == pytest.approx(
        r.decoupler_offset[0], abs=1e-3)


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


# ------------------------------------------------------------------ held orbits (calibration's model)

HELD_F = np.array([1.5, 2.5, 4.0, 6.0, 9.0, 15.0, 30.0])  # 1 mm: plate held, drifting, hitting its cage


def test_held_orbits_follow_the_adaptive_sweep():
    """resolve_orbits at parameters 1-2 % away from the plan's agrees with a fresh adaptive
    solution there (same branch), and its finite-difference mode agrees with the full solve to
    second order in the step."""
    import dataclasses

    from hem_cli.core.orbits import plan_orbits, resolve_orbits

    p = mount()
    X = np.full(HELD_F.size, 1e-3)
    o, plan = plan_orbits(p, HELD_F, X)
    assert o.converged.all() and (~plan.half).any() and plan.half.any()
    K0, c0, _ = resolve_orbits(p, plan)  # at the plan's own parameters: its K*
    assert c0.all()
    np.testing.assert_allclose(K0, o.K, rtol=1e-7)
    q = dataclasses.replace(p, Ii=1.02 * p.Ii, Ap=0.99 * p.Ap)
    K1, c1, new = resolve_orbits(q, plan)
    fresh = periodic_orbit(q, HELD_F, X)
    assert c1.all() and np.array_equal(fresh.centred_unstable, ~plan.half)
    # centred: grid-level (ktol) agreement; a plate held in its cage sits where the shooting left it
    # (a neutral family of orbits), which moves K* a little more
    err = np.abs(K1 / fresh.K - 1)
    np.testing.assert_array_less(err[plan.half], 2e-3)
    np.testing.assert_array_less(err, 5e-3)
    assert np.abs(K1 / K0 - 1).max() > 1e-2  # and it did move
    h = 1e-3
    r = dataclasses.replace(q, Ii=(1 + h) * q.Ii)
    Kfull, _, _ = resolve_orbits(r, new, rtol=1e-12, maxit=40)
    Knear, cn, _ = resolve_orbits(r, new, near=True)
    assert cn.all()
    np.testing.assert_array_less(np.abs((Knear - K1) / (Kfull - K1) - 1), 0.02)


def test_held_stiffness_is_smooth_across_the_gap_crossings():
    """On a fixed grid K* must be a smooth function of the parameters, also where the plate
    crosses its gap and the force switches form: equal parameter steps give equal changes."""
    import dataclasses

    from hem_cli.core.orbits import plan_orbits, resolve_orbits

    p = mount()
    f = np.array([4.0, 6.0, 9.0, 15.0])
    _, plan = plan_orbits(p, f, np.full(f.size, 1e-3))
    Ks = [resolve_orbits(dataclasses.replace(p, Ap=p.Ap * (1 + k * 1e-4)), plan, rtol=1e-12,
                         maxit=40)[0] for k in range(12)]
    dK = np.diff(np.array(Ks), axis=0)
    spread = np.abs(dK - dK.mean(axis=0)).max(axis=0) / np.abs(dK.mean(axis=0))
    # split trapezoids at the crossings: < 0.1 % (curvature); one trapezoid across: 14-50 %
    np.testing.assert_array_less(spread, 0.02)


@pytest.mark.slow
def test_unresolved_contact_is_stepped_through_and_refined():
    """A coarse grid that does not resolve the plate meeting its cage: the march from the
    linearised state does not fail (its failing steps are split into substeps), and the orbit
    refined from 64 steps per period agrees with the Radau reference."""
    from hem_cli.core import orbits as S
    from hem_cli.core.orbits.grids import uniform_grids

    p = mount()
    mod = S.OrbitModel(p, np.array([2.0, 7.77]), np.array([1e-3, 1e-3]))
    TG, NS = uniform_grids(0.5 * mod.T, 64)
    assert mod.run(np.arange(2), mod.guess, TG, NS)[3].all()
    o = periodic_orbit(p, [7.77], [1e-3], OrbitOptions(steps_per_period=64))
    assert o.converged[0] and not o.centred_unstable[0], o.notes
    K, _, _ = reference(p, 7.77, 1e-3, o.y0[0], 2)
    assert abs(abs(o.K[0]) / abs(K) - 1) < 2e-3
    assert abs(np.degrees(np.angle(o.K[0] / K))) < 0.1


def test_unconverged_points_report_the_last_iterate():
    """A point that Newton does not bring to tolerance still returns the K* of its last accepted
    iterate (finite: a least-squares fit on held orbits needs a number), and flags it."""
    import dataclasses

    from hem_cli.core.orbits import plan_orbits, resolve_orbits

    p = mount()
    X = np.full(HELD_F.size, 1e-3)
    _, plan = plan_orbits(p, HELD_F, X)
    q = dataclasses.replace(p, Ii=1.05 * p.Ii, Ri1=1.05 * p.Ri1, Ap=1.05 * p.Ap)
    Kc, cc, _ = resolve_orbits(q, plan)
    assert cc.all()
    for maxit in (1, 2):  # 1 or 2 chord steps, then 1 damped Newton step
        K, conv, _ = resolve_orbits(q, plan, maxit=maxit)
        assert not conv.all()
        assert np.isfinite(K).all()
        np.testing.assert_array_less(np.abs(K / Kc - 1), 0.05)  # a Newton step or two away


def test_continued_orbits_equal_cold_starts():
    """Along a dense sweep most centred orbits are continued from a neighbour's (state, grid);
    each agrees with the point solved alone from the linearised solution (1 mm, 3-20 Hz: the
    plate slams into its cage, so Newton from the linearised state fails on the uniform grid and
    even the seeds are continued)."""
    p = mount()
    f = np.geomspace(3.2, 20, 40)
    r = sweep(p, f, [1e-3])
    assert r.converged.all() and not r.centred_unstable.any()
    for i in (1, 6, 15, 22, 33):
        o = periodic_orbit(p, [f[i]], [1e-3])
        assert o.converged[0] and not o.centred_unstable[0]
        K = r.K_storage[i] + 1j * r.K_loss[i]
        assert abs(abs(o.K[0]) / abs(K) - 1) < 2e-3
        assert abs(np.degrees(np.angle(o.K[0] / K))) < 0.1


def test_sparse_sweep_decides_stability_on_resolved_grids():
    """Frequencies far apart are not continued from each other: at 2 Hz, 1 mm the centred orbit's
    multiplier on a uniform grid of 16384 steps per period is 1.013 (unstable), and the sweep
    says so (continued from 5 Hz, its 512-step grid had shown 0.97)."""
    from hem_cli.core import orbits as S
    from hem_cli.core.orbits.grids import uniform_grids
    from hem_cli.core.orbits.shooting import floquet, newton

    p = mount()
    mod = S.OrbitModel(p, np.array([2.0]), np.array([1e-3]))
    TG, NS = uniform_grids(0.5 * mod.T, 8192)
    _, Sm, _, conv, _ = newton(mod, np.arange(1), mod.guess, TG, NS, "half", 1e-9)
    mu = floquet(Sm, True, 4)[0]
    assert conv[0] and mu > 1.01
    r = sweep(p, [2.0, 5.0, 10.0, 20.0, 50.0], [1e-3])
    assert r.converged.all() and r.centred_unstable[0]
