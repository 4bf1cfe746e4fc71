"""`hem calibrate`: tune LP parameters so the model matches measured dynamic-stiffness sweeps."""

from __future__ import annotations

from typing import List, Optional

import typer

from hem_cli.cli.common import (FormatOption, OutOption, PlotOption, UnitOption, check_outputs, command_line,
                                emit_set, stderr_console, warn)
from hem_cli.cli.protocol_options import (DirectionOption, DwellOption, DwellTimeOption, MeasureOption,
                                          StartOffsetOption)
from hem_cli.errors import NotTrustworthy
from hem_cli.io.protocol import Direction, ProtocolName
from hem_cli.steps.calibration import MAX_NFEV


def register(app: typer.Typer) -> None:
    app.command("calibrate")(calibrate_command)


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
    from hem_cli.cli.lp_input import load_model
    from hem_cli.steps.calibration import calibrate

    check_outputs({"-o/--out": out, "--plot": plot}, {"PARAMS": params, "--measured": measured}, in_place="PARAMS")
    step = calibrate(lambda: load_model(params)[0], measured=measured, free=free, bounds=bounds, linear=linear,
                     max_nfev=max_nfev, noise=noise, unit=unit, protocol=protocol, direction=direction, dwell=dwell,
                     dwell_time=dwell_time, measure=measure, start_offset=start_offset, command=command_line(ctx))
    result, _, pset = step.detail
    for w in step.quality.warnings:
        warn(w)
    render_report(result, stderr_console(), measured, pset)
    if plot:
        step.plot(plot)
    failure = "; ".join(step.quality.failures)
    if failure and not out:
        raise NotTrustworthy(failure, where="calibrate", hint="nothing written; give --out to keep where it stopped, "
                                                              "or raise --max-nfev / free fewer parameters")
    emit_set(step.params, out=out, fmt=fmt)
    if failure:
        raise NotTrustworthy(failure, where="calibrate", hint="written with the reason in provenance")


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
