"""The words of a `hem sweep` command line that give its grid (--freq, --points, --spacing,
--amplitude, --amplitude-points, --linear), read as that command reads them: what a pipeline's
sweeps (`io.plan`) and a study's (`study.file`) write for each of their `sweeps:` entries."""

from __future__ import annotations

import re

from hem_cli.errors import InputError
from hem_cli.io.sweep_grid import Spacing

# the grid options of `hem sweep` and their defaults (the command's own: a test holds them together)
GRID_DEFAULTS = {"freq": "1:200", "points": 100, "spacing": Spacing.log, "amplitude": None, "amplitude_points": 10,
                 "linear": False}
_WHOLE_NUMBER = re.compile(r"[+-]?[0-9]+(_[0-9]+)*(\.0+)?")


def grid_options(argv) -> dict:
    """The grid options (GRID_DEFAULTS' keys) from the words of a `hem sweep` command line that
    gives only those (--freq, --points, --spacing, --amplitude (repeatable), --amplitude-points,
    --linear), read as that command reads them: a repeated option's last value wins, a value of
    the wrong type is refused in the words the command uses (InputError without `where`)."""
    words = list(argv)
    given: dict[str, list[str]] = {}
    options = {"--" + k.replace("_", "-"): k for k in GRID_DEFAULTS}
    while words:
        word = words.pop(0)
        key = options.get(word)
        if key is None:
            raise InputError(f"No such option: {word}")
        if key == "linear":
            given.setdefault(key, []).append("true")
            continue
        if not words:
            raise InputError(f"Option '{word}' requires an argument.")
        given.setdefault(key, []).append(words.pop(0))
    out = dict(GRID_DEFAULTS)
    for key, values in given.items():  # converted in the order first given, as the command does
        value = values[-1]
        if key == "linear":
            out[key] = True
        elif key == "amplitude":
            out[key] = values
        elif key == "spacing":
            if value not in Spacing._value2member_map_:
                raise InputError(f"Value error, {value!r} is not one of "
                                 f"{', '.join(repr(s.value) for s in Spacing)}.")
            out[key] = Spacing(value)
        elif key in ("points", "amplitude_points"):
            if not _WHOLE_NUMBER.fullmatch(value.strip()):
                raise InputError("Input should be a valid integer, unable to parse string as an integer")
            out[key] = int(value.strip().split(".")[0])
        else:
            out[key] = value
    return out
