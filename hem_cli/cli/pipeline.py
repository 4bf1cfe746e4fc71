"""`hem pipeline CONFIG.yaml --out DIR`: the whole chain from a config, the product's front door.

The config (schema hem.pipeline/1: steps, sweeps, spec) is read by `io.plan`.

Each step is its library function (`hem_cli.steps`), called in this process on the set in
DIR/mount.yaml with the step's options (read by the command's own parser, so that they mean what
they mean on its command line), and rendered as its command renders it: the set written back to
DIR/mount.yaml, the plot to DIR/<NN>-<step>.png, the warnings on stderr. The sweeps run `hem
sweep`'s grid on the set. All of it happens in the staging folder DIR.partial, which replaces DIR
when the run is complete: DIR is always the complete output of one run, and a failing step leaves
DIR.partial with the set of the steps before it. Outputs carry no timestamps, so a re-run gives
byte-identical files. `pipeline` is the same job from Python (`hem.pipeline`).
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

from dataclasses import dataclass

import typer

from hem_cli.errors import HemError, InputError, NotTrustworthy
from hem_cli.io import plan as io_plan
from hem_cli.io.plan import Plan


def register(app: typer.Typer) -> None:
    app.command("pipeline")(pipeline_command)


def _root_command():
    from hem_cli.cli import app

    return typer.main.get_command(app)


def load_plan(config: str) -> Plan:
    """The plan of a config file (`io.plan.load_plan`), each step's options checked against its
    command."""
    return io_plan.load_plan(config, _root_command())


# the step functions (hem_cli.steps) of the plan's steps, and the label a failed quality gate has
STEPS = {"fit-ogden": ("fit_ogden", "fit-ogden"), "stiffness": ("stiffness", "stiffness"),
         "chamber": ("chamber", "chamber"),
         "identify inertia-track": ("identify_track", "identify inertia-track (--strict)"),
         "identify decoupler": ("identify_decoupler", "identify decoupler (--strict)"),
         "calibrate": ("calibrate", None), "fe stiffness": ("fe_stiffness", None), "fe chamber": ("fe_chamber", None),
         "fe track": ("fe_track", None), "fe decoupler": ("fe_decoupler", None)}
OUTPUT_OPTIONS = ("params", "out", "fmt", "plot")
# the CSVs a step writes beside its -o set unless told where: (command) -> (option, its suffix)
BESIDE = {"fe stiffness": (("csv", "fe-stiffness"),), "fe chamber": (("pv_csv", "fe-pv"), ("piston_csv", "fe-piston"))}


def _labelled(label: str):
    """A step's errors raised again as one error naming the step, `label: <where>: <what>`; a
    usage error of its options (click's) as exit 3, a misconfigured step."""
    import contextlib

    from hem_cli.cli.common import environment_error, is_click_exception

    @contextlib.contextmanager
    def guard():
        try:
            yield
        except HemError as exc:
            exc.what, exc.where = str(exc), label
            raise
        except OSError as exc:
            error = environment_error(exc)
            error.what, error.where = str(error), label
            raise error from None
        except Exception as exc:
            if not is_click_exception(exc):  # a bug: hem's own report of it (exit 1)
                raise
            raise InputError(f"{label}: {getattr(exc, 'message', None) or exc}") from None

    return guard()


def _run_step(step, mount: Path, png: Path | None, label: str, shown: Path) -> None:
    """One step of the plan in this process: its options parsed by its command's parser (the
    values and defaults the command would have), its step function called on the set in `mount`,
    the result rendered as the command renders it (into `mount`, the plot to `png`). The files the
    step writes into the staging folder are recorded under `shown`, where they will be."""
    from hem_cli import steps
    from hem_cli.cli.common import Format, State, command_line, read_input_set, render

    command = _find_command(step.command)
    with _labelled(label):
        argv = list(step.argv)
        ctx = command.make_context(f"hem {step.command}", argv)
        previous, State.argv = State.argv, [*step.command.split(), *argv]
        try:
            name, gate = STEPS[step.command]
            options = {k: v for k, v in ctx.params.items() if k not in OUTPUT_OPTIONS}
            extra = _render_options(step.command, options)
            _files_beside(step.command, options, mount, png)
            result = getattr(steps, name)(lambda: read_input_set(str(mount)), **options, command=command_line(ctx))
            result = _recorded_under(result, mount.parent, shown)
            render(result, out=str(mount), fmt=Format.auto, plot=str(png) if png else None, gate_where=gate,
                   after_warnings=extra(result) if extra else None)
        finally:
            State.argv = previous


def _recorded_under(result, staging: Path, shown: Path):
    """`result` with every path into the staging folder in its provenance record (the FE curves a
    step writes beside the set, `source:` and `data:`) named as it will be once the run is done:
    `shown/NAME`, not the absolute `DIR.partial/NAME` that is gone by then."""
    from collections.abc import Mapping
    from dataclasses import replace

    prefix, into = f"{staging}{os.sep}", f"{shown}{os.sep}"

    def moved(value):
        if isinstance(value, str):
            return into + value[len(prefix):] if value.startswith(prefix) else value
        if isinstance(value, Mapping):
            return {k: moved(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return type(value)(moved(v) for v in value)
        return value

    if result.record is None or result.record not in result.params.provenance:
        return result
    provenance = {**result.params.provenance, result.record: moved(result.params.provenance[result.record])}
    return replace(result, params=replace(result.params, provenance=provenance), provenance=moved(result.provenance))


def _render_options(command: str, options: dict):
    """The options of a command that only change what it prints (taken out of `options`): a
    function of the result that prints it, or None."""
    if command == "fit-ogden" and options.pop("export", None) is not None:
        import typer

        from hem_cli.cli.fit_ogden import abaqus_block

        return lambda result: (lambda: typer.echo(abaqus_block(result.detail[0]), err=True))
    return None


def _files_beside(command: str, options: dict, mount: Path, png: Path | None) -> None:
    """The files a command writes beside its -o set unless told where (`hem fe stiffness`: the
    FE curve as mount-fe-stiffness.csv; `hem fe chamber`: mount-fe-pv.csv and mount-fe-piston.csv),
    and the curves a plot needs: set in `options`."""
    from hem_cli.steps.fe import default_csv

    for option, suffix in BESIDE.get(command, ()):
        options[option] = default_csv(str(mount), options.get(option), suffix)
    if command == "fe track":
        options["curves"] = png is not None


def _sweep(mount: Path, words, csv: Path, png: Path | None, label: str) -> None:
    """`hem sweep`'s job in this process: the sweep of the set in `mount` over the grid the
    plan's words give (read by the command's parser), to `csv` and its plot to `png`."""
    from hem_cli.cli.common import State

    command = _find_command("sweep")
    with _labelled(label):
        ctx = command.make_context("hem sweep", [str(mount), *words])
        ctx.params.update(out=str(csv), plot=str(png) if png else None)
        previous, State.argv = State.argv, ["sweep", str(mount), *words]
        try:
            with ctx:
                command.invoke(ctx)
        finally:
            State.argv = previous


def _find_command(name: str):
    command = _root_command()
    for word in name.split():
        command = command.commands[word]
    return command


# What a run writes into --out; only such files may be in a folder that a run replaces (with the
# temporary files of an atomic write that a kill left behind).
_OWN = r"mount\.yaml|report\.md|\d\d-[a-z-]+\.png|(sweep-\d+|amplitude)\.(csv|png)|mount-fe-[a-z-]+\.csv"
OWN_FILES = re.compile(rf"({_OWN})|\.({_OWN})\.\w+\.tmp")


@dataclass(frozen=True)
class PipelineResult:
    """What a pipeline run wrote into its folder: the set (and its file), the sweep CSVs, the
    amplitude sweep, the report, the PNGs, and the design targets evaluated (None without a spec)."""

    folder: Path
    params: object  # ParameterSet
    mount: Path
    sweeps: tuple[Path, ...]
    amplitude: Path | None
    report: Path
    plots: tuple[Path, ...]
    targets: tuple | None
    spec_source: str | None = None  # where the design targets come from (a file, or the config's spec:)

    @property
    def failed_targets(self) -> list[str]:
        return [r.target.name for r in self.targets or () if not r.passed]


def pipeline(config: str, out: str = "out", plots: bool = True, *, progress: bool = False) -> PipelineResult:
    """Run the whole chain of a config into the folder `out`, as `hem pipeline CONFIG --out OUT`
    does (the same files, byte for byte): the steps (`hem_cli.steps`), the sweeps, the amplitude
    sweep at the first sweep's loss-angle peak, the design targets and report.md. The run writes
    into OUT.partial and replaces OUT with it when every step has run; an error (HemError) names
    the step and leaves OUT as it was. Missed design targets are in the result
    (`failed_targets`), not an error. progress: one line per step on stderr."""
    plan = load_plan(config)
    folder = Path(out)
    existed = folder.exists()
    partial = _staging(plan, folder)
    try:
        from hem_cli.plots import drawing_in_background

        with drawing_in_background(plots):  # the plots drawn by a second process while the steps compute
            mount, sweep_files, amplitude, plot_files, results = _run_plan(plan, partial, folder, plots, progress)
    except HemError as exc:
        kept = f"what the steps before it wrote is in {folder.with_name(folder.name + '.partial')}"
        note = f"{folder} is as it was; {kept}" if existed else f"{folder} is not made; {kept}"
        exc.hint = f"{exc.hint}; {note}" if exc.hint and not isinstance(exc, NotTrustworthy) else note
        raise
    _swap_in(partial, Path(os.path.realpath(folder)))
    from hem_cli.params import load_params

    pngs = [folder / name for _, name in plot_files]
    if plots:
        pngs += [folder / f"sweep-{k}.png" for k in range(1, len(sweep_files) + 1)]
        pngs += [folder / "amplitude.png"] if amplitude else []
    return PipelineResult(folder, load_params(folder / mount.name), folder / mount.name,
                          tuple(folder / c.name for c, _ in sweep_files),
                          folder / amplitude[0].name if amplitude else None, folder / "report.md", tuple(pngs),
                          None if results is None else tuple(results), plan.spec_source)


def pipeline_command(
    config: str = typer.Argument(..., help="Pipeline config YAML, e.g. configs/example-mount.yaml."),
    out: str = typer.Option("out", "-o", "--out", help="Output folder for the parameter set, sweeps, plots and report.md."),
    plots: bool = typer.Option(True, "--plots/--no-plots", help="Write a PNG for every step and sweep."),
) -> None:
    """Run the whole chain from a config: parameters, sweeps, plots, design targets and report.md.

    Writes DIR/mount.yaml (the parameter set), DIR/sweep-N.csv and .png, one PNG per step, and
    DIR/report.md. The run writes into DIR.partial and replaces DIR with it when every step has
    run: a failure (exit 3 or 4 names the step) or Ctrl-C leaves DIR as it was, and DIR.partial
    holds what the steps before it wrote (mount.yaml: the complete set of those steps).

    Example: hem pipeline configs/example-mount.yaml --out out
    """
    result = pipeline(config, out, plots, progress=True)
    folder = Path(out)
    sys.stderr.write(f"hem pipeline: wrote {result.mount}, {len(result.sweeps)} sweeps and {folder / 'report.md'}\n")
    failed = result.failed_targets
    if failed:
        from hem_cli.errors import TargetsMissed

        raise TargetsMissed(f"{len(failed)} of {len(result.targets)} design targets missed: {', '.join(failed)}",
                            where=result.spec_source, hint=f"see {folder / 'report.md'}")


def _run_plan(plan: Plan, folder: Path, shown: Path, plots: bool, progress: bool = True):
    """Every step, sweep and the report into `folder` (the staging folder; the report names
    `shown`, where the files will be). A step that fails leaves mount.yaml as the steps before it
    wrote it (a step that fails a quality gate has written its values: they are taken out again)."""
    from hem_cli.cli.report import write_report
    from hem_cli.params import ParameterSet, dump_params, load_params, write_atomic

    mount = folder / "mount.yaml"
    start = load_params(plan.base) if plan.base else ParameterSet()
    write_atomic(mount, dump_params(start))
    total = len(plan.steps) + len(plan.sweeps) + (1 if plan.sweeps else 0)
    say = _progress if progress else (lambda *args: None)
    plot_files: list[tuple[str, str]] = []
    for i, step in enumerate(plan.steps, start=1):
        slug = step.command.replace(" ", "-")
        png = None
        if plots and step.plot:
            png = folder / f"{i:02d}-{slug}.png"
            plot_files.append((step.command, png.name))
        say(i, total, f"hem {step.command}")
        before = mount.read_bytes()
        try:
            _run_step(step, mount, png, f"{plan.source}: step {i} ({step.command})", shown)
        except BaseException:
            write_atomic(mount, before)
            raise
    sweep_files = []
    for k, sweep_argv in enumerate(plan.sweeps, start=1):
        csv = folder / f"sweep-{k}.csv"
        say(len(plan.steps) + k, total, f"hem sweep {' '.join(sweep_argv)}")
        _sweep(mount, sweep_argv, csv, folder / f"sweep-{k}.png" if plots else None, f"{plan.source}: sweep {k}")
        sweep_files.append((csv, sweep_argv))
    amplitude_file = None
    if sweep_files:  # Kd and loss angle over amplitude where the first sweep's loss angle peaks
        peak = loss_angle_peak(sweep_files[0][0])
        if peak is not None:
            amp_argv = ["--freq", f"{peak:.4g}Hz", "--amplitude", AMPLITUDE_RANGE,
                        "--amplitude-points", str(AMPLITUDE_POINTS)]
            csv = folder / "amplitude.csv"
            say(total, total, f"hem sweep {' '.join(amp_argv)}")
            _sweep(mount, amp_argv, csv, folder / "amplitude.png" if plots else None, f"{plan.source}: amplitude sweep")
            amplitude_file = (csv, amp_argv)
    results = None
    if plan.spec is not None:
        from hem_cli.io.sweep_csv import read_sweeps
        from hem_cli.io.targets import evaluate_spec

        mounted = load_params(mount)
        results = evaluate_spec(plan.spec, read_sweeps([str(c) for c, _ in sweep_files]),
                                mounted.value("rubber.Ks") if mounted.has("rubber.Ks") else None)
    write_report(folder / "report.md", plan, load_params(mount), mount, sweep_files, plot_files if plots else [],
                 results, plots, amplitude_file, shown=shown)
    return mount, sweep_files, amplitude_file, plot_files if plots else [], results


def _staging(plan: Plan, folder: Path) -> Path:
    """Check --out before anything runs and make its staging folder DIR.partial, empty; return it.

    A run replaces the whole of DIR (and of DIR.partial), so they may hold only files a run
    writes (no symbolic link, no folder), no input of the plan may lie in them, and DIR may not
    hold the working directory. A DIR.partial of an earlier run that failed or was killed is
    removed here; a run killed between the two renames of `_swap_in` (DIR absent, its old files
    in .DIR.replaced) first gets its old DIR back.
    """
    import shutil

    real = Path(os.path.realpath(folder))
    if real.exists() and not real.is_dir():
        raise InputError(f"{folder} is a file, not a folder", where="--out")
    if not real.exists() and _replaced(real).is_dir() and not _replaced(real).is_symlink():
        os.replace(_replaced(real), real)
    if Path.cwd() == real or real in Path.cwd().parents:
        raise InputError(f"{folder} holds the working directory; a run replaces the whole folder", where="--out",
                         hint="give a folder of its own, e.g. --out out")
    partial, replaced = _partial(real), _replaced(real)
    for place in (real, partial, replaced):
        _refuse_inputs_in(place, plan)
        _refuse_foreign(place)
    for stale in (partial, replaced):
        if stale.exists():
            shutil.rmtree(stale)
    real.parent.mkdir(parents=True, exist_ok=True)
    partial.mkdir()
    return partial


def _refuse_inputs_in(place: Path, plan: Plan) -> None:
    """InputError where an input of the plan (or a word of its steps) lies in `place`."""
    for name, value in _plan_paths(plan):
        if place == Path(os.path.realpath(value)) or place in Path(os.path.realpath(value)).parents:
            raise InputError(f"{value} ({name}) lies in {place.name}/, which a run replaces", where="--out",
                             hint="keep the inputs outside the output folder, or choose another --out")


def _refuse_foreign(place: Path) -> None:
    """InputError where `place` is a link or a file, or holds a link or a file a run does not write."""
    if place.is_symlink() or (os.path.lexists(place) and not place.is_dir()):
        raise InputError(f"{place} is a {'symbolic link' if place.is_symlink() else 'file'}, where a run "
                         "makes its folder", where="--out", hint="move it away, or choose another --out")
    entries = list(os.scandir(place)) if place.is_dir() else []
    links = sorted(e.name for e in entries if e.is_symlink())
    if links:
        raise InputError(f"{place.name}/{links[0]} is a symbolic link; a run replaces the whole folder and "
                         "writes no link", where="--out", hint="move the link away, or choose another --out")
    foreign = sorted(e.name for e in entries if not (e.is_file(follow_symlinks=False) and OWN_FILES.fullmatch(e.name)))
    if foreign:
        raise InputError(f"{place.name}/ holds files hem pipeline does not write ({', '.join(foreign[:3])}"
                         f"{', ...' if len(foreign) > 3 else ''}); a run replaces the whole folder", where="--out",
                         hint="choose a new or empty folder, or move those files away")


def _partial(real: Path) -> Path:
    return real.with_name(real.name + ".partial")


def _replaced(real: Path) -> Path:
    return real.with_name(f".{real.name}.replaced")


def _plan_paths(plan: Plan):
    """(what, path) of everything the plan reads, and every word of its steps' command lines
    (an option value that names a path inside --out is refused too, whatever it is)."""
    yield "the config", plan.source
    if plan.base:
        yield "params:", plan.base
    if plan.drawing:
        yield "drawing:", plan.drawing
    if plan.spec_source and Path(plan.spec_source).is_file():
        yield "spec:", plan.spec_source
    for step in plan.steps:
        for word in step.argv:
            yield f"step {step.command}", word
    for k, argv in enumerate(plan.sweeps, start=1):
        for word in argv:
            yield f"sweep {k}", word


def _swap_in(partial: Path, real: Path) -> None:
    """Put the finished staging folder in the place of DIR: DIR is renamed aside, the staging
    folder renamed to DIR, the old one removed. Ctrl-C waits until both renames are done; a kill
    between them (microseconds) leaves DIR absent and its old contents in .DIR.replaced, which
    the next run puts back (`_staging`)."""
    import shutil

    with _deferred_interrupt():
        if real.exists():
            old = _replaced(real)
            os.replace(real, old)
            os.replace(partial, real)
        else:
            os.replace(partial, real)
            return
    shutil.rmtree(old)


class _deferred_interrupt:
    """SIGINT (Ctrl-C) held until the block ends, then raised as KeyboardInterrupt (main thread only)."""

    def __enter__(self):
        import signal
        import threading

        self.caught, self.previous = False, None
        if threading.current_thread() is threading.main_thread():
            self.previous = signal.signal(signal.SIGINT, self._hold)
        return self

    def _hold(self, signum, frame):
        self.caught = True

    def __exit__(self, *exc):
        import signal

        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)
        if self.caught and exc[0] is None:
            raise KeyboardInterrupt
        return False


AMPLITUDE_RANGE = "0.05:2mm"
AMPLITUDE_POINTS = 20


def loss_angle_peak(csv: Path) -> float | None:
    """Frequency [Hz] of the largest loss angle among the converged points of a sweep CSV
    (interpolated between grid points along its amplitude, `core.spec.extremum`)."""
    import numpy as np

    from hem_cli.io.sweep_csv import read_sweeps
    from hem_cli.core.spec import extremum

    s = read_sweeps([str(csv)])
    ok = s["converged"]
    if not ok.any():
        return None
    top = np.flatnonzero(ok)[int(np.argmax(s["loss_angle"][ok]))]
    rows = np.flatnonzero(ok & (s["amplitude"] == s["amplitude"][top]))
    rows = rows[np.argsort(s["frequency"][rows], kind="stable")]
    return extremum(s["frequency"][rows], s["loss_angle"][rows], "max")[0]


def _progress(i: int, total: int, text: str) -> None:
    sys.stderr.write(f"hem pipeline: [{i}/{total}] {text}\n")
    sys.stderr.flush()
