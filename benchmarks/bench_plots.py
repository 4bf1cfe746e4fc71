"""What plots cost: every plot function drawn again in process (median of --repeat draws, wall
and CPU time), and the whole pipeline as a process with its plots against the same pipeline with
`--no-plots`, in the same run (median of --runs each, run alternately).

The plot calls are captured from the commands that draw them, run in process: one pipeline run
of configs/example-mount.yaml (the fit-ogden, stiffness, chamber, identification, sweep and
amplitude plots; it also imports matplotlib and loads the compiled kernels), then the README's
other plotting commands on its set, on smaller grids where the plot is the same kind (the
amplitude map, the stepped sweep, a simulated history, an engine mass's transmissibility and
history, the rig record, a calibration, an overlay, FE preload, deformed section and impedance
plots, a Morris study's plots). Each plot is then drawn again into a scratch file: the time a
plot adds to a command that has its data. In the pipeline processes the plots are drawn as
`hem pipeline` draws them: by a second process while the steps compute.

The captured calls are drawn by a fresh process per checkout (`--against TREE` adds another
checkout, e.g. the code before a change, drawing the same calls and running the same pipelines
in the same run, alternately), which imports matplotlib first: its import is timed apart from
the plots.

    python benchmarks/bench_plots.py [--runs 3] [--repeat 3] [--no-pipeline] [--against TREE]
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import pickle
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PLOTS = {"hem_cli.plots.identify": ["plot_identification"],
         "hem_cli.plots.sweep": ["plot_sweep", "plot_history", "plot_overlay"],
         "hem_cli.plots.ogden": ["plot_ogden_fit"], "hem_cli.plots.stiffness": ["plot_stiffness"],
         "hem_cli.plots.chamber": ["plot_chamber"], "hem_cli.plots.rig": ["plot_rig"],
         "hem_cli.plots.calibrate": ["plot_calibration"],
         "hem_cli.plots.fe": ["plot_deformed", "plot_impedance", "plot_preload"],
         "hem_cli.plots.transmissibility": ["plot_transmissibility", "plot_forced_history"],
         "hem_cli.study.plots": ["plot_sensitivity", "plot_scatter", "plot_pareto", "plot_bands"]}
# the README's other plotting commands, on the pipeline's set (M) into the scratch folder (X)
COMMANDS = [
    "sweep M --freq 1:200 --points 20 --amplitude 0.05:2mm --amplitude-points 6 -o X/map.csv --plot X/map.png",
    "sweep M --protocol stepped --direction down --dwell 20 --measure 5 -o X/stepped.csv --plot X/stepped.png",
    "simulate M --freq 10 --amplitude 1mm --cycles 3 -o X/history.csv --plot X/history.png",
    "sweep M --mass 60kg --force 100N --freq 2:50 --points 13 -o X/engine.csv --plot X/engine.png",
    "simulate M --freq 17.1 --mass 60kg --force 100N --cycles 2 -o X/engine-history.csv --plot X/engine-history.png",
    "rig data/rig_stepped.csv --settle 15 -o X/rig.csv --plot X/rig.png",
    "calibrate M --measured data/measured_sweep.csv --free Ii,Ri1,Ri2,Ap -o X/cal.yaml --plot X/cal.png",
    "plot X/captured/sweep-1.csv X/captured/sweep-2.csv data/measured_sweep.csv -o X/overlay.png",
    "fe stiffness configs/example-spring.yaml --params M --mesh coarse -o X/fe.yaml --plot X/fe-stiffness.png",
    "fe preload configs/example-spring.yaml --params M --preload 0:2000N --points 3 --mesh coarse --plot X/preload.png",
    "fe track configs/example-track.yaml --params M --plot X/track-Z.png -o X/track.yaml",
    "study X/study.yaml --out X/study --executor serial",
]
STUDY = """study: hem.study/1
base: {base}
sweeps:
  - {{freq: "1:50", points: 8, amplitude: 1mm}}
  - {{freq: "20:200", points: 8, amplitude: 0.1mm}}
spec: {spec}
variables:
  rubber.Kr: "330:490 N/mm"
  chamber.Ap: "6.4e-3:9.6e-3 m^2"
design: {{method: morris, n: 2, seed: 1}}
"""


def captured_plots(out: Path, pipeline: bool = True):
    """[(name, function, args, kwargs, first wall time)] of the plots the pipeline run and
    COMMANDS draw (drawn in this process: no background drawing while they are captured)."""
    import shlex

    import hem_cli.plots

    calls = []
    for module_name, names in PLOTS.items():
        module = importlib.import_module(module_name)
        for name in names:
            drawn = getattr(module, name)

            def capture(*args, _drawn=drawn, **kwargs):
                t0 = time.perf_counter()
                value = _drawn(*args, **kwargs)
                path = kwargs.get("path", args[-1])
                calls.append((Path(str(path)).name, _drawn, args, kwargs, time.perf_counter() - t0))
                return value

            setattr(module, name, capture)
    in_background = hem_cli.plots.drawing_in_background
    hem_cli.plots.drawing_in_background = lambda *args, **kwargs: in_background(False)
    from hem_cli.cli import app

    cwd = os.getcwd()
    os.chdir(ROOT)
    mount = out / "captured" / "mount.yaml"
    (out / "study.yaml").write_text(STUDY.format(base=mount, spec=ROOT / "configs/example-spec.yaml"), encoding="utf-8")
    try:
        app(["pipeline", "configs/example-mount.yaml", "--out", str(out / "captured")], standalone_mode=False)
        for line in COMMANDS:
            words = [w.replace("X/", f"{out}/") if w != "M" else str(mount) for w in shlex.split(line)]
            try:
                app(words, standalone_mode=False)
            except SystemExit as exc:
                if exc.code not in (0, 4, None):
                    print(f"  hem {line}: exit {exc.code}")
            except Exception as exc:  # a command this checkout does not have: its plots are not measured
                print(f"  hem {line}: {type(exc).__name__}: {exc}")
    finally:
        os.chdir(cwd)
        hem_cli.plots.drawing_in_background = in_background
    return calls


def draw_calls(tree: Path, calls_file: Path, out: Path, repeat: int) -> dict:
    """{"import": CPU [s] of importing matplotlib, name: (wall, CPU) [s], medians of `repeat`
    draws} of the pickled plot calls, drawn by a fresh process importing hem_cli from `tree`."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run([sys.executable, __file__, "--draw", str(calls_file), str(out), str(repeat)], env=env,
                          cwd=ROOT, check=True, capture_output=True, text=True)
    return json.loads(done.stdout.splitlines()[-1])


def _draw(calls_file: str, out: str, repeat: str) -> None:
    """The --draw process: matplotlib imported (timed), then each call drawn `repeat` times."""
    c0 = time.process_time()
    import matplotlib.backends.backend_agg  # noqa: F401  (timed)

    answer = {"import": time.process_time() - c0}
    for name, module, function, args, kwargs in pickle.loads(Path(calls_file).read_bytes()):
        drawn = getattr(importlib.import_module(module), function)
        again = Path(out) / name
        walls, cpus = [], []
        for _ in range(int(repeat)):
            t0, c0 = time.perf_counter(), time.process_time()
            if "path" in kwargs:
                drawn(*args, **{**kwargs, "path": again})
            else:
                drawn(*args[:-1], again, **kwargs)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        answer[name] = (statistics.median(walls), statistics.median(cpus))
    print(json.dumps(answer))


def pipeline(tree: Path, out: Path, plots: bool) -> tuple[float, float]:
    """(wall, CPU of the process and its children) [s] of `hem pipeline` with or without plots,
    hem_cli imported from `tree`."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-P", "-m", "hem_cli", "pipeline", "configs/example-mount.yaml", "--out", str(out),
                    "--plots" if plots else "--no-plots"], cwd=ROOT, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(tree)})
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def main():
    if len(sys.argv) == 5 and sys.argv[1] == "--draw":
        return _draw(*sys.argv[2:])
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="pipeline runs with and without plots (medians)")
    parser.add_argument("--no-pipeline", action="store_true", help="only the plots, not the pipeline processes")
    parser.add_argument("--repeat", type=int, default=3, help="draws of each plot (median)")
    parser.add_argument("--against", type=Path, help="another checkout (its root), measured the same way in this run")
    args = parser.parse_args()
    os.environ.setdefault("PYTHONPATH", str(ROOT))
    trees = {"this": ROOT} | ({"against": args.against.resolve()} if args.against else {})
    scratch = Path(tempfile.mkdtemp(prefix="hem-bench-plots-"))
    calls = captured_plots(scratch)
    calls_file = scratch / "calls.pickle"
    calls_file.write_bytes(pickle.dumps([(name, drawn.__module__, drawn.__name__, a, k) for name, drawn, a, k, _ in calls]))
    drawn = {}
    for label, tree in trees.items():
        (scratch / label).mkdir()
        drawn[label] = draw_calls(tree, calls_file, scratch / label, args.repeat)
    print(f"each plot drawn again by a fresh process per checkout, median of {args.repeat} (matplotlib imported "
          f"first, timed apart; first: the plot's draw in the command's run here)")
    header = "".join(f"  {label + ': wall, cpu [s]':>24s}" for label in trees)
    print(f"  {'plot':32s}{header}")
    totals = {label: [0.0, 0.0] for label in trees}
    for name, *_, first in calls:
        row = ""
        for label in trees:
            wall, cpu = drawn[label].get(name, (float("nan"), float("nan")))
            totals[label][0] += wall
            totals[label][1] += cpu
            row += f"  {wall:11.3f} {cpu:11.3f}"
        print(f"  {name:32s}{row}   (first {first:.3f} s wall)")
    print(f"  {'all ' + str(len(calls)) + ' plots':32s}" + "".join(f"  {w:11.3f} {c:11.3f}" for w, c in totals.values()))
    print(f"  {'matplotlib import (cpu)':32s}" + "".join(f"  {'':11s} {drawn[label]['import']:11.3f}" for label in trees))
    for label in trees:
        cpus = [drawn[label][name][1] for name, *_ in calls if name in drawn[label]]
        print(f"  {label}: {sum(c < 0.3 for c in cpus)} of {len(cpus)} plots under 0.3 s of CPU; the slowest "
              f"{max(cpus):.3f} s")
    if args.no_pipeline:
        return
    runs = {(label, plots): [] for label in trees for plots in (True, False)}
    for k in range(args.runs):  # alternately, so that a change of the machine's load falls on both
        order = [(label, plots) for label in trees for plots in ((True, False) if k % 2 == 0 else (False, True))]
        for label, plots in order if k % 2 == 0 else order[::-1]:
            runs[label, plots].append(pipeline(trees[label], scratch / f"run-{label}-{k}-{plots}", plots))
    for label in trees:
        wall_p, cpu_p = (statistics.median(x) for x in zip(*runs[label, True]))
        wall_n, cpu_n = (statistics.median(x) for x in zip(*runs[label, False]))
        print(f"{label}: hem pipeline configs/example-mount.yaml, median of {args.runs}: with plots {wall_p:.2f} s wall, "
              f"{cpu_p:.2f} s cpu; --no-plots {wall_n:.2f} s wall, {cpu_n:.2f} s cpu; with / without "
              f"{wall_p / wall_n:.2f}x wall, {cpu_p / cpu_n:.2f}x cpu")


if __name__ == "__main__":
    main()
