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
N per contact law): per mount the pipeline's two sweeps (1-50 Hz at 1 mm and 20-200 Hz at 0.1 mm,
50 points each), in CPU seconds on one thread (the machine's load does not count), split into
the marched tests that answer points (`first_chunk`, `marched_test`, `polish`) and the search
(all the rest); prints per law the median and worst of each (worst over median), the marched
points and their cost each, and each mount's times; with --family-radau also, for the worst and
the median mount, the ratio of 100 per-point Radau runs of that mount (10 Hz, 1 mm, from rest for
10 track decay times + 3 cycles, as the baseline above) to its sweeps (Radau takes 35-70 s of CPU
a point on the stop law's family mounts).
Run: python benchmarks/bench_sweep.py [repeats] [--stepped] [--family N [--family-only] [--laws stop,spring]
     [--family-radau]]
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


def bench_main():
    """The sweep against per-point Radau, its memory, and the kernels' compile time (module docstring)."""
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


def bench_family(n, laws=("stop", "resistance", "spring"), radau_too=False):
    """The family rows (module docstring): per mount the CPU time of its two sweeps on one thread,
    split into the marched tests that answer points (first_chunk, marched_test, polish) and the
    search (everything else); a Radau point of the worst and of the median mount."""
    from hem_cli.core.orbits import solve as S
    from hem_cli.core.orbits.parallel import use_threads
    from hem_cli.synthetic.family import family

    marched = {"cpu": 0.0, "points": 0}

    def timed(fn):
        def run(*a, **k):
            t = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                marched["cpu"] += time.process_time() - t
        return run

    for name in ("first_chunk", "marched_test", "polish"):
        setattr(S, name, timed(getattr(S, name)))
    chunk = S.first_chunk

    def counted(mod, idx, *a, **k):
        marched["points"] += len(idx)
        return chunk(mod, idx, *a, **k)

    S.first_chunk = counted
    use_threads(1)  # one core: CPU time is the work, whatever else the machine runs
    f1, f2 = np.geomspace(1, 50, 50), np.geomspace(20, 200, 50)
    for law in laws:
        total, search, march, npts, radau, answered, states = [], [], [], [], [], 0, {}
        for q in family(n, law):
            marched["cpu"], marched["points"] = 0.0, 0
            t0 = time.process_time()
            rs = [sweep(q, f1, [1e-3]), sweep(q, f2, [1e-4])]
            total.append(time.process_time() - t0)
            march.append(marched["cpu"])
            search.append(total[-1] - march[-1])
            npts.append(marched["points"])
            for r in rs:
                answered += int(r.converged.sum())
                for st in r.state:
                    states[st] = states.get(st, 0) + 1
        total, search, march, npts = map(np.array, (total, search, march, npts))
        worst, middle = int(np.argmax(total)), int(np.argsort(total)[total.size // 2])
        for k in (worst, middle) if radau_too else ():  # Radau at 10 Hz, 1 mm: 10 track decay times + 3 cycles from rest
            q, w = family(n, law)[k], 2 * np.pi * 10.0
            t0 = time.process_time()
            solve_ivp(lambda t, y: rhs(q, t, y, 1e-3, w), (0, 20 * q.Ii / q.Ri1 + 0.3), np.zeros(5),
                      method="Radau", rtol=1e-8, atol=1e-14)
            radau.append(time.process_time() - t0)
        ratio = np.array(radau) * 100 / total[[worst, middle]] if radau_too else ()
        print(f"family {law}: {n} mounts, {answered}/{100 * n} points answered, states {dict(sorted(states.items()))}")
        print(f"  CPU s per mount (one thread): total median {np.median(total):.2f}, worst {total.max():.2f} "
              f"({total.max() / np.median(total):.1f}x; mount {int(np.argmax(total))}); search median "
              f"{np.median(search):.2f}, worst {search.max():.2f} ({search.max() / np.median(search):.1f}x; mount "
              f"{int(np.argmax(search))}); marched tests median {np.median(march):.2f}, worst {march.max():.2f} "
              f"(mount {int(np.argmax(march))}); {int(npts.sum())} marched points, "
              f"{1e3 * march.sum() / max(npts.sum(), 1):.0f} ms each")
        if radau_too:
            print(f"  100 per-point Radau runs of the mount over its sweeps: the worst mount {ratio[0]:.0f}x (Radau "
                  f"{radau[0]:.2f} s a point), the median mount {ratio[1]:.0f}x (mount {middle}; {radau[1]:.2f} s a point)")
        print("  mount: total / search / marched s (marched points): " + "; ".join(
            f"{k} {t:.2f}/{sr:.2f}/{m:.2f} ({c})" for k, (t, sr, m, c) in enumerate(zip(total, search, march, npts))))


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


if "--family-only" not in sys.argv:
    bench_main()
if "--stepped" in sys.argv:
    bench_stepped(reps)
if n_family:
    laws = sys.argv[sys.argv.index("--laws") + 1].split(",") if "--laws" in sys.argv else ("stop", "resistance", "spring")
    bench_family(n_family, laws, "--family-radau" in sys.argv)
