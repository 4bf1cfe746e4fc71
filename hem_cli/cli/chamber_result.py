"""The chamber's results at the edge, shared by `hem chamber` and `hem fe chamber`: the pressure
window options in SI, what happens to a C2 the set holds, and compliance / piston-area results as
method text, quality record and summary table."""

from __future__ import annotations

DEFAULT_C2_RATIO = 1000.0

PISTON_OPTIONS = {"min_displacement": "--min-displacement"}  # core.chamber's argument -> the option


def keeps_c2(pset, c2_ratio) -> bool:
    """A run that does not measure C2 keeps the set's C2 unless --c2-ratio asks for ratio x C1."""
    return c2_ratio is None and pset.has("chamber.C2")


def c2_notes(pset, c2_ratio, from_ratio: bool) -> list[str]:
    """Warnings when a C2 the set holds is kept (not measured here), or replaced by ratio x C1."""
    if not pset.has("chamber.C2"):
        return []
    e = pset.entries["chamber.C2"]
    was = f"chamber.C2 = {e.value:.4g} m^5/N" + (f" (from {e.provenance})" if e.provenance else "")
    if keeps_c2(pset, c2_ratio):
        return [f"{was} kept: this run does not measure C2 (give --c2-ratio to set C2 = ratio x C1)"]
    if from_ratio:
        return [f"{was} replaced by {c2_ratio:g} x C1 (--c2-ratio)"]
    return []


def pressure_window(window, at, min_displacement) -> tuple:
    """--range [Pa, Pa] or None (a bare number is Pa, as its help says), --at [Pa] or None,
    --min-displacement [m] >= 0 (with their units)."""
    from hem_cli.units import parse_option, parse_option_range

    win = parse_option_range(window, "Pa", where="--range", bare="Pa", example="0:50kPa") if window is not None else None
    at_pa = parse_option(at, "Pa", where="--at", example="20kPa") if at is not None else None
    md = parse_option(min_displacement, "m", where="--min-displacement", sign="non-negative", example="2mm")
    return win, at_pa, md


def compliance_method(c, area) -> str:
    lo, hi = c.window
    volume = "; volume = piston face area x displacement" if area is not None else ""
    if c.method == "tangent":
        return (f"tangent dV/dP at {c.at * 1e-3:.6g} kPa from a local cubic least-squares fit "
                f"({c.n_points} points; standard error with its truncation error); line over {lo * 1e-3:.6g}..{hi * 1e-3:.6g} kPa for R^2{volume}")
    return f"least-squares line V = C P + V0 over {lo * 1e-3:.6g}..{hi * 1e-3:.6g} kPa{volume}"


def compliance_quality(c, source) -> dict:
    """Diagnostics in SI (m^5/N, m^3, Pa); see hem_cli.core.chamber.Compliance."""
    q = {"source": source, "method": c.method, "r2": c.r2, "nonlinearity": c.nonlinearity, "n": c.n_points,
         "window": list(c.window), "line_slope": c.line_slope, "line_intercept": c.line_intercept}
    if c.at is not None:
        q["at"] = c.at
        q["volume_at"] = c.volume_at
    return q


def piston_quality(ap, source) -> dict:
    """Diagnostics of a piston-area result in SI (m^2, m); see hem_cli.core.chamber.PistonArea."""
    return {"source": source, "spread": ap.spread, "scatter": ap.scatter, "trend_p": ap.trend_p,
            "slope": ap.slope, "slope_stderr": ap.slope_stderr, "n": ap.n_plateau,
            "min_displacement": ap.min_displacement}


def summary_table(c1, c2, ap, updates):
    from rich.table import Table

    table = Table(title="chamber", title_justify="left")
    for column in ("quantity", "value", "stderr", "unit", "diagnostics"):
        table.add_column(column, justify="right" if column in ("value", "stderr") else "left")

    def se(e, scale):
        return "-" if e.stderr is None else f"{e.stderr * scale:.2g}"

    for key, res in (("chamber.C1", c1), ("chamber.C2", c2)):
        if key in updates:
            e = updates[key]
            diag = (f"{res.method}, R^2 {res.r2:.5f}, nonlinearity {100 * res.nonlinearity:.2f}%, n {res.n_points}"
                    if res is not None else "from --c2-ratio")
            table.add_row(key.split(".")[1], f"{e.value * 1e15:.5g}", se(e, 1e15), "mm^5/N", diag)
    if "chamber.C1_chain.k" in updates:
        k, tau = updates["chamber.C1_chain.k"].value, updates["chamber.C1_chain.tau"].value
        table.add_row("C1_chain", f"{sum(v > 0 for v in k)} of {len(k)} branches", "-", "N/m^5",
                      f"sum k {sum(k):.4g}, tau {min(tau):.2g}..{max(tau):.2g} s")
    if ap is not None:
        e = updates["chamber.Ap"]
        table.add_row("Ap", f"{ap.Ap * 1e6:.5g}", se(e, 1e6), "mm^2",
                      f"plateau n {ap.n_plateau}, spread {100 * ap.spread:.2f}%, dV/dx {ap.slope * 1e6:.5g} mm^2")
    return table
