"""`hem identify inertia-track|decoupler`: inertia and resistances from pressure and flow records."""

from __future__ import annotations

from enum import Enum
from typing import List, Optional

import typer

from hem_cli.cli.common import (FormatOption, HemGroup, OutOption, ParamsOption, PlotOption, UnitOption,
                                check_outputs, command_line, read_input_set, render)

app = typer.Typer(cls=HemGroup, no_args_is_help=True,
                  help="Identify inertia and linear and quadratic resistance by least squares.")


class Method(str, Enum):
    integral = "integral"
    derivative = "derivative"


class StderrMethod(str, Enum):
    sandwich = "sandwich"
    bootstrap = "bootstrap"


def register(root: typer.Typer) -> None:
    root.add_typer(app, name="identify")


def inertia_track(
    ctx: typer.Context,
    records: List[str] = typer.Argument(..., help="Record CSVs: time, dp (or p1, p2) and q; several levels are fitted jointly."),
    method: Method = typer.Option(Method.integral, "--method", help="integral (no derivative of Q) or derivative (Savitzky-Golay)."),
    fix: Optional[List[str]] = typer.Option(None, "--fix", help="Hold a parameter: NAME=VALUE, e.g. Ri2=0 or Ri1=1e8N*s/m^5 (a bare value is SI: kg/m^4, N*s/m^5, N*s^2/m^8; repeatable)."),
    strict: bool = typer.Option(False, "--strict", help="Exit 4 on any identifiability warning."),
    resample: bool = typer.Option(False, "--resample", help="Resample non-uniform time onto a uniform grid."),
    flow_from: Optional[str] = typer.Option(None, "--flow-from", help="x,p1: reconstruct Qi = Ap dx/dt - C1 dP1/dt (blocked decoupler; needs C1, Ap in the set)."),
    min_frequency: str = typer.Option("1Hz", "--min-frequency", help="Lowest excitation frequency (a bare number is Hz; 0.1 Hz .. 1 kHz); a record must span 3 periods."),
    max_frequency: Optional[str] = typer.Option(None, "--max-frequency", help="Top of the excitation band, above --min-frequency (default: estimated)."),
    stderr_method: StderrMethod = typer.Option(StderrMethod.sandwich, "--stderr", help="Block HAC sandwich or block bootstrap."),
    length: Optional[str] = typer.Option(None, "--length", help="Track length, for the cross-check Ii = rho L / A, e.g. 200mm, with its unit."),
    area: Optional[str] = typer.Option(None, "--area", help="Track cross-section area, for the cross-checks, e.g. 1cm^2, with its unit."),
    density: Optional[str] = typer.Option(None, "--density", help="Fluid density (default fluid.density of the set; with its unit, e.g. 1070kg/m^3)."),
    viscosity: Optional[str] = typer.Option(None, "--viscosity", help="Fluid viscosity (default fluid.viscosity of the set; with its unit, e.g. 5mPa*s)."),
    unit: Optional[List[str]] = UnitOption,
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Inertia track: Ii, Ri1, Ri2 from P1 - P2 = Ii dQi/dt + (Ri1 + Ri2 |Qi|) Qi.

    Example: hem identify inertia-track data/track_level1.csv data/track_level2.csv data/track_level3.csv -o mount.yaml
    """
    from hem_cli.steps.identification import identify_track

    check_outputs({"-o/--out": out, "--plot": plot}, {"RECORDS": records, "--params": params}, in_place="--params")
    result = identify_track(lambda: read_input_set(params), records=records, method=method.value, fix=fix, strict=strict,
                            resample=resample, flow_from=flow_from, min_frequency=min_frequency,
                            max_frequency=max_frequency, stderr_method=stderr_method.value, length=length, area=area,
                            density=density, viscosity=viscosity, unit=unit, command=command_line(ctx))
    render(result, out=out, fmt=fmt, plot=plot, gate_where="identify inertia-track (--strict)")


def decoupler(
    ctx: typer.Context,
    records: List[str] = typer.Argument(..., help="Record CSVs: time, dp (or p1, p2) and q (free decoupler, plate inside its gap)."),
    method: Method = typer.Option(Method.integral, "--method", help="integral (no derivative of Q) or derivative (Savitzky-Golay)."),
    fix: Optional[List[str]] = typer.Option(None, "--fix", help="Hold a parameter: NAME=VALUE, e.g. Rd2=0 or Rd1=4e6N*s/m^5 (a bare value is SI: kg/m^4, N*s/m^5, N*s^2/m^8; repeatable)."),
    strict: bool = typer.Option(False, "--strict", help="Exit 4 on any identifiability warning."),
    resample: bool = typer.Option(False, "--resample", help="Resample non-uniform time onto a uniform grid."),
    min_frequency: str = typer.Option("1Hz", "--min-frequency", help="Lowest excitation frequency (a bare number is Hz; 0.1 Hz .. 1 kHz); a record must span 3 periods."),
    max_frequency: Optional[str] = typer.Option(None, "--max-frequency", help="Top of the excitation band, above --min-frequency (default: estimated)."),
    stderr_method: StderrMethod = typer.Option(StderrMethod.sandwich, "--stderr", help="Block HAC sandwich or block bootstrap."),
    mass: Optional[str] = typer.Option(None, "--mass", help="Plate mass, for the cross-check Id = m / Ad^2, e.g. 10g, with its unit."),
    area: Optional[str] = typer.Option(None, "--area", help="Plate area Ad (default decoupler.Ad of the set; with its unit)."),
    unit: Optional[List[str]] = UnitOption,
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Free decoupler: Id, Rd1, Rd2 from P1 - P2 = Id dQd/dt + (Rd1 + Rd2 |Qd|) Qd.

    The cross-check Id = m / Ad^2 counts only the plate; the identified Id is larger because
    fluid moves with the plate.

    Example: hem identify decoupler data/decoupler_level1.csv data/decoupler_level2.csv data/decoupler_level3.csv -o mount.yaml
    """
    from hem_cli.steps.identification import identify_decoupler

    check_outputs({"-o/--out": out, "--plot": plot}, {"RECORDS": records, "--params": params}, in_place="--params")
    result = identify_decoupler(lambda: read_input_set(params), records=records, method=method.value, fix=fix,
                                strict=strict, resample=resample, min_frequency=min_frequency,
                                max_frequency=max_frequency, stderr_method=stderr_method.value, mass=mass, area=area,
                                unit=unit, command=command_line(ctx))
    render(result, out=out, fmt=fmt, plot=plot, gate_where="identify decoupler (--strict)")


app.command("inertia-track")(inertia_track)
app.command("decoupler")(decoupler)
