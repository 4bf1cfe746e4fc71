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
Run: python benchmarks/bench_study.py [--n 40] [--workers 2] [--big 1000] [--base out/mount.yaml]
     [--sobol [--sobol-out DIR] [--seeds 1,2]]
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
    a = ap.parse_args()
    if a.sobol:
        sobol(a)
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
