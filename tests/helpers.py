"""Helpers several test modules share (a test module imports these, never another test module):
the stepped test's mounts and its plain Radau reference, the sweep's Radau reference orbit, the
FMU's sine run, the calibration's synthetic mount and sweeps, and the study's files."""

from __future__ import annotations

import shutil
from dataclasses import replace

import numpy as np
from scipy.integrate import solve_ivp

from conftest import ROOT
from hem_cli.core.calibrate import get_value, with_values
from hem_cli.core.compare import MeasuredSweep
from hem_cli.core.lp_model import Decoupler, LPParams, closed_form_stiffness, force, rhs
from hem_cli.core.orbits import periodic_orbit
from hem_cli.synthetic import EXAMPLE_MOUNT as M, RESISTANCE_CONTACT as RC

# ------------------------------------------------------------------ the stepped test (test_stepped)

STOP = Decoupler(M["Id"], M["Rd1"], M["Rd2"], M["Ad"], M["gap"], M["E"], M["gamma"], "stop")
CONTACTS = {"stop": STOP, "resistance": replace(STOP, contact="resistance", **RC),
            "spring": replace(STOP, contact="spring", E=2e5, gamma=9.0)}


def stepped_mount(contact="stop", decoupler=True):
    return LPParams(M["Kr"], 0.0, M["Ap"], M["C1"], M["C2"], M["Ii"], M["Ri1"], M["Ri2"], loss_factor=M["loss_factor"],
                    decoupler=CONTACTS[contact] if decoupler else None)


def radau_protocol(p, steps, dwell, measure, start_offset=0.0):
    """The protocol integrated plainly: Radau (rtol 1e-7) on the five states (P1, P2, Qi, Qd, xd)
    from rest, each step (f, X) from t = 0 with the states carried over; K* from the Fourier
    coefficients of F and x over the last `measure` cycles, on 2048 samples per cycle of the
    dense output."""
    y = np.zeros(5)
    y[4] = start_offset * p.decoupler.gap
    out = []
    for f, X in steps:
        w, T = 2 * np.pi * f, 1.0 / f
        sol = solve_ivp(lambda t, z: rhs(p, t, z, X, w), (0, dwell * T), y, method="Radau",
                        rtol=1e-7, atol=1e-14, dense_output=True)
        t = np.linspace((dwell - measure) * T, dwell * T, 2048 * measure + 1)
        z = sol.sol(t)
        x = X * np.sin(w * t)
        F = force(p, t, x, X * w * np.cos(w * t), z[0], z[1], z[3], z[4], omega=w)
        e = np.exp(-1j * w * t)
        out.append(np.trapezoid(F * e, t) / np.trapezoid(x * e, t))
        y = sol.y[:, -1]
    return np.array(out)

# ------------------------------------------------------------------ the sweep against Radau (test_sweep)


def reference(p, f, X, y0, cycles, rtol=1e-8):
    """Radau (rtol, atol 1e-6 rtol) from the shooting orbit's state; K* over the last cycle, drift of xd."""
    w = 2 * np.pi * f
    P1 = y0[0]
    state = [P1, -p.C1 * P1 / p.C2, y0[1]] + ([y0[2], y0[3]] if p.decoupler else [])
    T = 1 / f
    sol = solve_ivp(lambda t, y: rhs(p, t, y, X, w), (0, cycles * T), state, method="Radau",
                    rtol=rtol, atol=1e-6 * rtol, dense_output=True)
    assert sol.success
    t = (cycles - 1) * T + np.arange(4000) * T / 4000
    Y = sol.sol(t)
    x = X * np.sin(w * t)
    Qd, xd = (Y[3], Y[4]) if p.decoupler else (None, None)
    F = force(p, t, x, X * w * np.cos(w * t), Y[0], Y[1], Qd, xd, omega=w)
    e = np.exp(-1j * w * t)
    K = np.mean(F * e) / np.mean(x * e)
    end = sol.sol(cycles * T)
    return K, end, (Y[4].mean() / p.decoupler.gap if p.decoupler else np.nan)


def check_against_reference(p, pts, cycles=2):
    f = np.array([q[0] for q in pts]); X = np.array([q[1] for q in pts])
    o = periodic_orbit(p, f, X)
    assert o.converged.all(), o.notes
    for i in range(f.size):
        K, end, off = reference(p, f[i], X[i], o.y0[i], cycles)
        Ks = o.K[i]
        assert abs(abs(Ks) / abs(K) - 1) < 2e-3, (f[i], X[i], abs(Ks), abs(K))
        assert abs(np.degrees(np.angle(Ks) - np.angle(K))) < 0.1
        if p.decoupler:
            assert abs(off - o.offset[i]) < 2e-3  # the reference stays on the orbit
    return o


# ------------------------------------------------------------------ an FMU run by fmpy (test_export_fmu)


def run_sine(path, f, X, cycles, steps, **options):
    """K* = F1/X1 over the last 2 of `cycles` periods of x = X sin(2 pi f t) from rest, by fmpy's
    simulate_fmu with `steps` communication steps per period (fmpy sets the inputs at t, steps to
    t + h and reads the outputs there, before it sets the next inputs). options: simulate_fmu's
    (fmi_type="ModelExchange", solver="CVode" or "Euler", relative_tolerance, step_size)."""
    from fmpy import simulate_fmu

    w, h = 2 * np.pi * f, 1.0 / (f * steps)
    t = np.arange(cycles * steps + 1) * h
    signal = np.zeros(t.size, dtype=[("time", float), ("x", float), ("xdot", float)])
    signal["time"], signal["x"], signal["xdot"] = t, X * np.sin(w * t), X * w * np.cos(w * t)
    r = simulate_fmu(str(path), stop_time=t[-1], output_interval=h, input=signal, output=["F"],
                     record_events=False, **options)
    assert r["time"].size == t.size and np.allclose(r["time"], t, rtol=0, atol=1e-9 * t[-1])
    last = slice(t.size - 1 - 2 * steps, t.size - 1)
    return 2 * np.mean(r["F"][last] * np.exp(-1j * w * t[last])) / (-1j * X)


# ------------------------------------------------------------------ calibration (test_calibrate)

# the example mount without decoupler, with the viscous rubber of the same 4 deg at 10 Hz (so Br can
# be freed): the DESIGN closed form is its linear model
TRUE = LPParams(Kr=M["Kr"], Br=M["Br_viscous"], Ap=M["Ap"], C1=M["C1"], C2=M["C2"], Ii=M["Ii"], Ri1=M["Ri1"])
FREE4 = ["Kr", "Ap", "Ii", "Ri1"]
FREQ = np.concatenate([np.geomspace(1, 50, 50), np.geomspace(20, 200, 50)])
AMP = np.repeat([1e-3, 1e-4], 50)


def noisy(K, seed, rel=0.01):
    """1 % relative complex noise: Kd x (1 + 0.01 n1), phase + 0.01 n2 [rad]."""
    rng = np.random.default_rng(seed)
    return np.abs(K) * (1 + rel * rng.standard_normal(K.size)) * np.exp(1j * (np.angle(K) + rel * rng.standard_normal(K.size)))


def linear_measured(seed=7, params=TRUE):
    return MeasuredSweep(FREQ, AMP, noisy(closed_form_stiffness(params, FREQ, force_linear=True), seed), "synthetic")


def off(params, names, factor=1.3):
    return with_values(params, {n: get_value(params, n) * factor for n in names})


def set_text(p: LPParams) -> str:
    damping = (f"loss_factor: {{value: {p.loss_factor!r}, unit: '1'}}" if p.loss_factor is not None
               else f"Br: {{value: {p.Br!r}, unit: N*s/m}}")
    if p.chain is not None:
        c = p.chain
        damping = (f"damping: chain\n  chain:\n    K_inf: {{value: {c.K_inf!r}, unit: N/m}}\n"
                   f"    k: {{value: {list(c.k)!r}, unit: N/m}}\n    tau: {{value: {list(c.tau)!r}, unit: s}}\n"
                   f"    frequency: {{value: {c.f_ref!r}, unit: Hz}}")
    return f"""schema: hem.params/1
mount: {{name: synthetic}}
rubber:
  Kr: {{value: {p.Kr!r}, unit: N/m}}
  {damping}
chamber:
  C1: {{value: {p.C1!r}, unit: m^5/N}}
  C2: {{value: {p.C2!r}, unit: m^5/N}}
  Ap: {{value: {p.Ap * 1e4!r}, unit: cm^2}}
inertia_track:
  Ii: {{value: {p.Ii!r}, unit: kg/m^4}}
  Ri1: {{value: {p.Ri1!r}, unit: N*s/m^5}}
"""


# ------------------------------------------------------------------ studies (test_study)

MOUNT = ROOT / "tests" / "fixtures" / "study-mount.yaml"
SPEC = ROOT / "configs" / "example-spec.yaml"


def write_study(folder, body: str, name: str = "study.yaml"):
    shutil.copy(MOUNT, folder / "mount.yaml")
    path = folder / name
    path.write_text("study: hem.study/1\nbase: mount.yaml\n" + body)
    return path


SWEEPS = """sweeps:
  - {freq: "1:50", points: 8, amplitude: 1mm}
  - {freq: "20:200", points: 8, amplitude: 0.1mm}
"""
LINEAR = """sweeps:
  - {freq: "1:50", points: 15, amplitude: 1mm, linear: true}
  - {freq: "20:200", points: 15, amplitude: 0.1mm, linear: true}
"""


def results(study, rows):
    """The results table without the times (which differ from run to run)."""
    from hem_cli.study.outputs import results_frame

    return results_frame(study, rows).drop(columns=["time [s]"])


# ------------------------------------------------------------------ the example mount as a set file (test_cli_sweep)


def example_set(tmp_path):
    """The example mount's full parameter set (its true values; decoupler at the stop, defaults)."""
    from hem_cli.synthetic.measured import hysteretic_params

    p = hysteretic_params()
    d = p.decoupler
    path = tmp_path / "mount.yaml"
    path.write_text(
        f"schema: hem.params/1\nrubber: {{Kr: {p.Kr!r} N/m, loss_factor: {p.loss_factor!r}}}\n"
        f"chamber: {{C1: {p.C1!r} m^5/N, C2: {p.C2!r} m^5/N, Ap: {p.Ap!r} m^2}}\n"
        f"inertia_track: {{Ii: {p.Ii!r} kg/m^4, Ri1: {p.Ri1!r} N*s/m^5, Ri2: {p.Ri2!r} N*s^2/m^8}}\n"
        f"decoupler: {{Id: {d.Id!r} kg/m^4, Rd1: {d.Rd1!r} N*s/m^5, Rd2: {d.Rd2!r} N*s^2/m^8, Ad: {d.Ad!r} m^2, "
        f"gap: {d.gap!r} m}}\n")
    return path, p


def run_pipeline(config: str, out):
    """`hem pipeline CONFIG --out OUT` in process from the repository's root (the config's relative
    paths), as the README runs it: (click Result, out)."""
    import os

    from typer.testing import CliRunner

    from hem_cli.cli import app

    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        return CliRunner().invoke(app, ["pipeline", config, "--out", str(out)]), out
    finally:
        os.chdir(cwd)
