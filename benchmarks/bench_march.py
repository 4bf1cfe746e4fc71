"""Benchmark: the compiled time stepping (`core.orbits.kernels`) of this tree against another
tree's (the baseline, e.g. main before a change), in the same run, with the outputs compared.

Workloads, each on the example mount (`synthetic.measured.true_params`: the stop law and the
Maxwell-chain rubber) and on the first 3 members of `synthetic.family(3, law)` of each contact
law (resistance, spring, stop), at 4 frequencies (3, 12, 40, 150 Hz) x 2 amplitudes (1 mm,
0.1 mm) marched from rest (the plate 0.01 gap off centre):

* dwell : a stepped test's dwell, 10 cycles on 2048 steps per period with the force's harmonics
  (sens off: `core.stepped`'s march);
* shoot : one half period on 512 steps with the sensitivity dy/dy0 and the harmonics (the march
  of a Newton shooting iteration, `core.orbits.shooting`), repeated 40 times;
* stepped : `core.stepped.stepped_sweep` (up, dwell 12, measure 4; its step check and doubling)
  over 6 frequencies 2..100 Hz x the 2 amplitudes, on the example and on family member 1 of each
  law (so the whole protocol's cost, not only the march's).

Each tree runs in its own process (PYTHONPATH; its kernels compiled into its own cache, or
loaded from it, before the timing), one thread, CPU time (process_time: the load of the shared machine does not count as
work, though it slows the caches); the two trees alternate, `repeats` times, and the printed
ratio is the median of the per-repeat ratios baseline / this tree (> 1: this tree is faster). The
outputs (end states, sensitivities, harmonic sums; the stepped sweep's Kd, loss angle,
k_change, steps per period, converged, residual) are compared: "identical" when every value is
equal to the bit, else the largest difference relative to the output's scale per workload and
output (with --detail, per mount and output).

Run: python benchmarks/bench_march.py --baseline /work/main [repeats] [--detail]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
FREQUENCIES = (3.0, 12.0, 40.0, 150.0)  # Hz
AMPLITUDES = (1e-3, 1e-4)  # m
LAWS = ("resistance", "spring", "stop")
STEPPED_FREQUENCIES = (2.0, 4.5, 10.0, 22.0, 47.0, 100.0)  # Hz


def _mounts():
    from hem_cli.synthetic.family import family
    from hem_cli.synthetic.measured import true_params

    out = [("example", true_params())]
    for law in LAWS:
        out += [(f"{law} {i}", p) for i, p in enumerate(family(3, law))]
    return out


def _worker(out_npz: str, rounds: int) -> None:
    """Time the workloads (module docstring) `rounds` times; print JSON {workload: [seconds]}
    and save the outputs of the last round to out_npz."""
    import time

    import numpy as np

    from hem_cli.core.orbits.grids import period_grids
    from hem_cli.core.orbits.model import OrbitModel
    from hem_cli.core.orbits.parallel import use_threads
    from hem_cli.core.stepped import Protocol, stepped_sweep

    use_threads(1)
    F = np.tile(FREQUENCIES, len(AMPLITUDES))
    A = np.repeat(AMPLITUDES, len(FREQUENCIES))
    cases = []
    for name, p in _mounts():
        mod = OrbitModel(p, F, A)
        idx = np.arange(F.size)
        y0 = np.zeros((F.size, mod.ny))
        if mod.d is not None:
            y0[:, 3] = 0.01 * mod.d.gap
        cases.append((name, mod, idx, y0))

    def dwell(mod, idx, y0):
        TG, NS = period_grids(mod.T[idx], np.full(idx.size, 2048))
        return mod.run(idx, y0, TG, NS, sens=False, spec=True, nharm=20, reps=np.full(idx.size, 10))

    def shoot(mod, idx, y0):
        TG, NS = period_grids(0.5 * mod.T[idx], np.full(idx.size, 256))
        for _ in range(40):
            r = mod.run(idx, y0, TG, NS, sens=True, spec=True)
        return r

    def stepped(mod, idx, y0):
        r = stepped_sweep(mod.p, STEPPED_FREQUENCIES, AMPLITUDES, Protocol(dwell=12, measure=4))
        return [getattr(r, k) for k in ("K_dyn", "loss_angle", "k_change", "steps", "converged", "residual")]

    works = {"dwell": dwell, "shoot": shoot, "stepped": stepped}
    for fn in works.values():  # compile (or load the cache) before timing
        fn(cases[0][1], cases[0][2][:1], cases[0][3][:1])
    times = {k: [] for k in works}
    outputs = {}
    for _ in range(rounds):
        for key, fn in works.items():
            mine = cases if key != "stepped" else cases[::3]  # the example and one member per law
            t = time.process_time()
            res = [fn(mod, idx, y0) for _, mod, idx, y0 in mine]
            times[key].append(time.process_time() - t)
            for (name, *_), r in zip(mine, res):
                for j, a in enumerate(r):
                    outputs[f"{key}|{name}|{j}"] = np.asarray(a)
    np.savez(out_npz, **outputs)
    print(json.dumps(times))


def _run(tree: Path, npz: str, rounds: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    r = subprocess.run([sys.executable, __file__, "_worker", npz, str(rounds)], env=env, capture_output=True,
                       text=True, cwd=tree)
    if r.returncode:
        sys.exit(f"worker in {tree} failed:\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


STEPPED_OUTPUTS = ("K_dyn", "loss_angle", "k_change", "steps", "converged", "residual")


def _compare(a: str, b: str):
    """({workload: 'identical' or the largest |difference| / max |value| over its outputs},
    [(workload | mount | output, that difference) for every output that differs])."""
    import numpy as np

    A, B = np.load(a), np.load(b)
    worst, detail = {}, []
    for k in A.files:
        key = k.split("|")[0]
        x, y = A[k].astype(float), B[k].astype(float)
        d = 0.0
        if not np.array_equal(x.view(np.uint64), y.view(np.uint64)):
            with np.errstate(invalid="ignore"):
                d = float(np.nanmax(np.abs(x - y)) / max(np.nanmax(np.abs(x)), 1e-300))
            d = d if d > 0 else float("nan")  # differing only in where nan is
            name = k if key != "stepped" else k.rsplit("|", 1)[0] + "|" + STEPPED_OUTPUTS[int(k.rsplit("|", 1)[1])]
            detail.append((name, d))
        worst[key] = max(worst.get(key, 0.0), d) if d == d else float("nan")
    summary = {k: "identical" if v == 0.0 else f"max rel. difference {v:.2g}" for k, v in worst.items()}
    return summary, detail


def main() -> None:
    import numpy as np

    args = sys.argv[1:]
    if "--baseline" not in args:
        sys.exit(__doc__)
    i = args.index("--baseline")
    base = Path(args[i + 1]).resolve()
    rest = [a for a in args[:i] + args[i + 2:] if not a.startswith("--")]
    repeats = int(rest[0]) if rest else 3
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"baseline": base, "this tree": HERE}
        ratios, times = {}, {k: {} for k in trees}
        for _ in range(repeats):
            got = {k: _run(tree, os.path.join(tmp, f"{k}.npz"), 1) for k, tree in trees.items()}
            for w in got["baseline"]:
                for k in trees:
                    times[k].setdefault(w, []).append(got[k][w][0])
                ratios.setdefault(w, []).append(got["baseline"][w][0] / got["this tree"][w][0])
        diff, detail = _compare(os.path.join(tmp, "baseline.npz"), os.path.join(tmp, "this tree.npz"))
    print(f"baseline {base}, this tree {HERE}; {repeats} repeats, CPU s on one thread (median)")
    for w in ratios:
        print(f"{w:6s}: baseline {np.median(times['baseline'][w]):.3f} s, this tree "
              f"{np.median(times['this tree'][w]):.3f} s, ratio {np.median(ratios[w]):.2f}x "
              f"(repeats {', '.join(f'{r:.2f}' for r in ratios[w])}); outputs {diff[w]}")
    if "--detail" in sys.argv:
        for name, d in detail:
            print(f"  differs: {name}: {d:.3g}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "_worker":
        _worker(sys.argv[2], int(sys.argv[3]))
    else:
        main()
