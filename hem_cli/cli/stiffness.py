"""`hem stiffness`: static stiffness Ks of the rubber spring, dynamic stiffness Kr and the rubber's
damping (a Maxwell chain by default, fitted to a loss angle or to a dynamic test)."""

from __future__ import annotations

from enum import Enum
from typing import List, Optional

import typer

from hem_cli.cli.common import (FormatOption, OutOption, ParamsOption, PlotOption, UnitOption, check_outputs,
                                command_line, read_input_set, render)
from hem_cli.errors import InputError

# option help shared with `hem fe stiffness`
LOSS_ANGLE_HELP = ("Rubber loss angle, e.g. 4deg (a bare number is deg): the causal Maxwell chain of that constant "
                   "loss angle with |K*| = Kr at --at-frequency (rubber.chain); with --damping hysteretic the loss "
                   "factor tan(phi); with --damping viscous, Br = Kr tan(phi) / (2 pi f) at --at-frequency.")


AT_FREQUENCY_HELP = ("Frequency the loss angle was measured at, e.g. 10Hz (a bare number is Hz; 0.1 Hz .. 1 kHz): "
                     "the chain's reference frequency, |K*| = Kr there (default 10 Hz); needed with --damping "
                     "viscous, recorded with hysteretic.")


DAMPING_HELP = ("How --loss-angle damps the rubber: chain (the default: a causal generalized Maxwell chain, "
                "rubber.chain), viscous (the paper's rubber.Br, its loss angle growing with frequency) or hysteretic "
                "(rubber.loss_factor, frequency domain only); or a viscous Br with its unit, e.g. 500N*s/m (then no "
                "--loss-angle).")


LOSS_FACTOR_HELP = "Hysteretic loss factor eta (0..1) given directly, as rubber.loss_factor (not with --loss-angle or a Br)."




class Branch(str, Enum):
    loading = "loading"
    unloading = "unloading"
    mean = "mean"


def register(app: typer.Typer) -> None:
    app.command("stiffness")(stiffness)


def stiffness(
    ctx: typer.Context,
    fd: Optional[str] = typer.Argument(None, metavar="FD.csv", help="Force-displacement CSV: columns displacement and force, with units (optional with --dynamic)."),
    window: Optional[str] = typer.Option(None, "--range", help="Displacement window lo:hi of the least-squares line, e.g. 0:5mm (default: the whole branch; a bare number is m)."),
    at: Optional[str] = typer.Option(None, "--at", help="Ks = tangent at this displacement, e.g. 2mm (local cubic fit)."),
    at_force: Optional[str] = typer.Option(None, "--at-force", help="Ks = tangent where the branch reaches this force, e.g. 2000N."),
    branch: Branch = typer.Option(Branch.loading, "--branch", help="Branch of a test loop: loading, unloading, or the mean of both."),
    factor: float = typer.Option(1.4, "--factor", help="Dynamic factor, Kr = factor Ks (warning outside 1.2..1.6; at most 10)."),
    loss_angle: Optional[str] = typer.Option(None, "--loss-angle", help=LOSS_ANGLE_HELP),
    at_frequency: Optional[str] = typer.Option(None, "--at-frequency", help=AT_FREQUENCY_HELP),
    damping: Optional[str] = typer.Option(None, "--damping", help=DAMPING_HELP),
    loss_factor: Optional[float] = typer.Option(None, "--loss-factor", help=LOSS_FACTOR_HELP),
    dynamic: Optional[str] = typer.Option(None, "--dynamic", metavar="DYN.csv", help="Dynamic test of the rubber spring alone: columns frequency and K_dyn with loss_angle (or K_storage with K_loss), with units; rows of several amplitudes are fitted together. Fits the Maxwell chain (rubber.chain, with standard errors); Kr = |K*| at --at-frequency (default 10 Hz)."),
    min_r2: Optional[float] = typer.Option(None, "--min-r2", help="Exit 4 when R^2 of the line is below this (0..1; result still written)."),
    unit: Optional[List[str]] = UnitOption,
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Static stiffness Ks of the rubber spring from a force-displacement test; writes rubber.Ks,
    rubber.dynamic_factor, rubber.Kr and the rubber's damping (rubber.chain, rubber.Br or
    rubber.loss_factor).

    Ks is the slope of a least-squares line F = Ks x + F0 over --range, or the tangent dF/dx at an
    operating point (--at or --at-force, local cubic fit). A test loop (loading out to a
    turning point, then unloading) is recognised: the loading branch is used unless --branch says
    otherwise, and the loop's hysteresis is reported. Kr = --factor Ks; Kr carries Ks's standard
    error times the factor.

    The rubber's damping: --loss-angle phi gives, by default (--damping chain), the causal
    generalized Maxwell chain of that constant loss angle (rubber.chain: ten branches over 0.01 Hz -
    10 kHz, |K*| = Kr and the angle phi at --at-frequency, default 10 Hz), which every command takes
    into the time domain (FMU, state space, stepped test). --damping viscous gives the paper's
    viscous Br = Kr tan(phi) / (2 pi f) at --at-frequency f (rubber.Br), whose loss angle grows with
    frequency (the manual, "hem stiffness"); --damping hysteretic the loss factor eta = tan(phi), the same
    angle at every frequency (rubber.loss_factor; frequency domain only). --damping 500N*s/m gives a
    viscous Br, --loss-factor an eta directly. The set keeps one form: writing one drops the others,
    with a warning.

    With --dynamic DYN.csv (a dynamic test of the rubber spring alone) the chain is fitted to the
    measured K* instead (nonnegative least squares on fixed log-spaced tau, standard errors from the
    residuals); Kr = |K*| at --at-frequency, and with FD.csv the factor Kr / Ks.

    Example:

      hem stiffness data/spring_fd.csv --range 0:8mm --loss-angle 4deg --at-frequency 10Hz -o mount.yaml
    """
    from hem_cli.steps.rubber import stiffness as step

    check_outputs({"-o/--out": out, "--plot": plot}, {"FD.csv": fd, "--dynamic": dynamic, "--params": params},
                  in_place="--params")
    if fd is None and dynamic is None:  # a usage error (exit 2), as a missing argument is
        from typer._click.exceptions import UsageError

        raise UsageError("missing argument FD.csv (a force-displacement test), or --dynamic DYN.csv, or both")
    if dynamic is not None and fd is None and plot:
        raise InputError("--plot draws the force-displacement fit: it needs FD.csv", where="--plot")
    result = step(lambda: read_input_set(params), fd=fd, window=window, at=at, at_force=at_force, branch=branch.value,
                  factor=factor, loss_angle=loss_angle, at_frequency=at_frequency, damping=damping,
                  loss_factor=loss_factor, dynamic=dynamic, min_r2=min_r2, unit=unit, command=command_line(ctx))
    render(result, out=out, fmt=fmt, plot=plot, gate_where="stiffness")
