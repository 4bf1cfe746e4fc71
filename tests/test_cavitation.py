"""The cavitation model (`chamber.cavitation: model`, core.cavitation): the gas-vapour bubble's law,
the swept orbits against scipy Radau on the reference equations (`lp_model.rhs`), an energy
balance over a period, its linearisation against the closed form, the pressure floor, and the CLI."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hem_cli.core import lp_model as lm
from hem_cli.core.cavitation import (ATMOSPHERE, WATER_GLYCOL_VAPOUR_PRESSURE, Cavitation, cavity_pressure,
                                     gas_release)
from hem_cli.core.sweep import simulate, sweep
from hem_cli.synthetic import EXAMPLE_MOUNT
from hem_cli.synthetic.family import family
from hem_cli.synthetic.measured import hysteretic_params

BUBBLE = Cavitation()  # the defaults: 0.1 cm^3 of gas at atmospheric, water-glycol, no preload
EXAMPLE = hysteretic_params()  # the example mount (decoupler at its stop) with its rubber hysteretic
TRACK_ONLY = replace(EXAMPLE, decoupler=None)


def test_bubble_is_the_isothermal_gas_with_vapour():
    """V_g = V_a (p_atm - p_v) / (p - p_v) (within (eps/s)^2 of it above p_v), C_g = -dV_g/dp by
    central differences, dC_g/dp likewise; positive and growing below p_v (the Newton iterates)."""
    cav = Cavitation(gas_volume=2e-7, vapour_pressure=2.3e3, static_pressure=500.0)
    p_abs = np.array([150e3, 101.825e3, 50e3, 10e3, 4e3])
    P1 = p_abs - ATMOSPHERE - cav.static_pressure
    dV, Cg, dCg = gas_release(cav, P1)
    Vg = cav.gas_volume * (ATMOSPHERE - 2.3e3) / (p_abs - 2.3e3)
    Vg0 = cav.gas_volume * (ATMOSPHERE - 2.3e3) / (ATMOSPHERE + 500.0 - 2.3e3)
    near = 3 * (cav.eps / (p_abs - 2.3e3)) ** 2  # s_eff = s (1 + eps^2/s^2) to second order
    assert np.all(np.abs(dV - (Vg - Vg0)) <= near * Vg + 1e-12 * Vg0)
    assert np.all(np.abs(Cg / (Vg / (p_abs - 2.3e3)) - 1) < np.maximum(near, 1e-9))
    assert (cav.eps / 1.7e3) ** 2 < 1e-4  # at 1.7 kPa above p_v the law is the gas's to 1e-4
    for P in (P1, np.array([-cav.s0, -cav.s0 - 50.0, -cav.s0 - 1e4])):  # at and below p_v too
        h = 1e-4 * np.maximum(cav.eps, np.abs(cav.s0 + P))
        up, dn = gas_release(cav, P + h), gas_release(cav, P - h)
        assert gas_release(cav, P)[1] == pytest.approx(-(up[0] - dn[0]) / (2 * h), rel=1e-6)
        assert gas_release(cav, P)[2] == pytest.approx((up[1] - dn[1]) / (2 * h), rel=1e-5)
        assert np.all(gas_release(cav, P)[1] > 0)


def test_small_amplitude_is_the_closed_form_with_the_bubble_compliance():
    """At 10 um the bubble is linear: the nonlinear sweep of a linear mount (Ri2 = 0) with the
    bubble equals the closed form with C1 + C_g(0), and differs from the one without it."""
    p = replace(TRACK_ONLY, Ri2=0.0, cavitation=BUBBLE)
    f = np.array([1.0, 4.0, 7.0, 12.0, 40.0, 150.0])
    r = sweep(p, f, [1e-5])
    K = lm.closed_form_stiffness(p, f, force_linear=True)
    K_rigid = lm.closed_form_stiffness(replace(p, cavitation=None), f)
    assert r.converged.all()
    assert r.K_dyn == pytest.approx(np.abs(K), rel=2e-4)
    assert r.loss_angle == pytest.approx(np.degrees(np.angle(K)), abs=0.01)
    assert np.max(np.abs(r.K_dyn / np.abs(K_rigid) - 1)) > 4e-3  # the gas (0.6 % of C1): 0.5 % in Kd at 12 Hz


def test_pressure_floor_on_the_example_mount():
    """2 mm at 10 Hz: without the model P1 falls below vacuum; with it the pressure stays above the
    vapour pressure, the chamber holds a cavity (flagged), and the mount is softer and damps less."""
    flag = sweep(EXAMPLE, [10.0], [2e-3])
    model = sweep(replace(EXAMPLE, cavitation=BUBBLE), [10.0], [2e-3])
    assert flag.P1_min[0] + ATMOSPHERE < 0
    lowest = model.P1_min[0] + ATMOSPHERE
    assert WATER_GLYCOL_VAPOUR_PRESSURE < lowest < cavity_pressure(WATER_GLYCOL_VAPOUR_PRESSURE)
    assert model.converged.all()
    assert model.K_dyn[0] < 0.98 * flag.K_dyn[0] and model.loss_angle[0] < flag.loss_angle[0] - 0.5


def _radau_period(p, f, X, h):
    """March lp_model.rhs (all five states) by Radau over one period from the history's t = 0;
    returns the relative change of the states over it and K* from its dense output."""
    w = 2 * np.pi * f
    y0 = [h.P1[0], h.P2[0], h.Qi[0]] + ([] if p.decoupler is None else [h.Qd[0], h.xd[0]])
    scale = np.array([np.ptp(h.P1), np.ptp(h.P2), np.ptp(h.Qi)] + ([] if p.decoupler is None else
                                                                 [np.ptp(h.Qd), np.ptp(h.xd)]))
    sol = solve_ivp(lambda t, y: lm.rhs(p, t, y, X, w), (0, 1 / f), y0, method="Radau", rtol=1e-10,
                    atol=1e-9 * scale, dense_output=True)
    assert sol.success
    t = np.linspace(0, 1 / f, 40001)[:-1]
    Y = sol.sol(t)
    x, xdot = X * np.sin(w * t), X * w * np.cos(w * t)
    F = lm.force(p, t, x, xdot, Y[0], Y[1], *((Y[3], Y[4]) if p.decoupler is not None else ()), omega=w)
    K = np.mean(F * np.exp(-1j * w * t)) / np.mean(x * np.exp(-1j * w * t))
    return np.abs(sol.y[:, -1] - y0) / scale, K


def test_kernel_equations_are_the_reference_ones():
    """The compiled right-hand side, its Jacobian and the force with the bubble (the example mount,
    plate free and on its stop, P1 from +100 kPa down to below the vapour pressure) against
    lp_model.rhs / force with P2 from the invariant (`lower_pressure`) and central differences."""
    from hem_cli.core.orbits import kernels as _k
    from hem_cli.core.orbits.model import OrbitModel

    p = replace(EXAMPLE, cavitation=BUBBLE)
    par = OrbitModel(p, np.array([10.0]), np.array([2e-3])).par
    rng = np.random.default_rng(28)
    x, xdot = 1.3e-3, -0.07
    for P1 in (1e5, 2e4, -5e4, -9.5e4, -BUBBLE.s0 + 300.0, -BUBBLE.s0 - 20.0):
        for xd in (0.3e-3, -1.0004e-3):
            y = np.array([P1, 2e-4 * rng.standard_normal(), 1e-4 * rng.standard_normal(), xd])
            f, g = np.zeros(4), np.zeros(8)
            _k.fluid_rhs(par, x, xdot, y, f, g)
            P2 = lm.lower_pressure(p, x, P1)
            t = np.arcsin(x / 2e-3) / (2 * np.pi * 10.0)  # x = X sin(wt), and dx/dt of that t
            ref = lm.rhs(p, t, [P1, P2, y[1], y[2], xd], 2e-3, 2 * np.pi * 10.0)
            xdot_t = 2e-3 * 2 * np.pi * 10.0 * np.cos(2 * np.pi * 10.0 * t)
            _k.fluid_rhs(par, x, xdot_t, y, f, g)
            assert f == pytest.approx(ref[[0, 2, 3, 4]], rel=1e-9, abs=1e-300)
            F = _k.force_as(par, p.Kr, 0.0, x, xdot_t, y, abs(xd) >= p.decoupler.gap)
            assert F == pytest.approx(lm.force(replace(p, loss_factor=None, Br=0.0), t, x, xdot_t, P1, P2, y[2], xd),
                                      rel=1e-12)
            h = 1e-6 * max(abs(P1 + BUBBLE.s0), 1.0)  # df0/dP1 and d(dQi/dt)/dP1: j00 and a/Ii
            fu, fd, gg = np.zeros(4), np.zeros(4), np.zeros(8)
            _k.fluid_rhs(par, x, xdot_t, y + [h, 0, 0, 0], fu, gg)
            _k.fluid_rhs(par, x, xdot_t, y - [h, 0, 0, 0], fd, gg)
            assert g[5] == pytest.approx((fu[0] - fd[0]) / (2 * h), rel=1e-5, abs=1e-12 * abs(f[0]) / h)
            assert g[4] * par[_k.P_INV_II] == pytest.approx((fu[1] - fd[1]) / (2 * h), rel=1e-5)
            assert g[3] == pytest.approx(1 / (p.C1 + gas_release(BUBBLE, P1)[1]), rel=1e-12)


@pytest.mark.parametrize("p,f,X", [(TRACK_ONLY, 8.0, 2e-3)], ids=["track-only-8Hz"])
def test_orbit_against_radau(p, f, X):
    """The swept orbit with the bubble is periodic under scipy's Radau on lp_model.rhs, and K* from
    Radau's period equals the sweep's (0.05 % in Kd, 0.02 deg)."""
    p = replace(p, cavitation=BUBBLE)
    h = simulate(p, f, X, cycles=1)
    assert h.converged and h.P1.min() + ATMOSPHERE < cavity_pressure(WATER_GLYCOL_VAPOUR_PRESSURE)
    change, K = _radau_period(p, f, X, h)
    assert change.max() < 2e-4
    Ks = sweep(p, [f], [X])
    assert abs(K) == pytest.approx(Ks.K_dyn[0], rel=5e-4)
    assert np.degrees(np.angle(K)) == pytest.approx(Ks.loss_angle[0], abs=0.02)


def test_untuned_family_mount_against_radau():
    """A seeded family mount the solver was not tuned on, without its decoupler, at 2 mm and 12 Hz,
    where it cavitates: the same Radau check."""
    p = replace(family(20, "stop")[5], decoupler=None, cavitation=BUBBLE)  # 4 kPa at 12 Hz, 1 mm (flag)
    f = 12.0
    h = simulate(p, f, 2e-3, cycles=1)
    assert h.converged and h.P1.min() + ATMOSPHERE < cavity_pressure(WATER_GLYCOL_VAPOUR_PRESSURE)
    change, K = _radau_period(p, f, 2e-3, h)
    assert change.max() < 2e-4
    assert abs(K) == pytest.approx(abs(h.K), rel=5e-4)


@pytest.mark.parametrize("f", [6.0, 10.0])
def test_energy_balance_over_a_period(f):
    """The work of the excitation over a cycle, pi X^2 Im K* (from the sweep's K*), equals the
    energy the rubber and the track's resistances dissipate, integrated over the recorded cycle
    (the bubble's isothermal law stores and returns its energy: it dissipates nothing)."""
    p = replace(TRACK_ONLY, cavitation=BUBBLE)
    X = 2e-3
    K = sweep(p, [f], [X])
    h = simulate(p, f, X, cycles=1)
    w = 2 * np.pi * f
    assert h.P1.min() + ATMOSPHERE < 30e3  # the bubble is large over part of the cycle
    Br = p.loss_factor * p.Kr / w  # the hysteretic rubber in time: Br = eta Kr / w
    xdot = X * w * np.cos(w * h.t)
    dissipated = np.trapezoid(Br * xdot ** 2 + (p.Ri1 + p.Ri2 * np.abs(h.Qi)) * h.Qi ** 2, h.t)
    work = np.pi * X * X * K.K_loss[0]
    assert dissipated == pytest.approx(work, rel=1e-4)
    assert np.trapezoid(h.F * xdot, h.t) == pytest.approx(work, rel=1e-4)


def test_stepped_protocol_reads_the_swept_orbit():
    """The stepped rig protocol (a march from rest, carried from step to step, its own dwell)
    reaches the sweep's cavitating orbits of the example mount at 2 mm: the same K*."""
    from hem_cli.core.stepped import Protocol, stepped_sweep

    p = replace(EXAMPLE, cavitation=BUBBLE)
    f = np.array([8.0, 12.0])
    st = stepped_sweep(p, f, np.array([2e-3]), Protocol(dwell=40, measure=5))
    sw = sweep(p, f, [2e-3])
    assert st.K_dyn == pytest.approx(sw.K_dyn, rel=5e-4)
    assert st.loss_angle == pytest.approx(sw.loss_angle, abs=0.05)
    assert np.all(st.P1_min + ATMOSPHERE > WATER_GLYCOL_VAPOUR_PRESSURE)


def _yaml(tmp_path, cavitation, extra=""):
    m = EXAMPLE_MOUNT
    path = tmp_path / "mount.yaml"
    path.write_text(f"""schema: hem.params/1
mount: {{name: track-only}}
rubber:
  Kr: {{value: {m['Kr']}, unit: N/m}}
  loss_factor: {{value: {m['loss_factor']}, unit: "1"}}
chamber:
  C1: {{value: {m['C1']}, unit: m^5/N}}
  C2: {{value: {m['C2']}, unit: m^5/N}}
  Ap: {{value: {m['Ap']}, unit: m^2}}
  cavitation: {cavitation}
{extra}inertia_track:
  Ii: {{value: {m['Ii']}, unit: kg/m^4}}
  Ri1: {{value: {m['Ri1']}, unit: N*s/m^5}}
  Ri2: {{value: {m['Ri2']}, unit: N*s^2/m^8}}
""")
    return path


def test_cli_sweep_with_the_model(run, tmp_path):
    """`hem sweep` on a set with chamber.cavitation: model writes the library's result; the points
    where the bubble holds a cavity are flagged and warned as modelled."""
    from hem_cli.io.sweep_csv import sweep_csv, sweep_rows
    from hem_cli.params import load_params, lp_params

    path = _yaml(tmp_path, "model", "  gas_volume: {value: 200, unit: mm^3}\n")
    out = tmp_path / "s.csv"
    r = run(["sweep", path, "--freq", "4,8,12", "--amplitude", "1mm", "--amplitude", "2mm", "-o", out])
    assert r.exit_code == 0, r.stderr
    p = lp_params(load_params(path))
    assert p.cavitation == Cavitation(gas_volume=2e-7)
    expected = sweep_csv(sweep_rows(sweep(p, [4, 8, 12], [1e-3, 2e-3]), 0.0, None, True))
    assert out.read_text() == expected
    rows = out.read_text().splitlines()[1:]
    assert [row.endswith("true") for row in rows] == [False] * 4 + [True, True]
    assert "gas-vapour bubble" in r.stderr and "modelled" in r.stderr
    flag = tmp_path / "f.csv"
    assert run(["sweep", _yaml(tmp_path, "flag"), "--freq", "4,8,12", "--amplitude", "1mm", "--amplitude", "2mm",
                "-o", flag]).exit_code == 0
    assert float(flag.read_text().splitlines()[-1].split(",")[-2]) < 0  # below vacuum: the flag only


def test_cli_simulate_history_keeps_the_floor(run, tmp_path):
    out = tmp_path / "h.csv"
    r = run(["simulate", _yaml(tmp_path, "model"), "--freq", "10", "--amplitude", "2mm", "--cycles", "1", "-o", out])
    assert r.exit_code == 0, r.stderr
    lines = [ln for ln in out.read_text().splitlines() if not ln.startswith("#")]
    col = lines[0].split(",").index("P1 [kPa]")
    P1 = np.array([float(ln.split(",")[col]) for ln in lines[1:]]) * 1e3
    h = simulate(replace(TRACK_ONLY, cavitation=BUBBLE), 10.0, 2e-3, cycles=1)
    assert P1 == pytest.approx(h.P1, rel=1e-9)
    assert P1.min() + ATMOSPHERE > WATER_GLYCOL_VAPOUR_PRESSURE
    assert "bubble" in r.stderr


@pytest.mark.parametrize("cavitation,extra,match", [
    ("bubbles", "", "'bubbles' is not allowed"),
    ("model", "  gas_volume: {value: -1, unit: mm^3}\n", "gas_volume"),
    ("model", "  gas_volume: {value: 1, unit: mm}\n", "gas_volume"),
])
def test_cli_bad_cavitation_input(run, tmp_path, cavitation, extra, match):
    path = _yaml(tmp_path, cavitation, extra)
    before = path.read_bytes()
    r = run(["sweep", path, "--freq", "10", "--amplitude", "1mm"])
    assert r.exit_code == 3, r.stderr
    assert match in r.stderr and r.stderr.startswith("hem: error:")
    assert path.read_bytes() == before


def test_cli_chamber_writes_the_cavitation_keys(run, tmp_path):
    """`hem chamber --cavitation model --gas-volume` alone merges the keys into the set it reads and
    keeps everything else; the written set gives the model its bubble."""
    from hem_cli.params import load_params, lp_params

    src = _yaml(tmp_path, "flag")
    out = tmp_path / "cav.yaml"
    r = run(["chamber", "--params", src, "--cavitation", "model", "--gas-volume", "50mm^3", "-o", out])
    assert r.exit_code == 0, r.stderr
    assert r.stderr == ""
    p, before = lp_params(load_params(out)), lp_params(load_params(src))
    assert p.cavitation == Cavitation(gas_volume=5e-8)
    assert replace(p, cavitation=None) == before
    for args, match in ((["--cavitation", "bubbles"], "not one of flag, model"),
                        (["--gas-volume", "5mm"], "--gas-volume"), (["--gas-volume", "-5mm^3"], "--gas-volume")):
        r = run(["chamber", "--params", src, *args, "-o", out])
        assert r.exit_code == 3 and match in r.stderr
    assert lp_params(load_params(out)).cavitation == Cavitation(gas_volume=5e-8)  # left as it was


@pytest.mark.parametrize("with_decoupler", [False, True], ids=["track-only", "stop"])
def test_fmu_equations_carry_the_bubble(tmp_path, with_decoupler):
    """The FMU's generated C (state V, P1 the root of C1 P1 - dV(P1) = Ap x - V) against
    lp_model.rhs and force with the bubble at seeded states from +100 kPa to the vapour pressure,
    and its analytic Jacobian against central differences of the compiled right-hand side."""
    import ctypes
    import shutil
    import subprocess

    from hem_cli.export.equations import c_source, parameters

    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    p = replace(EXAMPLE if with_decoupler else TRACK_ONLY, loss_factor=None, Br=300.0, cavitation=BUBBLE)
    d = p.decoupler
    src = tmp_path / "m.c"
    src.write_text("#include <math.h>\n" + c_source(None if d is None else d.contact, True) + """
void rhs(const double *p, double x, const double *z, double *dz) { hem_rhs(p, x, z, dz); }
void jac(const double *p, double x, const double *z, double *J) { hem_jacobian(p, x, z, J); }
void out(const double *p, double x, double xdot, const double *z, double *y) { hem_outputs(p, x, xdot, z, y); }
""")
    subprocess.run(["cc", "-shared", "-fPIC", "-O2", str(src), "-o", str(tmp_path / "m.so"), "-lm"], check=True)
    lib = ctypes.CDLL(str(tmp_path / "m.so"))
    ptr = ctypes.POINTER(ctypes.c_double)
    par = np.array([q.value for q in parameters(p)])
    n = 2 if d is None else 4

    def call(name, x, z, xdot=None, size=n):
        z, out = np.ascontiguousarray(z, float), np.zeros(size)
        args = [par.ctypes.data_as(ptr), ctypes.c_double(x)] + ([ctypes.c_double(xdot)] if xdot is not None else [])
        getattr(lib, name)(*args, z.ctypes.data_as(ptr), out.ctypes.data_as(ptr))
        return out

    rng = np.random.default_rng(28)
    for _ in range(200):
        x, xdot = rng.normal() * 1e-3, rng.normal() * 0.1
        P1 = rng.uniform(-BUBBLE.s0 + 200.0, 1e5)
        Qi, Qd = rng.normal() * 1e-4, (0.0 if d is None else rng.normal() * 1e-4)
        xd = 0.0 if d is None else d.gap * rng.uniform(-0.9, 0.9)
        V = p.Ap * x - p.C1 * P1 + gas_release(BUBBLE, P1)[0]  # the lower chamber's volume
        P2 = V / p.C2
        assert P2 == pytest.approx(lm.lower_pressure(p, x, P1), rel=1e-12)
        z = [V, Qi] + ([] if d is None else [Qd, xd])
        ref = lm.rhs(p, 0.0, [P1, P2, Qi] + ([] if d is None else [Qd, xd]), xdot, 1.0)
        got = call("rhs", x, z)
        assert got == pytest.approx(np.r_[p.C2 * ref[1], ref[2:]], rel=1e-8, abs=1e-12)
        y = call("out", x, z, xdot=xdot, size=6)
        assert y[1] == pytest.approx(P1, rel=1e-9, abs=1e-6)
        assert y[0] == pytest.approx(lm.force(p, 0.0, x, xdot, P1, P2, Qd, xd), rel=1e-9, abs=1e-6)
        J = call("jac", x, z, size=n * n).reshape(n, n)
        for j in range(n):
            h = 1e-7 * max(abs(z[j]), [1e-8, 1e-4, 1e-4, 1e-3][j])
            zp, zm = np.array(z, float), np.array(z, float)
            zp[j] += h
            zm[j] -= h
            fd = (call("rhs", x, zp) - call("rhs", x, zm)) / (2 * h)
            assert J[:, j] == pytest.approx(fd, rel=1e-4, abs=1e-6 * np.abs(fd).max() + 1e-300)


@pytest.mark.slow  # compiles an FMU and runs it through fmpy
def test_fmu_reproduces_the_cavitating_sweep(tmp_path):
    """The example mount (viscous rubber, the FMU's kind) with the bubble at 10 Hz, 2 mm, where it
    cavitates: the FMU run by fmpy from rest (200 communication steps a period, K* over the last 2
    of 12 cycles) gives the sweep's K* within 0.05 % and 0.05 deg."""
    pytest.importorskip("fmpy")
    from helpers import run_sine

    from hem_cli.export.fmu import build_fmu

    p = replace(EXAMPLE, loss_factor=None, Br=300.0, cavitation=BUBBLE)
    build_fmu(p, tmp_path / "m.fmu")
    K = run_sine(tmp_path / "m.fmu", 10.0, 2e-3, 12, 200)
    s = sweep(p, [10.0], [2e-3])
    assert s.P1_min[0] + ATMOSPHERE < cavity_pressure(WATER_GLYCOL_VAPOUR_PRESSURE)
    assert abs(K) == pytest.approx(s.K_dyn[0], rel=5e-4)
    assert np.degrees(np.angle(K)) == pytest.approx(s.loss_angle[0], abs=0.05)
