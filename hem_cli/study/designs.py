"""The variants of a sampled design, and the sensitivity analyses of Morris and Sobol' designs.

Every design but the uncertainty one samples the unit cube [0, 1]^d, one axis per variable, and
maps it onto each variable by its inverse CDF (`Variable.from_unit`): a range uniformly (or
log-uniformly), a distribution by its quantiles. Seeded, so the same study gives the same
variants:
- factorial: every combination of `levels` points per variable (a variable's own `levels`
  first), including the ends of its range;
- lhs: scipy.stats.qmc.LatinHypercube (n points, one per stratum of every axis);
- sobol: scipy.stats.qmc.Sobol, scrambled (n a power of 2);
- morris: SALib's Morris trajectories (n trajectories of d + 1 points on a `levels` grid);
- saltelli: SALib's Saltelli/Sobol' sample for first and total indices (N (d + 2) points);
- uncertainty: n draws of a multivariate normal: the variables' means and standard deviations,
  correlated as the set's provenance records them (`correlations`), by numpy's default_rng(seed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError


@dataclass(frozen=True)
class Sample:
    """values : (n, d) variable values [SI]; unit : the unit-cube points they come from (None
    for an uncertainty design)."""

    values: np.ndarray
    unit: np.ndarray | None


def problem(study) -> dict:
    """SALib's problem dict over the unit cube (the variables' own scales are applied after)."""
    return {"num_vars": len(study.variables), "names": list(study.names), "bounds": [[0.0, 1.0]] * len(study.variables)}


def sample(study) -> Sample:
    """The variants of a sampled design (module docstring); not for method optimise."""
    from scipy.stats import qmc

    d = study.design
    dim = len(study.variables)
    if d.method == "factorial":
        axes = [np.linspace(0.0, 1.0, v.levels or d.levels) for v in study.variables]
        count = int(np.prod([a.size for a in axes]))
        if count > 10**6:
            raise InputError(f"the full factorial has {count:,} variants; at most 1,000,000", where="design.levels")
        u = np.array(np.meshgrid(*axes, indexing="ij")).reshape(dim, -1).T
    elif d.method == "lhs":
        u = qmc.LatinHypercube(d=dim, seed=d.seed).random(d.n)
    elif d.method == "sobol":
        u = qmc.Sobol(d=dim, scramble=True, seed=d.seed).random_base2(int(np.log2(d.n)))
    elif d.method == "morris":
        from hem_cli.study import require

        morris = require("SALib.sample.morris", "design morris")
        u = morris.sample(problem(study), d.n, num_levels=d.levels, seed=d.seed)
    elif d.method == "saltelli":
        from hem_cli.study import require

        sobol = require("SALib.sample.sobol", "design saltelli")
        u = sobol.sample(problem(study), d.n, calc_second_order=False, seed=d.seed)
    elif d.method == "uncertainty":
        return Sample(_draws(study), None)
    else:
        raise ValueError(f"not a sampled design: {d.method}")
    values = np.column_stack([v.from_unit(u[:, j]) for j, v in enumerate(study.variables)])
    return Sample(values, u)


def correlations(study) -> np.ndarray:
    """The correlation matrix of the study's variables: for two parameter keys whose values one
    provenance record estimated together, the correlation it stores (`quality.correlation` of
    `hem identify`: over its `estimates`; `{names, matrix}` of `hem calibrate`); else 0."""
    names = list(study.names)
    R = np.eye(len(names))
    base = study.base
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            if i >= j:
                continue
            ea, eb = base.entries.get(a), base.entries.get(b)
            if ea is None or eb is None or ea.provenance is None or ea.provenance != eb.provenance:
                continue
            r = _stored_correlation(base.provenance.get(ea.provenance, {}), a, b)
            if r is not None:
                R[i, j] = R[j, i] = r
    return R


def _stored_correlation(record, a: str, b: str) -> float | None:
    quality = record.get("quality") or {}
    corr = quality.get("correlation")
    if isinstance(corr, dict):
        labels, matrix = list(corr.get("names") or []), corr.get("matrix")
    else:
        labels, matrix = list((quality.get("estimates") or {}).keys()), corr
    if not labels or matrix is None:
        return None

    def index(key):
        for k, label in enumerate(labels):
            if label == key or label == key.rsplit(".", 1)[-1]:
                return k
        return None

    i, j = index(a), index(b)
    if i is None or j is None:
        return None
    value = matrix[i][j]
    return None if value is None or not np.isfinite(value) else float(value)


def _draws(study) -> np.ndarray:
    d = study.design
    for v in study.variables:
        if v.distribution not in ("normal",):
            raise InputError(f"variables.{v.name}: an uncertainty design draws normals (stderr, or distribution: "
                             "normal)", where=study.source)
    mean = np.array([v.mean for v in study.variables])
    sd = np.array([v.sd for v in study.variables])
    R = correlations(study)
    w, V = np.linalg.eigh(R)  # a stored matrix rounded to a few digits may be a hair indefinite
    L = V * np.sqrt(np.clip(w, 0.0, None))
    z = np.random.default_rng(d.seed).standard_normal((d.n, mean.size))
    return mean + (z @ L.T) * sd


def analyse(study, sample_: Sample, outputs: dict[str, np.ndarray]) -> dict[str, dict]:
    """Sensitivity indices of each response for a Morris or Saltelli design (others: {}).

    Both samples come in blocks: a Morris trajectory (d + 1 variants), a Saltelli base point with
    its d + 2 cross combinations. A variant without a value (failed, or a response that reads a
    point not converged) takes its whole block out of that response's analysis; `dropped` says
    how many blocks went. saltelli -> {response: {"S1", "S1_conf", "ST", "ST_conf"}} (arrays over
    the variables); morris -> {response: {"mu_star", "mu_star_conf", "sigma"}}; conf: the 95 %
    bootstrap half-widths SALib gives. A response that does not vary, or that too few blocks
    have, is {"skipped": why}."""
    d = study.design
    if d.method not in ("saltelli", "morris"):
        return {}
    dim = len(study.variables)
    size = dim + (2 if d.method == "saltelli" else 1)
    out = {}
    for name, y in outputs.items():
        y = np.asarray(y, float)
        complete = np.isfinite(y.reshape(-1, size)).all(axis=1)
        keep = np.repeat(complete, size)
        if complete.sum() < max(2, complete.size // 2):
            out[name] = {"skipped": f"{int((~np.isfinite(y)).sum())} variants without a value"}
            continue
        y = y[keep]
        if np.ptp(y) == 0:
            out[name] = {"skipped": "the same value in every variant"}
            continue
        if d.method == "saltelli":
            from SALib.analyze import sobol

            r = sobol.analyze(problem(study), y, calc_second_order=False, seed=d.seed)
            out[name] = {k: np.asarray(r[k], float) for k in ("S1", "S1_conf", "ST", "ST_conf")}
        else:
            from SALib.analyze import morris

            r = morris.analyze(problem(study), sample_.unit[keep], y, num_levels=d.levels, seed=d.seed)
            out[name] = {k: np.asarray(r[k], float) for k in ("mu_star", "mu_star_conf", "sigma")}
        out[name]["dropped"] = int((~complete).sum())
    return out
