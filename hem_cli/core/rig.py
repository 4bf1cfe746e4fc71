"""K* from a rig's time histories of displacement and force (a stepped-sine record).

A record is the samples t [s] (strictly increasing, any spacing), x [m] and F [N], and
optionally the commanded frequency [Hz] and amplitude [m] of each row.

Steps, exactly:

* With the commanded frequency (and amplitude) per row: a step is a run of rows with the same
  commanded values (equal to 1e-9 relative); it lasts from its first row's time to the next
  step's first row (the record's last sample for the last step) and holds the whole cycles of
  the commanded frequency that fit, counted from its start.
* Without them, from the zero crossings of x: the upward crossings of x through its median, with
  a hysteresis of 4 noise standard deviations (the noise estimated from the second differences of
  x, MAD-based) and the crossing time by linear interpolation; a record that starts inside the
  band and rises (a test from rest) starts with a crossing, and one that ends inside it coming
  from below ends with one. Each period between crossings
  carries its length and its peak-to-peak amplitude; a step is a run of periods within 2 % in
  length and 5 % in amplitude of the run's median, and its frequency is the number of periods
  over the time from its first crossing to its last. Runs of fewer than settle + 2 cycles (the
  transitions between steps) are dropped, with a warning.

Each step then: its first `settle` cycles are dropped (the transient from the previous step;
default 5); over the remaining n >= 2 cycles, each of length T = 1/f from the step's start, x and F
are detrended (the least-squares line through the per-cycle means is subtracted: a periodic
signal's cycle means are equal, so it passes unchanged) and read as `hem sweep --protocol
stepped` reads its measured cycles (`core.orbits.kstar`): the first Fourier coefficients of F and
x, trapezoidal rule over whole cycles (a cycle's end points linearly interpolated between
samples), K* = F1 / X1, Kd = |K*|, loss angle = atan2(Im, Re), distortion from the harmonics up to
20 (fewer where a cycle holds fewer than 42 samples). The standard errors are those of the
per-cycle readings: std(Kd_i) / sqrt(n) and std(loss_i) / sqrt(n) (ddof 1). The amplitude
reported is the commanded one where given, else 2 |X1|.

A stepped protocol (`core.stepped.Protocol`) is stated for the record where it is one: every step
holds the same number of whole cycles (dwell), the frequencies of each amplitude rise ("up") or
fall ("down") step by step, and the record is taken to start from rest (start_offset 0, as the
stepped protocol's test does); measure = dwell - settle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hem_cli.core.orbits import NHARM, kstar
from hem_cli.errors import InputError

__all__ = ["RigResult", "RigSpectrum", "rig_stepped", "rig_h1", "find_steps", "DEFAULT_SETTLE"]

DEFAULT_SETTLE = 5  # cycles dropped at the start of each step
PERIOD_TOL, AMPLITUDE_TOL = 0.02, 0.05  # a step's periods: within these of the run's median
HYSTERESIS = 4.0  # noise standard deviations a crossing must clear


@dataclass(frozen=True)
class RigResult:
    """K* per step of a rig record, in the record's order (SI: Hz, m, N/m, deg).

    frequency, amplitude; K_storage, K_loss, K_dyn, loss_angle, distortion; K_dyn_se and
    loss_angle_se (standard errors from the cycle-to-cycle scatter); cycles (measured per step),
    dwell (whole cycles per step), t_start (the step's start [s]); settle; protocol (the stepped
    Protocol the record follows, or None); method and warnings."""

    frequency: np.ndarray
    amplitude: np.ndarray
    K_storage: np.ndarray
    K_loss: np.ndarray
    K_dyn: np.ndarray
    loss_angle: np.ndarray
    distortion: np.ndarray
    K_dyn_se: np.ndarray
    loss_angle_se: np.ndarray
    cycles: np.ndarray
    dwell: np.ndarray
    t_start: np.ndarray
    settle: int
    protocol: object = None
    method: str = ""
    warnings: tuple[str, ...] = field(default=())


def _check_record(t, x, F):
    t, x, F = (np.asarray(v, float) for v in (t, x, F))
    if not (t.ndim == x.ndim == F.ndim == 1 and t.size == x.size == F.size):
        raise InputError("time, displacement and force must be 1-D arrays of one length")
    for name, v in (("time", t), ("displacement", x), ("force", F)):
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise InputError(f"{name} holds {v[bad[0]]} at row {bad[0] + 1}", where=name)
    if t.size < 3:
        raise InputError(f"{t.size} samples: a record needs at least 3", where="time")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise InputError(f"time does not increase at row {i + 1} ({t[i]:g} s after {t[i - 1]:g} s)",
                         where="time", hint="a record's time must increase strictly, row by row")
    return t, x, F


def _noise_std(v):
    """The noise standard deviation of a smooth signal's samples, from its second differences."""
    d2 = np.diff(v, 2)
    return float(np.median(np.abs(d2 - np.median(d2))) / 0.6745 / math.sqrt(6.0))


def _up_crossings(t, x):
    """Upward crossings of x through its median, with hysteresis (module docstring)."""
    v = x - np.median(x)
    h = max(HYSTERESIS * _noise_std(v), 1e-12 * float(np.max(np.abs(v))))
    clear = np.flatnonzero((v < -h) | (v > h))  # the samples clear of the band, in order
    out, armed = [], False
    if clear.size and abs(v[0]) <= h and v[clear[0]] > h:
        out.append(t[0])  # a record that starts in the band and rises: its start is a crossing
    for i in clear:
        if v[i] < -h:
            armed, last_low = True, i
        elif armed:
            j = last_low + int(np.flatnonzero(v[last_low:i + 1] >= 0)[0])  # first sample at/above 0
            out.append(t[j - 1] + (t[j] - t[j - 1]) * (-v[j - 1]) / (v[j] - v[j - 1]))
            armed = False
    if armed and abs(v[-1]) <= h:
        out.append(t[-1])  # one that ends in the band coming from below: its end is one
    return np.asarray(out)


def find_steps(t, x, settle: int = DEFAULT_SETTLE):
    """Steps of a stepped-sine record without its commanded columns (module docstring): a list of
    (t_start, frequency [Hz], cycles), and the warnings for the runs dropped."""
    t, x, _ = _check_record(t, x, x)
    c = _up_crossings(t, x)
    if c.size < 2:
        raise InputError("the displacement crosses its mean fewer than twice: the record is shorter "
                         "than a cycle", where="displacement")
    P = np.diff(c)
    amp = np.array([np.ptp(x[(t >= a) & (t <= b)]) if np.any((t >= a) & (t <= b)) else 0.0
                    for a, b in zip(c[:-1], c[1:])])
    runs, start = [], 0
    for i in range(1, P.size + 1):
        if i < P.size:
            p0, a0 = np.median(P[start:i]), np.median(amp[start:i])
            if abs(P[i] / p0 - 1) <= PERIOD_TOL and abs(amp[i] / a0 - 1) <= AMPLITUDE_TOL:
                continue
        runs.append((start, i))
        start = i
    steps, warns = [], []
    for a, b in runs:
        n = b - a
        if n < settle + 2:
            warns.append(f"{n} cycle(s) at {c[a]:.6g} s .. {c[b]:.6g} s dropped: fewer than settle + 2 = {settle + 2}")
            continue
        steps.append((float(c[a]), n / float(c[b] - c[a]), n))
    return steps, warns


def _steps_from_commands(t, f_cmd, a_cmd):
    """Steps from the commanded frequency (and amplitude) per row: (t_start, f, cycles, row0, amplitude)."""
    key = np.stack([f_cmd, a_cmd if a_cmd is not None else np.ones_like(f_cmd)], axis=1)
    if np.any(key <= 0):
        raise InputError("a commanded frequency or amplitude is not positive", where="frequency")
    change = np.any(np.abs(np.diff(key, axis=0)) > 1e-9 * np.abs(key[1:]), axis=1)
    first = np.concatenate([[0], np.flatnonzero(change) + 1])
    ends = np.concatenate([t[first[1:]], [t[-1]]])
    out = []
    for i0, te in zip(first, ends):
        f = float(f_cmd[i0])
        n = int(math.floor((te - t[i0]) * f * (1 + 1e-9)))
        out.append((float(t[i0]), f, n, int(i0), None if a_cmd is None else float(a_cmd[i0])))
    return out


def _cycle_means(t, v, t0, T, n, nharm):
    """Trapezoidal means over each of the n cycles [t0 + kT, t0 + (k+1)T] of v e^{-j m w (t - t0)},
    m = 0..nharm (rows: cycles), with the cycle ends interpolated linearly between samples."""
    w = 2 * math.pi / T
    out = np.empty((n, nharm + 1), complex)
    edges = t0 + T * np.arange(n + 1)
    ve = np.interp(edges, t, v)
    lo = np.searchsorted(t, edges, side="right")
    m = np.arange(nharm + 1)
    for k in range(n):
        inside = slice(lo[k], np.searchsorted(t, edges[k + 1], side="left"))
        tt = np.concatenate([[edges[k]], t[inside], [edges[k + 1]]])
        vv = np.concatenate([[ve[k]], v[inside], [ve[k + 1]]])
        g = vv[:, None] * np.exp(-1j * w * (tt - t0)[:, None] * m[None, :])
        out[k] = np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(tt)[:, None], axis=0) / T
    return out


def _detrended(t, v, t0, T, n):
    """v minus the least-squares line through its n cycle means (at the cycles' mid-times)."""
    means = _cycle_means(t, v, t0, T, n, 0)[:, 0].real
    mid = t0 + T * (np.arange(n) + 0.5)
    slope, icpt = np.polyfit(mid, means, 1) if n >= 2 else (0.0, means[0])
    return v - (icpt + slope * t)


def _read_step(t, x, F, t0, f, n, settle, nharm):
    """K* (overall), the per-cycle K*, distortion of one step's measured cycles."""
    T = 1.0 / f
    ts = t0 + settle * T
    m = n - settle
    xd, Fd = _detrended(t, x, ts, T, m), _detrended(t, F, ts, T, m)
    Fc = _cycle_means(t, Fd, ts, T, m, nharm)
    Xc = _cycle_means(t, xd, ts, T, m, 1)[:, 1]
    Fk = np.empty((m, 2, nharm + 2))  # the kernel's layout of the grid means (see `kstar`)
    Fk[:, 0, :-1], Fk[:, 1, :-1] = Fc.real, Fc.imag
    Fk[:, 0, -1], Fk[:, 1, -1] = Xc.real, Xc.imag
    Fk[:, 1, 0] = 0.0  # no plate position in a rig record
    Kc, _, _ = kstar(Fk, False)
    K, dist, _ = kstar(Fk.mean(axis=0)[None], False)
    return complex(K[0]), Kc, float(dist[0]), float(2 * abs(Xc.mean()))


def rig_stepped(time_s, displacement_m, force_n, *, frequency_hz=None, amplitude_m=None,
                settle: int = DEFAULT_SETTLE) -> RigResult:
    """K* per step of a stepped-sine rig record (module docstring). frequency_hz and amplitude_m:
    the commanded values per row, or None (amplitude alone is not enough to find the steps)."""
    from hem_cli.core.stepped import Protocol

    t, x, F = _check_record(time_s, displacement_m, force_n)
    if isinstance(settle, bool) or not float(settle).is_integer() or settle < 0:
        raise InputError(f"{settle} is not a whole number of cycles >= 0", where="settle")
    settle = int(settle)
    warns = []
    if frequency_hz is not None:
        f_cmd = np.asarray(frequency_hz, float)
        a_cmd = None if amplitude_m is None else np.asarray(amplitude_m, float)
        for name, v in (("frequency", f_cmd), ("amplitude", a_cmd)):
            if v is not None and (v.shape != t.shape or not np.all(np.isfinite(v))):
                raise InputError(f"the commanded {name} must be finite, one per row", where=name)
        steps = _steps_from_commands(t, f_cmd, a_cmd)
        rule = "steps from the commanded frequency" + (" and amplitude" if a_cmd is not None else "") + " per row"
    else:
        found, warns = find_steps(t, x, settle)
        steps = [(t0, f, n, None, None) for t0, f, n in found]
        rule = (f"steps found from the upward zero crossings of x (periods within {PERIOD_TOL:.0%}, "
                f"amplitudes within {AMPLITUDE_TOL:.0%})")
    rows = []
    for t0, f, n, _, a in steps:
        if n < settle + 2:
            if frequency_hz is not None and len(steps) == 1 and n < 1:
                raise InputError(f"the record ({t[-1] - t[0]:.6g} s) is shorter than a cycle at {f:g} Hz",
                                 where="time")
            warns.append(f"step at {t0:.6g} s, {f:g} Hz: {n} whole cycle(s), fewer than settle + 2 = "
                         f"{settle + 2}; skipped")
            continue
        spc = np.count_nonzero((t >= t0) & (t < t0 + n / f)) / n  # samples per cycle
        nharm = int(max(1, min(NHARM, spc // 2 - 1)))
        K, Kc, dist, amp = _read_step(t, x, F, t0, f, n, settle, nharm)
        m = n - settle
        kd, ph = np.abs(Kc), np.degrees(np.angle(Kc))
        rows.append((f, a if a is not None else amp, K, dist, np.std(kd, ddof=1) / math.sqrt(m),
                     np.std(ph, ddof=1) / math.sqrt(m), m, n, t0))
    if not rows:
        raise InputError(f"no step holds settle + 2 = {settle + 2} whole cycles", where="time",
                         hint="a longer record, or a smaller --settle")
    col = list(zip(*rows))
    f, A, K = np.array(col[0]), np.array(col[1]), np.array(col[2])
    dwell = np.array(col[7], np.int64)
    protocol = _protocol(f, A, dwell, settle, Protocol)
    if protocol is None:
        warns.append("no stepped protocol states this record (unequal dwells, or frequencies not "
                     "stepped in one direction); its CSV has no '# protocol:' line")
    method = (f"rig record, stepped sine: {rule}; {settle} settling cycle(s) dropped per step, "
              f"x and F detrended by their cycle means, K* = F1/X1 over the remaining whole cycles "
              f"(trapezoidal rule), standard errors from the per-cycle scatter")
    return RigResult(f, A, K.real, K.imag, np.abs(K), np.degrees(np.arctan2(K.imag, K.real)),
                     np.array(col[3]), np.array(col[4]), np.array(col[5]), np.array(col[6], np.int64),
                     dwell, np.array(col[8]), settle, protocol, method, tuple(warns))


def _protocol(f, A, dwell, settle, Protocol):
    """The stepped Protocol of the steps (module docstring), or None."""
    if np.unique(dwell).size != 1 or dwell[0] - settle < 1:
        return None
    keys = np.round(np.log(A) / AMPLITUDE_TOL)  # the amplitudes (and frequencies) taken as one
    directions = set()
    for k in np.unique(keys):
        fa = f[keys == k]
        if fa.size > 1:
            d = np.diff(fa)
            directions.add("up" if np.all(d > 0) else "down" if np.all(d < 0) else "none")
    if np.unique(np.round(np.log(f) / PERIOD_TOL)).size == 1 and f.size > 1:  # amplitudes stepped
        d = np.diff(A)
        directions = {"up" if np.all(d > 0) else "down" if np.all(d < 0) else "none"}
    if "none" in directions or len(directions) > 1:
        return None
    return Protocol(direction=directions.pop() if directions else "up", dwell=int(dwell[0]),
                    measure=int(dwell[0] - settle), start_offset=0.0)


UNIFORM_TOL = 1e-3  # relative deviation of a sampling interval from the mean a broadband record may have
ENERGY_FLOOR = 1e-3  # bins reported: S_xx at least this fraction of its peak (the band the input excites)


@dataclass(frozen=True)
class RigSpectrum:
    """K* over frequency of a broadband rig record (H1 estimate), SI: Hz, m, N/m, deg.

    frequency (the Welch bins reported), amplitude (sqrt(2) rms of x: the peak of a sine of the
    same rms, one value for every row); K_storage, K_loss, K_dyn, loss_angle; coherence; K_dyn_se,
    loss_angle_se (the H1 estimate's random error); segments (averaged), resolution [Hz]; method."""

    frequency: np.ndarray
    amplitude: np.ndarray
    K_storage: np.ndarray
    K_loss: np.ndarray
    K_dyn: np.ndarray
    loss_angle: np.ndarray
    coherence: np.ndarray
    K_dyn_se: np.ndarray
    loss_angle_se: np.ndarray
    segments: int
    resolution: float
    method: str = ""


def rig_h1(time_s, displacement_m, force_n, *, resolution_hz: float | None = None,
           band_hz: tuple[float, float] | None = None) -> RigSpectrum:
    """K*(f) of a broadband record (swept sine, multi-sine, random) by the H1 estimate.

    H1 = S_xF / S_xx (scipy.signal.csd and welch: Hann segments of fs / resolution samples, 50 %
    overlap, each segment linearly detrended), coherence gamma^2 = |S_xF|^2 / (S_xx S_FF). The
    random error of the estimate (Bendat & Piersol, Random Data, eq. 9.90 and 9.91) with n_d
    segments: std|H| / |H| = std(phase) [rad] = sqrt(1 - gamma^2) / (|gamma| sqrt(2 n_d)), the
    segments' overlap ignored. Needs uniform sampling (each interval within 0.1 % of the mean).
    resolution_hz: the bin spacing (default: eight segments' worth, fs / 2^floor(log2(n / 8)));
    the bins reported are those in band_hz (default: all above 0) where S_xx is at least 1e-3 of
    its peak."""
    from scipy.signal import csd, welch

    t, x, F = _check_record(time_s, displacement_m, force_n)
    dt = np.diff(t)
    mean = (t[-1] - t[0]) / (t.size - 1)
    worst = int(np.argmax(np.abs(dt / mean - 1)))
    if abs(dt[worst] / mean - 1) > UNIFORM_TOL:
        raise InputError(f"the sampling is not uniform (interval {dt[worst]:.6g} s at row {worst + 2}, mean "
                         f"{mean:.6g} s)", where="time", hint="the H1 estimate needs evenly sampled records")
    fs = 1.0 / mean
    if resolution_hz is None:
        nper = 2 ** int(math.floor(math.log2(max(t.size / 8, 8))))
    else:
        if not (math.isfinite(resolution_hz) and resolution_hz > 0):
            raise InputError(f"{resolution_hz:g} Hz is not a positive resolution", where="resolution")
        nper = int(round(fs / resolution_hz))
    if nper < 8 or nper > t.size:
        raise InputError(f"a resolution of {fs / max(nper, 1):.4g} Hz needs segments of {nper} samples; the record has "
                         f"{t.size} at {fs:.6g} Hz", where="resolution", hint="a coarser resolution or a longer record")
    kw = dict(fs=fs, window="hann", nperseg=nper, noverlap=nper // 2, detrend="linear")
    f, Sxx = welch(x, **kw)
    _, SFF = welch(F, **kw)
    _, SxF = csd(x, F, **kw)
    lo, hi = band_hz if band_hz is not None else (0.0, math.inf)
    keep = (f > 0) & (f >= lo) & (f <= hi) & (Sxx >= ENERGY_FLOOR * Sxx.max())
    if not keep.any():
        raise InputError("no frequency bin with excitation in the band", where="band")
    f, Sxx, SFF, SxF = f[keep], Sxx[keep], SFF[keep], SxF[keep]
    H = SxF / Sxx
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = np.clip(np.abs(SxF) ** 2 / (Sxx * SFF), 0.0, 1.0)
        nd = (t.size - nper // 2) // (nper - nper // 2)
        eps = np.sqrt(1 - coh) / (np.sqrt(coh) * math.sqrt(2 * nd))
    Kd = np.abs(H)
    method = (f"rig record, broadband: H1 = S_xF / S_xx by Welch averaging ({nd} Hann segments of {nper} samples, "
              f"50 % overlap, linear detrend; resolution {fs / nper:.6g} Hz), bins with S_xx >= {ENERGY_FLOOR:g} of "
              f"its peak; standard errors sqrt(1 - coh) / (sqrt(coh) sqrt(2 n_d)) (Bendat & Piersol)")
    return RigSpectrum(f, np.full(f.size, math.sqrt(2) * float(np.std(x))), H.real, H.imag, Kd,
                       np.degrees(np.angle(H)), coh, eps * Kd, np.degrees(eps), int(nd), fs / nper, method)
