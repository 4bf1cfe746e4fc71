"""Benchmark: N = 3 Ogden fit to the three Treloar (1944) load cases jointly, relative weighting.

Times `fit_ogden` (multi-start variable projection + joint polish) against a plain baseline in the
same run: one `scipy.optimize.least_squares` on all six parameters from Ogden's 1972 constants,
finite-difference Jacobian. Prints medians of several runs, their ratio and the costs reached.

    python benchmarks/bench_ogden.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from hem_cli.core.ogden import LoadCase, fit_ogden, nominal_stress

DATA = Path(__file__).resolve().parents[1] / "data"
FILES = {"uniaxial": "treloar1944_uniaxial.csv", "biaxial": "treloar1944_equibiaxial.csv",
         "shear": "treloar1944_pureshear.csv"}


def load():
    cases = []
    for mode, name in FILES.items():
        d = np.genfromtxt(DATA / name, delimiter=",", names=True)
        cases.append(LoadCase(mode, d["stretch"], d["nominal_stress_MPa"] * 1e6, source=name))
    return cases


def baseline(cases):
    """Single local least-squares run from Ogden's 1972 constants (mu in MPa for scaling)."""
    used = [(c.mode, c.stretch[c.stress != 0], c.stress[c.stress != 0]) for c in cases]

    def res(theta):
        mu, alpha = theta[:3] * 1e6, theta[3:]
        return np.concatenate([nominal_stress(m, l, mu, alpha) / p - 1 for m, l, p in used])

    r = least_squares(res, [0.63, 0.0012, -0.01, 1.3, 5.0, -2.0])
    return r.cost


def timed(fn, repeats):
    out, times = None, []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    cases = load()
    fit_ogden(cases)  # warm-up (imports, caches)
    t_fit, fit = timed(lambda: fit_ogden(cases), args.repeats)
    t_base, base_cost = timed(lambda: baseline(cases), args.repeats)
    print(f"fit_ogden (N=3, {fit.n_starts} starts + polish): median {t_fit * 1e3:7.1f} ms, cost {fit.cost:.5f}")
    print(f"baseline (one least_squares from Ogden 1972):   median {t_base * 1e3:7.1f} ms, cost {base_cost:.5f}")
    print(f"ratio fit/baseline: {t_fit / t_base:.1f}   (repeats: {args.repeats})")


if __name__ == "__main__":
    main()
