"""The trapezoidal-rule means of the transmitted force's harmonics over a march (compiled,
numba): F e^{-j m w t}, m = 0..K, and x e^{-j w t}, accumulated step by step (`sdirk.march_one`).
"""

from __future__ import annotations

import math

from numba import njit

from hem_cli.core.orbits.kernels.layout import P_GAP, FASTMATH, state_length
from hem_cli.core.orbits.kernels.rhs import force_as, plate_outside


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def add_harmonics(Fk, wt, F, X, cs, sn):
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


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def harmonics_step(par, Kr, Br, X, w, ta, ya, Fa, wa, sa, ca, tb, yb, sb, cb, Fk, yc):
    """Trapezoidal-rule contribution of the step [ta, tb] to the means Fk (see march_one);
    sa, ca and sb, cb: sin and cos of w t at its ends, Fa the force at ta and wa the weight its
    node carries from the step before. Each node's term is added once, with the weights of both
    its steps: the node ta now, tb by the next call (or at the end of the march). Returns
    (F at tb, the weight tb carries).

    F has two forms, switching where |xd| crosses the gap (DESIGN 4.2), and jumps there; a
    trapezoid across the switch would make the quadrature first order and K* a step function of
    the parameters on a fixed grid. So a step whose ends lie on different sides is split at the
    crossing (xd interpolated linearly), each part integrated with its own form.
    """
    ny = state_length(par)
    h = tb - ta
    oa = plate_outside(par, ya)
    ob = plate_outside(par, yb)
    Fk[1, 0] += 0.5 * h * (ya[3] + yb[3])
    Xw = X * w
    Fb = force_as(par, Kr, Br, X * sb, Xw * cb, yb, ob)
    if oa == ob:
        add_harmonics(Fk, wa + 0.5 * h, Fa, X, ca, sa)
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
    add_harmonics(Fk, wa + 0.5 * th * h, Fa, X, ca, sa)
    add_harmonics(Fk, 0.5 * th * h, force_as(par, Kr, Br, X * sc_, Xw * cc, yc, oa), X, cc, sc_)
    add_harmonics(Fk, 0.5 * (1.0 - th) * h, force_as(par, Kr, Br, X * sc_, Xw * cc, yc, ob), X, cc,
              sc_)
    return Fb, 0.5 * (1.0 - th) * h
