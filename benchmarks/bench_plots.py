"""What the main job's plots cost: each plot of `hem pipeline configs/example-mount.yaml` drawn
again in process (median of --repeat draws, wall and CPU time), and the whole pipeline as a
process with its plots against the same pipeline with `--no-plots`, in the same run (median of
--runs each, run alternately).

The plot calls are captured from one in-process pipeline run (which also imports matplotlib and
loads the compiled kernels), then each is drawn again into a scratch file: the time a plot adds
to a command that has its data.

    python benchmarks/bench_plots.py [--runs 2] [--repeat 3]
"""

from __future__ import annotations

import argparse
import importlib
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PLOTS = {"hem_cli.plots.identify": "plot_identification", "hem_cli.plots.sweep": "plot_sweep",
         "hem_cli.plots.ogden": "plot_ogden_fit", "hem_cli.plots.stiffness": "plot_stiffness",
         "hem_cli.plots.chamber": "plot_chamber"}


def captured_plots(out: Path):
    """[(name, function, args, kwargs, first wall time)] of the plots one pipeline run draws."""
    calls = []
    for module_name, name in PLOTS.items():
        module = importlib.import_module(module_name)
        drawn = getattr(module, name)

        def capture(*args, _drawn=drawn, **kwargs):
            t0 = time.perf_counter()
            _drawn(*args, **kwargs)
            calls.append((Path(str(args[-1])).name, _drawn, args, kwargs, time.perf_counter() - t0))

        setattr(module, name, capture)
    from hem_cli.cli import app

    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        app(["pipeline", "configs/example-mount.yaml", "--out", str(out)], standalone_mode=False)
    finally:
        os.chdir(cwd)
    return calls


def pipeline(out: Path, plots: bool) -> tuple[float, float]:
    """(wall, CPU of the process) [s] of `hem pipeline` with or without plots."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hem_cli", "pipeline", "configs/example-mount.yaml", "--out", str(out),
                    "--plots" if plots else "--no-plots"], cwd=ROOT, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2, help="pipeline runs with and without plots (medians)")
    parser.add_argument("--repeat", type=int, default=3, help="draws of each plot (median)")
    args = parser.parse_args()
    os.environ.setdefault("PYTHONPATH", str(ROOT))
    scratch = Path(tempfile.mkdtemp(prefix="hem-bench-plots-"))
    calls = captured_plots(scratch / "captured")
    print(f"each plot of the pipeline drawn again, median of {args.repeat} (first: its draw in the pipeline run, "
          "which imports matplotlib)")
    total_wall = total_cpu = 0.0
    for name, drawn, call_args, kwargs, first in calls:
        walls, cpus = [], []
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            drawn(*call_args[:-1], scratch / f"again-{name}", **kwargs)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        wall, cpu = statistics.median(walls), statistics.median(cpus)
        total_wall += wall
        total_cpu += cpu
        print(f"  {name:32s} {wall:6.3f} s wall  {cpu:6.3f} s cpu   (first {first:.3f} s wall)")
    print(f"  {'all ' + str(len(calls)) + ' plots':32s} {total_wall:6.3f} s wall  {total_cpu:6.3f} s cpu")
    with_plots, without = [], []
    for k in range(args.runs):  # alternately, so that a change of the machine's load falls on both
        order = (True, False) if k % 2 == 0 else (False, True)
        for plots in order:
            (with_plots if plots else without).append(pipeline(scratch / f"run-{k}-{plots}", plots))
    wall_p, cpu_p = (statistics.median(x) for x in zip(*with_plots))
    wall_n, cpu_n = (statistics.median(x) for x in zip(*without))
    print(f"hem pipeline configs/example-mount.yaml, median of {args.runs}: with plots {wall_p:.2f} s wall, "
          f"{cpu_p:.2f} s cpu; --no-plots {wall_n:.2f} s wall, {cpu_n:.2f} s cpu; with / without "
          f"{wall_p / wall_n:.2f}x wall, {cpu_p / cpu_n:.2f}x cpu")


if __name__ == "__main__":
    main()
