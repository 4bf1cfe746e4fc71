"""The reported orbit per point (`periodic_orbit`): centred orbits, their stability, drifted orbits
where they are unstable (the resistance law), and marched tests where no stable periodic orbit
was found."""

from __future__ import annotations

import numpy as np

from hem_cli.core.lp_model import LPParams
from hem_cli.core.orbits.centred import centred_orbits, complex_leading, confirm_stability, recheck_boundary
from hem_cli.core.orbits.drifted import drifted_orbits
from hem_cli.core.orbits.grids import coarsen, uniform_grids
from hem_cli.core.orbits.marched import first_chunk, marched_test, polish, settle
from hem_cli.core.orbits.model import OrbitModel
from hem_cli.core.orbits.options import OrbitOptions
from hem_cli.core.orbits.records import ORBIT, READING, Orbits, Report
from hem_cli.core.orbits.resolved import contact_steps, resolved_centred
from hem_cli.core.orbits.shooting import solve_points
from hem_cli.core.orbits.states import NEAR_CENTRE_OFFSET, State

__all__ = ["Orbits", "periodic_orbit", "stacked_orbits", "orbits_of"]

_RETRY_STEPS = 2048
_RETRY_MAXIT = 12  # Newton from a settled state converges in a few iterations when it does
_SETTLE_CYCLES = 10
_SETTLE_STEPS = 4096
_RESOLVED_STEPS = 2048  # the fewest steps per period `resolved_centred` shoots on


def periodic_orbit(params: LPParams, freq, amp, options: OrbitOptions = OrbitOptions(), *, start=None) -> Orbits:
    """Reported periodic orbit at each (freq[i], amp[i]) point (arrays of equal length).

    Returns the `Orbits` of the points.
    start : an OrbitPlan of the same points at nearby parameters (a calibration's previous
    step), or None: its centred states start the centred shooting (instead of the linearised
    solution) and its drifted states are tried first for the drifted orbits. The decisions are
    taken afresh; the result agrees with a cold start to the tolerances (a plate held in its
    cage may settle at another held position).
    """
    if params.cavitation is not None:  # not odd-symmetric: full-period orbits
        from hem_cli.core.orbits.cavitating import cavitating_orbit

        return cavitating_orbit(params, freq, amp, options, start=start)
    mod = OrbitModel(params, np.asarray(freq, float), np.asarray(amp, float))
    return orbits_of(mod, options, start=start)


def stacked_orbits(points, options: OrbitOptions = OrbitOptions()):
    """The reported orbits of the points of several parameter sets solved as one (a study's batch
    of variants): points, a sequence of (params, freq, amp) of the same structure (decoupler or
    none, contact law; no cavitation model: `OrbitModel.stack`). Each set's points are solved as
    `periodic_orbit` solves them alone (every decision is a point's or its sweep line's, and a
    line is one set's), so the orbits are those of the sets one by one; returns (the `Orbits` of
    all the points, in order, and the slice of each set's)."""
    models = [OrbitModel(p, np.asarray(f, float), np.asarray(a, float)) for p, f, a in points]
    ends = np.cumsum([0] + [m.f.size for m in models])
    o = orbits_of(OrbitModel.stack(models), options)
    return o, [slice(int(a), int(b)) for a, b in zip(ends[:-1], ends[1:])]


def orbits_of(mod: OrbitModel, options: OrbitOptions = OrbitOptions(), *, start=None) -> Orbits:
    """`periodic_orbit` of the points of the model `mod` (one set's, or stacked sets')."""
    if start is not None and not (np.array_equal(start.frequency, mod.f)
                                  and np.array_equal(start.amplitude, mod.X)):
        raise ValueError("periodic_orbit: start must be an OrbitPlan of the same points")
    c, warm = _centred(mod, options, start)
    thr = options.threshold
    if mod.d is not None:
        confirm_stability(mod, c, options.rtol, options.ktol, thr, 2 * options.max_steps)
        recheck_boundary(mod, c, options.rtol, thr, 2 * options.max_steps)
    # unstable on the time scale of a test: a small offset grows more than tenfold in test_cycles
    unstable = c.conv & (c.mu > thr)
    rep = Report(y0=c.y0, K=c.K, dist=c.dist, res=c.res, xdm=c.xdm, mu=c.mu.copy(), kerr=c.kerr,
                 conv=c.conv.copy(), notes=np.array([("centred orbit: " + s) if s else "" for s in c.notes], dtype=object),
                 state=np.where(c.conv, State.CENTRED, "").astype(object), periodic=c.conv.copy(),
                 unstable=unstable, half=np.ones(mod.f.size, bool), TG=c.TG, NS=c.NS)
    if mod.d is not None:  # without a decoupler the centred orbit is the only state there is
        rep.put(unstable, conv=False, periodic=False, state="")
        _drifted(mod, rep, c, options, warm)
        _marched(mod, rep, c, options)
    rep.state[rep.state == ""] = State.CENTRED  # no decoupler: the only state there is (converged says more)
    return rep.orbits(mod)


def _centred(mod: OrbitModel, options: OrbitOptions, start):
    """The centred orbits (`shooting.Solved`, half-period grids), warm-started from `start` where
    given, and the warm states of its drifted orbits (rows of nan elsewhere; None without start)."""
    N, rtol, ktol, max_steps = int(options.steps_per_period), options.rtol, options.ktol, options.max_steps
    n = mod.f.size
    TGh, NSh = uniform_grids(0.5 * mod.T, N // 2)
    c = centred_orbits(mod, np.ones(n, bool) if start is None else ~start.half, TGh, NSh, rtol, ktol, max_steps)
    warm = None
    if start is not None:  # warm start from a nearby solution of the same points (an OrbitPlan)
        warm = np.where(start.half[:, None], np.nan, start.y0)
        h = np.flatnonzero(start.half)
        if h.size:  # its centred orbits: from its state, on its grids coarsened (no re-gridding)
            TGw, NSw = coarsen(start.TG[h], start.NS[h], N // 2)
            cw = solve_points(mod, h, start.y0[h], TGw, NSw, "half", rtol, ktol, max_steps, adapt=0)
            c.merge(cw, h)
    # points that failed: start again from the state _SETTLE_CYCLES marched cycles reach from
    # the linearised solution (a plate slamming into its cage is far from linear), on finer
    # grids, up to _RETRY_STEPS per period (beyond, the marched test answers them)
    bad = np.flatnonzero(~c.conv & ~(c.kerr < np.inf))
    if bad.size:
        ym, okm = settle(mod, bad, mod.guess[bad], _SETTLE_CYCLES, _SETTLE_STEPS, 4 * max_steps)
        ystart = np.where(okm[:, None], ym, mod.guess[bad])
    Nr = N
    while bad.size and 2 * Nr <= min(max_steps, _RETRY_STEPS):
        Nr *= 2
        TGb, NSb = uniform_grids(0.5 * mod.T[bad], Nr // 2)
        c.merge(solve_points(mod, bad, ystart, TGb, NSb, "half", rtol, ktol, max_steps,
                             maxit=_RETRY_MAXIT, reguess=False), bad)
        left = ~c.conv[bad] & ~(c.kerr[bad] < np.inf)
        bad, ystart = bad[left], ystart[left]
    return c, warm


def _drifted(mod: OrbitModel, rep: Report, c, options: OrbitOptions, warm) -> None:
    """The resistance law's drifted orbits where the centred one is unstable (in rep, in place).

    The resistance law's cage holds the plate beyond its gap: a neutral set of held positions,
    which a march reaches only by creeping without end; the drift search shoots for them. (With
    the other laws the marched test reaches the state the drift goes to, and polishes it.) A
    complex pair of multipliers leaving the unit circle (Neimark-Sacker: a plate rattling with a
    slow modulation) has no periodic orbit near it: such points go to the marched test."""
    if mod.d.contact != "resistance":
        return
    ui = np.flatnonzero(rep.unstable & ~complex_leading(c.S, mod.ns))
    if not ui.size:
        return
    o, why = drifted_orbits(mod, ui, rep.y0[ui], 2 * rep.NS[ui], options.rtol, options.ktol, options.max_steps,
                            options.threshold, None if warm is None else warm[ui])
    good = o.conv
    for j in np.flatnonzero(~good):
        rep.notes[ui[j]] = f"centred orbit unstable (multiplier {rep.mu[ui[j]]:.6g}); {why[j]}"
    rep.put(ui[good], o.take(good), ORBIT + ("TG",), conv=True, state=State.OFF_CENTRE, periodic=True, half=False)


def _marched(mod: OrbitModel, rep: Report, c, options: OrbitOptions) -> None:
    """Where no stable periodic orbit was found (or no centred one at all): the state the test
    reaches, by marching it (from the linearised solution where no centred orbit converged); in
    rep, in place."""
    ui = np.flatnonzero(rep.state == "")
    if not ui.size:
        return
    rtol, ktol, max_steps, thr = options.rtol, options.ktol, options.max_steps, options.threshold
    ys = np.where(c.conv[ui, None] | rep.unstable[ui, None], c.y0[ui], mod.guess[ui])
    ch = first_chunk(mod, ui, ys, ktol)
    # a test that comes near the centre: the centred orbit there, on grids that resolve the
    # plate's impacts, where it is stable (coarser grids can make it look unstable)
    j = np.flatnonzero(ch.ok & (np.abs(ch.xdm) < NEAR_CENTRE_OFFSET * mod.gap[ui]))
    r = resolved_centred(mod, ui[j], ch.y[j], rtol, ktol, thr,
                         contact_steps(mod, ui[j], _RESOLVED_STEPS), 4 * max_steps)
    q = np.flatnonzero(r.conv & (r.mu <= thr))
    rep.put(ui[j[q]], r.take(q), ORBIT + ("TG",), conv=True, periodic=True, unstable=False,
            state=State.CENTRED, notes="")
    rep.put(ui[~ch.ok], conv=False, state=State.UNKNOWN, res=np.nan, K=np.nan,  # the first chunk failed: no answer
            notes="marched test failed (a step fell below 1e-9 of the period)")
    rest = ch.ok.copy()
    rest[j[q]] = False  # the rest: the test goes on
    ui, ch = ui[rest], ch.take(rest)
    if ui.size:
        o = marched_test(mod, ui, ch, 2 * c.NS[ui], ktol, options.test_cycles, 2 * max_steps)
        polish(mod, ui, o, rtol, ktol, thr, max_steps)
        rep.put(ui, o, READING + ("TG",), mu=np.nan, half=False)
