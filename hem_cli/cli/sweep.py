"""`hem sweep` and `hem simulate`: the LP model's dynamic stiffness and time histories."""

from __future__ import annotations

from enum import Enum
from typing import List, Optional

import typer

from hem_cli.cli.common import PlotOption, check_outputs, warn, write_text_result
from hem_cli.cli.engine import (ForceOption, MassOption, engine_of, engine_wanted, forced_simulate_command,
                                forced_sweep_command, preload_note)
from hem_cli.cli.lp_input import load_model, load_mount, mount_name, mount_of_model
from hem_cli.cli.render import json_rows, output_format
from hem_cli.cli.protocol_options import (DirectionOption, DwellOption, DwellTimeOption, MeasureOption,
                                          ProtocolOption, StartOffsetOption)
from hem_cli.cli.sweep_checks import outside_validated_range, unconverged_error
from hem_cli.errors import InputError, NotTrustworthy
from hem_cli.io.protocol import Direction, ProtocolName, length_named_as_typed, protocol_line, protocol_of
from hem_cli.io.sweep_csv import MAX_POINTS, SWEEP_COLUMNS, cavitation_warning, read_measured, sweep_csv, sweep_rows
from hem_cli.io.sweep_grid import Spacing, parse_amplitudes, parse_frequencies
from hem_cli.steps.calibration import linear_drop_warning

MAX_CYCLES = 100  # steady cycles `hem simulate` writes (each up to 8192 samples; the cycles repeat)
HISTORY_COLUMNS = ("time [s]", "x [mm]", "F [N]", "P1 [kPa]", "P2 [kPa]", "Qi [cm^3/s]", "Qd [cm^3/s]", "xd [mm]")


class TableFormat(str, Enum):
    auto = "auto"
    table = "table"
    csv = "csv"
    json = "json"


def register(app: typer.Typer) -> None:
    app.command("sweep")(sweep_command)
    app.command("simulate")(simulate_command)


def sweep_command(
    params: str = typer.Argument(..., help="Parameter set (FILE, or - for stdin)."),
    freq: str = typer.Option("1:200", "--freq", help="Frequencies: lo:hi (with --points, --spacing) or a list 5,10,20; a bare number is Hz; each in 0.1 Hz .. 1 kHz."),
    points: int = typer.Option(100, "--points", help=f"Number of frequencies for a lo:hi range (1..{MAX_POINTS})."),
    spacing: Spacing = typer.Option(Spacing.log, "--spacing", help="Spacing of a lo:hi range."),
    amplitude: Optional[List[str]] = typer.Option(None, "--amplitude", help="Peak amplitude X of x = X sin(wt), with unit, or a range lo:hi (log-spaced, --amplitude-points); repeatable; default 1mm and 0.1mm; 1 nm .. 100 mm."),
    mass: Optional[str] = MassOption,
    force: Optional[str] = ForceOption,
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
    the reading of a marched test. decoupler_contact is the fraction of the period the plate is at
    its stop; P1_abs_min the upper chamber's lowest absolute pressure, and cavitation (warned) where
    it falls below the fluid's vapour pressure (fluid.vapour_pressure, default 1.8 kPa; the static
    pressure of a mount.preload counted).

    --protocol stepped instead marches a stepped-sine rig test: from rest, each step dwelling
    --dwell cycles (or --dwell-time) and carrying its state to the next, K* over the last
    --measure cycles; one test per amplitude (per frequency for an amplitude sweep).

    --plot draws Kd and the loss angle over frequency, over amplitude (one frequency, or fewer
    frequencies than amplitudes), or as a frequency x amplitude map (3 or more of each).

    Example: hem sweep mount.yaml --freq 1:50 --points 60 --amplitude 1mm --amplitude 0.1mm -o sweep.csv --plot sweep.png

    Amplitude sweep and map: hem sweep mount.yaml --freq 10 --amplitude 0.05:2mm --amplitude-points 20 --plot amp.png

    Rig protocol: hem sweep mount.yaml --protocol stepped --direction down --dwell 20 --measure 5

    --mass and --force put an engine on the mount instead: the transmissibility (transmitted over
    exciting force, magnitude and phase) and the mass's motion over frequency, in their own columns.

    Engine on the mount: hem sweep mount.yaml --mass 60kg --force 100N --freq 2:50 --points 40 -o engine.csv --plot engine.png
    """
    from hem_cli.core.experiments import experiment_of

    check_outputs({"-o/--out": out, "--plot": plot}, {"PARAMS": params, "--measured": measured})
    forced = engine_wanted(mass, force, {"--amplitude": amplitude, "--measured": measured,
                                         "--protocol stepped": None if protocol == ProtocolName.settled else protocol,
                                         "--direction": direction, "--dwell": dwell, "--dwell-time": dwell_time,
                                         "--measure": measure, "--start-offset": start_offset})
    if forced:
        _forced_sweep(params, parse_frequencies(freq, points, spacing), mass, force, linear=linear, out=out,
                      fmt=fmt.value, plot=plot)
        return
    rig = protocol_of(protocol, direction, dwell, dwell_time, measure, start_offset)
    experiment = experiment_of(linear, rig)
    freqs, amps = _grid(freq, points, spacing, amplitude, amplitude_points)
    measured_sweep = read_measured(measured) if measured else None
    pset, mount = load_mount(params)
    outside_validated_range(freqs)  # a warning, once the input is known to be good
    _warn_linear(mount, linear)
    with length_named_as_typed(rig, dwell, dwell_time, measure, float(freqs.max())):
        result = experiment.run(mount, freqs, amps)
    rows = _rows(result, mount)
    if plot:  # the plot first, the result last: a failure leaves no result without its plot
        from hem_cli.plots.sweep import plot_sweep

        plot_sweep(result, plot, measured=measured_sweep, direction=None if rig is None else rig.direction,
                   title=mount_name(pset, params), cavitation=[row[-1] for row in rows])
    _write_rows(rows, fmt.value, out, f"sweep of {params} ({result.method})", None if rig is None else protocol_line(rig))
    if measured_sweep is not None:
        _compare(mount, measured_sweep, experiment, measured)
    error = unconverged_error(result)
    if error:
        raise error


def _grid(freq: str, points: int, spacing: Spacing, amplitude, amplitude_points: int):
    """The sweep's frequencies and amplitudes (default 1 mm and 0.1 mm), at most MAX_POINTS points."""
    freqs = parse_frequencies(freq, points, spacing)
    amps = parse_amplitudes(amplitude or ["1mm", "0.1mm"], amplitude_points)
    if freqs.size * amps.size > MAX_POINTS:
        raise InputError(f"{freqs.size} frequencies x {amps.size} amplitudes = {freqs.size * amps.size} points; "
                         f"at most {MAX_POINTS} in one sweep", where="--points" if freqs.size > amps.size else "--amplitude-points",
                         hint="split the sweep into several runs")
    return freqs, amps


def _warn_linear(mount, linear: bool) -> None:
    """--linear on a set that is not linear: the warning naming what it drops."""
    dropped = linear_drop_warning(mount.params) if linear else None
    if dropped:
        warn(dropped)


def _rows(result, mount) -> list:
    """The sweep CSV's rows of a result (`io.sweep_csv.sweep_rows`), its warnings and the
    cavitation warning said."""
    for w in result.warnings:
        warn(w)
    rows = sweep_rows(result, mount.static_pressure, mount.vapour_pressure, mount.cavitation_modelled)
    cavitation = cavitation_warning(rows, mount.vapour_pressure, mount.cavitation_modelled)
    if cavitation:
        warn(cavitation)
    return rows


def _write_rows(rows, fmt: str, out, title: str, protocol_text) -> None:
    """The rows to `out` or stdout: CSV (with the protocol line), JSON, or a table on a terminal."""
    resolved = output_format(fmt, out)
    if resolved == "json":
        write_text_result(json_rows(SWEEP_COLUMNS, rows), out)
    elif resolved == "table" and not out:
        from rich.console import Console

        from hem_cli.cli.render import sweep_table

        console = Console()
        console.print(sweep_table(rows, title, console.width))
    else:
        write_text_result(sweep_csv(rows, protocol_text), out)


def _compare(mount, measured_sweep, experiment, measured: str) -> None:
    """The model against --measured: the errors per amplitude on stderr."""
    from hem_cli.cli.common import stderr_console
    from hem_cli.cli.render import errors_table
    from hem_cli.core.compare import model_at, sweep_errors

    K_model = model_at(mount, measured_sweep, experiment).K
    stderr_console().print(errors_table(sweep_errors(K_model, measured_sweep), f"model vs {measured}"))


def _forced_sweep(params: str, freqs, mass: str, force: str, *, linear: bool, out, fmt: str, plot) -> None:
    """`hem sweep --mass --force`: the engine on the mount (`cli.engine.forced_sweep_command`)."""
    pset, model = load_model(params)
    engine = engine_of(pset, model, mass, force)
    mount = mount_of_model(pset, model)  # its vapour pressure; the static state is the mass's
    outside_validated_range(freqs)
    _warn_linear(mount, linear)
    preload_note(pset, engine)
    forced_sweep_command(mount, engine, freqs, linear=linear, out=out, fmt=fmt, plot=plot,
                         title=mount_name(pset, params))


def simulate_command(
    params: str = typer.Argument(..., help="Parameter set (FILE, or - for stdin)."),
    freq: str = typer.Option(..., "--freq", help="Excitation frequency, e.g. 10Hz (a bare number is Hz), 0.1 Hz .. 1 kHz."),
    amplitude: Optional[str] = typer.Option(None, "--amplitude", help="Peak amplitude X of x = X sin(wt), with unit, 1 nm .. 100 mm; default 1mm."),
    mass: Optional[str] = MassOption,
    force: Optional[str] = ForceOption,
    cycles: int = typer.Option(3, "--cycles", help=f"Number of steady cycles to write (1..{MAX_CYCLES})."),
    out: Optional[str] = typer.Option(None, "-o", "--out", help="Write the time-history CSV here; default stdout."),
    plot: Optional[str] = PlotOption,
) -> None:
    """Time histories over steady cycles: x, F, P1, P2, Qi, Qd and the decoupler position xd.

    x = X sin(w t). A Maxwell-chain rubber (rubber.chain, the default) in this steady state has the
    force K'(w) x + (K''(w) / w) dx/dt of its complex stiffness K*(w), exactly; a hysteretic rubber
    (rubber.loss_factor eta) is, for this sine input, exactly the viscous damper Br = eta Kr / w: its
    force in F is Kr x + (eta Kr / w) dx/dt (first harmonic j eta Kr X); a viscous rubber's is
    Kr x + Br dx/dt.

    With --mass and --force, the engine's mass on the mount under F0 sin(wt): x is the mass's motion
    about its static position, F the force transmitted to the base (its dynamic part), Fe the exciting force.

    Example: hem simulate mount.yaml --freq 10 --amplitude 1mm --cycles 3 -o history.csv --plot history.png

    Engine on the mount: hem simulate mount.yaml --freq 10 --mass 60kg --force 100N -o engine-history.csv
    """
    from hem_cli.core.cavitation import absolute_minimum, cavity_pressure
    from hem_cli.core.sweep import simulate
    from hem_cli.units import check_count, parse_frequency

    check_outputs({"-o/--out": out, "--plot": plot}, {"PARAMS": params})
    f = parse_frequency(freq, where="--freq")
    check_count(cycles, where="--cycles", hi=MAX_CYCLES)
    if engine_wanted(mass, force, {"--amplitude": amplitude}):
        pset, model = load_model(params)
        engine = engine_of(pset, model, mass, force)
        outside_validated_range([f])
        preload_note(pset, engine)
        forced_simulate_command(model, engine, f, cycles, out, plot)
        return
    amplitude = amplitude or "1mm"
    X = parse_amplitudes([amplitude])
    if X.size != 1:
        raise InputError(f"'{amplitude}': simulate takes one amplitude", where="--amplitude",
                         hint="write e.g. --amplitude 1mm; hem sweep takes ranges")
    X = float(X[0])
    pset, mount = load_mount(params)
    p_static, vapour = mount.static_pressure, mount.vapour_pressure
    outside_validated_range([f])
    history = simulate(mount.params, f, X, cycles=cycles)
    for w in history.warnings:
        warn(w)
    lowest = absolute_minimum(history.P1.min(), p_static)
    if mount.cavitation_modelled:
        if lowest < cavity_pressure(vapour, p_static):
            warn(f"cavitation: the upper chamber's gas-vapour bubble grows to over ten times its volume at rest (absolute "
                 f"pressure down to {lowest / 1e3:.4g} kPa, vapour pressure {vapour / 1e3:.3g} kPa), modelled "
                 "(chamber.cavitation: model)")
    elif lowest < vapour:
        warn(f"cavitation: the upper chamber's absolute pressure falls to {lowest / 1e3:.4g} kPa, below the fluid's vapour "
             f"pressure {vapour / 1e3:.3g} kPa, where the LP model's incompressible fluid does not hold (P1 in the CSV is "
             f"gauge, relative to the static pressure {p_static / 1e3:.3g} kPa over atmospheric)")
    lines = [f"# hem simulate: {f:g} Hz, {X * 1e3:g} mm peak; Kd {abs(history.K) / 1e3:.6g} N/mm, "
             f"residual {history.residual:.3g}, state {history.state}", ",".join(HISTORY_COLUMNS)]
    scale = (1.0, 1e3, 1.0, 1e-3, 1e-3, 1e6, 1e6, 1e3)
    series = (history.t, history.x, history.F, history.P1, history.P2, history.Qi, history.Qd, history.xd)
    for i in range(len(history.t)):
        lines.append(",".join(f"{s[i] * k:.10g}" for s, k in zip(series, scale)))
    if plot:
        from hem_cli.plots.sweep import plot_history

        from hem_cli.core.cavitation import ATMOSPHERE

        decoupler = mount.params.decoupler
        plot_history(history, plot, gap=None if decoupler is None else decoupler.gap,
                     vapour_level=vapour - ATMOSPHERE - p_static)
    write_text_result("\n".join(lines) + "\n", out)
    if not history.converged:
        raise NotTrustworthy(f"the periodic state at {f:g} Hz did not converge (residual {history.residual:.3g})", where="simulate")
