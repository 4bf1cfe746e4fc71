"""One variant of a study: its parameter set, its sweeps (the same `hem_cli.core.sweep.sweep` that
`hem sweep` runs, with no second model), and its row of results; a batch of variants with their
sweeps solved as one (`run_batch`: `core.sweep.sweep_stacked`, the same numbers).

A row (a plain dict, JSON-ready) holds: variant (its index), key (a digest of its input values),
the inputs (variable name -> SI value), the parameter keys a design quantity set (`set:KEY`),
the responses (hem_cli.study.responses), status ("ok"; "not-converged" when a sweep point did
not converge: the responses that read it are nan; "failed" with `error`), the count of sweep
points in each state (`n_centred`, `n_off-centre`, ...; `n_not_converged`), of those where the
upper chamber cavitates (`n_cavitating`: its absolute pressure below the fluid's vapour pressure,
core.cavitation with the set's preload and vapour pressure, as `hem sweep`'s cavitation column), the seconds the
variant took (`time`), and its curves (Kd [N/mm] and loss angle [deg] per sweep point, for the
band plots; the study writes them to curves.parquet, not to the results table).
"""

from __future__ import annotations

import hashlib
import time

import numpy as np


def count_names() -> tuple[str, ...]:
    """The point counts of a row: one per state (core.sweep.STATES), not converged, cavitating."""
    from hem_cli.core.sweep import STATES

    return tuple(f"n_{s}" for s in STATES) + ("n_not_converged", "n_cavitating")


def variant_key(values) -> str:
    """A digest of a variant's input values (SI floats, exactly): how a re-run knows it is done."""
    return hashlib.sha1(np.asarray(values, dtype="<f8").tobytes()).hexdigest()[:16]


def parameter_values(study, values) -> dict[str, float]:
    """Parameter key -> SI value that a variant sets: its parameter variables, and the keys its
    spring entries (study.spring, an FE run) and its drawing entries map to (study.geometry, the
    section solves; the track's turbulence check reads the variant's chamber.C1, C2 and Ap, so
    it comes last)."""
    out, geometry, spring = {}, {}, {}
    for v, x in zip(study.variables, values):
        {"geometry": geometry, "spring": spring}.get(v.kind, out)[v.name] = float(x)
    if spring:
        out.update(study.spring.parameters(spring))
    if geometry:
        chambers = {k: out.get(f"chamber.{k}") for k in ("C1", "C2", "Ap")}
        out.update(study.geometry.parameters(geometry, chambers))
    return out


def variant_set(study, values, record=None):
    """The base ParameterSet with a variant's values merged in (hem_cli.params.merge; `record`
    a provenance record for them)."""
    from hem_cli.params import entry, merge

    updates = {k: entry(v, k) for k, v in parameter_values(study, values).items()}
    return merge(study.base, updates, record=record, record_prefix="study")


def _threads(single: bool):
    """A worker runs one variant at a time on one core (`orbits.parallel.single_thread`, undone
    when the call returns); single=False leaves the caller's threads as they are."""
    from contextlib import nullcontext

    from hem_cli.core.orbits.parallel import single_thread

    return single_thread() if single else nullcontext()


def run_variant(study, index: int, values, *, single_thread: bool = True) -> dict:
    """The row of one variant (module docstring); a failure is a row with its error, not a raise."""
    with _threads(single_thread):
        start = time.perf_counter()
        v = _Prepared(study, index, values)
        if v.model is not None:
            try:
                v.results = [_sweep(v.model, s) for s in study.sweeps]
            except Exception as exc:
                v.error = exc
        return v.row(time.perf_counter() - start)


STACK_POINTS = 500  # the most sweep points of a batch's variants solved as one (memory: the grids)


def run_batch(study, batch, *, single_thread: bool = True) -> list[dict]:
    """The rows of a batch of (index, values) variants, in order (one task of an executor); the
    same rows as `run_variant` one by one (the same numbers: every decision of the solver is a
    point's or its sweep line's), but the nonlinear sweeps of up to STACK_POINTS points of the
    variants solved as one (`core.sweep.sweep_stacked`: one call of the kernels for the points
    of all, so the solver's per-call work is shared). Each row's time is its share of its
    stack's (the stack's seconds over its variants)."""
    with _threads(single_thread):
        return _rows_of_batch(study, batch)


def _rows_of_batch(study, batch) -> list[dict]:
    ready = [_Prepared(study, i, v) for i, v in batch]
    spent = [v.prepared for v in ready]
    stacks, current, size = [], [], 0
    points = sum(s.frequencies.size * s.amplitudes.size for s in study.sweeps if not s.linear)
    for k, v in enumerate(ready):
        if v.model is None:
            continue
        if current and (size + points > STACK_POINTS or not _same_structure(ready[current[0]].model, v.model)):
            stacks.append(current)
            current, size = [], 0
        current.append(k)
        size += points
    if current:
        stacks.append(current)
    for stack in stacks:
        t = time.perf_counter()
        _sweep_stack(study, [ready[k] for k in stack])
        share = (time.perf_counter() - t) / len(stack)
        for k in stack:
            spent[k] += share
    return [v.row(spent[k]) for k, v in enumerate(ready)]


def _same_structure(a, b) -> bool:
    """Two variants' models can be solved as one (`OrbitModel.stack`): a decoupler in both or in
    neither, with the same contact law; as many wall branches (none without a chain); no
    cavitation model."""
    da, db = a.decoupler, b.decoupler
    return ((da is None) == (db is None) and (da is None or da.contact == db.contact)
            and a.cavitation is None and b.cavitation is None and _branches(a) == _branches(b))


def _branches(p) -> int:
    return 0 if p.wall is None else len(p.wall.k)


def _sweep(model, s):
    from hem_cli.core.sweep import sweep

    return sweep(model, s.frequencies, s.amplitudes, linear=s.linear)


def _sweep_stack(study, variants) -> None:
    """The sweeps of `variants` (each `_Prepared`, with a model): the nonlinear ones of all
    solved as one where they can be, the linear ones (closed form) one by one; a stack that
    fails is run again variant by variant, so that only a failing variant's row has its error."""
    from hem_cli.core.sweep import sweep_stacked

    nonlinear = [j for j, s in enumerate(study.sweeps) if not s.linear]
    if len(variants) > 1 and nonlinear:
        try:
            got = sweep_stacked([(v.model, study.sweeps[j].frequencies, study.sweeps[j].amplitudes)
                                 for v in variants for j in nonlinear])
        except Exception:
            got = None
        if got is not None:
            for q, v in enumerate(variants):
                mine = dict(zip(nonlinear, got[q * len(nonlinear):(q + 1) * len(nonlinear)]))
                try:
                    v.results = [mine[j] if j in mine else _sweep(v.model, s) for j, s in enumerate(study.sweeps)]
                except Exception as exc:
                    v.error = exc
            return
    for v in variants:
        try:
            v.results = [_sweep(v.model, s) for s in study.sweeps]
        except Exception as exc:
            v.error = exc


class _Prepared:
    """A variant on its way to its row: its parameter set and model (model None where they
    failed: error holds why), its sweeps' results once solved (`results`), the seconds taken
    so far (`prepared`)."""

    def __init__(self, study, index, values):
        from hem_cli.core.lp_model import validate_params
        from hem_cli.params import lp_params

        t = time.perf_counter()
        self.study, self.index, self.values = study, int(index), values
        self.model = self.pset = self.results = self.error = None
        self.derived = {}
        try:
            self.derived = parameter_values(study, values)
            self.pset = variant_set(study, values)
            model = lp_params(self.pset)
            validate_params(model, source=f"variant {index}")
            self.model = model
        except Exception as exc:
            self.error = exc
        self.prepared = time.perf_counter() - t

    def row(self, seconds: float) -> dict:
        """The variant's row (module docstring), `seconds` its time."""
        from hem_cli.core.cavitation import cavitates
        from hem_cli.core.sweep import STATES
        from hem_cli.params import cavitation_conditions
        from hem_cli.study.responses import response_names, responses

        study = self.study
        t = time.perf_counter()
        row: dict = {"variant": self.index, "key": variant_key(self.values)}
        row.update({v.name: float(x) for v, x in zip(study.variables, self.values)})
        row.update({f"set:{k}": v for k, v in self.derived.items() if k not in study.names})
        counts = dict.fromkeys(count_names(), 0)
        try:
            if self.error is not None:
                raise self.error
            results, model, pset = self.results, self.model, self.pset
            row.update(responses(study, results, pset.value("rubber.Ks")))
            p_static, vapour = cavitation_conditions(pset)
            for r in results:
                for s in STATES:
                    counts[f"n_{s}"] += int(np.sum(r.state == s))
                counts["n_not_converged"] += int(np.sum(~np.asarray(r.converged, bool)))
                counts["n_cavitating"] += int(np.sum(cavitates(r.P1_min, p_static, vapour, model.cavitation is not None)))
            row["status"] = "ok" if counts["n_not_converged"] == 0 else "not-converged"
            row["error"] = ""
            row["curves"] = [{"K_dyn": (r.K_dyn * 1e-3).tolist(), "loss_angle": r.loss_angle.tolist(),
                              "converged": np.asarray(r.converged, bool).tolist()} for r in results]
        except Exception as exc:  # a failed variant is a row with its error; the study goes on
            counts = dict.fromkeys(count_names(), 0)
            row.update(dict.fromkeys(response_names(study), float("nan")))
            row["status"] = "failed"
            row["error"] = f"{type(exc).__name__}: {exc}"[:500]
            row["curves"] = None
        row.update(counts)
        row["time"] = seconds + time.perf_counter() - t
        return row
