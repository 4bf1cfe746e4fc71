"""Benchmark: hem study throughput on the example mount, the pipeline's two sweeps (1-50 Hz at
1 mm and 20-200 Hz at 0.1 mm, 50 points each) per variant, a Latin hypercube over Kr, C1, Ii and
Ri1 (+-20 %).

Measured in one run, so that the ratios compare like with like on this noisy shared machine:
- the single-process rate: variants per second in this process with numba on one thread (one
  core), the baseline;
- a local process pool and a dask.distributed LocalCluster, each with W workers (default 2, the
  cores): their rate once started, the parallel efficiency = rate / (W x the single-process
  rate), the start-up time, the overhead per variant (W x wall - the variants' own time) / n,
  and the workers' peak resident memory;
- with --big N: N variants (default 1000) on the LocalCluster, their time, and the projected
  time of 10^4 variants at that rate.
- with --sobol: the Sobol' study of configs/example-sobol.yaml (the example mount's eight most
  influential parameters, N = 256) with seeds 1 and 2 (journals in --sobol-out, so a re-run
  resumes), its time, S1 and ST of the 1 mm loss-angle peak and of Kd at 100 Hz and 0.1 mm, and
  whether every S1 of one seed lies within the other's 95 % interval.
- with --example: the variants of configs/example-study.yaml (its base out/mount.yaml, made by
  `hem pipeline configs/example-mount.yaml --out out`; --example-n of them, a seeded Latin
  hypercube over its variables), each process on one core (NUMBA_NUM_THREADS=1): variants per
  second per core in one process of this tree running them one at a time (`run_variant`, the
  baseline: the path before batching), and in batches of --batch (`run_batch`: a batch's sweeps
  solved as one; default all of them), and with --baseline TREE (a checkout of another commit,
  run with PYTHONPATH=TREE) that tree one at a time, alternating, --rounds times; the ratios to
  the baseline, and the largest relative difference of the batched rows' responses from the
  baseline's. Then the same variants split over two plain processes started together (after
  their kernels are loaded; batches as the study makes them for 2 workers), and run by the Dask
  LocalCluster of 2 workers through the study's evaluator (journal included), the two
  alternating --rounds times: the cluster's rate as a fraction of the plain processes' (the plain
  processes split the variants in two halves, the cluster hands them out as workers free up), and
  the CPU both spend on the same variants (the cluster's: its workers' processes and this one). Every
  process prints its own times, with the load average; the rates per core are given by wall time
  and by CPU time (on a shared machine a process's wall time includes the others' share of its
  core). Then, in this process, where a variant's CPU time goes: the compiled kernels' share
  (their calls timed) against the Python between them. With --warm: the variants' sweeps solved
  from the base design's orbits (`core.orbits.plan`: periodic_orbit(start=) and resolve_orbits),
  their CPU time against the study's cold solve and their K* against its K*, per point.
- with --dask-overhead: the CPU distributed's own threads take in a busy LocalCluster worker
  beyond its task's, with distributed's defaults and with the study's settings
  (`executors.LOCAL_CONFIG`), alternating --rounds times.
Run: python benchmarks/bench_study.py [--n 40] [--workers 2] [--big 1000] [--base out/mount.yaml]
     [--sobol [--sobol-out DIR] [--seeds 1,2]]
     [--example [--example-n 8] [--batch B] [--baseline TREE] [--rounds 1] [--warm]] [--dask-overhead]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from hem_cli.study.executors import DaskExecutor, PoolExecutor  # noqa: E402
from hem_cli.study.file import load_study  # noqa: E402
from hem_cli.study.runner import run_study  # noqa: E402
from hem_cli.study.variant import run_variant  # noqa: E402


def study_file(folder: Path, base: Path, n: int, seed: int) -> Path:
    from hem_cli.params import load_params

    p = load_params(base)
    keys = {"rubber.Kr": "N/m", "chamber.C1": "m^5/N", "inertia_track.Ii": "kg/m^4", "inertia_track.Ri1": "N*s/m^5"}
    lines = ["study: hem.study/1", f"base: {base.resolve()}", "sweeps:",
             '  - {freq: "1:50", points: 50, amplitude: 1mm}', '  - {freq: "20:200", points: 50, amplitude: 0.1mm}',
             "variables:"]
    lines += [f'  {k}: "{0.8 * p.value(k):.6g}:{1.2 * p.value(k):.6g} {u}"' for k, u in keys.items()]
    lines.append(f"design: {{method: lhs, n: {n}, seed: {seed}}}")
    lines.append("dask: {batch: 2}")  # small batches: the last tasks do not leave a worker idle
    path = folder / f"study-{n}-{seed}.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def rss_of(pids) -> list[float]:
    import psutil

    out = []
    for pid in pids:
        try:
            out.append(psutil.Process(pid).memory_info().rss / 2**20)
        except psutil.Error:
            pass
    return out


def timed(executor, study, folder):
    t0 = time.perf_counter()
    result = run_study(study, folder, executor)
    wall = time.perf_counter() - t0
    own = sum(r["time"] for r in result.rows) + (result.base or {}).get("time", 0.0)
    return result, wall, own


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=40, help="variants per executor")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--big", type=int, default=0, help="also run this many variants on the LocalCluster")
    ap.add_argument("--base", default=str(ROOT / "tests/fixtures/study-mount.yaml"))
    ap.add_argument("--sobol", action="store_true")
    ap.add_argument("--sobol-out", default=str(Path(tempfile.gettempdir()) / "bench-study-sobol"))
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--skip-rates", action="store_true", help="only the --big or --sobol runs")
    ap.add_argument("--example", action="store_true", help="configs/example-study.yaml per core, plain processes, Dask")
    ap.add_argument("--example-n", type=int, default=8)
    ap.add_argument("--baseline", default="", help="another tree (a checkout) to time the same variants with")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--batch", type=int, default=0, help="variants per batch on one core (default: all of --example-n)")
    ap.add_argument("--dask-overhead", action="store_true", help="distributed's own CPU in a busy worker")
    ap.add_argument("--warm", action="store_true", help="with --example: the variants solved from the base's orbits")
    a = ap.parse_args()
    if a.example:
        example(a)
    if a.sobol:
        sobol(a)
    if a.dask_overhead:
        dask_overhead(a)
    if a.skip_rates:
        return
    tmp = Path(tempfile.mkdtemp(prefix="bench-study-"))
    W = a.workers

    # the baseline: this process, numba on one thread
    study = load_study(str(study_file(tmp, Path(a.base), a.n, 1)))
    from hem_cli.study.designs import sample

    values = sample(study).values
    run_variant(study, 0, values[0])  # kernels loaded from the cache
    t0 = time.perf_counter()
    for i, v in enumerate(values):
        run_variant(study, i, v)
    single = a.n / (time.perf_counter() - t0)
    print(f"single process (one core): {single:.2f} variants/s ({1e3 / single:.0f} ms per variant); "
          f"load average {os.getloadavg()[0]:.1f}")

    for name, make in (("pool", lambda: PoolExecutor(W)), ("dask LocalCluster", lambda: DaskExecutor(W))):
        t0 = time.perf_counter()
        ex = make()
        warm = load_study(str(study_file(tmp, Path(a.base), 2 * W, 99)))  # starts the workers, loads the kernels
        run_study(warm, tmp / f"warm-{name}", ex)
        startup = time.perf_counter() - t0
        s = load_study(str(study_file(tmp, Path(a.base), a.n, 2)))
        result, wall, own = timed(ex, s, tmp / name.split()[0])
        if name == "pool":
            pids = [p.pid for p in ex._pool._processes.values()]
        else:
            pids = list(ex.client.run(os.getpid).values())
        memory = rss_of(pids)
        ex.close()
        rate = (a.n + 1) / wall
        per = own / (a.n + 1)  # a variant's own time in the workers (longer than alone when cores are shared)
        print(f"{name}, {W} workers: {rate:.2f} variants/s, efficiency {rate / (W * single):.2f} of {W} x single "
              f"({rate * per / W:.2f} of what the workers' own variant times allow: {1e3 * per:.0f} ms each, against "
              f"{1e3 / single:.0f} ms alone); start-up {startup:.1f} s; overhead "
              f"{1e3 * max(W * wall - own, 0) / (a.n + 1):.1f} ms per variant; worker RSS {max(memory):.0f} MB; "
              f"load average {os.getloadavg()[0]:.1f}")

    if a.big:
        ex = DaskExecutor(W)
        s = load_study(str(study_file(tmp, Path(a.base), a.big, 3)))
        result, wall, own = timed(ex, s, tmp / "big")
        memory = rss_of(list(ex.client.run(os.getpid).values()))
        ex.close()
        ok = sum(r["status"] == "ok" for r in result.rows)
        print(f"{a.big} variants on a LocalCluster of {W}: {wall:.0f} s ({a.big / wall:.2f} variants/s, {ok} ok); "
              f"10^4 variants projected {1e4 / (a.big / wall) / 60:.0f} min here; worker RSS {max(memory):.0f} MB")


# One process of the --example benchmark: loads the study and the variants (a JSON list of value
# lists), runs the first (kernels loaded), prints "ready", waits for a line on stdin, runs its slice
# of the rest, and prints {"n", "wall", "cpu", "failed"} as JSON. Mode "variant": one variant at a
# time (run_variant, the path before batching); "batch:B": batches of B (run_batch, a batch's
# sweeps solved as one). It imports hem_cli from PYTHONPATH (the tree under test), so it uses only
# what every tree has: load_study, run_variant and run_batch (in older trees a loop of run_variant).
WORKER = r"""
import json, sys, time
from hem_cli.study.file import load_study
from hem_cli.study.variant import run_batch, run_variant
study = load_study(sys.argv[1])
values = json.load(open(sys.argv[2]))
lo, hi, mode = int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
run_variant(study, -1, values[0])
print("ready", flush=True)
sys.stdin.readline()
t0, c0 = time.perf_counter(), time.process_time()
if mode == "variant":
    rows = [run_variant(study, i, values[i]) for i in range(lo, hi)]
else:
    B = int(mode.split(":")[1])
    rows = [r for j in range(lo, hi, B) for r in run_batch(study, [(i, values[i]) for i in range(j, min(j + B, hi))])]
print(json.dumps({"n": hi - lo, "wall": time.perf_counter() - t0, "cpu": time.process_time() - c0,
                  "failed": sum(r["status"] == "failed" for r in rows),
                  "rows": [{k: v for k, v in r.items() if k not in ("time", "curves")} for r in rows]}), flush=True)
"""


def start_workers(tree: Path, study: Path, values: Path, slices, mode: str = "variant"):
    """Processes of WORKER (one per slice, in `mode`) with PYTHONPATH=tree and one numba thread,
    started and loaded, then told to go together; their result dicts."""
    import json
    import subprocess

    env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_NUM_THREADS": "1"}
    procs = [subprocess.Popen([sys.executable, "-c", WORKER, str(study), str(values), str(lo), str(hi), mode], env=env,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True) for lo, hi in slices]
    for p in procs:
        line = p.stdout.readline()
        if line.strip() != "ready":
            sys.exit(f"a worker of {tree} did not start: {line!r}")
    for p in procs:
        p.stdin.write("go\n")
        p.stdin.flush()
    out = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    if any(p.returncode for p in procs):
        sys.exit(f"a worker of {tree} failed")
    return out


def agreement(one, other) -> float:
    """The largest relative difference between two runs' rows of the same variants, over their
    numeric responses and counts (0 where equal; inf where a status differs)."""
    worst = 0.0
    for r, q in zip(one, other):
        if r["status"] != q["status"]:
            return float("inf")
        for k, v in r.items():
            if isinstance(v, float) and v == v and k in q:
                worst = max(worst, abs(q[k] - v) / max(abs(v), 1e-300))
    return worst


def example(a) -> None:
    """configs/example-study.yaml per core, against --baseline, then 2 plain processes and Dask
    (module docstring)."""
    import json

    from scipy.stats import qmc

    from hem_cli.study.runner import Evaluator, Journal

    if not (ROOT / "out" / "mount.yaml").exists():
        sys.exit("needs out/mount.yaml: hem pipeline configs/example-mount.yaml --out out --no-plots")
    path = ROOT / "configs" / "example-study.yaml"
    study = load_study(str(path))
    from hem_cli.study.runner import base_values

    unit = qmc.LatinHypercube(d=len(study.variables), seed=7).random(a.example_n)
    values = [base_values(study)] + [[float(v.from_unit(u)) for v, u in zip(study.variables, row)] for row in unit]
    tmp = Path(tempfile.mkdtemp(prefix="bench-study-example-"))
    vfile = tmp / "values.json"
    vfile.write_text(json.dumps(values))
    n = a.example_n
    B = a.batch or n
    # one core: this tree's variants one at a time (the path before batching, the baseline), then
    # in batches of B; with --baseline, that tree's one at a time too; alternating, --rounds times
    runs = [("this tree, one variant at a time", ROOT, "variant"), (f"this tree, batches of {B}", ROOT, f"batch:{B}")]
    if a.baseline:
        runs.append(("baseline tree, one variant at a time", Path(a.baseline).resolve(), "variant"))
    rates: dict[str, list[float]] = {name: [] for name, _, _ in runs}
    cpu_rates: dict[str, list[float]] = {name: [] for name, _, _ in runs}  # per CPU second: the load's share left out
    rows: dict[str, list] = {}
    for r in range(a.rounds):
        for name, tree, mode in runs:
            (res,) = start_workers(tree, path, vfile, [(1, n + 1)], mode)
            rates[name].append(n / res["wall"])
            cpu_rates[name].append(n / res["cpu"])
            rows[name] = res["rows"]
            print(f"round {r + 1}, {name} ({tree}): {n / res['wall']:.3f} variants/s per core "
                  f"({1e3 * res['wall'] / n:.0f} ms a variant; CPU {1e3 * res['cpu'] / n:.0f} ms); "
                  f"{res['failed']} failed; load average {os.getloadavg()[0]:.1f}", flush=True)
    for name, _, _ in runs[1:]:
        for what, got in (("wall", rates), ("CPU", cpu_rates)):
            ratio = [x / y for x, y in zip(got[name], got[runs[0][0]])]
            print(f"{name} / one variant at a time in this tree, variants per second per core ({what} time): "
                  + ", ".join(f"{x:.2f}" for x in ratio) + f" (median {float(np.median(ratio)):.2f})")
    worst = agreement(rows[runs[0][0]], rows[runs[1][0]])
    print(f"batched rows against one at a time: largest relative difference of a response {worst:.2g}")
    where_time(study, values[1:])
    if a.warm:
        warm_starts(study, values)

    half = (n + 1) // 2 + 1
    ex = DaskExecutor(2)
    ratios, cpu_ratios = [], []
    from hem_cli.study.runner import batch_size

    size = batch_size(study, n, 2)  # the Dask tasks' batches; the plain processes run the same
    try:
        warm = Evaluator(study, Journal(tmp / "dask-warm", study), ex)
        warm([(-1, values[0]), (-2, [x * (1 + 1e-9) for x in values[0]])])  # loads the kernels in both workers
        for r in range(a.rounds):  # alternating, so that a change of the machine's load hits both
            plain = start_workers(ROOT, path, vfile, [(1, half), (half, n + 1)], f"batch:{size}")
            plain_rate = n / max(p["wall"] for p in plain)
            spans = ", ".join(f"{p['n']} in {p['wall']:.1f} s" for p in plain)
            print(f"round {r + 1}, 2 plain processes (batches of {size}): {plain_rate:.3f} variants/s ({spans}); "
                  f"load average {os.getloadavg()[0]:.1f}", flush=True)
            ev = Evaluator(study, Journal(tmp / f"dask-{r}", study), ex)
            c0, m0 = ex.client.run(time.process_time), time.process_time()
            t0 = time.perf_counter()
            got = ev(list(enumerate(values[1:], start=1)))
            wall = time.perf_counter() - t0
            c1, main_cpu = ex.client.run(time.process_time), time.process_time() - m0
            ratios.append(n / wall / plain_rate)
            # CPU: the workers' whole processes (their variants and distributed's threads) and this
            # one's (scheduler, journal) against the plain processes' variants: the overhead alone,
            # whatever the balance of the tasks over the workers
            dask_cpu = sum(c1[w] - c0[w] for w in c0) + main_cpu
            cpu_ratios.append(sum(p["cpu"] for p in plain) / dask_cpu)
            print(f"round {r + 1}, Dask LocalCluster of 2 (batches of {size}): {n / wall:.3f} variants/s ({n} in {wall:.1f} s, "
                  f"{sum(q['status'] == 'failed' for q in got)} failed), {ratios[-1]:.2f} of the 2 plain processes; "
                  f"CPU {dask_cpu:.1f} s (workers {dask_cpu - main_cpu:.1f}, this process {main_cpu:.1f}) against the plain "
                  f"processes' {sum(p['cpu'] for p in plain):.1f} s: {cpu_ratios[-1]:.2f}; load average {os.getloadavg()[0]:.1f}",
                  flush=True)
    finally:
        ex.close()
    print(f"Dask / 2 plain processes: median {float(np.median(ratios)):.2f} over {len(ratios)} rounds (variants per "
          f"second); by CPU, the plain processes' over Dask's: median {float(np.median(cpu_ratios)):.2f}")


def where_time(study, values) -> None:
    """The variants one at a time in this process on one thread: the share of its CPU time in the
    compiled kernels (every kernel call goes through `orbits.parallel.run_split`, timed here), the
    rest Python between the calls."""
    from hem_cli.core.orbits import parallel

    plain = parallel.run_split
    spent = [0.0, 0]

    def timed_split(*args):
        c = time.process_time()
        try:
            return plain(*args)
        finally:
            spent[0] += time.process_time() - c
            spent[1] += 1

    run_variant(study, -1, values[0])
    parallel.run_split = timed_split
    try:
        c0 = time.process_time()
        for i, v in enumerate(values, start=1):
            run_variant(study, i, v)
        total = time.process_time() - c0
    finally:
        parallel.run_split = plain
    print(f"one at a time in this process: {1e3 * total / len(values):.0f} ms of CPU a variant, "
          f"{100 * spent[0] / total:.0f} % of it in the compiled kernels ({spent[1] / len(values):.0f} calls a variant), "
          f"{100 * (1 - spent[0] / total):.0f} % Python between them", flush=True)


def warm_starts(study, values) -> None:
    """Less stepping a variant: its nonlinear sweeps solved from the base design's orbits (values[0];
    `orbits.plan`: its states, grids and Jacobians at the same points), on one thread, against the
    cold solve that a study runs. Two ways: `periodic_orbit(start=plan)` (the decisions taken
    afresh, the centred shooting started from the base's states on its grids coarsened), and
    `resolve_orbits` (no decision re-taken: Newton on the base's grids, as a calibration step;
    its K* on the points centred in both). CPU time a variant, and K*'s relative change from the
    cold solve per point, against the 1e-6 a batch must keep and the solver's stated accuracy
    (ktol: K*'s change under step doubling)."""
    from dataclasses import fields

    from hem_cli.core.orbits import OrbitOptions
    from hem_cli.core.orbits.parallel import single_thread
    from hem_cli.core.orbits.plan import OrbitPlan, plan_orbits, resolve_orbits
    from hem_cli.core.orbits.solve import periodic_orbit
    from hem_cli.study.variant import _Prepared

    opt = OrbitOptions()
    sweeps = [s for s in study.sweeps if not s.linear]
    points = [(np.tile(s.frequencies, s.amplitudes.size), np.repeat(s.amplitudes, s.frequencies.size)) for s in sweeps]
    with single_thread():
        models = [_Prepared(study, i, v).model for i, v in enumerate(values)]
        plans = [plan_orbits(models[0], f, x, options=opt)[1] for f, x in points]
        L = max(p.TG.shape[1] for p in plans)  # the plans of both sweeps, as one
        whole = OrbitPlan(**{f.name: np.concatenate([np.pad(p.TG, ((0, 0), (0, L - p.TG.shape[1]))) if f.name == "TG"
                                                     else getattr(p, f.name) for p in plans]) for f in fields(OrbitPlan)})

        def per_variant(solve):
            c0 = time.process_time()
            out = [solve(m) for m in models[1:]]
            return out, (time.process_time() - c0) / (len(models) - 1)

        cold, t_cold = per_variant(lambda m: [periodic_orbit(m, f, x, opt) for f, x in points])
        warm, t_warm = per_variant(lambda m: [periodic_orbit(m, f, x, opt, start=p) for (f, x), p in zip(points, plans)])
        held, t_held = per_variant(lambda m: resolve_orbits(m, whole, rtol=opt.rtol))

    def rel(a, b):
        return np.abs(a - b) / np.abs(b)

    K = [np.concatenate([o.K for o in c]) for c in cold]
    states = np.concatenate([np.concatenate([o.state for o in c]) for c in cold])
    changes = {"periodic_orbit(start=the base's plan), every point": (
        t_warm, np.concatenate([rel(np.concatenate([o.K for o in w]), k) for w, k in zip(warm, K)]),
        np.mean(states == np.concatenate([np.concatenate([o.state for o in w]) for w in warm])))}
    centred = (states == "centred") & np.tile(whole.half, len(cold))
    held_ok = np.concatenate([h[1] for h in held]) & centred
    changes["resolve_orbits(the base's plan), the points centred in both"] = (
        t_held, np.concatenate([rel(h[0], k) for h, k in zip(held, K)])[held_ok], held_ok.sum() / centred.sum())
    print(f"solved from the base's orbits, {len(cold)} variants: the cold solve (the study's) {1e3 * t_cold:.0f} ms of "
          f"CPU a variant", flush=True)
    for name, (t, d, frac) in changes.items():
        print(f"  {name}: {1e3 * t:.0f} ms ({t_cold / t:.2f}x the cold solve); "
              + ("states as the cold solve's at" if "start" in name else "converged at")
              + f" {100 * frac:.1f} % of the points; K* from the cold solve's: median {np.median(d):.2g}, "
              f"99th percentile {np.quantile(d, 0.99):.2g}, largest {d.max():.2g} relative; {100 * np.mean(d > 1e-6):.0f} % "
              f"of the points beyond 1e-6, {100 * np.mean(d > opt.ktol):.1f} % beyond ktol = {opt.ktol:g}", flush=True)


def busy(seconds: float) -> tuple[float, float]:
    """A task that keeps its thread busy in Python for `seconds` of its CPU: (its process's CPU
    beyond its thread's, its thread's), over the task."""
    t0, p0 = time.thread_time(), time.process_time()
    x = 0
    while time.thread_time() - t0 < seconds:
        for i in range(10000):
            x += i * i
    return time.process_time() - p0 - (time.thread_time() - t0), time.thread_time() - t0


def dask_overhead(a) -> None:
    """What distributed's own threads cost a busy worker of a LocalCluster of 2: a busy-loop task
    per worker (`busy`), the CPU its process spends beyond its thread's per CPU second of the task,
    and this process's (the scheduler's) CPU per second; with distributed's defaults and with the
    study's `executors.LOCAL_CONFIG`, alternating --rounds times."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    from hem_cli.study.executors import LOCAL_CONFIG

    for r in range(a.rounds):
        for name, config in (("distributed's defaults", {}), ("executors.LOCAL_CONFIG", LOCAL_CONFIG)):
            with dask.config.set(config):
                cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       silence_logs=logging.CRITICAL)
                client = Client(cluster)
            try:
                time.sleep(1)
                c0, t0 = time.process_time(), time.perf_counter()
                got = client.gather([client.submit(busy, 3.0, pure=False) for _ in range(2)])
                main = (time.process_time() - c0) / (time.perf_counter() - t0)
            finally:
                client.close()
                cluster.close()
            print(f"round {r + 1}, {name}: a busy worker's process spends "
                  + " and ".join(f"{100 * extra / own:.1f} %" for extra, own in got)
                  + f" more CPU than its task; the scheduler's process {100 * main:.1f} % of a core; "
                  f"load average {os.getloadavg()[0]:.1f}", flush=True)


def sobol(a) -> None:
    """The Sobol' study of configs/example-sobol.yaml, one run per seed (module docstring)."""
    out = Path(a.sobol_out)
    out.mkdir(parents=True, exist_ok=True)
    base = ROOT / "out" / "mount.yaml"
    if not base.exists():
        sys.exit("needs out/mount.yaml: hem pipeline configs/example-mount.yaml --out out")
    results = {}
    for seed in (int(s) for s in a.seeds.split(",")):
        path = out / f"example-sobol-{seed}.yaml"
        text = (ROOT / "configs/example-sobol.yaml").read_text()
        text = text.replace("base: ../out/mount.yaml", f"base: {base}").replace(
            "spec: example-spec.yaml", f"spec: {ROOT / 'configs/example-spec.yaml'}").replace("seed: 1}", f"seed: {seed}}}")
        path.write_text(text)
        study = load_study(str(path))
        ex = DaskExecutor(a.workers)
        t0 = time.perf_counter()
        result = run_study(study, out / f"seed-{seed}", ex)
        ex.close()
        wall = time.perf_counter() - t0
        results[seed] = result
        print(f"Sobol' N = {study.design.n}, seed {seed}: {len(result.rows)} variants, {result.ran} run now, "
              f"{result.reused} from the journal, {wall / 60:.1f} min")
        for name in ("peak_loss_angle@1mm", "kd@100Hz@0.1mm"):
            ix = result.indices[name]
            print(f"  {name}: " + ", ".join(f"{v} S1 {s1:.3f}+-{c1:.3f} ST {st:.3f}+-{c2:.3f}" for v, s1, c1, st, c2 in
                                            sorted(zip(study.names, ix["S1"], ix["S1_conf"], ix["ST"], ix["ST_conf"]),
                                                   key=lambda t: -t[3])))
    seeds = sorted(results)
    if len(seeds) == 2:
        one, two = (results[s].indices for s in seeds)
        for name in ("peak_loss_angle@1mm", "kd@100Hz@0.1mm"):
            inside = np.abs(one[name]["S1"] - two[name]["S1"]) <= np.maximum(one[name]["S1_conf"], two[name]["S1_conf"])
            print(f"  {name}: S1 of seed {seeds[0]} within the 95 % interval of seed {seeds[1]} for "
                  f"{int(inside.sum())} of {inside.size} parameters")


if __name__ == "__main__":
    main()
