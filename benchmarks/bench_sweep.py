"""Benchmark: nonlinear LP sweep, 200 log-spaced frequencies 1..200 Hz x (1 mm, 0.1 mm), example
mount with the decoupler (at its stop, the default contact) and its rubber the Maxwell chain
(synthetic.measured.true_params), against per-point solve_ivp (Radau, rtol 1e-8) of the fluid's five
states and the chain's branch states timed on a few points in the same run and scaled to the sweep.

The baseline per point integrates from rest for 10 track decay times (2 Ii / Ri1 each) plus 3
cycles -- the least that removes the track transient; it ignores the plate drift (hundreds of
cycles), so the baseline is flattered. Each repeat times one sweep and then the baseline points,
so that a ratio compares runs under the same machine load (this 2-core VM drifts by +-20 %);
prints medians of the times and of the per-repeat ratios; tracemalloc peak memory of one sweep.

With --stepped it also times the stepped-sine protocol (core.stepped: 100 frequencies 1..200 Hz x
2 amplitudes, 20-cycle dwell), against solve_ivp Radau (rtol 1e-8) marching the same 20-cycle dwell
on a few points in the same run, scaled to the sweep.

With --family N it then times the seeded family of SYNTHETIC mounts (hem_cli.synthetic.family,
N per contact law; default 20): per mount the pipeline's two sweeps (1-50 Hz at 1 mm and
20-200 Hz at 0.1 mm, 50 points each); prints per law the median and worst time per mount, the
worst over the median, the points answered (converged) and the states.
Run: python benchmarks/bench_sweep.py [repeats] [--stepped] [--family N]
"""

import os
import subprocess
import sys
import tempfile
import time
import tracemalloc

import numpy as np
from scipy.integrate import solve_ivp

from hem_cli.core.lp_model import rhs
from hem_cli.core.sweep import sweep
from hem_cli.synthetic import EXAMPLE_MOUNT as M
from hem_cli.synthetic.measured import true_params

p = true_params()
tau = np.asarray(p.chain.tau)
f = np.geomspace(1, 200, 200)
amps = [1e-3, 1e-4]
args = [a for a in sys.argv[1:] if not a.startswith("--")]
reps = int(args[0]) if args else 3
n_family = int(sys.argv[sys.argv.index("--family") + 1]) if "--family" in sys.argv else 0

sweep(p, [10.0], [1e-3])  # compiles the kernels if the cache is cold (timed separately below)
settle = 10 * 2 * M["Ii"] / M["Ri1"]
BASE = [(2.0, 1e-3), (20.0, 1e-4), (150.0, 1e-4)]


def baseline():
    """Seconds per point of solve_ivp Radau on the BASE points."""
    out = []
    for fb, X in BASE:
        w = 2 * np.pi * fb
        t0 = time.perf_counter()
        solve_ivp(lambda t, y: np.concatenate([rhs(p, t, y[:5], X, w), (X * np.sin(w * t) - y[5:]) / tau]),
                  (0, settle + 3 / fb), np.zeros(5 + tau.size), method="Radau", rtol=1e-8, atol=1e-14)
        out.append(time.perf_counter() - t0)
    return out


times, base, ratios = [], [], []
for _ in range(reps):
    t0 = time.perf_counter()
    r = sweep(p, f, amps)
    times.append(time.perf_counter() - t0)
    base.append(baseline())
    ratios.append(np.mean(base[-1]) * f.size * len(amps) / times[-1])
tracemalloc.start()
sweep(p, f[::10], amps)
peak = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()

base_pt = np.median(np.array(base), axis=0)
base_sweep = np.mean(base_pt) * f.size * len(amps)
med = float(np.median(times))
print(f"sweep 200 f x 2 amplitudes: median {med:.2f} s over {reps} runs ({np.round(times, 2)})")
print(f"converged {r.converged.sum()}/{r.converged.size}; centred unstable {r.centred_unstable.sum()}")
print(f"per-point solve_ivp Radau rtol 1e-8 (transient only): {np.round(base_pt, 2)} s per point, "
      f"scaled to the sweep {base_sweep:.0f} s")
print(f"speed ratio {np.median(ratios):.0f}x (median of the repeats' ratios; {np.round(ratios, -1)})")
print(f"tracemalloc peak (20 f x 2 amplitudes): {peak / 1e6:.1f} MB")

# one-time kernel compile on a cold cache: a fresh interpreter with an empty NUMBA_CACHE_DIR
with tempfile.TemporaryDirectory() as tmp:
    code = ("import time, resource; t = time.perf_counter(); from hem_cli.core.orbits import kernels; "
            "from hem_cli.core.sweep import sweep; from benchmarks_probe import p; sweep(p, [10.0], [1e-3]); "
            "print(time.perf_counter() - t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    probe = os.path.join(tmp, "benchmarks_probe.py")
    with open(probe, "w") as fh:
        fh.write("from hem_cli.core.lp_model import Decoupler, LPParams\n"
                 "from hem_cli.synthetic import EXAMPLE_MOUNT as M\n"
                 "d = Decoupler(M['Id'], M['Rd1'], M['Rd2'], M['Ad'], M['gap'], M['E'], M['gamma'], M['contact'])\n"
                 "p = LPParams(M['Kr'], 0.0, M['Ap'], M['C1'], M['C2'], M['Ii'], M['Ri1'], M['Ri2'], "
                 "loss_factor=M['loss_factor'], decoupler=d)\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "cache"), PYTHONPATH=tmp)
    for label in ("cold cache (compile)", "warm cache"):
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                             check=True).stdout.split()
        print(f"fresh process, one point, {label}: {float(out[0]):.2f} s, peak RSS {int(out[1]) / 1e3:.0f} MB")


def bench_family(n):
    from hem_cli.synthetic.family import family

    f1, f2 = np.geomspace(1, 50, 50), np.geomspace(20, 200, 50)
    for law in ("stop", "resistance", "spring"):
        times, answered, total, states = [], 0, 0, {}
        for q in family(n, law):
            t0 = time.perf_counter()
            rs = [sweep(q, f1, [1e-3]), sweep(q, f2, [1e-4])]
            times.append(time.perf_counter() - t0)
            for r in rs:
                answered += int(r.converged.sum())
                total += r.converged.size
                for st in r.state:
                    states[st] = states.get(st, 0) + 1
        med, worst = float(np.median(times)), float(np.max(times))
        print(f"family {law}: {n} mounts, median {med:.2f} s, worst {worst:.2f} s per mount "
              f"({worst / med:.1f}x the median; mount {int(np.argmax(times))}); answered {answered}/{total}; "
              f"states {dict(sorted(states.items()))}")


def bench_stepped(reps):
    from hem_cli.core.stepped import Protocol, stepped_sweep

    fs = np.geomspace(1, 200, 100)
    proto = Protocol(dwell=20, measure=5)
    times, ratios = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        r = stepped_sweep(p, fs, amps, proto)
        times.append(time.perf_counter() - t0)
        per = []
        for fb, X in BASE:
            w = 2 * np.pi * fb
            t0 = time.perf_counter()
            solve_ivp(lambda t, y: np.concatenate([rhs(p, t, y[:5], X, w), (X * np.sin(w * t) - y[5:]) / tau]),
                      (0, 20 / fb), np.zeros(5 + tau.size), method="Radau", rtol=1e-8,
                      atol=1e-14)
            per.append(time.perf_counter() - t0)
        ratios.append(np.mean(per) * fs.size * len(amps) / times[-1])
    print(f"stepped 100 f x 2 amplitudes, 20-cycle dwell: median {np.median(times):.2f} s over {reps} runs "
          f"({np.round(times, 2)}); target < 10 s; converged {r.converged.sum()}/{r.converged.size}; "
          f"steps/period {np.unique(r.steps)}; speed ratio to Radau on the same dwell {np.median(ratios):.0f}x")


if "--stepped" in sys.argv:
    bench_stepped(reps)
if n_family:
    bench_family(n_family)
