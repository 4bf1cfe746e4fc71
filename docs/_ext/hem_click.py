"""The `hem` command line as sphinx-click documents it.

`command` is the click command typer builds from the app (`typer.main.get_command(app)`).
Typer 0.29 vendors a reduced click (`typer._click`) whose command, option and argument classes are
typer's own, so the real click that sphinx-click imports would not recognise them: `setup` points
sphinx-click's `click` at a namespace of typer's classes (Group, Option, Argument and Context),
which is all sphinx-click asks of click, and
shows it a typer option's choices as a click Choice's and an argument's name as click's.
"""

from __future__ import annotations

import types

import typer
import typer._click.core
import typer._click.formatting
import typer.core

from hem_cli.cli import app

command = typer.main.get_command(app)


class _Choice:
    """A choice option's values, as sphinx-click reads them from a click Choice."""

    def __init__(self, choices):
        self.choices = tuple(str(getattr(c, "value", c)) for c in choices)


class _Option:
    """A typer option seen as a click option: typer keeps its type in `type_descriptor`."""

    def __init__(self, option):
        self._option = option

    def __getattr__(self, name):
        return getattr(self._option, name)

    @property
    def type(self):
        desc = self._option.type_descriptor
        return _Choice(desc.choices) if desc.is_choice and desc.choices else None


class _Argument:
    """A typer argument seen as a click argument: its name as the usage line shows it."""

    def __init__(self, argument):
        self._argument = argument

    def __getattr__(self, name):
        return getattr(self._argument, name)

    @property
    def human_readable_name(self):
        return self._argument.metavar or self._argument.name.upper()


def _typer_click() -> types.SimpleNamespace:
    core = types.SimpleNamespace(Option=typer.core.TyperOption, Argument=typer.core.TyperArgument,
                                 Parameter=typer._click.core.Parameter)

    class _Never:  # typer makes no CommandCollection
        pass

    return types.SimpleNamespace(
        Context=typer._click.core.Context, Command=typer._click.core.Command, Group=typer.core.TyperGroup,
        MultiCommand=typer.core.TyperGroup, Option=typer.core.TyperOption, Argument=typer.core.TyperArgument,
        Choice=_Choice, CommandCollection=_Never, BaseCommand=typer._click.core.Command,
        core=core, formatting=typer._click.formatting)


def _description_as_written(app, ctx, lines):
    """A command's help is plain text (as `--help` prints it), not reStructuredText: a literal block."""
    if any(line.strip() for line in lines):
        lines[:] = ["::", ""] + [f"    {line}" if line.strip() else "" for line in lines] + [""]


def _help_as_written(app, ctx, lines):
    """An option's help is plain text: `|` (as in |K*|) is not a substitution."""
    lines[:] = [line if line.lstrip().startswith((".. ", ":")) else line.replace("|", "\\|") for line in lines]


def setup(app):
    import sphinx_click.ext

    sphinx_click.ext.click = _typer_click()
    help_record = sphinx_click.ext._get_help_record
    sphinx_click.ext._get_help_record = lambda ctx, opt: help_record(ctx, _Option(opt))
    format_argument = sphinx_click.ext._format_argument
    sphinx_click.ext._format_argument = lambda arg: format_argument(_Argument(arg))
    app.connect("sphinx-click-process-description", _description_as_written)
    app.connect("sphinx-click-process-options", _help_as_written)
    app.connect("sphinx-click-process-arguments", _help_as_written)
    return {"parallel_read_safe": True}
