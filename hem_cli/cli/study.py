"""`hem study STUDY.yaml --out DIR`: design studies, sensitivities, uncertainty bands and
optimisation to targets, in this process, a local pool, or on a Dask cluster (hem_cli.study)."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sys
import threading
from enum import Enum
from pathlib import Path
from typing import Optional

import typer

from hem_cli.errors import InputError, NotTrustworthy


class ExecutorName(str, Enum):
    dask = "dask"
    pool = "pool"
    serial = "serial"


# What a study writes into --out (and the staging files of its atomic writes); nothing else may be there.
_OWN = (r"journal\.jsonl|results\.(parquet|csv)|curves\.parquet|sensitivity\.csv|report\.md|best-\d+\.yaml"
        r"|(sensitivity|scatter|pareto|bands)\.png")
OWN_FILES = re.compile(rf"({_OWN})|\.({_OWN})\.\w+\.tmp|\.hem-study\.lock")
BASE_FOLDER = "base"  # where the pipeline of a study whose base is a pipeline config writes its set
STAGING = ".outputs."  # the prefix of the folder in --out that a run writes its outputs into first
OWN_FOLDERS = re.compile(rf"{BASE_FOLDER}|{re.escape(STAGING)}\w+")


def register(app: typer.Typer) -> None:
    app.command("study")(study_command)


def _check_folder(folder: Path, inputs: dict[str, str]) -> None:
    """--out is a folder of this study's own files, holding none of its inputs."""
    real = Path(os.path.realpath(folder))
    if real.exists() and not real.is_dir():
        raise InputError(f"{folder} is a file, not a folder", where="--out")
    for name, path in inputs.items():
        if path and real in Path(os.path.realpath(path)).parents:
            raise InputError(f"{path} ({name}) lies in {folder}/, where the study writes", where="--out",
                             hint="keep the inputs outside the output folder")
    if real.is_dir():
        entries = list(os.scandir(real))
        links = sorted(e.name for e in entries if e.is_symlink())
        if links:
            raise InputError(f"{folder / links[0]} is a symbolic link; a study writes its own files in {folder}/, "
                             "never through a link", where="--out", hint="remove the link, or choose a new folder")
        foreign = sorted(e.name for e in entries if not ((e.is_file(follow_symlinks=False) and OWN_FILES.fullmatch(e.name))
                                                         or (e.is_dir(follow_symlinks=False) and OWN_FOLDERS.fullmatch(e.name))))
        if foreign:
            raise InputError(f"{folder}/ holds files hem study does not write ({', '.join(foreign[:3])}"
                             f"{', ...' if len(foreign) > 3 else ''})", where="--out",
                             hint="choose a new folder, or the folder of an earlier run of this study")
    if not real.parent.is_dir():
        raise InputError(f"folder {folder.parent} does not exist", where="--out", hint=f"create it first: mkdir -p {folder.parent}")


def _pipeline_base(config: str, folder: Path):
    """The set a pipeline config makes: `hem pipeline CONFIG --out DIR/base --no-plots`
    (`cli.pipeline.pipeline`, in this process), once (a re-run reads DIR/base/mount.yaml). Missed
    design targets still give the set (a warning names them)."""
    from hem_cli.params import load_params

    mount = folder / BASE_FOLDER / "mount.yaml"
    if not mount.exists():
        from hem_cli.cli.common import warn
        from hem_cli.cli.pipeline import pipeline

        folder.mkdir(parents=True, exist_ok=True)
        sys.stderr.write(f"hem study: making the base set: hem pipeline {config} --out {folder / BASE_FOLDER}\n")
        made = pipeline(config, str(folder / BASE_FOLDER), plots=False, progress=True)
        sys.stderr.write(f"hem pipeline: wrote {made.mount}, {len(made.sweeps)} sweeps and {made.report}\n")
        if made.failed_targets:
            warn(f"the base's pipeline: {made.spec_source}: {len(made.failed_targets)} of {len(made.targets)} design "
                 f"targets missed: {', '.join(made.failed_targets)}")
    return load_params(mount)


class _Interrupt:
    """Ctrl-C during a study ends it the same way every time: exit 130 and one line (HemGroup).

    The first SIGINT raises KeyboardInterrupt in the main thread and is remembered; where Python
    cannot raise it (in a finaliser, "Exception ignored ..."), `check`, at the next batch, raises
    it again, and the ignored exception is not printed. Later ones are only remembered, so that
    stopping the workers is not cut short."""

    def __init__(self):
        self.hit = False
        self._active = threading.current_thread() is threading.main_thread()

    def __enter__(self):
        if self._active:
            self._handler = signal.signal(signal.SIGINT, self._handle)
            self._hook = sys.unraisablehook
            sys.unraisablehook = self._unraisable
        return self

    def __exit__(self, *exc) -> None:
        if self._active:  # once interrupted, the command ends with 130: a later SIGINT cannot cut that short
            signal.signal(signal.SIGINT, signal.SIG_IGN if self.hit else self._handler)
            sys.unraisablehook = self._hook

    def _handle(self, signum, frame) -> None:
        if not self.hit:
            from hem_cli.study.executors import silence_distributed

            self.hit = True
            silence_distributed()
            raise KeyboardInterrupt

    def _unraisable(self, info) -> None:
        if not (self.hit and isinstance(info.exc_value, KeyboardInterrupt)):
            self._hook(info)

    def check(self) -> None:
        if self.hit:
            raise KeyboardInterrupt


class _Bar:
    """A rich progress bar on stderr (variants done, rate, ETA), only on a terminal."""

    def __init__(self):
        self.progress = None
        if sys.stderr.isatty():
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                                       TimeRemainingColumn)

            from hem_cli.cli.common import stderr_console

            self.progress = Progress(TextColumn("hem study"), BarColumn(), MofNCompleteColumn(),
                                     TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("ETA"),
                                     TimeRemainingColumn(), console=stderr_console(), transient=False)
            self.task = self.progress.add_task("variants", total=None, rate="")
            self.progress.start()

    def __call__(self, done: int, total: int) -> None:
        if self.progress is not None:
            task = self.progress.tasks[0]
            rate = f"{task.speed:.3g} variants/s" if task.speed else ""
            self.progress.update(self.task, completed=done, total=total, rate=rate)

    def stop(self) -> None:
        if self.progress is not None:
            self.progress.stop()


def study_command(
    study_file: str = typer.Argument(..., metavar="STUDY.yaml", help="Study file (schema hem.study/1)."),
    out: str = typer.Option(..., "-o", "--out", help="Output folder: results, plots, report.md; a re-run resumes there."),
    executor: ExecutorName = typer.Option(ExecutorName.dask, "--executor", help="dask: a LocalCluster over the cores (or --scheduler); pool: a local process pool; serial: this process."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Worker processes of a local cluster or pool (default: every core)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Run on the Dask cluster of this scheduler, e.g. tcp://HOST:8786 (else the study's dask: block)."),
    plots: bool = typer.Option(True, "--plots/--no-plots", help="Write the study's PNG plots."),
) -> None:
    """Run a design study: many variants of a mount through the pipeline's sweeps.

    A study names a base (a parameter set, or a pipeline config whose steps make it), its sweeps
    and design targets (a pipeline's, by default), variables (parameter keys such as
    inertia_track.Ii, or design quantities: entries of the track's and the decoupler's drawings
    such as inertia_track.length, fitted per variant by hem fe track and hem fe decoupler, or of the
    spring geometry) with ranges or distributions, and a design: factorial, lhs, sobol, morris, saltelli (Sobol' indices),
    uncertainty (draws from the set's standard errors and correlations) or optimise (to the
    spec's targets). Every variant runs the same sweep as hem sweep.

    Writes DIR/results.parquet and results.csv (one row per variant: inputs, responses, status,
    state counts, time), curves.parquet, the plots, best-N.yaml (the best designs as parameter
    sets) and report.md with the commands that reproduce them. Finished variants are written to
    DIR/journal.jsonl as they come: a re-run skips them, so an interrupted study resumes (a row
    that is not as hem wrote it runs again, with a warning). One run at a time: a second run into
    the same DIR is refused. A failed variant is a row with its error (a warning; exit 4 only when
    every variant failed). Ctrl-C stops the workers and exits 130; the journal keeps what finished.

    Example: hem study configs/example-study.yaml --out study

    Over the track's drawing: hem study configs/example-study-track.yaml --out study-track

    On a cluster: hem study configs/example-study.yaml --out study --scheduler tcp://head:8786
    """
    if workers is not None:
        from hem_cli.units import check_count

        check_count(workers, where="--workers", hi=4096)
    if scheduler is not None and executor != ExecutorName.dask:
        raise InputError(f"only with --executor dask (the default), not {executor.value}", where="--scheduler",
                         hint="leave out --scheduler, or --executor")
    if workers is not None and (executor == ExecutorName.serial or scheduler is not None):
        raise InputError("only for a local pool or cluster (--executor pool or dask, without --scheduler)",
                         where="--workers", hint="leave out --workers")
    with _Interrupt() as interrupt:
        _study(study_file, Path(out), executor, workers, scheduler, plots, interrupt)


def _study(study_file: str, folder: Path, executor: ExecutorName, workers, scheduler, plots: bool,
           interrupt: _Interrupt) -> None:
    from hem_cli.study.runner import folder_lock

    with contextlib.ExitStack() as lock:
        study = _read(study_file, folder, lock)
        scheduler, where = _scheduler(scheduler, where="--scheduler", study=study, executor=executor)
        lock.enter_context(folder_lock(folder))
        command = " ".join(["hem", "study", study_file, "--out", str(folder)] + (["--scheduler", scheduler] if scheduler else []))
        result = _run(study, folder, executor, workers, scheduler, where, interrupt)
        written = _write(result, folder, command, plots)
        interrupt.check()
    _summarise(result, folder, written, study_file)


def _read(study_file: str, folder: Path, lock: contextlib.ExitStack):
    """The study, read against the set its base pipeline makes (once, into DIR/base, with DIR
    locked) when its base is a pipeline config; --out checked against every input it names, and
    the warnings of its drawings shown."""
    from hem_cli.cli import app
    from hem_cli.cli.common import warn
    from hem_cli.study.file import base_pipeline, load_study
    from hem_cli.study.runner import folder_lock

    pipeline = base_pipeline(study_file)
    base_set = None
    if pipeline is not None:  # the set its steps make, once, before the study is read against it
        _check_folder(folder, {"STUDY.yaml": study_file, "base:": pipeline})
        lock.enter_context(folder_lock(folder))
        base_set = _pipeline_base(pipeline, folder)
    study = load_study(study_file, base_set=base_set, commands=typer.main.get_command(app))
    drawings = {f"geometry.{p}": d.source for p, d in (study.geometry.designs.items() if study.geometry else ())}
    _check_folder(folder, {"STUDY.yaml": study_file, "base:": study.base_source, "spec:": study.spec_source,
                           **drawings})
    for w in study.geometry.warnings if study.geometry else ():
        warn(w)
    return study


def _scheduler(scheduler: str | None, *, where: str, study, executor: ExecutorName) -> tuple[str | None, str]:
    """(the Dask scheduler address, where it is given): --scheduler, else the study's dask: block
    when the executor is dask."""
    from hem_cli.study.file import DASK_ADDRESS

    if scheduler and not re.match(DASK_ADDRESS, scheduler):
        raise InputError(f"'{scheduler}' is not a scheduler address", where=where, hint="e.g. tcp://HOST:8786")
    if not scheduler and study.scheduler and executor == ExecutorName.dask:  # --executor pool|serial: here
        return study.scheduler, study.meta["scheduler_where"]
    return scheduler, where


def _run(study, folder: Path, executor: ExecutorName, workers, scheduler, where: str, interrupt: _Interrupt):
    """The study's result, run by the executor with a progress bar; the executor closed however
    the run ends (a Ctrl-C: as interrupted)."""
    from hem_cli.cli.common import warn
    from hem_cli.study.executors import make_executor
    from hem_cli.study.runner import run_study

    bar = _Bar()
    pool = None

    def progress(done: int, total: int) -> None:
        interrupt.check()
        bar(done, total)

    try:
        pool = make_executor(executor.value, workers, scheduler)
        result = run_study(study, folder, pool, progress=progress, warn=warn)
        interrupt.check()
    except OSError as exc:
        if scheduler and not isinstance(exc, (FileNotFoundError, PermissionError)):
            raise InputError(f"no Dask scheduler reached at {scheduler} ({exc})", where=where) from None
        raise
    finally:
        bar.stop()
        if pool is not None:
            pool.close(interrupted=interrupt.hit)
    return result


def _summarise(result, folder: Path, written: list[str], study_file: str) -> None:
    """One line of what ran and was written, warnings of variants not converged, cavitating or
    failed; exit 4 when every variant failed."""
    from hem_cli.cli.common import warn

    rows = result.rows
    failed = sum(r["status"] == "failed" for r in rows)
    undecided = sum(r["status"] == "not-converged" for r in rows)
    sys.stderr.write(f"hem study: {len(rows)} variants and the base design ({_counts(result)}) in {result.elapsed:.1f} s on "
                     f"{result.workers} {result.executor} worker{'s' if result.workers > 1 else ''}; wrote "
                     + ", ".join(str(folder / n) for n in written) + "\n")
    if undecided:
        warn(f"{undecided} variants have sweep points that did not converge (status not-converged; "
             "their responses there are nan)")
    cavitating = sum(1 for r in rows if r.get("n_cavitating"))
    if cavitating:
        warn(f"{cavitating} of {len(rows)} variants have sweep points where the upper chamber cavitates "
             "(column n_cavitating): the LP model's incompressible fluid does not hold there")
    if failed:
        warn(f"{failed} of {len(rows)} variants failed (status failed, column error; see {folder / 'report.md'})")
        if failed == len(rows):
            raise NotTrustworthy("every variant failed", where=study_file, hint=f"see {folder / 'results.csv'}")


def _counts(result) -> str:
    """'38 run, 0 from the journal, 2 duplicates' (the base design among them)."""
    dup = f", {result.duplicates} duplicate{'s' * (result.duplicates != 1)} of others (computed once)" if result.duplicates else ""
    return f"{result.ran} run, {result.reused} from the journal{dup}"


def _write(result, folder: Path, command: str, plots: bool) -> list[str]:
    """Every output into a new staging folder in DIR, then each renamed into DIR: a rename
    replaces the name (a link put there after the check included) and never writes through it,
    so no file outside DIR is ever written; a kill leaves each output whole or as it was (the
    next run removes a staging folder left behind). The names written."""
    import shutil
    import tempfile

    for stale in folder.iterdir():
        if stale.name.startswith(STAGING) and OWN_FOLDERS.fullmatch(stale.name) and not stale.is_symlink() and stale.is_dir():
            shutil.rmtree(stale)
    staging = Path(tempfile.mkdtemp(prefix=STAGING, dir=folder))
    try:
        names = _write_into(result, staging, folder, command, plots)
        for name in names:
            os.replace(staging / name, folder / name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return names


def _write_into(result, folder: Path, shown: Path, command: str, plots: bool) -> list[str]:
    from hem_cli.study import outputs, report

    written = outputs.write_tables(result, folder)
    best = outputs.write_best(result, folder, command)
    pngs = []
    if plots:
        from hem_cli.study import plots as study_plots

        if result.indices and study_plots.plot_sensitivity(result.study, result.indices, folder / "sensitivity.png"):
            pngs.append("sensitivity.png")
        if study_plots.plot_scatter(result.study, result.rows, folder / "scatter.png"):
            pngs.append("scatter.png")
        if result.pareto and study_plots.plot_pareto(result.study, result.rows, result.pareto, folder / "pareto.png"):
            pngs.append("pareto.png")
        if result.study.design.method == "uncertainty" and study_plots.plot_bands(
                result.study, outputs.curves_frame(result.study, result.rows), folder / "bands.png"):
            pngs.append("bands.png")
    report.write_report(result, folder, best, pngs, command, shown=shown)
    return written + best + pngs + ["report.md"]
