"""SYNTHETIC rig records: the time histories of a stepped-sine test marched on the LP model.

`stepped_record` marches exactly the test `core.stepped.stepped_sweep(..., check=False)` reads (from
rest, every state carried from step to step, a Maxwell-chain rubber's branch states too (its
transient force added in closed form, as `core.stepped` adds its means), x = X sin(2 pi f t) from t = 0 at each step, SDIRK2
on uniform grids of `steps_per_period` steps) and returns its samples, so that `core.rig` can be
held against the stepped sweep. Seeded Gaussian noise may be added to x and F.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.core.lp_model import LPParams, rubber_form, validate_params
from hem_cli.core.orbits import OrbitModel
from hem_cli.core.orbits import parallel
from hem_cli.core.orbits.model import STAGE_TOL
from hem_cli.core.rubber import MaxwellChain, chain_transient
from hem_cli.core.stepped import Protocol
from hem_cli.errors import InputError


@dataclass(frozen=True)
class RigRecord:
    """Samples of a SYNTHETIC rig record: t [s], x [m], F [N], and the commanded frequency [Hz]
    and amplitude [m] per row."""

    t: np.ndarray
    x: np.ndarray
    F: np.ndarray
    frequency: np.ndarray
    amplitude: np.ndarray


def stepped_record(params: LPParams, frequencies_hz, amplitude_m: float, protocol: Protocol = Protocol(), *,
                   steps_per_period: int = 512, noise_x: float = 0.0, noise_F: float = 0.0,
                   seed: int = 0) -> RigRecord:
    """The stepped test of one amplitude through `frequencies_hz` (in the protocol's direction),
    one sample per integration step (the step junctions sampled once, as the next step's start);
    noise_x [m] and noise_F [N] standard deviations of the added noise (seeded)."""
    validate_params(params)
    f = np.sort(np.asarray(frequencies_hz, float))
    if protocol.direction == "down":
        f = f[::-1]
    N = int(steps_per_period)
    mod = OrbitModel(params, f, np.full(f.size, float(amplitude_m)))
    y = np.zeros((1, mod.ny))
    if mod.d is not None:
        y[0, 3] = protocol.start_offset * mod.d.gap
    form = rubber_form(params)
    chain = form if isinstance(form, MaxwellChain) else None
    if chain is not None:  # its branch states from rest, carried from step to step
        tau, k = np.asarray(chain.tau), np.asarray(chain.k)
        u = np.zeros(tau.size)
    cycles = protocol.cycles(f)
    parts, t0 = [], 0.0
    for i in range(f.size):
        n = int(cycles[i]) * N
        tg = np.ascontiguousarray((mod.T[i] * np.arange(n + 1) / N)[None, :])
        idx = slice(i, i + 1)
        REC, Fv, its = parallel.record(mod.par, mod.X[idx], mod.w[idx], mod.Kr[idx], mod.Br[idx], y, mod.sc[idx], tg,
                                 np.array([n], np.int64), STAGE_TOL)
        if its[0] < 0:
            raise InputError(f"the march failed at {f[i]:g} Hz")
        tl = tg[0]
        Fs = Fv[0].copy()
        if chain is not None:  # the chain's force beyond its periodic steady state (`core.rubber`)
            zs = mod.X[i] / (1.0 + 1j * mod.w[i] * tau)
            Fs -= ((k * (u - zs.imag))[None, :] * np.exp(-tl[:, None] / tau[None, :])).sum(axis=1)
            _, ue = chain_transient(chain, u[None, :], mod.X[i:i + 1], mod.w[i:i + 1], [0.0], [tl[-1]], 0)
            u = ue[0]
        parts.append((t0 + tl[:-1], mod.X[i] * np.sin(mod.w[i] * tl[:-1]), Fs[:-1], np.full(n, f[i])))
        y = np.ascontiguousarray(REC[0, -1][None, :])
        t0 += tl[-1]
    t, x, F, fr = (np.concatenate(v) for v in zip(*parts))
    t, x, F, fr = (np.append(t, t0), np.append(x, 0.0), np.append(F, Fs[-1]), np.append(fr, fr[-1]))
    rng = np.random.default_rng(seed)
    x = x + noise_x * rng.standard_normal(x.size)
    F = F + noise_F * rng.standard_normal(F.size)
    return RigRecord(t, x, F, fr, np.full(t.size, float(amplitude_m)))


EXAMPLE_SEED = 20321
EXAMPLE_FREQUENCIES = (2.0, 5.0, 10.0, 20.0, 40.0)  # Hz, stepped up at 1 mm
EXAMPLE_STEPS = 128  # samples per period


def write_examples(directory) -> list:
    """data/rig_stepped.csv: the stepped test (up, dwell 20) of EXAMPLE_MOUNT at 1 mm through
    EXAMPLE_FREQUENCIES, 128 samples per period, noise 0.5 um on x and 0.5 N on F (seeded); no
    commanded columns, so `hem rig` finds the steps itself."""
    from pathlib import Path

    from hem_cli.synthetic.measured import true_params

    protocol = Protocol(dwell=20, measure=5)
    rec = stepped_record(true_params(), EXAMPLE_FREQUENCIES, 1e-3, protocol, steps_per_period=EXAMPLE_STEPS,
                         noise_x=0.5e-6, noise_F=0.5, seed=EXAMPLE_SEED)
    path = Path(directory) / "rig_stepped.csv"
    lines = [f"# SYNTHETIC rig record: hem_cli.synthetic.rig_record.stepped_record(seed={EXAMPLE_SEED}), true "
             f"EXAMPLE_MOUNT parameters, {protocol.describe()}, 1 mm at "
             f"{', '.join(f'{f:g}' for f in EXAMPLE_FREQUENCIES)} Hz, {EXAMPLE_STEPS} samples per period, "
             "noise 0.5 um on x and 0.5 N on F",
             "time [s],displacement [mm],force [N]"]
    lines += [f"{t:.9g},{x * 1e3:.6g},{F:.6g}" for t, x, F in zip(rec.t, rec.x, rec.F)]
    path.write_text("\n".join(lines) + "\n")
    return [path]


def linear_random_record(params: LPParams, *, duration_s: float = 120.0, fs_hz: float = 1000.0,
                         cutoff_hz: float = 80.0, rms_m: float = 0.4e-3, noise_F: float = 0.0,
                         seed: int = 0) -> RigRecord:
    """A random-input record of the linear model without a decoupler (Ri2 = 0; a decoupler or Ri2
    refused), marched in time independently of the closed form: the exact discretisation of its
    ODEs for an input linear between its samples (scipy.signal.cont2discrete, foh, as lsim does, on
    balanced states). x is white noise (seeded) through a second-order low-pass (cutoff_hz,
    damping 0.7) whose states are x and dx/dt, driving C1 dP1/dt = Ap dx/dt - Qi, C2 dP2/dt = Qi,
    Ii dQi/dt = P1 - P2 - Ri1 Qi, with F = Kr x + Br dx/dt + Ap P1; then scaled to rms_m (the system
    is linear) and noise_F [N] of Gaussian noise added to F. The commanded columns are nan."""
    from scipy.linalg import matrix_balance
    from scipy.signal import cont2discrete, lfilter, ss2tf

    p = params
    if (p.decoupler is not None or p.Ri2 != 0 or p.loss_factor is not None or p.cavitation is not None
            or p.chain is not None or p.wall is not None):
        raise InputError("linear_random_record: a linear set with a viscous rubber and no decoupler, Ri2, "
                         "cavitation or chamber wall")
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs_hz))
    t = np.arange(n) / fs_hz
    wc, z = 2 * np.pi * cutoff_hz, 0.7
    A = np.zeros((5, 5))
    B = np.zeros((5, 1))
    A[0, 1], A[1, 0], A[1, 1], B[1, 0] = 1.0, -wc ** 2, -2 * z * wc, wc ** 2
    A[2, 1], A[2, 4] = p.Ap / p.C1, -1 / p.C1
    A[3, 4] = 1 / p.C2
    A[4, 2], A[4, 3], A[4, 4] = 1 / p.Ii, -1 / p.Ii, -p.Ri1 / p.Ii
    C = np.zeros((2, 5))
    C[0, 0], C[1, 0], C[1, 1], C[1, 2] = 1.0, p.Kr, p.Br, p.Ap
    _, (d, _) = matrix_balance(A, permute=False, separate=True)  # states of one scale: expm stays accurate
    A, B, C = A / d[:, None] * d[None, :], B / d[:, None], C * d[None, :]
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, np.zeros((2, 1))), 1.0 / fs_hz, method="foh")
    u = rng.standard_normal(n)
    num, den = ss2tf(Ad, Bd, Cd, Dd)  # the discrete system's transfer functions, from rest
    y = np.stack([lfilter(b, den, u) for b in num], axis=1)
    scale = rms_m / np.std(y[:, 0])
    x, F = y[:, 0] * scale, y[:, 1] * scale + noise_F * rng.standard_normal(n)
    nan = np.full(n, np.nan)
    return RigRecord(t, x, F, nan, nan)
