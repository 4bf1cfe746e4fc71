"""Plot of an identification: measured and predicted dp over time, the residual, and the impedance
dp/q over frequency, measured against the identified model."""

from __future__ import annotations

from hem_cli.plots import deferrable


@deferrable
def plot_identification(result, records, path, *, zoom: float = 0.25) -> None:
    """On top, across the columns, every whole record's dp (raw, light), each scaled to its peak
    |dp| (written beside it), the zoom's `zoom` seconds from its middle shaded; per record, a
    column of the zoom (raw, the regression domain's window means, the prediction) and the
    residual measured - predicted over it, beside the raw signal's span; below, across the
    columns, the impedance Z = dp/q over frequency, magnitude [MN·s/m⁵] and phase, of every
    record (one colour each: markers measured, the line the identified model, labelled with the
    record's rms misfit) against the identified model by one estimator (core.impedance). The
    whole records are drawn decimated to the figure's pixel columns (every peak kept,
    plots.decimate). Few ticks, only those in view (plots.few_ticks), and short texts: each tick
    and each glyph is matplotlib's cost to make and draw. Writes `path` (PNG, ...)."""
    from pathlib import Path

    import numpy as np
    from matplotlib.ticker import FixedLocator, NullLocator

    from hem_cli.core.impedance import MIN_COHERENCE, impedance_spectrum
    from hem_cli.plots import few_ticks, figure, grid, plain_log_ticks, plot_long, save, title

    n = len(records)
    fig = figure(figsize=(5.5 * n, 12.5), dpi=100)
    cells = grid(fig, 5, n, height_ratios=[0.2 + 0.55 * n, 2.0, 1.2, 2.0, 1.3], left=0.95, right=0.2, top=0.55,
                 bottom=0.55, hgap=0.72, wgap=1.05)
    whole = fig.add_subplot(cells[0, :])
    whole.set_ylim(0.5 - n, 0.5)
    whole.yaxis.set_major_locator(NullLocator())
    few_ticks(whole.xaxis, 8)
    whole.tick_params(labelsize=8)
    mag = fig.add_subplot(cells[3, :])
    phase = fig.add_subplot(cells[4, :], sharex=mag)
    I, R1, R2 = (e.value for e in result.estimates)
    resolutions = set()  # of the records' spectra
    for i, rec in enumerate(records):
        top = fig.add_subplot(cells[1, i])
        bot = fig.add_subplot(cells[2, i])
        t, dp = np.asarray(rec.t, float), np.asarray(rec.dp, float)
        peak = float(np.max(np.abs(dp))) or 1.0
        plot_long(whole, t, 0.45 * dp / peak - i, color="0.6", lw=0.5, rasterized=True)
        mid = 0.5 * (t[0] + t[-1])
        lo, hi = mid - 0.5 * zoom, mid + 0.5 * zoom
        whole.axvspan(lo, hi, ymin=(n - 1 - i) / n, ymax=(n - i) / n, color="C0", alpha=0.15, lw=0)
        name = Path(str(getattr(rec, "source", f"record {i + 1}"))).name
        whole.text(0.002, 1 - (i + 0.08) / n, f"{name}: |dp| up to {peak / 1e3:.3g} kPa", transform=whole.transAxes,
                   fontsize=7, va="top")
        raw = (t >= lo) & (t <= hi)
        top.plot(t[raw], dp[raw] / 1e3, color="0.7", lw=0.6, label="dp measured (raw)")
        if i < len(result.predicted):
            tm, meas, pred = result.time[i], result.measured[i], result.predicted[i]
            z = (tm >= lo) & (tm <= hi)
            top.plot(tm[z], meas[z] / 1e3, lw=0.9, label="measured (filtered)")
            top.plot(tm[z], pred[z] / 1e3, lw=0.9, ls="--", label="predicted")
            bot.plot(tm[z], (meas[z] - pred[z]) / 1e3, lw=0.7, color="C3", label="residual")
            scale = np.ptp(dp[raw]) / 1e3 if raw.any() else 0.0
            title(bot, f"residual [kPa]; raw dp spans {scale:.3g} kPa", fontsize=8)
        title(top, f"{name}: dp [kPa], {lo:.3g}-{hi:.3g} s", fontsize=8)
        few_ticks(top.yaxis)  # few ticks: each is several artists to make and draw
        few_ticks(bot.yaxis)
        few_ticks(bot.xaxis)
        spans = [ax.get_xlim() for ax in (top, bot) if ax.lines]
        top.set_xlim(min(s[0] for s in spans), max(s[1] for s in spans))
        bot.set_xlim(top.get_xlim())  # one time axis, labelled under the residual only
        top.xaxis.set_major_locator(NullLocator())
        bot.set_xlabel("time [s]")
        if i == 0:
            top.set_ylabel("dp [kPa]")
            bot.set_ylabel("residual [kPa]")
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
                    label=f"{name}: rms misfit {100 * z.rms_error:.2g} %")
        resolutions.add(f"{z.resolution:.2g} Hz lines, {z.segments} segments")
    records_are = "the whole records scaled to their" if n > 1 else "the whole record scaled to its"
    title(whole, f"dp, {records_are} peak (shaded: the zoom)", fontsize=9)
    whole.set_xlabel("time [s]", fontsize=8)
    mag.set_xscale("log")
    mag.set_yscale("log")
    title(mag, f"impedance dp/q: records (markers), identified model (lines); {', '.join(sorted(resolutions))}", fontsize=8)
    mag.set_ylabel("|Z| [MN·s/m⁵]")
    plain_log_ticks(mag.yaxis)
    mag.tick_params(labelbottom=False)
    mag.legend(fontsize=7, loc="lower right", ncol=1)
    title(phase, "phase of dp against q (90: inertance, 0: resistance)", fontsize=8)
    phase.set_ylabel("phase [deg]")
    phase.set_xlabel("frequency [Hz]")
    phase.set_ylim(-5, 95)
    phase.yaxis.set_major_locator(FixedLocator([0, 45, 90]))
    plain_log_ticks(phase.xaxis)
    for ax in (mag, phase):
        ax.grid(True, lw=0.3, alpha=0.5)
    est = ", ".join(f"{e.name} = {e.value:.4g} ± {e.stderr:.2g}" for e in result.estimates)
    fig.suptitle(f"{result.kind} ({result.method}): {est}; R² = {result.r2:.5f}", fontsize=9, y=1 - 0.12 / 12.5)
    save(fig, path)
