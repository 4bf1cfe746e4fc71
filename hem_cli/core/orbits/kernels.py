"""Compiled (numba) time stepping of the LP model, one excitation point per call; the `*_rows`
kernels run a set of points and release the GIL, and `parallel` shares the points of a call out
over a few Python threads.

Used by `hem_cli.core.orbits`; see its docstring for the method. The kernels are scalar and
monomorphic (float64 arrays, int64 counts), compiled once per install (`cache=True`). Every point
is computed independently of the others, so results do not depend on the number of threads.

Packed parameters `par` (float64[NPAR], made by `pack`), indexed by the P_* constants below
(numba reads module-level ints as compile-time constants): the parameters Kr .. gamma, the
contact law (RESISTANCE, SPRING, STOP) and has_decoupler (1.0 / 0.0), and derived ones that the
step's inner loops multiply by instead of dividing (the elimination of `_solve` measured 15 -> 6
ns per call): a = 1 + C1/C2, Ap/C2, 1/Ii, 1/C1, 1/Id, 1/Ad, 1/gap, E gamma/gap, 1/C2 and the
stop's time constant tau = 2 gamma sqrt(Id Ad gap / E) [s]; then the cavitation model's flag
(1.0 / 0.0) and constants G [Pa m^3], s0 [Pa], eps [Pa] (`core.cavitation`); then the wall's
branch count NW and K_g, and its 2 NW constants (below). The entry points
(`parallel.march`, `march_adaptive`, `newton`, `record`) take one `par` for all their points or
one row per point, (n, NPAR + 2 NW) (`parallel.per_point`); the `*_rows` kernels one row per
point: the points of several parameter sets of the same
structure (and wall branch count) solved in one call, as a study's batch of variants is.
State layout (offsets into y; `n_states` its length): Y_P1, Y_QI, Y_QD, Y_XD = 0..3 the fluid's
(P1, Qi, Qd, xd) [Pa, m^3/s, m^3/s, m] (Qd, xd stay zero without a decoupler), then from Y_WALL
the wall chain's branch pressures sigma_j [Pa] (`core.wall`), one a branch (a branch with k_j = 0
stays at zero), NW = par[P_NW] of them. The shot states are the first
`shot_states` (2 or 4 without a wall; all with one). With a wall chain (par[P_WALL + j] = k_j,
par[P_WALL + NW + j] = 1 / tau_j, par[P_KG] = 1/C1 + sum k_j):
    dP1/dt = K_g (Ap dx/dt - Qi - Qd) - sum sigma_j / tau_j,   dsigma_j/dt = k_j (..) - sigma_j / tau_j,
and C1 P1 in the invariant becomes C1 (P1 - sum sigma_j); the stage solve eliminates the branches
first (`_wall_reduce`), which leaves the fluid's elimination with 1/C1 -> K_e(c) and a -> a_e(c).
Without a wall: P2 = (Ap x - C1 P1) / C2 (the invariant C1 P1 + C2 P2 - Ap x = 0), or
with the cavitation model P2 = (Ap x - C1 P1 + dV(P1)) / C2 and the upper chamber's compliance
C1 + C_g(P1) (`_gas`): the Jacobian then has a non-zero (0, 0) entry and P1-dependent 1/C1 and a
entries, carried in g[3..5] (`_rhs`, `_solve`).
The rubber's force Kr x + Br dx/dt takes Kr and Br per point (arrays next to X and w), not from
`par`: a rubber whose stiffness depends on frequency (a Maxwell chain, a loss factor) has, in the
periodic steady state, the storage stiffness K'(w) and the damping K''(w) / w of its point.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hem_cli.core.lp_model import STOP_SMOOTH  # the stop's smoothing length / gap

# The helpers below take arrays but never allocate, so they are compiled without numba's
# reference counting (_nrt=False): a call with array arguments otherwise costs atomic increfs
# and decrefs of each, on cache lines the threads share (par): measured 60 ns per call of the
# right-hand side, 13 ns without.
# Fused multiply-adds allowed (and nothing else of fastmath): about 7 % less time per step with
# sensitivities and harmonics (in-process A/B); results change in the last digits only.
_FMA = {"contract"}
FASTMATH = _FMA  # the same flags, for the kernels compiled in other modules (`grids`)
GAMMA = 1.0 - math.sqrt(0.5)  # SDIRK2 (Alexander 1977), L-stable, stiffly accurate
(P_KR, P_AP, P_C1, P_C2, P_II, P_RI1, P_RI2, P_ID, P_RD1, P_RD2, P_AD, P_GAP, P_E, P_EXP, P_LAW, P_HAS_DEC,
 P_A, P_AP_C2, P_INV_II, P_INV_C1, P_INV_ID, P_INV_AD, P_INV_GAP, P_E_EXP_GAP, P_INV_C2, P_TAU,
 P_CAV, P_CAV_G, P_CAV_S0, P_CAV_EPS, P_NW, P_KG) = range(32)
NPAR = 32  # the fixed part; the wall's 2 NW values follow from P_WALL
P_WALL = NPAR
RESISTANCE, SPRING, STOP = 0.0, 1.0, 2.0  # par[P_LAW]
Y_P1, Y_QI, Y_QD, Y_XD = 0, 1, 2, 3  # the state layout (module docstring)
Y_WALL = 4


def pack(Kr, Ap, C1, C2, Ii, Ri1, Ri2, Id, Rd1, Rd2, Ad, gap, E, gamma, law, has_decoupler,
         cavitation=None, wall=None):
    """The packed parameter array `par` of the kernels (see the module docstring); cavitation:
    a `core.cavitation.Cavitation`, or None (no bubble); wall: a `core.wall.WallChain`, or None
    (the static C1)."""
    base = [Kr, Ap, C1, C2, Ii, Ri1, Ri2, Id, Rd1, Rd2, Ad, gap, E, gamma, law, has_decoupler]
    derived = [1.0 + C1 / C2, Ap / C2, 1.0 / Ii, 1.0 / C1, 1.0 / Id, 1.0 / Ad, 1.0 / gap,
               E * gamma / gap, 1.0 / C2, 2.0 * gamma * math.sqrt(Id * Ad * gap / E) if E > 0 else 0.0]
    cav = [0.0, 0.0, 1.0, 1.0] if cavitation is None else [1.0, cavitation.G, cavitation.s0, cavitation.eps]
    k, itau = wall_branches(wall)
    kg = 1.0 / C1 + float(np.sum(k))
    return np.array(base + derived + cav + [float(k.size), kg] + list(k) + list(itau), dtype=float)


def wall_branches(wall):
    """(k_j, 1 / tau_j) of the wall chain's branches (the kernels' states), as arrays."""
    if wall is None:
        return np.zeros(0), np.zeros(0)
    return np.asarray(wall.k, float), 1.0 / np.asarray(wall.tau, float)


def n_states(par) -> int:
    """The length of the state y (module docstring: the layout); par one set's or one row a point's."""
    return Y_WALL + (np.shape(par)[-1] - NPAR) // 2  # the wall's 2 NW constants follow the fixed part


def shot_states(par) -> int:
    """The states the shooting solves for, the first of y, for one set's par (NPAR + 2 NW,):
    (P1, Qi) or the fluid's four without a wall, all with one (Qd, xd then zero without a
    decoupler: multipliers 1, see `live_states`)."""
    if n_states(par) > Y_WALL:
        return n_states(par)
    return 4 if par[P_HAS_DEC] != 0.0 else 2


def live_states(par) -> np.ndarray:
    """The indices of the states that evolve (the Floquet multipliers'), for one set's par: the
    shot ones less Qd and xd where there is no decoupler."""
    idx = np.arange(shot_states(par))
    if par[P_HAS_DEC] == 0.0:
        idx = idx[(idx != Y_QD) & (idx != Y_XD)]
    return idx


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _ny(par):
    """The length of the state y (`n_states`)."""
    return Y_WALL + int(par[P_NW])


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _upow(u, gam):
    """u ** gam for u >= 0; integer gam (all our contact laws) by repeated squaring."""
    n = int(gam)
    if n == gam and 0 <= n <= 128:
        out = 1.0
        b = u
        while n > 0:
            if n & 1:
                out *= b
            b *= b
            n >>= 1
        return out
    return u ** gam


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _seff(s, eps):
    """(s_eff, r) of `core.cavitation` (the smooth positive part of s = p1 - p_v)."""
    r = math.sqrt(s * s + 4.0 * eps * eps)
    if s >= 0.0:
        return 0.5 * (s + r), r
    return 2.0 * eps * eps / (r - s), r


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _gas(par, P1):
    """(dV, C_g, dC_g/dP1) of the cavitation model at P1: `core.cavitation.gas_release`."""
    G, s0, eps = par[P_CAV_G], par[P_CAV_S0], par[P_CAV_EPS]
    se, r = _seff(s0 + P1, eps)
    se0, _ = _seff(s0, eps)
    return G / se - G / se0, G / (se * r), -2.0 * G / (r * r * r)


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _rhs(par, x, xdot, y, f, g):
    """f = dy/dt at excitation x, dx/dt and state y; g = (g2, g3, g4) the non-constant Jacobian
    entries, and with the cavitation model g[3..5] = 1 / (C1 + C_g), a + C_g / C2 and the
    (0, 0) entry df0/dP1 (see _solve)."""
    Ap, iC1, iIi = par[P_AP], par[P_INV_C1], par[P_INV_II]
    dP = par[P_A] * y[0] - par[P_AP_C2] * x
    nw = int(par[P_NW])
    if nw > 0:  # C1 (P1 - sum sigma_j) in the invariant
        ssum = 0.0
        for j in range(nw):
            ssum += y[Y_WALL + j]
        dP -= par[P_C1] * par[P_INV_C2] * ssum
    cav = par[P_CAV] != 0.0
    if cav:
        dV, Cg, dCg = _gas(par, y[0])
        dP -= dV * par[P_INV_C2]
        iC1 = 1.0 / (par[P_C1] + Cg)
        g[3] = iC1
        g[4] = par[P_A] + Cg * par[P_INV_C2]
    Qi = y[1]
    aQi = abs(Qi)
    f[1] = (dP - (par[P_RI1] + par[P_RI2] * aQi) * Qi) * iIi
    g[0] = (par[P_RI1] + 2.0 * par[P_RI2] * aQi) * iIi
    if par[P_HAS_DEC] == 0.0:
        f[0] = (Ap * xdot - Qi) * iC1
        f[2] = 0.0
        f[3] = 0.0
        g[1] = 0.0
        g[2] = 0.0
        if cav:
            g[5] = -f[0] * dCg * iC1
        if nw > 0:
            _wall_rhs(par, Ap * xdot - Qi, y, f)
        return
    Rd1, Rd2, E, gam, igap, iId = par[P_RD1], par[P_RD2], par[P_E], par[P_EXP], par[P_INV_GAP], par[P_INV_ID]
    Qd = y[2]
    xd = y[3]
    aQd = abs(Qd)
    Rinf = 0.0
    Pc = 0.0
    dc = 0.0
    dq = 0.0  # d(contact pressure) / dQd
    if par[P_LAW] == STOP:
        # penetration p = |xd| - gap > 0; Pc = sign(xd) (E/gap) ramp(p + tau h(p) dp/dt), see
        # lp_model._stop_pressure (the same law, written out with its derivatives)
        p = abs(xd) - par[P_GAP]
        if p > 0.0:
            sg = 1.0 if xd > 0.0 else -1.0
            eps = STOP_SMOOTH * par[P_GAP]
            e2 = eps * eps
            den = 1.0 / (p * p + e2)
            h = p * p * den
            dh = 2.0 * p * e2 * den * den
            v = sg * Qd * par[P_INV_AD]
            q = p + par[P_TAU] * h * v
            if q > 0.0:
                k = E * igap
                if q < eps:
                    R, dR = 0.5 * q * q / eps, q / eps
                else:
                    R, dR = q - 0.5 * eps, 1.0
                Pc = sg * k * R
                dc = k * dR * (1.0 + par[P_TAU] * v * dh)
                dq = k * dR * par[P_TAU] * h * par[P_INV_AD]
    elif E > 0.0:
        u = abs(xd) * igap
        ug1 = _upow(u, gam - 1.0) if u > 0.0 else (1.0 if gam == 1.0 else 0.0)
        if par[P_LAW] == SPRING:
            Pc = E * ug1 * (xd * igap)
            dc = par[P_E_EXP_GAP] * ug1
        else:
            Rinf = E * ug1 * u
            sg = 1.0 if xd > 0.0 else (-1.0 if xd < 0.0 else 0.0)
            dc = par[P_E_EXP_GAP] * ug1 * sg * Qd
    f[0] = (Ap * xdot - Qi - Qd) * iC1
    f[2] = (dP - (Rd1 + Rd2 * aQd + Rinf) * Qd - Pc) * iId
    f[3] = Qd * par[P_INV_AD]
    g[1] = (Rd1 + 2.0 * Rd2 * aQd + Rinf + dq) * iId
    g[2] = dc * iId
    if cav:
        g[5] = -f[0] * dCg * iC1
    if nw > 0:
        _wall_rhs(par, Ap * xdot - Qi - Qd, y, f)


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _wall_rhs(par, Q, y, f):
    """f[0] and the branches' f with the wall chain, Q = Ap dx/dt - Qi - Qd the wall's volume rate."""
    nw = int(par[P_NW])
    relax = 0.0
    for j in range(nw):
        s = y[Y_WALL + j] * par[P_WALL + nw + j]
        relax += s
        f[Y_WALL + j] = par[P_WALL + j] * Q - s
    f[0] = par[P_KG] * Q - relax


@njit(cache=True, _nrt=False, fastmath=_FMA)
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


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _wall_back(par, c, r, d):
    """The branches' d_sigma_j from the fluid's solution d (see `_wall_reduce`)."""
    nw = int(par[P_NW])
    s = d[1] + d[2] if par[P_HAS_DEC] != 0.0 else d[1]
    for j in range(nw):
        d[Y_WALL + j] = (r[Y_WALL + j] - c * par[P_WALL + j] * s) / (1.0 + c * par[P_WALL + nw + j])


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _fluid_jac(par, g):
    """(a, 1/C1, j00) of the Jacobian: the constants (j00 = 0), or with the cavitation model the
    P1-dependent entries g[4], g[3], g[5] that `_rhs` left (see _solve)."""
    if par[P_CAV] != 0.0:
        return g[4], g[3], g[5]
    return par[P_A], par[P_INV_C1], 0.0


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _solve(par, c, g, r, d):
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


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _solve_cols(par, c, g, A, out, t, dv):
    """out[:, j] = (I - c Jf)^-1 A[:, j] for the columns: the elimination of `_solve`, written
    out once more with the pivots shared by the columns (a per-column call of a shared helper
    measured 5-10 % slower per step with sensitivities). With a wall chain, `_solve` per column
    (t, dv: work vectors of the state's length)."""
    if par[P_NW] > 0:
        ny = A.shape[0]
        for j in range(ny):
            for i in range(ny):
                t[i] = A[i, j]
            _solve(par, c, g, t, dv)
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


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _stage(par, x, xdot, B, c, Y, isc, f, g, r, d, tol, maxit):
    """Newton on Y = B + c f(t, Y) in place (Y holds the guess), x and dx/dt those at the stage
    time t, converged when max |increment| * isc < tol. Returns the iterations used, or -1 if it
    did not converge. The plate's step is limited to 0.1 gap per iteration. g is left at the
    Jacobian entries of the last iterate but one, which the sensitivities use: it is within tol
    of the solution (S differs by 3e-11 relative from S with g re-evaluated at the solution, the
    multipliers by 4e-11, on the benchmark sweep's orbits; a step with sensitivities takes 12 %
    less time without that re-evaluation)."""
    ny = _ny(par)
    gap = par[P_GAP]
    for it in range(maxit):
        _rhs(par, x, xdot, Y, f, g)
        for i in range(ny):
            r[i] = B[i] + c * f[i] - Y[i]
        _solve(par, c, g, r, d)
        fac = 1.0
        if par[P_HAS_DEC] != 0.0 and abs(d[3]) > 0.1 * gap:
            fac = 0.1 * gap / abs(d[3])
        err = 0.0
        for i in range(ny):
            Y[i] += fac * d[i]
            e = abs(d[i]) * isc[i]
            if e > err:
                err = e
        if not (err < 1e300):
            return -1
        if err < tol and fac == 1.0:
            return it + 1
    return -1


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _outside(par, y):
    """The plate at or beyond its gap (the force's first form, DESIGN 4.2)."""
    return par[P_HAS_DEC] == 0.0 or abs(y[3]) >= par[P_GAP]


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _force_as(par, Kr, Br, x, xdot, y, outside):
    """Transmitted force F [N] (DESIGN 4.2) at excitation x, dx/dt and state y, in the form for
    a plate outside (True) or inside (False) its gap."""
    Ap = par[P_AP]
    P1 = y[0]
    base = Kr * x + Br * xdot
    if outside:
        return base + Ap * P1
    Ad = par[P_AD]
    V = Ap * x - par[P_C1] * P1
    if par[P_CAV] != 0.0:
        V += _gas(par, P1)[0]
    nw = int(par[P_NW])
    for j in range(nw):  # the invariant's C1 (P1 - sum sigma_j)
        V += par[P_C1] * y[Y_WALL + j]
    P2 = V * par[P_INV_C2]
    Qd = y[2]
    return base + (Ap - Ad) * (P1 - P2) + Ap * P2 + Ad * (par[P_RD1] + par[P_RD2] * abs(Qd)) * Qd


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _force(par, Kr, Br, X, w, t, y):
    """Transmitted force F [N] (DESIGN 4.2) at time t and state y."""
    return _force_as(par, Kr, Br, X * math.sin(w * t), X * w * math.cos(w * t), y,
                     _outside(par, y))


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _add_harm(Fk, wt, F, X, cs, sn):
    """Add wt * F e^{-j m w t} (m = 0..K) to Fk[:, m] (real, imaginary parts; m = 0: Fk[0, 0])
    and wt * x e^{-j w t}, x = X sin(w t), to Fk[:, K + 1]; cs, sn = cos(w t), sin(w t)."""
    wF = wt * F
    Fk[0, 0] += wF
    K1 = Fk.shape[1] - 1
    # e^{-j m w t} for odd and even m as two independent chains (each times e^{-2j w t})
    ar, ai = cs, -sn
    qr, qi = cs * cs - sn * sn, -2.0 * cs * sn
    br, bi = qr, qi
    for m in range(1, K1, 2):
        Fk[0, m] += wF * ar
        Fk[1, m] += wF * ai
        if m + 1 < K1:
            Fk[0, m + 1] += wF * br
            Fk[1, m + 1] += wF * bi
        ar, ai = ar * qr - ai * qi, ar * qi + ai * qr
        br, bi = br * qr - bi * qi, br * qi + bi * qr
    Fk[0, K1] += wt * X * sn * cs
    Fk[1, K1] -= wt * X * sn * sn


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _harm_step(par, Kr, Br, X, w, ta, ya, Fa, wa, sa, ca, tb, yb, sb, cb, Fk, yc):
    """Trapezoidal-rule contribution of the step [ta, tb] to the means Fk (see _march_one);
    sa, ca and sb, cb: sin and cos of w t at its ends, Fa the force at ta and wa the weight its
    node carries from the step before. Each node's term is added once, with the weights of both
    its steps: the node ta now, tb by the next call (or at the end of the march). Returns
    (F at tb, the weight tb carries).

    F has two forms, switching where |xd| crosses the gap (DESIGN 4.2), and jumps there; a
    trapezoid across the switch would make the quadrature first order and K* a step function of
    the parameters on a fixed grid. So a step whose ends lie on different sides is split at the
    crossing (xd interpolated linearly), each part integrated with its own form.
    """
    ny = _ny(par)
    h = tb - ta
    oa = _outside(par, ya)
    ob = _outside(par, yb)
    Fk[1, 0] += 0.5 * h * (ya[3] + yb[3])
    Xw = X * w
    Fb = _force_as(par, Kr, Br, X * sb, Xw * cb, yb, ob)
    if oa == ob:
        _add_harm(Fk, wa + 0.5 * h, Fa, X, ca, sa)
        return Fb, 0.5 * h
    gap = par[P_GAP]
    da = abs(ya[3]) - gap
    db = abs(yb[3]) - gap
    th = da / (da - db) if da != db else 0.5
    th = min(max(th, 0.0), 1.0)
    for i in range(ny):
        yc[i] = ya[i] + th * (yb[i] - ya[i])
    tc = ta + th * h
    sc_ = math.sin(w * tc)
    cc = math.cos(w * tc)
    _add_harm(Fk, wa + 0.5 * th * h, Fa, X, ca, sa)
    _add_harm(Fk, 0.5 * th * h, _force_as(par, Kr, Br, X * sc_, Xw * cc, yc, oa), X, cc, sc_)
    _add_harm(Fk, 0.5 * (1.0 - th) * h, _force_as(par, Kr, Br, X * sc_, Xw * cc, yc, ob), X, cc,
              sc_)
    return Fb, 0.5 * (1.0 - th) * h


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _sincos(z):
    """sin z, cos z; for 0 <= z < 0.25 (w times a stage's fraction of a step) by their series,
    to the z^11 and z^12 terms (truncation error < 1e-16), half the cost of the library calls."""
    if z >= 0.25:
        return math.sin(z), math.cos(z)
    q = z * z
    s = z * (1.0 - q / 6.0 * (1.0 - q / 20.0 * (1.0 - q / 42.0 * (1.0 - q / 72.0 * (
        1.0 - q / 110.0)))))
    c = 1.0 - q / 2.0 * (1.0 - q / 12.0 * (1.0 - q / 30.0 * (1.0 - q / 56.0 * (1.0 - q / 90.0 * (
        1.0 - q / 132.0)))))
    return s, c


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _step(par, X, w, t, h, sa, ca, y, fp, S, sens, isc, tol, W, SW):
    """One SDIRK2 step from (t, y) over h (sa, ca: sin, cos of w t; isc: 1 / the state scales):
    y, fp (f at the step's end; stiffly accurate, so the next step's predictor) and S (if sens)
    updated in place, W[11, :2] = sin, cos of w (t + h).
    Returns the larger Newton iteration count of the two stages, or -1 when a stage did not
    converge (y, fp, S untouched)."""
    ny = _ny(par)
    k = (1.0 - GAMMA) / GAMMA
    Y1, Y2, B2, f, g, r, d = W[1], W[2], W[3], W[4], W[6], W[7], W[8]
    S1, S2 = SW[0], SW[1]
    Xw = X * w
    c = GAMMA * h
    for i in range(ny):
        Y1[i] = y[i] + c * fp[i]
    sz, cz = _sincos(w * c)  # sin, cos of w (t + c) by rotating those at t
    s1 = sa * cz + ca * sz
    c1 = ca * cz - sa * sz
    it1 = _stage(par, X * s1, Xw * c1, y, c, Y1, isc, f, g, r, d, tol, 30)
    if it1 < 0:
        return -1
    if sens:
        _solve_cols(par, c, g, S, S1, W[15], W[16])
    for i in range(ny):
        B2[i] = y[i] + k * (Y1[i] - y[i])
        Y2[i] = y[i] + (Y1[i] - y[i]) / GAMMA
    sb = math.sin(w * (t + h))
    cb = math.cos(w * (t + h))
    it2 = _stage(par, X * sb, Xw * cb, B2, c, Y2, isc, f, g, r, d, tol, 30)
    if it2 < 0:
        return -1
    if sens:
        for i in range(ny):
            for j in range(ny):
                S2[i, j] = S[i, j] + k * (S1[i, j] - S[i, j])
        _solve_cols(par, c, g, S2, S, W[15], W[16])
    for i in range(ny):
        fp[i] = (Y2[i] - B2[i]) / c
        y[i] = Y2[i]
    W[11, 0] = sb
    W[11, 1] = cb
    return max(it1, it2)


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _copy_march(y, fp, S, Fk, y2, fp2, S2, Fk2, sens, spec):
    """Copy a march's state y and slope fp, its sensitivity S (if sens) and sums Fk (if spec)
    into y2, fp2, S2, Fk2."""
    ny = S.shape[0]
    for i in range(ny):
        y2[i] = y[i]
        fp2[i] = fp[i]
        if sens:
            for j in range(ny):
                S2[i, j] = S[i, j]
    if spec:
        for q in range(2):
            for m in range(Fk.shape[1]):
                Fk2[q, m] = Fk[q, m]


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _march_one(par, X, w, Kr, Br, y0, sc, tg, nsteps, sens, spec, rec, yT, S, Fk, tol, W, SW, FW):
    """March nsteps SDIRK2 steps over the time grid tg[0..nsteps] from y0. Writes yT, S (the
    sensitivity dy/dy0, if sens), and, if spec, Fk (2, K+2): the trapezoidal-rule means over
    [tg[0], tg[nsteps]] of F e^{-j m w t}, m = 0..K, and in column K+1 of x e^{-j w t} (real,
    imaginary parts), with Fk[1, 0] = mean xd;
    rec (nsteps + 1, ny) the states when rec.shape[0] > 1. W (17, max(8, ny)), SW (3, ny, ny) and
    FW (the shape of Fk): work space (ny = `n_states`).

    A step whose stage Newton fails (a contact the grid does not resolve: the plate would cross
    much of its gap within the step) is taken as 2, 4, ..., 64 equal substeps instead, the
    quadrature over the substeps' nodes; the orbit on a coarse grid then still exists, and
    re-gridding moves nodes to the contact. Returns max Newton iterations per stage, or -1 when
    64 substeps did not do.
    """
    ny = _ny(par)
    y, fp, ya, yc, isc = W[0], W[5], W[9], W[10], W[14]
    for i in range(ny):
        y[i] = y0[i]
        isc[i] = 1.0 / sc[i]
    if sens:
        for i in range(ny):
            for j in range(ny):
                S[i, j] = 1.0 if i == j else 0.0
    if spec:
        for m in range(Fk.shape[1]):
            Fk[0, m] = 0.0
            Fk[1, m] = 0.0
    record = rec.shape[0] > 1
    if record:
        for i in range(ny):
            rec[0, i] = y[i]
    Xw = X * w
    sa = math.sin(w * tg[0])  # sin, cos of w t at the step's start (carried from its end)
    ca = math.cos(w * tg[0])
    _rhs(par, X * sa, Xw * ca, y, fp, W[6])
    Fa = _force(par, Kr, Br, X, w, tg[0], y) if spec else 0.0  # F at the step's start, and
    wa = 0.0  # the quadrature weight its node has so far
    worst = 0
    for step in range(nsteps):
        t = tg[step]
        t1 = tg[step + 1]
        if spec:
            for i in range(ny):
                ya[i] = y[i]
        it = _step(par, X, w, t, t1 - t, sa, ca, y, fp, S, sens, isc, tol, W, SW)
        if it >= 0:
            sb, cb = W[11, 0], W[11, 1]
            if spec:
                Fa, wa = _harm_step(par, Kr, Br, X, w, t, ya, Fa, wa, sa, ca, t1, y, sb, cb, Fk,
                                    yc)
            sa, ca = sb, cb
        else:  # substeps, from the step's start (state, slope, sensitivity, sums saved)
            S0, y0s, fp0 = SW[2], W[12], W[13]
            _copy_march(y, fp, S, Fk, y0s, fp0, S0, FW, sens, spec)
            Fa0, wa0 = Fa, wa
            nsub = 2
            while True:
                ok = True
                sa2, ca2 = sa, ca
                for q in range(nsub):
                    ta = t + (t1 - t) * q / nsub
                    tb = t1 if q == nsub - 1 else t + (t1 - t) * (q + 1) / nsub
                    if spec:
                        for i in range(ny):
                            ya[i] = y[i]
                    it = _step(par, X, w, ta, tb - ta, sa2, ca2, y, fp, S, sens, isc, tol, W, SW)
                    if it < 0:
                        ok = False
                        break
                    sb, cb = W[11, 0], W[11, 1]
                    if spec:
                        Fa, wa = _harm_step(par, Kr, Br, X, w, ta, ya, Fa, wa, sa2, ca2, tb, y,
                                            sb, cb, Fk, yc)
                    sa2, ca2 = sb, cb
                    worst = max(worst, it)
                if ok:
                    sa, ca = sa2, ca2
                    break
                nsub *= 2
                if nsub > 64:
                    return -1
                _copy_march(y0s, fp0, S0, FW, y, fp, S, Fk, sens, spec)
                Fa, wa = Fa0, wa0
        if record:
            for i in range(ny):
                rec[step + 1, i] = y[i]
        worst = max(worst, it)
    for i in range(ny):
        yT[i] = y[i]
    if spec:
        _add_harm(Fk, wa, Fa, X, ca, sa)  # the last node
        span = tg[nsteps] - tg[0]
        for m in range(Fk.shape[1]):
            Fk[0, m] /= span
            Fk[1, m] /= span
    return worst


@njit(cache=True, nogil=True, fastmath=_FMA)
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
            it = _march_one(par[i], X[i], w[i], Kr[i], Br[i], y, SC[i], TG[i], NS[i], sens, spec,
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


@njit(cache=True, nogil=True, fastmath=_FMA)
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
            its = _march_one(par[i], X[i], w[i], Kr[i], Br[i], y, SC[i], TG[i], NS[i], on, want, dummy,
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
            _march_one(par[i], X[i], w[i], Kr[i], Br[i], yacc, SC[i], TG[i], NS[i], off, on, dummy,
                       yT, S, Fk, stol, W, SW, FW)
            Fk_out[i] = Fk
        for k in range(ny):
            Y[i, k] = y[k]


@njit(cache=True, nogil=True, fastmath=_FMA)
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
        its[i] = _march_one(par[i], X[i], w[i], Kr[i], Br[i], Y0[i], SC[i], TG[i], NS[i], off, off,
                            REC[i], yT, S, Fk, tol, W, SW, FW)
        for k in range(NS[i] + 1):
            F[i, k] = _force(par[i], Kr[i], Br[i], X[i], w[i], TG[i, k], REC[i, k])


@njit(cache=True, _nrt=False, fastmath=_FMA)
def _march_adaptive(par, X, w, Kr, Br, T, y, sc, cycles, rtol, h0, Fk, tol, W, SW, tg):
    """March `cycles` periods T from y (updated in place) by SDIRK2 with local error control, and
    add to Fk (2, K+2) the trapezoidal-rule integrals of F e^{-j m w t} and x e^{-j w t} (as
    `_march_one`, not divided by the span) over the accepted steps' nodes.

    The local error is estimated against the embedded first-order solution y + h f(Y1) (Y1 the
    first stage), filtered by (I - gamma h J)^-1 (stiff, decaying components not over-estimated),
    in the max norm of e_i / (rtol sc_i); a step is accepted when that is <= 1, and the next
    sized by h (0.9 / err)^(1/2), within 0.2..4 times; a step whose stage Newton fails is tried
    again at a quarter of its size. Every cycle starts from t = 0 with the first step h0 and
    ends on t = T, so its steps are a function of its initial state alone: a stable periodic
    orbit without contact repeats to rounding; with the plate on its stop, steps rejected near
    the impact make the cycle map jump a little where the state crosses a rejection's threshold,
    and the cycles repeat to 1e-6..1e-4 of the state scales (tests). tg, where tg.shape[0] > 1:
    the last cycle's node times (its grid; failing, -1, when it has more steps than tg has room
    for). Returns the accepted steps, or -1 when a step fell below 1e-9 T.
    """
    ny = _ny(par)
    fp, ya, yc, isc, fp0 = W[5], W[9], W[10], W[14], W[13]  # ya, fp0: the step's start
    d, g = W[8], W[6]
    for i in range(ny):
        isc[i] = 1.0 / (rtol * sc[i])
    Xw = X * w
    S = SW[2]
    sa, ca = 0.0, 1.0  # sin, cos of w t at t = 0
    _rhs(par, 0.0, Xw, y, fp, g)
    Fa = _force(par, Kr, Br, X, w, 0.0, y)
    wa = 0.0
    hmin = 1e-9 * T
    steps = 0
    e = W[7]
    grid = tg.shape[0] > 1
    for cyc in range(cycles):
        t = 0.0
        h = min(h0, T)
        nc = 0
        if grid:
            tg[0] = 0.0
        while t < T:
            last = h >= (T - t) * (1.0 - 1e-12)
            hs = T - t if last else h
            for i in range(ny):
                ya[i] = y[i]
                fp0[i] = fp[i]
            it = _step(par, X, w, t, hs, sa, ca, y, fp, S, False, isc, tol, W, SW)
            if it < 0:
                h = 0.25 * hs
                if h < hmin:
                    return -1
                continue
            # y_new - (y + h k1), k1 = (Y1 - y) / (gamma h): the first-order solution's difference
            Y1 = W[1]
            for i in range(ny):
                e[i] = y[i] - ya[i] - (Y1[i] - ya[i]) / GAMMA
            _solve(par, GAMMA * hs, g, e, d)
            err = 0.0
            for i in range(ny):
                err = max(err, abs(d[i]) * isc[i])
            if not (err <= 1.0):
                for i in range(ny):
                    y[i] = ya[i]
                    fp[i] = fp0[i]
                h = hs * max(0.2, 0.9 / math.sqrt(err)) if err < 1e300 else 0.25 * hs
                if h < hmin:
                    return -1
                continue
            tb = T if last else t + hs
            sb, cb = W[11, 0], W[11, 1]
            Fa, wa = _harm_step(par, Kr, Br, X, w, t, ya, Fa, wa, sa, ca, tb, y, sb, cb, Fk, yc)
            sa, ca = sb, cb
            steps += 1
            nc += 1
            if grid and cyc == cycles - 1:
                if nc >= tg.shape[0]:
                    return -1
                tg[nc] = tb
            grow = min(4.0, 0.9 / math.sqrt(err)) if err > 0.0 else 4.0
            if not last or hs >= h:
                h = hs * max(0.2, grow)
            t = tb
        sa, ca = 0.0, 1.0  # the next cycle from t = 0 (the same node)
    _add_harm(Fk, wa, Fa, X, ca, sa)  # the last node
    return steps


@njit(cache=True, nogil=True, fastmath=_FMA)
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
        steps[i] = _march_adaptive(par[i], X[i], w[i], Kr[i], Br[i], T[i], y, SC[i], cycles[i], rtol, h0[i],
                                   Fl, tol, W, SW, TG[i])
        for k in range(ny):
            yT[i, k] = y[k]
        span = cycles[i] * T[i]
        for a in range(2):
            for m in range(Fl.shape[1]):
                Fk[i, a, m] = Fl[a, m] / span


# The fluid's right-hand side, the plate's side of its gap and the transmitted force, by their
# public names for the force-driven march of a mass on the mount (`orbits.forced`), which drives
# them with the mass's x and dx/dt.
fluid_rhs, plate_outside, force_as = _rhs, _outside, _force_as
