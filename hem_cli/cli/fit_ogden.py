"""`hem fit-ogden`: N-term Ogden constants from stress-stretch curves."""

from __future__ import annotations

from enum import Enum
from typing import List, Optional

import typer

from hem_cli.cli.common import (FormatOption, OutOption, ParamsOption, PlotOption, UnitOption, check_outputs,
                                command_line, emit_set, gate, inputs_of, parse_units_option, read_input_set, warn)
from hem_cli.errors import InputError


class Weighting(str, Enum):
    relative = "relative"
    absolute = "absolute"


class Export(str, Enum):
    abaqus = "abaqus"


# --stability-range: stretches of the Drucker check; beyond these lambda^alpha overflows for the
# fitted exponents (|alpha| up to 12), and no rubber test reaches them
STRETCH_LIMITS = (0.01, 100.0)
MAX_ROWS = 100_000  # points of one load case: the multi-start fit takes about 40 s and 0.3 GB at this many


def register(app: typer.Typer) -> None:
    app.command("fit-ogden")(fit_ogden)


def load_case(path: str, mode: str, units: dict):
    """A LoadCase from a CSV with stretch (or engineering strain) and nominal stress columns."""
    from hem_cli.core.ogden import LoadCase
    from hem_cli.tables import read_table

    table = read_table(path, units=units, max_rows=MAX_ROWS)
    name, values = table.require("stretch", "strain", what="stretch or strain")
    stretch = values + 1.0 if name == "strain" else values
    _, stress = table.require("stress")
    return LoadCase(mode, stretch, stress, source=path, lines=table.lines())


def fit_ogden(
    ctx: typer.Context,
    uniaxial: Optional[str] = typer.Option(None, "--uniaxial", help="Uniaxial tension/compression CSV (compression: stretch < 1, stress < 0)."),
    biaxial: Optional[str] = typer.Option(None, "--biaxial", help="Equibiaxial tension CSV."),
    shear: Optional[str] = typer.Option(None, "--shear", help="Pure shear (planar tension) CSV."),
    terms: int = typer.Option(3, "--terms", help="Number of Ogden terms N (1..6)."),
    weighting: Weighting = typer.Option(Weighting.relative, "--weighting", help="Residuals relative to the data (as Abaqus) or absolute."),
    stability_range: str = typer.Option("0.2:8", "--stability-range", help="Stretch range lo:hi of the Drucker stability check (within 0.01:100)."),
    min_r2: Optional[float] = typer.Option(None, "--min-r2", help="Exit 4 when any load case fits worse (0..1; result still written)."),
    export: Optional[Export] = typer.Option(None, "--export", help="Also print the constants for abaqus (mu_i = mu_n alpha_n / 2) on stderr."),
    unit: Optional[List[str]] = UnitOption,
    params: Optional[str] = ParamsOption,
    out: Optional[str] = OutOption,
    fmt=FormatOption,
    plot: Optional[str] = PlotOption,
) -> None:
    """Fit N-term Ogden constants to stress-stretch curves; writes rubber.ogden.

    Convention: W = sum mu_n/alpha_n (l1^a_n + l2^a_n + l3^a_n - 3), mu0 = 0.5 sum mu_n alpha_n.
    Columns: stretch (or engineering strain = stretch - 1) and nominal stress, with units in the
    header, e.g. 'stretch,nominal_stress_MPa' or 'strain [-],stress [MPa]'.

    Example:

      hem fit-ogden --uniaxial data/treloar1944_uniaxial.csv --biaxial data/treloar1944_equibiaxial.csv
      --shear data/treloar1944_pureshear.csv -o mount.yaml
    """
    from hem_cli.core.ogden import MAX_TERMS, fit_ogden as core_fit
    from hem_cli.params import entry, merge, provenance_record
    from hem_cli.units import check_count, check_number, parse_option_range

    files = {"uniaxial": uniaxial, "biaxial": biaxial, "shear": shear}
    check_outputs({"-o/--out": out, "--plot": plot}, {**{f"--{m}": f for m, f in files.items()}, "--params": params},
                  in_place="--params")
    if not any(files.values()):
        raise InputError("give at least one load case", where="fit-ogden", hint="--uniaxial U.csv, --biaxial B.csv or --shear S.csv")
    check_count(terms, where="--terms", hi=MAX_TERMS)
    lo, hi = parse_option_range(stability_range, "1", where="--stability-range", bare="1", lo=STRETCH_LIMITS[0],
                                hi=STRETCH_LIMITS[1], example="0.2:8")
    if min_r2 is not None:  # NaN would turn the gate off (every comparison with it is false)
        check_number(min_r2, where="--min-r2", lo=0.0, hi=1.0)
    units = parse_units_option(unit)
    pset = read_input_set(params)
    cases = [load_case(path, mode, units) for mode, path in files.items() if path]

    fit = core_fit(cases, n_terms=terms, weighting=weighting.value, stability_range=(lo, hi))

    failures = []
    if min_r2 is not None:
        failures = [f"{c.mode} R^2 {c.r2:.4f} < --min-r2 {min_r2}" for c in fit.cases if c.r2 < min_r2]
    if not fit.converged:
        failures.append("the final least-squares polish did not converge")
    record = provenance_record(
        command_line(ctx),
        inputs=inputs_of(*[c.source for c in cases]),
        method=f"{fit.n_terms}-term Ogden, {fit.weighting} residuals, variable projection from {fit.n_starts} seeded starts, joint polish",
        quality=quality_of(fit),
        warnings=fit.warnings + tuple(failures),
    )
    updates = {
        "rubber.ogden.mu": entry(fit.mu, "rubber.ogden.mu", stderr=fit.mu_stderr),
        "rubber.ogden.alpha": entry(fit.alpha, "rubber.ogden.alpha", stderr=fit.alpha_stderr),
        "rubber.ogden.mu0": entry(fit.mu0, "rubber.ogden.mu0", stderr=fit.mu0_stderr),
    }
    result = merge(pset, updates, record=record, record_prefix="fit-ogden", text={"rubber.ogden.convention": "ogden"})
    for w in fit.warnings:
        warn(w)
    if export == Export.abaqus:
        typer.echo(abaqus_block(fit), err=True)
    if plot:
        from hem_cli.plots.ogden import plot_ogden_fit

        plot_ogden_fit(fit, cases, plot)
    emit_set(result, out=out, fmt=fmt, summary=lambda console: console.print(fit_table(fit)))
    gate(failures, "fit-ogden")


def quality_of(fit) -> dict:
    return {
        "r2": min(c.r2 for c in fit.cases),
        "rms_rel": max(c.rms_rel for c in fit.cases),
        "n": sum(c.n for c in fit.cases),
        "cost": fit.cost,
        "condition_number": fit.condition_number,
        "cases": {c.mode: {"source": c.source, "n": c.n, "r2": c.r2, "rms_rel": c.rms_rel, "max_rel": c.max_rel}
                  for c in fit.cases},
        "stability": {s.mode: ("stable" if s.stable else f"unstable from stretch {s.first_unstable_stretch:.4g}")
                      for s in fit.stability},
        "stability_range": list(fit.stability[0].stretch_range) if fit.stability else None,
    }


def abaqus_block(fit) -> str:
    """The constants as an Abaqus *HYPERELASTIC, OGDEN data block (mu_i, alpha_i pairs, D_i = 0)."""
    values = []
    for mu_i, a in zip(fit.abaqus_mu, fit.alpha):
        values += [f"{mu_i:.6g}", f"{a:.6g}"]
    values += ["0."] * fit.n_terms
    lines = [", ".join(values[i:i + 8]) for i in range(0, len(values), 8)]
    return "\n".join(["** Ogden constants, Abaqus convention W = sum 2 mu_i/alpha_i^2 (...), mu_i [Pa]",
                      f"*HYPERELASTIC, OGDEN, N={fit.n_terms}", *lines])


def fit_table(fit):
    from rich.table import Table

    table = Table(title=f"Ogden fit, N={fit.n_terms}, {fit.weighting}: cost {fit.cost:.4g}, "
                        f"mu0 {fit.mu0 / 1e6:.5g} MPa, cond {fit.condition_number:.3g}", title_justify="left")
    for column in ("term", "mu [MPa]", "stderr", "alpha", "stderr "):
        table.add_column(column, justify="right")
    for n, (m, sm, a, sa) in enumerate(zip(fit.mu, fit.mu_stderr, fit.alpha, fit.alpha_stderr), start=1):
        table.add_row(str(n), f"{m / 1e6:.5g}", "-" if sm is None else f"{sm / 1e6:.2g}", f"{a:.5g}", "-" if sa is None else f"{sa:.2g}")
    for c in fit.cases:
        table.add_row(c.mode, f"R^2 {c.r2:.4f}", f"n {c.n}", f"rms {100 * c.rms_rel:.2f}%", f"max {100 * c.max_rel:.2f}%")
    for s in fit.stability:
        table.add_row(s.mode, "stable" if s.stable else f"unstable at {s.first_unstable_stretch:.3g}", "", "", "")
    return table
