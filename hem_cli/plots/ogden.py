"""Plot of an Ogden fit: data and fitted curve per load case, residuals below."""

from __future__ import annotations

from hem_cli.plots import deferrable

_LABEL = {"uniaxial": "uniaxial", "biaxial": "equibiaxial", "shear": "pure shear"}


@deferrable
def plot_ogden_fit(fit, cases, path) -> None:
    """Write a PNG of nominal stress [MPa] vs stretch for each LoadCase with the `fit` (OgdenFit).

    Top: data (markers) and the fitted curve over each case's stretch range (and down to 1).
    Bottom: residuals, P_model/P_data - 1 in % for relative weighting, P_model - P_data in MPa for
    absolute; points with zero stress are not shown there (they carry no relative residual).
    """
    import numpy as np
    from matplotlib.artist import setp

    from hem_cli.plots import figure, grid, save, title

    from hem_cli.core.ogden import nominal_stress

    fig = figure(figsize=(6.4, 6.0), dpi=110)
    ax, axr = grid(fig, 2, height_ratios=(3, 1.2), top=0.55, bottom=0.55, right=0.2, hgap=0.12).subplots(sharex=True)
    relative = fit.weighting == "relative"
    for i, case in enumerate(cases):
        color = f"C{i}"
        lam, p = np.asarray(case.stretch, float), np.asarray(case.stress, float)
        q = next((c for c in fit.cases if c.source == case.source and c.mode == case.mode), None)
        extra = f", R² = {q.r2:.4f}, rms {100 * q.rms_rel:.1f}%" if q is not None else ""
        ax.plot(lam, p * 1e-6, "o", ms=4, mfc="none", color=color,
                label=f"{_LABEL.get(case.mode, case.mode)} ({case.source}){extra}")
        lo, hi = min(lam.min(), 1.0), max(lam.max(), 1.0)
        grid = np.linspace(lo, hi, 300)
        ax.plot(grid, nominal_stress(case.mode, grid, fit.mu, fit.alpha) * 1e-6, "-", color=color, lw=1.3)
        model = nominal_stress(case.mode, lam, fit.mu, fit.alpha)
        use = (p != 0) & (lam != 1)
        res = 100 * (model[use] / p[use] - 1) if relative else (model[use] - p[use]) * 1e-6
        axr.plot(lam[use], res, "o-", ms=3, lw=0.8, color=color)
    terms = ", ".join(f"({m * 1e-6:.4g} MPa, {a:.3g})" for m, a in zip(fit.mu, fit.alpha))
    stable = "Drucker-stable" if all(c.stable for c in fit.stability) else "UNSTABLE"
    title(ax, f"Ogden N={fit.n_terms}: (mu, alpha) = {terms}\n"
          f"mu0 = {fit.mu0 * 1e-6:.4g} MPa, cost {fit.cost:.4g}, {stable}", fontsize=8.5)
    ax.set_ylabel("nominal stress [MPa]")
    ax.legend(fontsize=7.5)
    ax.grid(alpha=0.3)
    setp(ax.get_xticklabels(), visible=False)
    axr.axhline(0.0, color="0.4", lw=0.8)
    axr.set(xlabel="stretch [1]", ylabel="residual [%]" if relative else "residual [MPa]")
    axr.grid(alpha=0.3)
    save(fig, path)
