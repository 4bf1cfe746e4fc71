"""Plot of an FE load case: the deformed rubber section over the undeformed outline."""

from __future__ import annotations

from hem_cli.plots import deferrable


@deferrable
def plot_deformed(result, path, *, scale: float = 1.0, title: str | None = None) -> None:
    heading = title
    """Draw `result` (hem_cli.fe.model.FEResult) in the (r, z) plane [mm] and save to `path`.

    The undeformed mesh is grey, the deformed one (displacements times `scale`) blue; the last
    load step is shown.
    """
    import numpy as np
    from matplotlib.collections import PolyCollection

    from hem_cli.plots import figure, grid, save, title

    pts = np.asarray(result.points) * 1e3
    u = np.asarray(result.final_displacement) * 1e3 * scale
    cells = np.asarray(result.cells)
    fig = figure(figsize=(5, 5), dpi=120)
    ax = grid(fig, top=0.35, bottom=0.55, right=0.2).subplots()
    ax.add_collection(PolyCollection(pts[cells], facecolors="none", edgecolors="0.75", linewidths=0.5))
    ax.add_collection(PolyCollection((pts + u)[cells], facecolors=(0.2, 0.4, 0.8, 0.25),
                                     edgecolors=(0.1, 0.2, 0.6), linewidths=0.4))
    both = np.concatenate([pts, pts + u])
    lo, hi = both.min(axis=0), both.max(axis=0)
    pad = 0.05 * float((hi - lo).max())
    ax.set_xlim(min(0.0, lo[0]) - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("r [mm]")
    ax.set_ylabel("z [mm]")
    last = f"x = {result.displacement[-1] * 1e3:.3g} mm, p = {result.pressure[-1] / 1e3:.3g} kPa"
    title(ax, heading or f"{result.kind}: {last}" + (f" (x{scale:g})" if scale != 1 else ""))
    save(fig, path)


@deferrable
def plot_impedance(frequency, R, I, path, *, R_fit: float | None = None, I_fit: float | None = None,
                   band=None, title: str = "duct impedance", I_label: str = "I(w)",
                   names: tuple[str, str] = ("Ri1", "inertia")) -> None:
    """R(w) [N*s/m^5] and I(w) [kg/m^4] over frequency [Hz] (`hem fe track|decoupler --plot`), with
    the LP model's constants (dashed) and the band they were fitted over (shaded)."""
    import numpy as np

    from hem_cli.plots import figure, grid, save
    from hem_cli.plots import title as place_title

    f = np.asarray(frequency, dtype=float)
    fig = figure(figsize=(6, 6), dpi=120)
    ax_r, ax_i = grid(fig, 2, top=0.35, bottom=0.55, right=0.2, hgap=0.12).subplots(sharex=True)
    ax_r.plot(f, np.asarray(R), color="C0", label="R(w), section solver")
    ax_i.plot(f, np.asarray(I), color="C1", label=f"{I_label}, section solver")
    for ax, value, name in ((ax_r, R_fit, names[0]), (ax_i, I_fit, names[1])):
        if value is not None:
            ax.axhline(value, color="k", ls="--", lw=1, label=f"LP constant {name} = {value:.4g}")
        if band is not None and band[1] > band[0]:
            ax.axvspan(band[0], band[1], color="0.9", zorder=0, label="fit band")
        elif band is not None:
            ax.axvline(band[0], color="0.6", lw=1, label=f"at {band[0]:.4g} Hz")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    ax_r.set_ylabel("R [N s/m^5]")
    ax_i.set_ylabel("I [kg/m^4]")
    ax_i.set_xlabel("frequency [Hz]")
    place_title(ax_r, title)
    save(fig, path)


@deferrable
def plot_preload(table, path, *, title: str = "spring over preload") -> None:
    """Ks [N/mm], C1 [mm^5/N] and Ap [mm^2] over preload [N] (`hem fe preload --plot`)."""
    import numpy as np

    from hem_cli.plots import figure, grid, save
    from hem_cli.plots import title as place_title

    f = np.asarray(table.preload)
    fig = figure(figsize=(6, 7), dpi=120)
    axes = grid(fig, 3, top=0.35, bottom=0.55, right=0.2, hgap=0.12).subplots(sharex=True)
    for ax, values, label, color in ((axes[0], table.Ks * 1e-3, "Ks [N/mm]", "C0"),
                                     (axes[1], table.C1 * 1e15, "C1 [mm^5/N]", "C1"),
                                     (axes[2], table.Ap * 1e6, "Ap [mm^2]", "C2")):
        ax.plot(f, values, "o-", color=color)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for x, y, d in zip(f, table.Ks * 1e-3, table.deflection * 1e3):
        axes[0].annotate(f"x0 = {d:.3g} mm", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    axes[-1].set_xlabel("preload [N]")
    place_title(axes[0], title)
    save(fig, path)
