"""`hem stiffness`: static stiffness Ks of the rubber spring, dynamic stiffness Kr and damping Br."""

from __future__ import annotations

from enum import Enum
from typing import List, Optional

import typer

from hem_cli.cli.common import (FormatOption, OutOption, ParamsOption, PlotOption, UnitOption, check_outputs,
                                command_line, emit_set, gate, inputs_of, parse_units_option, read_input_set, warn)
from hem_cli.cli.stiffness_result import (AT_FREQUENCY_HELP, DAMPING_HELP, LOSS_ANGLE_HELP, LOSS_FACTOR_HELP,
                                          STIFFNESS_OPTIONS, check_dynamics_options, damping_text, dropped_damping, dynamics, method_of,
                                          parse_options, quality_of, stale_damping, summary_table, updates_of)
from hem_cli.errors import InputError

MAX_ROWS = 1_000_000  # rows of a force-displacement record (the fit holds about 200 bytes a row)


class Branch(str, Enum):
    loading = "loading"
    unloading = "unloading"
    mean = "mean"


def register(app: typer.Typer) -> None:
    app.command("stiffness")(stiffness)


def stiffness(
    ctx: typer.Context,
    fd: str = typer.Argument(..., metavar="FD.csv", help="Force-displacement CSV: columns displacement and force, with units."),
    window: Optional[str] = typer.Option(None, "--range", help="Displacement window lo:hi of the least-squares line, e.g. 0:5mm (default: the whole branch; a bare number is m)."),
    at: Optional[str] = typer.Option(None, "--at", help="Ks = tangent at this displacement, e.g. 2mm (local cubic fit)."),
    at_force: Optional[str] = typer.Option(None, "--at-force", help="Ks = tangent where the branch reaches this force, e.g. 2000N."),
    branch: Branch = typer.Option(Branch.loading, "--branch", help="Branch of a test loop: loading, unloading, or the mean of both."),
    factor: float = typer.Option(1.4, "--factor", help="Dynamic factor, Kr = factor Ks (warning outside 1.2..1.6; at most 10)."),
    loss_angle: Optional[str] = typer.Option(None, "--loss-angle", help=LOSS_ANGLE_HELP),
    at_frequency: Optional[str] = typer.Option(None, "--at-frequency", help=AT_FREQUENCY_HELP),
    damping: Optional[str] = typer.Option(None, "--damping", help=DAMPING_HELP),
    loss_factor: Optional[float] = typer.Option(None, "--loss-factor", help=LOSS_FACTOR_HELP),
    min_r2: Optional[float] = typer.Option(None, "--min-r2", help="Exit 4 when R^2 of the line is below this (0..1; result still written)."),
    unit: Optional[List[str]] = UnitOption,
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Static stiffness Ks of the rubber spring from a force-displacement test; writes rubber.Ks,
    rubber.dynamic_factor, rubber.Kr and the rubber's damping (rubber.loss_factor or rubber.Br).

    Ks is the slope of a least-squares line F = Ks x + F0 over --range, or the tangent dF/dx at an
    operating point (--at or --at-force, local cubic fit). A test loop (loading out to a
    turning point, then unloading) is recognised: the loading branch is used unless --branch says
    otherwise, and the loop's hysteresis is reported. Kr = --factor Ks; Kr carries Ks's standard
    error times the factor.

    The rubber's damping: --loss-angle phi gives the hysteretic loss factor eta = tan(phi), the
    same loss angle at every frequency (rubber.loss_factor; the LP model uses Br = eta Kr / w at
    each frequency w). With --damping viscous it gives the paper's viscous Br = Kr tan(phi) /
    (2 pi f) at --at-frequency f (rubber.Br), whose loss angle grows with frequency (README, "hem
    stiffness"). --damping 500N*s/m gives a viscous Br, --loss-factor an eta directly. The set keeps
    one form: writing one drops the other, with a warning.

    Example:

      hem stiffness data/spring_fd.csv --range 0:8mm --loss-angle 4deg --at-frequency 10Hz -o mount.yaml
    """
    from hem_cli.core.stiffness import static_stiffness
    from hem_cli.params import merge, provenance_record
    from hem_cli.tables import read_table
    from hem_cli.units import check_number

    check_outputs({"-o/--out": out, "--plot": plot}, {"FD.csv": fd, "--params": params}, in_place="--params")
    opts = parse_options(window, at, at_force, loss_angle, at_frequency, damping)
    check_dynamics_options(factor, loss_factor, opts)
    if min_r2 is not None:  # NaN would turn the gate off (every comparison with it is false)
        check_number(min_r2, where="--min-r2", lo=0.0, hi=1.0)
    units = parse_units_option(unit)
    pset = read_input_set(params)

    table = read_table(fd, units=units, max_rows=MAX_ROWS)
    _, x = table.require("displacement")
    _, f = table.require("force")
    try:
        ks = static_stiffness(x, f, window=opts["window"], at=opts["at"], at_force=opts["at_force"], branch=branch.value,
                              source=fd)
    except InputError as exc:
        raise exc.renamed(STIFFNESS_OPTIONS) from None
    dyn = dynamics(ks, opts, factor, loss_factor, "stiffness")
    dropped, dropped_warnings = dropped_damping(pset, dyn)
    warnings = list(ks.warnings) + list(dyn.warnings) + stale_damping(pset, dyn) + dropped_warnings
    failures = []
    if min_r2 is not None and ks.r2 < min_r2:
        failures.append(f"R^2 of the line {ks.r2:.4f} < --min-r2 {min_r2}")
    updates, uncertainty = updates_of(ks, dyn, opts)
    record = provenance_record(
        command_line(ctx),
        inputs=inputs_of(fd),
        method=method_of(ks, dyn),
        quality=quality_of(ks, dyn),
        warnings=tuple(warnings) + tuple(failures),
        uncertainty=uncertainty,
    )
    result = merge(pset, updates, record=record, record_prefix="stiffness", remove=dropped,
                   text=damping_text(dyn))
    for w in warnings:
        warn(w)
    if plot:
        from hem_cli.plots.stiffness import plot_stiffness

        plot_stiffness(ks, x, f, plot)
    emit_set(result, out=out, fmt=fmt, summary=lambda console: console.print(summary_table(ks, dyn)))
    gate(failures, "stiffness")
