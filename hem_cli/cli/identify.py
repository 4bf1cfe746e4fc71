"""`hem identify inertia-track|decoupler`: inertia and resistances from pressure and flow records."""

from __future__ import annotations

from enum import Enum
from typing import List, Optional

import typer

from hem_cli.cli.common import (FormatOption, HemGroup, OutOption, ParamsOption, PlotOption, UnitOption,
                                check_outputs, command_line, emit_set, gate, inputs_of, parse_units_option, read_input_set, warn)
from hem_cli.errors import InputError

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


SECTION = {"inertia-track": "inertia_track", "decoupler": "decoupler"}
MAX_ROWS = 10_000_000  # samples of one record: 1.3 GB peak at this many (benchmarks/bench_identify.py)
MAX_RESAMPLED = 20_000_000  # samples of a --resample grid (its span over the median time step)


def read_record(path: str, units: dict, *, flow_from: str | None, pset, resample: bool):
    """A Record (t, dp = p1 - p2, q) from a CSV; q reconstructed with --flow-from x,p1 if asked."""
    import numpy as np

    from hem_cli.core.identify import Record, flow_from_displacement, resample_uniform
    from hem_cli.tables import read_table

    table = read_table(path, units=units, max_rows=MAX_ROWS)
    _, t = table.require("time")
    if table.has("dp"):
        dp = table.get("dp")
    elif table.has("p1") and table.has("p2"):
        dp = table.get("p1")  # a new array: subtract in place, no third 10^7-row temporary
        dp -= table.get("p2")
    else:
        raise InputError("needs a dp column, or p1 and p2", where=f"{path}:{table.header_line}",
                         hint="headers like 'dp [kPa]' or 'p1 [kPa],p2 [kPa]'")
    if flow_from:
        if flow_from.replace(" ", "") != "x,p1":
            raise InputError(f"'{flow_from}': only x,p1 is supported", where="--flow-from")
        _, x = table.require("displacement", what="x (displacement)")
        _, p1 = table.require("p1")
        q = None
    else:
        _, q = table.require("q", what="q (flow)")
    if resample:
        d = np.diff(t)
        if d.size and (d.max() - d.min()) > 0.01 * np.mean(d):
            dt = float(np.median(d)) if d.min() > 0 else None  # else resample_uniform says what is wrong
            if dt is not None and (t[-1] - t[0]) / dt >= MAX_RESAMPLED:
                raise InputError(f"--resample: {t[-1] - t[0]:.6g} s at the median time step {dt:.6g} s would be "
                                 f"{(t[-1] - t[0]) / dt:.3g} samples; hem resamples at most {MAX_RESAMPLED:,}",
                                 where=path, hint="check the time column (a time far from the others?)")
            signals = (dp, q) if q is not None else (dp, x, p1)
            t, *signals = resample_uniform(t, *signals, dt=dt, source=path)
            if q is not None:
                dp, q = signals
            else:
                dp, x, p1 = signals
            warn(f"{path}: resampled onto a uniform grid of {len(t)} samples")
    if q is None:
        q = flow_from_displacement(t, x, p1, pset.require("chamber.Ap"), pset.require("chamber.C1"), source=path)
    return Record(t, dp, q, source=path)


def parse_fix(values: List[str] | None, names: tuple[str, ...]) -> dict[str, float]:
    """--fix NAME=VALUE (value with a unit, or a bare number in SI) -> {name: SI value}; the inertia
    must be positive, the resistances non-negative (as the LP model requires)."""
    from hem_cli.core.identify import UNITS
    from hem_cli.units import parse_option

    fixed = {}
    for item in values or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise InputError(f"'{item}' is not NAME=VALUE", where="--fix", hint=f"e.g. --fix {names[2]}=0")
        if name not in names:
            raise InputError(f"'{name}' is not a parameter here; one of {', '.join(names)}", where="--fix")
        unit = UNITS[names.index(name)]
        fixed[name] = parse_option(value, unit, where=f"--fix {name}", bare=unit,
                                   sign="positive" if name == names[0] else "non-negative", example=f"{name}=0")
    return fixed


def parse_band(min_frequency: str, max_frequency: Optional[str]) -> tuple[float, float | None]:
    """--min-frequency, --max-frequency [Hz] (each as units.parse_frequency), min below max."""
    from hem_cli.units import parse_frequency, quoted

    fmin = parse_frequency(min_frequency, where="--min-frequency")
    fmax = parse_frequency(max_frequency, where="--max-frequency") if max_frequency else None
    if fmax is not None and not fmin < fmax:
        raise InputError(f"{quoted(max_frequency)} is not above --min-frequency {quoted(min_frequency)}",
                         where="--max-frequency")
    return fmin, fmax


def positive_option(text: Optional[str], unit: str, option: str, example: str) -> float | None:
    """An optional positive quantity with its unit (a bare number is refused: no default is
    documented), in SI `unit`, or None when not given."""
    from hem_cli.units import parse_option

    return None if text is None else parse_option(text, unit, where=option, sign="positive", example=example)


def _identify(ctx, kind: str, records: List[str], method: Method, fix, strict: bool, resample: bool,
              flow_from, min_frequency: str, max_frequency: Optional[str], stderr_method: StderrMethod,
              cross_check, unit, params, out, fmt, plot) -> None:
    from hem_cli.core.identify import NAMES, identify
    from hem_cli.params import entry, merge, provenance_record

    check_outputs({"-o/--out": out, "--plot": plot}, {"RECORDS": records, "--params": params}, in_place="--params")
    names = NAMES[kind]
    fixed = parse_fix(fix, names)
    units = parse_units_option(unit)
    fmin, fmax = parse_band(min_frequency, max_frequency)
    pset = read_input_set(params)
    checks = cross_check(pset)
    recs = [read_record(p, units, flow_from=flow_from, pset=pset, resample=resample) for p in records]

    try:
        result = identify(recs, kind=kind, method=method.value, fixed=fixed, min_frequency=fmin, max_frequency=fmax,
                          stderr=stderr_method.value)
    except InputError as exc:  # the core names its arguments; the user typed options
        raise exc.renamed({"min_frequency": "--min-frequency", "max_frequency": "--max-frequency"}) from None

    section = SECTION[kind]
    updates = {f"{section}.{e.name}": entry(e.value, f"{section}.{e.name}", stderr=None if e.fixed else e.stderr)
               for e in result.estimates}
    quality = {
        "r2": result.r2, "nrmse": result.nrmse, "n": result.n_samples, "records": result.n_records,
        "condition_number": result.condition_number, "stderr_method": result.stderr_method,
        "estimates": {e.name: {"value": e.value, "stderr": e.stderr, "ci95": list(e.ci95), "fixed": e.fixed,
                               "identifiable": e.identifiable} for e in result.estimates},
        "correlation": [[float(c) for c in row] for row in result.correlation],
    }
    uncertainty = {f"{section}.{e.name}": "fixed with --fix, no uncertainty" for e in result.estimates if e.fixed}
    record = provenance_record(
        command_line(ctx), inputs=inputs_of(*records),
        method=f"{method.value} least squares on dp = I dQ/dt + (R1 + R2|Q|) Q, {result.n_records} records jointly",
        quality=quality, warnings=result.warnings,
        **({"cross_check": checks} if checks else {}), **({"uncertainty": uncertainty} if uncertainty else {}),
    )
    merged = merge(pset, updates, record=record, record_prefix=f"identify-{kind}")
    for w in result.warnings:
        warn(w)
    if plot:
        from hem_cli.plots.identify import plot_identification

        plot_identification(result, recs, plot)
    emit_set(merged, out=out, fmt=fmt, summary=lambda console: console.print(estimates_table(result, checks)))
    failures = [w for w in result.warnings] if strict else []
    gate(failures, f"identify {kind} (--strict)")


def estimates_table(result, checks: dict | None):
    from rich.table import Table

    table = Table(title=f"identify {result.kind} ({result.method}): R^2 {result.r2:.4f}, NRMSE {result.nrmse:.3g}, "
                        f"cond {result.condition_number:.3g}", title_justify="left")
    for column in ("parameter", "value", "stderr", "95% interval", "unit", "", "cross-check"):
        table.add_column(column, justify="right" if column in ("value", "stderr") else "left")
    for e in result.estimates:
        flag = "fixed" if e.fixed else ("" if e.identifiable else "NOT IDENTIFIABLE")
        check = (checks or {}).get(e.name)
        table.add_row(e.name, f"{e.value:.5g}", "-" if e.fixed else f"{e.stderr:.2g}",
                      "" if e.fixed else f"{e.ci95[0]:.4g} .. {e.ci95[1]:.4g}", e.unit, flag,
                      "" if check is None else f"{check['value']:.4g} ({check['method']})")
    return table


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
    L, A = positive_option(length, "m", "--length", "200mm"), positive_option(area, "m^2", "--area", "1cm^2")
    rho, mu = positive_option(density, "kg/m^3", "--density", "1070kg/m^3"), positive_option(viscosity, "Pa*s", "--viscosity", "5mPa*s")
    if (L is None) != (A is None):
        raise InputError("the geometry cross-check needs both --length and --area", where="--length" if A is None else "--area")

    def cross_check(pset):
        if L is None:
            return None
        from hem_cli.core.identify import track_geometry_estimate

        est = track_geometry_estimate(L, A, pset.require("fluid.density") if rho is None else rho,
                                      pset.require("fluid.viscosity") if mu is None else mu)
        return {"Ii": {"value": est.Ii, "method": "rho L / A"}, "Ri1": {"value": est.Ri1, "method": "Hagen-Poiseuille 8 mu L / (pi r^4)"}}

    _identify(ctx, "inertia-track", records, method, fix, strict, resample, flow_from, min_frequency, max_frequency,
              stderr_method, cross_check, unit, params, out, fmt, plot)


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
    m, ad = positive_option(mass, "kg", "--mass", "10g"), positive_option(area, "m^2", "--area", "1cm^2")

    def cross_check(pset):
        if m is None:
            return None
        from hem_cli.core.identify import decoupler_mass_estimate

        est = decoupler_mass_estimate(m, pset.require("decoupler.Ad") if ad is None else ad)
        return {"Id": {"value": est.Id, "method": "plate mass / Ad^2"}}

    _identify(ctx, "decoupler", records, method, fix, strict, resample, None, min_frequency, max_frequency,
              stderr_method, cross_check, unit, params, out, fmt, plot)


app.command("inertia-track")(inertia_track)
app.command("decoupler")(decoupler)
