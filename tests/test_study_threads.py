"""A study's worker runs each variant on one core: the orbit kernels' points on the calling
thread alone (parallel.use_threads, per thread), with the same results as over all threads."""

from __future__ import annotations

import threading

import numpy as np

from hem_cli.core.orbits import parallel
from hem_cli.core.sweep import sweep
from hem_cli.synthetic.family import family


def _in_thread(fn):
    out = {}
    t = threading.Thread(target=lambda: out.setdefault("v", fn()))
    t.start()
    t.join()
    return out["v"]


def test_one_thread_gives_the_sweep_of_all_threads_and_stays_in_its_thread(monkeypatch):
    monkeypatch.setattr(parallel, "threads_max", lambda: 2)  # a split even where NUMBA_NUM_THREADS is 1
    mount = family(1, "stop", seed=31)[0]
    f, a = np.array([3.0, 9.0, 27.0, 81.0]), [0.5e-3]
    used = []
    real = parallel.run_split

    def spy(fn, NS, args):
        used.append(parallel.threads_in_use())
        return real(fn, NS, args)

    monkeypatch.setattr(parallel, "run_split", spy)
    many = sweep(mount, f, a)
    assert set(used) == {2}

    def one():
        parallel.use_threads(1)
        return sweep(mount, f, a), parallel.threads_in_use()

    used.clear()
    alone, threads = _in_thread(one)
    assert threads == 1 and set(used) == {1}
    assert parallel.threads_in_use() == 2  # this thread is untouched
    for q in ("K_dyn", "loss_angle", "P1_min", "decoupler_contact"):
        np.testing.assert_array_equal(getattr(alone, q), getattr(many, q))
    assert list(alone.state) == list(many.state)


def test_a_worker_runs_its_variants_on_one_thread(tmp_path, monkeypatch):
    from conftest import ROOT

    from hem_cli.study.file import load_study
    from hem_cli.study.runner import base_values
    from hem_cli.study.variant import run_batch

    monkeypatch.setattr(parallel, "threads_max", lambda: 2)
    path = tmp_path / "s.yaml"
    path.write_text(f"study: hem.study/1\nbase: {ROOT / 'tests/fixtures/study-mount.yaml'}\n"
                    "sweeps:\n  - {freq: \"5:20\", points: 4, amplitude: 1mm}\n"
                    "variables:\n  rubber.Kr: \"330:490 N/mm\"\ndesign: {method: lhs, n: 2, seed: 1}\n")
    study = load_study(str(path))
    used = []
    real = parallel.run_split
    monkeypatch.setattr(parallel, "run_split", lambda fn, NS, args: (used.append(parallel.threads_in_use()), real(fn, NS, args)))
    rows, after = _in_thread(lambda: (run_batch(study, [(0, base_values(study))]), parallel.threads_in_use()))
    assert rows[0]["status"] == "ok" and used and set(used) == {1}
    assert after == 2  # the calling thread's setting is back once the batch returns
