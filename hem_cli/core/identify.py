"""Identification of the inertia track and free-decoupler parameters (method sections 4.4-4.5).

Model (SI), for the inertia track (kind="inertia-track", parameters Ii, Ri1, Ri2) or the free
decoupler (kind="decoupler", parameters Id, Rd1, Rd2):

    dp(t) = P1 - P2 = I dQ/dt + (R1 + R2 |Q|) Q [+ c]

    dp : [Pa]  upper minus lower chamber pressure
    Q  : [m^3/s] flow through the branch, positive from the upper (1) to the lower (2) chamber
    I [kg/m^4], R1 [N*s/m^5], R2 [N*s^2/m^8]; c [Pa] an optional per-record pressure offset
    (transducer offset or static preload; `fit_offset=True`), a nuisance parameter.

Linear least squares in beta = (I, R1, R2, c_1..c_r), rows from every record stacked:

- method="integral" (default): the equation averaged over a sliding window of T seconds,

      mean_T(dp) = I (Q(t+T) - Q(t)) / T + R1 mean_T(Q) + R2 mean_T(|Q| Q) + c,

  with trapezoid window means (cumulative sums, linear time). No derivative of the noisy flow is
  taken, so noise in Q biases I only by about var(noise)/var(Q(t+T)-Q(t)) (1e-4 at 1 % noise).
  T defaults to max(1 / (2 f_max), 10 dt).
- method="derivative": dp = I dQ/dt + R1 Q + R2 |Q| Q + c sample by sample, dQ/dt from a
  Savitzky-Golay filter (polyorder 3) whose window puts its -3 dB point near 2 f_max
  (Schafer 2011: f_c ~ (p+1)/(3.2 M - 4.6) fs for half-width M). Noise that passes the filter is
  an error in a regressor and biases I low (sg_window=3 is the plain central difference).

f_max (`max_frequency`) defaults to an estimate from the record, sqrt(3) times the RMS frequency
of dp, f_rms = sqrt(mean(d(dp)/dt^2) / var(dp)) / (2 pi) (exact for a flat band from 0 to f_max).

Solution: the design columns are scaled to unit RMS before solving; the scaled cross-product matrix
(condition number cond(Xs)^2, typically 1e2-1e4, against about 1e24 for raw SI columns) is
diagonalised (eigh = SVD of a symmetric matrix); if cond(Xs) > 1e5, the stacked scaled design is
solved by `numpy.linalg.lstsq` (SVD) instead. The cross products are summed per block of
`block_length` samples, so everything is linear in the number of rows.

Standard errors: residuals of a windowed (or filtered) equation are strongly autocorrelated, and
ordinary least-squares errors are then far too small (a factor ~sqrt(T fs)). The covariance is the
block (batch-means) sandwich, a HAC estimator: cov = B (sum_b g_b g_b^T) B nb/(nb - p), with
B = (X^T X)^-1 and g_b = X_b^T e_b the score summed over non-overlapping blocks b of length
L >> the residual correlation length (L = 20 window lengths by default). With stderr="bootstrap",
a seeded block bootstrap over the same blocks (resampled within each record) gives the covariance.
95 % intervals use Student's t with nb - p degrees of freedom.

Identifiability: a free parameter is flagged (`identifiable=False`, and a warning) by the rule the
fits share (`core.fitstats`: relative standard error above 50 %, |correlation| with another
physical parameter above 0.99), or,
for R1 and R2, when the flow has no amplitude diversity: Q and |Q|Q are ~0.98 correlated for a
sine and R1, R2 then separate only through harmonic distortion, where any model error lives.
Diversity is measured by the kurtosis k = E[Q^4]/E[Q^2]^2 of the pooled flow: for Q = A sin,
k = 1.5 E[A^4]/E[A^2]^2, so CV(A^2) = sqrt(k/1.5 - 1) (0 for one sine, 1 for Gaussian noise, 0.71
for three sines at amplitudes 1:2:3); below 0.25 R1 and R2 are flagged.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from hem_cli.core import fitstats
from hem_cli.core.branch_geometry import (DecouplerMassEstimate, TrackGeometryEstimate, decoupler_mass_estimate,
                                          track_geometry_estimate)
from hem_cli.core.fitstats import Estimate
from hem_cli.errors import InputError
from hem_cli.suggest import did_you_mean

NAMES = {"inertia-track": ("Ii", "Ri1", "Ri2"), "decoupler": ("Id", "Rd1", "Rd2")}
UNITS = ("kg/m^4", "N*s/m^5", "N*s^2/m^8")
MIN_PERIODS = 3  # a record must span this many periods of min_frequency
DIVERSITY_LIMIT = 0.25
UNIFORM_TOL = 0.01  # relative spread of the time step still called uniform
CHUNK = 1 << 15  # samples per chunk: the passes over 10^7-row records run in cache
# Inside chunk loops, squares are summed with `x *= x; x.sum()`, not np.dot: a BLAS call per chunk
# wakes OpenBLAS's worker threads, which then spin against the main thread (10x slower on 2 busy cores).
THREADS = min(2, os.cpu_count() or 1)  # for the design of long records
MIN_WINDOW = 10  # samples; shorter integral windows weight the band where w dt is not small


@dataclass(frozen=True)
class Record:
    """One time series. t [s] uniform and increasing; dp = p1 - p2 [Pa]; q [m^3/s] (1 -> 2)."""

    t: np.ndarray
    dp: np.ndarray
    q: np.ndarray
    source: str = "<data>"

    @classmethod
    def from_pressures(cls, t, p1, p2, q, source: str = "<data>") -> "Record":
        """Record from the two chamber pressures p1, p2 [Pa]: dp = p1 - p2."""
        return cls(np.asarray(t, float), np.asarray(p1, float) - np.asarray(p2, float),
                   np.asarray(q, float), source)


@dataclass(frozen=True)
class Identification:
    """Result of `identify`.

    estimates : (I, R1, R2) in that order, SI (`fitstats.Estimate`: value, stderr, ci95 by
        Student's t, fixed, identifiable and the note saying why not).
    correlation : 3x3 correlation of the estimates (NaN rows/columns for fixed parameters).
    condition_number : of the column-scaled design matrix (all free columns, offsets included).
    r2, nrmse : fit of the predicted dp to the measured dp, in the regression domain (window means
        for "integral", samples for "derivative"); nrmse = rms(residual) / rms(measured - mean).
    time, measured, predicted : per record, the regression-domain time [s] (window centres),
        measured dp [Pa] and predicted dp [Pa] (offset included), for the plot.
    offsets : per-record fitted pressure offset c [Pa] (0.0 when fit_offset=False).
    window : T [s] (integral) or the Savitzky-Golay window [s] (derivative).
    """

    kind: str
    method: str
    estimates: tuple[Estimate, ...]
    correlation: np.ndarray
    condition_number: float
    r2: float
    nrmse: float
    n_samples: int
    n_records: int
    stderr_method: str
    warnings: tuple[str, ...]
    predicted: tuple[np.ndarray, ...]
    time: tuple[np.ndarray, ...] = ()
    measured: tuple[np.ndarray, ...] = ()
    offsets: tuple[float, ...] = ()
    window: float = float("nan")
    max_frequency: float = float("nan")
    amplitude_diversity: float = float("nan")
    n_blocks: int = 0

    def __getitem__(self, name: str) -> Estimate:
        for e in self.estimates:
            if e.name == name:
                return e
        raise KeyError(name)

    @property
    def identifiable(self) -> bool:
        return all(e.identifiable for e in self.estimates)


def flow_from_displacement(t, x, p1, Ap: float, C1: float, *, sg_window: int | None = None,
                           source: str = "<data>") -> np.ndarray:
    """Track flow of a blocked-decoupler test: Qi = Ap dx/dt - C1 dP1/dt [m^3/s].

    t [s] uniform; x [m] rubber-spring displacement, positive compressing the upper chamber;
    p1 [Pa]; Ap [m^2]; C1 [m^5/N]. Derivatives by second-order central differences
    (`numpy.gradient`), or by a Savitzky-Golay filter (polyorder 3) of `sg_window` samples.
    Differentiation amplifies noise: smooth when x or p1 are noisy. `source` names the data in errors.
    """
    t, x, p1 = (np.asarray(a, float) for a in (t, x, p1))
    if not (t.shape == x.shape == p1.shape) or t.ndim != 1:
        raise InputError(f"t, x, p1 must be 1-D of equal length, got {t.shape}, {x.shape}, {p1.shape}", where=source)
    dt = _check_time(t, source)
    if sg_window is None:
        dx, dp1 = np.gradient(x, dt), np.gradient(p1, dt)
    else:
        from scipy.signal import savgol_filter

        dx = savgol_filter(x, sg_window, 3, deriv=1, delta=dt)
        dp1 = savgol_filter(p1, sg_window, 3, deriv=1, delta=dt)
    return Ap * dx - C1 * dp1


def resample_uniform(t, *signals, dt: float | None = None, source: str = "<data>"):
    """Linear interpolation onto t0 + k dt (dt default: median step). Returns (t_uniform, *signals).
    `source` names the data in errors."""
    t = np.asarray(t, float)
    d = np.diff(t)
    if t.ndim != 1 or t.size < 2 or not np.all(d > 0):
        bad = np.flatnonzero(d <= 0)
        at = f" (sample {int(bad[0]) + 1}: t = {t[bad[0] + 1]:.10g} s after {t[bad[0]]:.10g} s)" if bad.size else ""
        raise InputError(f"time must increase strictly to be resampled{at}", where=source,
                         hint="sort the file or drop repeated rows")
    dt = float(np.median(d)) if dt is None else float(dt)
    n = int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    tu = t[0] + dt * np.arange(n)
    return (tu, *(np.interp(tu, t, np.asarray(s, float)) for s in signals))


def _diff_min_max(t: np.ndarray) -> tuple[float, float]:
    """min and max of np.diff(t), chunk by chunk (no full-length temporary)."""
    lo, hi = math.inf, -math.inf
    buf = np.empty(CHUNK)
    for i0 in range(0, t.size - 1, CHUNK):
        i1 = min(i0 + CHUNK, t.size - 1)
        d = np.subtract(t[i0 + 1:i1 + 1], t[i0:i1], out=buf[:i1 - i0])
        lo, hi = min(lo, float(d.min())), max(hi, float(d.max()))
    return lo, hi


def _check_time(t: np.ndarray, source: str) -> float:
    lo, hi = _diff_min_max(t)
    if not lo > 0:
        d = np.diff(t)
        i = int(np.flatnonzero(d <= 0)[0]) + 1
        what = "is duplicated" if d[i - 1] == 0 else "decreases"
        raise InputError(f"time {what} at sample {i} (t = {t[i]:.10g} s after {t[i - 1]:.10g} s)", where=source,
                         hint="time must increase strictly; sort the file or drop repeated rows")
    dt = (t[-1] - t[0]) / (t.size - 1)
    if hi - lo > UNIFORM_TOL * dt:
        raise InputError(f"sampling is not uniform: the time step varies from {lo:.6g} to {hi:.6g} s",
                         where=source, hint="resample onto a uniform grid (resample_uniform; CLI --resample)")
    return float(dt)


def _validate(rec: Record, min_frequency: float):
    src = rec.source
    t, dp, q = (np.asarray(a, dtype=float) for a in (rec.t, rec.dp, rec.q))
    if t.ndim != 1 or dp.shape != t.shape or q.shape != t.shape:
        raise InputError(f"t, dp, q must be 1-D of equal length, got {t.shape}, {dp.shape}, {q.shape}", where=src)
    if t.size < 8:
        raise InputError(f"record holds {t.size} samples; need many more", where=src)
    for name, a in (("time", t), ("dp", dp), ("q", q)):
        # a finite sum means all values are finite (an overflowing sum only costs the exact check)
        if not math.isfinite(float(a.sum())) and not np.all(np.isfinite(a)):
            i = int(np.flatnonzero(~np.isfinite(a))[0])
            raise InputError(f"{name} is not finite at sample {i}", where=src)
    dt = _check_time(t, src)
    duration = t[-1] - t[0]
    if duration * min_frequency < MIN_PERIODS:
        raise InputError(f"record is {duration:.4g} s long, shorter than {MIN_PERIODS} periods of the lowest band "
                         f"frequency {min_frequency:g} Hz ({MIN_PERIODS / min_frequency:.4g} s)", where=src,
                         hint="use a longer record, or pass a higher min_frequency if the excitation starts higher")
    if q.min() == q.max():
        if not np.any(q):
            raise InputError("flow q is zero throughout: nothing to identify", where=src)
        raise InputError("flow q is constant: inertia and resistances cannot be separated", where=src)
    if dp.min() == dp.max():
        raise InputError("pressure difference dp is constant", where=src)
    return t, dp, q, dt


def _f_rms(x: np.ndarray, dt: float) -> float:
    """RMS frequency [Hz] of x: sqrt(mean(diff(x)^2 / dt^2) / var(x)) / (2 pi)."""
    var = _central_moments(x)[0] / x.size
    dd = 0.0
    buf = np.empty(CHUNK)
    for i0 in range(0, x.size - 1, CHUNK):  # chunked: no full-length temporary
        i1 = min(i0 + CHUNK, x.size - 1)
        d = np.subtract(x[i0 + 1:i1 + 1], x[i0:i1], out=buf[:i1 - i0])
        d *= d
        dd += float(d.sum())
    return math.sqrt(dd / (x.size - 1) / var) / (2 * math.pi * dt)


def _central_moments(q: np.ndarray) -> tuple[float, float]:
    """sum((q - mean)^2), sum((q - mean)^4), chunk by chunk."""
    mean = float(q.mean())
    m2 = m4 = 0.0
    buf = np.empty(CHUNK)
    for i0 in range(0, q.size, CHUNK):
        c = np.subtract(q[i0:i0 + CHUNK], mean, out=buf[:min(CHUNK, q.size - i0)])
        c *= c
        m2 += float(c.sum())
        c *= c
        m4 += float(c.sum())
    return m2, m4


def _box_mean(f: np.ndarray, m: int) -> np.ndarray:
    """Mean of f over every window of m intervals, trapezoid rule with Gregory's end correction
    (error O(dt^4), so the plain trapezoid's -(w dt)^2/12 bias does not leak into I).
    Entry k is the window over samples k+1 .. k+1+m; len(f) - m - 2 values."""
    c = np.cumsum(f)
    c -= 0.5 * f  # trapezoid cumulative integral / dt
    out = c[m + 1:-1] - c[1:-m - 1]
    g = f[2:] - f[:-2]
    out -= (g[m:] - g[:-m]) * (1.0 / 24.0)
    out *= 1.0 / m
    return out



def _integral_rows(dp, q, m, tw, out):
    """Fill out (4, n - 2m - 4) with [x_I, x_R1, x_R2, y], chunk by chunk. The chunks are
    independent, so long records are split among THREADS threads (numpy releases the GIL); the
    result is bit-for-bit the same as with one thread."""
    rows = out.shape[1]
    starts = list(range(0, rows, CHUNK))
    if THREADS < 2 or len(starts) < 16:
        _integral_chunks(dp, q, m, tw, out, starts)
        return
    from concurrent.futures import ThreadPoolExecutor

    k = -(-len(starts) // THREADS)
    with ThreadPoolExecutor(THREADS) as pool:
        for f in [pool.submit(_integral_chunks, dp, q, m, tw, out, starts[i:i + k]) for i in range(0, len(starts), k)]:
            f.result()


def _integral_chunks(dp, q, m, tw, out, starts):
    rows = out.shape[1]
    for i0 in starts:
        i1 = min(i0 + CHUNK, rows)
        qc = q[i0:i1 + 2 * m + 4]
        w1 = _box_mean(qc, m)
        # triangular kernel of width 2T (two box means): dQ/dt enters as the difference of two
        # half-window means of Q, so flow noise hardly reaches the I column
        np.subtract(w1[m + 1:m + 1 + i1 - i0], w1[1:1 + i1 - i0], out=out[0, i0:i1])
        out[0, i0:i1] *= 1.0 / tw
        out[1, i0:i1] = _box_mean(w1, m)
        out[2, i0:i1] = _box_mean(_box_mean(np.abs(qc) * qc, m), m)
        out[3, i0:i1] = _box_mean(_box_mean(dp[i0:i1 + 2 * m + 4], m), m)


def _design(t, dp, q, dt, method, window_samples):
    """Regression rows for one record, column-major (4, rows): [x_I, x_R1, x_R2, y], and their times."""
    n = t.size
    if method == "integral":
        m = window_samples
        rows = n - 2 * m - 4
        a = np.empty((4, rows))
        _integral_rows(dp, q, m, m * dt, a)
        times = t[2:rows + 2] + m * dt
    else:
        w = window_samples
        h = w // 2
        sl = slice(h, n - h)
        po = min(3, w - 1)
        qq = np.abs(q) * q
        from scipy.signal import savgol_filter

        # the same low-pass on every column keeps the equation consistent in the filter's band
        cols = [savgol_filter(q, w, po, deriv=1, delta=dt)] + [savgol_filter(f, w, po) for f in (q, qq, dp)]
        a = np.stack([c[sl] for c in cols])
        times = t[sl]
    return a, times


def _block_grams(a: np.ndarray, L: int, fit_offset: bool) -> np.ndarray:
    """Cross products of [x_I, x_R1, x_R2, (1,) y] per block of L rows; the last block takes the rest."""
    rows = a.shape[1]
    nb = max(rows // L, 1)
    g4 = np.empty((nb, 4, 4))
    s4 = np.empty((nb, 4))
    cnt = np.full(nb, float(L))
    per = max(1, CHUNK // L)
    for b0 in range(0, nb, per):
        b1 = min(b0 + per, nb)
        x = a[:, b0 * L:b1 * L].reshape(4, b1 - b0, L).transpose(1, 0, 2)
        g4[b0:b1] = x @ x.transpose(0, 2, 1)
        s4[b0:b1] = x.sum(axis=2)
    rest = a[:, nb * L:]
    if rest.shape[1]:
        g4[-1] += rest @ rest.T
        s4[-1] += rest.sum(axis=1)
        cnt[-1] += rest.shape[1]
    if not fit_offset:
        return g4
    g = np.empty((nb, 5, 5))
    i4 = [0, 1, 2, 4]
    g[:, :, i4] = 0.0
    g[np.ix_(np.arange(nb), i4, i4)] = g4
    g[:, 3, i4] = s4
    g[:, i4, 3] = s4
    g[:, 3, 3] = cnt
    return g


def _check_options(kind, method, stderr, min_frequency, fixed) -> tuple[tuple[str, ...], dict[str, float]]:
    """(names, fixed) of a valid identification; InputError for an unknown option or fixed name."""
    if kind not in NAMES:
        raise InputError(f"unknown kind {kind!r}; expected one of {sorted(NAMES)}")
    if method not in ("integral", "derivative"):
        raise InputError(f"unknown method {method!r}; expected 'integral' or 'derivative'")
    if stderr not in ("sandwich", "bootstrap"):
        raise InputError(f"unknown stderr {stderr!r}; expected 'sandwich' or 'bootstrap'")
    if not (min_frequency > 0):
        raise InputError(f"min_frequency must be positive, got {min_frequency!r}")
    names = NAMES[kind]
    fixed = dict(fixed or {})
    for k, v in fixed.items():
        if k not in names:
            raise InputError(f"fixed names unknown parameter {k!r}; {kind} has {', '.join(names)}",
                             hint=did_you_mean(k, names))
        if not np.isfinite(v):
            raise InputError(f"fixed value of {k} is not finite: {v!r}")
    if len(fixed) == 3:
        raise InputError("all three parameters are fixed: nothing to identify")
    return names, fixed


def _window_samples(dt, method, fmax, window, sg_window, source) -> tuple[int, float, int]:
    """(window in samples, in seconds, residual correlation length in samples) of one record."""
    if method == "integral":
        m = int(round(window / dt)) if window else max(MIN_WINDOW, int(round(1.0 / (2.0 * fmax * dt))))
        if m < 2:
            raise InputError(f"window {window!r} s is shorter than 2 samples (dt = {dt:.4g} s)", where=source)
        return m, m * dt, 2 * m
    if sg_window is None:
        fc = 2.0 * fmax
        half = int(math.ceil((4.0 / (fc * dt) + 4.6) / 3.2))
        w = 2 * max(half, 2) + 1
    else:
        w = int(sg_window)
        if w < 3 or w % 2 == 0:
            raise InputError(f"sg_window must be an odd integer >= 3, got {sg_window!r}")
    return w, w * dt, w


@dataclass
class _Stack:
    """The regression of all records: per record its design (4, rows) and times, the block cross
    products of every record in one array (blocks, p + 1, p + 1) with the record of each block, the
    windows [s], and the pooled flow's central moments (for the amplitude diversity)."""

    p_all: int
    designs: list = field(default_factory=list)
    times: list = field(default_factory=list)
    grams: list = field(default_factory=list)
    block_rec: list = field(default_factory=list)
    windows: list = field(default_factory=list)
    n_rows: int = 0
    q_m2: float = 0.0
    q_m4: float = 0.0
    q_n: int = 0

    @property
    def gblocks(self) -> np.ndarray:
        return np.concatenate(self.grams)


def _stack(records, checked, method, fmax, *, window, sg_window, fit_offset, block_length) -> _Stack:
    """The design of each record and its block cross products, placed in the joint parameter vector
    (I, R1, R2, the records' offsets, then y)."""
    nr = len(records)
    st = _Stack(p_all=3 + (nr if fit_offset else 0))
    for r, (t, dp, q, dt) in enumerate(checked):
        m, win, corr_len = _window_samples(dt, method, fmax, window, sg_window, records[r].source)
        if t.size < 4 * m + 8:
            raise InputError(f"record holds {t.size} samples, too few for a window of {m} samples",
                             where=records[r].source)
        st.windows.append(win)
        a, tm = _design(t, dp, q, dt, method, m)
        rows = a.shape[1]
        L = block_length or 20 * corr_len
        L = max(min(L, rows // 10), 2 * corr_len, 16)
        gl = _block_grams(a, L, fit_offset)
        nb = gl.shape[0]
        idx = [0, 1, 2] + ([3 + r] if fit_offset else []) + [st.p_all]
        g = np.zeros((nb, st.p_all + 1, st.p_all + 1))
        g[np.ix_(np.arange(nb), idx, idx)] = gl
        st.grams.append(g)
        st.block_rec.append(np.full(nb, r))
        st.designs.append(a)
        st.times.append(tm)
        st.n_rows += rows
        m2, m4 = _central_moments(q)
        st.q_m2 += m2
        st.q_m4 += m4
        st.q_n += q.size
    return st


@dataclass(frozen=True)
class _Split:
    """The free and fixed columns of the joint parameter vector, the fixed values, and y's column."""

    free: list
    fix: list
    vfix: np.ndarray
    y: int

    def reduce(self, g):
        """(X_U^T X_U, X_U^T y') with y' = y - X_F v_F, for one summed Gram g."""
        xtx = g[np.ix_(self.free, self.free)]
        xty = g[self.free, self.y] - (g[np.ix_(self.free, self.fix)] @ self.vfix if self.fix else 0.0)
        return xtx, xty

    def solve(self, g):
        """(beta, bread = (X^T X)^-1, column scales, condition number) of the scaled normal
        equations; Nones and inf when they are singular."""
        xtx, xty = self.reduce(g)
        d = np.sqrt(np.diag(xtx))
        if np.any(d == 0):
            return None, None, None, math.inf
        gs = xtx / np.outer(d, d)
        w, v = np.linalg.eigh(gs)
        if w[0] <= 0:
            return None, None, None, math.inf
        beta = (v @ ((v.T @ (xty / d)) / w)) / d
        bread = (v / w) @ v.T / np.outer(d, d)
        return beta, bread, d, math.sqrt(w[-1] / w[0])


def _covariance(sp: _Split, gblocks, block_rec, beta, bread, nr, stderr, n_boot, seed) -> tuple[np.ndarray, str]:
    """The covariance of beta: block HAC sandwich, or seeded block bootstrap (within each record)."""
    n_blocks, p = gblocks.shape[0], len(sp.free)
    if stderr == "sandwich":
        gf = gblocks[:, sp.free]
        scores = gf[:, :, sp.y] - gf[:, :, sp.free] @ beta
        if sp.fix:
            scores -= gf[:, :, sp.fix] @ sp.vfix
        meat = scores.T @ scores
        return bread @ meat @ bread * (n_blocks / max(n_blocks - p, 1)), f"block HAC sandwich ({n_blocks} blocks)"
    rng = np.random.default_rng(seed)
    reps = np.empty((n_boot, p))
    groups = [np.flatnonzero(block_rec == r) for r in range(nr)]
    for i in range(n_boot):
        pick = np.concatenate([gr[rng.integers(0, gr.size, gr.size)] for gr in groups])
        bi = sp.solve(gblocks[pick].sum(axis=0))[0]
        reps[i] = bi if bi is not None else np.nan
    cov = np.cov(reps[np.all(np.isfinite(reps), axis=1)], rowvar=False)
    return cov, f"block bootstrap ({n_blocks} blocks, {n_boot} replicates, seed {seed})"


def _predictions(st: _Stack, full, offsets) -> tuple[list, list, float, float]:
    """(predicted, measured per record, R^2, nrmse) of the fitted equation in the regression domain."""
    predicted, measured = [], []
    ss_res = ss_tot = 0.0
    ymean = sum(float(a[3].sum()) for a in st.designs) / st.n_rows
    buf = np.empty(CHUNK)
    for r, a in enumerate(st.designs):
        pr = np.empty(a.shape[1])
        for i0 in range(0, a.shape[1], CHUNK):  # chunked: in cache, no full-length temporaries
            i1 = min(i0 + CHUNK, a.shape[1])
            p_, e = pr[i0:i1], buf[:i1 - i0]
            np.multiply(a[0, i0:i1], full[0], out=p_)
            p_ += np.multiply(a[1, i0:i1], full[1], out=e)
            p_ += np.multiply(a[2, i0:i1], full[2], out=e)
            p_ += offsets[r]
            np.subtract(a[3, i0:i1], p_, out=e)
            e *= e
            ss_res += float(e.sum())
            np.subtract(a[3, i0:i1], ymean, out=e)
            e *= e
            ss_tot += float(e.sum())
        predicted.append(pr)
        measured.append(a[3])
    return predicted, measured, 1.0 - ss_res / ss_tot, math.sqrt(ss_res / ss_tot)


def _flags(j, names, corr, pos, rel, diversity) -> list[str]:
    """Why parameter j is not identifiable (empty when it is): the rule of `fitstats`, and for R1
    and R2 a flow without amplitude diversity."""
    why = []
    if fitstats.stderr_too_large(rel):
        why.append(f"relative standard error {rel:.0%} > {fitstats.MAX_REL_STDERR:.0%}")
    others = [k for k in range(3) if k != j and k in pos]
    cmax = max((abs(corr[j, k]) for k in others), default=0.0)
    if fitstats.too_correlated(cmax):
        k = max(others, key=lambda k: abs(corr[j, k]))
        why.append(f"|correlation| with {names[k]} is {cmax:.4f} > {fitstats.MAX_CORRELATION}")
    if j in (1, 2) and 1 in pos and 2 in pos and diversity < DIVERSITY_LIMIT:
        why.append(f"the flow has no amplitude diversity (CV of squared amplitude {diversity:.2f} < "
                   f"{DIVERSITY_LIMIT}): {names[1]} and {names[2]} separate only through harmonic "
                   f"distortion; fit records at several excitation levels, or fix one of them")
    return why


def _physical_correlation(cov, sp: _Split) -> np.ndarray:
    """The 3x3 correlation of (I, R1, R2) from the covariance of the free columns; NaN rows and
    columns for fixed ones."""
    corr = np.full((3, 3), np.nan)
    pos = {j: i for i, j in enumerate(sp.free)}
    physical = [j for j in range(3) if j in pos]
    corr[np.ix_(physical, physical)] = fitstats.correlation(cov)[np.ix_([pos[j] for j in physical], [pos[j] for j in physical])]
    return corr


def _estimates(names, fixed, sp: _Split, beta, se, corr, tq, diversity, warns) -> tuple[Estimate, ...]:
    """(I, R1, R2) as estimates, the fixed ones as given; the flags' warnings go to warns."""
    pos = {j: i for i, j in enumerate(sp.free)}
    out = []
    for j, name in enumerate(names):
        if name in fixed:
            v = float(fixed[name])
            out.append(Estimate(name=name, value=v, stderr=0.0, ci95=(v, v), fixed=True, unit=UNITS[j], note="fixed"))
            continue
        i = pos[j]
        v, s = float(beta[i]), float(se[i])
        rel = s / abs(v) if v != 0 else math.inf
        why = _flags(j, names, corr, pos, rel, diversity)
        note = "; ".join(why)
        if why:
            warns.append(f"{name} is not identifiable: {note}")
        out.append(Estimate(name=name, value=v, stderr=s, ci95=(v - tq * s, v + tq * s), identifiable=not why,
                            unit=UNITS[j], note=note))
    return tuple(out)


def identify(records: Sequence[Record], kind: str = "inertia-track", method: str = "integral", *,
             fixed: dict[str, float] | None = None, min_frequency: float = 1.0,
             max_frequency: float | None = None, window: float | None = None,
             sg_window: int | None = None, fit_offset: bool = True, block_length: int | None = None,
             stderr: str = "sandwich", n_boot: int = 400, seed: int = 0) -> Identification:
    """Identify (I, R1, R2) of the inertia track or the free decoupler from one or more records.

    records : Record(t [s], dp [Pa], q [m^3/s]); several records (e.g. excitation levels) are fitted
        jointly, which is what separates R1 from R2.
    kind : "inertia-track" -> (Ii, Ri1, Ri2); "decoupler" -> (Id, Rd1, Rd2).
    method : "integral" (window means, default) or "derivative" (Savitzky-Golay dQ/dt).
    fixed : {name: value} held fixed (SI), e.g. {"Ri2": 0.0}; the others are fitted.
    min_frequency : [Hz] lowest excitation frequency; each record must span 3 periods of it.
    max_frequency : [Hz] top of the excitation band; default estimated from dp (module docstring).
    window : [s] integral window T, default max(1/(2 max_frequency), 10 dt).
    sg_window : [samples, odd] derivative filter window; default from max_frequency and fs.
    fit_offset : fit a constant pressure offset per record (nuisance).
    block_length : [samples] blocks for the standard errors; default 20 x window, >= 10 blocks/record.
    stderr : "sandwich" (block HAC) or "bootstrap" (seeded block bootstrap, n_boot replicates).
    Phases: options checked, records validated, the joint design stacked (`_stack`), the normal
    equations solved (`_Split.solve`, SVD least squares when ill-conditioned), the covariance,
    the predictions and the estimates with their flags.
    """
    names, fixed = _check_options(kind, method, stderr, min_frequency, fixed)
    records = list(records)
    if not records:
        raise InputError("no records given")
    checked = [_validate(r, min_frequency) for r in records]
    fmax = float(max_frequency) if max_frequency else max(math.sqrt(3) * _f_rms(dp, dt) for _, dp, _, dt in checked)
    warns: list[str] = []
    nr = len(records)
    st = _stack(records, checked, method, fmax, window=window, sg_window=sg_window, fit_offset=fit_offset,
                block_length=block_length)
    p_all = st.p_all
    gblocks = st.gblocks
    block_rec = np.concatenate(st.block_rec)
    n_blocks = gblocks.shape[0]
    fix = [j for j in range(3) if names[j] in fixed]
    sp = _Split(free=[j for j in range(p_all) if j >= 3 or names[j] not in fixed], fix=fix,
                vfix=np.array([fixed[names[j]] for j in fix]), y=p_all)
    gsum = gblocks.sum(axis=0)
    beta, bread, _, cond = sp.solve(gsum)
    if beta is None or cond > 1e5:
        beta, cond = _lstsq(st.designs, sp.free, sp.fix, sp.vfix, fit_offset, p_all)
        if beta is None:
            raise InputError("the regressors are linearly dependent: I, R1, R2 cannot be identified "
                             "(is the flow excitation degenerate?)")
        bread = np.linalg.pinv(sp.reduce(gsum)[0])
    cov, se_method = _covariance(sp, gblocks, block_rec, beta, bread, nr, stderr, n_boot, seed)
    se = fitstats.standard_errors(cov)
    from scipy.special import stdtrit  # scipy.stats.t.ppf's own function, without importing scipy.stats (1 s)

    tq = float(stdtrit(max(n_blocks - len(sp.free), 1), 0.975))
    if n_blocks < 30:
        warns.append(f"only {n_blocks} blocks for the standard errors: they are rough (use longer records)")
    full = np.zeros(p_all)
    full[sp.free] = beta
    full[sp.fix] = sp.vfix
    offsets = tuple(float(full[3 + r]) if fit_offset else 0.0 for r in range(nr))
    predicted, measured, r2, nrmse = _predictions(st, full, offsets)
    kurt = (st.q_m4 / st.q_n) / (st.q_m2 / st.q_n) ** 2
    diversity = math.sqrt(max(kurt / 1.5 - 1.0, 0.0))
    corr = _physical_correlation(cov, sp)
    estimates = _estimates(names, fixed, sp, beta, se, corr, tq, diversity, warns)
    if r2 < 0.9:
        warns.append(f"poor fit of the pressure difference: R^2 = {r2:.3f}")
    if cond > 1e4:
        warns.append(f"ill-conditioned design: condition number {cond:.3g} of the scaled regressors")
    return Identification(
        kind=kind, method=method, estimates=estimates, correlation=corr, condition_number=float(cond),
        r2=float(r2), nrmse=float(nrmse), n_samples=int(sum(c[0].size for c in checked)), n_records=nr,
        stderr_method=se_method, warnings=tuple(warns), predicted=tuple(predicted), time=tuple(st.times),
        measured=tuple(measured), offsets=offsets, window=float(np.mean(st.windows)), max_frequency=fmax,
        amplitude_diversity=float(diversity), n_blocks=int(n_blocks))


def _lstsq(designs, free, fix, vfix, fit_offset, p_all):
    """Fallback: SVD least squares on the stacked, column-scaled design (holds all rows)."""
    blocks, ys = [], []
    for r, a in enumerate(designs):
        x = np.zeros((a.shape[1], p_all))
        x[:, :3] = a[:3].T
        if fit_offset:
            x[:, 3 + r] = 1.0
        yv = a[3] - (x[:, fix] @ vfix if fix else 0.0)
        blocks.append(x[:, free])
        ys.append(yv)
    x = np.concatenate(blocks)
    yv = np.concatenate(ys)
    d = np.sqrt(np.sum(x**2, axis=0))
    if np.any(d == 0):
        return None, math.inf
    bs, _, rank, sv = np.linalg.lstsq(x / d, yv, rcond=None)
    if rank < x.shape[1]:
        return None, math.inf
    return bs / d, float(sv[0] / sv[-1])


__all__ = ["Record", "Estimate", "Identification", "identify", "resample_uniform", "flow_from_displacement",
           "track_geometry_estimate", "decoupler_mass_estimate", "TrackGeometryEstimate",
           "DecouplerMassEstimate", "NAMES", "UNITS"]
