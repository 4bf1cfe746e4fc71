"""`hem fit-ogden`: N-term Ogden constants from stress-stretch curves."""

from __future__ import annotations

from enum import Enum
from typing import List, Optional

import typer

from hem_cli.cli.common import (FormatOption, OutOption, ParamsOption, PlotOption, UnitOption, check_outputs,
                                command_line, read_input_set, render)


class Weighting(str, Enum):
    relative = "relative"
    absolute = "absolute"


class Export(str, Enum):
    abaqus = "abaqus"


def register(app: typer.Typer) -> None:
    app.command("fit-ogden")(fit_ogden)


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
    from hem_cli.steps.ogden import fit_ogden as step

    check_outputs({"-o/--out": out, "--plot": plot},
                  {"--uniaxial": uniaxial, "--biaxial": biaxial, "--shear": shear, "--params": params}, in_place="--params")
    result = step(lambda: read_input_set(params), uniaxial=uniaxial, biaxial=biaxial, shear=shear, terms=terms,
                  weighting=weighting.value, stability_range=stability_range, min_r2=min_r2, unit=unit,
                  command=command_line(ctx))
    abaqus = (lambda: typer.echo(abaqus_block(result.detail[0]), err=True)) if export == Export.abaqus else None
    render(result, out=out, fmt=fmt, plot=plot, gate_where="fit-ogden", after_warnings=abaqus)


def abaqus_block(fit) -> str:
    """The constants as an Abaqus *HYPERELASTIC, OGDEN data block (mu_i, alpha_i pairs, D_i = 0)."""
    values = []
    for mu_i, a in zip(fit.abaqus_mu, fit.alpha):
        values += [f"{mu_i:.6g}", f"{a:.6g}"]
    values += ["0."] * fit.n_terms
    lines = [", ".join(values[i:i + 8]) for i in range(0, len(values), 8)]
    return "\n".join(["** Ogden constants, Abaqus convention W = sum 2 mu_i/alpha_i^2 (...), mu_i [Pa]",
                      f"*HYPERELASTIC, OGDEN, N={fit.n_terms}", *lines])
