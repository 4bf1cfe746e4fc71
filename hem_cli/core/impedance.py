"""The impedance Z(f) = dP/Q of a branch over frequency: from a record and from an identified model.

`identify` fits dp(t) = I dQ/dt + (R1 + R2 |Q|) Q + c in the time domain; what an engineer reads
the fit by is the impedance over frequency. Both curves come from one estimator, the H1 transfer
function over Welch-averaged cross-spectra (Hann-windowed segments, 50 % overlap, each segment's
mean removed) of the record's own flow q:

    measured:  Z(f) = S_q,dp(f) / S_qq(f)
    model:     Z(f) = I S_q,dq/dt(f) / S_qq(f) + R1 + R2 S_q,|q|q(f) / S_qq(f)

The model line is the fitted model's dp put through the same estimator (the offset c has no
cross-spectrum at f > 0), so it includes the quadratic loss as the record's flow sees it (its
equivalent linear part R2 S_q,|q|q / S_qq, which grows with the excitation level), and the
estimator's own bias is the same in both lines: where they part, the model misses the data. The
windowed derivative is taken without differentiating the noisy flow: the transform of w dq/dt is
j w X - FFT(w' q) per segment (X the transform of w q, w' the window's time derivative), so
S_q,dq/dt = j w S_qq minus a window term of a few percent that both lines share (for 7 one-second
segments of a 1-50 Hz flow, the model line of a linear branch is within 5 % of its closed form
j w I + R1 below 10 Hz, about 1 % above, and the measured line within 0.3 % rms of the model line).

Units: Z in Pa s/m^3 = N s/m^5, frequency in Hz. The phase of Z is that of dp against q (90 deg for
a pure inertance, 0 for a resistance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError

__all__ = ["ImpedanceSpectrum", "impedance_spectrum"]

MAX_SEGMENTS = 128  # Welch segments averaged; a longer record is read over its first 128 segments
MAX_LINES = 500  # spectral lines up to the band's top (the resolution is at least f_max / 500)
MIN_SEGMENTS = 4  # the resolution is at most 4 / duration (a 4 s record: 1 Hz)
RELATIVE_FLOOR = 1e-3  # lines where S_qq is below this fraction of its maximum carry no flow
MIN_COHERENCE = 0.9  # below, a line is dominated by noise or by leakage from the band's edge


@dataclass(frozen=True)
class ImpedanceSpectrum:
    """Z(f) of one record's branch, measured and modelled by one estimator (module docstring).

    frequency : [Hz] the spectral lines in the band (0 < f <= max_frequency, S_qq above
        RELATIVE_FLOOR of its maximum).
    measured, model : complex [N s/m^5] Z at those lines.
    coherence : [-] ordinary coherence of q and dp (1 where dp is linear in q and noise-free).
    coherent : coherence >= MIN_COHERENCE (the lines where the measured Z is worth reading;
        below, noise or leakage from the band's edge dominates).
    resolution : [Hz] line spacing; segments : Welch segments averaged.
    rms_error : rms of |Z_measured / Z_model - 1| over the coherent lines [-] (NaN if none).
    source : the record's name.
    """

    frequency: np.ndarray
    measured: np.ndarray
    model: np.ndarray
    coherence: np.ndarray
    coherent: np.ndarray
    resolution: float
    segments: int
    rms_error: float
    source: str = "<data>"

    def to_frame(self):
        import pandas as pd

        return pd.DataFrame({
            "frequency [Hz]": self.frequency,
            "Z_measured [N*s/m^5]": np.abs(self.measured), "phase_measured [deg]": np.degrees(np.angle(self.measured)),
            "Z_model [N*s/m^5]": np.abs(self.model), "phase_model [deg]": np.degrees(np.angle(self.model)),
            "coherence [-]": self.coherence, "coherent": self.coherent,
        })


def _segments(x: np.ndarray, nper: int, nseg: int) -> np.ndarray:
    """The first nseg segments of nper samples at 50 % overlap, each less its mean (nseg x nper)."""
    seg = np.lib.stride_tricks.sliding_window_view(x, nper)[:: nper // 2][:nseg]
    return seg - seg.mean(axis=1, keepdims=True)


def impedance_spectrum(t, dp, q, inertance: float, r1: float, r2: float, *, max_frequency: float,
                       source: str = "<data>") -> ImpedanceSpectrum:
    """Z(f) of a record (t [s] uniform, dp [Pa], q [m^3/s]) and of the model (I [kg/m^4], R1
    [N s/m^5], R2 [N s^2/m^8]) up to max_frequency [Hz] (module docstring).

    The segment length gives the resolution df = max(MIN_SEGMENTS / duration, max_frequency /
    MAX_LINES); at most MAX_SEGMENTS segments are averaged (from the record's start)."""
    t, dp, q = (np.asarray(a, float) for a in (t, dp, q))
    if not (t.size == dp.size == q.size) or t.size < 16:
        raise InputError(f"a record of {t.size} samples (t, dp, q of equal length, at least 16) has no spectrum",
                         where=source)
    if not (np.isfinite(max_frequency) and max_frequency > 0):
        raise InputError(f"max_frequency must be positive, got {max_frequency!r}", where=source)
    dt = (t[-1] - t[0]) / (t.size - 1)
    fs = 1.0 / dt
    duration = t.size * dt
    df = max(MIN_SEGMENTS / duration, max_frequency / MAX_LINES)
    nper = max(8, min(t.size, int(round(fs / df))))
    segments = min(MAX_SEGMENTS, 1 + (t.size - nper) // (nper // 2))
    k = np.arange(nper)
    window = 0.5 - 0.5 * np.cos(2 * np.pi * k / nper)  # periodic Hann, as scipy's "hann"
    window_rate = (np.pi / (nper * dt)) * np.sin(2 * np.pi * k / nper)  # its time derivative [1/s]
    qs = _segments(q, nper, segments)
    X = np.fft.rfft(qs * window, axis=1)
    P = np.fft.rfft(_segments(dp, nper, segments) * window, axis=1)
    Nl = np.fft.rfft(_segments(np.abs(q) * q, nper, segments) * window, axis=1)
    f = np.fft.rfftfreq(nper, dt)
    D = 2j * np.pi * f * X - np.fft.rfft(qs * window_rate, axis=1)  # transform of window * dq/dt
    cx = np.conj(X)
    s_qq = np.mean(np.abs(X) ** 2, axis=0)
    s_pp = np.mean(np.abs(P) ** 2, axis=0)
    s_qp = np.mean(cx * P, axis=0)
    s_qn = np.mean(cx * Nl, axis=0)
    s_qd = np.mean(cx * D, axis=0)
    keep = (f > 0) & (f <= max_frequency) & (s_qq >= RELATIVE_FLOOR * s_qq[f > 0].max())
    if not keep.any():
        raise InputError(f"no spectral line of the flow up to {max_frequency:g} Hz", where=source)
    f, s_qq, s_pp, s_qp, s_qn, s_qd = f[keep], s_qq[keep], s_pp[keep], s_qp[keep], s_qn[keep], s_qd[keep]
    measured = s_qp / s_qq
    model = inertance * s_qd / s_qq + r1 + r2 * s_qn / s_qq
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = np.abs(s_qp) ** 2 / (s_qq * s_pp)
    coherent = coh >= MIN_COHERENCE
    rel = np.abs(measured / model - 1.0)[coherent]
    rms = float(np.sqrt(np.mean(rel**2))) if rel.size else float("nan")
    return ImpedanceSpectrum(f, measured, model, coh, coherent, float(fs / nper), int(segments), rms, source)
