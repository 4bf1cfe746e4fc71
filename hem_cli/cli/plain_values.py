"""A command's option values without pydantic (`PlainValues`): typer 0.29 builds a pydantic
TypeAdapter for every parameter of the command it runs, 0.1-0.2 s of CPU at every start, most of it
importing pydantic."""

from __future__ import annotations

import math
import re
import typing
from enum import Enum
from typing import Callable

_INTEGER = re.compile(r"-?(?:0|[1-9][0-9]{0,17})")
_DECIMAL = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]{1,3})?")


class _NotPlain(Exception):
    """A value `PlainValues` leaves to typer's own coercion."""


class PlainValues:
    """typer's coercion of a command's option or argument, for the values a command line gives a
    str, int, float, bool or Enum parameter (or a list of them), without pydantic: typer 0.29
    builds a pydantic TypeAdapter for each parameter of the command it runs, which costs 0.1-0.2 s
    of CPU at every start, most of it importing pydantic. The values taken here are those whose
    result is plain (a str as it is, a decimal number as Python reads it, an Enum's choice by
    typer's own matching); any other value goes to typer's coercion, which gives what it always
    gave, error messages included (tests/test_startup.py holds the two equal). `install` puts one
    on every parameter of a command tree that it serves (parameters of other types keep typer's)."""

    def __init__(self, leaf: Callable):
        self._leaf, self._typer = leaf, None

    @classmethod
    def install(cls, command, *, subcommands: bool = True) -> None:
        """On the parameters of `command` (its help option too, which click makes when it is first
        asked for) and, with `subcommands`, on those of the commands under it."""
        for param in command.params:
            cls._put(param)
        help_option = command.get_help_option

        def plain_help_option(ctx):
            option = help_option(ctx)
            if option is not None:
                cls._put(option)
            return option

        command.get_help_option = plain_help_option
        if subcommands:
            for sub in getattr(command, "commands", {}).values():
                cls.install(sub)

    @classmethod
    def _put(cls, param) -> None:
        leaf = _plain_leaf(getattr(param, "type_descriptor", None))
        if leaf is not None and getattr(param, "_runtime_param", False) is None:
            param._runtime_param = cls(leaf)

    def coerce(self, value, param, ctx):
        many = param.multiple or param.nargs == -1
        if value is None:
            return () if many else None
        try:
            if not many:
                return self._leaf(value, ctx)
            if isinstance(value, (list, tuple)):
                return [self._leaf(v, ctx) for v in value]
        except _NotPlain:
            pass
        if self._typer is None:
            from typer._coercion import build_runtime_param

            self._typer = build_runtime_param(param.type_descriptor)
        return self._typer.coerce(value, param=param, ctx=ctx)


def _plain_leaf(descriptor) -> Callable | None:
    """The coercion of one value of a parameter PlainValues serves (None if it serves none)."""
    if descriptor is None or descriptor.file_annotation is not None or descriptor.is_path:
        return None
    info = descriptor.parameter_info
    if info.parser is not None or info.min is not None or info.max is not None:
        return None
    kind = descriptor.annotation
    if descriptor.is_list:
        (kind,) = typing.get_args(kind)
    elif typing.get_origin(kind) is not None:
        return None
    if isinstance(kind, type) and issubclass(kind, Enum):
        from typer._param_types import coerce_cli_choice

        choices, case_sensitive = tuple(kind), info.case_sensitive

        def choice(value, ctx):
            try:
                return coerce_cli_choice(value, choices=choices, case_sensitive=case_sensitive, ctx=ctx)
            except ValueError:
                raise _NotPlain from None
        return choice
    return {str: _plain_str, int: _plain_int, float: _plain_float, bool: _plain_bool}.get(kind)


def _plain_str(value, ctx):
    if type(value) is not str:
        raise _NotPlain
    return value


def _plain_int(value, ctx):
    if type(value) is int:
        return value
    if type(value) is str and _INTEGER.fullmatch(value):
        return int(value)
    raise _NotPlain


def _plain_float(value, ctx):
    if type(value) is float:
        return value
    if type(value) is int and abs(value) < 2**53:
        return float(value)
    if type(value) is str and _DECIMAL.fullmatch(value):
        number = float(value)
        if math.isfinite(number):
            return number
    raise _NotPlain


def _plain_bool(value, ctx):
    if type(value) is not bool:
        raise _NotPlain
    return value
