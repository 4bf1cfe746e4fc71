"""What every command costs as a whole process, against `python -c "import scipy.optimize"` in the
same run (median of --runs runs each; wall time and the child's CPU time, user + system).

Each command runs on the bundled data as the README shows it, in a scratch folder that holds the
parameter set the README's pipe makes (made once, untimed). Heavy libraries are imported where a
command needs them: pandas only for a CSV that pyarrow cannot read as numbers, pint without its
dask integration, scipy's submodules, matplotlib and numba inside the functions that use them; the
command line builds only the command it runs (its module imported when it is looked up) and
coerces its options without pydantic. So a step of the chain such as `hem stiffness` should cost
about what importing scipy.optimize costs. Also: `hem --help` against a bare two-command typer app,
the heavy modules `import hem_cli.cli` pulls in (none), and the README's five-stage pipe (five
processes) against `hem pipeline` running the same five steps in one process.

--against TREE times the steps fit-ogden and stiffness of this tree and of another checkout
(its folder, e.g. a worktree of main) in turns, run by run, with the baseline between them, and
prints only those: on a loaded machine the fairest comparison of two versions.

    python benchmarks/bench_startup.py [--runs 3] [--against TREE]
"""

from __future__ import annotations

import argparse
import os
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEM = f"{shlex.quote(sys.executable)} -m hem_cli"

TWO_COMMANDS = """import typer
app = typer.Typer()
@app.command()
def a(x: int = 1):
    \"\"\"First.\"\"\"
@app.command()
def b(y: str = "z"):
    \"\"\"Second.\"\"\"
app()
"""

OGDEN = ("fit-ogden --uniaxial data/treloar1944_uniaxial.csv --biaxial data/treloar1944_equibiaxial.csv "
         "--shear data/treloar1944_pureshear.csv --terms 3")
STEPS = [  # the README's pipe, stage by stage
    f"{OGDEN} --params configs/example-mount-base.yaml",
    "stiffness data/spring_fd.csv --factor 1.4 --loss-angle 4deg --at-frequency 10Hz",
    "chamber --pv data/chamber_pv.csv --piston data/chamber_piston.csv --lower-pv data/lower_pv.csv",
    "identify inertia-track data/track_level1.csv data/track_level2.csv data/track_level3.csv",
    "identify decoupler data/decoupler_level1.csv data/decoupler_level2.csv data/decoupler_level3.csv",
]
COMMANDS = [  # (what, command line after `hem`): each command once, on the README's data
    ("fit-ogden", OGDEN),
    ("stiffness", "stiffness data/spring_fd.csv --factor 1.4 --loss-angle 4deg --at-frequency 10Hz"),
    ("chamber", STEPS[2]),
    ("identify inertia-track", STEPS[3]),
    ("identify decoupler", STEPS[4]),
    ("params show", "params show mount.yaml"),
    ("params validate", "params validate mount.yaml"),
    ("sweep (2 x 50 points)", "sweep mount.yaml --freq 1:200 --points 50 --amplitude 1mm --amplitude 0.1mm -o s.csv"),
    ("simulate", "simulate mount.yaml --freq 10 --amplitude 1mm --cycles 3 -o h.csv"),
    ("check", "check s.csv --spec configs/example-spec.yaml"),
    ("export table", "export table mount.yaml --freq 1:200 --points 10 --amplitude 1mm -o t.csv"),
    ("calibrate --help", "calibrate --help"),
    ("fe --help", "fe stiffness --help"),
    ("study --help", "study --help"),
    ("pipeline --help", "pipeline --help"),
]
HEAVY = ("numpy", "scipy", "pandas", "pint", "matplotlib", "numba", "pyarrow", "pydantic", "dask")


def timed(command: str, cwd: Path, runs: int, *, shell: bool = False) -> tuple[float, float]:
    """(median wall time, median CPU time of the child processes) [s] of `command` (exit 0 or 4)."""
    walls, cpus = [], []
    for _ in range(runs):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run(command if shell else shlex.split(command), cwd=cwd, shell=shell,
                              executable="/bin/bash" if shell else None,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        if done.returncode not in (0, 4):
            raise SystemExit(f"{command}: exit {done.returncode}\n{done.stderr}")
    return statistics.median(walls), statistics.median(cpus)


def scratch() -> Path:
    """A folder with data/ and configs/ linked, mount.yaml made by the README's pipe, s.csv by a
    sweep of it, and steps.yaml: a pipeline config of the pipe's five steps (no sweeps)."""
    d = Path(tempfile.mkdtemp(prefix="hem-bench-startup-"))
    for name in ("data", "configs"):
        (d / name).symlink_to(ROOT / name)
    pipe = " | ".join(f"{HEM} {s}" for s in STEPS) + " > mount.yaml"
    subprocess.run(pipe, cwd=d, shell=True, executable="/bin/bash", check=True, stderr=subprocess.DEVNULL)
    subprocess.run(shlex.split(f"{HEM} {COMMANDS[7][1]}"), cwd=d, check=True, stderr=subprocess.DEVNULL)
    config = ["pipeline: hem.pipeline/1", f"params: {ROOT / 'configs/example-mount-base.yaml'}", "steps:"]
    for step in STEPS:
        words = shlex.split(step)
        name = " ".join(words[:2]) if words[0] == "identify" else words[0]
        rest = words[2:] if words[0] == "identify" else words[1:]
        options, records = {}, []
        i = 0
        while i < len(rest):
            if rest[i].startswith("--"):
                options[rest[i][2:]] = rest[i + 1]
                i += 2
            else:
                records.append(rest[i])
                i += 1
        options.pop("params", None)
        config.append(f"  - {name}:")
        for key, value in options.items():
            config.append(f"      {key}: {str(ROOT / value) if value.startswith('data/') else value}")
        if records:
            key = "records" if words[0] == "identify" else "fd"
            shown = [str(ROOT / r) for r in records]
            config.append(f"      {key}: {shown if key == 'records' else shown[0]}")
    (d / "steps.yaml").write_text("\n".join(config) + "\n", encoding="utf-8")
    return d


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="runs of each command (the median is shown)")
    parser.add_argument("--against", metavar="TREE", help="time fit-ogden and stiffness against another checkout, in turns")
    args = parser.parse_args()
    os.environ.setdefault("PYTHONPATH", str(ROOT))
    d = scratch()
    py = shlex.quote(sys.executable)
    if args.against:
        return against(Path(args.against).resolve(), d, args.runs)
    base_wall, base_cpu = timed(f"{py} -c 'import scipy.optimize'", d, args.runs)
    bare_wall, _ = timed(f"{py} -c pass", d, args.runs)
    rows = [("python -c 'import scipy.optimize' (baseline)", base_wall, base_cpu)]
    for what, line in [("--help", "--help")] + COMMANDS:
        wall, cpu = timed(f"{HEM} {line}", d, args.runs)
        rows.append((f"hem {what}", wall, cpu))
    print(f"{args.runs} runs each, medians; ratios to the baseline of this run (python -c pass: {bare_wall:.2f} s)")
    print(f"{'':48s} {'wall [s]':>9s} {'ratio':>6s} {'cpu [s]':>8s} {'ratio':>6s}")
    for what, wall, cpu in rows:
        print(f"{what:48s} {wall:9.2f} {wall / base_wall:6.2f} {cpu:8.2f} {cpu / base_cpu:6.2f}")
    two_wall, two_cpu = timed(f"{py} -c {shlex.quote(TWO_COMMANDS)} --help", d, args.runs)
    help_wall, help_cpu = next((w, c) for what, w, c in rows if what == "hem --help")
    print(f"hem --help against a two-command typer app's --help: {help_wall / two_wall:.2f}x wall, "
          f"{help_cpu / two_cpu:.2f}x cpu")
    heavy = subprocess.run([sys.executable, "-c", f"import sys, hem_cli.cli; print(sorted(m for m in {HEAVY!r} "
                            "if m in sys.modules))"], check=True, capture_output=True, text=True).stdout.strip()
    print(f"heavy modules imported by `import hem_cli.cli`: {heavy}")
    pipe = " | ".join(f"{HEM} {s}" for s in STEPS) + " > piped.yaml"
    pipe_wall, pipe_cpu = timed(pipe, d, args.runs, shell=True)
    one_wall, one_cpu = timed(f"{HEM} pipeline steps.yaml --out run --no-plots", d, args.runs)
    print(f"the README's five-stage pipe: {pipe_wall:.2f} s wall, {pipe_cpu:.2f} s cpu; `hem pipeline` of the same "
          f"five steps: {one_wall:.2f} s wall, {one_cpu:.2f} s cpu; pipe / pipeline {pipe_wall / one_wall:.2f}x wall, "
          f"{pipe_cpu / one_cpu:.2f}x cpu")


def against(tree: Path, d: Path, runs: int) -> None:
    """fit-ogden and stiffness of this tree and of `tree`, and the baseline, in turns (one run of
    each at a time), medians of `runs`."""
    py = shlex.quote(sys.executable)
    lines = {"baseline": f"{py} -c 'import scipy.optimize'"}
    for what, line in COMMANDS[:2]:
        lines[f"hem {what} (this tree)"] = f"env PYTHONPATH={shlex.quote(str(ROOT))} {HEM} {line}"
        lines[f"hem {what} ({tree})"] = f"env PYTHONPATH={shlex.quote(str(tree))} {HEM} {line}"
    times = {what: [] for what in lines}
    for _ in range(runs):
        for what, line in lines.items():
            times[what].append(timed(line, d, 1))
    base_wall, base_cpu = (statistics.median(t[i] for t in times["baseline"]) for i in (0, 1))
    print(f"{runs} runs each, in turns, medians; ratios to the baseline, python -c 'import scipy.optimize'")
    print(f"{'':60s} {'wall [s]':>9s} {'ratio':>6s} {'cpu [s]':>8s} {'ratio':>6s}")
    for what, t in times.items():
        wall, cpu = (statistics.median(x[i] for x in t) for i in (0, 1))
        print(f"{what:60s} {wall:9.2f} {wall / base_wall:6.2f} {cpu:8.2f} {cpu / base_cpu:6.2f}")


if __name__ == "__main__":
    main()
