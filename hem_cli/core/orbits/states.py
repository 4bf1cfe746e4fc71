"""The states a point of a sweep reports, and the thresholds that tell them apart.

`State` names them (str-valued: a state is its name, in arrays, CSV text and comparisons):
CENTRED and OFF_CENTRE a stable periodic orbit (the plate's mean offset at most, or above,
OFF_CENTRE_OFFSET = 0.02 of its gap), DRIFTING a test whose plate's mean position still moves,
NON_PERIODIC a motion that does not repeat, UNKNOWN where a marched test failed.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np

__all__ = ["State", "STATES", "PERIODIC_STATES", "OFF_CENTRE_OFFSET", "NEAR_CENTRE_OFFSET", "FREE_PLATE_DRIFT",
           "off_centre", "plain_states"]


class State(StrEnum):
    CENTRED = "centred"
    OFF_CENTRE = "off-centre"
    DRIFTING = "drifting"
    NON_PERIODIC = "non-periodic"
    UNKNOWN = "unknown"


STATES = tuple(s.value for s in State)  # in the order above
PERIODIC_STATES = (State.CENTRED, State.OFF_CENTRE)

OFF_CENTRE_OFFSET = 0.02  # |mean xd| / gap above which an orbit (or a test's reading) is off-centre
NEAR_CENTRE_OFFSET = 0.02  # |mean xd| / gap below which a marched test's first chunk ends near the centre
FREE_PLATE_DRIFT = 0.02  # drift of a free plate over a whole test, / gap, below which it counts as staying put


def off_centre(xdm, gap=1.0) -> np.ndarray:
    """OFF_CENTRE where |xdm| > OFF_CENTRE_OFFSET gap (xdm the plate's mean position [m] and gap
    its gap, or xdm the offset mean xd / gap and gap 1), else CENTRED (a str array)."""
    return np.where(np.abs(xdm) > OFF_CENTRE_OFFSET * gap, State.OFF_CENTRE, State.CENTRED)


def plain_states(states) -> np.ndarray:
    """The states as plain str in an object array (writers such as YAML's take str itself, not a
    subclass)."""
    return np.array([str(s) for s in states], dtype=object)
