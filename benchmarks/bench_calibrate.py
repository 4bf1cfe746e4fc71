"""Benchmark: a four-parameter calibration (Ii, Ri1, Ri2, Ap, started 20 % off) of the nonlinear
example mount (decoupler with contact) on 2 x 50 measured points (1-50 Hz at 1 mm, 20-200 Hz at
0.1 mm; SYNTHETIC, 1 % noise), against one nonlinear sweep of those points as the baseline.

    python benchmarks/bench_calibrate.py [runs]

Prints the median of `runs` (default 3) calibrations, the median baseline sweep, their ratio
(about the number of model evaluations the fit needs) and the recovered parameters.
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


def measured():
    rng = np.random.default_rng(20068)
    f, a, K = [], [], []
    for lo, hi, amp in ((1.0, 50.0, 1e-3), (20.0, 200.0, 1e-4)):
        fr = np.geomspace(lo, hi, 50)
        r = sweep(true_params(), fr, [amp])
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


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
