"""`hem sweep` and `hem simulate`: the LP model's dynamic stiffness and time histories."""

from __future__ import annotations

import sys
from enum import Enum
from typing import List, Optional

import typer

from hem_cli.cli.common import PlotOption, check_outputs, read_input_set, warn
from hem_cli.cli.protocol import (Direction, DirectionOption, DwellOption, DwellTimeOption, MeasureOption,
                                  ProtocolName, ProtocolOption, StartOffsetOption, protocol_line, protocol_of)
from hem_cli.errors import InputError, NotTrustworthy

SWEEP_COLUMNS = ("frequency [Hz]", "amplitude [mm]", "K_storage [N/mm]", "K_loss [N/mm]", "K_dyn [N/mm]",
                 "loss_angle [deg]", "distortion [-]", "residual [-]", "decoupler_offset [-]", "centred_unstable", "state", "converged")
MAX_POINTS = 20000  # points (frequencies x amplitudes) in one sweep: its work arrays grow with it
HISTORY_COLUMNS = ("time [s]", "x [mm]", "F [N]", "P1 [kPa]", "P2 [kPa]", "Qi [cm^3/s]", "Qd [cm^3/s]", "xd [mm]")


class Spacing(str, Enum):
    log = "log"
    linear = "linear"


class TableFormat(str, Enum):
    auto = "auto"
    table = "table"
    csv = "csv"
    json = "json"


def register(app: typer.Typer) -> None:
    app.command("sweep")(sweep_command)
    app.command("simulate")(simulate_command)


def parse_frequencies(text: str, points: int, spacing: Spacing):
    """'1:200' (with --points, --spacing) or '5,10,20' -> array [Hz]; units allowed ('1Hz:200Hz')."""
    import numpy as np

    from hem_cli.units import parse_quantity, parse_range

    if ":" in text:
        lo, hi = parse_range(text, "Hz", where="--freq")
        if lo <= 0:
            raise InputError(f"'{text}': frequencies must be positive", where="--freq")
        if points < 1:
            raise InputError(f"{points}: need at least one point", where="--points")
        if points == 1:
            return np.array([lo])
        return np.geomspace(lo, hi, points) if spacing == Spacing.log else np.linspace(lo, hi, points)
    try:
        values = np.array([parse_quantity(v, "Hz", where="--freq") for v in text.split(",") if v.strip()])
    except InputError as exc:
        raise InputError(f"'{text}' is not lo:hi or a list f1,f2,...: {exc.what}", where="--freq") from None
    if values.size == 0 or np.any(values <= 0):
        raise InputError(f"'{text}': frequencies must be positive", where="--freq")
    return values


def parse_amplitudes(values: List[str], points: int = 10):
    """Peak amplitudes X of x = X sin(wt) -> array [m]: each a value with a unit ('1mm', '0.1 mm')
    or a range lo:hi with a unit ('0.05:2mm'), `points` log-spaced values from lo to hi."""
    import numpy as np

    from hem_cli.units import parse_quantity, parse_range

    out = []
    for text in values:
        if _is_bare_number(text) or (":" in text and _is_bare_number(text.split(":")[-1])):
            raise InputError(f"'{text}' has no unit", where="--amplitude",
                             hint="write e.g. --amplitude 1mm or --amplitude 0.05:2mm")
        if ":" in text:
            lo, hi = parse_range(text, "m", where="--amplitude")
            if lo <= 0:
                raise InputError(f"'{text}': amplitudes must be positive", where="--amplitude")
            if points < 2:
                raise InputError(f"{points}: an amplitude range needs at least 2 points", where="--amplitude-points")
            out.extend(np.geomspace(lo, hi, points))
        else:
            out.append(parse_quantity(text, "m", where="--amplitude"))
    amps = np.array(out)
    if np.any(amps <= 0):
        raise InputError("amplitudes must be positive (the peak X of x = X sin wt)", where="--amplitude")
    return amps


def _is_bare_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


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


def sweep_rows(result) -> list[tuple]:
    """Rows of the sweep CSV in its display units (SWEEP_COLUMNS)."""
    rows = []
    for i in range(len(result.frequency)):
        rows.append((result.frequency[i], result.amplitude[i] * 1e3, result.K_storage[i] / 1e3, result.K_loss[i] / 1e3,
                     result.K_dyn[i] / 1e3, result.loss_angle[i], result.distortion[i], result.residual[i],
                     result.decoupler_offset[i], bool(result.centred_unstable[i]), str(result.state[i]),
                     bool(result.converged[i])))
    return rows


def sweep_csv(result, header: str | None = None) -> str:
    lines = [f"# {header}"] if header else []
    lines.append(",".join(SWEEP_COLUMNS))
    for row in sweep_rows(result):
        *numbers, unstable, state, converged = row
        lines.append(",".join(f"{v:.10g}" for v in numbers) + f",{str(unstable).lower()},{state},{str(converged).lower()}")
    return "\n".join(lines) + "\n"


def read_measured(path: str, units: dict | None = None):
    from hem_cli.core.compare import measured_sweep
    from hem_cli.tables import read_table

    table = read_table(path, units=units)
    _, frequency = table.require("frequency")
    _, amplitude = table.require("amplitude")
    if table.has("K_dyn") and table.has("loss_angle"):
        return measured_sweep(frequency, amplitude, K_dyn=table.get("K_dyn"), loss_angle=table.get("loss_angle"), source=path)
    if table.has("K_storage") and table.has("K_loss"):
        return measured_sweep(frequency, amplitude, K_storage=table.get("K_storage"), K_loss=table.get("K_loss"), source=path)
    raise InputError("needs K_dyn and loss_angle columns, or K_storage and K_loss", where=f"{path}:{table.header_line}",
                     hint="headers like 'K_dyn [N/mm]', 'loss_angle [deg]'")


def errors_table(errors, title: str):
    from rich.table import Table

    table = Table(title=title, title_justify="left")
    for column in ("amplitude [mm]", "n", "Kd error mean", "Kd error max", "loss angle error mean", "max"):
        table.add_column(column, justify="right")
    for e in errors:
        table.add_row(f"{e.amplitude * 1e3:g}", str(e.n), f"{100 * e.kd_rel_mean:.2f}%", f"{100 * e.kd_rel_max:.2f}%",
                      f"{e.phase_abs_mean:.2f} deg", f"{e.phase_abs_max:.2f} deg")
    return table


def write_text_result(text: str, out: Optional[str]) -> None:
    if out:
        from hem_cli.params import write_atomic

        write_atomic(out, text)
    else:
        sys.stdout.write(text)


def unconverged_error(result) -> NotTrustworthy | None:
    import numpy as np

    bad = np.flatnonzero(~np.asarray(result.converged, bool))
    if bad.size == 0:
        return None
    named = ", ".join(f"{result.frequency[i]:.4g} Hz at {result.amplitude[i] * 1e3:g} mm" for i in bad[:8])
    more = f" and {bad.size - 8} more" if bad.size > 8 else ""
    return NotTrustworthy(f"{bad.size} points did not converge: {named}{more}", where="sweep",
                          hint="their residual column says how far from periodic they are")


def sweep_command(
    params: str = typer.Argument(..., help="Parameter set (FILE, or - for stdin)."),
    freq: str = typer.Option("1:200", "--freq", help="Frequencies: lo:hi (with --points, --spacing) or a list 5,10,20 [Hz]."),
    points: int = typer.Option(100, "--points", help="Number of frequencies for a lo:hi range."),
    spacing: Spacing = typer.Option(Spacing.log, "--spacing", help="Spacing of a lo:hi range."),
    amplitude: Optional[List[str]] = typer.Option(None, "--amplitude", help="Peak amplitude X of x = X sin(wt), with unit, or a range lo:hi (log-spaced, --amplitude-points); repeatable; default 1mm and 0.1mm."),
    amplitude_points: int = typer.Option(10, "--amplitude-points", help="Number of amplitudes for a lo:hi amplitude range."),
    linear: bool = typer.Option(False, "--linear", help="Closed form of the linear model (needs Ri2 = Rd2 = 0 and no contact)."),
    measured: Optional[str] = typer.Option(None, "--measured", help="Measured sweep CSV to compare with (same columns)."),
    out: Optional[str] = typer.Option(None, "-o", "--out", help="Write the sweep CSV here (atomically); default stdout."),
    fmt: TableFormat = typer.Option(TableFormat.auto, "--format", help="auto: a table on a terminal, CSV otherwise."),
    plot: Optional[str] = PlotOption,
    protocol: ProtocolName = ProtocolOption,
    direction: Optional[Direction] = DirectionOption,
    dwell: Optional[int] = DwellOption,
    dwell_time: Optional[str] = DwellTimeOption,
    measure: Optional[int] = MeasureOption,
    start_offset: Optional[float] = StartOffsetOption,
) -> None:
    """Dynamic stiffness Kd and loss angle over frequency and amplitude (periodic steady state).

    K* = F1/X1 from the first harmonics of force and displacement over whole steady cycles;
    Kd = |K*|, loss angle = atan2(Im K*, Re K*) in degrees. The state a long test settles to is
    reported: the columns state (centred, off-centre, drifting, non-periodic), decoupler_offset
    (mean xd / gap) and converged say what each point is; where no stable periodic state exists,
    the reading of a marched test.
    --protocol stepped instead marches a stepped-sine rig test: from rest, each step dwelling
    --dwell cycles (or --dwell-time) and carrying its state to the next, K* over the last
    --measure cycles; one test per amplitude (per frequency for an amplitude sweep).
    --plot draws Kd and the loss angle over frequency, over amplitude (one frequency, or fewer
    frequencies than amplitudes), or as a frequency x amplitude map (3 or more of each).

    Example: hem sweep mount.yaml --freq 1:50 --points 60 --amplitude 1mm --amplitude 0.1mm -o sweep.csv --plot sweep.png

    Amplitude sweep and map: hem sweep mount.yaml --freq 10 --amplitude 0.05:2mm --amplitude-points 20 --plot amp.png

    Rig protocol: hem sweep mount.yaml --protocol stepped --direction down --dwell 20 --measure 5
    """
    from hem_cli.core.stepped import stepped_sweep
    from hem_cli.core.sweep import sweep

    check_outputs({"-o/--out": out, "--plot": plot}, {"PARAMS": params, "--measured": measured})
    rig = protocol_of(protocol, direction, dwell, dwell_time, measure, start_offset)
    if rig is not None and linear:
        raise InputError("the linear closed form has no test protocol", where="--linear",
                         hint="leave out --linear or --protocol stepped")
    freqs = parse_frequencies(freq, points, spacing)
    amps = parse_amplitudes(amplitude or ["1mm", "0.1mm"], amplitude_points)
    if freqs.size * amps.size > MAX_POINTS:
        raise InputError(f"{freqs.size} frequencies x {amps.size} amplitudes = {freqs.size * amps.size} points; "
                         f"at most {MAX_POINTS} in one sweep", where="--points" if freqs.size > amps.size else "--amplitude-points",
                         hint="split the sweep into several runs")
    measured_sweep = read_measured(measured) if measured else None
    pset, model = load_model(params)
    result = sweep(model, freqs, amps, linear=linear) if rig is None else stepped_sweep(model, freqs, amps, rig)
    for w in result.warnings:
        warn(w)
    if plot:  # the plot first, the result last: a failure leaves no result without its plot
        from hem_cli.plots.sweep import plot_sweep

        plot_sweep(result, plot, measured=measured_sweep, direction=None if rig is None else rig.direction,
                   title=mount_name(pset, params))
    resolved = fmt
    if fmt == TableFormat.auto:
        resolved = TableFormat.csv if out or not sys.stdout.isatty() else TableFormat.table
    if resolved == TableFormat.json:
        import json

        doc = [dict(zip(SWEEP_COLUMNS, (*map(float, r[:-3]), *r[-3:]))) for r in sweep_rows(result)]
        write_text_result(json.dumps(doc, indent=1) + "\n", out)
    elif resolved == TableFormat.table and not out:
        from rich.console import Console
        from rich.table import Table

        table = Table(title=f"sweep of {params} ({result.method})", title_justify="left")
        for column in SWEEP_COLUMNS:
            table.add_column(column, justify="right")
        for row in sweep_rows(result):
            table.add_row(*[f"{v:.4g}" for v in row[:-3]], "yes" if row[-3] else "", row[-2], "yes" if row[-1] else "NO")
        Console().print(table)
    else:
        write_text_result(sweep_csv(result, None if rig is None else protocol_line(rig)), out)

    comparison = None
    if measured_sweep is not None:
        from hem_cli.core.compare import model_at, sweep_errors

        K_model = model_at(model, measured_sweep, linear=linear, protocol=rig).K
        comparison = sweep_errors(K_model, measured_sweep)
        from hem_cli.cli.common import stderr_console

        stderr_console().print(errors_table(comparison, f"model vs {measured}"))
    error = unconverged_error(result)
    if error:
        raise error


def simulate_command(
    params: str = typer.Argument(..., help="Parameter set (FILE, or - for stdin)."),
    freq: str = typer.Option(..., "--freq", help="Excitation frequency [Hz], e.g. 10 or 10Hz."),
    amplitude: str = typer.Option("1mm", "--amplitude", help="Peak amplitude X of x = X sin(wt), with unit."),
    cycles: int = typer.Option(3, "--cycles", help="Number of steady cycles to write."),
    out: Optional[str] = typer.Option(None, "-o", "--out", help="Write the time-history CSV here; default stdout."),
    plot: Optional[str] = PlotOption,
) -> None:
    """Time histories over steady cycles: x, F, P1, P2, Qi, Qd and the decoupler position xd.

    Example: hem simulate mount.yaml --freq 10 --amplitude 1mm --cycles 3 -o history.csv --plot history.png
    """
    from hem_cli.core.sweep import simulate
    from hem_cli.units import parse_quantity

    check_outputs({"-o/--out": out, "--plot": plot}, {"PARAMS": params})
    f = parse_quantity(freq, "Hz", where="--freq")
    if f <= 0:
        raise InputError(f"'{freq}': the frequency must be positive", where="--freq")
    if cycles < 1:
        raise InputError(f"{cycles}: need at least one cycle", where="--cycles")
    X = parse_amplitudes([amplitude])
    if X.size != 1:
        raise InputError(f"'{amplitude}': simulate takes one amplitude", where="--amplitude",
                         hint="write e.g. --amplitude 1mm; hem sweep takes ranges")
    X = float(X[0])
    pset, model = load_model(params)
    history = simulate(model, f, X, cycles=cycles)
    for w in history.warnings:
        warn(w)
    lines = [f"# hem simulate: {f:g} Hz, {X * 1e3:g} mm peak; Kd {abs(history.K) / 1e3:.6g} N/mm, "
             f"residual {history.residual:.3g}, state {history.state}", ",".join(HISTORY_COLUMNS)]
    scale = (1.0, 1e3, 1.0, 1e-3, 1e-3, 1e6, 1e6, 1e3)
    series = (history.t, history.x, history.F, history.P1, history.P2, history.Qi, history.Qd, history.xd)
    for i in range(len(history.t)):
        lines.append(",".join(f"{s[i] * k:.10g}" for s, k in zip(series, scale)))
    if plot:
        from hem_cli.plots.sweep import plot_history

        plot_history(history, plot, gap=None if model.decoupler is None else model.decoupler.gap)
    write_text_result("\n".join(lines) + "\n", out)
    if not history.converged:
        raise NotTrustworthy(f"the periodic state at {f:g} Hz did not converge (residual {history.residual:.3g})", where="simulate")
