"""The one check every reader of a named input file makes before opening it.

A FIFO, a device or a socket is refused at once: opening a FIFO that has no writer waits forever,
and hem's readers want a file they can size (and, for CSVs, read twice). Standard input is read
through `-`, never through a path.
"""

from __future__ import annotations

import os
import stat

from hem_cli.errors import InputError


def regular_file(path: str, what: str, *, why: str = "") -> os.stat_result:
    """os.stat of the `what` ("CSV file", "parameter set", ...) at `path`, refused (InputError naming
    the path) when it is missing, a directory, or not a regular file; `why` says why a regular
    file is needed (appended to that message). Other OSErrors (permission denied) propagate."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"{what} not found", where=str(path)) from None
    except ValueError:  # a NUL in the path
        raise InputError(f"is not a valid path for a {what}", where=repr(str(path))) from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(f"is a directory, not a {what}", where=str(path))
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"is not a regular file (a pipe or a device){why or f': hem reads a {what} from a file'}",
                         where=str(path), hint="write it to a file first")
    return info
