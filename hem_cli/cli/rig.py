"""`hem rig`: K* per step from a rig record's time histories (`core.rig`), as the measured CSV
`hem calibrate --measured` reads."""

from __future__ import annotations

from enum import Enum
from typing import List, Optional

import typer

from hem_cli.cli.common import PlotOption, UnitOption, check_outputs, parse_units_option, warn, write_text_result
from hem_cli.errors import InputError

RIG_COLUMNS = ("frequency [Hz]", "amplitude [mm]", "K_storage [N/mm]", "K_loss [N/mm]", "K_dyn [N/mm]",
               "loss_angle [deg]", "distortion [-]", "K_dyn_se [N/mm]", "loss_angle_se [deg]", "cycles",
               "t_start [s]")
H1_COLUMNS = ("frequency [Hz]", "amplitude [mm]", "K_storage [N/mm]", "K_loss [N/mm]", "K_dyn [N/mm]",
              "loss_angle [deg]", "coherence [-]", "K_dyn_se [N/mm]", "loss_angle_se [deg]")


class Excitation(str, Enum):
    stepped = "stepped"
    broadband = "broadband"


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
    """The measured CSV of a RigResult (RIG_COLUMNS) or a RigSpectrum (H1_COLUMNS): a comment
    naming the record and the method, the protocol line where the record follows a stepped
    protocol, then the columns."""
    from hem_cli.io.protocol import protocol_line
    from hem_cli.core.rig import RigSpectrum

    lines = [f"# hem rig {source}: {result.method}"]
    if isinstance(result, RigSpectrum):
        lines.append(",".join(H1_COLUMNS))
        cols = (result.frequency, result.amplitude * 1e3, result.K_storage / 1e3, result.K_loss / 1e3,
                result.K_dyn / 1e3, result.loss_angle, result.coherence, result.K_dyn_se / 1e3, result.loss_angle_se)
        lines += [",".join(f"{float(c[i]):.10g}" for c in cols) for i in range(result.frequency.size)]
        return "\n".join(lines) + "\n"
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
    excitation: Excitation = typer.Option(Excitation.stepped, "--excitation", help="stepped (stepped sine: K* per step) or broadband (swept sine, multi-sine, random: the H1 estimate over frequency)."),
    settle: int = typer.Option(5, "--settle", help="Stepped: cycles dropped at the start of each step (the transient), >= 0."),
    resolution: Optional[str] = typer.Option(None, "--resolution", help="Broadband: the frequency resolution (Welch segment fs/resolution), e.g. 0.25Hz (default: eight segments' worth)."),
    band: Optional[str] = typer.Option(None, "--band", help="Broadband: the frequencies reported, LO:HI, e.g. 1:60Hz (default: every bin the input excites)."),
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

    --excitation broadband: K*(f) = H1 = S_xF / S_xx by Welch averaging (Hann, 50 % overlap),
    with the coherence and the estimate's random error (Bendat & Piersol) as standard errors;
    amplitude is sqrt(2) rms of x. Evenly sampled records only.

    Example: hem rig data/rig_stepped.csv --settle 15 -o measured.csv --plot rig.png
    """
    from hem_cli.core.rig import rig_h1, rig_stepped
    from hem_cli.units import parse_frequency, parse_frequency_range

    check_outputs({"-o/--out": out, "--plot": plot}, {"RECORD": record})
    if settle < 0:
        raise InputError(f"{settle} is not a whole number of cycles >= 0", where="--settle")
    broadband = excitation == Excitation.broadband
    for option, value in (("--resolution", resolution), ("--band", band)):
        if value is not None and not broadband:
            raise InputError("only with --excitation broadband", where=option)
    res = parse_frequency(resolution, where="--resolution") if resolution is not None else None
    rng = parse_frequency_range(band, where="--band") if band is not None else None
    t, x, F, f, a = read_record(record, parse_units_option(unit))
    try:
        if broadband:
            result = rig_h1(t, x, F, resolution_hz=res, band_hz=rng)
        else:
            result = rig_stepped(t, x, F, frequency_hz=f, amplitude_m=a, settle=settle)
    except InputError as exc:
        raise InputError(exc.what, where=f"{record}: {exc.where}" if exc.where else record, hint=exc.hint) from None
    for w in getattr(result, "warnings", ()):
        warn(w)
    if plot:  # the plot first, the result last
        from hem_cli.plots.rig import plot_rig

        plot_rig(result, t, x, F, plot)
    write_text_result(rig_csv(result, record), out)
