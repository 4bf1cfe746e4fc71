"""Where a study's variants run: in this process, a local process pool, or a Dask cluster.

Each executor takes batches of variants (one task per batch, `variant.run_batch`) and yields each
batch's rows as it finishes, in whatever order; the study writes them down as they come
(`runner.Journal`), so a kill loses only the batches in flight. A worker process runs a batch's
variants as one solve (`variant.run_batch`) on one core (numba's threads set to one), and keeps
its compiled kernels (loaded once from numba's cache on disk) and the parsed study with its base
set (sent once to each worker). A batch whose worker dies is run again on another (distributed does
that itself; the pool starts a new pool); one that kills every worker it meets comes back as
failed rows.

- SerialExecutor: in this process (a study of a few variants, or a debugger), on all the threads.
- PoolExecutor(workers): concurrent.futures.ProcessPoolExecutor, spawned processes.
- DaskExecutor(workers | scheduler): dask.distributed, on a LocalCluster of `workers` processes
  with one thread each, or on the cluster whose scheduler is at `scheduler` (tcp://HOST:8786).

Ctrl-C: a terminal sends SIGINT to its whole foreground process group, hem's workers included.
The local workers never see it (`workers_ignore_sigint`: started with SIGINT blocked, which they
inherit; `_ignore_sigint` in each worker besides), so the signal reaches hem alone, which stops
them (`close(interrupted=True)`: at once, without waiting for the variants in flight).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading


def cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@contextlib.contextmanager
def sigint_blocked():
    """SIGINT held off in this (the main) thread for the block (a journal write, stopping the
    workers): a signal that comes meanwhile is delivered at its end. Elsewhere, nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    # (each call runs a handler due, which may raise: the mask is restored whatever happens)
    blocked = signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, ())
    try:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        yield
    finally:
        if not blocked:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


@contextlib.contextmanager
def workers_ignore_sigint():
    """Processes started in the block, and by the threads started in it, never see SIGINT: it is
    blocked in this (the main) thread, and a thread or a process inherits the mask of the thread
    that starts it (across exec too). A SIGINT for hem that comes meanwhile is not lost: another
    thread takes it, and hem's handler runs when the block ends."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()  # now: starting it unblocks SIGINT in the thread that does
    with sigint_blocked():
        yield


def _ignore_sigint() -> None:
    """In a worker process's main thread: SIGINT ignored (hem, which gets it too, stops it)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def dask_setup(worker) -> None:
    """distributed's preload hook, run in each worker process this module is preloaded into."""
    _ignore_sigint()


def failed_rows(study, batch, why: str) -> list[dict]:
    """The rows of a batch that could not run (its worker died): status failed, with why."""
    from hem_cli.study.responses import response_names
    from hem_cli.study.variant import variant_key

    rows = []
    for index, values in batch:
        row = {"variant": int(index), "key": variant_key(values)}
        row.update({v.name: float(x) for v, x in zip(study.variables, values)})
        row.update(dict.fromkeys(response_names(study), float("nan")))
        row.update({"status": "failed", "error": why, "curves": None, "time": 0.0})
        rows.append(row)
    return rows


class Executor:
    """The interface of the executors: `run(study, batches)` yields each batch's rows as it
    finishes; `close(interrupted)` stops the workers (at once when interrupted). As a context
    manager it closes on leaving the block, interrupted when the block ends by Ctrl-C:

        with hem.PoolExecutor(2) as executor:
            result = hem.run_study(study, "study", executor)
    """

    name = "executor"
    workers = 1

    def run(self, study, batches):
        raise NotImplementedError

    def close(self, interrupted: bool = False) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, kind, value, traceback) -> bool:
        self.close(interrupted=kind is not None and issubclass(kind, KeyboardInterrupt))
        return False


class SerialExecutor(Executor):
    """Every batch in this process, one after the other."""

    name = "serial"
    workers = 1

    def run(self, study, batches):
        from hem_cli.study.variant import run_batch

        for batch in batches:  # a batch's sweeps solved as one: a Ctrl-C loses the batch in flight
            yield run_batch(study, batch, single_thread=False)



_POOL_STUDY = None


def _pool_init(study) -> None:
    global _POOL_STUDY
    _ignore_sigint()
    _POOL_STUDY = study


def _pool_batch(batch):
    from hem_cli.study.variant import run_batch

    return run_batch(_POOL_STUDY, batch)


class PoolExecutor(Executor):
    """A local pool of `workers` spawned processes (concurrent.futures)."""

    name = "pool"

    def __init__(self, workers: int | None = None):
        self.workers = workers or cores()
        self._pool = None
        self._study = None

    def _start(self, study):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_pool_init, initargs=(study,))
        self._study = study

    def run(self, study, batches):
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        if self._pool is None or self._study is not study:
            self.close()
            self._start(study)
        pending = list(batches)
        tries = {}
        while pending:
            with workers_ignore_sigint():  # workers start at a submit
                futures = {self._pool.submit(_pool_batch, b): b for b in pending}
            pending = []
            broken = False
            for future in as_completed(futures):
                batch = futures[future]
                try:
                    yield future.result()
                except BrokenProcessPool:
                    broken = True
                    key = id(batch)
                    tries[key] = tries.get(key, 0) + 1
                    if tries[key] >= 3:
                        yield failed_rows(study, batch, "its worker process died (3 times)")
                    else:
                        pending.append(batch)
            if broken:
                self.close()
                self._start(study)

    def close(self, interrupted: bool = False) -> None:
        """Stop the pool: after the variants in flight, or (interrupted) at once."""
        if self._pool is not None:
            pool, self._pool = self._pool, None
            if interrupted:
                processes = list((getattr(pool, "_processes", None) or {}).values())
                pool.shutdown(wait=False, cancel_futures=True)
                for process in processes:
                    process.terminate()
                for process in processes:
                    process.join(5)
            else:
                pool.shutdown(cancel_futures=True)


# distributed's own monitoring of a local cluster, which nothing of hem reads, off or slowed: the
# statistical profiler sampling a worker's thread every 10 ms, the event loop's health tick every
# 20 ms, the memory monitor every 100 ms (memory limits still enforced, each second) and the system
# monitor every 500 ms cost a busy worker 13-14 % more CPU than its task's own, and the scheduler's
# process 3 % of a core; with these settings 2 % and 0.7 % (a busy-loop task's thread CPU against its
# process's: `python benchmarks/bench_study.py --dask-overhead --skip-rates`). Workers inherit them.
LOCAL_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                "distributed.worker.memory.monitor-interval": "1s", "distributed.admin.system-monitor.interval": "5s"}


class DaskExecutor(Executor):
    """dask.distributed: a LocalCluster of `workers` processes (one thread each), or the cluster
    of the scheduler at `scheduler`. `client` may be given instead (a test's own cluster). The
    local cluster logs only what is critical: a variant's error is its row's, a lost worker's
    batch runs again, and what distributed says of either is not the user's to act on; its own
    monitoring is off or slowed (`LOCAL_CONFIG`)."""

    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None, client=None):
        self._own = client is None
        self._cluster = None
        if client is None:
            import logging

            from distributed import Client, LocalCluster

            if scheduler:
                client = Client(scheduler, timeout="30s")
            else:
                import dask

                with dask.config.set(LOCAL_CONFIG), workers_ignore_sigint():
                    self._cluster = LocalCluster(n_workers=workers or cores(), threads_per_worker=1, processes=True,
                                                 dashboard_address=":0", silence_logs=logging.CRITICAL,
                                                 preload=[__name__])
                    client = Client(self._cluster)
        self.client = client
        self.scheduler = scheduler

    @property
    def workers(self) -> int:
        return max(1, sum(w.get("nthreads", 1) for w in self.client.scheduler_info(n_workers=-1)["workers"].values()))

    def run(self, study, batches):
        from distributed import as_completed

        from hem_cli.study.variant import run_batch

        batches = list(batches)
        if not batches:
            return
        shared = self.client.scatter(study, broadcast=True, hash=False)
        futures = {self.client.submit(run_batch, shared, b, pure=False): b for b in batches}
        try:
            for future in as_completed(futures):
                if future.status == "error":
                    exc = future.exception()
                    yield failed_rows(study, futures[future], f"{type(exc).__name__}: {exc}"[:500])
                else:
                    yield future.result()
                future.release()
        finally:
            with sigint_blocked():
                self.client.cancel(list(futures))
                shared.release()

    def close(self, interrupted: bool = False) -> None:
        """Close the client (and the local cluster); interrupted: quietly, without waiting long
        for the variants in flight (what the scheduler says of the workers it loses is not news)."""
        if not self._own:
            return
        self._own = False  # closed once (a context manager's exit after run_study's close is a no-op)
        if interrupted:
            silence_distributed()
        with sigint_blocked():
            self.client.close(timeout=5 if interrupted else "10s")
            if self._cluster is not None:
                self._cluster.close(timeout=5 if interrupted else None)


def silence_distributed() -> None:
    """No more log lines from distributed (nor its tornado and asyncio loops) in this process: on
    Ctrl-C, what it says of the work it loses is not news."""
    import logging

    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def make_executor(kind: str, workers: int | None = None, scheduler: str | None = None):
    """An executor by name: serial, pool or dask (a scheduler address implies dask)."""
    if scheduler:
        from hem_cli.study import require

        require("distributed", "--scheduler")
        return DaskExecutor(scheduler=scheduler)
    if kind == "serial":
        return SerialExecutor()
    if kind == "pool":
        return PoolExecutor(workers)
    from hem_cli.study import require

    require("distributed", "the dask executor (the default)")
    return DaskExecutor(workers)
