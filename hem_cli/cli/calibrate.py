"""`hem calibrate`: tune LP parameters so the model matches measured dynamic-stiffness sweeps."""

from __future__ import annotations

from typing import List, Optional

import typer

from hem_cli.cli.common import (FormatOption, OutOption, PlotOption, UnitOption, check_outputs, command_line,
                                emit_set, existing_file, inputs_of, parse_units_option, stderr_console, warn)
from hem_cli.cli.protocol import (Direction, DirectionOption, DwellOption, DwellTimeOption, MeasureOption,
                                  ProtocolName, StartOffsetOption, length_named_as_typed, protocol_of,
                                  read_protocol_line)
from hem_cli.errors import InputError, NotTrustworthy


MAX_NFEV = 100_000  # --max-nfev: each evaluation is a sweep of the measured points


def register(app: typer.Typer) -> None:
    app.command("calibrate")(calibrate_command)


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


def calibrate_command(
    ctx: typer.Context,
    params: str = typer.Argument(..., help="Parameter set to start from and merge into (FILE, or - for stdin)."),
    measured: List[str] = typer.Option(..., "--measured", help="Measured sweep CSV (repeatable): frequency, amplitude, and K_dyn with loss_angle or K_storage with K_loss."),
    free: List[str] = typer.Option(..., "--free", help="Parameters to fit, comma-separated or repeated: Kr Br loss_factor C1 C2 Ap Ii Ri1 Ri2 Id Rd1 Rd2 Ad gap E gamma."),
    bounds: Optional[List[str]] = typer.Option(None, "--bounds", help="NAME=LO:HI with units, e.g. Ap=10cm^2:90cm^2 (repeatable or comma-separated); physics bounds always apply."),
    linear: bool = typer.Option(False, "--linear", help="Calibrate the linearised model (closed form: Ri2 and Rd2 set to 0, the decoupler's contact dropped, the plate free at every amplitude) instead of the nonlinear sweep; a warning names what the set loses."),
    max_nfev: Optional[int] = typer.Option(None, "--max-nfev", help=f"Cap on least-squares function evaluations (default 100 per free parameter; 1..{MAX_NFEV:,})."),
    noise: Optional[str] = typer.Option(None, "--noise", help="The data's noise floor, rms of |K_meas/K_true - 1| in %, e.g. 1.1% (default: estimated from the data)."),
    unit: Optional[List[str]] = UnitOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
    protocol: Optional[ProtocolName] = typer.Option(None, "--protocol", help="settled or stepped (default: the measured file's '# protocol:' line, else settled)."),
    direction: Optional[Direction] = DirectionOption,
    dwell: Optional[int] = DwellOption,
    dwell_time: Optional[str] = DwellTimeOption,
    measure: Optional[int] = MeasureOption,
    start_offset: Optional[float] = StartOffsetOption,
) -> None:
    """Fit the freed LP parameters to measured Kd / loss-angle sweeps (several amplitudes at once).

    Weighted nonlinear least squares on the complex stiffness, residuals (K_model - K_meas)/|K_meas|
    (real and imaginary parts), parameters log-scaled within physical bounds, starting from the
    values in the set. Reports the parameters before and after with standard errors and
    correlations, the parameters the data cannot determine (held at their start values, not
    written), residuals per amplitude and the error table before and after (on stderr). Measured
    frequencies must lie in 0.1 Hz .. 1 kHz. Exit 4 when the fit does not converge, or when its
    rms residual stays above twice the data's noise floor (a local minimum or a model error; the
    floor from repeated points, else from the scatter between neighbouring frequencies, or
    --noise): nothing is written then unless --out is given.

    The model is the test's protocol: --protocol settled (the state a long test settles to) or
    stepped (a stepped-sine test, with the options of hem sweep); a measured file may state its
    protocol in a comment line '# protocol: stepped direction=up dwell=20 ...', which is used when
    no protocol option is given.

    Example: hem calibrate mount.yaml --measured data/measured_sweep.csv --free Ii,Ri1,Ri2,Ap -o mount.yaml --plot cal.png

    Stepped: hem calibrate mount.yaml --measured data/measured_stepped.csv --free Ii,Ri1,C1,Ap -o mount.yaml
    """
    from hem_cli.cli.lp_input import linear_warning, load_model
    from hem_cli.cli.sweep_csv import MAX_POINTS, read_measured, refuse_exact_copies
    from hem_cli.core.calibrate import FREE_KEYS, SteppedModel, free_name, calibrate, combine
    from hem_cli.params import entry, merge, provenance_record
    from hem_cli.units import check_count

    check_outputs({"-o/--out": out, "--plot": plot}, {"PARAMS": params, "--measured": measured}, in_place="PARAMS")
    names = split_list(free)
    for n in names:
        free_name(n)
    if max_nfev is not None:
        check_count(max_nfev, where="--max-nfev", hi=MAX_NFEV)
    noise_floor = parse_noise(noise)
    units = parse_units_option(unit)
    for path in measured:
        existing_file(path, "--measured")
    sweeps = [read_measured(path, units) for path in measured]
    rig = fit_protocol(measured, protocol, direction, dwell, dwell_time, measure, start_offset)
    if rig is not None and linear:
        raise InputError("the linear closed form has no test protocol", where="--linear",
                         hint="leave out --linear, or calibrate on the settled protocol")
    if sum(len(m.frequency) for m in sweeps) > MAX_POINTS:
        raise InputError(f"{sum(len(m.frequency) for m in sweeps)} measured points in all; at most {MAX_POINTS}, "
                         "as in one model sweep", where="--measured", hint="calibrate against fewer points")
    refuse_exact_copies(measured, sweeps)
    pset, model = load_model(params)
    contact = model.decoupler.contact if model.decoupler is not None else "resistance"
    given_bounds = parse_bounds(bounds, contact)

    dropped = linear_warning(model) if linear else None
    data = combine(sweeps)
    with length_named_as_typed(rig, dwell, dwell_time, measure, float(max(data.frequency)), "--measured"):
        result = calibrate(model, data, names, bounds=given_bounds, linear=linear, max_nfev=max_nfev,
                           noise=noise_floor, model=None if rig is None else SteppedModel(data, rig))

    for w in ((dropped,) if dropped else ()) + tuple(result.warnings):
        warn(w)
    console = stderr_console()
    render_report(result, console, measured, pset)
    if plot:
        from hem_cli.plots.calibrate import plot_calibration

        plot_calibration(result, data, plot)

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
    record = provenance_record(
        command_line(ctx), inputs=inputs_of(*measured), method=result.method, quality=quality_of(result),
        warnings=((dropped,) if dropped else ()) + tuple(result.warnings) + ((failure,) if failure else ()),
        freed=[e.name for e in result.estimates],
        undetermined={e.name: e.reason for e in result.undetermined},
    )
    updates = {FREE_KEYS[e.name]: entry(e.value, FREE_KEYS[e.name], stderr=e.stderr)
               for e in result.estimates if e.determined}
    from hem_cli.params import with_rubber_chain

    merged = merge(pset, with_rubber_chain(pset, updates), record=record, record_prefix="calibrate")
    if failure and not out:
        raise NotTrustworthy(failure, where="calibrate", hint="nothing written; give --out to keep where it stopped, "
                                                              "or raise --max-nfev / free fewer parameters")
    emit_set(merged, out=out, fmt=fmt)
    if failure:
        raise NotTrustworthy(failure, where="calibrate", hint="written with the reason in provenance")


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


def render_report(result, console, measured_paths, pset=None) -> None:
    """The calibration's tables on `console`: each parameter before and after with its standard
    error, in the parameter's display unit (that of `hem params show`; decoupler.E by the contact
    law of `pset`), the correlations, and the residuals and errors per amplitude."""
    from rich.table import Table

    from hem_cli.cli.render import display_unit, errors_table, shown
    from hem_cli.core.calibrate import FREE_KEYS

    table = Table(title=f"calibration against {', '.join(measured_paths)}: {result.n_points} points, rms residual "
                        f"{100 * result.rms_rel_start:.3g} % -> {100 * result.rms_rel:.3g} %, {result.nfev} model evaluations",
                  title_justify="left")
    for column in ("parameter", "start", "calibrated", "stderr", "rel.", "status"):
        table.add_column(column, justify="right")
    for e in result.estimates:
        status = ("ok" + (" (at bound)" if e.at_bound else "")) if e.determined else "undetermined: held"
        unit = display_unit(FREE_KEYS[e.name], pset)
        suffix = "" if unit in ("1", "") else f" {unit}"
        se = "-" if e.stderr != e.stderr else f"{shown(e.stderr, unit, 3)}{suffix}"
        rel = "-" if e.stderr != e.stderr else f"{100 * e.rel_stderr:.3g} %"
        table.add_row(e.name, f"{shown(e.start, unit, 6)}{suffix}", f"{shown(e.value, unit, 6)}{suffix}", se, rel,
                      status)
    console.print(table)
    for e in result.undetermined:
        console.print(f"{e.name} cannot be determined: {e.reason}")
    if len(result.correlation_names) > 1:
        corr = Table(title="correlation of the determined parameters", title_justify="left")
        corr.add_column("")
        for n in result.correlation_names:
            corr.add_column(n, justify="right")
        for n, row in zip(result.correlation_names, result.correlation):
            corr.add_row(n, *[f"{x:+.3f}" for x in row])
        console.print(corr)
    res = Table(title="residuals |K_model - K_meas| / |K_meas| per amplitude", title_justify="left")
    for column in ("amplitude", "n", "rms before", "rms after", "max after"):
        res.add_column(column, justify="right")
    for r in result.residuals:
        res.add_row(f"{r.amplitude * 1e3:g} mm", str(r.n), f"{100 * r.rms_before:.3g} %", f"{100 * r.rms_after:.3g} %",
                    f"{100 * r.max_after:.3g} %")
    console.print(res)
    console.print(errors_table(result.errors_before, "errors before calibration"))
    console.print(errors_table(result.errors_after, "errors after calibration"))
