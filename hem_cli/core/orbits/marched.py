"""The state a long test reaches where no stable periodic orbit exists: the test marched as a rig
runs it, and polished to a periodic orbit where it reaches one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.core.orbits.grids import period_grids, widen
from hem_cli.core.orbits.model import OrbitModel
from hem_cli.core.orbits.shooting import kstar, solve_points

_TEST_CHUNK = 50  # cycles per march of the marched test; K* is measured over the last chunk
_TEST_CHECK = 10  # cycles marched again on twice the steps, for the grid error
_TEST_STEPS = (1024, 2048)  # uniform steps per period (clip of the centred orbit's count)
_PERIODIC = 1e-6  # scaled change of the states over the measured cycles: periodic below this
IRREGULAR = 1e-3  # ... of P1, Qi, Qd: a motion that is not periodic above this


@dataclass
class Marched:
    """Readings of marched tests, one row per point: y0 (the state at the start of the measured
    cycles), K (K* over them), dist, res (the scaled change of the states over them), xdm (mean
    xd), kerr (change of K* on twice the steps), conv, state (STATES), notes, the one-period grids
    TG, NS of twice the test's steps, and periodic (True where `polish` solved the orbit)."""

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


def marched_test(mod: OrbitModel, idx, yc, steps, ktol, test_cycles, cap):
    """The state a test of `test_cycles` cycles reaches where no stable periodic orbit was found.

    The test is marched as a rig runs it: from yc (the unstable centred orbit's state, or the
    linearised solution) with the plate 0.01 gap off centre, on uniform grids of the centred
    orbit's step count per period clipped to _TEST_STEPS (twice the steps for a chunk whose
    march fails), _TEST_CHUNK cycles at a time, and K* is read over the last chunk (the first
    Fourier coefficients of F and x over those cycles: a rig's averaged reading). State, from how
    the states change over that chunk: "non-periodic" where P1, Qi or Qd do not repeat (scaled
    change > IRREGULAR: a plate rattling irregularly or with a slow modulation); "drifting"
    where they repeat but the plate's mean position still moves; else, or where the change is
    less than half that over the chunk before (converging), the test has reached (or is
    approaching) a periodic state, "off-centre" (mean offset > 0.02 gap) or "centred".
    The test is cut short where its reading can no longer change much: for a drift, where K*
    would move by less than ktol / 2 before the end at the rate of the last chunk; for a
    non-periodic motion, where three successive chunk readings agree within 2 ktol (statistically
    steady: the reading fluctuates about that much from chunk to chunk). The first _TEST_CHECK
    cycles of the last chunk are marched again on twice the steps: kerr is the relative change of
    their reading, and the point is converged when kerr <= 10 ktol. Returns the `Marched`
    readings (periodic False).
    """
    n = idx.size
    gap = mod.d.gap
    M = np.clip(steps, _TEST_STEPS[0], max(_TEST_STEPS[0], min(_TEST_STEPS[1], cap // 2)))
    M = M.astype(np.int64)
    y = np.array(yc, float)
    y[:, 3] += 0.01 * gap
    total = max(int(test_cycles), 3 * _TEST_CHUNK)
    ran = np.zeros(n, np.int64)
    ok = np.ones(n, bool)
    Kh = np.full((n, 3), np.nan + 0j)  # the last three chunk readings
    chlast, chprev = np.full(n, np.inf), np.full(n, np.inf)  # P1, Qi, Qd changes over the chunks
    ystart = y.copy()
    yend = y.copy()
    K = np.full(n, np.nan + 0j)
    dist, xdm = np.full(n, np.nan), np.full(n, np.nan)
    act = np.arange(n)
    while act.size:
        k = np.minimum(_TEST_CHUNK, total - ran[act])
        TG, NS = period_grids(mod.T[idx[act]], M[act])
        yT, _, Fk, good = mod.run(idx[act], y[act], TG, NS, sens=False, spec=True, reps=k)
        # a chunk whose march failed (a contact the grid does not resolve): again, twice the steps
        redo = act[~good]
        M[redo] *= 2
        ok[redo[M[redo] > cap]] = False
        redo = redo[M[redo] <= cap]
        act, k, yT, Fk = act[good], k[good], yT[good], Fk[good]
        Kc, dist[act], xdm[act] = kstar(Fk, False)
        K[act] = Kc
        ystart[act] = y[act]
        y[act] = yT
        yend[act] = yT
        ran[act] += k
        Kh[act] = np.column_stack([Kh[act, 1:], Kc])
        d1 = np.abs(Kh[act, 2] - Kh[act, 1]) / np.abs(Kh[act, 2])
        d2 = np.abs(Kh[act, 1] - Kh[act, 0]) / np.abs(Kh[act, 2])
        ch = np.abs(yT - ystart[act]) / mod.sc[idx[act]]
        chprev[act], chlast[act] = chlast[act], ch[:, :3].max(axis=1)
        irregular = chlast[act] > IRREGULAR
        left = (total - ran[act]) / _TEST_CHUNK
        steady = np.where(irregular, (d1 < 2 * ktol) & (d2 < 2 * ktol), d1 * left < 0.5 * ktol)
        act = np.sort(np.concatenate([act[(left > 0) & ~(steady & np.isfinite(d1))], redo]))
    # the last chunk (from ystart to yend): its first _TEST_CHECK cycles again, on twice the
    # steps too
    g0 = ok.copy()
    Kc = []
    for m in (M, 2 * M):
        TG, NS = period_grids(mod.T[idx], m)
        _, _, Fk, good = mod.run(idx, ystart, TG, NS, sens=False, spec=True, nharm=1,
                                 reps=np.full(n, _TEST_CHECK))
        Kc.append(kstar(Fk, False)[0])
        g0 &= good
    kerr = np.abs(Kc[1] - Kc[0]) / np.abs(Kc[1])
    conv = ok & g0 & (kerr <= 10 * ktol)
    ch = np.abs(yend - ystart)[:, :mod.ns] / mod.sc[idx, :mod.ns]
    res = ch.max(axis=1)
    # a motion that does not repeat yet but converges (its change over the last chunk less than
    # half that over the one before) is approaching a periodic state
    converging = chlast < 0.5 * chprev
    state = np.where((ch[:, :3].max(axis=1) > IRREGULAR) & ~converging, "non-periodic",
                     np.where((res > _PERIODIC) & ~converging, "drifting",
                              np.where(np.abs(xdm) > 0.02 * gap, "off-centre", "centred")))
    state = np.where(ok & g0, state, "unknown").astype(object)
    res = np.where(ok & g0, res, np.nan)
    notes = np.array([f"no stable periodic orbit found: the state a {total}-cycle test reaches "
                      f"({s}; {r} cycles marched)" for s, r in zip(state, ran)], dtype=object)
    notes[~conv] = [f"marched test failed (K* changed by {e:.2g} on twice the steps)" if e == e else
                    "marched test failed (its steps did not converge, even on 16 times the steps)"
                    for e in kerr[~conv]]
    TG1, NS1 = period_grids(mod.T[idx], 2 * M)
    return Marched(y0=ystart, K=K, dist=dist, res=res, xdm=xdm, kerr=kerr, conv=conv, state=state,
                   notes=notes, TG=TG1, NS=NS1, periodic=np.zeros(n, bool))


def polish(mod: OrbitModel, idx, o, tol, ktol, thr, nmax):
    """Where a marched test (the `Marched` o of the points idx, updated in place) reached
    a periodic state or drifts slowly towards one: that orbit, solved by full-period shooting
    from the test's last state (adapted, refined grids) and reported when it is stable."""
    j = np.flatnonzero(np.isin(o.state, ("centred", "off-centre", "drifting")) & o.conv)
    if j.size == 0:
        return
    p = solve_points(mod, idx[j], o.y0[j], o.TG[j], o.NS[j], "full", tol, ktol, nmax,
                      adapt=1)
    q = np.flatnonzero(p.conv & (p.mu <= thr))
    g = j[q]
    o.TG = widen(o.TG, p.TG.shape[1])
    o.TG[g] = 0.0
    o.TG[g, :p.TG.shape[1]] = p.TG[q]
    for key in ("y0", "K", "dist", "res", "xdm", "kerr", "NS"):
        getattr(o, key)[g] = getattr(p, key)[q]
    o.notes[g] = ""
    o.periodic[g] = True
    o.state[g] = np.where(np.abs(p.xdm[q]) > 0.02 * mod.d.gap, "off-centre", "centred")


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
