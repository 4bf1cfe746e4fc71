"""Held orbits for calibration: the orbits of `periodic_orbit` kept with their grids and shooting
Jacobians (`OrbitPlan`), and re-solved at nearby parameters without re-taking a decision."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from hem_cli.core.lp_model import LPParams
from hem_cli.core.orbits.model import NHARM, OrbitModel
from hem_cli.core.orbits.shooting import kstar, newton
from hem_cli.core.orbits.solve import Orbits, periodic_orbit

@dataclass(frozen=True)
class OrbitPlan:
    """The periodic orbits of `periodic_orbit` at some parameters, held for re-solving nearby.

    Per point: frequency [Hz], amplitude [m], half (True: centred orbit, half-period shooting;
    False: drifted orbit, full period), TG (n, L) and NS (n,) the time grid of the shot span
    (half or full period), y0 (n, 4) the orbit's state at t = 0, and P (n, 4, 4) the
    pseudo-inverse of the scaled shooting Jacobian there (see `resolve_orbits`).
    """

    frequency: np.ndarray
    amplitude: np.ndarray
    half: np.ndarray
    TG: np.ndarray
    NS: np.ndarray
    y0: np.ndarray
    P: np.ndarray


def _pinv_scaled(S, sc, sgn):
    """pinv of the scaled shooting Jacobian D^-1 (S + sgn I) D, D = diag(sc), per point."""
    ns = sc.shape[1]
    A = S[:, :ns, :ns] + sgn * np.eye(ns)
    out = np.zeros(S.shape)
    fin = np.all(np.isfinite(A), axis=(1, 2))
    if fin.any():
        D = sc[fin]
        out[fin, :ns, :ns] = np.linalg.pinv(A[fin] * D[:, None, :] / D[:, :, None], rcond=1e-10)
    return out


def plan_orbits(params: LPParams, freq, amp, **kw) -> tuple[Orbits, OrbitPlan]:
    """`periodic_orbit(params, freq, amp, **kw)` and the OrbitPlan of its reported orbits."""
    o = periodic_orbit(params, freq, amp, **kw)
    mod = o.model
    half, TG, NS = o.half.copy(), o.TG.copy(), o.NS.copy()
    P = np.zeros((mod.f.size, mod.ny, mod.ny))
    for h in (True, False):
        sel = np.flatnonzero(half == h)
        if sel.size:
            _, S, _, _ = mod.run(sel, o.y0[sel], TG[sel], NS[sel])
            P[sel] = _pinv_scaled(S, mod.sc[sel, :mod.ns], 1.0 if h else -1.0)
    return o, OrbitPlan(mod.f.copy(), mod.X.copy(), half, TG, NS, o.y0.copy(), P)


def resolve_orbits(params: LPParams, plan: OrbitPlan, *, rtol: float = 1e-9, maxit: int = 12,
                   near: bool = False) -> tuple[np.ndarray, np.ndarray, OrbitPlan]:
    """K* [N/m] of the held orbits of `plan` at nearby `params`: no decision is re-taken.

    Each point is solved by Newton shooting on its held grid and branch (centred or drifted),
    from the held state, as a chord method: the steps use the held Jacobian P (marches without
    sensitivities, about half the cost), and a point whose residual does not fall at least
    tenfold per step is marched once more with sensitivities to refresh its P. Converged: scaled
    residual < rtol, as in `sweep`. The result is smooth in the parameters to that tolerance.
    Points the chord does not bring to tolerance in `maxit` marches get the damped Newton of
    `sweep` from their held state (2 maxit / 3 iterations at most, one at least: a point that
    needs more is usually one a least-squares trial step took too far, and its step is refused
    anyway); they report the K* of their last iterate.
    near=True (parameters a finite-difference step away): one march from the held state, one
    chord step, and K* from a march at the stepped state, whose error is of second order in the
    parameter step (the plan is returned unchanged); a point whose step is not small (> 0.05
    scaled) or whose march fails is solved as above. Returns (K, converged, the plan at params: solved states and
    refreshed P; unconverged points keep their held state and report the K* of their last
    iterate, nan if that march failed).
    """
    mod = OrbitModel(params, plan.frequency, plan.amplitude)
    n, ns = mod.f.size, mod.ns
    K = np.full(n, np.nan + 0j)
    conv = np.zeros(n, bool)
    y0, P = plan.y0.copy(), plan.P.copy()
    sc = mod.sc[:, :ns]
    sgn = np.where(plan.half, 1.0, -1.0)
    gap = mod.d.gap if mod.d is not None else np.inf
    if near:
        every = np.arange(n)
        y, _, _, ok = mod.run(every, y0, plan.TG, plan.NS, sens=False)
        G = y + sgn[:, None] * y0
        d = sc * np.einsum("nij,nj->ni", P[:, :ns, :ns], -G[:, :ns] / sc)
        small = ok & np.all(np.isfinite(d), axis=1) & (np.max(np.abs(d) / sc, axis=1) < 0.05)
        y1 = y0.copy()
        y1[small, :ns] += d[small]
        _, _, Fk, ok = mod.run(every, y1, plan.TG, plan.NS, sens=False, spec=True)
        small &= ok
        for half in (True, False):
            j = np.flatnonzero(small & (plan.half == half))
            if j.size:
                K[j] = kstar(Fk[j], half)[0]
        rest = np.flatnonzero(~small)
        if rest.size:
            sub = OrbitPlan(**{f.name: getattr(plan, f.name)[rest] for f in fields(plan)})
            K[rest], small[rest], _ = resolve_orbits(params, sub, rtol=rtol, maxit=maxit)
        return K, small, plan
    # centred and drifted points together (one kernel call per kind of march, shared by threads)
    act = np.arange(n)
    Y = y0.copy()
    rprev = np.full(n, np.inf)
    fresh = np.zeros(n, bool)  # march with sensitivities (refresh P) next time
    for _ in range(maxit):
        if act.size == 0:
            break
        G = np.empty((act.size, mod.ny))
        Fk = np.empty((act.size, 2, NHARM + 2))
        ok = np.empty(act.size, bool)
        for sens in (False, True):
            j = np.flatnonzero(fresh == sens)
            if j.size:
                g = act[j]
                yT, S, Fk[j], ok[j] = mod.run(g, Y[j], plan.TG[g], plan.NS[g], sens=sens, spec=True)
                G[j] = yT + sgn[g, None] * Y[j]
                if sens:
                    P[g] = _pinv_scaled(S, sc[g], sgn[g, None, None])
        r = np.max(np.abs(G[:, :ns]) / sc[act], axis=1)
        r[~(ok & np.isfinite(r))] = np.inf
        done = r < rtol
        for half in (True, False):
            j = np.flatnonzero(done & (plan.half[act] == half))
            if j.size:
                g = act[j]
                K[g] = kstar(Fk[j], half)[0]
                conv[g], y0[g] = True, Y[j]
        slow = ~done & ~fresh & ~(r < 0.1 * rprev)  # chord too slow: refresh P at this state
        step = ~done & ~slow & np.isfinite(r)
        d = np.zeros((act.size, mod.ny))
        if step.any():
            D = sc[act[step]]
            d[step, :ns] = D * np.einsum("nij,nj->ni", P[act[step], :ns, :ns], -G[step, :ns] / D)
            if mod.d is not None:
                d[:, :] *= np.minimum(1.0, 0.25 * gap / np.maximum(np.abs(d[:, 3]), 1e-300))[:, None]
        keep = step | (slow & np.isfinite(r))
        Y = (Y + d)[keep]
        rprev = np.where(slow, np.inf, r)[keep]
        fresh = slow[keep]
        act = act[keep]
    for half in (True, False):
        bad = np.flatnonzero((plan.half == half) & ~conv)
        if bad.size:  # the chord stalled (a large parameter step): damped Newton from the held state
            mode = "half" if half else "full"
            y, S, _, c, (Kb, _, _) = newton(mod, bad, y0[bad], plan.TG[bad], plan.NS[bad], mode, rtol,
                                             maxit=max(1, (2 * maxit) // 3))
            K[bad], conv[bad] = Kb, c
            y0[bad[c]] = y[c]
            P[bad[c]] = _pinv_scaled(S[c], sc[bad[c]], sgn[bad[c], None, None])
    return K, conv, OrbitPlan(plan.frequency, plan.amplitude, plan.half, plan.TG, plan.NS, y0, P)
