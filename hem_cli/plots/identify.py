"""Plot of an identification: measured and predicted dp over time, and the residual."""

from __future__ import annotations


def plot_identification(result, records, path, *, max_points: int = 20000) -> None:
    """Two panels per record column-stacked: dp measured (raw, light) and in the regression domain
    (window means) with the prediction; below, measured - predicted. Writes `path` (PNG, ...)."""
    import numpy as np

    from hem_cli.plots import figure, save

    n = len(records)
    fig = figure(figsize=(5 * n, 6))
    axes = fig.subplots(2, n, squeeze=False, sharex="col", gridspec_kw={"height_ratios": [3, 1]})
    for i, rec in enumerate(records):
        top, bot = axes[0, i], axes[1, i]
        step = max(1, rec.t.size // max_points)
        top.plot(rec.t[::step], np.asarray(rec.dp)[::step] / 1e3, color="0.75", lw=0.5, label="dp measured")
        if i < len(result.predicted):
            tm, meas, pred = result.time[i], result.measured[i], result.predicted[i]
            s = max(1, tm.size // max_points)
            top.plot(tm[::s], meas[::s] / 1e3, lw=0.8, label="measured (filtered)")
            top.plot(tm[::s], pred[::s] / 1e3, lw=0.8, ls="--", label="predicted")
            bot.plot(tm[::s], (meas[::s] - pred[::s]) / 1e3, lw=0.6, color="C3")
        top.set_title(getattr(rec, "source", f"record {i + 1}"), fontsize=9)
        top.set_ylabel("dp [kPa]")
        bot.set_ylabel("residual [kPa]")
        bot.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8, loc="upper right")
    est = ", ".join(f"{e.name} = {e.value:.4g} ± {e.stderr:.2g}" for e in result.estimates)
    fig.suptitle(f"{result.kind} ({result.method}): {est}; R² = {result.r2:.5f}", fontsize=9)
    fig.tight_layout()
    save(fig, path, dpi=100)
