"""Benchmark: a four-parameter calibration (Ii, Ri1, Ri2, Ap, started 20 % off) of the nonlinear
example mount (decoupler with contact) on 2 x 50 measured points (1-50 Hz at 1 mm, 20-200 Hz at
0.1 mm; SYNTHETIC, 1 % noise), against one nonlinear sweep of those points as the baseline.

    python benchmarks/bench_calibrate.py [runs] [--stepped]

Prints the median of `runs` (default 3) calibrations, the median baseline sweep, their ratio
(about the number of model evaluations the fit needs) and the recovered parameters.
With --stepped: the stepped-sine protocol (up, 20-cycle dwell, K* over the last 5) as both the
SYNTHETIC data's test and the model; Ii, Ri1, C1, Ap from 25 % and from 30 % off, against one
stepped test of the 2 x 50 points as the baseline (target: under 60 s).
"""

import statistics
import sys
import time

import numpy as np

from hem_cli.core.calibrate import calibrate, get_value, with_values
from hem_cli.core.compare import MeasuredSweep
from hem_cli.core.sweep import sweep
from hem_cli.synthetic.measured import true_params

FREE = ("Ii", "Ri1", "Ri2", "Ap")


def measured(protocol=None):
    from hem_cli.core.stepped import stepped_sweep

    rng = np.random.default_rng(20068)
    f, a, K = [], [], []
    for lo, hi, amp in ((1.0, 50.0, 1e-3), (20.0, 200.0, 1e-4)):
        fr = np.geomspace(lo, hi, 50)
        r = sweep(true_params(), fr, [amp]) if protocol is None else stepped_sweep(true_params(), fr, [amp], protocol)
        k = (r.K_storage + 1j * r.K_loss) * (1 + 0.01 * rng.standard_normal(50)) * np.exp(0.01j * rng.standard_normal(50))
        f.append(fr), a.append(np.full(50, amp)), K.append(k)
    return MeasuredSweep(np.concatenate(f), np.concatenate(a), np.concatenate(K), "synthetic")


def main(runs=3):
    truth = true_params()
    m = measured()
    start = with_values(truth, {n: 1.2 * get_value(truth, n) for n in FREE})
    base = []
    for _ in range(runs):
        t = time.perf_counter()
        for amp in (1e-3, 1e-4):
            sweep(start, m.frequency[m.amplitude == amp], [amp])
        base.append(time.perf_counter() - t)
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        result = calibrate(start, m, FREE)
        times.append(time.perf_counter() - t)
    tb, tc = statistics.median(base), statistics.median(times)
    print(f"one sweep of the 2 x 50 points (baseline): median {tb:.3f} s over {runs} runs")
    print(f"calibration of {', '.join(FREE)}:        median {tc:.3f} s over {runs} runs "
          f"({result.nfev} model evaluations, converged {result.converged})")
    print(f"ratio calibration / sweep: {tc / tb:.1f}   target: calibration < 30 s -> {'ok' if tc < 30 else 'MISSED'}")
    for e in result.estimates:
        print(f"  {e.name:4s} start {e.start:.5g}  calibrated {e.value:.5g} +- {e.stderr:.2g}  truth "
              f"{get_value(truth, e.name):.5g}  ({100 * (e.value / get_value(truth, e.name) - 1):+.2f} %)"
              + ("" if e.determined else f"  UNDETERMINED: {e.reason}"))
    print(f"  rms relative residual {100 * result.rms_rel_start:.3g} % -> {100 * result.rms_rel:.3g} %")


def main_stepped(runs=1):
    from hem_cli.core.calibrate import SteppedModel
    from hem_cli.core.stepped import stepped_sweep
    from hem_cli.synthetic.measured import stepped_protocol

    truth, proto = true_params(), stepped_protocol()
    m = measured(proto)
    names = ("Ii", "Ri1", "C1", "Ap")
    t = time.perf_counter()
    for amp in (1e-3, 1e-4):
        stepped_sweep(truth, m.frequency[m.amplitude == amp], [amp], proto)
    tb = time.perf_counter() - t
    print(f"one stepped test of the 2 x 50 points (baseline): {tb:.2f} s")
    for label, factors in (("25 % off", (1.25, 0.75, 1.3, 0.9)), ("30 % off", (1.3, 0.7, 1.3, 0.7))):
        start = with_values(truth, {n: f * get_value(truth, n) for n, f in zip(names, factors)})
        times = []
        for _ in range(runs):
            t = time.perf_counter()
            r = calibrate(start, m, names, model=SteppedModel(m, proto))
            times.append(time.perf_counter() - t)
        tc = statistics.median(times)
        z = [(e.value - get_value(truth, e.name)) / e.stderr for e in r.estimates]
        print(f"stepped calibration from {label}: median {tc:.1f} s over {runs} runs ({tc / tb:.0f}x the baseline, "
              f"{r.nfev} evaluations; target < 60 s -> {'ok' if tc < 60 else 'MISSED'}); rms "
              f"{100 * r.rms_rel:.3g} % = {r.rms_rel / r.noise_floor:.2f}x the noise floor; "
              f"(value - truth) / stderr: " + ", ".join(f"{e.name} {v:+.2f}" for e, v in zip(r.estimates, z)))


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    runs = int(args[0]) if args else None
    if "--stepped" in sys.argv:
        main_stepped(runs or 1)
    else:
        main(runs or 3)
