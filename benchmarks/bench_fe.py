"""Benchmark of the FE spring estimates (Ks, C1, Ap) on the example spring, default mesh.

Prints medians of several runs of `fe_spring` (all three tests) and the ratio against one linear
solve of the same model's tangent matrix (assembly + sparse solve) timed in the same run; then a
mesh study (coarse/medium/fine) with the Richardson-extrapolated values and error estimates.
Run: python benchmarks/bench_fe.py [--runs N] [--no-study]
"""

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from hem_cli.fe.convergence import fe_convergence, fe_spring
from hem_cli.fe.geometry import load_geometry
from hem_cli.fe.model import SpringModel

MU, ALPHA = (6.3e5, 1.2e3, -1.0e4), (1.3, 5.0, -2.0)  # Ogden (1972), DESIGN convention


def linear_solve(model) -> None:
    from scipy.sparse.linalg import spsolve

    K = model.solid.assemble.matrix().tocsr()
    r = np.ones(K.shape[0])
    d = model.dof1
    spsolve(K[d][:, d].tocsc(), r[d])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--no-study", action="store_true")
    args = ap.parse_args()
    geom = load_geometry(Path(__file__).resolve().parents[1] / "configs" / "example-spring.yaml")
    t_fe, t_lin = [], []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        est = fe_spring(geom, MU, ALPHA, mesh="medium")
        t_fe.append(time.perf_counter() - t0)
        model = SpringModel(geom, MU, ALPHA, "medium", 2e9, needs_cavity=True, order=2)
        t0 = time.perf_counter()
        linear_solve(model)
        t_lin.append(time.perf_counter() - t0)
    m_fe, m_lin = statistics.median(t_fe), statistics.median(t_lin)
    info = est.stiffness.mesh
    print(f"mesh medium: {info.elements} cells, {info.nodes} nodes, h = {info.element_size * 1e3:.3g} mm, {info.element}")
    print(f"Ks = {est.Ks / 1e3:.2f} N/mm, C1 = {est.C1:.4g} m^5/N, Ap = {est.Ap:.5g} m^2, Ap(F/p) = {est.Ap_force:.5g} m^2")
    its = est.stiffness.convergence.iterations + est.pv.convergence.iterations
    print(f"Newton iterations {sum(its)} over {len(its)} steps, cut-backs "
          f"{est.stiffness.convergence.cutbacks + est.pv.convergence.cutbacks}")
    print(f"fe_spring (Ks, C1, Ap) median {m_fe:.2f} s over {args.runs} runs; one linear solve {m_lin * 1e3:.1f} ms; "
          f"ratio {m_fe / m_lin:.0f}")
    if args.no_study:
        return
    t0 = time.perf_counter()
    study = fe_convergence(geom, MU, ALPHA, levels=(0, 1, 2))
    print(f"mesh study (coarse, medium, fine) in {time.perf_counter() - t0:.1f} s:")
    for name, unit, scale in (("Ks", "N/mm", 1e-3), ("C1", "m^5/N", 1.0), ("Ap", "m^2", 1.0)):
        ex = getattr(study, name)
        vals = ", ".join(f"{v * scale:.5g}" for v in ex.values)
        errs = ", ".join(f"{100 * e:.2f}%" for e in ex.errors)
        print(f"  {name}: {vals} -> {ex.value * scale:.5g} {unit} (order {ex.order:.2f}); errors {errs}")
    for w in study.warnings:
        print("  warning:", w)


if __name__ == "__main__":
    main()
