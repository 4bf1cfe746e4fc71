"""The LP model a command runs, from its parameter set: loaded and validated (`load_model`), with
its operating conditions as a `core.mount.Mount` (`load_mount`). Used by `hem sweep`, `hem
simulate`, `hem calibrate` and `hem export`; what `--linear` leaves out of it is
`steps.calibration.linear_drop_warning`."""

from __future__ import annotations

from hem_cli.cli.common import read_input_set


def mount_name(pset, path: str) -> str:
    """The mount's name for titles: the set's mount.name, else the file's name."""
    from pathlib import Path

    name = pset.text.get("mount.name")
    return str(name) if name else Path(str(path)).name


def load_model(path: str):
    """(the set at `path`, its `LPParams`), validated (errors name `path`)."""
    from hem_cli.params import lp_params
    from hem_cli.core.lp_model import validate_params

    pset = read_input_set(path)
    params = lp_params(pset)
    validate_params(params, source=path)
    return pset, params


def load_mount(path: str):
    """(the set at `path`, its `Mount`): the validated LP parameters (`load_model`) with the set's
    operating conditions (`mount_of_model`)."""
    pset, params = load_model(path)
    return pset, mount_of_model(pset, params)


def mount_of_model(pset, params):
    """The `core.mount.Mount` of the LP parameters `params` of `pset`: with the static pressure
    under the set's mount.preload and the fluid's vapour pressure (`params.cavitation_conditions`)."""
    from hem_cli.core.mount import Mount
    from hem_cli.params import cavitation_conditions

    return Mount(params, *cavitation_conditions(pset))
