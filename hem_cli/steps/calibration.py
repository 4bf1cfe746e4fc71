"""The calibrate step: the freed LP parameters fitted to measured dynamic-stiffness sweeps (the
settled or the stepped protocol), merged into the set with the calibration's quality."""

from __future__ import annotations

from typing import List, Optional, Sequence

from hem_cli.errors import InputError
from hem_cli.io.protocol import Direction, ProtocolName, length_named_as_typed, protocol_of, read_protocol_line
from hem_cli.steps.result import StepResult, command_text, defaults_of, enum_value, finish, input_set, parse_units

MAX_NFEV = 100_000  # max_nfev: each evaluation is a sweep of the measured points
FLAGS = {"measured": "--measured", "free": "--free", "bounds": "--bounds", "linear": "--linear",
         "max_nfev": "--max-nfev", "noise": "--noise", "unit": "--unit", "protocol": "--protocol",
         "direction": "--direction", "dwell": "--dwell", "dwell_time": "--dwell-time", "measure": "--measure",
         "start_offset": "--start-offset"}


def calibrate(pset=None, *, measured: Sequence[str], free: Sequence[str], bounds: Sequence[str] | None = None,
              linear: bool = False, max_nfev: int | None = None, noise: str | None = None,
              unit: Sequence[str] | None = None, protocol: str | None = None, direction: str | None = None,
              dwell: int | None = None, dwell_time: str | None = None, measure: int | None = None,
              start_offset: float | None = None, command: str | None = None) -> StepResult:
    """`hem calibrate`: the parameters named in `free` (["Ii", "Ri1,Ap", ...]) fitted to the
    `measured` sweep CSVs, starting from `pset` (which must give a complete LP model); bounds:
    ["Ap=10cm^2:90cm^2", ...]; linear: the linearised closed form; noise: the data's noise floor
    "1.1%"; protocol "settled" or "stepped" with its options (default: the files' "# protocol:"
    line). A fit that did not converge, or whose residual stays above twice the noise floor, is a
    failed gate (`quality.failures`). detail: (result, data, the input set)."""
    from hem_cli.core.calibrate import FREE_KEYS, SteppedModel, calibrate as core_calibrate, combine
    from hem_cli.core.lp_model import validate_params
    from hem_cli.params import entry, lp_params, with_rubber_chain

    measured = list(measured)
    protocol = None if protocol is None else ProtocolName(enum_value(protocol))
    direction = None if direction is None else Direction(enum_value(direction))
    values = dict(measured=measured, free=list(free), bounds=list(bounds or []), linear=linear, max_nfev=max_nfev,
                  noise=noise, unit=list(unit or []), protocol=protocol, direction=direction, dwell=dwell,
                  dwell_time=dwell_time, measure=measure, start_offset=start_offset)
    command = command or command_text("calibrate", FLAGS, values, defaults_of(calibrate))
    names, noise_floor, sweeps, rig = _inputs(measured, free, max_nfev, noise, unit, linear, protocol, direction, dwell,
                                             dwell_time, measure, start_offset)
    pset = input_set(pset)
    model = lp_params(pset)
    validate_params(model)
    contact = model.decoupler.contact if model.decoupler is not None else "resistance"
    given_bounds = parse_bounds(bounds, contact)

    dropped = linear_drop_warning(model) if linear else None
    data = combine(sweeps)
    with length_named_as_typed(rig, dwell, dwell_time, measure, float(max(data.frequency)), "--measured"):
        result = core_calibrate(model, data, names, bounds=given_bounds, linear=linear, max_nfev=max_nfev,
                                noise=noise_floor, model=None if rig is None else SteppedModel(data, rig))
    failure = failure_of(result, data)
    warnings = ((dropped,) if dropped else ()) + tuple(result.warnings)
    updates = {FREE_KEYS[e.name]: entry(e.value, FREE_KEYS[e.name], stderr=e.stderr)
               for e in result.estimates if e.determined}

    def draw(path):
        from hem_cli.plots.calibrate import plot_calibration

        plot_calibration(result, data, path)

    return finish("calibrate", pset, with_rubber_chain(pset, updates), command=command, inputs=measured,
                  method=result.method, quality=quality_of(result), warnings=warnings,
                  failures=(failure,) if failure else (), detail=(result, data, pset), draw=draw,
                  freed=[e.name for e in result.estimates],
                  undetermined={e.name: e.reason for e in result.undetermined})


def _inputs(measured, free, max_nfev, noise, unit, linear, protocol, direction, dwell, dwell_time, measure,
            start_offset):
    """The inputs checked before the set is read: the freed names, the noise floor, the measured
    sweeps (at most a model sweep's points, no file twice) and the protocol of the fit."""
    from pathlib import Path

    from hem_cli.core.calibrate import free_name
    from hem_cli.io.sweep_csv import MAX_POINTS, read_measured, refuse_exact_copies
    from hem_cli.units import check_count

    names = split_list(free)
    for n in names:
        free_name(n)
    if max_nfev is not None:
        check_count(max_nfev, where="--max-nfev", hi=MAX_NFEV)
    noise_floor = parse_noise(noise)
    units = parse_units(unit)
    for path in measured:
        if path != "-" and not Path(path).exists():
            raise InputError("file not found", where=path, hint="check the path given to --measured")
    sweeps = [read_measured(path, units) for path in measured]
    rig = fit_protocol(measured, protocol, direction, dwell, dwell_time, measure, start_offset)
    if rig is not None and linear:
        raise InputError("the linear closed form has no test protocol", where="--linear",
                         hint="leave out --linear, or calibrate on the settled protocol")
    if sum(len(m.frequency) for m in sweeps) > MAX_POINTS:
        raise InputError(f"{sum(len(m.frequency) for m in sweeps)} measured points in all; at most {MAX_POINTS}, "
                         "as in one model sweep", where="--measured", hint="calibrate against fewer points")
    refuse_exact_copies(measured, sweeps)
    return names, noise_floor, sweeps, rig


def linear_drop_warning(model) -> str | None:
    """The warning `linear` gives when the set is not linear, naming what it drops."""
    dropped = linear_drops(model)
    if not dropped:
        return None
    listed = ", ".join(dropped[:-1]) + (" and " if len(dropped) > 1 else "") + dropped[-1]
    return (f"--linear drops {listed}: the result is the linearised model's, the same at every amplitude, "
            "not this mount's")


def linear_drops(model) -> list[str]:
    """The terms of `model` that the linear closed form leaves out (core.lp_model.closed_form_stiffness
    with force_linear: Ri2 = Rd2 = 0 and no contact at the decoupler's cage), each with its value."""
    dropped = [f"inertia_track.Ri2 = {model.Ri2:.4g} N*s^2/m^8"] if model.Ri2 else []
    d = model.decoupler
    if d is not None:
        if d.Rd2:
            dropped.append(f"decoupler.Rd2 = {d.Rd2:.4g} N*s^2/m^8")
        dropped.append(f"the decoupler's {d.contact} contact (the plate moves freely beyond its "
                       f"{d.gap * 1e3:.4g} mm gap)")
    return dropped


def failure_of(result, data) -> str | None:
    """Why a calibration is not trustworthy (exit 4), or None."""
    failure = None
    if not result.converged:
        stopped = ", ".join(f"{e.name}={e.value:.6g}" for e in result.estimates if e.determined)
        failure = (f"the calibration did not converge ({result.message}); stopped after {result.nfev} model "
                   f"evaluations at {stopped}, rms relative residual {100 * result.rms_rel:.3g} %")
    elif result.far_above_noise:
        worst = ", ".join(f"{f:.4g} Hz at {a * 1e3:g} mm ({100 * r:.3g} %)" for f, a, r in result.worst_points(data))
        failure = (f"local minimum or model error: rms residual {100 * result.rms_rel:.3g} % is "
                   f"{result.rms_rel / result.noise_floor:.2g}x the noise floor {100 * result.noise_floor:.3g} % "
                   f"({result.noise_floor_method}); worst points {worst}")
    if not any(e.determined for e in result.estimates):
        failure = "none of the freed parameters can be determined from the data: " + "; ".join(
            f"{e.name}: {e.reason}" for e in result.estimates)
    return failure


def split_list(values: List[str] | None) -> list[str]:
    """Repeatable options that also take comma-separated lists -> flat list of stripped items."""
    return [item.strip() for v in values or [] for item in str(v).split(",") if item.strip()]


def parse_bounds(values: List[str] | None, contact: str = "resistance") -> dict[str, tuple[float, float]]:
    """--bounds NAME=LO:HI (a unit on hi applies to a bare lo; either end may be empty) -> {short name:
    (lo, hi)} SI. A dimensional bound without a unit is refused: units are never guessed."""
    import math

    from hem_cli.core.calibrate import FREE_KEYS, free_name
    from hem_cli.params import E_UNIT, QUANTITY_KEYS
    from hem_cli.units import DIMENSIONLESS, parse_option, parse_option_range

    out: dict[str, tuple[float, float]] = {}
    for item in split_list(values):
        name, sep, rng = item.partition("=")
        if not sep or ":" not in rng:
            raise InputError(f"'{item}' is not NAME=LO:HI", where="--bounds", hint="e.g. --bounds Ap=10cm^2:90cm^2")
        try:
            short = free_name(name)
        except InputError as exc:
            raise InputError(exc.what, where="--bounds", hint=exc.hint) from None
        key = FREE_KEYS[short]
        unit = E_UNIT[contact] if key == "decoupler.E" else QUANTITY_KEYS[key]
        lo_s, hi_s = (s.strip() for s in rng.split(":", 1))
        rule = dict(where=f"--bounds {short}", sign="non-negative", example=f"{short}=LO:HI with units",
                    bare=DIMENSIONLESS if unit == DIMENSIONLESS else None)  # units are never guessed
        try:
            if lo_s and hi_s:
                lo, hi = parse_option_range(rng, unit, **rule)
            else:  # an open end: 0 below, no limit above
                lo = parse_option(lo_s, unit, **rule) if lo_s else 0.0
                hi = parse_option(hi_s, unit, **rule) if hi_s else math.inf
        except InputError as exc:
            if not exc.what.endswith("has no unit"):
                raise
            raise InputError(f"'{item}' has no unit", where="--bounds",
                             hint=f"write it with its unit, e.g. --bounds {short}="
                                  f"{lo_s and f'{lo_s} {unit}'}:{hi_s and f'{hi_s} {unit}'}") from None
        if not lo < hi:
            raise InputError(f"range '{rng}' is empty: lo must be below hi", where=rule["where"])
        out[short] = (lo, hi)
    return out


def fit_protocol(paths, name, *options):
    """The protocol of the fit: from the options if any is given, else the one the measured files
    state (they must agree), else None (settled)."""
    if name is not None or any(v is not None for v in options):
        return protocol_of(name or ProtocolName.stepped, *options)
    stated = {path: read_protocol_line(path) for path in paths}
    found = {p: v for p, v in stated.items() if v is not None}
    if found and (len(set(found.values())) > 1 or len(found) < len(paths)):
        raise InputError("the measured files state different protocols", where=", ".join(paths),
                         hint="calibrate files of one protocol together, or give --protocol")
    return next(iter(found.values()), None)


def parse_noise(text: Optional[str]) -> float | None:
    """--noise '1.1%' -> 0.011 (a percentage: a bare number could mean 1.1 or 110 %)."""
    if text is None:
        return None
    body = text.strip()
    if not body.endswith("%"):
        raise InputError(f"'{text}' needs a % sign", where="--noise", hint="e.g. --noise 1.1%")
    try:
        value = float(body[:-1]) / 100
    except ValueError:
        raise InputError(f"'{text}' is not a percentage", where="--noise", hint="e.g. --noise 1.1%") from None
    if not (value == value and 0 < value < 1):
        raise InputError(f"'{text}' must be between 0 and 100 %", where="--noise")
    return value


def quality_of(result) -> dict:
    def errs(errors):
        return {f"{e.amplitude * 1e3:g} mm": {"n": e.n, "kd_rel_mean": e.kd_rel_mean, "kd_rel_max": e.kd_rel_max,
                                             "phase_abs_mean_deg": e.phase_abs_mean, "phase_abs_max_deg": e.phase_abs_max}
                for e in errors}

    corr = [[None if x != x else round(float(x), 6) for x in row] for row in result.correlation]
    return {
        "n": result.n_points,
        "rms_rel_start": result.rms_rel_start,
        "rms_rel": result.rms_rel,
        "noise": result.noise,
        "noise_floor": result.noise_floor,
        "noise_floor_method": result.noise_floor_method,
        "cost_start": result.cost_start,
        "cost": result.cost,
        "nfev": result.nfev,
        "converged": result.converged,
        "message": result.message,
        "errors_before": errs(result.errors_before),
        "errors_after": errs(result.errors_after),
        "correlation": {"names": list(result.correlation_names), "matrix": corr},
    }


