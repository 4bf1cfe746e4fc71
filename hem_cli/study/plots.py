"""A study's plots (matplotlib Figure on the Agg canvas, written atomically: hem_cli.plots).

- sensitivity.png: Sobol' S1 and ST (Saltelli design) or Morris mu* (with sigma) per variable,
  as bars with their 95 % confidence intervals, one panel per headline response;
- scatter.png: every headline response against every variable (a scatter matrix), failed
  variants left out;
- pareto.png: the first two objectives of an optimisation, every evaluation and the Pareto set;
- bands.png (uncertainty design): Kd and loss angle over frequency per sweep amplitude, the
  median and the 5-95 % band over the variants, and the band's width relative to the median
  (the example mount's is about 1 % wide: a line at full scale).
"""

from __future__ import annotations

import numpy as np

MAX_PANELS = 4


def headline(study, rows) -> list[str]:
    """The responses a plot shows: the loss-angle peaks, Kd at the kd_at frequencies and the worst
    margin (those with a value in some variant), at most MAX_PANELS."""
    from hem_cli.study.responses import response_names

    have = [n for n in _ranked(response_names(study)) if any(np.isfinite(r.get(n, np.nan)) for r in rows)]
    return have[:MAX_PANELS]


def _ranked(names) -> list[str]:
    """Response names, the headline ones first (loss-angle peaks, Kd at frequencies, worst margin)."""
    first = ([n for n in names if n.startswith("peak_loss_angle")] + [n for n in names if n.startswith("kd@")]
              + [n for n in names if n == "min_margin"])
    return first + [n for n in names if n not in first]


def _label(study, name: str) -> str:
    from hem_cli.study.responses import response_units

    unit = response_units(study).get(name)
    return f"{name} [{unit}]" if unit else name


def plot_sensitivity(study, indices, path) -> bool:
    """Bars of the indices (module docstring); False when no response could be analysed."""
    from hem_cli.plots import figure, grid, save, title

    shown = [n for n in _ranked(list(indices)) if "skipped" not in indices[n]][:MAX_PANELS]
    if not shown:
        return False
    names = list(study.names)
    x = np.arange(len(names))
    fig = figure(figsize=(max(6.0, 1.0 + 0.9 * len(names)), 2.8 * len(shown) + 0.6), dpi=110)
    axes = np.atleast_1d(grid(fig, len(shown), top=0.6, bottom=1.1, right=0.2, hgap=0.35).subplots(sharex=True))
    for ax, name in zip(axes, shown):
        ix = indices[name]
        if "S1" in ix:
            ax.bar(x - 0.2, ix["S1"], 0.4, yerr=ix["S1_conf"], capsize=3, label="S1 (first order)")
            ax.bar(x + 0.2, ix["ST"], 0.4, yerr=ix["ST_conf"], capsize=3, label="ST (total)")
            ax.set_ylabel("Sobol' index")
        else:
            ax.bar(x - 0.2, ix["mu_star"], 0.4, yerr=ix["mu_star_conf"], capsize=3, label="mu* (mean |effect|)")
            ax.bar(x + 0.2, ix["sigma"], 0.4, label="sigma (interactions)")
            ax.set_ylabel("elementary effect")
        title(ax, _label(study, name), fontsize=10)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.legend(fontsize=8)
    axes[-1].set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    fig.suptitle(f"sensitivity ({study.design.method}, 95 % confidence intervals)", fontsize=11,
                 y=1 - 0.1 / fig.get_figheight())
    save(fig, path)
    return True


def plot_scatter(study, rows, path) -> bool:
    from hem_cli.plots import figure, grid, plain_log_ticks, save

    responses = headline(study, rows)
    ok = [r for r in rows if r["status"] != "failed"]
    if not responses or not ok:
        return False
    variables = list(study.variables)[:8]
    fig = figure(figsize=(2.3 * len(variables) + 0.8, 2.1 * len(responses) + 0.8), dpi=100)
    cells = grid(fig, len(responses), len(variables), left=0.85, right=0.15, top=0.45, bottom=0.55, hgap=0.12, wgap=0.12)
    axes = np.array(cells.subplots(sharex="col", sharey="row", squeeze=False))
    for i, name in enumerate(responses):
        y = np.array([r[name] for r in ok], float)
        for j, v in enumerate(variables):
            ax = axes[i, j]
            ax.plot([r[v.name] for r in ok], y, ".", ms=3, alpha=0.7)
            if v.distribution == "loguniform":
                ax.set_xscale("log")
                plain_log_ticks(ax.xaxis)
            else:  # few ticks in a narrow column (SI values such as 350000 N/m are long)
                from matplotlib.ticker import MaxNLocator

                ax.xaxis.set_major_locator(MaxNLocator(3))
            if i == len(responses) - 1:
                ax.set_xlabel(f"{v.name} [{v.unit}]", fontsize=8)
            if j == 0:
                ax.set_ylabel(_label(study, name), fontsize=8)
            ax.tick_params(labelsize=7)
    more = len(study.variables) - len(variables)
    fig.suptitle(f"{len(ok)} variants ({study.design.method})" + (f"; the first {len(variables)} variables of "
                                                                  f"{len(study.variables)}" if more else ""), fontsize=11,
                 y=1 - 0.1 / fig.get_figheight())
    save(fig, path)
    return True


def plot_pareto(study, rows, pareto, path) -> bool:
    from hem_cli.plots import figure, grid, save, title

    objectives = study.design.objectives
    if len(objectives) < 2:
        return False
    (a, _), (b, _) = objectives[:2]
    ok = [r for r in rows if r["status"] != "failed"]
    by_variant = {r["variant"]: r for r in rows}
    fig = figure(figsize=(6.5, 5), dpi=110)
    ax = grid(fig, top=0.35, bottom=0.55, right=0.2).subplots()
    ax.plot([r[a] for r in ok], [r[b] for r in ok], ".", color="0.6", label=f"evaluated ({len(ok)})")
    front = sorted((by_variant[v] for v in pareto), key=lambda r: r[a])
    ax.plot([r[a] for r in front], [r[b] for r in front], "o-", color="C3", label=f"Pareto set ({len(front)})")
    ax.set_xlabel(_label(study, a) + f" ({objectives[0][1]})")
    ax.set_ylabel(_label(study, b) + f" ({objectives[1][1]})")
    title(ax, "NSGA-II: objectives of every evaluated design", fontsize=10)
    ax.legend()
    save(fig, path)
    return True


def plot_bands(study, curves, path) -> bool:
    """curves : outputs.curves_frame. Median and 5-95 % band of Kd and loss angle over frequency."""
    from hem_cli.plots import figure, grid, plain_log_ticks, save, title

    if curves.empty:
        return False
    fig = figure(figsize=(7.5, 9), dpi=110)
    a1, a2, a3 = grid(fig, 3, height_ratios=(2, 2, 1.2), top=0.35, bottom=0.55, right=0.2,
                      hgap=0.12).subplots(sharex=True)
    n = curves["variant"].nunique()
    for k, plan in enumerate(study.sweeps, start=1):
        for amp in plan.amplitudes * 1e3:
            part = curves[(curves["sweep"] == k) & np.isclose(curves["amplitude [mm]"], amp)]
            part = part[part["converged"]]
            if part.empty:
                continue
            for ax, column in ((a1, "K_dyn [N/mm]"), (a2, "loss_angle [deg]")):
                g = part.groupby("frequency [Hz]")[column]
                q = g.quantile([0.05, 0.5, 0.95]).unstack()
                line, = ax.plot(q.index, q[0.5], label=f"{amp:g} mm (median)")
                ax.fill_between(q.index, q[0.05], q[0.95], color=line.get_color(), alpha=0.25,
                                label=f"{amp:g} mm (5-95 %)")
                if column.startswith("K_dyn"):  # a narrow band, readable: its width relative to the median
                    a3.plot(q.index, 100 * (q[0.95] - q[0.05]) / q[0.5], color=line.get_color(), label=f"{amp:g} mm Kd")
    a1.set_ylabel("Kd [N/mm]")
    a2.set_ylabel("loss angle [deg]")
    a3.set_ylabel("Kd 5-95 % width\n/ median [%]")
    a3.set_xlabel("frequency [Hz]")
    a3.set_xscale("log")
    plain_log_ticks(a3.xaxis)
    a1.legend(fontsize=8)
    title(a1, f"uncertainty: {n} draws from the set's standard errors and correlations", fontsize=10)
    save(fig, path)
    return True
