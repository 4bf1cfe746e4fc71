"""Plot of a rig record's reading: the record, and Kd and loss angle per step with their standard
errors (Agg, lazy import)."""

import numpy as np

from hem_cli.plots import deferrable


@deferrable
def plot_rig(result, t, x, F, path):
    """Top: x [mm] and F [N] over time (a stepped record: the measured cycles of each step shaded).
    Below: Kd [N/mm] and loss angle [deg] over frequency (log axis), per step with error bars of 2
    standard errors, or (a RigSpectrum) the H1 estimate with a band of 2 standard errors and the
    coherence."""
    from hem_cli.plots import figure, grid, plain_log_ticks, plot_long, save, title

    fig = figure(figsize=(7, 8), dpi=120)
    a0, a1, a2 = grid(fig, 3, height_ratios=(1.3, 2, 2), top=0.3, bottom=0.55, right=0.85, hgap=0.75).subplots()
    plot_long(a0, t, x * 1e3, color="C0", lw=0.6)
    a0.set_ylabel("x [mm]", color="C0")
    b0 = a0.twinx()
    plot_long(b0, t, F, color="C3", lw=0.6)
    b0.set_ylabel("F [N]", color="C3")
    a0.set_xlabel("time [s]")
    f = result.frequency
    if hasattr(result, "coherence"):  # a broadband record's H1: lines, the standard errors as bands
        title(a0, "record", fontsize=9)
        for ax, y, e in ((a1, result.K_dyn / 1e3, 2 * result.K_dyn_se / 1e3), (a2, result.loss_angle, 2 * result.loss_angle_se)):
            ax.plot(f, y, "-", color="C0", lw=1)
            ax.fill_between(f, y - e, y + e, color="C0", alpha=0.25, lw=0)
        c = a2.twinx()
        c.plot(f, result.coherence, color="0.5", lw=0.8)
        c.set_ylabel("coherence [-]", color="0.5")
        c.set_ylim(0, 1.05)
    else:
        start = result.t_start + result.settle / result.frequency
        for s, n, fs in zip(start, result.cycles, result.frequency):
            a0.axvspan(s, s + n / fs, color="0.85", zorder=0)
        title(a0, "record (measured cycles shaded)", fontsize=9)
        a1.errorbar(f, result.K_dyn / 1e3, yerr=2 * result.K_dyn_se / 1e3, fmt="o-", ms=4, capsize=2)
        a2.errorbar(f, result.loss_angle, yerr=2 * result.loss_angle_se, fmt="o-", ms=4, capsize=2)
    for ax in (a1, a2):
        ax.set_xscale("log")
        plain_log_ticks(ax.xaxis)
        ax.grid(True, which="both", alpha=0.3)
    a1.set_ylabel("Kd [N/mm]")
    a2.set_ylabel("loss angle [deg]")
    a2.set_xlabel("frequency [Hz]")
    title(a1, "K* (2 standard errors)" + ("" if hasattr(result, "coherence") else " per step"), fontsize=9)
    save(fig, path)
