"""Where a study's variants run: in this process, a local process pool, or a Dask cluster.

Each executor takes batches of variants (one task per batch, `variant.run_batch`) and yields each
batch's rows as it finishes, in whatever order; the study writes them down as they come
(`runner.Journal`), so a kill loses only the batches in flight. A worker process runs one variant
at a time on one core (numba's threads set to one) and compiles the kernels once (numba's cache
on disk makes that a load). A batch whose worker dies is run again on another (distributed does
that itself; the pool starts a new pool); one that kills every worker it meets comes back as
failed rows.

- SerialExecutor: in this process (a study of a few variants, or a debugger).
- PoolExecutor(workers): concurrent.futures.ProcessPoolExecutor, spawned processes.
- DaskExecutor(workers | scheduler): dask.distributed, on a LocalCluster of `workers` processes
  with one thread each, or on the cluster whose scheduler is at `scheduler` (tcp://HOST:8786).
"""

from __future__ import annotations

import os


def cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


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


class SerialExecutor:
    """Every batch in this process, one after the other."""

    name = "serial"
    workers = 1

    def run(self, study, batches):
        from hem_cli.study.variant import run_variant

        for batch in batches:  # row by row: nothing is in flight but the one variant
            for i, v in batch:
                yield [run_variant(study, i, v, single_thread=False)]

    def close(self) -> None:
        pass


_POOL_STUDY = None


def _pool_init(study) -> None:
    global _POOL_STUDY
    _POOL_STUDY = study


def _pool_batch(batch):
    from hem_cli.study.variant import run_batch

    return run_batch(_POOL_STUDY, batch)


class PoolExecutor:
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

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """dask.distributed: a LocalCluster of `workers` processes (one thread each), or the cluster
    of the scheduler at `scheduler`. `client` may be given instead (a test's own cluster)."""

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
                self._cluster = LocalCluster(n_workers=workers or cores(), threads_per_worker=1, processes=True,
                                             dashboard_address=":0", silence_logs=logging.ERROR)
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
            for future in futures:
                future.cancel()
            shared.release()

    def close(self) -> None:
        if self._own:
            self.client.close()
            if self._cluster is not None:
                self._cluster.close()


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
