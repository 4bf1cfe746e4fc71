"""The fit-ogden step: N-term Ogden constants from stress-stretch curves (rubber.ogden)."""

from __future__ import annotations

from typing import Sequence

from hem_cli.errors import InputError
from hem_cli.steps.result import Deferred, StepResult, command_text, defaults_of, enum_value, finish, input_set, parse_units

# stability_range: stretches of the Drucker check; beyond these lambda^alpha overflows for the
# fitted exponents (|alpha| up to 12), and no rubber test reaches them
STRETCH_LIMITS = (0.01, 100.0)
MAX_ROWS = 100_000  # points of one load case: the multi-start fit takes about 40 s and 0.3 GB at this many
FLAGS = {"uniaxial": "--uniaxial", "biaxial": "--biaxial", "shear": "--shear", "terms": "--terms",
         "weighting": "--weighting", "stability_range": "--stability-range", "min_r2": "--min-r2", "unit": "--unit"}


def load_case(path: str, mode: str, units: dict):
    """A LoadCase from a CSV with stretch (or engineering strain) and nominal stress columns."""
    from hem_cli.core.ogden import LoadCase
    from hem_cli.tables import read_table

    table = read_table(path, units=units, max_rows=MAX_ROWS)
    name, values = table.require("stretch", "strain", what="stretch or strain")
    stretch = values + 1.0 if name == "strain" else values
    _, stress = table.require("stress")
    return LoadCase(mode, stretch, stress, source=path, lines=table.lines())


def fit_ogden(pset=None, *, uniaxial: str | None = None, biaxial: str | None = None, shear: str | None = None,
              terms: int = 3, weighting: str = "relative", stability_range: str = "0.2:8",
              min_r2: float | None = None, unit: Sequence[str] | None = None, command: str | None = None) -> StepResult:
    """`hem fit-ogden`: the Ogden constants fitted to the load cases given (CSV paths: stretch or
    strain, and nominal stress, with units), merged into `pset` as rubber.ogden.mu, .alpha, .mu0.

    terms: N (1..6); weighting: "relative" (as Abaqus) or "absolute"; stability_range: the
    Drucker check's stretches "lo:hi" (within 0.01:100); min_r2: a failed gate when a load case
    fits worse; unit: ["NAME=UNIT", ...] for columns without one. detail: (fit, cases)."""
    from hem_cli.core.ogden import MAX_TERMS, fit_ogden as core_fit
    from hem_cli.params import entry
    from hem_cli.units import check_count, check_number, parse_option_range

    values = dict(uniaxial=uniaxial, biaxial=biaxial, shear=shear, terms=terms, weighting=enum_value(weighting),
                  stability_range=stability_range, min_r2=min_r2, unit=list(unit or []))
    command = command or command_text("fit-ogden", FLAGS, values, defaults_of(fit_ogden))
    files = {"uniaxial": uniaxial, "biaxial": biaxial, "shear": shear}
    if not any(files.values()):
        raise InputError("give at least one load case", where="fit-ogden", hint="--uniaxial U.csv, --biaxial B.csv or --shear S.csv")
    check_count(terms, where="--terms", hi=MAX_TERMS)
    lo, hi = parse_option_range(stability_range, "1", where="--stability-range", bare="1", lo=STRETCH_LIMITS[0],
                                hi=STRETCH_LIMITS[1], example="0.2:8")
    if min_r2 is not None:  # NaN would turn the gate off (every comparison with it is false)
        check_number(min_r2, where="--min-r2", lo=0.0, hi=1.0)
    units = parse_units(unit)
    pset = input_set(pset)
    cases = [load_case(path, mode, units) for mode, path in files.items() if path]

    fit = core_fit(cases, n_terms=terms, weighting=values["weighting"], stability_range=(lo, hi))

    failures = []
    if min_r2 is not None:
        failures = [f"{c.mode} R^2 {c.r2:.4f} < --min-r2 {min_r2}" for c in fit.cases if c.r2 < min_r2]
    if not fit.converged:
        failures.append("the final least-squares polish did not converge")
    updates = {
        "rubber.ogden.mu": entry(fit.mu, "rubber.ogden.mu", stderr=fit.mu_stderr),
        "rubber.ogden.alpha": entry(fit.alpha, "rubber.ogden.alpha", stderr=fit.alpha_stderr),
        "rubber.ogden.mu0": entry(fit.mu0, "rubber.ogden.mu0", stderr=fit.mu0_stderr),
    }

    def draw(path):
        from hem_cli.plots.ogden import plot_ogden_fit

        plot_ogden_fit(fit, cases, path)

    return finish("fit-ogden", pset, updates, command=command, inputs=[c.source for c in cases],
                  method=f"{fit.n_terms}-term Ogden, {fit.weighting} residuals, variable projection from "
                         f"{fit.n_starts} seeded starts, joint polish",
                  quality=quality_of(fit), warnings=fit.warnings, failures=failures,
                  table=Deferred(lambda: fit_table(fit)),
                  detail=(fit, cases), draw=draw, text={"rubber.ogden.convention": "ogden"})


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
