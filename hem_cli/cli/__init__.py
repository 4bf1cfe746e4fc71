"""The `hem` command line: a thin layer that parses, calls the core and renders.

Each command group lives in its own module; this one assembles them. A command's module is
imported when the command is looked up (`COMMANDS`), so a command imports its own module and none
of the others'; heavy libraries (numpy, scipy, pandas, pint, matplotlib) are imported inside the
commands, so `hem --help` stays fast.
"""

from __future__ import annotations

import sys

from typing import Optional

import typer

from hem_cli import __version__
from hem_cli.cli.common import HemGroup, LazyCommands
from hem_cli.cli.plain_values import PlainValues

# Every command of `hem`, in the order `hem --help` lists them (the commands, then the groups of
# commands), and the module of hem_cli.cli whose register(app) adds it.
COMMANDS = {
    "fit-ogden": "fit_ogden", "stiffness": "stiffness", "chamber": "chamber", "sweep": "sweep",
    "simulate": "sweep", "rig": "rig", "calibrate": "calibrate", "check": "check", "pipeline": "pipeline",
    "study": "study", "plot": "plot",
    "params": "params_cmd", "identify": "identify", "fe": "fe", "export": "export",
}


class Hem(HemGroup):
    """The root group, its commands built on first use (`LazyCommands`, `module_commands`)."""

    def __init__(self, **attrs):
        super().__init__(**attrs)
        self.commands = LazyCommands(self.commands, COMMANDS, module_commands)
        PlainValues.install(self, subcommands=False)


app = typer.Typer(
    name="hem",
    cls=Hem,
    help="Parameters and predictions for hydraulic engine mounts (lumped-parameter model).\n\n"
    "Commands chain through one YAML parameter set, by files or pipes:\n\n"
    "  hem fit-ogden --uniaxial u.csv | hem stiffness fd.csv | hem chamber --pv pv.csv > mount.yaml",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"hem {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Optional[bool] = typer.Option(None, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors (accepted anywhere on the line)."),
) -> None:
    """hem: hydraulic engine mount toolchain."""


_BUILT: dict[str, dict] = {}  # module -> {name: click command}, built once a process


def module_commands(module_name: str) -> dict:
    """The click commands (and groups) that the module hem_cli.cli.`module_name` registers, built
    as typer builds an app's: its commands, then its groups, with their docstrings reflowed."""
    built = _BUILT.get(module_name)
    if built is None:
        import importlib

        module = importlib.import_module(f"hem_cli.cli.{module_name}")
        part = typer.Typer()
        module.register(part)
        _reflow_all(part)
        options = dict(pretty_exceptions_short=app.pretty_exceptions_short, rich_markup_mode=app.rich_markup_mode)
        built = {}
        for info in part.registered_commands:
            command = typer.main.get_command_from_info(info, **options)
            built[command.name] = command
        for info in part.registered_groups:
            group = typer.main.get_group_from_info(info, suggest_commands=app.suggest_commands, **options)
            built[group.name] = group
        for command in built.values():
            PlainValues.install(command)
        _BUILT[module_name] = built
    return built


def reflow(doc: str | None) -> str | None:
    """A docstring for the help renderer: the lines of each paragraph joined into one (the
    renderer wraps them at the terminal's width), indented blocks (examples) kept line by line."""
    import inspect

    if not doc:
        return doc
    blocks = inspect.cleandoc(doc).split("\n\n")
    out = []
    for block in blocks:
        lines = block.splitlines()
        if any(line.startswith(" ") for line in lines):
            out.append(block)
        else:
            out.append(" ".join(line.strip() for line in lines))
    return "\n\n".join(out)


def _reflow_all(typer_app: typer.Typer) -> None:
    for info in typer_app.registered_commands:
        if info.callback is not None and info.help is None:
            info.callback.__doc__ = reflow(info.callback.__doc__)
    for group in typer_app.registered_groups:
        _reflow_all(group.typer_instance)


def main() -> None:
    """The console script (and `python -m hem_cli`): the command, with hem's exit code.

    Ctrl-C ends the process with exit 130 as soon as hem has stopped its work and printed
    `hem: error: interrupted`: where a KeyboardInterrupt has passed through the interpreter, its
    finalisation would otherwise end the process by SIGINT instead (exit -2 to a caller), however
    the command exited."""
    try:
        app(prog_name="hem")  # also as `python -m hem_cli`: provenance and usage name the command hem
    except SystemExit as exc:
        if exc.code == 130:
            import atexit
            import os

            atexit._run_exitfuncs()  # multiprocessing's finalisers: no semaphore left to the resource tracker
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except (OSError, ValueError):
                    pass
            os._exit(130)
        raise
