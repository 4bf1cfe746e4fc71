"""`hem sweep --mass M --force F` and `hem simulate --mass M --force F`: an engine on the mount
(`core.engine`). The options are parsed and checked here; the sweep and simulate commands call in."""

from __future__ import annotations

from typing import Optional

import typer

from hem_cli.cli.common import warn, write_text_result
from hem_cli.errors import NotTrustworthy

MassOption = typer.Option(None, "--mass", help="An engine on the mount: its mass with unit, e.g. 60kg "
                          "(needs --force). Gravity m g preloads the mount (static deflection through rubber.Ks, the "
                          "fluid at rest); the mass then moves about that state under F0 sin(wt).")
ForceOption = typer.Option(None, "--force", help="With --mass: the peak F0 of the exciting force F0 sin(wt) on the mass, "
                           "with unit, e.g. 100N.")


def _usage(message: str):
    from typer._click.exceptions import UsageError

    return UsageError(message)


def engine_wanted(mass: Optional[str], force: Optional[str], others: dict) -> bool:
    """True when --mass and --force are given, False when neither is. Usage error (exit 2) for
    one without the other, or with an option (`others`: option -> value, None or False when not
    given) that a force-driven run does not take."""
    if mass is None and force is None:
        return False
    if mass is None or force is None:
        given, missing = ("--mass", "--force") if force is None else ("--force", "--mass")
        raise _usage(f"{given} needs {missing} (the excitation is a force on a mass)")
    for option, value in others.items():
        if value is not None and value is not False:
            raise _usage(f"{option} does not go with --mass (the mass is driven by --force)")
    return True


def engine_of(pset, model, mass: str, force: str):
    """The `core.engine.Engine` of --mass and --force (bad values: exit 3); Ks is rubber.Ks, else
    rubber.Kr."""
    from hem_cli.core.engine import MAX_FORCE, MAX_MASS, Engine
    from hem_cli.units import parse_option

    m = parse_option(mass, "kg", where="--mass", sign="positive", hi=MAX_MASS, example="60kg",
                     why="an engine or a cab on one mount")
    F0 = parse_option(force, "N", where="--force", sign="positive", hi=MAX_FORCE, example="100N")
    Ks = pset.value("rubber.Ks") or model.Kr
    return Engine(mass=m, force=F0, Ks=float(Ks))


def preload_note(pset, engine) -> None:
    """The warning that the set's mount.preload is not used: with --mass the preload is m g."""
    preload = pset.value("mount.preload", 0.0)
    W = engine.mass * engine.g
    if preload and abs(preload - W) > 0.01 * W:
        warn(f"mount.preload = {preload:g} N is not used: with --mass the preload is m g = {W:.4g} N")


def _header(engine, result, what: str) -> str:
    return (f"hem {what}: mass {engine.mass:g} kg, force {engine.force:g} N peak; preload m g = "
            f"{engine.mass * engine.g:.6g} N (g = {engine.g:g} m/s^2), static deflection "
            f"{result.static_deflection * 1e3:.6g} mm (rubber.Ks {engine.Ks / 1e3:.6g} N/mm, the fluid at rest), "
            f"static pressure {result.static_pressure / 1e3:.6g} kPa")


def forced_sweep_command(mount, engine, freqs, *, linear: bool, out, fmt: str, plot, title: str) -> None:
    """The sweep of the `core.mount.Mount` with the mass: CSV (or JSON, or a table on a
    terminal), the plot, exit 4 where a point did not converge. The static state is the mass's
    (m g), so of the mount's conditions only its vapour pressure is used."""
    from hem_cli.core.engine import forced_sweep
    from hem_cli.io.forced_csv import FORCED_COLUMNS, forced_csv, forced_rows

    from hem_cli.cli.render import json_rows, output_format

    result = forced_sweep(mount.params, engine, freqs, linear=linear)
    for w in result.warnings:
        warn(w)
    rows = forced_rows(result, mount.vapour_pressure)
    _cavitation_warning(rows, mount.vapour_pressure)
    if plot:
        from hem_cli.plots.transmissibility import plot_transmissibility

        reference = None if linear else forced_sweep(mount.params, engine, freqs, linear=True)
        plot_transmissibility(result, plot, title=title, linear=reference)
    resolved = output_format(fmt, out)
    if resolved == "json":
        write_text_result(json_rows(FORCED_COLUMNS, rows), out)
    elif resolved == "table" and not out:
        from rich.console import Console

        Console().print(_forced_table(rows, f"{title}: {engine.mass:g} kg, {engine.force:g} N peak, static deflection "
                                            f"{result.static_deflection * 1e3:.4g} mm"))
    else:
        write_text_result(forced_csv(rows, _header(engine, result, "sweep")), out)
    bad = [i for i, r in enumerate(rows) if not r[16]]
    if bad:
        raise NotTrustworthy(f"{len(bad)} points did not converge: " + ", ".join(f"{rows[i][0]:.4g} Hz" for i in bad[:8]),
                             where="sweep", hint="their residual column says how far from periodic they are")


def _cavitation_warning(rows, vapour: float) -> None:
    boil = [r[0] for r in rows if r[-1]]
    if boil:
        warn(f"cavitation: the upper chamber's absolute pressure falls below the fluid's vapour pressure "
             f"{vapour / 1e3:.3g} kPa at {len(boil)} frequencies ({', '.join(f'{f:.4g} Hz' for f in boil[:6])}), where "
             "the LP model's incompressible fluid does not hold")


def _forced_table(rows, title: str):
    """The forced sweep's main columns as a table for a terminal."""
    from rich import box
    from rich.markup import escape
    from rich.table import Table

    table = Table(box=box.SIMPLE_HEAD, pad_edge=False, title=title)
    keep = {0: "f\n[Hz]", 4: "|T|\n[-]", 5: "phase T\n[deg]", 6: "|X1|\n[mm]", 7: "phase X1\n[deg]",
            9: "Kd\n[N/mm]", 10: "loss\n[deg]", 15: "state", 16: "conv."}
    for name in keep.values():
        table.add_column(escape(name), justify="right", no_wrap=True)
    for r in rows:
        table.add_row(*(f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k]).lower() for k in keep))
    return table


HISTORY_COLUMNS = ("time [s]", "x [mm]", "F [N]", "Fe [N]", "P1 [kPa]", "P2 [kPa]", "Qi [cm^3/s]", "Qd [cm^3/s]",
                   "xd [mm]")


def forced_simulate_command(model, engine, f: float, cycles: int, out, plot) -> None:
    """Time histories of the mass on the mount (`model`, the LPParams) over `cycles` steady periods."""
    from hem_cli.core.engine import forced_simulate

    h = forced_simulate(model, engine, f, cycles=cycles)
    p = h.point
    for w in p.warnings:
        warn(w)
    T, X = complex(p.T[0]), complex(p.X[0])
    import numpy as np

    lines = [f"# {_header(engine, p, 'simulate')}; {f:g} Hz: transmissibility {abs(T):.6g} at "
             f"{np.degrees(np.angle(T)):.6g} deg, x amplitude {abs(X) * 1e3:.6g} mm, state {p.state[0]}",
             ",".join(HISTORY_COLUMNS)]
    scale = (1.0, 1e3, 1.0, 1.0, 1e-3, 1e-3, 1e6, 1e6, 1e3)
    series = (h.t, h.x, h.F, h.Fe, h.P1, h.P2, h.Qi, h.Qd, h.xd)
    for i in range(len(h.t)):
        lines.append(",".join(f"{s[i] * k:.10g}" for s, k in zip(series, scale)))
    if plot:
        from hem_cli.plots.transmissibility import plot_forced_history

        plot_forced_history(h, plot, gap=None if model.decoupler is None else model.decoupler.gap)
    write_text_result("\n".join(lines) + "\n", out)
    if not p.converged[0]:
        raise NotTrustworthy(f"the steady state at {f:g} Hz did not converge (residual {p.residual[0]:.3g})",
                             where="simulate")


__all__ = ["MassOption", "ForceOption", "engine_wanted", "engine_of", "preload_note", "forced_sweep_command",
           "forced_simulate_command"]
