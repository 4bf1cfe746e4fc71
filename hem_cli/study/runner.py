"""Running a study: its variants through an executor, every finished row written down at once.

The journal (DIR/journal.jsonl) is the study's memory: a header line naming the study (a digest
of its file, its base set and its spec), then one JSON line per finished variant, appended and
synced to disk as each batch comes back. A re-run reads it and skips every variant whose key (a
digest of its input values) is there, so a study killed at any moment loses only the batches in
flight, and a finished study re-run does nothing but write its outputs again. The outputs
(results.parquet and .csv, curves.parquet, plots, report.md) are made from the journal at the
end (`hem_cli.study.outputs`), sorted by variant: the same whichever executor ran them.

A row is trusted only as hem wrote it: it carries `digest`, a SHA-256 of the study's fingerprint
and of its own content, and its key must be the digest of its own input values. A row that is not
UTF-8 JSON, lacks a field, or fails either check (edited by hand, damaged, or another study's) is
dropped from the journal and its variant runs again, with a warning that counts them; a second row
of a key already read is dropped too. The digest guards against edits and damage, not against a
forger (anyone can compute a SHA-256).

One run at a time: a run holds an exclusive lock on DIR/.hem-study.lock (fcntl.flock) from start to
end, and a second run into the same folder is refused. The OS drops the lock with the process, so
a killed run leaves no stale lock.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from hem_cli.errors import InputError

JOURNAL = "journal.jsonl"
JOURNAL_SCHEMA = "hem.study-journal/1"
LOCK = ".hem-study.lock"
_HELD: dict[str, int] = {}  # real path of a folder -> how deep this process holds its lock


@contextlib.contextmanager
def folder_lock(folder: str | Path):
    """Hold `folder` for one study run (module docstring); reentrant within this process (the CLI
    holds it over the whole command, `run_study` again inside). A folder another process holds is
    refused (InputError, exit 3). Creates the folder."""
    import fcntl

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    real = os.path.realpath(folder)
    if real in _HELD:
        _HELD[real] += 1
        try:
            yield
        finally:
            _HELD[real] -= 1
        return
    try:
        fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(folder / LOCK)) from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise InputError(f"{folder}: another hem study run holds this folder", where="--out",
                         hint="wait for that run to end, or give another --out") from None
    _HELD[real] = 1
    try:
        yield
    finally:
        del _HELD[real]
        os.close(fd)  # releases the lock


def row_digest(row: dict, fingerprint: str) -> str:
    """The digest a journal row carries: SHA-256 of the study's fingerprint and of the row's
    content without its digest (JSON, keys sorted)."""
    body = json.dumps({k: v for k, v in row.items() if k != "digest"}, sort_keys=True)
    return hashlib.sha256(f"{fingerprint}\n{body}".encode()).hexdigest()


class Journal:
    """The finished rows of a study in `folder` (module docstring); `rows` maps key -> row;
    `dropped` counts the rows read that were not trusted (their variants run again), `first_bad`
    the line of the first of them, `duplicates` the second rows of a key already read."""

    def __init__(self, folder: str | Path, study):
        self.path = Path(folder) / JOURNAL
        self.study = study
        self.rows: dict[str, dict] = {}
        self.dropped = 0
        self.first_bad: int | None = None
        self.duplicates = 0
        header = {"journal": JOURNAL_SCHEMA, "study": study.fingerprint, "variables": list(study.names)}
        if os.path.lexists(self.path):
            self._read(header)
        else:
            from hem_cli.params import write_atomic

            self.path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(self.path, json.dumps(header) + "\n")  # a kill leaves no half header

    def _read(self, header: dict) -> None:
        if self.path.is_symlink() or not self.path.is_file():
            raise InputError(f"{self.path} is not a regular file (a link, or a special file)", where="--out",
                             hint="give an empty or new folder")
        lines = self.path.read_bytes().split(b"\n")
        try:
            first = json.loads(lines[0].decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            first = None
        if not isinstance(first, dict) or first.get("journal") != JOURNAL_SCHEMA:
            raise InputError(f"{self.path} is not a study journal", where="--out",
                             hint="give an empty or new folder")
        if first.get("study") != header["study"]:
            raise InputError(f"{self.path.parent} holds the results of another study (another base, "
                             "variables, design, sweeps or targets)",
                             where="--out", hint="give another --out, or remove the folder to start again")
        # every line but the last ends with a newline; a last one that does not was cut by a kill
        kept = [lines[0]]
        for i, line in enumerate(lines[1:-1], start=2):
            if not line.strip():
                continue
            row = self._trusted(line)
            if row is None:
                self.dropped += 1
                self.first_bad = self.first_bad or i
            elif row["key"] in self.rows:
                self.duplicates += 1
            else:
                self.rows[row["key"]] = row
                kept.append(line)
        if self.dropped or self.duplicates or (len(lines) > 1 and lines[-1]):
            from hem_cli.params import write_atomic

            write_atomic(self.path, b"\n".join(kept) + b"\n")  # the trusted rows, before appending

    def _trusted(self, line: bytes) -> dict | None:
        """The row of a journal line, or None when it is not one hem wrote for this study."""
        from hem_cli.study.variant import variant_key

        try:
            row = json.loads(line.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            return None
        if not isinstance(row, dict) or not isinstance(row.get("key"), str) or not isinstance(row.get("digest"), str):
            return None
        if row["digest"] != row_digest(row, self.study.fingerprint):
            return None
        values = [row.get(name) for name in self.study.names]
        if not all(isinstance(x, float) for x in values) or row["key"] != variant_key(values):
            return None
        return row

    def write(self, rows: list[dict]) -> None:
        """Append finished rows, each with its digest, and sync them to disk (SIGINT held off
        meanwhile, so that Ctrl-C never cuts a row)."""
        from hem_cli.study.executors import sigint_blocked

        rows = [{**r, "digest": row_digest(r, self.study.fingerprint)} for r in rows]
        data = "".join(json.dumps(r) + "\n" for r in rows).encode("utf-8")
        with sigint_blocked():
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_NOFOLLOW | os.O_CLOEXEC)
            try:
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view):]
                os.fsync(fd)
            finally:
                os.close(fd)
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
    total)` after each batch. Counts each variant once: `ran` (run now), `reused` (found in the
    journal), `duplicates` (the same input values as a variant before it in this run: computed
    once); `seen` holds the keys of this run."""

    study: object
    journal: Journal
    executor: object
    progress: object = None
    ran: int = 0
    reused: int = 0
    duplicates: int = 0
    total: int = 0
    done: int = 0
    seen: set = field(default_factory=set)

    def __call__(self, variants: list[tuple[int, object]]) -> list[dict]:
        """The rows of (index, values) variants, in their order."""
        from hem_cli.study.variant import variant_key

        keys = [variant_key(v) for _, v in variants]
        todo = []
        for (i, v), k in zip(variants, keys):
            if k in self.seen:
                self.duplicates += 1
            elif k in self.journal.rows:
                self.reused += 1
            else:
                todo.append((i, v))
            self.seen.add(k)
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
    set); pareto : the Pareto set's variant numbers (multi-objective); ran / reused /
    duplicates : variants run now / found in the journal / the same as one before them (each
    counted once, the base design among them); elapsed [s]; executor : its name; workers : how
    many; base : the row of the base design (`base_values`; variant -1, not among rows);
    dropped : journal rows not trusted (run again; `Journal`)."""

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
    duplicates: int = 0
    dropped: int = 0


def run_study(study, folder, executor, progress=None, warn=None) -> StudyResult:
    """Run (or resume) `study` with its journal in `folder` (held for this run: `folder_lock`);
    the rows of every variant. `warn(message)` is told of journal rows not trusted (default:
    warnings.warn)."""
    with folder_lock(folder):
        return _run(study, folder, executor, progress, warn)


def _run(study, folder, executor, progress, warn) -> StudyResult:
    from hem_cli.study.designs import analyse, sample

    start = time.perf_counter()
    journal = Journal(folder, study)
    if journal.dropped:
        message = (f"{journal.path}: {journal.dropped} row{'s' * (journal.dropped > 1)} not as hem wrote "
                   f"{'them' if journal.dropped > 1 else 'it'} (edited or damaged; the first at line "
                   f"{journal.first_bad}): dropped, {'their variants run' if journal.dropped > 1 else 'its variant runs'} again")
        if warn is None:
            import warnings

            warnings.warn(message, stacklevel=3)
        else:
            warn(message)
    ev = Evaluator(study, journal, executor, progress)
    if study.design.method == "optimise":
        from hem_cli.study.optimise import optimise

        rows, best, pareto = optimise(study, ev)
        drawn = None
        base = ev([(-1, base_values(study))])[0]
    else:
        drawn = sample(study)
        ev.total = len(drawn.values) + 1
        # the base design with the variants, as their last: run alongside them, not alone after
        # them while the other workers wait
        *rows, base = ev(list(enumerate(drawn.values)) + [(-1, base_values(study))])
        best, pareto = best_by_margin(study, rows), ()
    indices = {}
    if drawn is not None and study.design.method in ("saltelli", "morris"):
        from hem_cli.study.responses import response_names

        import numpy as np

        outputs = {name: np.array([r[name] for r in rows], float) for name in response_names(study)}
        indices = analyse(study, drawn, outputs)
    return StudyResult(study, rows, drawn, indices, tuple(best), tuple(pareto), ev.ran, ev.reused,
                       time.perf_counter() - start, executor.name, executor.workers, base,
                       duplicates=ev.duplicates, dropped=journal.dropped)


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
