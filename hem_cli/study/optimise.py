"""Optimisation of a design to targets, over the variables' ranges (searched in the unit cube).

- One objective (the study's one objective, or by default the spec's worst relative margin,
  min_margin, maximised): scipy.optimize.differential_evolution, seeded, its first population the
  n points of a Latin hypercube, `generations` iterations, each population evaluated at once
  (`vectorized`: one batch of variants through the executor), no local polish (it would run
  variants one at a time). Constraints (responses that must be >= 0) are penalties: a variant
  that violates any scores 1e6 + the sum of its violations.
- Several objectives: pymoo's NSGA-II (population n, `generations` generations, seed),
  constraints as pymoo's inequality constraints (-response <= 0).
A variant that failed, or whose objective is nan (undecided), scores 1e9: never chosen.
Every evaluation is a row of the study (its journal), so an interrupted optimisation re-run asks
the same seeded questions and finds the answers already there.
"""

from __future__ import annotations

import numpy as np

FAILED = 1e9
PENALTY = 1e6


def _objectives(study) -> tuple[tuple[str, str], ...]:
    return study.design.objectives or (("min_margin", "max"),)


def _scores(study, rows) -> tuple[np.ndarray, np.ndarray]:
    """(F to minimise, n x objectives; G <= 0 feasible, n x constraints) of rows."""
    objectives = _objectives(study)
    F = np.array([[(-1.0 if sense == "max" else 1.0) * r.get(name, np.nan) for name, sense in objectives]
                  for r in rows], float).reshape(len(rows), len(objectives))
    G = np.array([[-r.get(name, np.nan) for name in study.design.constraints] for r in rows],
                 float).reshape(len(rows), len(study.design.constraints))
    bad = np.array([r["status"] == "failed" for r in rows]) | np.isnan(F).any(axis=1) | np.isnan(G).any(axis=1)
    F[bad] = FAILED
    G[np.isnan(G)] = FAILED
    return F, G


def optimise(study, evaluate):
    """Run the optimisation; (rows of every evaluation in order, best variant numbers, Pareto
    variant numbers). evaluate : runner.Evaluator (list of (index, values) -> rows)."""
    rows: list[dict] = []
    variables = study.variables
    d = study.design

    def run(U):
        values = np.column_stack([v.from_unit(U[:, j]) for j, v in enumerate(variables)])
        batch = [(len(rows) + k, x) for k, x in enumerate(values)]
        got = evaluate(batch)
        rows.extend(got)
        return got

    objectives = _objectives(study)
    evaluate.total = d.n * (d.generations + 1)
    if len(objectives) == 1:
        from scipy.optimize import differential_evolution
        from scipy.stats import qmc

        def cost(X):  # X: (d, S), the whole population
            F, G = _scores(study, run(np.clip(X.T, 0.0, 1.0)))
            violation = np.clip(G, 0.0, None).sum(axis=1)
            return np.where(violation > 0, PENALTY + violation, F[:, 0])

        init = qmc.LatinHypercube(d=len(variables), seed=d.seed).random(max(d.n, 5))
        differential_evolution(cost, [(0.0, 1.0)] * len(variables), init=init, maxiter=d.generations, seed=d.seed,
                               polish=False, vectorized=True, updating="deferred", tol=0.0)
        F, G = _scores(study, rows)
        feasible = (G <= 0).all(axis=1) & (F[:, 0] < FAILED)
        order = sorted(np.flatnonzero(feasible), key=lambda k: (F[k, 0], k))
        return rows, [rows[k]["variant"] for k in order[:3]], []

    from hem_cli.study import require

    require("pymoo", "a multi-objective optimisation (NSGA-II)")
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    class Mount(Problem):
        def __init__(self):
            super().__init__(n_var=len(variables), n_obj=len(objectives), n_ieq_constr=len(d.constraints),
                             xl=0.0, xu=1.0)

        def _evaluate(self, X, out, *args, **kwargs):
            F, G = _scores(study, run(np.asarray(X, float)))
            out["F"] = F
            if d.constraints:
                out["G"] = G

    minimize(Mount(), NSGA2(pop_size=d.n), ("n_gen", d.generations), seed=d.seed, verbose=False)
    pareto = pareto_set(study, rows)
    return rows, pareto[:3], pareto


def pareto_set(study, rows) -> list[int]:
    """Variant numbers of the feasible rows that no other feasible row dominates (first
    occurrence of repeated points), sorted by the first objective."""
    F, G = _scores(study, rows)
    ok = np.flatnonzero((G <= 0).all(axis=1) & (F < FAILED).all(axis=1))
    keys = set()
    front = []
    for i in ok:
        dominated = any((F[j] <= F[i]).all() and (F[j] < F[i]).any() for j in ok)
        if not dominated and rows[i]["key"] not in keys:
            keys.add(rows[i]["key"])
            front.append(i)
    front.sort(key=lambda i: (F[i, 0], i))
    return [rows[i]["variant"] for i in front]
