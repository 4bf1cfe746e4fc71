"""The test protocol that `hem sweep` and `hem calibrate` share (their options turned into a
`core.stepped.Protocol`), and the sweep CSV's protocol line.

--protocol settled (default): the periodic state a long test settles to (`core.sweep`).
--protocol stepped: a stepped-sine rig test (`core.stepped`), with --direction, --dwell,
--dwell-time, --measure and --start-offset (refused with settled: they would be ignored).

A sweep CSV written with the stepped protocol starts with the comment line
    # protocol: stepped direction=up dwell=20 dwell_time=0s measure=5 start_offset=0
which `hem calibrate` reads back from a measured file (a rig's export may carry the same line).
"""

from __future__ import annotations

import re
from contextlib import contextmanager
from enum import Enum
from typing import Optional

from hem_cli.errors import InputError


class ProtocolName(str, Enum):
    settled = "settled"
    stepped = "stepped"


class Direction(str, Enum):
    up = "up"
    down = "down"


_LINE = re.compile(r"^#\s*protocol:\s*(\S+)(.*)$")


def protocol_of(name: ProtocolName, direction: Optional[Direction], dwell: Optional[int],
                dwell_time: Optional[str], measure: Optional[int], start_offset: Optional[float]):
    """The core Protocol for --protocol stepped (None for settled), from the options given."""
    from hem_cli.core.stepped import Protocol
    from hem_cli.units import parse_quantity

    given = {"--direction": direction, "--dwell": dwell, "--dwell-time": dwell_time, "--measure": measure,
             "--start-offset": start_offset}
    if name == ProtocolName.settled:
        extra = [k for k, v in given.items() if v is not None]
        if extra:
            raise InputError("only with --protocol stepped", where=extra[0],
                             hint="add --protocol stepped, or leave the option out")
        return None
    kw = {}
    if direction is not None:
        kw["direction"] = direction.value
    if dwell is not None:
        kw["dwell"] = dwell
    if measure is not None:
        kw["measure"] = measure
    if dwell_time is not None:
        kw["dwell_time"] = parse_quantity(dwell_time, "s", where="--dwell-time")
    if start_offset is not None:
        kw["start_offset"] = float(start_offset)
    if "dwell" not in kw and "measure" in kw:
        kw["dwell"] = max(Protocol.dwell, kw["measure"])
    return Protocol(**kw)


@contextmanager
def length_named_as_typed(rig, dwell: Optional[int], dwell_time: Optional[str], measure: Optional[int],
                          top_frequency: float, grid_option: str = "--points"):
    """Run a stepped test; when it would march more steps than the core allows (its error names
    --dwell), name the option that made it long, as the user typed it: --dwell-time where the time
    sets the dwell at the top frequency, --measure when the dwell follows it (no --dwell given),
    --dwell when given, else the grid (`grid_option`)."""
    try:
        yield
    except InputError as exc:
        if rig is None or exc.where != "--dwell" or not exc.what.startswith("the test would march"):
            raise
        if dwell_time is not None and rig.dwell_time * top_frequency > rig.dwell:
            option, hint = "--dwell-time", "a shorter --dwell-time, or fewer points"
        elif measure is not None and dwell is None:
            option, hint = "--measure", "fewer --measure cycles, or fewer points"
        elif dwell is not None:
            option, hint = "--dwell", "a shorter --dwell, or fewer points"
        else:
            option, hint = grid_option, "fewer points, or a shorter --dwell"
        raise InputError(exc.what, where=option, hint=hint) from None


def protocol_line(protocol) -> str:
    """The CSV comment line (without '# ') that states a stepped protocol."""
    return (f"protocol: stepped direction={protocol.direction} dwell={int(protocol.dwell)} "
            f"dwell_time={protocol.dwell_time:g}s measure={int(protocol.measure)} "
            f"start_offset={protocol.start_offset:g}")


def read_protocol_line(path: str):
    """The Protocol a CSV states in a leading '# protocol: ...' comment, or None (one such line at most)."""
    stated, seen = None, False
    with open(path, encoding="utf-8", errors="replace") as fh:
        for number, line in enumerate(fh, 1):
            if not line.startswith("#"):
                break
            m = _LINE.match(line.strip())
            if not m:
                continue
            where = f"{path}:{number}"
            if seen:
                raise InputError("a second protocol line; a file states one protocol", where=where)
            stated, seen = _protocol(m, where), True
    return stated


def _protocol(m, where: str):
    """The Protocol of one matched '# protocol:' line (None for settled)."""
    from hem_cli.core.stepped import Protocol
    from hem_cli.units import parse_quantity

    if m.group(1) == "settled":
        return None
    if m.group(1) != "stepped":
        raise InputError(f"protocol '{m.group(1)}' is not settled or stepped", where=where)
    kw = {}
    for item in m.group(2).split():
        key, sep, value = item.partition("=")
        if key in kw:
            raise InputError(f"'{key}=' is given twice", where=where)
        try:
            if key in ("dwell", "measure"):
                kw[key] = int(value)
            elif key == "dwell_time":
                kw[key] = parse_quantity(value, "s", where=where)
            elif key == "start_offset":
                kw[key] = float(value)
            elif key == "direction":
                kw[key] = value
            else:
                raise ValueError
        except ValueError:
            raise InputError(f"'{item}' is not one of direction=, dwell=, dwell_time=, measure=, "
                             "start_offset=", where=where) from None
    try:
        return Protocol(**kw)
    except InputError as exc:
        raise InputError(exc.what, where=where, hint=exc.hint) from None
