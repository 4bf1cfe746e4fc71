"""The LP model's right-hand side f = dy/dt, its non-constant Jacobian entries, and the
transmitted force, compiled (numba) for the kernels (`layout`: the packed `par` and the state y).

Without a wall: P2 = (Ap x - C1 P1) / C2 (the invariant C1 P1 + C2 P2 - Ap x = 0), or with the
cavitation model P2 = (Ap x - C1 P1 + dV(P1)) / C2 and the upper chamber's compliance
C1 + C_g(P1) (`_gas`): the Jacobian then has a non-zero (0, 0) entry and P1-dependent 1/C1 and a
entries, carried in g[3..5] (`fluid_rhs`, `elimination.solve_shifted`). With a wall chain
(par[P_WALL + j] = k_j, par[P_WALL + NW + j] = 1 / tau_j, par[P_KG] = 1/C1 + sum k_j):
    dP1/dt = K_g (Ap dx/dt - Qi - Qd) - sum sigma_j / tau_j,   dsigma_j/dt = k_j (..) - sigma_j / tau_j,
and C1 P1 in the invariant becomes C1 (P1 - sum sigma_j).
The rubber's force Kr x + Br dx/dt takes Kr and Br per point (arrays next to X and w), not from
`par`: a rubber whose stiffness depends on frequency (a Maxwell chain, a loss factor) has, in the
periodic steady state, the storage stiffness K'(w) and the damping K''(w) / w of its point.
"""

from __future__ import annotations

import math

from numba import njit

from hem_cli.core.lp_model import STOP_SMOOTH  # the stop's smoothing length / gap
from hem_cli.core.orbits.kernels.layout import (P_AP, P_C1, P_RI1, P_RI2, P_RD1, P_RD2, P_AD, P_GAP, P_E,
                                                P_EXP, P_LAW, P_HAS_DEC, P_A, P_AP_C2, P_INV_II, P_INV_C1,
                                                P_INV_ID, P_INV_AD, P_INV_GAP, P_E_EXP_GAP, P_INV_C2, P_TAU,
                                                P_CAV, P_CAV_G, P_CAV_S0, P_CAV_EPS, P_NW, P_KG, P_WALL,
                                                SPRING, STOP, Y_WALL, FASTMATH)


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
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


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def _seff(s, eps):
    """(s_eff, r) of `core.cavitation` (the smooth positive part of s = p1 - p_v)."""
    r = math.sqrt(s * s + 4.0 * eps * eps)
    if s >= 0.0:
        return 0.5 * (s + r), r
    return 2.0 * eps * eps / (r - s), r


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def _gas(par, P1):
    """(dV, C_g, dC_g/dP1) of the cavitation model at P1: `core.cavitation.gas_release`."""
    G, s0, eps = par[P_CAV_G], par[P_CAV_S0], par[P_CAV_EPS]
    se, r = _seff(s0 + P1, eps)
    se0, _ = _seff(s0, eps)
    return G / se - G / se0, G / (se * r), -2.0 * G / (r * r * r)


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def fluid_rhs(par, x, xdot, y, f, g):
    """f = dy/dt at excitation x, dx/dt and state y; g = (g2, g3, g4) the non-constant Jacobian
    entries, and with the cavitation model g[3..5] = 1 / (C1 + C_g), a + C_g / C2 and the
    (0, 0) entry df0/dP1 (see solve_shifted)."""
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


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def _wall_rhs(par, Q, y, f):
    """f[0] and the branches' f with the wall chain, Q = Ap dx/dt - Qi - Qd the wall's volume rate."""
    nw = int(par[P_NW])
    relax = 0.0
    for j in range(nw):
        s = y[Y_WALL + j] * par[P_WALL + nw + j]
        relax += s
        f[Y_WALL + j] = par[P_WALL + j] * Q - s
    f[0] = par[P_KG] * Q - relax



@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def plate_outside(par, y):
    """The plate at or beyond its gap (the force's first form, DESIGN 4.2)."""
    return par[P_HAS_DEC] == 0.0 or abs(y[3]) >= par[P_GAP]


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def force_as(par, Kr, Br, x, xdot, y, outside):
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


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def force_at(par, Kr, Br, X, w, t, y):
    """Transmitted force F [N] (DESIGN 4.2) at time t and state y."""
    return force_as(par, Kr, Br, X * math.sin(w * t), X * w * math.cos(w * t), y,
                     plate_outside(par, y))
