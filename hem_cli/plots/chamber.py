"""Plots of the chamber results: P–V with its fit, and Ap(x) = V/x with the plateau."""

from __future__ import annotations

from hem_cli.plots import deferrable


@deferrable
def plot_chamber(compliance, pressure, volume, piston_result, x, V, path, lower=None) -> None:
    """Write a PNG with one to three panels; any piece may be None.

    compliance (Compliance) with pressure [Pa] and volume [m^3]: volume [mm^3] vs pressure [kPa],
    the line over the shaded window, and the tangent for method "tangent".
    piston_result (PistonArea) with x [m] and V [m^3]: Ap(x) = V/x [m^2] for x != 0, the plateau
    |x| >= min_displacement shaded and the plateau value Ap.
    lower : (Compliance, pressure, volume) of the lower chamber: C2's P-V panel, as C1's.
    """
    import numpy as np

    from hem_cli.plots import figure, grid, save, title

    pieces = {"pv": (compliance, pressure, volume, "C1"), "ap": piston_result,
              "lower": None if lower is None else (*lower, "C2 (lower chamber)")}
    panels = [k for k in ("pv", "lower", "ap")
              if pieces[k] is not None and (k == "ap" or pieces[k][0] is not None)]
    if not panels:
        raise ValueError("plot_chamber needs a compliance or a piston result")
    fig = figure(figsize=(6.0 * len(panels), 4.4), dpi=110)
    axes = grid(fig, 1, len(panels), left=0.95, top=0.35, bottom=0.55, right=0.2, wgap=1.05).subplots(squeeze=False)
    for ax, panel in zip(axes[0], panels):
        if panel in ("pv", "lower"):
            c, pressure_, volume_, name = pieces[panel]
            p = np.asarray(pressure_, dtype=float)
            v = np.asarray(volume_, dtype=float)
            ax.plot(p * 1e-3, v * 1e9, ".", ms=3, color="0.35", label="data")
            lo, hi = c.window
            ax.axvspan(lo * 1e-3, hi * 1e-3, color="C0", alpha=0.08, label="window")
            ps = np.linspace(lo, hi, 50)
            ax.plot(ps * 1e-3, (c.line_slope * ps + c.line_intercept) * 1e9, "C0-",
                    label=f"line {c.line_slope * 1e15:.4g} mm⁵/N, R² = {c.r2:.4f}")
            if c.method == "tangent":
                span = 0.15 * (p.max() - p.min())
                pt = np.linspace(c.at - span, c.at + span, 20)
                ax.plot(pt * 1e-3, (c.volume_at + c.C * (pt - c.at)) * 1e9, "C3-", lw=2,
                        label=f"tangent at {c.at * 1e-3:.3g} kPa")
            ax.set(xlabel="pressure [kPa]", ylabel="volume change [mm³]")
            title(ax, f"{name} = {c.C * 1e15:.4g} mm⁵/N ({c.method})")
        else:
            a = piston_result
            xx = np.asarray(x, dtype=float)
            vv = np.asarray(V, dtype=float)
            nz = xx != 0
            ap = vv[nz] / xx[nz]
            plateau = np.abs(xx[nz]) >= a.min_displacement
            ax.plot(xx[nz][~plateau] * 1e3, ap[~plateau] * 1e6, "x", color="0.6", label="V/x, below plateau")
            ax.plot(xx[nz][plateau] * 1e3, ap[plateau] * 1e6, ".", color="0.2", label="V/x, plateau")
            xm = np.abs(xx).max() * 1e3
            md = a.min_displacement * 1e3
            for s in (-1, 1):
                ax.axvspan(s * md, s * xm, color="C0", alpha=0.08)
            ax.axhline(a.Ap * 1e6, color="C0", label=f"Ap = {a.Ap * 1e6:.4g} mm² (spread {100 * a.spread:.1f}%)")
            # points near x = 0 amplify the noise of V: keep the axis on the plateau's scale
            top = max(float(ap[plateau].max()), a.Ap) * 1e6
            ax.set_ylim(0.5 * a.Ap * 1e6, top + 0.2 * a.Ap * 1e6)
            ax.set(xlabel="top displacement x_r [mm]", ylabel="Ap(x) = V_r/x_r [mm²]")
            title(ax, "equivalent piston area")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    save(fig, path)
