"""The LP model a command runs, from its parameter set: loaded and validated, and what
`--linear` leaves out of it (`steps.calibration.linear_drop_warning`). Used by `hem sweep`, `hem simulate` and `hem calibrate`."""

from __future__ import annotations

from hem_cli.cli.common import read_input_set


def mount_name(pset, path: str) -> str:
    """The mount's name for titles: the set's mount.name, else the file's name."""
    from pathlib import Path

    name = pset.text.get("mount.name")
    return str(name) if name else Path(str(path)).name


def load_model(path: str):
    from hem_cli.params import lp_params
    from hem_cli.core.lp_model import validate_params

    pset = read_input_set(path)
    params = lp_params(pset)
    validate_params(params, source=path)
    return pset, params
