"""`hem chamber`: chamber compliances C1, C2 and the equivalent piston area Ap."""

from __future__ import annotations

from typing import List, Optional

import typer

from hem_cli.cli.common import (FormatOption, OutOption, ParamsOption, PlotOption, UnitOption, check_outputs,
                                command_line, read_input_set, render)
from hem_cli.steps.compliance import DEFAULT_C2_RATIO


def register(app: typer.Typer) -> None:
    app.command("chamber")(chamber)


def chamber(
    ctx: typer.Context,
    pv: Optional[str] = typer.Option(None, "--pv", help="Upper-chamber CSV: pressure and volume change (any column order), with units."),
    piston: Optional[str] = typer.Option(None, "--piston", help="Piston CSV at zero chamber pressure: displacement x_r of the spring top and displaced volume V_r."),
    lower_pv: Optional[str] = typer.Option(None, "--lower-pv", help="Lower-chamber CSV (pressure, volume change): C2 measured instead of --c2-ratio."),
    pv_dynamic: Optional[str] = typer.Option(None, "--pv-dynamic", help="Upper-chamber CSV at several frequencies: frequency, pressure and volume amplitudes and phase (pressure leading volume), with units: fits the wall's chain chamber.C1_chain."),
    window: Optional[str] = typer.Option(None, "--range", help="Pressure window lo:hi of the least-squares line for C1, e.g. 0:50kPa (default: all points; a bare number is Pa)."),
    at: Optional[str] = typer.Option(None, "--at", help="C1 = tangent dV/dP at this pressure, with its unit, e.g. 20kPa (local cubic fit)."),
    face_area: Optional[str] = typer.Option(None, "--piston-face-area", help="The --pv file gives a piston displacement instead of the volume: V = A S with this face area, with its unit, e.g. 1963mm^2."),
    min_displacement: str = typer.Option("2mm", "--min-displacement", help="Ap plateau: the points with |x_r| >= this, with its unit."),
    c2_ratio: Optional[float] = typer.Option(None, "--c2-ratio", help=f"C2 = ratio x C1 when no --lower-pv is given (positive; default {DEFAULT_C2_RATIO:g})."),
    cavitation: Optional[str] = typer.Option(None, "--cavitation", help="Write chamber.cavitation: flag (the default: cavitation only flagged) or model (the upper chamber's gas-vapour bubble; the manual, hem sweep: Cavitation)."),
    gas_volume: Optional[str] = typer.Option(None, "--gas-volume", help="Write chamber.gas_volume, the cavitation model's free gas at atmospheric pressure, with its unit, e.g. 100mm^3 (default 0.1 cm^3)."),
    min_r2: Optional[float] = typer.Option(None, "--min-r2", help="Exit 4 when R^2 of a P-V line is below this (0..1; result still written)."),
    unit: Optional[List[str]] = UnitOption,
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Chamber compliances, the equivalent piston area and the wall's chain; writes chamber.C1, C2, Ap, C1_chain.

    C1 = dV/dP of the upper chamber (--pv), the slope of a least-squares line over --range or the
    tangent at --at; volume is the increase of chamber volume under positive pressure. Ap is the
    plateau value of V_r/x_r over |x_r| >= --min-displacement (--piston); dV/dx is reported beside it.

    --pv-dynamic fits the wall's viscoelastic chain (the bulge damping): K_w* = P/V e^(j phase) =
    1/C1 + sum k_j jw tau_j / (1 + jw tau_j) by nonnegative least squares on fixed log-spaced tau_j
    (one a decade, a decade beyond the data's band each side), C1 that of --pv, else of the set
    (else fitted too); writes chamber.C1_chain.k and .tau (the manual, hem chamber).

    --cavitation and --gas-volume write the cavitation model's keys (the manual, hem sweep: Cavitation); they may
    be given alone, with --params.

    C2: measured from --lower-pv (all its points) if given; otherwise C2 = --c2-ratio x C1 (default
    1000) whenever this run measures C1, unless the input set already has a C2 and --c2-ratio is
    not given: then that C2 is kept (a warning says so; --c2-ratio replaces it, with a warning). With --piston alone, C1 and C2 of the input set are left as
    they are, unless --c2-ratio is given: then C2 = ratio x the set's C1. Give at least one of --pv,
    --piston, --lower-pv, --pv-dynamic, --cavitation, --gas-volume. C2 from a ratio carries no standard error (the record says why).

    Example:

      hem chamber --pv data/chamber_pv.csv --piston data/chamber_piston.csv --params mount.yaml -o mount.yaml
    """
    from hem_cli.steps.compliance import chamber as step

    check_outputs({"-o/--out": out, "--plot": plot},
                  {"--pv": pv, "--piston": piston, "--lower-pv": lower_pv, "--pv-dynamic": pv_dynamic, "--params": params},
                  in_place="--params")
    result = step(lambda: read_input_set(params), pv=pv, piston=piston, lower_pv=lower_pv, pv_dynamic=pv_dynamic,
                  window=window, at=at, face_area=face_area, min_displacement=min_displacement, c2_ratio=c2_ratio,
                  cavitation=cavitation, gas_volume=gas_volume, min_r2=min_r2, unit=unit, command=command_line(ctx))
    render(result, out=out, fmt=fmt, plot=plot, gate_where="chamber")
