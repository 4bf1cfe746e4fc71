"""Plot of a static-stiffness result: data, fitted line or tangent, window shaded."""

from __future__ import annotations

from hem_cli.plots import deferrable


@deferrable
def plot_stiffness(result, displacement, force, path) -> None:
    """Write a PNG of force [N] vs displacement [mm] with the fit of `result` (StaticStiffness).

    Shows the data (loading and unloading branches alike, as measured), the least-squares line
    over the shaded window, and for method "tangent" the tangent at the operating point.
    """
    import numpy as np

    from hem_cli.plots import figure, grid, save, title

    x = np.asarray(displacement, dtype=float)
    f = np.asarray(force, dtype=float)
    fig = figure(figsize=(6.4, 4.4), dpi=110)
    ax = grid(fig, top=0.35, bottom=0.55, right=0.2).subplots()
    ax.plot(x * 1e3, f, ".", ms=3, color="0.35", label="data")
    lo, hi = result.window
    ax.axvspan(lo * 1e3, hi * 1e3, color="C0", alpha=0.08, label="window")
    xs = np.linspace(lo, hi, 50)
    ax.plot(xs * 1e3, result.line_slope * xs + result.line_intercept, "C0-",
            label=f"line {result.line_slope * 1e-3:.4g} N/mm, R² = {result.r2:.4f}")
    if result.method == "tangent":
        span = 0.15 * (x.max() - x.min())
        xt = np.linspace(result.at - span, result.at + span, 20)
        ax.plot(xt * 1e3, result.force_at + result.Ks * (xt - result.at), "C3-", lw=2,
                label=f"tangent {result.Ks * 1e-3:.4g} N/mm at {result.at * 1e3:.3g} mm")
        ax.plot([result.at * 1e3], [result.force_at], "C3o")
    heading = f"Ks = {result.Ks * 1e-3:.4g} N/mm ({result.method}, {result.branch})"
    if result.hysteresis is not None:
        heading += f"; loop {result.hysteresis.energy:.3g} J/cycle"
    ax.set(xlabel="displacement [mm]", ylabel="force [N]")
    title(ax, heading)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, path)
