"""Off-centre orbits: the stable orbit the drift from an unstable centred one reaches (a plate
settled on one grid, or held beyond its gap), by continuation in frequency and multi-start."""

from __future__ import annotations

import numpy as np

from hem_cli.core.orbits.model import OrbitModel
from hem_cli.core.orbits.shooting import floquet, newton, solve_points
from hem_cli.core.orbits.states import OFF_CENTRE_OFFSET

_DRIFT_STEPS = (1024, 2048)
_START_MAXIT = 12  # Newton iterations per start of the multi-start (15 per continuation)


def drifted_orbits(mod: OrbitModel, idx, yc, steps, tol, ktol, nmax, thr, warm=None):
    """Stable off-centre orbit that the drift from the unstable centred orbit yc reaches.

    The shooting runs on uniform full-period grids of the centred orbits' step counts (steps, per
    period) clipped to _DRIFT_STEPS; the winner is then re-solved on adapted, refined grids.
    Continuation in frequency: the unstable points of one amplitude, sorted by frequency, form
    chains of sweep neighbours. A point whose lower neighbour found its orbit starts full-period
    Newton shooting (4 states) from that orbit's y0 (a consistent branch along the sweep, and in
    a neutral set, plate held in its cage, a held position that varies smoothly); it wins if it
    converges to a Floquet-stable orbit (max |mu| <= thr) with mean offset > OFF_CENTRE_OFFSET gap. A chain's
    head, or a point whose continuation fails, shoots from y0 = yc + s gap e_xd for s = 0.1, 0.3,
    0.6, 0.9, 1.2 in turn, _START_MAXIT Newton iterations each; the first start (smallest s)
    that wins is taken (a drift outward from the centre stops at the first stable orbit it
    meets; a start that has not converged in those iterations gives way to the next: on the
    resistance family, 2547 held orbits in 10000 points against 2559 with 25 iterations, the
    others answered by marched tests, in about 20 % less time on its worst mounts). Points still without an orbit then
    start from their upper neighbour's, downward along the run (the points still without an
    orbit go to the marched test). warm (n, 4), rows of nan where none: states of drifted orbits
    of a nearby solution, tried first (a winner there skips the search).
    The winner is re-solved on adapted, doubled grids (solve_points "full") and must stay stable
    and off centre. Returns (the `Solved` orbits of the points idx, converged where a stable
    off-centre orbit was found; notes why not).
    """
    n = idx.size
    gap = mod.gap[idx]
    NS = np.clip(steps, *_DRIFT_STEPS).astype(np.int64)
    TG = np.zeros((n, int(NS.max()) + 1))
    for j in range(n):
        TG[j, :NS[j] + 1] = mod.T[idx[j]] * np.arange(NS[j] + 1) / NS[j]
    found = np.zeros(n, bool)
    ystart = np.array(yc, float)
    why = np.array(["no stable off-centre orbit found by shooting from +0.1..1.2 gap"] * n,
                   dtype=object)

    def attempt(sel, Y, maxit=_START_MAXIT):
        y, S, r, cv, (_, _, xdm) = newton(mod, idx[sel], Y, TG[sel], NS[sel], "full", tol,
                                           maxit=maxit)
        mu = floquet(S, False, mod.ns)
        ok = np.isfinite(xdm)
        win = cv & ok & (mu <= thr) & (xdm > OFF_CENTRE_OFFSET * gap[sel])
        found[sel[win]] = True
        ystart[sel[win]] = y[win]
        return win

    def multistart(sel):
        for s in (0.1, 0.3, 0.6, 0.9, 1.2):
            sel = sel[~found[sel]]
            if sel.size == 0:
                break
            Y = np.array(yc[sel], float)
            Y[:, 3] += s * gap[sel]
            attempt(sel, Y)

    # continuation in frequency: chains of unstable points adjacent in the sorted frequencies of
    # one amplitude; a chain's head by multi-start, each next point from its neighbour's orbit
    pred = np.full(n, -1)
    for line in np.unique(mod.line[idx]):
        allf = np.flatnonzero(mod.line == line)
        allf = allf[np.argsort(mod.f[allf], kind="stable")]
        rank = np.empty(mod.f.size, np.int64)
        rank[allf] = np.arange(allf.size)
        mine = np.flatnonzero(mod.line[idx] == line)
        mine = mine[np.argsort(rank[idx[mine]], kind="stable")]
        for q in range(1, mine.size):
            if rank[idx[mine[q]]] == rank[idx[mine[q - 1]]] + 1:
                pred[mine[q]] = mine[q - 1]
    if warm is not None:
        w = np.flatnonzero(np.all(np.isfinite(warm), axis=1))
        if w.size:
            attempt(w, warm[w], maxit=15)
    heads = np.flatnonzero(pred < 0)
    multistart(heads)
    done = np.zeros(n, bool)
    done[heads] = True
    while not done.all():
        nxt = np.flatnonzero(~done & (pred >= 0) & done[np.maximum(pred, 0)])
        todo = nxt[~found[nxt]]
        cont = todo[found[pred[todo]]]
        if cont.size:
            win = attempt(cont, ystart[pred[cont]], maxit=15)
            nxt_fail = np.concatenate([todo[~found[pred[todo]]], cont[~win]])
        else:
            nxt_fail = todo
        if nxt_fail.size:
            multistart(nxt_fail)
        done[nxt] = True
    # then downward: a run whose lowest points found nothing continues from above
    succ = np.full(n, -1)
    succ[pred[pred >= 0]] = np.flatnonzero(pred >= 0)
    tried = found.copy()
    while True:
        cand = np.flatnonzero(~tried & (succ >= 0))
        cand = cand[found[succ[cand]]]
        if cand.size == 0:
            break
        tried[cand] = True
        attempt(cand, ystart[succ[cand]], maxit=15)
    o = solve_points(mod, idx, ystart, TG, NS, "full", tol, ktol, nmax, adapt=1,
                      r0=np.where(found, 0.0, np.inf))
    off = o.xdm / gap
    bad = ~found | ~o.conv | (o.mu > thr) | (off <= OFF_CENTRE_OFFSET)
    for j in np.flatnonzero(found & bad):
        why[j] = (o.notes[j] if not o.conv[j] else
                  f"drifted orbit at offset {off[j]:.3g} has Floquet multiplier {o.mu[j]:.6g} "
                  f"on the refined grid")
    o.conv = o.conv & ~bad
    return o, why
