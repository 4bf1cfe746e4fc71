"""The orbits of a mount with the cavitation model (`lp_model.LPParams.cavitation`): the bubble
grows under tension only, so the model is not odd-symmetric and its orbits are full-period ones.

Per point: the orbit the mount without the bubble settles to (`solve.periodic_orbit`, the same
decisions) is the first guess; the orbit with the bubble is solved from there by full-period
Newton shooting (G = y(T) - y0), re-gridded once and refined until K* changes by less than ktol,
and reported where it is Floquet-stable (largest |mu| <= 10^(1/test_cycles)). With a decoupler
the shooting is first on (P1, Qi, Qd) with the plate's position left free: the bubble's
asymmetry makes the mean flow past a free plate non-zero, so a free plate drifts a little every
cycle, and such an orbit is reported where the drift over the test is under FREE_PLATE_DRIFT = 0.02 gap
(`_free_plate`); then on all four states. Elsewhere the test
is marched as in `solve.periodic_orbit` (with a decoupler: `marched.marched_test` and `polish`);
without a decoupler, from the state 10 marched cycles reach, shot once more on finer grids.
"""

from __future__ import annotations

from copy import copy
from dataclasses import replace

import numpy as np

from hem_cli.core.lp_model import LPParams
from hem_cli.core.orbits.extremes import orbit_extremes
from hem_cli.core.orbits.grids import full_grid, put_grids, uniform_grids
from hem_cli.core.orbits.marched import first_chunk, marched_test, polish, settle
from hem_cli.core.orbits.model import OrbitModel
from hem_cli.core.orbits.options import OrbitOptions
from hem_cli.core.orbits.records import READING, Orbits, Report
from hem_cli.core.orbits.shooting import Solved, floquet, solve_points
from hem_cli.core.orbits.states import FREE_PLATE_DRIFT, State, off_centre

_SETTLE_CYCLES = 10
_RETRY_STEPS = 2048
_ADAPT = 0  # re-griddings: the grids of the orbit without the bubble are adapted already
_MAXIT = 12  # Newton iterations from the orbit without the bubble (a few where it converges)


def _free_plate(mod, idx, y0, TG, NS, rtol, ktol, nmax, thr, test_cycles):
    """Orbits periodic in (P1, Qi, Qd) with the plate's position left free (shot on three states):
    the bubble's asymmetry makes the mean flow past a free plate non-zero, so the plate drifts a
    little every cycle and no orbit is periodic in all four states while it is free. Converged
    where the shooting converged, is stable and the drift over the test (test_cycles cycles) is
    under FREE_PLATE_DRIFT gap: over the test the plate stays where it is, and the orbit is what the test
    reads. Returns the `Solved` orbits of the points idx."""
    m3 = copy(mod)
    m3.ns = 3
    r = solve_points(m3, idx, y0, TG, NS, "full", rtol, ktol, nmax, adapt=_ADAPT, maxit=_MAXIT, reguess=False)
    yT, _, _, ok = mod.run(idx, r.y0, r.TG, r.NS, sens=False)
    drift = np.abs(yT[:, 3] - r.y0[:, 3]) * test_cycles
    r.mu = floquet(r.S, False, 4)  # all four states: the plate's direction too where it meets its cage
    r.conv &= ok & (r.mu <= thr) & (drift < FREE_PLATE_DRIFT * mod.d.gap)
    return r


def cavitating_orbit(params: LPParams, freq, amp, options: OrbitOptions, *, start=None) -> Orbits:
    """`solve.periodic_orbit` for a set with a cavitation model (module docstring); start as
    there (it warm-starts the orbits without the bubble)."""
    from hem_cli.core.orbits.solve import periodic_orbit

    base = periodic_orbit(replace(params, cavitation=None), freq, amp, options, start=start)
    mod = OrbitModel(params, base.model.f, base.model.X)
    n = mod.f.size
    rtol, ktol, max_steps, test_cycles = options.rtol, options.ktol, options.max_steps, options.test_cycles
    thr = options.threshold
    TG, NS = base.TG.copy(), base.NS.copy()
    h = np.flatnonzero(base.half)
    if h.size:
        TGf, NSf = full_grid(TG[h], NS[h], mod.T[h])
        TG = put_grids(TG, NS, h, TGf, NSf)
    y0 = np.where(np.isfinite(base.y0), base.y0, mod.guess)
    idx = np.arange(n)
    s = Solved.unsolved(y0, TG, NS)
    good = np.zeros(n, bool)
    if mod.d is None:
        shoots = [(idx, False)]
    else:  # a free plate on three states first (it drifts), a plate that meets its cage on four
        at_cage = orbit_extremes(base.model, base.y0, base.TG, base.NS, base.half)[1] > 0
        shoots = [(idx[~at_cage], True), (idx[at_cage], False), (idx[~at_cage], False), (idx[at_cage], True)]
    for rows, free in shoots:
        rows = rows[~good[rows]]
        if rows.size == 0:
            continue
        if free:
            r = _free_plate(mod, rows, y0[rows], TG[rows], NS[rows], rtol, ktol, max_steps, thr, test_cycles)
        else:
            r = solve_points(mod, rows, y0[rows], TG[rows], NS[rows], "full", rtol, ktol, max_steps, adapt=_ADAPT,
                             maxit=_MAXIT, reguess=False)
            r.conv &= r.mu <= thr
        ok = np.flatnonzero(r.conv | ~(s.res[rows] < np.inf))  # converged, or the first answer there is
        s.merge(r.take(ok), rows[ok])
        good[rows] = s.conv[rows]
    bad = np.flatnonzero(~good)
    if bad.size and mod.d is None:  # no decoupler: from a settled state, on finer grids
        ym, okm = settle(mod, bad, y0[bad], _SETTLE_CYCLES, _RETRY_STEPS, 4 * max_steps)
        TGb, NSb = uniform_grids(mod.T[bad], min(_RETRY_STEPS, max_steps))
        r = solve_points(mod, bad, np.where(okm[:, None], ym, y0[bad]), TGb, NSb, "full", rtol, ktol,
                         max_steps)
        s.merge(r, bad)
        good = s.conv & (s.mu <= thr)
        s.conv = good
    notes = np.array(["" if g else (f"orbit with the bubble unstable (multiplier {m:.6g})" if m > thr else why)
                      for g, m, why in zip(good, np.nan_to_num(s.mu), s.notes)], dtype=object)
    gap = mod.d.gap if mod.d is not None else np.inf
    rep = Report(y0=s.y0, K=s.K, dist=s.dist, res=s.res, xdm=s.xdm, mu=s.mu, kerr=s.kerr, conv=good.copy(),
                 notes=notes, state=off_centre(s.xdm, gap).astype(object), periodic=good.copy(),
                 unstable=base.centred_unstable, half=np.zeros(n, bool), TG=s.TG, NS=s.NS)
    ui = np.flatnonzero(~good) if mod.d is not None else np.zeros(0, np.int64)
    if ui.size:  # the marched test, from the orbit without the bubble
        ch = first_chunk(mod, ui, np.where(np.isfinite(base.y0[ui]), base.y0[ui], mod.guess[ui]), ktol)
        rep.put(ui[~ch.ok], conv=False, state=State.UNKNOWN, res=np.nan, K=np.nan,
                notes="marched test failed (a step fell below 1e-9 of the period)")
        ui, ch = ui[ch.ok], ch.take(ch.ok)
    if ui.size:
        o = marched_test(mod, ui, ch, rep.NS[ui], ktol, test_cycles, 2 * max_steps)
        polish(mod, ui, o, rtol, ktol, thr, max_steps)
        rep.put(ui, o, READING + ("TG",), mu=np.nan)
    return rep.orbits(mod)
