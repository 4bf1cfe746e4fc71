"""The chamber wall's Maxwell chain (chamber.C1_chain) in the nonlinear LP model and its exports:
the nonlinear sweep of linear mounts against the closed form with the complex C1; the kernels'
periodic orbit and the stepped test from rest against Radau on the equations written out here
(the wall's branch pressures sigma_j as states, independently of lp_model and the kernels); the
FMU's generated C against lp_model.rhs and the FMU in fmpy against the stepped test; the
state-space model stable, passive and within its rule; `hem fe chamber` deriving the chain from
the rubber's."""

import ctypes
import math
import subprocess
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import ROOT
from export_mounts import CHAIN, write_set
from hem_cli.core import lp_model as lm
from hem_cli.core.orbits import periodic_orbit
from hem_cli.core.rubber import fit_loss_angle
from hem_cli.core.stepped import Protocol, stepped_sweep
from hem_cli.core.sweep import sweep
from hem_cli.core.wall import WallChain, chain_stiffness, scaled_chain
from hem_cli.synthetic.measured import true_params

TRUE = true_params()  # the example mount: 4 deg rubber chain, the stop's decoupler, Ri2, Rd2
RUBBER = lm.rubber_form(TRUE)
WALL = scaled_chain(TRUE.C1, RUBBER.K_inf, RUBBER.k, RUBBER.tau)  # the wall of the rubber's spectrum
LINEAR = replace(TRUE, Ri2=0.0, decoupler=None, wall=WALL)
LINEAR_FREE_PLATE = replace(LINEAR, decoupler=replace(TRUE.decoupler, Rd2=0.0, E=0.0, contact="resistance", gap=1.0))
# nonlinear, a viscous rubber (3.5 deg at 10 Hz): the track's Ri2 (TRACK, no decoupler), and the plate's
# Rd2 and spring contact too (SPRING)
_VISCOUS = replace(TRUE, chain=None, Br=math.tan(math.radians(3.5)) * TRUE.Kr / (2 * math.pi * 10.0), wall=WALL)
TRACK = replace(_VISCOUS, decoupler=None)
SPRING = replace(_VISCOUS, decoupler=replace(TRUE.decoupler, contact="spring", E=2e5, gamma=9.0))


@pytest.mark.parametrize("p", [LINEAR, LINEAR_FREE_PLATE], ids=["track", "free-plate"])
def test_nonlinear_sweep_of_a_linear_mount_is_the_closed_form(p):
    """Through the orbit solver (the wall's branches as states) the linear mount's K* is the closed
    form's with C1 = 1 / K_w*(w) within the sweep's 0.2 % (measured: 1e-5), where the wall
    changes K* by up to 40 % from the static C1."""
    f = np.array([1.0, 8.0, 14.0, 60.0, 200.0])
    r = sweep(p, f, [1e-4])
    K = r.K_storage + 1j * r.K_loss
    Kc = lm.closed_form_stiffness(p, f)
    assert np.all(r.converged)
    assert np.max(np.abs(K / Kc - 1)) < 2e-3 and np.max(np.abs(np.degrees(np.angle(K / Kc)))) < 0.05
    K_static = lm.closed_form_stiffness(replace(p, wall=None), f)
    assert np.max(np.abs(Kc / K_static - 1)) > 0.1  # the wall shows


def _rhs(p, X, w):
    """dy/dt of the LP model with the wall chain, y = (P1, P2, Qi, Qd, xd, sigma_1..) (Qd, xd zero
    without a decoupler), the spring contact, a viscous rubber: written out from DESIGN 4.2 and
    core.wall's docstring. Vectorised (y of shape (n,) or (n, m)) for solve_ivp."""
    d, k, tau = p.decoupler, np.asarray(p.wall.k)[:, None], np.asarray(p.wall.tau)[:, None]

    def f(t, y):
        y = np.asarray(y, float)
        Y = y.reshape(y.shape[0], -1)
        P1, P2, Qi, Qd, xd = Y[:5]
        sig = Y[5:]
        dP = P1 - P2
        xdot = X * w * np.cos(w * t)
        Qw = p.Ap * xdot - Qi - Qd  # the wall's volume rate
        if d is None:
            dQd = dxd = 0.0 * Qd
        else:
            Pc = d.E * np.sign(xd) * np.abs(xd / d.gap) ** d.gamma
            dQd, dxd = (dP - (d.Rd1 + d.Rd2 * np.abs(Qd)) * Qd - Pc) / d.Id, Qd / d.Ad
        fluid = [(1 / p.C1 + k.sum()) * Qw - np.sum(sig / tau, axis=0), (Qi + Qd) / p.C2,
                 (dP - (p.Ri1 + p.Ri2 * np.abs(Qi)) * Qi) / p.Ii, dQd, dxd]
        return np.vstack(fluid + [k * Qw - sig / tau]).reshape(y.shape)
    return f


def _force(p, t, X, w, Y):
    d = p.decoupler
    x, xdot = X * np.sin(w * t), X * w * np.cos(w * t)
    P1, P2, Qd, xd = Y[0], Y[1], Y[3], Y[4]
    rubber = p.Kr * x + p.Br * xdot
    if d is None:
        return rubber + p.Ap * P1
    free = rubber + (p.Ap - d.Ad) * (P1 - P2) + p.Ap * P2 + d.Ad * (d.Rd1 + d.Rd2 * np.abs(Qd)) * Qd
    return np.where(np.abs(xd) < d.gap, free, rubber + p.Ap * P1)


def _kernel_to_full(p, y):
    """(P1, Qi, Qd, xd, sigma..) of the kernels -> (P1, P2, Qi, Qd, xd, sigma..), P2 from the
    invariant C1 (P1 - sum sigma) + C2 P2 = Ap x at t = 0 (x = 0)."""
    return np.concatenate([[y[0], -p.C1 * (y[0] - y[4:].sum()) / p.C2], y[1:]])


def test_kernel_orbit_is_a_periodic_solution_of_radau_on_the_written_equations():
    """The nonlinear mount (the track's Ri2) at 12 Hz, 1 mm: Radau from the
    solver's orbit at t = 0 comes back after a period (1e-5 of each state's scale, P1's for the
    branch pressures), and K* over
    that period is the solver's (its ktol 1e-3: measured 4e-6)."""
    p, f, X = TRACK, 12.0, 1e-3
    w = 2 * np.pi * f
    o = periodic_orbit(p, [f], [X])
    assert o.converged[0] and o.y0.shape[1] == 4 + len(WALL.k)
    y0 = _kernel_to_full(p, o.y0[0])
    scale = np.concatenate([[np.abs(y0[:2]).max()] * 2, o.model.sc[0, 1:4], [o.model.sc[0, 0]] * len(WALL.k)])
    sol = solve_ivp(_rhs(p, X, w), (0, 1 / f), y0, method="Radau", rtol=1e-9, atol=1e-10 * scale, dense_output=True,
                    vectorized=True)
    assert np.max(np.abs(sol.y[:, -1] - y0) / scale) < 1e-5
    t = np.linspace(0, 1 / f, 8001)[:-1]
    F = _force(p, t, X, w, sol.sol(t))
    x = X * np.sin(w * t)
    K = np.mean(F * np.exp(-1j * w * t)) / np.mean(x * np.exp(-1j * w * t))
    assert abs(K / o.K[0] - 1) < 1e-3
    assert abs(o.K[0] / periodic_orbit(replace(p, wall=None), [f], [X]).K[0] - 1) > 0.05  # the wall shows
    assert abs(o.K[0] / lm.closed_form_stiffness(p, [f], force_linear=True)[0] - 1) > 0.02  # and the nonlinearity


def test_stepped_test_from_rest_is_radau_from_rest():
    """`stepped_sweep` of one step (6 cycles at 12 Hz, 1 mm, K* over the last 2; the track's Ri2)
    starts the wall's branches from rest: Radau from rest on the written equations gives its K*
    (0.1 %, 0.05 deg; measured 1e-7, 2e-5 deg)."""
    p, f, X, cycles = TRACK, 12.0, 1e-3, 6
    w = 2 * np.pi * f
    r = stepped_sweep(p, [f], [X], Protocol(dwell=cycles, measure=2))
    n = 5 + len(WALL.k)
    T = 1 / f
    sol = solve_ivp(_rhs(p, X, w), (0, cycles * T), np.zeros(n), method="Radau", rtol=1e-7, vectorized=True,
                    atol=np.r_[1e-4, 1e-4, 1e-12, 1e-12, 1e-12, np.full(n - 5, 1e-4)], dense_output=True)
    t = np.linspace((cycles - 2) * T, cycles * T, 8001)[:-1]
    F = _force(p, t, X, w, sol.sol(t))
    x = X * np.sin(w * t)
    K = np.mean(F * np.exp(-1j * w * t)) / np.mean(x * np.exp(-1j * w * t))
    K_rig = r.K_storage[0] + 1j * r.K_loss[0]
    assert abs(abs(K_rig) / abs(K) - 1) < 1e-3 and abs(np.degrees(np.angle(K_rig / K))) < 0.05
    static = stepped_sweep(replace(p, wall=None), [f], [X], Protocol(dwell=cycles, measure=2))
    assert abs(static.K_dyn[0] / abs(K) - 1) > 0.05  # the wall shows


def test_simulate_history_keeps_the_invariant_with_the_wall():
    """`simulate`'s P2 is the invariant's with the branch pressures: C2 dP2/dt = Qi + Qd along the
    history (central differences, 1e-3 of the flow's peak)."""
    from hem_cli.core.sweep import simulate

    h = simulate(LINEAR, 10.0, 1e-3, cycles=1, points_per_cycle=512)
    dt = np.diff(h.t)
    lhs = TRUE.C2 * np.diff(h.P2) / dt
    rhs = 0.5 * ((h.Qi + h.Qd)[1:] + (h.Qi + h.Qd)[:-1])
    assert np.max(np.abs(lhs - rhs)) < 1e-3 * np.abs(h.Qi).max()


_GEOMETRY = str(ROOT / "configs" / "example-spring.yaml")
_FE_SET = ("schema: hem.params/1\nmount: {name: fe-wall}\nrubber:\n  ogden:\n    convention: ogden\n"
           "    mu: {value: [6.3e5, 1.2e3, -1.0e4], unit: Pa}\n    alpha: {value: [1.3, 5.0, -2.0], unit: '1'}\n")
_FE_FAST = ["--mesh", "coarse", "--pressure-steps", "2", "--steps", "3", "--stroke", "1mm"]
WALL_CHAIN = replace(CHAIN, wall=scaled_chain(CHAIN.C1, CHAIN.chain.K_inf, CHAIN.chain.k, CHAIN.chain.tau))


def _write_wall_set(path, p):
    """`export_mounts.write_set` of p with its chamber.C1_chain."""
    text = write_set(path, p).read_text()
    chamber = f"chamber: {{C1: {p.C1!r} m^5/N, C2: {p.C2!r} m^5/N, Ap: {p.Ap!r} m^2}}\n"
    wall = (f"chamber:\n  C1: {p.C1!r} m^5/N\n  C2: {p.C2!r} m^5/N\n  Ap: {p.Ap!r} m^2\n  C1_chain:\n"
            f"    k: {{value: {list(p.wall.k)!r}, unit: N/m^5}}\n    tau: {{value: {list(p.wall.tau)!r}, unit: s}}\n")
    assert chamber in text
    path.write_text(text.replace(chamber, wall))
    return path


@pytest.mark.slow  # sympy renders and cc compiles the equations (about 3 s)
def test_generated_c_with_the_wall_equals_the_model(tmp_path):
    """The FMU's equations (states V, Qi, Qd, xd, w_j; P1 = V_w / C1 + sum kw_j (V_w - w_j)) at 300
    seeded states against lp_model.rhs in its states (P1, P2, Qi, Qd, xd, sigma_j = kw_j (V_w - w_j)):
    the flows' and plate's rates, and dw_j/dt = dV_w/dt - (d sigma_j/dt) / kw_j (1e-12 relative);
    P1 and P2 among the outputs."""
    pytest.importorskip("sympy")
    from hem_cli.export.equations import c_source, parameters

    p = replace(SPRING, wall=WallChain(k=(0.3 / TRUE.C1, 0.2 / TRUE.C1), tau=(1e-2, 1e-3)))
    src = tmp_path / "model.c"
    src.write_text("#include <math.h>\n" + c_source("spring", False, 0, 2) + """
void rhs(const double *p, double x, const double *z, double *dz) { hem_rhs(p, x, z, dz); }
void out(const double *p, double x, double xdot, const double *z, double *y) { hem_outputs(p, x, xdot, z, y); }
""")
    subprocess.run(["cc", "-shared", "-fPIC", "-O2", str(src), "-o", str(tmp_path / "model.so"), "-lm"], check=True)
    lib = ctypes.CDLL(str(tmp_path / "model.so"))
    ptr = ctypes.POINTER(ctypes.c_double)
    names = [q.name for q in parameters(p)]
    assert names[-4:] == ["kw1", "kw2", "tauw1", "tauw2"]
    par = np.array([q.value for q in parameters(p)])
    k, tau, d = np.asarray(p.wall.k), np.asarray(p.wall.tau), p.decoupler
    rng = np.random.default_rng(28)
    worst = 0.0
    for _ in range(300):
        x, xdot = rng.normal() * 1e-3, rng.normal() * 0.1
        V, Qi, Qd, xd = rng.normal() * 1e-7, rng.normal() * 1e-4, rng.normal() * 1e-4, d.gap * rng.uniform(-1.1, 1.1)
        wv = p.Ap * x - V + rng.normal(size=2) * 1e-7
        Vw = p.Ap * x - V
        sig = k * (Vw - wv)
        P1, P2 = Vw / p.C1 + sig.sum(), V / p.C2
        z = np.array([V, Qi, Qd, xd, *wv])
        dz, y = np.zeros(6), np.zeros(6)
        lib.rhs(par.ctypes.data_as(ptr), ctypes.c_double(x), z.ctypes.data_as(ptr), dz.ctypes.data_as(ptr))
        lib.out(par.ctypes.data_as(ptr), ctypes.c_double(x), ctypes.c_double(xdot), z.ctypes.data_as(ptr),
                y.ctypes.data_as(ptr))
        ref = lm.rhs(p, 0.0, [P1, P2, Qi, Qd, xd, *sig], xdot, 1.0)  # xdot = X w cos(0)
        want = np.r_[p.C2 * ref[1], ref[2:5], (p.Ap * xdot - Qi - Qd) - ref[5:] / k]
        worst = max(worst, np.max(np.abs(dz - want) / (np.abs(want) + 1e-9 * np.abs(want).max())))
        assert y[1] == pytest.approx(P1, rel=1e-12, abs=1e-9) and y[2] == pytest.approx(P2, rel=1e-12, abs=1e-9)
    assert worst < 1e-9


@pytest.mark.slow  # compiles an FMU of 24 states and runs it through fmpy (about 15 s)
def test_fmu_with_the_wall_reproduces_the_stepped_test(run, tmp_path):
    """The example mount with its rubber chain and the wall of the rubber's spectrum: `hem export fmu`
    exits 0 (the wall's constants kw_j, tauw_j after the rubber chain's), and fmpy from rest (200
    communication steps a period) gives the K* of `hem sweep --protocol stepped` of the same run
    (dwell = the FMU's cycles, measure 2; both from rest, so the slow branches' transient is in
    both) within 0.5 % and 0.2 deg at 10 and 100 Hz, 1 mm (measured: 2e-4, 0.02 deg)."""
    pytest.importorskip("fmpy")
    from fmpy import read_model_description
    from helpers import run_sine

    params = _write_wall_set(tmp_path / "wall.yaml", WALL_CHAIN)
    path = tmp_path / "mount.fmu"
    res = run(["export", "fmu", params, "-o", path])
    assert res.exit_code == 0, res.stderr
    pars = [v.name for v in read_model_description(str(path)).modelVariables if v.causality == "parameter"]
    assert pars[pars.index("tau10") + 1:-1] == [f"kw{j}" for j in range(1, 11)] + [f"tauw{j}" for j in range(1, 11)]
    for f, cycles in {10.0: 4, 100.0: 6}.items():
        K = run_sine(str(path), f, 1e-3, cycles, 200)
        rig = stepped_sweep(WALL_CHAIN, [f], [1e-3], Protocol(dwell=cycles, measure=2))
        K_rig = rig.K_storage[0] + 1j * rig.K_loss[0]
        assert abs(abs(K) / abs(K_rig) - 1) < 5e-3 and abs(np.degrees(np.angle(K / K_rig))) < 0.2, f
        static = stepped_sweep(CHAIN, [f], [1e-3], Protocol(dwell=cycles, measure=2))
        assert abs(static.K_dyn[0] / abs(K_rig) - 1) > 0.02  # the wall shows


@pytest.mark.slow  # a sweep of 159 points and the vector fits (about 3 s)
def test_state_space_with_the_wall_is_stable_passive_and_keeps_the_rubber_poles():
    """The mount with both chains at 0.1 mm over 1-50 Hz: the rubber chain's poles -1/tau_j exactly,
    the rest (the fluid with the wall) fitted; the model meets its 1 % / 0.5 deg rule, stable and
    passive, also at frequencies neither fitted nor checked."""
    from hem_cli.export.statespace import ERROR_RULE, state_space_model

    fit = state_space_model(WALL_CHAIN, 1e-4, band_hz=(1.0, 50.0))
    assert fit.meets_rule and fit.stable and fit.passive
    eig = np.linalg.eigvals(fit.A)
    for tau in CHAIN.chain.tau:
        assert np.min(np.abs(eig + 1 / tau)) <= 1e-12 / tau
    f_new = np.array([1.13, 7.3, 48.0])
    r = sweep(WALL_CHAIN, f_new, [1e-4])
    K = r.K_storage + 1j * r.K_loss
    Kf = fit.stiffness(f_new)
    assert np.max(np.abs(Kf / K - 1)) <= ERROR_RULE[0] and np.max(np.abs(np.degrees(np.angle(Kf / K)))) <= ERROR_RULE[1]


@pytest.mark.slow  # two FE runs of the example spring (coarse mesh), about 7 s
def test_fe_chamber_derives_the_wall_chain_from_the_rubber_chain(run, tmp_path):
    """`hem fe chamber` on a set whose rubber is a Maxwell chain writes chamber.C1_chain =
    core.wall.scaled_chain of that chain at the FE C1 (provenance saying so): the wall's loss angle
    the rubber's at every frequency; --static-wall keeps the static C1 and drops that chain."""
    pytest.importorskip("felupe")
    from hem_cli.params import load_params

    c = CHAIN.chain
    src = tmp_path / "in.yaml"
    src.write_text(_FE_SET + f"  Kr: {CHAIN.Kr!r} N/m\n  damping: chain\n  chain:\n    K_inf: {c.K_inf!r} N/m\n"
                   f"    k: {{value: {list(c.k)!r}, unit: N/m}}\n    tau: {{value: {list(c.tau)!r}, unit: s}}\n"
                   f"    frequency: {c.f_ref!r} Hz\n")
    out = tmp_path / "wall.yaml"
    res = run(["fe", "chamber", _GEOMETRY, "--params", src, *_FE_FAST, "-o", out])
    assert res.exit_code == 0, res.stderr
    pset = load_params(out)
    C1 = pset.value("chamber.C1")
    want = scaled_chain(C1, c.K_inf, c.k, c.tau)
    got = WallChain(pset.value("chamber.C1_chain.k"), pset.value("chamber.C1_chain.tau"))
    np.testing.assert_allclose(got.k, want.k, rtol=1e-12)
    np.testing.assert_allclose(got.tau, c.tau, rtol=1e-12)
    w = 2 * np.pi * np.geomspace(0.1, 1000, 9)
    assert np.angle(chain_stiffness(C1, got, w)) == pytest.approx(np.angle(c.K(w)), abs=1e-9)
    record = pset.provenance[pset.entries["chamber.C1_chain.k"].provenance]
    assert "scaled_chain" in record["method"] and "chamber.C1_chain" in record["uncertainty"]
    static = tmp_path / "static.yaml"
    res = run(["fe", "chamber", _GEOMETRY, "--params", out, *_FE_FAST, "--static-wall", "-o", static])
    assert res.exit_code == 0, res.stderr
    s = load_params(static)
    assert not s.has("chamber.C1_chain.k") and s.value("chamber.C1") == pytest.approx(C1, rel=1e-12)


def test_fe_chamber_wall_of_a_rubber_without_a_chain(run, tmp_path):
    """A viscous rubber: the static C1 by default, said (`wall_spectrum`); --wall-chain exits 3
    before any FE run, naming the option, and writes nothing."""
    from hem_cli.steps.fe_compliance import wall_spectrum
    from hem_cli.params import parse_params_text

    text = _FE_SET + "  Kr: 4e5 N/m\n  Br: 300 N*s/m\n"
    chain, note, remove = wall_spectrum(parse_params_text(text), None)
    assert chain is None and "static C1" in note and "viscous" in note and remove == []
    viscous = tmp_path / "viscous.yaml"
    viscous.write_text(text)
    res = run(["fe", "chamber", _GEOMETRY, "--params", viscous, *_FE_FAST, "--wall-chain", "-o", tmp_path / "w.yaml"])
    assert res.exit_code == 3 and "--wall-chain" in res.stderr and "viscous" in res.stderr
    assert not (tmp_path / "w.yaml").exists()


@pytest.mark.slow  # a calibration: sweeps and re-solves of 12 points (about 5 s)
def test_calibrate_a_mount_with_the_wall():
    """The example mount with the wall chain, its sweep at 1 and 0.1 mm with 0.5 % seeded noise:
    calibrate --free Ii,Ri1 from 10 % and 20 % off recovers both within 3 standard errors (the
    orbit plans and their re-solves carry the wall's states)."""
    from hem_cli.core.calibrate import calibrate
    from hem_cli.core.compare import MeasuredSweep

    truth = WALL_CHAIN
    f = np.geomspace(3.0, 40.0, 6)
    r = sweep(truth, f, [1e-3, 1e-4])
    rng = np.random.default_rng(28)
    noise = (rng.normal(size=r.frequency.size) + 1j * rng.normal(size=r.frequency.size)) / np.sqrt(2)
    m = MeasuredSweep(r.frequency, r.amplitude, (r.K_storage + 1j * r.K_loss) * (1 + 0.005 * noise), "synthetic")
    res = calibrate(replace(truth, Ii=1.1 * truth.Ii, Ri1=0.8 * truth.Ri1), m, ["Ii", "Ri1"])
    got = {e.name: e for e in res.estimates}
    for name in ("Ii", "Ri1"):
        assert abs(got[name].value - getattr(truth, name)) < 3 * got[name].stderr, name
        assert got[name].stderr < 0.05 * getattr(truth, name)
