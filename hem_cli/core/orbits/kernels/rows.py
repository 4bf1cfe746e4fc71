"""The kernels' entry points: a set of points (one row of `par` a point) marched, shot by
Newton or recorded serially into preallocated outputs, with the GIL released, so that `parallel`
can share the points of a call out over a few Python threads. Every point is computed
independently of the others, so results do not depend on the number of threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hem_cli.core.orbits.kernels.layout import P_GAP, P_HAS_DEC, FASTMATH
from hem_cli.core.orbits.kernels.rhs import force_at
from hem_cli.core.orbits.kernels.sdirk import march_one, march_adaptive


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def march_rows(par, X, w, Kr, Br, Y0, SC, TG, NS, reps, sens, spec, tol, rows, yT, S, Fk, its):
    """`march` for the points rows, serially, into the preallocated outputs (no GIL held).
    S and Fk, updated every step, are accumulated in this thread's own arrays and copied out
    per point: in the shared outputs, rows of points on different threads share cache lines."""
    ny = Y0.shape[1]  # n_states of every row of par
    dummy = np.zeros((1, ny))
    W = np.empty((17, max(8, ny)))
    SW = np.empty((3, ny, ny))
    Sl = np.zeros((ny, ny))
    Fl = np.zeros(Fk.shape[1:])
    FW = np.zeros(Fk.shape[1:])
    Fa = np.zeros(Fk.shape[1:])
    y = np.zeros(ny)
    for q in range(rows.shape[0]):
        i = rows[q]
        for k in range(ny):
            y[k] = Y0[i, k]
        Fa[:, :] = 0.0
        worst = 0
        for _ in range(reps[i]):
            it = march_one(par[i], X[i], w[i], Kr[i], Br[i], y, SC[i], TG[i], NS[i], sens, spec,
                            dummy, yT[i], Sl, Fl, tol, W, SW, FW)
            if it < 0:
                worst = -1
                break
            worst = max(worst, it)
            Fa[:, :] += Fl
            for k in range(ny):
                y[k] = yT[i, k]
        its[i] = worst
        S[i] = Sl
        Fk[i] = Fa / reps[i]


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def newton_rows(par, X, w, Kr, Br, Y0, SC, TG, NS, sgn, ns, tol, maxit, r0, spec_from, stol, rows,
                 Y, S_out, res, Fk_out, conv):
    """`newton` for the points rows, each solved to the end before the next (no GIL held)."""
    ny = Y0.shape[1]  # n_states of every row of par
    dummy = np.zeros((1, ny))
    W = np.empty((17, max(8, ny)))
    SW = np.empty((3, ny, ny))
    FW = np.zeros(Fk_out.shape[1:])
    S = np.zeros((ny, ny))
    Fk = np.zeros(Fk_out.shape[1:])
    yT = np.zeros(ny)
    y = np.zeros(ny)
    ybase = np.zeros(ny)
    yacc = np.zeros(ny)
    dstep = np.zeros(ny)
    G = np.zeros(ny)
    on = rows.shape[0] >= 0  # True and False typed as run-time bools: the march compiles once
    off = not on
    for q in range(rows.shape[0]):
        i = rows[q]
        gap = par[i, P_GAP] if par[i, P_HAS_DEC] != 0.0 else 1.0
        for k in range(ny):
            y[k] = Y0[i, k]
            yacc[k] = y[k]
        rbase = np.inf
        lam = 1.0
        rlast = r0[i]
        res[i] = np.inf
        conv[i] = False
        have = False  # the last accepted march computed the harmonics
        for _ in range(maxit):
            want = rlast < spec_from
            its = march_one(par[i], X[i], w[i], Kr[i], Br[i], y, SC[i], TG[i], NS[i], on, want, dummy,
                             yT, S, Fk, stol, W, SW, FW)
            r = 0.0
            for k in range(ns):
                G[k] = yT[k] + sgn * y[k]
                r = max(r, abs(G[k]) / SC[i, k])
            if its < 0 or not (r < np.inf):
                r = np.inf
            if r >= rbase and lam > 1.0 / 16 and rbase < np.inf:  # refused: halve the step
                lam *= 0.5
                for k in range(ny):
                    y[k] = ybase[k] + lam * dstep[k]
                continue
            res[i] = r
            rlast = r
            S_out[i] = S
            have = want
            if want:
                Fk_out[i] = Fk
            for k in range(ny):
                yacc[k] = y[k]
            if r < tol:
                conv[i] = True
                break
            if not (r < np.inf):
                break
            # least-squares (pseudo-inverse) step in scaled variables: a plate held in its cage
            # is a neutral direction (multiplier 1, M - I singular) that plain solve amplifies
            As = np.empty((ns, ns))
            b = np.empty(ns)
            for a in range(ns):
                b[a] = -G[a] / SC[i, a]
                for c in range(ns):
                    As[a, c] = (S[a, c] + (sgn if a == c else 0.0)) * SC[i, c] / SC[i, a]
            if not np.all(np.isfinite(As)):
                break
            d = np.linalg.pinv(As, 1e-10) @ b
            for k in range(ny):
                dstep[k] = d[k] * SC[i, k] if k < ns else 0.0
            if not np.all(np.isfinite(dstep)):
                break
            if par[i, P_HAS_DEC] != 0.0 and abs(dstep[3]) > 0.25 * gap:
                f = 0.25 * gap / abs(dstep[3])
                for k in range(ny):
                    dstep[k] *= f
            for k in range(ny):
                ybase[k] = y[k]
                y[k] += dstep[k]
            rbase = r
            lam = 1.0
        if not have and res[i] < np.inf:  # K* of the last accepted iterate: that march again
            march_one(par[i], X[i], w[i], Kr[i], Br[i], yacc, SC[i], TG[i], NS[i], off, on, dummy,
                       yT, S, Fk, stol, W, SW, FW)
            Fk_out[i] = Fk
        for k in range(ny):
            Y[i, k] = y[k]


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def record_rows(par, X, w, Kr, Br, Y0, SC, TG, NS, tol, rows, REC, F, its):
    """`record` for the points rows, serially, into the preallocated outputs (no GIL held)."""
    ny = Y0.shape[1]  # n_states of every row of par
    yT = np.zeros(ny)
    S = np.zeros((ny, ny))
    Fk = np.zeros((2, 1))
    FW = np.zeros((2, 1))
    W = np.empty((17, max(8, ny)))
    SW = np.empty((3, ny, ny))
    off = rows.shape[0] < 0  # False, typed as a run-time bool: the march compiles once, not twice
    for q in range(rows.shape[0]):
        i = rows[q]
        its[i] = march_one(par[i], X[i], w[i], Kr[i], Br[i], Y0[i], SC[i], TG[i], NS[i], off, off,
                            REC[i], yT, S, Fk, tol, W, SW, FW)
        for k in range(NS[i] + 1):
            F[i, k] = force_at(par[i], Kr[i], Br[i], X[i], w[i], TG[i, k], REC[i, k])



@njit(cache=True, nogil=True, fastmath=FASTMATH)
def adaptive_rows(par, X, w, Kr, Br, T, Y0, SC, cycles, rtol, h0, tol, rows, yT, Fk, steps, TG):
    """`parallel.march_adaptive` for the points rows, serially, into the preallocated outputs."""
    ny = Y0.shape[1]  # n_states of every row of par
    W = np.empty((17, max(8, ny)))
    SW = np.zeros((3, ny, ny))
    Fl = np.zeros(Fk.shape[1:])
    y = np.zeros(ny)
    for q in range(rows.shape[0]):
        i = rows[q]
        for k in range(ny):
            y[k] = Y0[i, k]
        Fl[:, :] = 0.0
        steps[i] = march_adaptive(par[i], X[i], w[i], Kr[i], Br[i], T[i], y, SC[i], cycles[i], rtol, h0[i],
                                   Fl, tol, W, SW, TG[i])
        for k in range(ny):
            yT[i, k] = y[k]
        span = cycles[i] * T[i]
        for a in range(2):
            for m in range(Fl.shape[1]):
                Fk[i, a, m] = Fl[a, m] / span
