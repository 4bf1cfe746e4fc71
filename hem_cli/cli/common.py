"""What every command shares: reading the input set, writing the result, errors, exit codes.

Rules (DESIGN section 5): stdout carries only the result; reports, warnings and errors go to
stderr. A parameter-producing command reads a set from `--params FILE`, `-`, or stdin when stdin is
not a terminal, and writes the merged set to `-o FILE` (atomically) or stdout. Errors are one line,
`hem: error: <where>: <what>`, plus `hint:`; exit 2 usage, 3 bad input or a failure of the
environment (a file that cannot be read or written, a full disk, a closed stream), 4 not
trustworthy, 130 interrupted, 1 internal.
"""

from __future__ import annotations

import errno
import io
import os
import re
import shlex
import stat
import sys
import traceback
from enum import Enum
from pathlib import Path
from typing import Callable, Mapping, MutableMapping

import typer
from typer._click import exceptions as click_errors  # typer 0.29 vendors click (pinned in pyproject)
from typer.core import TyperGroup

from hem_cli.errors import HemError, InputError, NotTrustworthy
from hem_cli.suggest import did_you_mean


class Format(str, Enum):
    auto = "auto"
    table = "table"
    yaml = "yaml"
    json = "json"


class State:
    debug = False
    nested = False  # in a command that another runs (a pipeline's step): HemErrors go to the caller
    argv: list[str] = []  # the words of the command line, to name an option as the user typed it


def _print_error(exc: HemError) -> None:
    label = exc.label if exc.exit_code == 4 else "error"  # exit 4 says what failed (errors.py)
    sys.stderr.write(f"hem: {label}: {_one_line(str(exc))}\n")
    if exc.hint:
        sys.stderr.write(f"hint: {_one_line(exc.hint)}\n")


def _one_line(text: str) -> str:
    """Text quoted from an input (a key, a value) may hold newlines or control characters: escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class HemGroup(TyperGroup):
    """Root group: `--debug` anywhere on the line, every failure one line with its exit code.

    invoke() maps our errors (HemError), and every OSError of reading or writing (exit 3, see
    `environment_error`); main() prints click's usage errors in the same one-line form (exit 2),
    stands in for closed standard streams, flushes stdout while a failure can still be reported,
    and prints Ctrl-C as `hem: error: interrupted` (exit 130).
    """

    def parse_args(self, ctx, args):
        if "--debug" in args:
            State.debug = True
            args = [a for a in args if a != "--debug"]
        State.argv = list(args)
        return super().parse_args(ctx, args)

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:  # a nested run (hem pipeline's steps): the caller reports its errors
            nested, State.nested = State.nested, True
            try:
                return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
            finally:
                State.nested = nested
        _prepare_streams()
        words = list(sys.argv[1:] if args is None else args)
        try:
            code = super().main(words, prog_name, complete_var, standalone_mode=False, **extra)
            sys.stdout.flush()  # a full disk or a closed stream shows here: report it, not at exit
        except click_errors.NoArgsIsHelpError as exc:  # the help is already printed
            code = exc.exit_code
        except click_errors.ClickException as exc:
            code = _report_usage_error(exc, words)
        except typer.Abort:  # end of input at a prompt
            sys.stderr.write("hem: error: aborted\n")
            code = 1
        except OSError as exc:
            _print_error(environment_error(exc))
            code = 3
        code = code if isinstance(code, int) else 0
        if code == 130:
            sys.stderr.write("hem: error: interrupted\n")
        sys.exit(code)

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except HemError as exc:
            if State.nested:  # the caller names where it ran (hem pipeline: the step) in one line
                raise
            if State.debug:
                traceback.print_exc()
            _print_error(exc)
            raise typer.Exit(exc.exit_code) from None
        except OSError as exc:
            if State.debug:
                traceback.print_exc()
            if State.nested:
                raise environment_error(exc) from None
            _print_error(environment_error(exc))
            raise typer.Exit(3) from None
        except (typer.Exit, typer.Abort, KeyboardInterrupt):
            raise
        except Exception as exc:
            if is_click_exception(exc) or State.nested:
                raise
            if State.debug:
                traceback.print_exc()
            sys.stderr.write(f"hem: internal error: {type(exc).__name__}: {exc}\n")
            sys.stderr.write("hint: run again with --debug for a traceback, and report it\n")
            raise typer.Exit(1) from None


class LazyCommands(MutableMapping):
    """A group's commands, each built when first looked up: `names` maps every command to the
    module that registers it, `load(module)` gives that module's {name: command} (all of them: a
    module may register several). Looking a command up builds only its module's commands;
    iterating (help, "did you mean") builds them all, in the order of `names`."""

    def __init__(self, built: Mapping, names: Mapping[str, str], load: Callable[[str], Mapping]):
        self._built, self._names, self._load = dict(built), dict(names), load

    def __getitem__(self, name):
        if name not in self._built and name in self._names:
            self._built.update(self._load(self._names[name]))
        return self._built[name]

    def __contains__(self, name) -> bool:
        return name in self._built or name in self._names

    def __iter__(self):
        for name in self._names:
            self[name]
        yield from [*self._names, *(n for n in self._built if n not in self._names)]

    def __len__(self) -> int:
        return len(self._names.keys() | self._built.keys())

    def __setitem__(self, name, command):
        self._built[name] = command

    def __delitem__(self, name):
        if name not in self:
            raise KeyError(name)
        self._built.pop(name, None)
        self._names.pop(name, None)


def is_click_exception(exc: BaseException) -> bool:
    return any(cls.__name__ in ("ClickException", "Exit", "Abort") for cls in type(exc).__mro__)


# ------------------------------------------------------------- failures of the environment

_OS_HINTS = {
    errno.ENOSPC: "the disk is full: free some space and run again",
    errno.EDQUOT: "the disk quota is exceeded: free some space and run again",
    errno.EACCES: "check the permissions of the file and of its folder",
    errno.EPERM: "check the permissions of the file and of its folder",
    errno.EROFS: "the file system is read-only: write somewhere else",
    errno.EISDIR: "give a file name, not a folder",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.ENOENT: "check the path",
    errno.EBADF: "a standard stream is closed (>&- or <&-): leave it open, or use a file",
    errno.ELOOP: "the path is a loop of symbolic links: fix or remove the link",
    errno.ENAMETOOLONG: "give a shorter name",
    errno.EPIPE: "the reader of the pipe went away",
    errno.EINVAL: "give a regular file or a new path (-o - writes to stdout, which may be a pipe)",
}


def environment_error(exc: OSError) -> InputError:
    """An OSError of reading or writing as our exit-3 error: the file (as given) and the reason."""
    what = exc.strerror or str(exc) or type(exc).__name__
    return InputError(what[:1].lower() + what[1:], where=None if exc.filename is None else str(exc.filename),
                      hint=_OS_HINTS.get(exc.errno))


class ClosedStream(io.TextIOBase):
    """Stands in for a standard stream the shell closed (`hem ... >&-`): reading or writing it
    raises an OSError naming it, which HemGroup reports (exit 3); it is not a terminal."""

    def __init__(self, name: str):
        super().__init__()
        self.name = name

    def _closed(self, *args):
        raise OSError(errno.EBADF, "the stream is closed", self.name)

    read = readline = write = fileno = _closed

    def isatty(self) -> bool:
        return False


class ReaderStream:
    """Wraps stdout or stderr, whose reader may go away (`hem ... | head`, `2>&1 | grep -m1 .`).

    A broken pipe is not a failure of the command: from then on what is written to the stream is
    dropped (its descriptor goes to /dev/null, so that the flush at exit stays quiet) and the
    command runs on to write every file it names, with the exit code it would have had. Nothing,
    rich's Console included (its `on_broken_pipe` exits 1), sees the BrokenPipeError. Another
    OSError of writing stdout (a full disk) is raised naming the stream, `<stdout>`; on stderr,
    where there is nowhere left to report, it is dropped like a broken pipe.
    """

    def __init__(self, stream, name: str):
        self.stream, self.name, self.gone = stream, name, False

    def __getattr__(self, attr):
        return getattr(self.stream, attr)

    def write(self, text):
        if self.gone:
            return len(text)
        try:
            return self.stream.write(text)
        except OSError as exc:
            return self._failed(exc, len(text))

    def flush(self):
        if self.gone:
            return None
        try:
            return self.stream.flush()
        except OSError as exc:
            return self._failed(exc, None)

    def _failed(self, exc: OSError, result):
        if exc.errno != errno.EPIPE and self.name == "<stdout>":
            raise OSError(exc.errno, exc.strerror, self.name) from exc
        self.gone = True
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), self.stream.fileno())
        except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
            pass
        return result


def _prepare_streams() -> None:
    """Closed standard streams get stand-ins (an error when used, not a crash); stdout and stderr
    are wrapped (`ReaderStream`: a reader that goes away is not a failure, stdout has a name)."""
    if sys.stdin is None:
        sys.stdin = ClosedStream("<stdin>")
    if sys.stdout is None:
        sys.stdout = ClosedStream("<stdout>")
    elif not isinstance(sys.stdout, (ClosedStream, ReaderStream)):
        sys.stdout = ReaderStream(sys.stdout, "<stdout>")
    if sys.stderr is None:  # nowhere to report: discard, the exit code still tells
        sys.stderr = open(os.devnull, "w")
    elif not isinstance(sys.stderr, ReaderStream):
        sys.stderr = ReaderStream(sys.stderr, "<stderr>")


# ------------------------------------------------------------- usage errors (exit 2)


def _report_usage_error(exc, words: list[str]) -> int:
    """Print a click usage error as `hem: error: <where>: <what>` and `hint: see hem CMD --help`."""
    where, what, hint = _usage_parts(exc, words)
    path = exc.ctx.command_path if getattr(exc, "ctx", None) is not None else _command_path(words)
    sys.stderr.write(f"hem: error: {where}: {what}\n" if where else f"hem: error: {what}\n")
    sys.stderr.write(f"hint: {hint} (see {path} --help)\n" if hint else f"hint: see {path} --help\n")
    return exc.exit_code


def _usage_parts(exc, words: list[str]) -> tuple[str | None, str, str | None]:
    message = exc.format_message() if not isinstance(exc, click_errors.BadParameter) else exc.message
    param = getattr(exc, "param", None)
    if isinstance(exc, click_errors.NoSuchOption):
        close = sorted(exc.possibilities or ())
        return exc.option_name, "no such option", f"did you mean {' or '.join(close)}?" if close else None
    if isinstance(exc, click_errors.MissingParameter) and param is not None:
        return _param_name(param, words), f"missing {param.param_type_name}", None
    if isinstance(exc, click_errors.BadParameter) and param is not None:
        return _param_name(param, words), _bad_value(message, _given_value(param, words)), None
    if isinstance(exc, click_errors.BadOptionUsage) and exc.option_name:
        return exc.option_name, _tidy(message.replace(f"Option '{exc.option_name}' ", "")), None
    match = re.match(r"No such command '([^']+)'", message)
    if match:
        ctx = getattr(exc, "ctx", None)
        names = list(getattr(ctx.command, "commands", {})) if ctx is not None else []
        return match.group(1), "no such command", did_you_mean(match.group(1), names)
    match = re.match(r"Got unexpected extra argument(?:s|\(s\))? \((.+)\)", message)
    if match:
        return match.group(1), "unexpected argument" + ("s" if " " in match.group(1) else ""), None
    return None, _tidy(message), None


def _tidy(message: str) -> str:
    message = message.strip().removeprefix("Value error, ").rstrip(".")
    return message[:1].lower() + message[1:]


def _bad_value(message: str, value: str | None) -> str:
    """typer's 'Input should be a valid integer, unable to ...' as "'abc' is not a valid integer"."""
    match = re.match(r"Input should be (a valid \w+)", message)
    if match:
        return f"'{value}' is not {match.group(1)}" if value is not None else f"should be {match.group(1)}"
    return _tidy(message)


def _param_name(param, words: list[str]) -> str:
    """An option as the user typed it (-o or --out), an argument by its metavar (FD.csv, PARAMS)."""
    if param.param_type_name != "option":
        return param.metavar or param.name.upper()
    return typed(param.opts, words)


def _given_value(param, words: list[str]) -> str | None:
    for i, word in enumerate(words):
        for opt in getattr(param, "opts", ()):
            if word == opt and i + 1 < len(words):
                return words[i + 1]
            if word.startswith(opt + "="):
                return word[len(opt) + 1:]
    return None


def _command_path(words: list[str]) -> str:
    """'hem sweep' from the command line words (for errors that carry no context)."""
    from hem_cli.cli import app

    group, path = typer.main.get_command(app), ["hem"]
    for word in words:
        commands = getattr(group, "commands", None)
        if commands is None or word not in commands:
            if word.startswith("-"):
                continue
            break
        group = commands[word]
        path.append(word)
    return " ".join(path)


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
    """True when stdin holds no piped input: a terminal, or closed (`<&-`)."""
    try:
        return sys.stdin is None or isinstance(sys.stdin, ClosedStream) or sys.stdin.isatty()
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


def check_outputs(outputs: Mapping[str, object], inputs: Mapping[str, object], *, in_place: str | None = None) -> None:
    """Refuse, before anything is computed, an output path that cannot be written or that would
    destroy an input (exit 3, naming the option). Every command calls this first.

    outputs: option -> the path (or paths) it writes, e.g. {"-o/--out": out, "--plot": plot};
      None and "-" (stdout) are skipped; the option is named as typed (-o or --out).
    inputs: name as the user knows it (FD.csv, PARAMS, --measured) -> the path(s) it reads; "-" is stdin.
    in_place: the input that -o/--out may name: a parameter-producing command updates its --params
      set in place (the set is read whole before the atomic write). No other output may be an input.

    Checked: an output is a regular file or a new path (`params.output_target`: not a directory,
    a named pipe, a block device or a socket; a loop of symbolic links is refused, a link is
    followed); its folder (a dangling link's: where the file would go) exists and is writable; a
    plot's extension is a format matplotlib writes; no two outputs are one file; no output is an
    existing input file (compared as files, so symlinks, ./x and x, and hard links are all
    caught). An existing character device (/dev/null) may be written: there is nothing in it to lose.
    """
    from hem_cli.params import output_target

    read = [(name, st) for name, path in _each(inputs) if (st := _stat_input(path)) is not None]
    seen: dict[str, str] = {}
    for key, path in _each(outputs):
        if path == "-":
            continue
        option, p = typed(key.split("/")), Path(path)
        try:
            target, st = output_target(path)
        except InputError as exc:
            raise InputError(exc.what, where=option, hint=exc.hint) from None
        except IsADirectoryError:
            raise InputError(f"{path} is a folder, not a file", where=option,
                             hint=f"give {option} a file name (e.g. {p / ('plot.png' if key == '--plot' else 'NAME')})") from None
        except OSError as exc:
            raise InputError(f"{path}: {environment_error(exc).what}", where=option, hint=_OS_HINTS.get(exc.errno)) from None
        special = st is not None and not stat.S_ISREG(st.st_mode)
        if not special:
            folder = os.path.dirname(target) or "."
            if not os.access(folder, os.W_OK):
                raise InputError(f"folder {folder} is not writable", where=option, hint=_OS_HINTS[errno.EACCES])
        if st is not None and not special:
            for name, input_st in read:
                if os.path.samestat(st, input_st) and not (key == "-o/--out" and name == in_place):
                    raise InputError(f"{path} is an input of this command ({name}); an input is never overwritten",
                                     where=option, hint="write the result to another file")
        real = os.path.realpath(target)
        if real in seen and not special:
            raise InputError(f"{path} is also the file of {seen[real]}", where=option, hint="give each output its own file")
        seen[real] = option
        if key == "--plot":
            from hem_cli.plots import plot_format

            plot_format(path, where=option)


def _each(paths: Mapping[str, object]):
    for name, value in paths.items():
        for path in value if isinstance(value, (list, tuple)) else [value]:
            if path is not None:
                yield name, str(path)


def _stat_input(path: str):
    try:
        return os.fstat(sys.stdin.fileno()) if path == "-" else os.stat(path)
    except (OSError, ValueError, AttributeError):
        return None


def typed(names, words=None) -> str:
    """The spelling of an option (-o or --out) on the command line `words` (default: this
    command's, State.argv); the longest if it is not there."""
    words = State.argv if words is None else words
    return next((n for n in names if any(w == n or w.startswith(n + "=") for w in words)), max(names, key=len))



def emit_set(pset, *, out: str | None, fmt: Format, summary: Callable | None = None) -> None:
    """Write the merged set to `out` (atomically) or stdout ('-' or None), rendered per --format."""
    from hem_cli.params import dump_json, dump_params, write_atomic

    if out and out != "-":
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


def render(result, *, out: str | None, fmt: Format, plot: str | None = None, gate_where: str | None = None,
           after_warnings: Callable | None = None) -> None:
    """A step's result (`steps.StepResult`) at the command line: its warnings on stderr, its plot,
    the set to `out` or stdout with its summary table, then exit 4 when a quality gate failed
    (`gate_where` names the step)."""
    for w in result.quality.warnings:
        warn(w)
    if after_warnings is not None:
        after_warnings()
    if plot:
        result.plot(plot)
    table = result.quality.table
    emit_set(result.params, out=out, fmt=fmt, summary=None if table is None else lambda console: console.print(table))
    if gate_where is not None:
        gate(list(result.quality.failures), gate_where)


def gate(failures: list[str], where: str) -> None:
    """Raise exit-4 when a quality gate failed (after the result was written)."""
    if failures:
        raise NotTrustworthy("; ".join(failures), where=where)


def inputs_of(*paths) -> list[dict]:
    from hem_cli.params import file_record

    return [file_record(p) for p in paths if p is not None and str(p) != "-"]


def parse_units_option(values: list[str] | None) -> dict[str, str]:
    """--unit NAME=UNIT (repeatable) -> {name: unit} (`steps.result.parse_units`)."""
    from hem_cli.steps.result import parse_units

    return parse_units(values)


def existing_file(path: str | None, option: str) -> str | None:
    if path is not None and path != "-" and not Path(path).exists():
        raise InputError("file not found", where=path, hint=f"check the path given to {option}")
    return path


OutOption = typer.Option(None, "-o", "--out", help="Write the merged parameter set to FILE (atomically); default stdout.")
ParamsOption = typer.Option(None, "--params", help="Parameter set to merge into (FILE, or - for stdin; piped stdin is read too).")
FormatOption = typer.Option(Format.auto, "--format", help="auto: a table on a terminal, YAML otherwise.")
PlotOption = typer.Option(None, "--plot", help="Write a PNG plot to this file.")
UnitOption = typer.Option(None, "--unit", help="Unit of a column whose header has none, NAME=UNIT (repeatable).")


def write_text_result(text: str, out: str | None) -> None:
    """The text to `out` (atomically) or stdout ('-' or None)."""
    if out and out != "-":
        from hem_cli.params import write_atomic

        write_atomic(out, text)
    else:
        sys.stdout.write(text)
