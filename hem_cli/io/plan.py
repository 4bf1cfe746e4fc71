"""The pipeline plan: a config file (schema hem.pipeline/1) read into a `Plan`, checked before
anything runs.

A config names the steps in order, each with the options of its command (same names, without the
leading dashes; positional arguments under the argument's name), the sweep plan and, optionally,
design targets:

    pipeline: hem.pipeline/1
    params: example-mount-base.yaml          # optional starting set (paths relative to this file)
    steps:
      - fit-ogden: {uniaxial: ../data/treloar1944_uniaxial.csv, terms: 3}
      - stiffness: {data: ../data/spring_fd.csv, loss-angle: 4deg, at-frequency: 10Hz}
      - identify inertia-track: {records: [../data/track_level1.csv, ../data/track_level2.csv]}
    sweeps:
      - {freq: "1:50", points: 50, amplitude: 1mm}
    spec: example-spec.yaml                  # or an inline {targets: ...}
    drawing: example-design-mount.yaml       # optional: the set of the mount as drawn (the LP set a
                                             # design pipeline of `fe` steps wrote); report.md holds
                                             # the plan's set against it, parameter by parameter

A step's options are those of the command that runs it, so they are checked against that
command's parameters (`commands`: the command tree, given by `hem_cli.cli.pipeline`); the sweeps
take the grid options of `hem sweep` (SWEEP_COMMAND, held against the command by a test).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from hem_cli.errors import InputError
from hem_cli.suggest import did_you_mean

SCHEMA = "hem.pipeline/1"
TOP_KEYS = ("pipeline", "params", "drawing", "steps", "sweeps", "spec")
STEP_COMMANDS = ("fit-ogden", "stiffness", "chamber", "identify inertia-track", "identify decoupler", "calibrate",
                 "fe stiffness", "fe chamber", "fe track", "fe decoupler")
PATH_OPTIONS = {"uniaxial", "biaxial", "shear", "pv", "piston", "lower_pv", "measured", "geometry"}
SWEEP_KEYS = ("freq", "points", "spacing", "amplitude", "linear")


@dataclass(frozen=True)
class Option:
    """An option of a command as a plan reads it: the attributes of a Click option of the same names."""

    name: str
    opts: tuple[str, ...]
    multiple: bool = False
    is_flag: bool = False
    param_type_name: str = "option"


@dataclass(frozen=True)
class Command:
    params: tuple[Option, ...]


# the options of `hem sweep` that a config's sweeps take (SWEEP_KEYS)
SWEEP_COMMAND = Command((Option("freq", ("--freq",)), Option("points", ("--points",)),
                         Option("spacing", ("--spacing",)), Option("amplitude", ("--amplitude",), multiple=True),
                         Option("linear", ("--linear",), is_flag=True)))


@dataclass(frozen=True)
class Step:
    command: str  # e.g. "identify inertia-track"
    argv: tuple[str, ...] | None  # the command's own arguments (no --params/-o/--plot); None: not
    # checked against the command (a plan read without `commands`)
    plot: bool


@dataclass(frozen=True)
class Plan:
    source: str
    base: str | None
    steps: tuple[Step, ...]
    sweeps: tuple[tuple[str, ...], ...]  # argv of each `hem sweep` after the parameter file
    spec: object | None  # list of core.spec.Target
    spec_source: str | None
    drawing: str | None = None  # the parameter set of the mount as drawn (path relative to the cwd)


def _find(group, words: list[str]):
    command = group
    for word in words:
        command = command.commands[word]
    return command


def _relative(base_dir: Path, value) -> str:
    """A config path (relative to the config file) as a path relative to the working directory."""
    path = Path(str(value))
    if not path.is_absolute():
        path = base_dir / path
    return os.path.relpath(path)


def load_plan(config: str, commands=None) -> Plan:
    """The plan of a config file, checked before anything runs: its YAML (`yamlio`: UTF-8, no
    duplicate keys or aliases, a mapping), schema, keys, steps and their options (each given once).

    commands : the command tree (a Click group: `.commands`, each command's `.params`) the steps'
    options are checked against, and made into their command lines (Step.argv). Without it
    (a study reads only a plan's sweeps and spec) each step is checked for its form and name only."""
    from hem_cli.yamlio import check_schema, read_mapping, read_text

    data, lines = read_mapping(read_text(config, "pipeline config"), config, "pipeline config",
                               f"with pipeline: {SCHEMA} and steps:")

    def where(key: str) -> str:
        return f"{config}:{lines[key]}" if key in lines else config

    for key in data:
        if key not in TOP_KEYS:
            raise InputError(f"{key}: unknown key", where=where(str(key)), hint=_hint(str(key), TOP_KEYS))
    check_schema(data.get("pipeline", SCHEMA), SCHEMA, key="pipeline", where=where("pipeline"))
    base_dir = Path(config).resolve().parent
    base = _relative(base_dir, data["params"]) if data.get("params") else None
    drawing = _relative(base_dir, data["drawing"]) if data.get("drawing") else None
    if drawing is not None:
        from hem_cli.params import load_params

        load_params(drawing)  # a drawn set that does not load is refused before anything runs
    for key in ("steps", "sweeps"):
        if data.get(key) is not None and not isinstance(data[key], list):
            raise InputError(f"{key}: must be a list ('- ...' items)", where=where(key))
    steps = tuple(_plan_step(i, item, commands, base_dir, where(f"steps[{i}]"))
                  for i, item in enumerate(data.get("steps") or [], start=1))
    sweeps = tuple(_plan_sweep(i, entry, base_dir, where(f"sweeps[{i}]"))
                   for i, entry in enumerate(data.get("sweeps") or [], start=1))
    spec, spec_source = _plan_spec(data.get("spec"), config, lines, base_dir)
    return Plan(config, base, steps, sweeps, spec, spec_source, drawing)


def _plan_step(i: int, item, commands, base_dir: Path, at: str) -> Step:
    """The config's i-th step (`at`: its place in the file): one mapping `command: {options}` of
    a step command, its options checked against the command where `commands` is given."""
    if not isinstance(item, dict) or len(item) != 1:
        raise InputError(f"steps[{i}]: each step is one mapping 'command: {{options}}'", where=at)
    (name, options), = item.items()
    name = str(name)
    if name not in STEP_COMMANDS:
        raise InputError(f"steps[{i}]: unknown step '{name}'", where=at, hint=_hint(name, STEP_COMMANDS))
    if commands is None:
        if not isinstance(options or {}, dict):
            raise InputError("options must be a mapping", where=f"{at} steps[{i}] ({name})")
        return Step(name, None, False)
    try:
        command = _find(commands, name.split())
    except KeyError:
        raise InputError(f"steps[{i}]: '{name}' is not available in this installation",
                         where=at, hint="the fe steps need pip install 'hem-cli[fe]'") from None
    return _step(name, command, options or {}, base_dir, f"{at} steps[{i}] ({name})")


def _plan_sweep(i: int, entry, base_dir: Path, at: str) -> tuple[str, ...]:
    """The `hem sweep` arguments of the config's i-th sweep (a mapping of SWEEP_KEYS)."""
    if not isinstance(entry, dict):
        raise InputError(f"sweeps[{i}]: must be a mapping (freq, points, amplitude, ...)", where=at)
    for key in entry:
        if key not in SWEEP_KEYS:
            raise InputError(f"sweeps[{i}].{key}: unknown key", where=at, hint=_hint(str(key), SWEEP_KEYS))
    return _step("sweep", SWEEP_COMMAND, entry, base_dir, f"{at} sweeps[{i}]").argv


def _plan_spec(spec, config: str, lines, base_dir: Path) -> tuple[object | None, str | None]:
    """(targets, where they come from) of the config's spec: a spec file's path (relative to the
    config) or an inline spec, whose keys' lines are those of the config under spec.; (None, None)
    without one."""
    if spec is None:
        return None, None
    from hem_cli.io.targets import load_spec, parse_spec

    if isinstance(spec, str):
        source = _relative(base_dir, spec)
        return load_spec(source), source
    return parse_spec(spec, config, {k[5:]: n for k, n in lines.items() if k.startswith("spec.")}), f"{config} (spec:)"


def _hint(name: str, valid) -> str:
    return did_you_mean(name, valid, cutoff=0.5, otherwise="one of: " + ", ".join(valid))


RESERVED_OPTIONS = {"params", "out", "plot", "format", "help"}  # the pipeline gives these itself


def _step(name: str, command, options: dict, base_dir: Path, where: str) -> Step:
    """argv for a command from config options, checked against the command's own parameters."""
    if not isinstance(options, dict):
        raise InputError("options must be a mapping", where=where)
    arguments = [p for p in command.params if getattr(p, "param_type_name", "") == "argument"]
    by_name = _options_by_name(command)
    argv = _argument_argv(name, arguments, options, base_dir, where)
    argument_names = [a.name for a in arguments]
    known = argument_names + [k for k in by_name if k not in RESERVED_OPTIONS]
    given: dict[str, str] = {}  # option -> the key that gave it (loss-angle and loss_angle are one option)
    for key, value in options.items():
        key = str(key)
        if key in argument_names:
            continue
        option_key = key.replace("_", "-")
        if option_key in RESERVED_OPTIONS or option_key not in by_name:
            raise InputError(f"'{key}' is not an option of hem {name}", where=where, hint=_hint(key, known))
        if option_key in given:
            raise InputError(f"'{key}' and '{given[option_key]}' are the same option --{option_key}", where=where,
                             hint="give each option once")
        given[option_key] = key
        argv += _option_argv(name, key, value, by_name[option_key], f"--{option_key}", base_dir, where)
    has_plot = any("--plot" in p.opts for p in command.params if getattr(p, "param_type_name", "") == "option")
    return Step(name, tuple(argv), has_plot)


def _options_by_name(command) -> dict:
    """The command's options by their long name without the dashes."""
    return {opt[2:]: p for p in command.params if getattr(p, "param_type_name", "") == "option"
            for opt in p.opts if opt.startswith("--")}


def _argument_argv(name: str, arguments, options: dict, base_dir: Path, where: str) -> list[str]:
    """The command's positional arguments from the options of their names (paths made relative to
    the working directory, except a sweep's); a required one missing is refused."""
    argv: list[str] = []
    for p in arguments:
        key = p.name
        if key in options:
            values = options[key] if isinstance(options[key], list) else [options[key]]
            argv += [_relative(base_dir, v) if name != "sweep" else str(v) for v in values]
        elif p.required and name != "sweep":
            raise InputError(f"needs {key}", where=where, hint=f"add {key}: FILE to the step")
    return argv


def _option_argv(name: str, key: str, value, p, flag: str, base_dir: Path, where: str) -> list[str]:
    """The command line words of one option `flag` given `value` by the config's `key`: a flag's
    name when true, else the flag and each value (a list only for a repeatable option; a path
    option's values made relative to the working directory)."""
    if isinstance(value, list) and not getattr(p, "multiple", False):
        raise InputError(f"'{key}' takes one value, not a list", where=where,
                         hint=f"hem {name} {flag} is not repeatable")
    if getattr(p, "is_flag", False):
        if not isinstance(value, bool):
            raise InputError(f"'{key}' is a flag: true or false, not '{value}'", where=where)
        return [flag] if value else []
    argv: list[str] = []
    for v in value if isinstance(value, list) else [value]:
        argv += [flag, _relative(base_dir, v) if p.name in PATH_OPTIONS else str(v)]
    return argv
