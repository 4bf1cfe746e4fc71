"""Running a study: its variants through an executor, every finished row written down at once.

The journal (DIR/journal.jsonl) is the study's memory: a header line naming the study (a digest
of its file, its base set and its spec), then one JSON line per finished variant, appended and
synced to disk as each batch comes back. A re-run reads it and skips every variant whose key (a
digest of its input values) is there, so a study killed at any moment loses only the batches in
flight, and a finished study re-run does nothing but write its outputs again. The outputs
(results.parquet and .csv, curves.parquet, plots, report.md) are made from the journal at the
end (`hem_cli.study.outputs`), sorted by variant: the same whichever executor ran them.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

from hem_cli.errors import InputError

JOURNAL = "journal.jsonl"
JOURNAL_SCHEMA = "hem.study-journal/1"


class Journal:
    """The finished rows of a study in `folder` (module docstring); `rows` maps key -> row."""

    def __init__(self, folder: str | Path, study):
        self.path = Path(folder) / JOURNAL
        self.rows: dict[str, dict] = {}
        header = {"journal": JOURNAL_SCHEMA, "study": study.fingerprint, "variables": list(study.names)}
        if self.path.exists():
            self._read(header)
        else:
            from hem_cli.params import write_atomic

            self.path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(self.path, json.dumps(header) + "\n")  # a kill leaves no half header

    def _read(self, header: dict) -> None:
        with open(self.path, encoding="utf-8") as fh:
            lines = fh.read().split("\n")
        try:
            first = json.loads(lines[0])
        except (json.JSONDecodeError, IndexError):
            first = None
        if not isinstance(first, dict) or first.get("journal") != JOURNAL_SCHEMA:
            raise InputError(f"{self.path} is not a study journal", where="--out",
                             hint="give an empty or new folder")
        if first.get("study") != header["study"]:
            raise InputError(f"{self.path.parent} holds the results of another study (another base, "
                             "variables, design, sweeps or targets)",
                             where="--out", hint="give another --out, or remove the folder to start again")
        # every line but the last ends with a newline; a last one that does not was cut by a kill
        for i, line in enumerate(lines[1:-1], start=2):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                raise InputError(f"line {i} is not JSON", where=str(self.path),
                                 hint="the journal was edited; remove the folder to start again") from None
            self.rows[row["key"]] = row
        if len(lines) > 1 and lines[-1]:  # cut it off before appending
            with open(self.path, "w", encoding="utf-8") as fh:
                fh.write("\n".join(lines[:-1]) + "\n")

    def write(self, rows: list[dict]) -> None:
        """Append finished rows and sync them to disk."""
        text = "".join(json.dumps(r) + "\n" for r in rows)
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        for r in rows:
            self.rows[r["key"]] = r


def batch_size(study, todo: int, workers: int) -> int:
    """Variants per task: the study's `dask.batch`, else about four tasks per worker (up to 32
    variants each), so that dispatch costs a few ms per batch, not per variant, and the last
    tasks still spread over the workers."""
    if study.batch:
        return study.batch
    return max(1, min(32, math.ceil(todo / (4 * max(1, workers)))))


@dataclass
class Evaluator:
    """Runs variants of `study` on `executor`, skipping those in `journal`; `progress(done,
    total)` after each batch; counts what it ran and what it found done."""

    study: object
    journal: Journal
    executor: object
    progress: object = None
    ran: int = 0
    reused: int = 0
    total: int = 0
    done: int = 0

    def __call__(self, variants: list[tuple[int, object]]) -> list[dict]:
        """The rows of (index, values) variants, in their order."""
        from hem_cli.study.variant import variant_key

        keys = [variant_key(v) for _, v in variants]
        todo, seen = [], set()
        for (i, v), k in zip(variants, keys):
            if k not in self.journal.rows and k not in seen:
                todo.append((i, v))
                seen.add(k)
        self.reused += len(variants) - len(todo)
        self.done += len(variants) - len(todo)
        self.total = max(self.total, self.done + len(todo))
        if self.progress:
            self.progress(self.done, self.total)
        if todo:
            size = batch_size(self.study, len(todo), self.executor.workers)
            batches = [todo[j:j + size] for j in range(0, len(todo), size)]
            for rows in self.executor.run(self.study, batches):
                self.journal.write(rows)
                self.ran += len(rows)
                self.done += len(rows)
                if self.progress:
                    self.progress(self.done, self.total)
        out = []
        for (i, _), k in zip(variants, keys):
            row = dict(self.journal.rows[k])
            row["variant"] = int(i)
            out.append(row)
        return out


@dataclass(frozen=True)
class StudyResult:
    """What a study found. rows : one dict per variant (variant order; curves included);
    sample : designs.Sample (None for an optimisation); indices : designs.analyse's;
    best : variant numbers of the best designs (by min_margin, or the optimum and the Pareto
    set); pareto : the Pareto set's variant numbers (multi-objective); ran / reused : variants
    run now / found in the journal; elapsed [s]; executor : its name; workers : how many;
    base : the row of the base design (`base_values`; variant -1, not among rows)."""

    study: object
    rows: list
    sample: object
    indices: dict
    best: tuple
    pareto: tuple
    ran: int
    reused: int
    elapsed: float
    executor: str
    workers: int
    base: dict | None = None


def run_study(study, folder, executor, progress=None) -> StudyResult:
    """Run (or resume) `study` with its journal in `folder`; the rows of every variant."""
    from hem_cli.study.designs import analyse, sample

    start = time.perf_counter()
    journal = Journal(folder, study)
    ev = Evaluator(study, journal, executor, progress)
    if study.design.method == "optimise":
        from hem_cli.study.optimise import optimise

        rows, best, pareto = optimise(study, ev)
        drawn = None
    else:
        drawn = sample(study)
        ev.total = len(drawn.values)
        rows = ev(list(enumerate(drawn.values)))
        best, pareto = best_by_margin(study, rows), ()
    base = ev([(-1, base_values(study))])[0]
    indices = {}
    if drawn is not None and study.design.method in ("saltelli", "morris"):
        from hem_cli.study.responses import response_names

        import numpy as np

        outputs = {name: np.array([r[name] for r in rows], float) for name in response_names(study)}
        indices = analyse(study, drawn, outputs)
    return StudyResult(study, rows, drawn, indices, tuple(best), tuple(pareto), ev.ran, ev.reused,
                       time.perf_counter() - start, executor.name, executor.workers, base)


def base_values(study) -> list[float]:
    """The variables' values of the base design: a parameter's value in the base set, a design
    quantity's in the geometry: block (a spring entry's in its file); else the middle of its range (the mean of its distribution)."""
    out = []
    for v in study.variables:
        if v.kind == "geometry":
            out.append(float(study.geometry.base[v.name]))
        elif v.kind == "spring":
            out.append(float(study.spring.base[v.name]))
        elif study.base.has(v.name):
            out.append(float(study.base.value(v.name)))
        else:
            out.append(float(v.from_unit(0.5)))
    return out


def best_by_margin(study, rows, count: int = 3) -> list[int]:
    """The `count` variants with the largest min_margin (those with every target decided)."""
    if not study.spec:
        return []
    good = [r for r in rows if r["status"] != "failed" and r.get("min_margin") == r.get("min_margin")]
    good.sort(key=lambda r: (-r["min_margin"], r["variant"]))
    return [r["variant"] for r in good[:count]]
