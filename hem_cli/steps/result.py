"""What a step of the chain returns: the new parameter set, its quality and its provenance.

A step (`hem_cli.steps`) takes a `ParameterSet` and the command's inputs (file paths, and the
options as the command takes them: quantities as text with their unit, e.g. "4deg", "10Hz") and
returns a `StepResult`; it writes nothing and prints nothing. The command of the same name parses
its options, calls the step and renders the result (the set to -o or stdout, the summary table,
the warnings, the plot, exit 4 when a quality gate failed).
"""

from __future__ import annotations

import shlex
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Callable, Mapping


class Deferred:
    """A rich renderable built when it is first rendered (rich asks it `__rich__`): a step's
    summary table, which a command shows only on a terminal, costs no import of rich otherwise."""

    def __init__(self, build: Callable[[], Any]):
        self._build = build

    def __rich__(self):
        return self._build()


@dataclass(frozen=True)
class Quality:
    """How good a step's result is.

    values: the quality record the provenance holds (SI; the keys each step documents).
    warnings: what the user should know (also in the provenance record).
    failures: the quality gates that failed (a `--min-r2` missed, a fit that did not converge):
      the result is written, and the command exits 4.
    """

    values: Mapping[str, Any]
    warnings: tuple[str, ...] = ()
    failures: tuple[str, ...] = ()
    table: Any = field(default=None, repr=False, compare=False)  # the summary (a rich renderable)

    @property
    def passed(self) -> bool:
        return not self.failures

    def report(self, width: int = 110) -> str:
        """The summary table, then one line per warning and per failed gate, as plain text."""
        import io

        from rich.console import Console

        buffer = io.StringIO()
        if self.table is not None:
            Console(file=buffer, width=width, highlight=False, color_system=None).print(self.table)
        lines = [f"warning: {w}" for w in self.warnings] + [f"failed: {f}" for f in self.failures]
        return buffer.getvalue() + "".join(line + "\n" for line in lines)


@dataclass(frozen=True)
class StepResult:
    """One step's result.

    step: its name, as the command's ("stiffness", "identify inertia-track").
    params: the new set: the input set with this step's values merged in (`params.merge`).
    quality: its `Quality` (`.report()`).
    provenance: the record this step added to the set (command, inputs, method, quality, ...),
      under the name `record` in `params.provenance`.
    detail: the core results the step computed (the fits, the curves), for plots and tables.
    """

    step: str
    params: Any  # ParameterSet
    quality: Quality
    provenance: Mapping[str, Any]
    record: str | None
    detail: Any = field(default=None, repr=False, compare=False)
    draw: Callable[[str], None] | None = field(default=None, repr=False, compare=False)

    def plot(self, path: str) -> None:
        """Write the step's plot (PNG, or another format matplotlib writes) to `path`."""
        if self.draw is None:
            from hem_cli.errors import InputError

            raise InputError(f"{self.step} has nothing to plot", where="--plot")
        self.draw(str(path))


def command_text(name: str, flags: Mapping[str, str | None], values: Mapping[str, Any],
                 defaults: Mapping[str, Any]) -> str:
    """The command that gives a step's result, as a user would retype it: `hem NAME`, the
    positional inputs (flag None), then the options whose value differs from its default (in the
    order of `flags`). The same words as the command records of itself (`cli.common.command_line`)."""
    words = ["hem", *name.split()]
    for key, flag in flags.items():
        value = values.get(key)
        if value is None or value == defaults.get(key) or value == () or value == []:
            continue
        items = value if isinstance(value, (list, tuple)) else [value]
        if flag is None:
            words += [str(v) for v in items]
        elif isinstance(value, bool):
            if value:
                words.append(flag)
        else:
            for v in items:
                words += [flag, str(v.value if isinstance(v, Enum) else v)]
    return shlex.join(words)


def defaults_of(function) -> dict[str, Any]:
    """The keyword defaults of a step function (for `command_text`)."""
    import inspect

    return {n: p.default for n, p in inspect.signature(function).parameters.items()
            if p.default is not inspect.Parameter.empty}


def finish(step: str, pset, updates: Mapping, *, command: str, inputs, method: str, quality: Mapping,
           warnings=(), failures=(), table=None, detail=None, draw=None, prefix: str | None = None,
           text: Mapping[str, str] | None = None, remove=(), record_warnings=None, **extra) -> StepResult:
    """The StepResult of a step: its provenance record (warnings then failures, unless
    `record_warnings` says otherwise), merged into `pset` with `updates` under `prefix`-N."""
    from hem_cli.params import file_record, merge, provenance_record

    files = [file_record(p) for p in inputs if p is not None and str(p) != "-"]
    noted = tuple(warnings) + tuple(failures) if record_warnings is None else tuple(record_warnings)
    record = provenance_record(command, inputs=files, method=method, quality=quality, warnings=noted, **extra)
    prefix = prefix or step.replace(" ", "-")
    new = merge(pset, updates, record=record, record_prefix=prefix, text=text, remove=remove)
    if updates:
        name = new.entries[next(iter(updates))].provenance
    else:  # a record no value points to (a run that writes only text): the one that is new
        name = next((k for k in new.provenance if k.startswith(prefix + "-")
                     and new.provenance[k] != pset.provenance.get(k)), None)
    return StepResult(step, new, Quality(dict(quality), tuple(warnings), tuple(failures), table), record, name,
                      detail, draw)


def enum_value(value) -> str:
    """An option that the command takes as an Enum, the library as its text: the text."""
    return value.value if isinstance(value, Enum) else str(value)


def input_set(pset):
    """The set a step starts from: a ParameterSet, None (an empty set), or a function that reads
    one (the commands pass their reader, so that a bad option is reported before a set is read
    from stdin)."""
    from hem_cli.params import ParameterSet

    if pset is None:
        return ParameterSet()
    return pset() if callable(pset) else pset


def parse_units(values) -> dict[str, str]:
    """["NAME=UNIT", ...] (the --unit option, repeatable) -> {name: unit}: the units of CSV columns
    whose header has none."""
    from hem_cli.errors import InputError

    out: dict[str, str] = {}
    for item in values or []:
        name, sep, unit = item.partition("=")
        if not sep or not name.strip() or not unit.strip():
            raise InputError(f"'{item}' is not NAME=UNIT", where="--unit", hint="e.g. --unit force=kN")
        out[name.strip()] = unit.strip()
    return out
