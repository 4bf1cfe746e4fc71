"""Compiled (numba) time stepping and Newton shooting of the LP model with a mass on it, driven
by a force (`core.engine`).

State z = (x, v, P1, Qi, Qd, xd) [m, m/s, Pa, m^3/s, m^3/s, m]: the mass's displacement about its
static position (positive in compression) and velocity, then the fluid's states of
`kernels` (Qd = xd = 0 without a decoupler). The fluid's right-hand side and the transmitted
force are the displacement-driven kernels' own (`kernels.fluid_rhs`, `kernels.force_as`, on the same
packed parameters `par`), with x and dx/dt taken from the state instead of a prescribed sine:

    dx/dt = v,    m dv/dt = F0 sin(w t) - F(x, v, P1, Qd, xd),

F the mount's transmitted force (DESIGN 4.2), Kr and Br the rubber's per point as in `kernels`.
The Jacobian is written out from the fluid's entries `fluid_rhs` leaves in g (the kernels'
elimination in `kernels` documents them), the x column (dP = (1 + C1/C2) P1 - (Ap/C2) x) and the force's derivatives in its
two forms (plate outside / inside its gap); each Newton iteration solves the 6 x 6 system by
Gaussian elimination with partial pivoting. Time marching is the same L-stable SDIRK2
(`kernels.GAMMA`) with full Newton on each stage and the sensitivity dz(t)/dz(0) carried through
the stages; a step whose stage Newton fails is taken as 2, 4, ..., 64 substeps. The cavitation
model is not carried (its upper-chamber compliance is not in this Jacobian).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hem_cli.core.orbits import kernels as _k
from hem_cli.core.orbits.kernels import (GAMMA, P_A, P_AD, P_AP, P_AP_C2, P_C1, P_GAP, P_HAS_DEC, P_INV_AD,
                                         P_INV_C1, P_INV_C2, P_INV_ID, P_INV_II, P_RD1, P_RD2)

NZ = 6
_FMA = {"contract"}


@njit(cache=True, fastmath=_FMA)
def _frhs(par, m, F0, Kr, Br, s, z, f, J, y4, f4, g):
    """f = dz/dt at sin(w t) = s and state z; J its Jacobian (6 x 6); returns the transmitted force."""
    x, v = z[0], z[1]
    for i in range(4):
        y4[i] = z[2 + i]
    _k.fluid_rhs(par, x, v, y4, f4, g)
    out = _k.plate_outside(par, y4)
    F = _k.force_as(par, Kr, Br, x, v, y4, out)
    f[0] = v
    f[1] = (F0 * s - F) / m
    for i in range(4):
        f[2 + i] = f4[i]
    for i in range(NZ):
        for j in range(NZ):
            J[i, j] = 0.0
    iC1, a, ApC2, iIi = par[P_INV_C1], par[P_A], par[P_AP_C2], par[P_INV_II]
    Ap = par[P_AP]
    has = par[P_HAS_DEC] != 0.0
    J[0, 1] = 1.0
    J[2, 1] = Ap * iC1
    J[2, 3] = -iC1
    J[3, 0] = -ApC2 * iIi
    J[3, 2] = a * iIi
    J[3, 3] = -g[0]
    dFx, dFv, dFP1, dFQd = Kr, Br, Ap, 0.0
    if has:
        iId = par[P_INV_ID]
        J[2, 4] = -iC1
        J[4, 0] = -ApC2 * iId
        J[4, 2] = a * iId
        J[4, 4] = -g[1]
        J[4, 5] = -g[2]
        J[5, 4] = par[P_INV_AD]
        if not out:
            Ad = par[P_AD]
            dFx = Kr + Ad * ApC2
            dFP1 = Ap - Ad - Ad * par[P_C1] * par[P_INV_C2]
            dFQd = Ad * (par[P_RD1] + 2.0 * par[P_RD2] * abs(z[4]))
    im = 1.0 / m
    J[1, 0] = -dFx * im
    J[1, 1] = -dFv * im
    J[1, 2] = -dFP1 * im
    J[1, 4] = -dFQd * im
    return F


@njit(cache=True, fastmath=_FMA)
def _lu(A, piv):
    """LU factorisation of A (n x n) in place, partial pivoting; False if singular."""
    n = A.shape[0]
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        if not (big > 0.0):
            return False
        piv[k] = p
        if p != k:
            for j in range(n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            A[i, k] *= inv
            l = A[i, k]
            if l != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= l * A[k, j]
    return True


@njit(cache=True, fastmath=_FMA)
def _lus(A, piv, b):
    """Solve with the factors of `_lu`, b overwritten by the solution."""
    n = A.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= A[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]


@njit(cache=True, fastmath=_FMA)
def _stage(par, m, F0, Kr, Br, s, B, c, Y, isc, gap, tol, f, J, A, piv, r, y4, f4, g):
    """Newton on Y = B + c f(Y) in place; A, piv left at the factors of I - c J at the last
    iterate. Returns the iterations, or -1."""
    for it in range(30):
        _frhs(par, m, F0, Kr, Br, s, Y, f, J, y4, f4, g)
        for i in range(NZ):
            r[i] = B[i] + c * f[i] - Y[i]
            for j in range(NZ):
                A[i, j] = (1.0 if i == j else 0.0) - c * J[i, j]
        if not _lu(A, piv):
            return -1
        _lus(A, piv, r)
        done = _k.newton_increment(Y, r, NZ, isc, 5, gap, tol)
        if done != 0:
            return it + 1 if done > 0 else -1
    return -1


@njit(cache=True, fastmath=_FMA)
def _step(par, m, F0, Kr, Br, w, t, h, z, S, sens, isc, gap, tol, Y1, Y2, B2, f, r, y4, f4, g, J, A, piv, S1,
          col):
    """One SDIRK2 step from (t, z) over h; z and S (if sens) updated in place (the rest: work
    arrays). Returns False when a stage did not converge (z, S then partly updated)."""
    k = (1.0 - GAMMA) / GAMMA
    c = GAMMA * h
    _frhs(par, m, F0, Kr, Br, math.sin(w * t), z, f, J, y4, f4, g)
    for i in range(NZ):
        Y1[i] = z[i] + c * f[i]
    if _stage(par, m, F0, Kr, Br, math.sin(w * (t + c)), z, c, Y1, isc, gap, tol, f, J, A, piv, r,
              y4, f4, g) < 0:
        return False
    if sens:
        for j in range(NZ):
            for i in range(NZ):
                col[i] = S[i, j]
            _lus(A, piv, col)
            for i in range(NZ):
                S1[i, j] = col[i]
    for i in range(NZ):
        B2[i] = z[i] + k * (Y1[i] - z[i])
        Y2[i] = z[i] + (Y1[i] - z[i]) / GAMMA
    if _stage(par, m, F0, Kr, Br, math.sin(w * (t + h)), B2, c, Y2, isc, gap, tol, f, J, A, piv, r,
              y4, f4, g) < 0:
        return False
    if sens:
        for j in range(NZ):
            for i in range(NZ):
                col[i] = S[i, j] + k * (S1[i, j] - S[i, j])
            _lus(A, piv, col)
            for i in range(NZ):
                S[i, j] = col[i]
    for i in range(NZ):
        z[i] = Y2[i]
    return True


@njit(cache=True, fastmath=_FMA)
def march(par, m, F0, Kr, Br, w, z0, t0, h, n, sc, sens, tol, rec, frec):
    """March n SDIRK2 steps of size h from (t0, z0). Returns (ok, z(t0 + n h), S = dz/dz0);
    with rec.shape[0] > n the states at the n + 1 nodes into rec and the transmitted force
    there into frec."""
    Y1, Y2, B2, f, r = np.zeros(NZ), np.zeros(NZ), np.zeros(NZ), np.zeros(NZ), np.zeros(NZ)
    y4, f4, g = np.zeros(4), np.zeros(4), np.zeros(8)
    J = np.zeros((NZ, NZ))
    A = np.zeros((NZ, NZ))
    piv = np.zeros(NZ, np.int64)
    S = np.eye(NZ)
    S1 = np.zeros((NZ, NZ))
    Ss = np.zeros((NZ, NZ))
    col = np.zeros(NZ)
    isc = 1.0 / sc
    z = z0.copy()
    zs = np.zeros(NZ)
    gap = par[P_GAP] if par[P_HAS_DEC] != 0.0 else 0.0
    record = rec.shape[0] > n
    if record:
        for i in range(NZ):
            rec[0, i] = z[i]
    for q in range(n):
        t = t0 + q * h
        for i in range(NZ):
            zs[i] = z[i]
        if sens:
            Ss[:, :] = S
        sub = 1
        while True:
            hs = h / sub
            good = True
            for u in range(sub):
                if not _step(par, m, F0, Kr, Br, w, t + u * hs, hs, z, S, sens, isc, gap, tol, Y1, Y2, B2, f, r,
                             y4, f4, g, J, A, piv, S1, col):
                    good = False
                    break
            if good:
                break
            for i in range(NZ):
                z[i] = zs[i]
            if sens:
                S[:, :] = Ss
            sub *= 2
            if sub > 64:
                return False, z, S
        if record:
            for i in range(NZ):
                rec[q + 1, i] = z[i]
    if record:
        for q in range(n + 1):
            for i in range(NZ):
                Y1[i] = rec[q, i]
            frec[q] = _frhs(par, m, F0, Kr, Br, math.sin(w * (t0 + q * h)), Y1, f, J, y4, f4, g)
    return True, z, S
