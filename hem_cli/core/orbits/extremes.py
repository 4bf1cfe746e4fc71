"""Per-orbit extremes: the upper chamber's lowest pressure and the plate's time at its stop."""

from __future__ import annotations

import numpy as np

from hem_cli.core.orbits import parallel
from hem_cli.core.orbits.model import STAGE_TOL, OrbitModel

_EXTREMES_BATCH = 64  # points recorded at a time (their states on up to 2 x 8192 nodes each)


def orbit_extremes(mod: OrbitModel, Y0, TG, NS, half) -> tuple[np.ndarray, np.ndarray]:
    """Per point: the lowest P1 over a period [Pa, gauge] and the fraction of the period with
    |xd| >= gap (nan without a decoupler), from one march from Y0 (n, 4) over the grid TG, NS (a
    period, or half of one where half is True), its states recorded. A centred orbit's half period
    stands for the whole: y(t + T/2) = -y(t), so its P1 minimum is min(P1, -P1) over the half.
    The time at the stop is integrated with |xd| - gap linear within each step."""
    n = mod.f.size
    p1_min, contact = np.full(n, np.nan), np.full(n, np.nan)
    order = np.argsort(NS, kind="stable")  # batches of similar step counts: no padding to the longest grid
    for b in range(0, n, _EXTREMES_BATCH):
        i = order[b:b + _EXTREMES_BATCH]
        ns = np.asarray(NS[i], np.int64)
        tg = np.ascontiguousarray(TG[i, :int(ns.max()) + 1])
        REC, _, its = parallel.record(mod.kpar(i), mod.X[i], mod.w[i], mod.Kr[i], mod.Br[i],
                                np.ascontiguousarray(Y0[i]), mod.sc[i], tg, ns, STAGE_TOL)
        on = np.arange(tg.shape[1])[None, :] <= ns[:, None]
        P1 = REC[:, :, 0]
        lo = np.where(on, P1, np.inf).min(axis=1)
        hi = np.where(on, P1, -np.inf).max(axis=1)
        p1_min[i] = np.where(half[i], np.minimum(lo, -hi), lo)
        if mod.d is not None:
            u = np.abs(REC[:, :, 3]) - mod.gap[i][:, None]  # > 0: beyond the gap
            ua, ub, h = u[:, :-1], u[:, 1:], np.diff(tg, axis=1) * on[:, 1:]
            with np.errstate(invalid="ignore", divide="ignore"):
                part = np.where((ua > 0) == (ub > 0), (ua > 0) * 1.0,
                                np.where(ua > 0, ua, ub) / np.abs(ua - ub))
            contact[i] = np.sum(h * part, axis=1) / (tg[np.arange(i.size), ns] - tg[:, 0])
        bad = its < 0
        p1_min[i[bad]], contact[i[bad]] = np.nan, np.nan
    return p1_min, contact
