"""The decoupler at its cage: the stop contact law, and a sweep that answers at every point.

Oracles: the reference right-hand side of lp_model (and finite differences for the kernel's
Jacobian), Radau runs, long time-marching runs of thousands of cycles, and a seeded family of
mounts the solver was not tuned on (hem_cli.synthetic.family).
"""

import dataclasses

import numpy as np
import pytest

from hem_cli.core.orbits import kernels as K
from hem_cli.core.orbits import parallel
from hem_cli.core import orbits as S
from hem_cli.core.lp_model import _contact, stop_defaults
from hem_cli.core.orbits import periodic_orbit
from hem_cli.core.sweep import STATES, simulate, sweep
from hem_cli.synthetic import RESISTANCE_CONTACT
from hem_cli.synthetic.family import family
from hem_cli.synthetic.measured import hysteretic_params

EXAMPLE = hysteretic_params()  # the example mount (hysteretic rubber): its decoupler at the stop, default constants
RESISTANCE = dataclasses.replace(EXAMPLE, decoupler=dataclasses.replace(
    EXAMPLE.decoupler, contact="resistance", **RESISTANCE_CONTACT))


def test_example_mount_has_the_stop_with_its_default_constants():
    d = EXAMPLE.decoupler
    assert d.contact == "stop" and (d.E, d.gamma) == stop_defaults(EXAMPLE.Ap, EXAMPLE.C1)
    assert d.E == pytest.approx(EXAMPLE.Ap * 1e-3 / EXAMPLE.C1 / 1e-3)


def test_stop_kernel_equals_the_reference_law_and_its_jacobian():
    """The compiled right-hand side (plate row) equals lp_model's stop law on and off the stop,
    and its Jacobian entries equal central differences."""
    d = EXAMPLE.decoupler
    mod = S.OrbitModel(EXAMPLE, np.array([10.0]), np.array([1e-3]))
    rng = np.random.default_rng(3)
    eps = 1e-3 * d.gap
    for _ in range(400):
        x = rng.uniform(-1e-3, 1e-3)
        pen = rng.choice([-1.0, 0.5, 3.0, 30.0]) * eps * rng.uniform(0.0, 1.0)  # free, smoothing, linear
        xd = rng.choice([-1.0, 1.0]) * (d.gap + pen)
        y = np.array([rng.normal(0, 3e4), rng.normal(0, 1e-4), rng.normal(0, 3e-5), xd])
        f, g = np.zeros(4), np.zeros(3)
        K.fluid_rhs(mod.par, x, 0.0, y, f, g)
        P2 = (EXAMPLE.Ap * x - EXAMPLE.C1 * y[0]) / EXAMPLE.C2
        _, Pc = _contact(d, y[3], y[2])
        ref = (y[0] - P2 - (d.Rd1 + d.Rd2 * abs(y[2])) * y[2] - Pc) / d.Id
        assert f[2] == pytest.approx(ref, rel=1e-12, abs=1e-9 * abs(ref) + 1e-12)
        for j, gi, h in ((2, 1, 1e-9), (3, 2, 1e-4 * eps)):
            up, dn = y.copy(), y.copy()
            up[j] += h
            dn[j] -= h
            fu, fd, gg = np.zeros(4), np.zeros(4), np.zeros(3)
            K.fluid_rhs(mod.par, x, 0.0, up, fu, gg)
            K.fluid_rhs(mod.par, x, 0.0, dn, fd, gg)
            fdiff = -(fu[2] - fd[2]) / (2 * h)
            assert fdiff == pytest.approx(g[gi], rel=1e-4, abs=1e-6 * abs(g[gi]) + 1e-9)


def test_stop_never_pulls_and_is_zero_inside_the_gap():
    d = EXAMPLE.decoupler
    xd = np.linspace(-1.1 * d.gap, 1.1 * d.gap, 2001)
    for Qd in (-1e-3, 0.0, 1e-3):
        _, Pc = _contact(d, xd, np.full(xd.size, Qd))
        assert np.all(Pc[np.abs(xd) <= d.gap] == 0.0)
        assert np.all(Pc * np.sign(xd) >= 0.0)  # pushes the plate back, never holds it


def lift_off_lags(h, gap):
    """Degrees from P1 - P2 turning negative with the plate on its +gap stop to the plate leaving it."""
    t, dP, xd = h.t, h.P1 - h.P2, h.xd
    lags = []
    for k in np.flatnonzero((dP[:-1] > 0) & (dP[1:] <= 0)):
        if xd[k] < gap:
            continue
        tr = t[k] + (t[k + 1] - t[k]) * dP[k] / (dP[k] - dP[k + 1])
        after = np.flatnonzero((t > tr) & (xd < gap))
        if after.size:
            j = after[0]
            tl = t[j - 1] + (t[j] - t[j - 1]) * (xd[j - 1] - gap) / (xd[j - 1] - xd[j])
            lags.append(360.0 * (tl - tr) * h.frequency)
    return np.array(lags)


def test_stop_holds_the_plate_and_releases_it_when_the_pressure_turns():
    """10 Hz, 1 mm: the plate penetrates its stop by 0.6 % of the gap (at most 2 % stated) and
    leaves it 0.2 deg after P1 - P2 reverses (critical damping: about 360 f 2 gamma / w_c,
    w_c = sqrt(E / (gap Id Ad)), 0.12 deg); the paper's resistance holds it 85 deg longer and lets
    it reach 1.2 gap."""
    d = EXAMPLE.decoupler
    h = simulate(EXAMPLE, 10.0, 1e-3, cycles=3)
    assert h.converged
    assert 0.0 < np.abs(h.xd).max() / d.gap - 1 < 0.02
    lags = lift_off_lags(h, d.gap)
    wc = np.sqrt(d.E / (d.gap * d.Id * d.Ad))
    assert lags.size == 3 and np.all(lags < 1.0)
    assert np.all(lags > 0.5 * 360 * 10.0 * 2 * d.gamma / wc)
    r = simulate(RESISTANCE, 10.0, 1e-3, cycles=3)
    assert np.all(lift_off_lags(r, d.gap) > 45.0) and np.abs(r.xd).max() > 1.15 * d.gap


def test_stop_penetration_over_a_family_of_mounts():
    """The default stop keeps the plate within 2 % of the gap beyond its cage on mounts it was
    not tuned on (seeded family, default E and gamma), at 1 mm and at 0.1 mm."""
    f = np.array([2.0, 8.0, 30.0, 50.0, 80.0, 200.0])
    X = np.array([1e-3, 1e-3, 1e-3, 1e-3, 1e-4, 1e-4])
    worst = 0.0
    for p in family(6, "stop", seed=7):
        d = dataclasses.replace(p.decoupler, E=stop_defaults(p.Ap, p.C1)[0], gamma=1.0)
        q = dataclasses.replace(p, decoupler=d)
        o = periodic_orbit(q, f, X)
        mod = o.model
        REC, _, its = parallel.record(mod.par, mod.X, mod.w, mod.Kr, mod.Br, np.ascontiguousarray(o.y0), mod.sc,
                               np.ascontiguousarray(o.TG), o.NS, 1e-12)
        assert o.converged.all() and (its >= 0).all()
        worst = max(worst, np.abs(REC[:, :, 3]).max() / d.gap - 1)
    assert 0.0 < worst < 0.02


@pytest.mark.slow
def test_stop_orbits_against_radau():
    """The plate slamming into its stop (10 Hz, 1 mm) and free (0.1 mm), against Radau (rtol 1e-8:
    |K*| within 1e-9 of an rtol 1e-10 run, far inside the test's 2e-3)."""
    from helpers import check_against_reference

    check_against_reference(EXAMPLE, [(10.0, 1e-3), (100.0, 1e-4), (40.0, 1e-4)])


def test_amplitude_dependence_is_monotonic_and_continuous():
    """10 Hz, 0.05-2 mm in steps of 10 %: all centred, Kd rises monotonically from the free plate's
    407 N/mm to the stopped plate's 856 N/mm; the steepest step (the plate starting to reach its
    stop, 0.2-0.4 mm) is 8.6 %. With the resistance law the same sweep jumps (407 -> 879 -> 593)."""
    a = np.geomspace(0.05e-3, 2e-3, 40)
    r = sweep(EXAMPLE, [10.0], a)
    kd = r.K_dyn
    assert r.converged.all() and np.all(r.state == "centred")
    assert np.all(np.diff(kd) > -1e-3 * kd[1:])  # rises, then levels off (-0.02 % at 2 mm)
    assert np.max(np.abs(np.diff(kd)) / kd[:-1]) < 0.1
    assert kd[0] / 1e3 == pytest.approx(407, abs=2) and kd[-1] / 1e3 == pytest.approx(856, abs=5)
    rr = sweep(RESISTANCE, [10.0], a[::4])
    assert np.max(np.abs(np.diff(rr.K_dyn)) / rr.K_dyn[:-1]) > 0.3


def long_march(p, f, X, cycles=3000, steps=4096, measure=50):
    """An independent reading: march `cycles` cycles from the linearised state with the plate
    0.01 gap off centre on a uniform grid, K* and mean offset over the last `measure` cycles."""
    mod = S.OrbitModel(p, np.array([f]), np.array([X]))
    y = mod.guess.copy()
    y[0, 3] += 0.01 * p.decoupler.gap
    TG, NS = S.period_grids(mod.T, np.array([steps]))
    y, _, _, ok = mod.run(np.arange(1), y, TG, NS, sens=False, reps=np.array([cycles - measure]))
    _, _, Fk, ok2 = mod.run(np.arange(1), y, TG, NS, sens=False, spec=True, reps=np.array([measure]))
    assert ok[0] and ok2[0]
    Kc, _, xm = S.kstar(Fk, False)
    return Kc[0], xm[0] / p.decoupler.gap


@pytest.mark.slow
@pytest.mark.parametrize("law, mount, f, X, state", [
    # rattling for 150 cycles, then repeating to 1e-3 (a periodic state no shooting converges to)
    ("stop", 32, 58.941034051036205, 1e-4, "centred"),
    # near a periodic state (its states repeat to 7e-5 over the last 50 cycles), not polished
    ("spring", 78, 19.182067003011254, 1e-3, "drifting"),
    # the centred orbit is unstable (multiplier 1.04) and 9 % softer than the state reached
    ("spring", 78, 119.27198113718244, 1e-4, "non-periodic"),  # after the whole test (residual 0.3)
    ("resistance", 98, 1.4906108776881208, 1e-3, "non-periodic")])  # a plate held beyond its gap
def test_marched_reading_equals_a_long_march(law, mount, f, X, state):
    """Where no stable periodic orbit is found, the sweep reports the reading of a marched test
    (error-controlled steps); it agrees with an independent 3000-cycle march on a uniform grid of
    4096 steps per period to 0.3 % in Kd and 0.2 deg (measured: 0.05 % and 0.05 deg at most), and
    so does the plate's mean position, except where the resistance law holds the plate beyond its
    gap: any held position is periodic there, and the plate keeps creeping (1.9 gap after the
    test's 200 cycles, 2.2 after 3000) with no effect on K*."""
    p = family(100, law)[mount]
    o = periodic_orbit(p, [f], [X])
    assert o.converged[0] and not o.periodic[0] and o.state[0] == state, o.notes
    Kref, offset = long_march(p, f, X)
    assert abs(abs(o.K[0]) / abs(Kref) - 1) < 3e-3
    assert abs(np.degrees(np.angle(o.K[0] / Kref))) < 0.2
    if law != "resistance":  # either side of the centre: the model is odd-symmetric
        assert abs(abs(o.offset[0]) - abs(offset)) < 0.01


@pytest.mark.slow
def test_a_stop_orbit_that_coarse_grids_call_rattling_is_resolved():
    """Stop family mount 32 at 32 Hz, 0.1 mm: on 2048 steps per period the plate rattles (the
    march's states change by more than 1e-3 per 50 cycles, so a coarse solver reports a
    non-periodic motion); on 32768 a 300-cycle march repeats to 1e-9. The sweep reports that
    orbit: centred, periodic, Floquet-stable on resolved grids, and K* equal to the resolved
    march's to 1e-4 and 0.01 deg."""
    p = family(100, "stop")[32]
    f, X = 31.997174392121167, 1e-4
    o = periodic_orbit(p, [f], [X])
    assert o.converged[0] and o.periodic[0] and o.state[0] == "centred", o.notes
    assert o.floquet_max[0] < 1 and o.steps[0] >= 16384
    mod = S.OrbitModel(p, np.array([f]), np.array([X]))
    y = mod.guess.copy()
    y[0, 3] += 0.01 * p.decoupler.gap
    change = {}
    for steps, cycles in ((2048, 300), (32768, 300)):
        TG, NS = S.period_grids(mod.T, np.array([steps]))
        ym, _, _, ok = mod.run(np.arange(1), y, TG, NS, sens=False, reps=np.array([cycles - 50]))
        yT, _, Fk, ok2 = mod.run(np.arange(1), ym, TG, NS, sens=False, spec=True, reps=np.array([50]))
        assert ok[0] and ok2[0]
        change[steps] = np.max(np.abs(yT - ym)[0, :3] / mod.sc[0, :3])
    assert change[2048] > 1e-3 and change[32768] < 1e-9
    Kref = S.kstar(Fk, False)[0][0]
    assert abs(abs(o.K[0]) / abs(Kref) - 1) < 1e-4
    assert abs(np.degrees(np.angle(o.K[0] / Kref))) < 0.01


@pytest.mark.slow
def test_a_marched_state_is_polished_to_its_orbit():
    """Spring family mount 7 at 50 Hz, 1 mm: the marched test approaches an off-centre orbit,
    which full-period shooting from its last state solves (on the grid of the error-controlled
    march's last cycle): periodic, off-centre, K* and |offset| equal to a 3000-cycle march's to
    0.1 % and 0.01 gap."""
    p = family(100, "spring")[7]
    o = periodic_orbit(p, [50.0], [1e-3])
    assert o.converged[0] and o.periodic[0] and o.state[0] == "off-centre", o.notes
    Kref, offset = long_march(p, 50.0, 1e-3)
    assert abs(abs(o.K[0]) / abs(Kref) - 1) < 1e-3
    assert abs(abs(o.offset[0]) - abs(offset)) < 0.01


ISSUE_MOUNT = dataclasses.replace(EXAMPLE, decoupler=dataclasses.replace(
    EXAMPLE.decoupler, contact="resistance", E=2e9, gamma=9.0, gap=0.4e-3))


@pytest.mark.slow
@pytest.mark.parametrize("contact", ["resistance", "stop"])
def test_the_issue_mount_sweeps_with_exit_0(contact, run, tmp_path):
    """The mount of the contact-law issue (resistance E = 2e9 N s/m^5, gamma = 9, gap 0.4 mm, the
    example's track and decoupler), 200 frequencies at 1 mm and 0.1 mm: every point answered, in
    the resistance form and with the stop (its defaults) instead. With the stop every point is
    converged (exit 0); with the resistance, at 0.1 mm the plate rattles without settling at 4
    points (16.8-17.7 Hz and 47.5 Hz: 50-cycle readings 0.4-5 % apart at the end of the test),
    which are not converged, each named with why (exit 4); every other point is converged."""
    d = ISSUE_MOUNT.decoupler
    body = (f"schema: hem.params/1\nrubber: {{Kr: {EXAMPLE.Kr!r} N/m, loss_factor: {EXAMPLE.loss_factor!r}}}\n"
            f"chamber: {{C1: {EXAMPLE.C1!r} m^5/N, C2: {EXAMPLE.C2!r} m^5/N, Ap: {EXAMPLE.Ap!r} m^2}}\n"
            f"inertia_track: {{Ii: {EXAMPLE.Ii!r} kg/m^4, Ri1: {EXAMPLE.Ri1!r} N*s/m^5, Ri2: {EXAMPLE.Ri2!r} N*s^2/m^8}}\n"
            f"decoupler:\n  Id: {d.Id!r} kg/m^4\n  Rd1: {d.Rd1!r} N*s/m^5\n  Rd2: {d.Rd2!r} N*s^2/m^8\n"
            f"  Ad: {d.Ad!r} m^2\n  gap: 0.4 mm\n  contact: {contact}\n")
    if contact == "resistance":
        body += "  E: 2e9 N*s/m^5\n  gamma: 9\n"
    path = tmp_path / "mount.yaml"
    path.write_text(body)
    out = tmp_path / "sweep.csv"
    res = run(["sweep", path, "--freq", "1:200", "--points", "200", "--amplitude", "1mm", "--amplitude", "0.1mm",
               "-o", out])
    import pandas as pd

    table = pd.read_csv(out)
    assert len(table) == 400 and set(table["state"]) <= set(STATES)
    bad = table[~table["converged"]]
    assert res.exit_code == (0 if bad.empty else 4), res.stderr
    assert len(bad) <= (0 if contact == "stop" else 8)
    for f, X in zip(bad["frequency [Hz]"], bad["amplitude [mm]"]):
        assert f"not converged at {f:g} Hz, {X:g} mm: marched test not settled after 1000 cycles" in res.stderr
    assert (table["state"] == "centred").mean() > 0.8


@pytest.mark.slow
@pytest.mark.parametrize("law", ["stop", "resistance", "spring"])
def test_family_of_mounts_is_answered_everywhere(law):
    """Four mounts per contact law from a 4-stratum Latin hypercube (every range covered to both
    ends), the pipeline's two sweeps: every point answered (a converged number and a state), no
    crash, and every periodic orbit reported Floquet-stable over the 1000-cycle test (at 3 stop
    and 6 spring points of these mounts the centred orbit is unstable, and the state a test
    reaches is another). The benchmark runs 100 mounts per law: 30000 of 30000 points."""
    f1, f2 = np.geomspace(1, 50, 50), np.geomspace(20, 200, 50)
    for p in family(4, law, seed=14):
        for f, X in ((f1, 1e-3), (f2, 1e-4)):
            r = sweep(p, f, [X])
            assert r.converged.all(), r.warnings
            assert np.all(np.isfinite(r.K_dyn)) and np.all(r.K_dyn > 0)
            assert set(r.state) <= set(STATES)
            mu = r.floquet_max[np.isfinite(r.floquet_max)]
            assert np.all(mu <= 10 ** (1 / 1000)), mu.max()


def test_a_failed_point_is_unknown_and_has_no_number():
    """A contact no grid resolves (E = 1e300 Pa): not converged, state unknown, no number (nan),
    and no residual pretending otherwise; the sweep warns per point."""
    q = dataclasses.replace(EXAMPLE, decoupler=dataclasses.replace(EXAMPLE.decoupler, E=1e300))
    r = sweep(q, [10.0], [1e-3])
    assert not r.converged[0] and r.state[0] == "unknown"
    assert np.isnan(r.K_dyn[0]) and np.isnan(r.residual[0])
    assert any("not converged at 10 Hz" in w for w in r.warnings)
