"""The state a long test reaches where no stable periodic orbit exists: the test marched as a rig
runs it, and polished to a periodic orbit where it reaches one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.core.orbits.grids import period_grids
from hem_cli.core.orbits.model import OrbitModel
from hem_cli.core.orbits.records import Rows
from hem_cli.core.orbits.shooting import kstar, solve_points
from hem_cli.core.orbits.states import PERIODIC_STATES, State, off_centre

_TEST_CHUNK = 50  # cycles per march of the marched test; K* is measured over the last chunk
_TEST_CHECK = 10  # cycles marched again to a tighter tolerance, for the time-stepping error
_TEST_CHECK_TOL = 0.25  # ... of _TEST_CHECK_TOL times the test's tolerance
_TEST_RETRIES = 2  # times the last chunk is marched again at that tolerance where the check fails
_TEST_FIRST_STEP = 256  # the first step of each cycle: this fraction of the period
_RECORD_STEPS = (2048, 4096)  # uniform steps per period of the grids a reading's extremes are recorded on
_PERIODIC = 1e-6  # scaled change of the states over the measured cycles: periodic below this
IRREGULAR = 1e-3  # ... of P1, Qi, Qd: a motion that is not periodic above this


@dataclass
class Marched(Rows):
    """Readings of marched tests, one row per point: y0 (the state at the start of the measured
    cycles), K (K* over them), dist, res (the scaled change of the states over them), xdm (mean
    xd), kerr (change of K* at a quarter of the tolerance), conv, state (STATES), notes, uniform
    one-period grids TG, NS (twice the centred orbit's steps per period, clipped to
    _RECORD_STEPS: for recording the reading's extremes), periodic (True where `polish` solved
    the orbit; TG, NS are then its grids) and y_end (the state at the end of the test)."""

    y0: np.ndarray
    K: np.ndarray
    dist: np.ndarray
    res: np.ndarray
    xdm: np.ndarray
    kerr: np.ndarray
    conv: np.ndarray
    state: np.ndarray
    notes: np.ndarray
    TG: np.ndarray
    NS: np.ndarray
    periodic: np.ndarray
    y_end: np.ndarray


@dataclass(frozen=True)
class Chunk(Rows):
    """The first _TEST_CHUNK cycles of marched tests, one row per point: y0 and y the states at
    their start and end, K (K* over them), dist, xdm (mean xd), ok (the march succeeded)."""

    y0: np.ndarray
    y: np.ndarray
    K: np.ndarray
    dist: np.ndarray
    xdm: np.ndarray
    ok: np.ndarray


def first_chunk(mod: OrbitModel, idx, yc, ktol) -> Chunk:
    """The first chunk of the marched test (see `marched_test`) from yc (the unstable centred
    orbit's state, or the linearised solution) with the plate 0.01 gap off centre."""
    y = np.array(yc, float)
    y[:, 3] += 0.01 * mod.gap[idx]
    yT, Fk, _, ok = mod.run_adaptive(idx, y, np.full(idx.size, _TEST_CHUNK), ktol,
                                     mod.T[idx] / _TEST_FIRST_STEP)
    return Chunk(y, yT, *kstar(Fk, False), ok)


def marched_test(mod: OrbitModel, idx, first: Chunk, steps, ktol, test_cycles, cap):
    """The state a test of `test_cycles` cycles reaches where no stable periodic orbit was found,
    going on from its first chunk (`first_chunk`, rows for idx, all ok).

    The test is marched as a rig runs it: from the unstable centred orbit's state (or the
    linearised solution) with the plate 0.01 gap off centre, by SDIRK2 with local error control
    (`parallel.march_adaptive`, `kernels.adaptive_rows`; the plate's impacts get short steps, its free flight long ones)
    at a tolerance of ktol on the embedded first-order estimate (the second-order solution
    marched is much closer: its readings agree with 3000-cycle marches on uniform grids of 4096
    steps per period to 3e-4, and a stable orbit with impacts repeats to 1e-4 of the state
    scales, below IRREGULAR; tests), _TEST_CHUNK cycles at a time, and K* is read over the last
    chunk (the first Fourier coefficients of F and x over those cycles: a rig's averaged
    reading). State, from how the states change over that chunk: "non-periodic" where P1, Qi or
    Qd do not repeat (scaled change > IRREGULAR: a plate rattling irregularly or with a slow
    modulation); "drifting" where they repeat but the plate's mean position still moves; else,
    or where the change is
    less than half that over the chunk before (converging), the test has reached (or is
    approaching) a periodic state, "off-centre" (mean offset > OFF_CENTRE_OFFSET = 0.02 gap) or
    "centred".
    A drift is cut short where its K* would move by less than ktol / 2 before the end at the
    rate of the last chunk; a non-periodic motion runs the whole test (readings that agree are
    not enough: on resistance-law mounts a plate rattling near the centre gives three chunk
    readings within 0.2 % and then escapes to a held position, 0.5 deg away, hundreds of cycles
    later; a test). The first _TEST_CHECK cycles of the last chunk are marched again to the
    tolerance and to _TEST_CHECK_TOL of it: kerr is the relative change of their reading; where
    it exceeds 10 ktol, the last chunk is marched again at _TEST_CHECK_TOL of the tolerance and
    checked the same way (at most _TEST_RETRIES times). The point is converged when kerr <= 10
    ktol (a step that falls below 1e-9 of the period fails the point) and its reading has
    settled: a non-periodic motion's last three chunk readings within 2 ktol (statistically
    steady: the reading fluctuates about that much from chunk to chunk), a drift's reading moved
    by less than ktol over the last chunk. Returns the `Marched` readings (periodic False).
    """
    n = idx.size
    gap = mod.gap[idx]
    total = max(int(test_cycles), 3 * _TEST_CHUNK)
    ran = np.full(n, _TEST_CHUNK, np.int64)
    klast = np.full(n, _TEST_CHUNK, np.int64)  # cycles of the last chunk
    ok = np.ones(n, bool)
    h = mod.T[idx] / _TEST_FIRST_STEP  # the first step of every cycle
    Kh = np.full((n, 3), np.nan + 0j)  # the last three chunk readings
    Kh[:, 2] = first.K
    chprev = np.full(n, np.inf)  # P1, Qi, Qd changes over the chunks
    chlast = (np.abs(first.y - first.y0) / mod.sc[idx])[:, :3].max(axis=1)
    ystart, y, yend = first.y0.copy(), first.y.copy(), first.y.copy()
    K, dist, xdm = first.K.copy(), first.dist.copy(), first.xdm.copy()
    act = np.arange(n)
    while act.size:
        k = np.minimum(_TEST_CHUNK, total - ran[act])
        yT, Fk, _, good = mod.run_adaptive(idx[act], y[act], k, ktol, h[act])
        ok[act[~good]] = False
        act, k, yT, Fk = act[good], k[good], yT[good], Fk[good]
        klast[act] = k
        Kc, dist[act], xdm[act] = kstar(Fk, False)
        K[act] = Kc
        ystart[act] = y[act]
        y[act] = yT
        yend[act] = yT
        ran[act] += k
        Kh[act] = np.column_stack([Kh[act, 1:], Kc])
        d1 = np.abs(Kh[act, 2] - Kh[act, 1]) / np.abs(Kh[act, 2])
        ch = np.abs(yT - ystart[act]) / mod.sc[idx[act]]
        chprev[act], chlast[act] = chlast[act], ch[:, :3].max(axis=1)
        left = (total - ran[act]) / _TEST_CHUNK
        # a drift is cut short where its reading can no longer move much before the end at the
        # rate of the last chunk; a motion that does not repeat runs the whole test (a plate
        # rattling near the centre with steady readings can escape to a held position after
        # hundreds of cycles)
        steady = (chlast[act] <= IRREGULAR) & (d1 * left < 0.5 * ktol)
        act = act[(left > 0) & ~(steady & np.isfinite(d1))]
    # the last chunk (from ystart to yend): its first _TEST_CHECK cycles again, to the tolerance
    # and to a quarter of it; where they differ by more than 10 ktol, the chunk again at a
    # quarter of the tolerance (at most _TEST_RETRIES times)
    g0 = ok.copy()
    kerr = np.full(n, np.nan)
    r = ktol
    todo = np.arange(n)
    for retry in range(_TEST_RETRIES + 1):
        if retry:
            yT, Fk, _, good = mod.run_adaptive(idx[todo], ystart[todo], klast[todo], r, h[todo])
            g0[todo] &= good
            K[todo], dist[todo], xdm[todo] = kstar(Fk, False)
            yend[todo] = yT
        Kc = []
        for rc in (r, _TEST_CHECK_TOL * r):
            _, Fk, _, good = mod.run_adaptive(idx[todo], ystart[todo], np.full(todo.size, _TEST_CHECK),
                                              rc, h[todo], nharm=1)
            Kc.append(kstar(Fk, False)[0])
            g0[todo] &= good
        kerr[todo] = np.abs(Kc[1] - Kc[0]) / np.abs(Kc[1])
        todo = todo[g0[todo] & (kerr[todo] > 10 * ktol)]
        if todo.size == 0:
            break
        r *= _TEST_CHECK_TOL
    ch = np.abs(yend - ystart)[:, :mod.ns] / mod.sc[idx, :mod.ns]
    res = ch.max(axis=1)
    # a motion that does not repeat yet but converges (its change over the last chunk less than
    # half that over the one before) is approaching a periodic state
    converging = chlast < 0.5 * chprev
    repeats = ch[:, :3].max(axis=1) <= IRREGULAR
    # the reading has settled where a motion that does not repeat has the whole test's last three
    # chunk readings within 2 ktol (statistically steady), and a drift moved it by less than ktol
    # over the last chunk (a motion converging to a periodic state too: `polish` may yet solve
    # its orbit); else it is no number to trust
    d1 = np.abs(Kh[:, 2] - Kh[:, 1]) / np.abs(Kh[:, 2])
    spread = np.maximum(d1, np.abs(Kh[:, 1] - Kh[:, 0]) / np.abs(Kh[:, 2]))
    unsettled = np.where(repeats, (res > _PERIODIC) & ~(d1 <= ktol), ~(spread < 2 * ktol))
    conv = ok & g0 & (kerr <= 10 * ktol) & ~unsettled
    state = np.where(~repeats & ~converging, State.NON_PERIODIC,
                     np.where((res > _PERIODIC) & ~converging, State.DRIFTING, off_centre(xdm, gap)))
    state = np.where(ok & g0, state, State.UNKNOWN).astype(object)
    res = np.where(ok & g0, res, np.nan)
    notes = np.array([f"no stable periodic orbit found: the state a {total}-cycle test reaches "
                      f"({s}; {r} cycles marched)" for s, r in zip(state, ran)], dtype=object)
    notes[~conv] = [f"marched test failed (K* changed by {e:.2g} at a quarter of the tolerance)"
                    if e == e else "marched test failed (a step fell below 1e-9 of the period)"
                    for e in kerr[~conv]]
    u = np.flatnonzero(unsettled & ok & g0 & (kerr <= 10 * ktol))
    notes[u] = [f"marched test not settled after {total} cycles: " + (
        f"a motion that does not repeat (residual {res[j]:.2g}) whose last three {_TEST_CHUNK}-cycle "
        f"readings differ by {spread[j]:.2g}" if not repeats[j] else
        f"a drift whose reading moved by {d1[j]:.2g} over the last {_TEST_CHUNK} cycles") for j in u]
    M = np.clip(2 * steps, _RECORD_STEPS[0], max(_RECORD_STEPS[0], min(_RECORD_STEPS[1], cap)))
    TG1, NS1 = period_grids(mod.T[idx], M)
    return Marched(y0=ystart, K=K, dist=dist, res=res, xdm=xdm, kerr=kerr, conv=conv, state=state,
                   notes=notes, TG=TG1, NS=NS1, periodic=np.zeros(n, bool), y_end=yend)


def polish(mod: OrbitModel, idx, o, tol, ktol, thr, nmax):
    """Where a marched test (the `Marched` o of the points idx, updated in place) reached a
    periodic state or drifts slowly towards one: that orbit, solved by full-period shooting from
    the test's last state (on the grid of one cycle of the error-controlled march from there,
    re-gridded once and refined) and reported where it is stable (converged, also where the
    test's reading had not settled)."""
    j = np.flatnonzero(np.isin(o.state, (*PERIODIC_STATES, State.DRIFTING)) & (o.kerr <= 10 * ktol))
    if j.size == 0:
        return
    TG, NS, ok = mod.adaptive_grids(idx[j], o.y_end[j], ktol,
                                    mod.T[idx[j]] / _TEST_FIRST_STEP, nmax)
    j, TG, NS = j[ok], TG[ok], NS[ok]
    if j.size == 0:
        return
    p = solve_points(mod, idx[j], o.y_end[j], TG, NS, "full", tol, ktol, nmax, adapt=1)
    q = np.flatnonzero(p.conv & (p.mu <= thr))
    g = j[q]
    o.put(g, p.take(q), ("TG", "y0", "K", "dist", "res", "xdm", "kerr"), notes="", periodic=True, conv=True,
          state=off_centre(p.xdm[q], mod.gap[idx[g]]))


def settle(mod: OrbitModel, idx, Y0, cycles, M, cap):
    """March `cycles` periods from Y0 on uniform grids of M steps per period; a point whose march
    fails (a contact the grid does not resolve) is marched again on twice the steps, up to cap.
    Returns the end states and ok per point."""
    y = np.array(Y0, float)
    ok = np.zeros(idx.size, bool)
    m = np.full(idx.size, int(M), np.int64)
    todo = np.arange(idx.size)
    while todo.size:
        TG, NS = period_grids(mod.T[idx[todo]], m[todo])
        yT, _, _, good = mod.run(idx[todo], y[todo], TG, NS, sens=False,
                                 reps=np.full(todo.size, cycles))
        y[todo[good]] = yT[good]
        ok[todo[good]] = True
        todo = todo[~good]
        m[todo] *= 2
        todo = todo[m[todo] <= cap]
    return y, ok
