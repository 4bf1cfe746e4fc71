"""What every command shares: reading the input set, writing the result, errors, exit codes.

Rules (DESIGN section 5): stdout carries only the result; reports, warnings and errors go to
stderr. A parameter-producing command reads a set from `--params FILE`, `-`, or stdin when stdin is
not a terminal, and writes the merged set to `-o FILE` (atomically) or stdout. Errors are one line,
`hem: error: <where>: <what>`, plus `hint:`; exit 3 bad input, 4 not trustworthy, 1 internal.
"""

from __future__ import annotations

import shlex
import sys
import traceback
from enum import Enum
from pathlib import Path
from typing import Callable

import typer
from typer.core import TyperGroup

from hem_cli.errors import HemError, InputError, NotTrustworthy


class Format(str, Enum):
    auto = "auto"
    table = "table"
    yaml = "yaml"
    json = "json"


class State:
    debug = False


def _print_error(exc: HemError) -> None:
    label = "error" if exc.exit_code != 4 else "not trustworthy"
    sys.stderr.write(f"hem: {label}: {_one_line(str(exc))}\n")
    if exc.hint:
        sys.stderr.write(f"hint: {_one_line(exc.hint)}\n")


def _one_line(text: str) -> str:
    """Text quoted from an input (a key, a value) may hold newlines or control characters: escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class HemGroup(TyperGroup):
    """Root group: `--debug` anywhere on the line, and our errors mapped to exit codes."""

    def parse_args(self, ctx, args):
        if "--debug" in args:
            State.debug = True
            args = [a for a in args if a != "--debug"]
        return super().parse_args(ctx, args)

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except HemError as exc:
            if State.debug:
                traceback.print_exc()
            _print_error(exc)
            raise typer.Exit(exc.exit_code) from None
        except BrokenPipeError:
            raise typer.Exit(0) from None
        except (typer.Exit, typer.Abort, KeyboardInterrupt):
            raise
        except Exception as exc:
            if _is_click_exception(exc):
                raise
            if State.debug:
                traceback.print_exc()
            sys.stderr.write(f"hem: internal error: {type(exc).__name__}: {exc}\n")
            sys.stderr.write("hint: run again with --debug for a traceback, and report it\n")
            raise typer.Exit(1) from None


def _is_click_exception(exc: BaseException) -> bool:
    return any(cls.__name__ in ("ClickException", "Exit", "Abort") for cls in type(exc).__mro__)


def stderr_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def warn(message: str) -> None:
    sys.stderr.write(f"hem: warning: {message}\n")


# ------------------------------------------------------------- input set


def read_input_set(params: str | None):
    """The parameter set a command starts from (`load_input_set`), with a warning on stderr for each
    magnitude no engine mount has (`sanity.implausible`: Ks = 2.9e35 N/m is a unit slip)."""
    from hem_cli.sanity import implausible

    pset = load_input_set(params)
    for finding in implausible(pset):
        warn(f"{params if params not in (None, '-') else '<stdin>'}: {finding.key}: {finding.message}")
    return pset


def load_input_set(params: str | None):
    """The parameter set a command starts from: --params FILE, '-' for stdin, piped stdin, or empty."""
    from hem_cli.params import ParameterSet, load_params, parse_params_text

    if params == "-" or (params is None and not _stdin_is_terminal()):
        from hem_cli.yamlio import MAX_BYTES

        text = sys.stdin.read(MAX_BYTES + 1)  # bounded: read_yaml refuses more
        if not text.strip():
            if params == "-":
                raise InputError("no parameter set on stdin", where="<stdin>")
            return ParameterSet()
        return parse_params_text(text, source="<stdin>")
    if params is None:
        return ParameterSet()
    return load_params(params)


def _stdin_is_terminal() -> bool:
    try:
        return sys.stdin is None or sys.stdin.isatty()
    except (AttributeError, ValueError):
        return True


def command_line(ctx) -> str:
    """The command as a user would retype it: path plus the options that differ from defaults."""
    words = ctx.command_path.split()
    words[0] = "hem"
    for param in ctx.command.params:
        value = ctx.params.get(param.name)
        if param.name in ("out", "fmt", "plot", "params") or value is None or value == param.default:
            continue
        if value == () or value == []:
            continue
        if getattr(param, "param_type_name", "") == "argument":
            values = value if isinstance(value, (list, tuple)) else [value]
            words += [str(v) for v in values]
            continue
        flag = max(param.opts, key=len)
        if isinstance(value, bool):
            if value:
                words.append(flag)
            elif param.secondary_opts:
                words.append(max(param.secondary_opts, key=len))
            continue
        for v in value if isinstance(value, (list, tuple)) else [value]:
            words += [flag, str(v.value if isinstance(v, Enum) else v)]
    return shlex.join(words)


# ------------------------------------------------------------- output


def emit_set(pset, *, out: str | None, fmt: Format, summary: Callable | None = None) -> None:
    """Write the merged set to `out` (atomically) or stdout, rendered per --format."""
    from hem_cli.params import dump_json, dump_params, write_atomic

    if out:
        text = dump_json(pset) if str(out).endswith(".json") or fmt == Format.json else dump_params(pset)
        write_atomic(out, text)
        if summary is not None and (fmt == Format.table or sys.stderr.isatty()):
            summary(stderr_console())
        return
    resolved = fmt
    if fmt == Format.auto:
        resolved = Format.table if sys.stdout.isatty() else Format.yaml
    if resolved == Format.table:
        from rich.console import Console

        from hem_cli.cli.render import params_table

        console = Console(highlight=False)
        if summary is not None:
            summary(console)
        console.print(params_table(pset))
    elif resolved == Format.json:
        sys.stdout.write(dump_json(pset))
    else:
        sys.stdout.write(dump_params(pset))
        if summary is not None and sys.stderr.isatty():
            summary(stderr_console())


def gate(failures: list[str], where: str) -> None:
    """Raise exit-4 when a quality gate failed (after the result was written)."""
    if failures:
        raise NotTrustworthy("; ".join(failures), where=where)


def inputs_of(*paths) -> list[dict]:
    from hem_cli.params import file_record

    return [file_record(p) for p in paths if p is not None and str(p) != "-"]


def parse_units_option(values: list[str] | None) -> dict[str, str]:
    """--unit NAME=UNIT (repeatable) -> {name: unit}."""
    out: dict[str, str] = {}
    for item in values or []:
        name, sep, unit = item.partition("=")
        if not sep or not name.strip() or not unit.strip():
            raise InputError(f"'{item}' is not NAME=UNIT", where="--unit", hint="e.g. --unit force=kN")
        out[name.strip()] = unit.strip()
    return out


def existing_file(path: str | None, option: str) -> str | None:
    if path is not None and path != "-" and not Path(path).exists():
        raise InputError("file not found", where=path, hint=f"check the path given to {option}")
    return path


OutOption = typer.Option(None, "-o", "--out", help="Write the merged parameter set to FILE (atomically); default stdout.")
ParamsOption = typer.Option(None, "--params", help="Parameter set to merge into (FILE, or - for stdin; piped stdin is read too).")
FormatOption = typer.Option(Format.auto, "--format", help="auto: a table on a terminal, YAML otherwise.")
PlotOption = typer.Option(None, "--plot", help="Write a PNG plot to this file.")
UnitOption = typer.Option(None, "--unit", help="Unit of a column whose header has none, NAME=UNIT (repeatable).")
