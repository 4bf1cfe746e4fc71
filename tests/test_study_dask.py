"""hem study on a real dask.distributed LocalCluster of two worker processes, and on a process
pool: the same rows as in this process, and a worker killed mid-study loses no finished row."""

from __future__ import annotations

import os
import signal

import pandas as pd
import pytest

from helpers import SWEEPS, results, write_study

pytestmark = pytest.mark.slow  # real Dask worker processes: seconds each

distributed = pytest.importorskip("distributed")

BODY = SWEEPS.replace("points: 8", "points: 6") + """variables:
  rubber.Kr: "350:450 N/mm"
  chamber.C1: "1.3e5:1.9e5 mm^5/N"
design: {method: lhs, n: 8, seed: 11}
dask: {batch: 1}
"""


@pytest.fixture(scope="module")
def client():
    """hem's own local cluster of two workers (`DaskExecutor`, its settings)."""
    from hem_cli.study.executors import DaskExecutor

    ex = DaskExecutor(2)
    yield ex.client
    ex.close()


def _run(study, folder, executor, progress=None):
    from hem_cli.study.runner import run_study

    return run_study(study, folder, executor, progress=progress)


def test_the_rows_are_the_same_whichever_executor_runs_them(tmp_path, client):
    from hem_cli.study.executors import DaskExecutor, PoolExecutor, SerialExecutor
    from hem_cli.study.file import load_study

    study = load_study(str(write_study(tmp_path, BODY)))
    serial = _run(study, tmp_path / "serial", SerialExecutor())
    dask = _run(study, tmp_path / "dask", DaskExecutor(client=client))
    assert dask.workers == 2 and dask.ran == 9
    pool = PoolExecutor(2)
    try:
        pooled = _run(study, tmp_path / "pool", pool)
    finally:
        pool.close()
    expected = results(study, serial.rows)
    pd.testing.assert_frame_equal(results(study, dask.rows), expected)
    pd.testing.assert_frame_equal(results(study, pooled.rows), expected)
    assert set(expected["status"]) == {"ok"}


def test_the_local_clusters_workers_run_without_distributeds_monitoring(client):
    """The settings of `executors.LOCAL_CONFIG` (the profiler off, the ticks and monitors slowed)
    reach both worker processes, which start with them."""
    import dask

    from hem_cli.study.executors import LOCAL_CONFIG

    got = client.run(lambda: {key: dask.config.get(key) for key in LOCAL_CONFIG})
    assert len(got) == 2 and all(v == LOCAL_CONFIG for v in got.values())
    assert LOCAL_CONFIG["distributed.worker.profile.enabled"] is False


def test_a_worker_killed_mid_study_loses_no_finished_row(tmp_path, client):
    from hem_cli.study.executors import DaskExecutor
    from hem_cli.study.file import load_study
    from hem_cli.study.runner import JOURNAL

    study = load_study(str(write_study(tmp_path, BODY.replace("seed: 11", "seed: 12"))))
    out = tmp_path / "out"
    pids = client.run(os.getpid)  # worker address -> pid
    killed = {}

    def progress(done, total):
        if done >= 2 and not killed:  # rows finished and journaled; others in flight
            killed["rows"] = (out / JOURNAL).read_text().splitlines()[1:]
            address, pid = sorted(pids.items())[0]
            os.kill(pid, signal.SIGKILL)
            killed["pid"] = pid

    result = _run(study, out, DaskExecutor(client=client), progress)
    assert killed and len(killed["rows"]) >= 2
    assert len(result.rows) == 8 and all(r["status"] == "ok" for r in result.rows)
    assert result.ran == 9  # each variant (and the base) ran to a row once: a lost task ran again elsewhere
    final = (out / JOURNAL).read_text().splitlines()[1:]
    assert final[:len(killed["rows"])] == killed["rows"]  # what was written before the kill stays
    assert len(final) == 9
    client.wait_for_workers(2, timeout=60)  # the nanny restarts the killed worker (for the next test)
