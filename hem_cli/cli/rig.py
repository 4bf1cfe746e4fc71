"""`hem rig`: K* per step from a rig record's time histories (`core.rig`), as the measured CSV
`hem calibrate --measured` reads."""

from __future__ import annotations

from typing import List, Optional

import typer

from hem_cli.cli.common import PlotOption, UnitOption, check_outputs, parse_units_option, warn, write_text_result
from hem_cli.errors import InputError

RIG_COLUMNS = ("frequency [Hz]", "amplitude [mm]", "K_storage [N/mm]", "K_loss [N/mm]", "K_dyn [N/mm]",
               "loss_angle [deg]", "distortion [-]", "K_dyn_se [N/mm]", "loss_angle_se [deg]", "cycles",
               "t_start [s]")


def register(app: typer.Typer) -> None:
    app.command("rig")(rig_command)


def read_record(path: str, units: dict | None = None):
    """(t, x, F, frequency or None, amplitude or None) in SI from a record CSV; InputError naming
    the file and line of a time that does not increase."""
    import numpy as np

    from hem_cli.tables import read_table

    table = read_table(path, units=units)
    _, t = table.require("time")
    _, x = table.require("displacement")
    _, F = table.require("force")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise InputError(f"time {t[i]:g} s does not increase (after {t[i - 1]:g} s)", where=f"{path}:{table.line_of(i)}",
                         hint="a record's time must increase strictly, row by row")
    f = table.get("frequency")
    a = table.get("amplitude")
    if a is not None and f is None:
        raise InputError("an amplitude column without the commanded frequency", where=f"{path}:{table.header_line}",
                         hint="add the 'frequency [Hz]' column, or leave out the amplitude to find the steps from x")
    return t, x, F, f, a


def rig_csv(result, source: str) -> str:
    """The measured CSV of a RigResult: a comment naming the record and the method, the protocol
    line where the record follows a stepped protocol, then RIG_COLUMNS."""
    from hem_cli.cli.protocol import protocol_line

    lines = [f"# hem rig {source}: {result.method}"]
    if result.protocol is not None:
        lines.append(f"# {protocol_line(result.protocol)}")
    lines.append(",".join(RIG_COLUMNS))
    cols = (result.frequency, result.amplitude * 1e3, result.K_storage / 1e3, result.K_loss / 1e3, result.K_dyn / 1e3,
            result.loss_angle, result.distortion, result.K_dyn_se / 1e3, result.loss_angle_se)
    for i in range(result.frequency.size):
        lines.append(",".join([*(f"{float(c[i]):.10g}" for c in cols), str(int(result.cycles[i])),
                               f"{float(result.t_start[i]):.10g}"]))
    return "\n".join(lines) + "\n"


def rig_command(
    record: str = typer.Argument(..., help="Rig record CSV: time, displacement and force with units; optionally the commanded frequency [Hz] and amplitude per row."),
    settle: int = typer.Option(5, "--settle", help="Cycles dropped at the start of each step (the transient), >= 0."),
    unit: Optional[List[str]] = UnitOption,
    out: Optional[str] = typer.Option(None, "-o", "--out", help="Write the measured CSV here (atomically); default stdout."),
    plot: Optional[str] = PlotOption,
) -> None:
    """K* per step of a stepped-sine rig record, as the measured CSV hem calibrate reads.

    Steps: the runs of equal commanded frequency (and amplitude) per row where the record has
    them, else found from the zero crossings of the displacement (periods within 2 %, amplitudes
    within 5 %). Each step: the first --settle cycles dropped, x and F detrended by their cycle
    means, K* = F1/X1 from the first Fourier coefficients over the remaining whole cycles (the
    reading of hem sweep --protocol stepped), with standard errors from the per-cycle scatter and
    the distortion. Where every step holds the same number of cycles and the frequencies step one
    way, the CSV states the stepped protocol ('# protocol: stepped ...') for hem calibrate.

    Example: hem rig data/rig_stepped.csv --settle 15 -o measured.csv --plot rig.png
    """
    from hem_cli.core.rig import rig_stepped

    check_outputs({"-o/--out": out, "--plot": plot}, {"RECORD": record})
    if settle < 0:
        raise InputError(f"{settle} is not a whole number of cycles >= 0", where="--settle")
    t, x, F, f, a = read_record(record, parse_units_option(unit))
    try:
        result = rig_stepped(t, x, F, frequency_hz=f, amplitude_m=a, settle=settle)
    except InputError as exc:
        raise InputError(exc.what, where=f"{record}: {exc.where}" if exc.where else record, hint=exc.hint) from None
    for w in result.warnings:
        warn(w)
    if plot:  # the plot first, the result last
        from hem_cli.plots.rig import plot_rig

        plot_rig(result, t, x, F, plot)
    write_text_result(rig_csv(result, record), out)
