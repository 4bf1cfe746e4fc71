"""The linear solve of an SDIRK stage's Newton iteration, (I - c Jf) d = r, with the
sparsity of the LP model's Jacobian Jf eliminated by hand (compiled, numba); a wall chain's
branches are eliminated first (`_wall_reduce`), which leaves the fluid's elimination with
1/C1 -> K_e(c) and a -> a_e(c). The Jacobian's non-constant entries g come from `rhs.fluid_rhs`.
"""

from __future__ import annotations

from numba import njit

from hem_cli.core.orbits.kernels.layout import (P_C1, P_HAS_DEC, P_A, P_INV_II, P_INV_C1, P_INV_ID, P_INV_AD,
                                                P_INV_C2, P_CAV, P_NW, P_WALL, Y_WALL, FASTMATH)


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def _wall_reduce(par, c, r):
    """Eliminate the wall's branches from (I - c Jf) d = r: r[0..2] replaced in place by the
    fluid's right-hand sides, and (a_e, K_e) returned, with which the fluid's rows have the form
    they have without a wall (a -> a_e, 1/C1 -> K_e). Branch j's row gives
    d_sigma_j = (r_sigma_j - c k_j s) / (1 + c / tau_j), s = d_Qi + d_Qd (`_wall_back`); with
    K_e = 1/C1 + sum k_j / (1 + c/tau_j), K_s = K_e - 1/C1, A1 = sum r_sigma_j / (tau_j + c),
    A2 = sum r_sigma_j / (1 + c/tau_j), rho = C1/C2: row 0 becomes d0 + c K_e s = r0 - c A1, and
    rows 1, 2 take s out through row 0: a_e = 1 + 1 / (C2 K_e),
    r_i += c rho (K_s r0' / K_e - A2) / I_i (I_i = Ii, Id)."""
    nw = int(par[P_NW])
    Ke = par[P_INV_C1]
    A1 = 0.0
    A2 = 0.0
    for j in range(nw):
        it = par[P_WALL + nw + j]
        q = 1.0 / (1.0 + c * it)
        rs = r[Y_WALL + j] * q
        Ke += par[P_WALL + j] * q
        A1 += rs * it
        A2 += rs
    r[0] -= c * A1
    e = c * par[P_C1] * par[P_INV_C2] * ((Ke - par[P_INV_C1]) * r[0] / Ke - A2)
    r[1] += e * par[P_INV_II]
    if par[P_HAS_DEC] != 0.0:
        r[2] += e * par[P_INV_ID]
    return 1.0 + par[P_INV_C2] / Ke, Ke


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def _wall_back(par, c, r, d):
    """The branches' d_sigma_j from the fluid's solution d (see `_wall_reduce`)."""
    nw = int(par[P_NW])
    s = d[1] + d[2] if par[P_HAS_DEC] != 0.0 else d[1]
    for j in range(nw):
        d[Y_WALL + j] = (r[Y_WALL + j] - c * par[P_WALL + j] * s) / (1.0 + c * par[P_WALL + nw + j])


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def _fluid_jac(par, g):
    """(a, 1/C1, j00) of the Jacobian: the constants (j00 = 0), or with the cavitation model the
    P1-dependent entries g[4], g[3], g[5] that `fluid_rhs` left (see solve_shifted)."""
    if par[P_CAV] != 0.0:
        return g[4], g[3], g[5]
    return par[P_A], par[P_INV_C1], 0.0


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def solve_shifted(par, c, g, r, d):
    """Solve (I - c Jf) d = r, with Jf the Jacobian of f (sparsity eliminated by hand):

    Jf = [[j00, -1/C1, -1/C1, 0], [a/Ii, -g2, 0, 0], [a/Id, 0, -g3, -g4], [0, 0, 1/Ad, 0]],
    j00 = 0 and a, C1 constant without the cavitation model (`_fluid_jac`). With a wall chain its
    branches are eliminated first (`_wall_reduce`: r is changed in place) and found last.
    """
    nw = int(par[P_NW])
    if nw > 0:
        a, iC1 = _wall_reduce(par, c, r)
        j00 = 0.0
    else:
        a, iC1, j00 = _fluid_jac(par, g)
    one = 1.0 - c * j00
    ca = c * a
    cC = c * iC1
    cai = ca * par[P_INV_II]
    iD2 = 1.0 / (1.0 + c * g[0])
    if par[P_HAS_DEC] == 0.0:
        d0 = (r[0] - cC * r[1] * iD2) / (one + cC * cai * iD2)
        d[0] = d0
        d[1] = (r[1] + cai * d0) * iD2
        d[2] = r[2]
        d[3] = r[3]
        if nw > 0:
            _wall_back(par, c, r, d)
        return
    cA = c * par[P_INV_AD]
    cad = ca * par[P_INV_ID]
    iD3 = 1.0 / (1.0 + c * g[1] + c * cA * g[2])
    r2p = r[2] - c * g[2] * r[3]
    d0 = (r[0] - cC * (r[1] * iD2 + r2p * iD3)) / (one + cC * (cai * iD2 + cad * iD3))
    d2 = (r2p + cad * d0) * iD3
    d[0] = d0
    d[1] = (r[1] + cai * d0) * iD2
    d[2] = d2
    d[3] = r[3] + cA * d2
    if nw > 0:
        _wall_back(par, c, r, d)


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def solve_shifted_cols(par, c, g, A, out, t, dv):
    """out[:, j] = (I - c Jf)^-1 A[:, j] for the columns: the elimination of `solve_shifted`, written
    out once more with the pivots shared by the columns (a per-column call of a shared helper
    measured 5-10 % slower per step with sensitivities). With a wall chain, `solve_shifted` per column
    (t, dv: work vectors of the state's length)."""
    if par[P_NW] > 0:
        ny = A.shape[0]
        for j in range(ny):
            for i in range(ny):
                t[i] = A[i, j]
            solve_shifted(par, c, g, t, dv)
            for i in range(ny):
                out[i, j] = dv[i]
        return
    a, iC1, j00 = _fluid_jac(par, g)
    one = 1.0 - c * j00
    ca = c * a
    cC = c * iC1
    cai = ca * par[P_INV_II]
    iD2 = 1.0 / (1.0 + c * g[0])
    if par[P_HAS_DEC] == 0.0:
        iden = 1.0 / (one + cC * cai * iD2)
        for j in range(4):
            d0 = (A[0, j] - cC * A[1, j] * iD2) * iden
            out[0, j] = d0
            out[1, j] = (A[1, j] + cai * d0) * iD2
            out[2, j] = A[2, j]
            out[3, j] = A[3, j]
        return
    cA = c * par[P_INV_AD]
    cad = ca * par[P_INV_ID]
    iD3 = 1.0 / (1.0 + c * g[1] + c * cA * g[2])
    cg = c * g[2]
    iden = 1.0 / (one + cC * (cai * iD2 + cad * iD3))
    for j in range(4):
        r2p = A[2, j] - cg * A[3, j]
        d0 = (A[0, j] - cC * (A[1, j] * iD2 + r2p * iD3)) * iden
        d2 = (r2p + cad * d0) * iD3
        out[0, j] = d0
        out[1, j] = (A[1, j] + cai * d0) * iD2
        out[2, j] = d2
        out[3, j] = A[3, j] + cA * d2
