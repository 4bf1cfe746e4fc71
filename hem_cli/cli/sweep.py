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
MIN_AMPLITUDE, MAX_AMPLITUDE = 1e-9, 0.1  # [m] peak amplitudes swept or simulated: an engine mount moves
# millimetres; below a nanometre the marched test's arithmetic underflows
MAX_CYCLES = 100  # steady cycles `hem simulate` writes (each up to 8192 samples; the cycles repeat)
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
    """'1:200' (with --points, --spacing) or '5,10,20' -> array [Hz]; units allowed ('1Hz:200Hz'), a bare
    number is Hz; each frequency within units.frequency_limits(), and at most MAX_POINTS of them."""
    import numpy as np

    from hem_cli.units import check_count, parse_frequency, parse_frequency_range, quoted

    check_count(points, where="--points", hi=MAX_POINTS)
    if ":" in text:
        lo, hi = parse_frequency_range(text, where="--freq")
        if points == 1:
            return np.array([lo])
        return np.geomspace(lo, hi, points) if spacing == Spacing.log else np.linspace(lo, hi, points)
    items = [v for v in text.split(",") if v.strip()]
    if not items:
        raise InputError(f"{quoted(text)} is not lo:hi or a list f1,f2,...", where="--freq", hint="write e.g. 1:200 or 5,10,20")
    if len(items) > MAX_POINTS:
        raise InputError(f"{len(items)} frequencies in the list; at most {MAX_POINTS} in one sweep", where="--freq")
    return np.array([parse_frequency(v, where="--freq") for v in items])


def parse_amplitudes(values: List[str], points: int = 10):
    """Peak amplitudes X of x = X sin(wt) -> array [m]: each a value with a unit ('1mm', '0.1 mm')
    or a range lo:hi with a unit ('0.05:2mm'), `points` log-spaced values from lo to hi; each
    positive, within MIN_AMPLITUDE..MAX_AMPLITUDE."""
    import numpy as np

    from hem_cli.units import check_count, parse_option, parse_option_range

    check_count(points, where="--amplitude-points", lo=2, hi=MAX_POINTS)
    rule = dict(where="--amplitude", sign="positive", lo=MIN_AMPLITUDE, hi=MAX_AMPLITUDE,
                example="--amplitude 1mm or --amplitude 0.05:2mm")
    out = []
    for text in values:
        if ":" in text:
            out.extend(np.geomspace(*parse_option_range(text, "m", **rule), points))
        else:
            out.append(parse_option(text, "m", **rule))
    return np.array(out)


VALIDATED_HZ = (1.0, 200.0)  # the band over which Shangguan & Lu (2006) validate the LP model


def outside_validated_range(freqs) -> None:
    """A warning (not a refusal) for frequencies outside VALIDATED_HZ: the model runs there, but
    beyond 200 Hz the chambers' and rubber's standing waves, which it lacks, start to matter."""
    import numpy as np

    f = np.asarray(freqs, float)
    lo, hi = VALIDATED_HZ
    out = f[(f < lo) | (f > hi)]
    if out.size:
        warn(f"{out.size} frequencies outside {lo:g}-{hi:g} Hz (e.g. {out[0]:g} Hz), the band over which the LP "
             "model was validated (Shangguan & Lu 2006): read those results with care")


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
    from hem_cli.units import FREQUENCY_HINT, frequency_limits

    table = read_table(path, units=units, max_rows=MAX_POINTS)  # as many points as a model sweep
    _, frequency = table.require("frequency")
    _, amplitude = table.require("amplitude")
    check_column(table, "frequency", frequency, *frequency_limits(), hint=FREQUENCY_HINT)
    check_column(table, "amplitude", amplitude, MIN_AMPLITUDE, MAX_AMPLITUDE)
    if table.has("K_dyn") and table.has("loss_angle"):
        return measured_sweep(frequency, amplitude, K_dyn=table.get("K_dyn"), loss_angle=table.get("loss_angle"), source=path)
    if table.has("K_storage") and table.has("K_loss"):
        return measured_sweep(frequency, amplitude, K_storage=table.get("K_storage"), K_loss=table.get("K_loss"), source=path)
    raise InputError("needs K_dyn and loss_angle columns, or K_storage and K_loss", where=f"{path}:{table.header_line}",
                     hint="headers like 'K_dyn [N/mm]', 'loss_angle [deg]'")


def check_column(table, name: str, values, lo: float, hi: float, *, hint: str | None = None):
    """Every value of column `name` [SI] within lo..hi, the rule of the option for the same
    quantity; InputError naming the file and line of the first that is not, with the values in
    the column's own unit."""
    import numpy as np

    from hem_cli.tables import QUANTITIES
    from hem_cli.units import from_si

    bad = np.flatnonzero((values < lo) | (values > hi))
    if bad.size:
        i = int(bad[0])
        unit = table.units.get(name) or QUANTITIES[name][0]
        lo_s, hi_s, v_s = (f"{from_si(v, unit):.6g}" for v in (lo, hi, values[i]))
        raise InputError(f"{name} {v_s} {unit} is outside {lo_s} {unit} .. {hi_s} {unit}",
                         where=f"{table.path}:{table.line_of(i)}", hint=hint)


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
    """The text to `out` (atomically) or stdout ('-' or None)."""
    if out and out != "-":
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
    freq: str = typer.Option("1:200", "--freq", help="Frequencies: lo:hi (with --points, --spacing) or a list 5,10,20; a bare number is Hz; each in 0.1 Hz .. 1 kHz."),
    points: int = typer.Option(100, "--points", help=f"Number of frequencies for a lo:hi range (1..{MAX_POINTS})."),
    spacing: Spacing = typer.Option(Spacing.log, "--spacing", help="Spacing of a lo:hi range."),
    amplitude: Optional[List[str]] = typer.Option(None, "--amplitude", help="Peak amplitude X of x = X sin(wt), with unit, or a range lo:hi (log-spaced, --amplitude-points); repeatable; default 1mm and 0.1mm; 1 nm .. 100 mm."),
    amplitude_points: int = typer.Option(10, "--amplitude-points", help=f"Number of amplitudes for a lo:hi amplitude range (2..{MAX_POINTS}; frequencies x amplitudes at most {MAX_POINTS})."),
    linear: bool = typer.Option(False, "--linear", help="The linearised model by its closed form: Ri2 and Rd2 set to 0 and the decoupler's contact dropped (the plate free at every amplitude, so Kd does not depend on amplitude); a warning names what the set loses."),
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
    outside_validated_range(freqs)  # a warning, once the input is known to be good
    dropped = linear_warning(model) if linear else None
    if dropped:
        warn(dropped)
    result = sweep(model, freqs, amps, linear=linear) if rig is None else stepped_sweep(model, freqs, amps, rig)
    for w in result.warnings:
        warn(w)
    if plot:  # the plot first, the result last: a failure leaves no result without its plot
        from hem_cli.plots.sweep import plot_sweep

        plot_sweep(result, plot, measured=measured_sweep, direction=None if rig is None else rig.direction,
                   title=mount_name(pset, params))
    resolved = fmt
    if fmt == TableFormat.auto:
        resolved = TableFormat.csv if (out and out != "-") or not sys.stdout.isatty() else TableFormat.table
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
    freq: str = typer.Option(..., "--freq", help="Excitation frequency, e.g. 10Hz (a bare number is Hz), 0.1 Hz .. 1 kHz."),
    amplitude: str = typer.Option("1mm", "--amplitude", help="Peak amplitude X of x = X sin(wt), with unit, 1 nm .. 100 mm."),
    cycles: int = typer.Option(3, "--cycles", help=f"Number of steady cycles to write (1..{MAX_CYCLES})."),
    out: Optional[str] = typer.Option(None, "-o", "--out", help="Write the time-history CSV here; default stdout."),
    plot: Optional[str] = PlotOption,
) -> None:
    """Time histories over steady cycles: x, F, P1, P2, Qi, Qd and the decoupler position xd.

    x = X sin(w t). A hysteretic rubber (rubber.loss_factor eta) is, for this sine input, exactly
    the viscous damper Br = eta Kr / w: its force in F is Kr x + (eta Kr / w) dx/dt (first harmonic
    j eta Kr X); a viscous rubber's is Kr x + Br dx/dt.

    Example: hem simulate mount.yaml --freq 10 --amplitude 1mm --cycles 3 -o history.csv --plot history.png
    """
    from hem_cli.core.sweep import simulate
    from hem_cli.units import check_count, parse_frequency

    check_outputs({"-o/--out": out, "--plot": plot}, {"PARAMS": params})
    f = parse_frequency(freq, where="--freq")
    check_count(cycles, where="--cycles", hi=MAX_CYCLES)
    X = parse_amplitudes([amplitude])
    if X.size != 1:
        raise InputError(f"'{amplitude}': simulate takes one amplitude", where="--amplitude",
                         hint="write e.g. --amplitude 1mm; hem sweep takes ranges")
    X = float(X[0])
    pset, model = load_model(params)
    outside_validated_range([f])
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
