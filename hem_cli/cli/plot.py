"""`hem plot`: several sweep CSVs overlaid in one figure (hem_cli.plots.sweep.plot_overlay)."""

from __future__ import annotations

from typing import List, Optional

import typer

from hem_cli.cli.common import check_outputs


def register(app: typer.Typer) -> None:
    app.command("plot")(plot_command)


def read_sweep(path: str) -> dict:
    """The columns of one sweep CSV (read_sweeps), K_dyn and loss_angle from K_storage and K_loss
    where the file has only those; an InputError when it holds no Kd and loss angle at all."""
    import numpy as np

    from hem_cli.io.sweep_csv import read_sweeps
    from hem_cli.errors import InputError

    s = read_sweeps([path])
    if not np.isfinite(s["K_dyn"]).any() and np.isfinite(s["K_storage"]).any():
        s["K_dyn"] = np.hypot(s["K_storage"], s["K_loss"])
        s["loss_angle"] = np.degrees(np.arctan2(s["K_loss"], s["K_storage"]))
    if not (np.isfinite(s["K_dyn"]) & np.isfinite(s["loss_angle"])).any():
        raise InputError("is not a sweep CSV: no point has a Kd and a loss angle", where=path,
                         hint="a file of hem sweep -o, or with columns K_dyn and loss_angle (or K_storage and K_loss)")
    return s


def plot_command(
    sweeps: List[str] = typer.Argument(..., help="Sweep CSVs: written by hem sweep -o, or measured (frequency, amplitude, and K_dyn and loss_angle or K_storage and K_loss)."),
    label: Optional[List[str]] = typer.Option(None, "--label", help="Legend label of each sweep, in the order of the files (repeatable; default: each file's name without .csv)."),
    out: str = typer.Option(..., "-o", "--out", help="The image to write (atomically), its format by its extension (.png, .svg, .pdf)."),
) -> None:
    """Kd and loss angle of several sweeps in one figure: contact laws, designs, or measured
    against predicted.

    One colour per file (at most 6 files), one line style per amplitude (at most 4 amplitudes over
    the files; over amplitude, per frequency, when every file is an amplitude sweep), with the
    ticks, units and marks of hem sweep --plot: points in a state other than centred, not
    converged, or cavitating. A file with no state column (measured data) is drawn as open
    markers on its line.

    Example: hem plot out/sweep-1.csv data/measured_sweep.csv --label predicted --label measured -o overlay.png
    """
    from pathlib import Path

    from hem_cli.plots import plot_format
    from hem_cli.plots.sweep import overlay_labels, plot_overlay

    check_outputs({"-o/--out": out}, {"SWEEP.csv": sweeps})
    plot_format(out, where="-o/--out")
    where = ("SWEEP.csv", "--label")
    labels = overlay_labels(len(sweeps), label, [Path(s).stem for s in sweeps], where=where)
    plot_overlay([read_sweep(s) for s in sweeps], labels, out, where=where)
