"""What the readers of a study file's blocks share (`study.file`, `study.file_design`,
`study.file_drawings`): the hint for an unknown key, a whole number in a range, and a path
relative to the study file."""

from __future__ import annotations

import os
from pathlib import Path

from hem_cli.errors import InputError
from hem_cli.suggest import did_you_mean


def key_hint(name, valid) -> str:
    """"did you mean 'X'?" for an unknown key, else the valid keys."""
    return did_you_mean(str(name), list(valid), cutoff=0.5, otherwise="one of: " + ", ".join(valid))


def whole_number(raw, key: str, where, lo: int, hi: int) -> int:
    """`raw` as a whole number in lo..hi (a bool is not one); `key` names it in the error."""
    if isinstance(raw, bool) or not isinstance(raw, int):
        raise InputError(f"{key}: '{raw}' is not a whole number", where=where)
    if not lo <= raw <= hi:
        raise InputError(f"{key}: {raw} is outside {lo}..{hi:,}", where=where)
    return raw


def relative_path(folder: Path, value) -> str:
    """A path the study file names (relative to its `folder`, or absolute), relative to the
    working folder."""
    p = Path(str(value))
    return os.path.relpath(p if p.is_absolute() else folder / p)
