"""Time marching of the LP model by the L-stable, stiffly accurate two-stage SDIRK2 (Alexander
1977, gamma = 1 - 1/sqrt 2), compiled (numba), one point per call: the stage Newton, one step with
the sensitivity dy/dy0 carried through the stages, the march over a time grid (with the force's
harmonics, substeps where a stage fails) and the march with local error control.
"""

from __future__ import annotations

import math

from numba import njit

from hem_cli.core.orbits.kernels.layout import P_GAP, P_HAS_DEC, Y_XD, FASTMATH, state_length
from hem_cli.core.orbits.kernels.rhs import fluid_rhs, force_at
from hem_cli.core.orbits.kernels.elimination import solve_shifted, solve_shifted_cols
from hem_cli.core.orbits.kernels.harmonics import add_harmonics, harmonics_step

GAMMA = 1.0 - math.sqrt(0.5)  # SDIRK2 (Alexander 1977), L-stable, stiffly accurate


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def _stage(par, x, xdot, B, c, Y, isc, f, g, r, d, tol, maxit):
    """Newton on Y = B + c f(t, Y) in place (Y holds the guess), x and dx/dt those at the stage
    time t, converged when max |increment| * isc < tol. Returns the iterations used, or -1 if it
    did not converge. The plate's step is limited to 0.1 gap per iteration. g is left at the
    Jacobian entries of the last iterate but one, which the sensitivities use: it is within tol
    of the solution (S differs by 3e-11 relative from S with g re-evaluated at the solution, the
    multipliers by 4e-11, on the benchmark sweep's orbits; a step with sensitivities takes 12 %
    less time without that re-evaluation)."""
    ny = state_length(par)
    gap = par[P_GAP] if par[P_HAS_DEC] != 0.0 else 0.0
    for it in range(maxit):
        fluid_rhs(par, x, xdot, Y, f, g)
        for i in range(ny):
            r[i] = B[i] + c * f[i] - Y[i]
        solve_shifted(par, c, g, r, d)
        done = newton_increment(Y, d, ny, isc, Y_XD, gap, tol)
        if done != 0:
            return it + 1 if done > 0 else -1
    return -1


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def newton_increment(Y, d, n, isc, k, gap, tol):
    """Y[:n] += fac d[:n], the Newton increment d limited so that the plate (state k) moves at
    most 0.1 gap (gap 0: no plate, fac 1). Returns 1 when converged (max |d_i| isc_i < tol, at
    the full increment), -1 when the increment overflowed, else 0 (iterate again)."""
    fac = 1.0
    if gap > 0.0 and abs(d[k]) > 0.1 * gap:
        fac = 0.1 * gap / abs(d[k])
    err = 0.0
    for i in range(n):
        Y[i] += fac * d[i]
        e = abs(d[i]) * isc[i]
        if e > err:
            err = e
    if not (err < 1e300):
        return -1
    return 1 if err < tol and fac == 1.0 else 0



@njit(cache=True, _nrt=False, fastmath=FASTMATH)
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


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def _step(par, X, w, t, h, sa, ca, y, fp, S, sens, isc, tol, W, SW):
    """One SDIRK2 step from (t, y) over h (sa, ca: sin, cos of w t; isc: 1 / the state scales):
    y, fp (f at the step's end; stiffly accurate, so the next step's predictor) and S (if sens)
    updated in place, W[11, :2] = sin, cos of w (t + h).
    Returns the larger Newton iteration count of the two stages, or -1 when a stage did not
    converge (y, fp, S untouched)."""
    ny = state_length(par)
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
        solve_shifted_cols(par, c, g, S, S1, W[15], W[16])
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
        solve_shifted_cols(par, c, g, S2, S, W[15], W[16])
    for i in range(ny):
        fp[i] = (Y2[i] - B2[i]) / c
        y[i] = Y2[i]
    W[11, 0] = sb
    W[11, 1] = cb
    return max(it1, it2)


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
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


@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def march_one(par, X, w, Kr, Br, y0, sc, tg, nsteps, sens, spec, rec, yT, S, Fk, tol, W, SW, FW):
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
    ny = state_length(par)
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
    fluid_rhs(par, X * sa, Xw * ca, y, fp, W[6])
    Fa = force_at(par, Kr, Br, X, w, tg[0], y) if spec else 0.0  # F at the step's start, and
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
                Fa, wa = harmonics_step(par, Kr, Br, X, w, t, ya, Fa, wa, sa, ca, t1, y, sb, cb, Fk,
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
                        Fa, wa = harmonics_step(par, Kr, Br, X, w, ta, ya, Fa, wa, sa2, ca2, tb, y,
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
        add_harmonics(Fk, wa, Fa, X, ca, sa)  # the last node
        span = tg[nsteps] - tg[0]
        for m in range(Fk.shape[1]):
            Fk[0, m] /= span
            Fk[1, m] /= span
    return worst



@njit(cache=True, _nrt=False, fastmath=FASTMATH)
def march_adaptive(par, X, w, Kr, Br, T, y, sc, cycles, rtol, h0, Fk, tol, W, SW, tg):
    """March `cycles` periods T from y (updated in place) by SDIRK2 with local error control, and
    add to Fk (2, K+2) the trapezoidal-rule integrals of F e^{-j m w t} and x e^{-j w t} (as
    `march_one`, not divided by the span) over the accepted steps' nodes.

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
    ny = state_length(par)
    fp, ya, yc, isc, fp0 = W[5], W[9], W[10], W[14], W[13]  # ya, fp0: the step's start
    d, g = W[8], W[6]
    for i in range(ny):
        isc[i] = 1.0 / (rtol * sc[i])
    Xw = X * w
    S = SW[2]
    sa, ca = 0.0, 1.0  # sin, cos of w t at t = 0
    fluid_rhs(par, 0.0, Xw, y, fp, g)
    Fa = force_at(par, Kr, Br, X, w, 0.0, y)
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
            solve_shifted(par, GAMMA * hs, g, e, d)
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
            Fa, wa = harmonics_step(par, Kr, Br, X, w, t, ya, Fa, wa, sa, ca, tb, y, sb, cb, Fk, yc)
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
    add_harmonics(Fk, wa, Fa, X, ca, sa)  # the last node
    return steps
