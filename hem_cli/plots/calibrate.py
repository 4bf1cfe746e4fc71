"""Plot of a calibration: measured, initial and calibrated Kd and loss angle (Agg, lazy import)."""

import numpy as np

from hem_cli.plots import deferrable


@deferrable
def plot_calibration(result, measured, path):
    """Kd [N/mm] and loss angle [deg] vs frequency (log axis) at the measured points, per amplitude:
    measured (markers), model at the start parameters (dashed), calibrated model (solid); and a
    residual panel, |K_model - K_meas| / |K_meas| of the calibrated model [%], with the data's
    noise floor when it is known.

    result : core.calibrate.CalibrationResult   measured : core.compare.MeasuredSweep (same rows).
    """
    from hem_cli.core.compare import amplitude_groups
    from hem_cli.plots import figure, grid, plain_log_ticks, save, title

    fig = figure(figsize=(7, 8), dpi=120)
    a1, a2, a3 = grid(fig, 3, height_ratios=(2, 2, 1), top=0.35, bottom=0.55, right=0.2, hgap=0.12).subplots(sharex=True)
    for k, rows in enumerate(amplitude_groups(np.asarray(measured.amplitude, float))):
        rows = rows[np.argsort(measured.frequency[rows])]
        f = measured.frequency[rows]
        color = f"C{k % 10}"
        lab = f"{measured.amplitude[rows[0]] * 1e3:g} mm"
        for K, style, what in ((measured.K[rows], "o", "measured"), (result.K_start[rows], "--", "initial"),
                               (result.K_final[rows], "-", "calibrated")):
            kw = {"mfc": "none", "ms": 4} if style == "o" else {}
            a1.plot(f, np.abs(K) / 1e3, style, color=color, label=f"{lab} {what}", **kw)
            a2.plot(f, np.degrees(np.angle(K)), style, color=color, **kw)
        r = np.abs((result.K_final[rows] - measured.K[rows]) / measured.K[rows])
        a3.plot(f, 100 * r, "o-", color=color, ms=3, lw=0.8)
    if np.isfinite(result.noise_floor):
        a3.axhline(100 * result.noise_floor, color="k", ls="--", lw=0.8, label="noise floor")
        a3.legend(fontsize=7)
    a1.set_xscale("log")
    plain_log_ticks(a3.xaxis)
    a1.set_ylabel("Kd [N/mm]")
    a2.set_ylabel("loss angle [deg]")
    a3.set_ylabel("|residual| [%]")
    a3.set_xlabel("frequency [Hz]")
    a3.grid(True, which="both", alpha=0.3)
    title(a1, f"calibration: rms residual {100 * result.rms_rel_start:.3g} % -> {100 * result.rms_rel:.3g} %")
    a1.legend(fontsize=7)
    a1.grid(True, which="both", alpha=0.3)
    a2.grid(True, which="both", alpha=0.3)
    save(fig, path)
