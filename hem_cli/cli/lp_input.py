"""The LP model a command runs, from its parameter set: loaded and validated, and what
`--linear` leaves out of it. Used by `hem sweep`, `hem simulate` and `hem calibrate`."""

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


def linear_drops(model) -> list[str]:
    """The terms of `model` that --linear leaves out (core.lp_model.closed_form_stiffness with
    force_linear: Ri2 = Rd2 = 0 and no contact at the decoupler's cage), each with its value."""
    dropped = [f"inertia_track.Ri2 = {model.Ri2:.4g} N*s^2/m^8"] if model.Ri2 else []
    d = model.decoupler
    if d is not None:
        if d.Rd2:
            dropped.append(f"decoupler.Rd2 = {d.Rd2:.4g} N*s^2/m^8")
        dropped.append(f"the decoupler's {d.contact} contact (the plate moves freely beyond its "
                       f"{d.gap * 1e3:.4g} mm gap)")
    return dropped


def linear_warning(model) -> str | None:
    """The warning --linear gives when the set is not linear, naming what it drops."""
    dropped = linear_drops(model)
    if not dropped:
        return None
    listed = ", ".join(dropped[:-1]) + (" and " if len(dropped) > 1 else "") + dropped[-1]
    return (f"--linear drops {listed}: the result is the linearised model's, the same at every amplitude, "
            "not this mount's")
