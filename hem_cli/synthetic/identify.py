"""SYNTHETIC data for identifying the inertia track and the free decoupler (not measurements).

Simulates the paper's numerical experiment (Shangguan & Lu 2006, sections 4.4-4.5): a band-limited
Gaussian random pressure P1(t) is applied to the upper chamber; the fluid flows through one branch
(the track, decoupler blocked; or the decoupler, track blocked) into the lower chamber of compliance C2:

    C2 dP2/dt = Q                                    P2 [Pa], Q [m^3/s] positive from chamber 1 to 2
    P1 - P2   = I dQ/dt + (R1 + R2 |Q|) Q            I [kg/m^4], R1 [N*s/m^5], R2 [N*s^2/m^8]

integrated with a fixed-step RK4 at 1/8 of the sampling interval (P1 known at the half steps), from
rest, and sampled at `fs` (5 kHz). Truth from EXAMPLE_MOUNT: Ii = 1.9084e6, Ri1 = 1.02e8,
Ri2 = 1e11; Id = 1.32e4, Rd1 = 3.8e6, Rd2 = 5e9; C2 = 1.6e-7 m^5/N.

Why these excitation levels: the quadratic term is only identifiable if it matters.
- Track, band 1-50 Hz, RMS dp 10/25/50 kPa: RMS flow about 0.6/1.3/2.2e-4 m^3/s, so Ri2 |Q| /
  Ri1 is about 0.55/1.3/2.2 at the RMS flow (printed by `level_summary`); across the
  three levels R2 matters from 'tens of percent' to dominant, which is what separates R1 from R2.
- Decoupler, band 20-200 Hz (not 1-50 Hz): the plate must stay inside its gap, |xd| = |V|/Ad <
  gap = 1 mm, i.e. |V| < 1e-6 m^3. At 1-50 Hz a flow large enough for Rd2 to matter (~1e-4 m^3/s)
  displaces tens of times that volume; at 20-200 Hz the volume is ~1/10 as large for the same flow.
  RMS dp 0.1/0.25/0.5 kPa gives Rd2 |Q| / Rd1 about 0.05/0.12/0.2 at RMS flow (peaks 3-4x) with
  max |xd| / gap below 0.6. The contact term (Rinf, Pc) is not simulated: the free plate only.
Noise: independent Gaussian, `noise` (default 1%) of each clean signal's RMS, on p1, p2 and q.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hem_cli.synthetic import EXAMPLE_MOUNT

FS = 5000.0  # Hz
DURATION = 4.0  # s
TRACK_BAND = (1.0, 50.0)  # Hz
DECOUPLER_BAND = (50.0, 500.0)  # Hz
TRACK_LEVELS = (20e3, 50e3, 100e3)  # Pa, RMS of P1
DECOUPLER_LEVELS = (500.0, 1000.0, 2000.0)  # Pa, RMS of P1
SUBSTEPS = 8


def truth(kind: str) -> dict[str, float]:
    """True (I, R1, R2) of `kind` ("inertia-track" or "decoupler") from EXAMPLE_MOUNT, SI."""
    m = EXAMPLE_MOUNT
    if kind == "inertia-track":
        return {"Ii": m["Ii"], "Ri1": m["Ri1"], "Ri2": m["Ri2"]}
    if kind == "decoupler":
        return {"Id": m["Id"], "Rd1": m["Rd1"], "Rd2": m["Rd2"]}
    raise ValueError(f"unknown kind {kind!r}")


@dataclass(frozen=True)
class CleanRecord:
    """Noise-free simulated record. t [s], p1, p2 [Pa], q [m^3/s], v = volume passed [m^3]."""

    t: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    q: np.ndarray
    v: np.ndarray
    rms_p1: float
    kind: str
    band: tuple[float, float]


def band_limited_noise(n: int, fs: float, band: tuple[float, float], rms: float, rng) -> np.ndarray:
    """Periodic Gaussian random signal, flat spectrum in `band` [Hz], zero outside, given RMS."""
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    spec = np.zeros(freqs.size, dtype=complex)
    inband = (freqs >= band[0]) & (freqs <= band[1])
    k = int(inband.sum())
    spec[inband] = rng.standard_normal(k) + 1j * rng.standard_normal(k)
    x = np.fft.irfft(spec, n)
    return x * (rms / np.sqrt(np.mean(x**2)))


def simulate(kind: str = "inertia-track", level: float | None = None, *, seed: int = 0,
             fs: float = FS, duration: float = DURATION, band: tuple[float, float] | None = None,
             pressure: np.ndarray | None = None) -> CleanRecord:
    """Simulate one clean record.

    level : float [Pa]  RMS of the random P1 (ignored when `pressure` is given)
    pressure : optional callable-free array of P1 on the fine grid of len n*2*SUBSTEPS ... (None:
        band-limited random pressure, seeded). Mainly for tests (a sine): pass `sine=(amp, freq)`
        through `simulate_sine` instead.
    """
    m = EXAMPLE_MOUNT
    tr = truth(kind)
    inertia, r1, r2 = tr.values()
    band = band or (TRACK_BAND if kind == "inertia-track" else DECOUPLER_BAND)
    n = int(round(duration * fs))
    nfine = n * 2 * SUBSTEPS  # P1 at every half RK4 step
    if pressure is None:
        rng = np.random.default_rng(seed)
        level = level if level is not None else (TRACK_LEVELS[0] if kind == "inertia-track" else DECOUPLER_LEVELS[0])
        p1f = band_limited_noise(nfine, fs * 2 * SUBSTEPS, band, level, rng)
    else:
        p1f = np.asarray(pressure, dtype=float)
        assert p1f.size == nfine
    # 30 ms cosine ramp-in so the start is not a pressure step
    nramp = int(0.03 * fs * 2 * SUBSTEPS)
    p1f[:nramp] *= 0.5 - 0.5 * np.cos(np.pi * np.arange(nramp) / nramp)
    q, v = _rk4(p1f.tolist(), 1.0 / (fs * SUBSTEPS), inertia, r1, r2, m["C2"])
    q = np.asarray(q[:: SUBSTEPS][:n])
    v = np.asarray(v[:: SUBSTEPS][:n])
    p1 = p1f[:: 2 * SUBSTEPS][:n].copy()
    t = np.arange(n) / fs
    return CleanRecord(t, p1, v / m["C2"], q, v, float(np.sqrt(np.mean(p1**2))), kind, band)


def simulate_sine(kind: str, amplitude: float, frequency: float, *, fs: float = FS,
                  duration: float = DURATION) -> CleanRecord:
    """Clean record for a single sine P1 = amplitude sin(2 pi f t) [Pa] (after the ramp-in)."""
    n = int(round(duration * fs))
    tf = np.arange(n * 2 * SUBSTEPS) / (fs * 2 * SUBSTEPS)
    return simulate(kind, fs=fs, duration=duration, pressure=amplitude * np.sin(2 * np.pi * frequency * tf))


def _rk4(p1f: list, h: float, inertia: float, r1: float, r2: float, c2: float):
    """Fixed-step RK4 of dQ/dt = (P1 - V/C2 - (R1 + R2|Q|) Q)/I, dV/dt = Q; P1 at half steps."""
    q = v = 0.0
    qs = [0.0]
    vs = [0.0]
    inv_i = 1.0 / inertia
    inv_c = 1.0 / c2
    for k in range(0, len(p1f) - 2, 2):
        pa, pb, pc = p1f[k], p1f[k + 1], p1f[k + 2]
        k1q = (pa - v * inv_c - (r1 + r2 * abs(q)) * q) * inv_i
        k1v = q
        qq = q + 0.5 * h * k1q
        k2q = (pb - (v + 0.5 * h * k1v) * inv_c - (r1 + r2 * abs(qq)) * qq) * inv_i
        k2v = qq
        qq = q + 0.5 * h * k2q
        k3q = (pb - (v + 0.5 * h * k2v) * inv_c - (r1 + r2 * abs(qq)) * qq) * inv_i
        k3v = qq
        qq = q + h * k3q
        k4q = (pc - (v + h * k3v) * inv_c - (r1 + r2 * abs(qq)) * qq) * inv_i
        k4v = qq
        q += h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        qs.append(q)
        vs.append(v)
    return qs, vs


def add_noise(clean: CleanRecord, rng, noise: float = 0.01) -> dict[str, np.ndarray]:
    """Noisy p1, p2, q, dp: independent Gaussian, `noise` x RMS of each clean signal."""
    out = {}
    for name in ("p1", "p2", "q"):
        x = getattr(clean, name)
        out[name] = x + noise * np.sqrt(np.mean(x**2)) * rng.standard_normal(x.size)
    out["dp"] = out["p1"] - out["p2"]
    return out


def clean_records(kind: str, *, seed: int = 0) -> list[CleanRecord]:
    """The three excitation levels of `kind`, each with its own seeded random pressure."""
    levels = TRACK_LEVELS if kind == "inertia-track" else DECOUPLER_LEVELS
    return [simulate(kind, lv, seed=seed + i) for i, lv in enumerate(levels)]


def level_summary(kind: str, *, seed: int = 0) -> list[dict[str, float]]:
    """Per level: RMS P1 [Pa], RMS Q [m^3/s], R2 rms(Q)/R1, max |xd|/gap (decoupler)."""
    tr = list(truth(kind).values())
    m = EXAMPLE_MOUNT
    rows = []
    for c in clean_records(kind, seed=seed):
        qr = float(np.sqrt(np.mean(c.q**2)))
        rows.append({"rms_p1": c.rms_p1, "rms_q": qr, "r2q_over_r1": tr[2] * qr / tr[1],
                     "max_xd_over_gap": float(np.max(np.abs(c.v)) / m["Ad"] / m["gap"])})
    return rows


def write_examples(directory, *, seed: int = 0, noise: float = 0.01) -> list[Path]:
    """Write track_level{1,2,3}.csv and decoupler_level{1,2,3}.csv into `directory`.

    Columns `time [s],p1 [kPa],p2 [kPa],q [cm^3/s]` (dp = p1 - p2), 6 significant digits,
    first line `# SYNTHETIC ...` with generator, seed, noise and true values.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for kind, stem in (("inertia-track", "track"), ("decoupler", "decoupler")):
        rng = np.random.default_rng(seed + 1000)
        tr = truth(kind)
        for i, c in enumerate(clean_records(kind, seed=seed)):
            noisy = add_noise(c, rng, noise)
            path = directory / f"{stem}_level{i + 1}.csv"
            head = (f"# SYNTHETIC hem_cli.synthetic.identify.write_examples(seed={seed}, noise={noise}) "
                    f"kind={kind} level={i + 1} rms_p1={c.rms_p1:g} Pa band={c.band[0]:g}-{c.band[1]:g} Hz "
                    f"fs={FS:g} Hz; truth " + " ".join(f"{k}={v:g}" for k, v in tr.items())
                    + " (SI); dp = p1 - p2, q from chamber 1 to 2\n")
            with open(path, "w", newline="\n") as fh:
                fh.write(head)
                fh.write("time [s],p1 [kPa],p2 [kPa],q [cm^3/s]\n")
                cols = np.column_stack([c.t, noisy["p1"] / 1e3, noisy["p2"] / 1e3, noisy["q"] * 1e6])
                lines = [f"{r[0]:.6f},{r[1]:.6g},{r[2]:.6g},{r[3]:.6g}" for r in cols.tolist()]
                fh.write("\n".join(lines) + "\n")
            paths.append(path)
    return paths


__all__ = ["truth", "simulate", "simulate_sine", "add_noise", "clean_records", "level_summary",
           "write_examples", "band_limited_noise", "CleanRecord"]
