"""Plot of an identification: measured and predicted dp over time, the residual, and the impedance
dp/q over frequency, measured against the identified model."""

from __future__ import annotations

from hem_cli.plots import deferrable


@deferrable
def plot_identification(result, records, path, *, zoom: float = 0.25) -> None:
    """Three panels per record, column-stacked: the whole record (dp measured, raw, light), a zoom
    of `zoom` seconds from its middle (raw, the regression domain's window means, the prediction),
    the residual measured - predicted over the zoom, beside the raw signal's scale; below, across
    the columns, the impedance Z = dp/q over frequency, magnitude [MN·s/m⁵] and phase, of every
    record (one colour each: markers measured, the line the identified model, labelled with the
    record's rms misfit) against the identified model by one estimator (core.impedance). The whole record
    is drawn decimated to the figure's pixel columns (every peak kept, plots.decimate). Writes
    `path` (PNG, ...)."""
    from pathlib import Path

    import numpy as np
    from matplotlib.ticker import MaxNLocator

    from hem_cli.core.impedance import MIN_COHERENCE, impedance_spectrum
    from hem_cli.plots import figure, grid, plain_log_ticks, plot_long, save, title

    n = len(records)
    fig = figure(figsize=(5.5 * n, 12.5), dpi=100)
    cells = grid(fig, 5, n, height_ratios=[1.4, 2.2, 1.2, 2.0, 1.3], left=0.95, right=0.2, top=0.55, bottom=0.55,
                 hgap=0.72, wgap=1.05)
    mag = fig.add_subplot(cells[3, :])
    phase = fig.add_subplot(cells[4, :], sharex=mag)
    I, R1, R2 = (e.value for e in result.estimates)
    for i, rec in enumerate(records):
        whole = fig.add_subplot(cells[0, i])
        bot = fig.add_subplot(cells[2, i])
        top = fig.add_subplot(cells[1, i], sharex=bot)
        t, dp = np.asarray(rec.t, float), np.asarray(rec.dp, float)
        plot_long(whole, t, dp / 1e3, color="0.6", lw=0.5, rasterized=True)
        mid = 0.5 * (t[0] + t[-1])
        lo, hi = mid - 0.5 * zoom, mid + 0.5 * zoom
        whole.axvspan(lo, hi, color="C0", alpha=0.15)
        whole.xaxis.set_major_locator(MaxNLocator(5, steps=[1, 2, 5, 10]))
        name = Path(str(getattr(rec, "source", f"record {i + 1}"))).name
        title(whole, f"{name}: dp [kPa] over {t[-1] - t[0]:.3g} s", fontsize=9)
        whole.set_xlabel("time [s]", fontsize=8)
        raw = (t >= lo) & (t <= hi)
        top.plot(t[raw], dp[raw] / 1e3, color="0.7", lw=0.6, label="dp measured (raw)")
        if i < len(result.predicted):
            tm, meas, pred = result.time[i], result.measured[i], result.predicted[i]
            z = (tm >= lo) & (tm <= hi)
            top.plot(tm[z], meas[z] / 1e3, lw=0.9, label="measured (filtered)")
            top.plot(tm[z], pred[z] / 1e3, lw=0.9, ls="--", label="predicted")
            bot.plot(tm[z], (meas[z] - pred[z]) / 1e3, lw=0.7, color="C3", label="residual")
            scale = np.ptp(dp[raw]) / 1e3 if raw.any() else 0.0
            title(bot, f"residual [kPa] (the raw dp spans {scale:.3g} kPa here)", fontsize=8)
        title(top, f"zoom {lo:.3g}-{hi:.3g} s: dp [kPa]", fontsize=8)
        top.set_ylabel("dp [kPa]")
        for ax in (whole, top, bot):
            ax.yaxis.set_major_locator(MaxNLocator(5))
        top.tick_params(labelbottom=False)
        bot.set_ylabel("residual [kPa]")
        bot.set_xlabel("time [s]")
        bot.xaxis.set_major_locator(MaxNLocator(6))
        if i == 0:
            top.legend(fontsize=7, loc="upper right")
        z = impedance_spectrum(t, dp, rec.q, I, R1, R2, max_frequency=result.max_frequency, source=name)
        ok, weak = z.coherent, ~z.coherent
        color = f"C{i % 10}"
        for ax, val in ((mag, lambda v: np.abs(v) / 1e6), (phase, lambda v: np.degrees(np.angle(v)))):
            ax.plot(z.frequency[ok], val(z.measured[ok]), ".", ms=2.5, color=color)
            if weak.any():
                ax.plot(z.frequency[weak], val(z.measured[weak]), "x", ms=3, color=color, alpha=0.4,
                        label=f"{name}, coherence < {MIN_COHERENCE:g}")
            ax.plot(z.frequency[ok], val(z.model[ok]), "-", lw=1.1, color=color, alpha=0.8,
                    label=f"{name}: rms misfit {100 * z.rms_error:.2g} % ({z.resolution:.2g} Hz lines, "
                          f"{z.segments} segments)")
    mag.set_xscale("log")
    mag.set_yscale("log")
    title(mag, "impedance |dp/q| [MN·s/m⁵] of each record (markers) against the identified model (lines)", fontsize=8)
    mag.set_ylabel("|Z| [MN·s/m⁵]")
    plain_log_ticks(mag.yaxis)
    mag.tick_params(labelbottom=False)
    mag.legend(fontsize=7, loc="lower right", ncol=1)
    title(phase, "phase of dp against q [deg] (90: inertance, 0: resistance)", fontsize=8)
    phase.set_ylabel("phase [deg]")
    phase.set_xlabel("frequency [Hz]")
    phase.set_ylim(-5, 95)
    plain_log_ticks(phase.xaxis)
    for ax in (mag, phase):
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
    est = ", ".join(f"{e.name} = {e.value:.4g} ± {e.stderr:.2g}" for e in result.estimates)
    fig.suptitle(f"{result.kind} ({result.method}): {est}; R² = {result.r2:.5f}", fontsize=9, y=1 - 0.12 / 12.5)
    save(fig, path)
