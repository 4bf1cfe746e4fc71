"""Plot of an FE load case: the deformed rubber section over the undeformed outline."""

from __future__ import annotations


def plot_deformed(result, path, *, scale: float = 1.0, title: str | None = None) -> None:
    """Draw `result` (hem_cli.fe.model.FEResult) in the (r, z) plane [mm] and save to `path`.

    The undeformed mesh is grey, the deformed one (displacements times `scale`) blue; the last
    load step is shown.
    """
    import numpy as np
    from matplotlib.collections import PolyCollection

    from hem_cli.plots import figure, save

    pts = np.asarray(result.points) * 1e3
    u = np.asarray(result.final_displacement) * 1e3 * scale
    cells = np.asarray(result.cells)
    fig = figure(figsize=(5, 5), dpi=120)
    ax = fig.subplots()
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
    ax.set_title(title or f"{result.kind}: {last}" + (f" (x{scale:g})" if scale != 1 else ""))
    fig.tight_layout()
    save(fig, path)
