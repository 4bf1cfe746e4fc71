"""Time grids of the shot span, one row per point: uniform, coarsened, refined, full from half,
and adapted to the orbit (equidistributing SDIRK2's local error)."""

from __future__ import annotations

import numpy as np
from numba import njit

from hem_cli.core.orbits import parallel
from hem_cli.core.orbits.kernels import FASTMATH as _FMA
from hem_cli.core.orbits.model import STAGE_TOL, OrbitModel

_SHARP = 3.0  # re-grid an orbit whose peak error density exceeds this times its mean


def uniform_grids(T, M, L=None):
    """Uniform grids of M steps over [0, T_i] per point: TG (n, L), NS (n,)."""
    L = M + 1 if L is None else L
    TG = np.zeros((T.size, L))
    TG[:, :M + 1] = T[:, None] * (np.arange(M + 1) / M)[None, :]
    return TG, np.full(T.size, M, dtype=np.int64)


def coarsen(TG, NS, floor):
    """Every k-th node, k = 4 or less so that at least `floor` steps remain (k = 1: as is): the
    refinement that follows can settle on fewer steps than before, or on as many."""
    k = np.clip(NS // floor, 1, 4)
    k = 2 ** np.floor(np.log2(k)).astype(np.int64)
    m = NS // k
    out = np.zeros((NS.size, int(m.max()) + 1))
    for i in range(NS.size):
        out[i, :m[i] + 1] = TG[i, :NS[i] + 1:k[i]]
    return out, m


def refine(TG, NS):
    """Bisect every step: twice the steps on the same density."""
    n = NS.size
    L = 2 * int(NS.max()) + 1
    out = np.zeros((n, L))
    for i in range(n):
        t = TG[i, :NS[i] + 1]
        out[i, 0:2 * NS[i] + 1:2] = t
        out[i, 1:2 * NS[i]:2] = 0.5 * (t[1:] + t[:-1])
    return out, 2 * NS


def full_grid(TG, NS, T):
    """Half-period grids -> full-period grids (the second half shifted by T/2)."""
    out = np.zeros((NS.size, 2 * int(NS.max()) + 1))
    full_grids(TG, NS, T, out)
    return out, 2 * NS


def adapted_grids(mod: OrbitModel, idx, Y0, TG, NS):
    """New grids, same step counts, equidistributing the local error of the orbit from Y0.

    SDIRK2's local error per step is ~ h^3 |y'''|, so equal errors per step need the step
    density |y'''|^(1/3): y''' (scaled states, 2-norm) from the third divided differences of the
    marched states, each step taking the largest of the three windows that contain it. The
    density is floored at a quarter of its mean, so at least a fifth of the steps stay spread
    evenly; sharp events (the plate meeting its cage, the pressure jump that follows) get the
    rest. (On the benchmark sweep, against grids equidistributing the scaled arclength: the same
    stability decisions, K* within 2e-4, 30 % fewer steps per period once K* has converged.)
    Returns the grids and, per point, sharp: the peak density exceeds _SHARP times its mean (or
    the march failed); a smooth orbit gains little from re-gridding.
    """
    TG = np.ascontiguousarray(TG)
    REC, _, its = parallel.record(mod.kpar(idx), mod.X[idx], mod.w[idx], mod.Kr[idx], mod.Br[idx],
                            np.ascontiguousarray(Y0), mod.sc[idx], TG, NS, STAGE_TOL)
    out = TG.copy()
    ratio = np.full(idx.size, np.inf)
    error_grids(REC, TG, NS, mod.sc[idx], mod.ns, its >= 0, out, ratio)
    return out, ratio > _SHARP


def widen(TG, L):
    """TG with at least L columns (zeros appended; TG itself when it has them: no copy)."""
    return TG if TG.shape[1] >= L else np.pad(TG, ((0, 0), (0, L - TG.shape[1])))


def put_grids(TG, NS, rows, TGs, NSs):
    """TG, NS with the given rows replaced by the grids TGs, NSs: NS in place, TG in place too
    where it is wide enough (else a widened copy); returns TG."""
    TG = widen(TG, TGs.shape[1])
    TG[rows] = 0.0
    TG[rows, :TGs.shape[1]] = TGs
    NS[rows] = NSs
    return TG


def period_grids(T, M):
    """Uniform grids of M[i] steps over one period T[i] per point: TG (n, L), NS (n,)."""
    NS = np.asarray(M, np.int64)
    k = np.arange(int(NS.max()) + 1)
    return np.where(k[None, :] <= NS[:, None], (T / NS)[:, None] * k[None, :], 0.0), NS


# ------------------------------------------------------------------ compiled


@njit(cache=True, nogil=True, fastmath=_FMA)
def full_grids(TG, NS, T, out):
    """Half-period grids TG -> full-period grids out (the second half shifted by T/2)."""
    for i in range(NS.shape[0]):
        m = NS[i]
        for k in range(m + 1):
            out[i, k] = TG[i, k]
        for k in range(1, m + 1):
            out[i, m + k] = TG[i, k] + 0.5 * T[i]


@njit(cache=True, nogil=True, fastmath=_FMA)
def error_grids(REC, TG, NS, SC, ns, ok, out, ratio):
    """New grids (into out, rows of points with ok False left alone) of the same step counts,
    equidistributing the local error of the recorded orbits REC; see `grids.adapted_grids`."""
    for j in range(NS.shape[0]):
        if not ok[j]:
            continue
        m = NS[j]
        t = TG[j]
        rho = np.full(m, 1e-300)
        for q in range(m - 2):  # third divided difference over nodes q..q+3
            s2 = 0.0
            for i in range(ns):
                z0, z1 = REC[j, q, i] / SC[j, i], REC[j, q + 1, i] / SC[j, i]
                z2, z3 = REC[j, q + 2, i] / SC[j, i], REC[j, q + 3, i] / SC[j, i]
                a1 = (z1 - z0) / (t[q + 1] - t[q])
                b1 = (z2 - z1) / (t[q + 2] - t[q + 1])
                c1 = (z3 - z2) / (t[q + 3] - t[q + 2])
                a2 = (b1 - a1) / (t[q + 2] - t[q])
                b2 = (c1 - b1) / (t[q + 3] - t[q + 1])
                d3 = (b2 - a2) / (t[q + 3] - t[q])
                s2 += d3 * d3
            e = s2 ** (1.0 / 6.0)  # the cube root of the third derivative's norm
            for k in range(q, q + 3):
                rho[k] = max(rho[k], e)
        total = 0.0
        for k in range(m):
            total += rho[k] * (t[k + 1] - t[k])
        floor = 0.25 * total / (t[m] - t[0])
        peak = 0.0
        for k in range(m):
            peak = max(peak, rho[k])
        ratio[j] = peak / (total / (t[m] - t[0]))
        cum = np.empty(m + 1)
        cum[0] = 0.0
        for k in range(m):
            cum[k + 1] = cum[k] + max(rho[k], floor) * (t[k + 1] - t[k])
        if not np.isfinite(cum[m]):
            continue
        out[j, 0] = t[0]
        k = 0
        for q in range(1, m):
            target = cum[m] * q / m
            while k < m - 1 and cum[k + 1] < target:
                k += 1
            out[j, q] = t[k] + (t[k + 1] - t[k]) * (target - cum[k]) / (cum[k + 1] - cum[k])
        out[j, m] = t[m]
