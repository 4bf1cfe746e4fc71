"""The kernels' entry points (`kernels`): the points of a call shared out over a small pool of Python
threads, each thread running one nogil kernel on its rows; the results do not depend on the number
of threads (every point is computed independently of the others)."""

from __future__ import annotations

import os
import threading
from contextlib import contextmanager

import numpy as np

from hem_cli.core.orbits import kernels as _k

__all__ = ["march", "march_adaptive", "newton", "record", "use_threads", "threads_in_use", "single_thread"]

# Points are shared out over a small pool of Python threads running the nogil kernels (`kernels`),
# rather than numba's parallel runtime: a numba parallel launch cost ~48 ms per call on a loaded
# 2-core machine (OpenMP layer), and the sweep makes hundreds of calls on a few points each.
_POOL = None
_SERIAL_STEPS = 500  # below this much work per call (~0.15 ms), one thread (no hand-off)


_USE = threading.local()  # .n: threads a call from this thread may use (use_threads)


def threads_max():
    try:
        import numba
        n = int(numba.config.NUMBA_NUM_THREADS)
    except Exception:  # pragma: no cover
        n = os.cpu_count() or 1
    return max(1, n)


def use_threads(n: int) -> None:
    """Share the points of each call made from this thread over at most n threads from now on
    (n = 1: this thread alone, as a study's worker runs one variant per core); n = 0: all of
    NUMBA_NUM_THREADS (the default). Per thread, as numba.set_num_threads."""
    _USE.n = max(0, int(n))


@contextmanager
def single_thread():
    """The calls made from this thread inside the block run on it alone: `use_threads(1)` and
    numba's threads set to one (a study's worker runs one variant per core); both settings, per
    thread, are restored when the block ends."""
    import numba

    before, before_numba = getattr(_USE, "n", 0), numba.get_num_threads()
    numba.set_num_threads(1)
    use_threads(1)
    try:
        yield
    finally:
        use_threads(before)
        numba.set_num_threads(before_numba)


def threads_in_use() -> int:
    n = getattr(_USE, "n", 0)
    return min(n, threads_max()) if n else threads_max()


def run_split(fn, NS, args):
    """fn(*args, rows, ...) over all points, split by work (sum of steps) over the threads."""
    global _POOL
    n = NS.shape[0]
    nt = min(threads_in_use(), n)
    if nt <= 1 or int(NS.sum()) < _SERIAL_STEPS:
        fn(*args(np.arange(n, dtype=np.int64)))
        return
    # greedy longest-first assignment: balanced within one point's work
    order = np.argsort(-NS, kind="stable")
    load = [0] * nt
    part = [[] for _ in range(nt)]
    for i, m in zip(order.tolist(), NS[order].tolist()):
        k = load.index(min(load))
        part[k].append(i)
        load[k] += m + 16
    if _POOL is None:
        from concurrent.futures import ThreadPoolExecutor
        _POOL = ThreadPoolExecutor(max_workers=max(1, threads_max() - 1))
    chunks = [np.sort(np.array(pt, dtype=np.int64)) for pt in part if pt]
    futs = [_POOL.submit(fn, *args(ch)) for ch in chunks[1:]]
    fn(*args(chunks[0]))
    for fu in futs:
        fu.result()


def per_point(par, n):
    """The packed parameters of n points as an (n, NPAR + 2 NW) array: `par` one row per point
    already, or one set (NPAR + 2 NW,) that every point shares (every row the same NW: the wall
    chain's branches, `kernels.layout`)."""
    par = np.asarray(par, dtype=float)
    if par.ndim == 1:
        par = np.broadcast_to(par, (n, par.size))
    if par.ndim != 2 or par.shape[0] != n or par.shape[1] < _k.NPAR:
        raise ValueError(f"par of shape {par.shape} for {n} points")
    if n and (np.any(par[:, _k.P_NW] != par[0, _k.P_NW]) or par.shape[1] != _k.NPAR + 2 * int(par[0, _k.P_NW])):
        raise ValueError(f"par of shape {par.shape}: the points' wall chains differ in their number of branches")
    return np.ascontiguousarray(par)


def march(par, X, w, Kr, Br, Y0, SC, TG, NS, sens, spec, nharm, tol, reps=None):
    """March every point i from Y0[i] over its time grid TG[i, 0..NS[i]], reps[i] times in a row
    (default once; a grid of one period marched reps times is reps cycles). Returns yT (n, ny),
    S (n, ny, ny) (of the last repetition), Fk (n, 2, nharm+2) (the means over all repetitions),
    its (n,) (max Newton iterations per stage, -1 = failed)."""
    n = X.shape[0]
    par = per_point(par, n)
    reps = np.ones(n, np.int64) if reps is None else np.ascontiguousarray(reps, dtype=np.int64)
    ny = _k.n_states(par)
    yT = np.zeros((n, ny))
    S = np.zeros((n, ny, ny))
    Fk = np.zeros((n, 2, nharm + 2))
    its = np.zeros(n, dtype=np.int64)
    run_split(_k.march_rows, NS * reps, lambda rows: (par, X, w, Kr, Br, Y0, SC, TG, NS, reps,
                                                     bool(sens), bool(spec), float(tol), rows,
                                                     yT, S, Fk, its))
    return yT, S, Fk, its


def march_adaptive(par, X, w, Kr, Br, T, Y0, SC, cycles, rtol, h0, nharm, tol, grid=0):
    """March every point i from Y0[i] over cycles[i] periods T[i] with local error control
    (`_march_adaptive`: scaled tolerance rtol, first step of each cycle h0[i]). Returns yT
    (n, ny), Fk (n, 2, nharm+2) (the means over the cycles, as in `march`) and steps (n,)
    (accepted steps; -1 = failed); with grid > 0 also TG (n, grid + 1), the last cycle's node
    times per point (its adapted grid; zeros after the last node, and the point failed where it
    took more than grid steps), and NS (n,) its steps."""
    n = X.shape[0]
    par = per_point(par, n)
    cycles = np.ascontiguousarray(cycles, dtype=np.int64)
    yT = np.zeros((n, _k.n_states(par)))
    Fk = np.zeros((n, 2, nharm + 2))
    steps = np.zeros(n, dtype=np.int64)
    TG = np.zeros((n, grid + 1 if grid else 1))
    work = cycles * 256  # steps, roughly: for sharing the points out over the threads
    T = np.ascontiguousarray(T, dtype=float)
    h0 = np.ascontiguousarray(h0, dtype=float)
    run_split(_k.adaptive_rows, work, lambda rows: (par, X, w, Kr, Br, T, Y0, SC, cycles, float(rtol), h0,
                                                   float(tol), rows, yT, Fk, steps, TG))
    if grid:
        NS = np.where(steps >= 0, np.argmax(TG, axis=1), -1)
        return yT, Fk, steps, TG, NS
    return yT, Fk, steps


def newton(par, X, w, Kr, Br, Y0, SC, TG, NS, sgn, ns, tol, maxit, r0, spec_from, nharm, stol):
    """Newton shooting per point (see `shooting.newton`), the points shared out over the threads
    and each solved to the end by one thread: Y (n, ny), S (n, ny, ny), residual (n,), Fk (n, 2,
    nharm+2) of the last accepted iterate (nan where none), converged (n,)."""
    n = X.shape[0]
    par = per_point(par, n)
    ny = _k.n_states(par)
    Y = np.zeros((n, ny))
    S = np.zeros((n, ny, ny))
    res = np.full(n, np.inf)
    Fk = np.full((n, 2, nharm + 2), np.nan)
    conv = np.zeros(n, dtype=np.bool_)
    run_split(_k.newton_rows, NS, lambda rows: (par, X, w, Kr, Br, Y0, SC, TG, NS, float(sgn), int(ns),
                                               float(tol), int(maxit), r0, float(spec_from),
                                               float(stol), rows, Y, S, res, Fk, conv))
    return Y, S, res, Fk, conv


def record(par, X, w, Kr, Br, Y0, SC, TG, NS, tol):
    """States REC (n, L, ny) and forces F (n, L) at the grid times TG[i, k], k = 0..NS[i]
    (L = TG.shape[1]; entries past NS[i] are zero), and its (n,) as in `march`."""
    n, L = TG.shape
    par = per_point(par, n)
    REC = np.zeros((n, L, _k.n_states(par)))
    F = np.zeros((n, L))
    its = np.zeros(n, dtype=np.int64)
    run_split(_k.record_rows, NS, lambda rows: (par, X, w, Kr, Br, Y0, SC, TG, NS, float(tol), rows,
                                               REC, F, its))
    return REC, F, its
