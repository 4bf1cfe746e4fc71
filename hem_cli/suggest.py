"""The "did you mean" hint of an unknown name (a key, a command, a parameter), in one form.

`closest` is the nearest of the valid names by difflib's similarity ratio (None below `cutoff`,
0..1); `did_you_mean` words it as a hint: "did you mean 'chamber.C1'?".
"""

from __future__ import annotations

from typing import Iterable


def closest(name: str, valid: Iterable[str], *, cutoff: float = 0.6) -> str | None:
    """The valid name most like `name` (similarity ratio at least `cutoff`), or None."""
    import difflib

    close = difflib.get_close_matches(str(name), list(valid), n=1, cutoff=cutoff)
    return close[0] if close else None


def suggestion(name: str | None) -> str | None:
    """"did you mean 'NAME'?", or None without a name."""
    return f"did you mean '{name}'?" if name else None


def did_you_mean(name: str, valid: Iterable[str], *, cutoff: float = 0.6, otherwise: str | None = None) -> str | None:
    """The hint for an unknown `name`: "did you mean 'X'?" with X the closest valid name, else
    `otherwise`."""
    return suggestion(closest(name, valid, cutoff=cutoff)) or otherwise
