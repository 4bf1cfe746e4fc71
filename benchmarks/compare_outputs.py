"""Outputs of a hem tree, written to a folder and compared byte for byte with another's: the check
that a refactor changes no result.

    python benchmarks/compare_outputs.py run DIR [--tree SRC]   # SRC: the tree to run (default: this one)
    python benchmarks/compare_outputs.py compare DIR_A DIR_B     # exit 0 when every file is identical

`run` writes into DIR (which must not exist):

* pipeline/ : `hem pipeline configs/example-mount.yaml --out pipeline --no-plots` on copies of the
  tree's configs/ and data/ (so every path in the outputs is relative and the same in both runs),
  plus the command's stdout, stderr and exit code;
* calibrate-*.yaml/.out : `hem calibrate` of the pipeline's mount against data/measured_sweep.csv
  (settled, and --linear) and every fourth point of data/measured_stepped.csv (--protocol
  stepped; the whole file takes minutes), with their stdout;
* family/ : for the first 3 members of `synthetic.family(3, law)` of each contact law (resistance,
  spring, stop), the settled `sweep`, the `--linear` sweep and the stepped (up, dwell 12, measure 4)
  sweep over 4 frequencies x 2 amplitudes: the sweep CSV (`io.sweep_csv`) and every field of the
  SweepResult, floats written exactly (float.hex).

`compare` lists the files that differ or exist on one side only.
"""

from __future__ import annotations

import argparse
import filecmp
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
LAWS = ("resistance", "spring", "stop")
FREQUENCIES = (3.0, 12.0, 40.0, 150.0)  # Hz
AMPLITUDES = (1e-3, 0.1e-3)  # m
CALIBRATIONS = {
    "settled": ["data/measured_sweep.csv", "--free", "Ii,Ri1,Ri2,Ap"],
    "linear": ["data/measured_sweep.csv", "--free", "Ii,Ri1,Ap", "--linear"],
    "stepped": ["data/measured_stepped_short.csv", "--free", "Ii,Ri1", "--protocol", "stepped"],
}


def _env(tree: Path) -> dict:
    return {**os.environ, "PYTHONPATH": str(tree), "COLUMNS": "140", "NO_COLOR": "1", "TERM": "dumb"}


def _hem(out: Path, tree: Path, name: str, args: list[str]) -> None:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "hem_cli", *args], cwd=out, env=_env(tree),
                       capture_output=True, text=True)
    (out / f"{name}.out").write_text(f"exit {r.returncode}\n--- stdout\n{r.stdout}--- stderr\n{r.stderr}")
    print(f"{name}: exit {r.returncode}, {time.perf_counter() - t0:.1f} s", flush=True)


def run(out: Path, tree: Path) -> None:
    out.mkdir(parents=True)
    for d in ("configs", "data"):
        shutil.copytree(tree / d, out / d)
    lines = (out / "data/measured_stepped.csv").read_text().splitlines(keepends=True)
    head = [x for x in lines if x.startswith("#")] + [lines[sum(x.startswith("#") for x in lines)]]
    rows = lines[len(head):]
    (out / "data/measured_stepped_short.csv").write_text("".join(head + rows[::4]))
    _hem(out, tree, "pipeline", ["pipeline", "configs/example-mount.yaml", "--out", "pipeline", "--no-plots"])
    for name, args in CALIBRATIONS.items():
        _hem(out, tree, f"calibrate-{name}",
             ["calibrate", "pipeline/mount.yaml", "--measured", *args, "-o", f"calibrate-{name}.yaml"])
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, __file__, "_family", str(out / "family")], env=_env(tree))
    print(f"family: exit {r.returncode}, {time.perf_counter() - t0:.1f} s", flush=True)
    for d in ("configs", "data"):
        shutil.rmtree(out / d)


def _text(v) -> str:
    import numpy as np

    if v is None or isinstance(v, (str, bool, int)):
        return repr(v)
    if isinstance(v, float):
        return v.hex()
    if isinstance(v, tuple):
        return "\n".join(map(str, v))
    a = np.asarray(v)
    if a.dtype.kind == "f":
        return " ".join(float(x).hex() for x in a.ravel())
    if a.dtype.kind == "c":
        return " ".join(f"{complex(x).real.hex()}{complex(x).imag.hex()}j" for x in a.ravel())
    return " ".join(map(str, a.ravel().tolist()))


def _family(out: Path) -> None:
    """Written by the tree on PYTHONPATH (run in a subprocess by `run`)."""
    import dataclasses

    import hem_cli
    from hem_cli.core.stepped import Protocol, stepped_sweep
    from hem_cli.core.sweep import sweep
    from hem_cli.io.sweep_csv import sweep_csv, sweep_rows
    from hem_cli.synthetic.family import family

    print(f"family: hem_cli from {Path(hem_cli.__file__).parent}", flush=True)
    out.mkdir()
    runs = {
        "settled": lambda p: sweep(p, FREQUENCIES, AMPLITUDES),
        "linear": lambda p: sweep(p, FREQUENCIES, AMPLITUDES, linear=True),
        "stepped": lambda p: stepped_sweep(p, FREQUENCIES, AMPLITUDES, Protocol(dwell=12, measure=4)),
    }
    for law in LAWS:
        for i, p in enumerate(family(3, law)):
            for name, fn in runs.items():
                res = fn(p)
                stem = out / f"{law}-{i}-{name}"
                stem.with_suffix(".csv").write_text(sweep_csv(sweep_rows(res), header=res.method))
                stem.with_suffix(".fields").write_text(
                    "".join(f"{f.name}: {_text(getattr(res, f.name))}\n" for f in dataclasses.fields(res)))


def compare(a: Path, b: Path) -> int:
    files = lambda root: {p.relative_to(root) for p in root.rglob("*") if p.is_file()}
    fa, fb = files(a), files(b)
    bad = [f"only in {a}: {p}" for p in sorted(fa - fb)] + [f"only in {b}: {p}" for p in sorted(fb - fa)]
    same = sorted(fa & fb)
    bad += [f"differs: {p}" for p in same if not filecmp.cmp(a / p, b / p, shallow=False)]
    print("\n".join(bad) if bad else f"identical: {len(same)} files")
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("out", type=Path)
    r.add_argument("--tree", type=Path, default=HERE)
    c = sub.add_parser("compare")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    f = sub.add_parser("_family")
    f.add_argument("out", type=Path)
    ns = ap.parse_args()
    if ns.cmd == "run":
        run(ns.out.resolve(), ns.tree.resolve())
        return 0
    if ns.cmd == "_family":
        _family(ns.out)
        return 0
    return compare(ns.a, ns.b)


if __name__ == "__main__":
    sys.exit(main())
