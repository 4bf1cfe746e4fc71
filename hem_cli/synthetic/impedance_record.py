"""SYNTHETIC pressure-flow records through a frequency-dependent impedance (not measurements).

The paper's record-based method (Shangguan & Lu 2006, Figs 11-15 and Eq. 22-24) loads the upper
chamber with a random pressure, records the flow through the track, and fits I and R by least
squares. Here the flow comes from an impedance Z(w) = dp / Q (e.g. `hem fe track`'s Z(w) of the duct
plus its end corrections), so that `hem identify` on the record can be held against the constants
fitted to Z(w) directly (`hem_cli.fe.track.fit_constants`):

- dp(t) = P1 - P2 is a random-phase multisine: every FFT bin of the record inside `band` with the
  same amplitude and a seeded uniform random phase, zero outside; the record is one period, so
  there is no transient. Its amplitude distribution is Gaussian-like (a random pressure load), its
  spectrum exactly flat, so a least-squares fit of dp = I dQ/dt + R Q to the record weights every
  bin's relative error |1 - (R + i w I) / Z| equally: the weighting of `fit_constants`.
- Q_k = dp_k / Z(w_k); the lower chamber's pressure P2 = V / C2 with V_k = Q_k / (i w_k); P1 = dp + P2.
"""

from __future__ import annotations

import numpy as np

from hem_cli.synthetic.identify import FS, CleanRecord


def impedance_record(impedance, band: tuple[float, float], *, C2: float, rms: float = 20e3, fs: float = FS,
                     duration: float = 4.0, seed: int = 0, kind: str = "inertia-track") -> CleanRecord:
    """One clean periodic record. impedance : callable, frequency [Hz] array -> Z [N*s/m^5] complex;
    band [Hz]; C2 [m^5/N]; rms [Pa] of dp; fs [Hz]; duration [s] (one period)."""
    n = int(round(duration * fs))
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    inband = (freqs >= band[0]) & (freqs <= band[1]) & (freqs > 0)
    rng = np.random.default_rng(seed)
    spec = np.zeros(freqs.size, dtype=complex)
    spec[inband] = np.exp(2j * np.pi * rng.random(int(inband.sum())))
    z = np.asarray(impedance(freqs[inband]), dtype=complex)
    q_spec = np.zeros_like(spec)
    q_spec[inband] = spec[inband] / z
    v_spec = np.zeros_like(spec)
    v_spec[inband] = q_spec[inband] / (2j * np.pi * freqs[inband])
    dp = np.fft.irfft(spec, n)
    scale = rms / np.sqrt(np.mean(dp**2))
    dp, q, v = dp * scale, np.fft.irfft(q_spec, n) * scale, np.fft.irfft(v_spec, n) * scale
    p2 = v / C2
    p1 = dp + p2
    t = np.arange(n) / fs
    return CleanRecord(t, p1, p2, q, v, float(np.sqrt(np.mean(p1**2))), kind, (float(band[0]), float(band[1])))


def write_record(path, record: CleanRecord, *, header: str) -> None:
    """`time [s],p1 [kPa],p2 [kPa],q [cm^3/s]` at 9 significant digits, `# SYNTHETIC header` first."""
    cols = np.column_stack([record.t, record.p1 / 1e3, record.p2 / 1e3, record.q * 1e6])
    lines = [f"{r[0]:.9g},{r[1]:.9g},{r[2]:.9g},{r[3]:.9g}" for r in cols.tolist()]
    with open(path, "w", newline="\n") as fh:
        fh.write(f"# SYNTHETIC {header}\n")
        fh.write("time [s],p1 [kPa],p2 [kPa],q [cm^3/s]\n")
        fh.write("\n".join(lines) + "\n")


__all__ = ["impedance_record", "write_record"]
