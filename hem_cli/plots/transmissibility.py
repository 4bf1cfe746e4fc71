"""Plots of a mass on the mount: transmissibility and the mass's motion over frequency, and the
time histories of one steady state (a matplotlib Figure on the Agg canvas, see hem_cli.plots)."""

import numpy as np

from hem_cli.plots import deferrable


@deferrable
def plot_transmissibility(result, path, title=None, linear=None):
    """|T| [-] (log), its phase [deg] and the mass's first-harmonic amplitude |X_1| [mm] (log) over
    frequency (log) of a `core.engine.ForcedSweep`; |T| = 1 dotted; points in a state other than
    centred as open circles, points not converged as black x. linear: the linearised mount's
    ForcedSweep (the closed form), drawn dashed for comparison."""
    from hem_cli.plots import figure, grid, plain_log_ticks, save

    r = result
    o = np.argsort(r.frequency)
    f = r.frequency[o]
    T, X, state, conv = r.T[o], r.X[o], r.state[o], r.converged[o]
    fig = figure(figsize=(7.5, 8), dpi=120)
    axes = grid(fig, 3, top=0.45, bottom=0.55, right=0.2, hgap=0.12).subplots(sharex=True)
    series = (("|T| = |F_1 / F0| [-]", np.abs(T), True), ("phase of T [deg]", np.degrees(np.arctan2(T.imag, T.real)), False),
              ("x amplitude |X_1| [mm]", np.abs(X) * 1e3, True))
    ref = None
    if linear is not None:
        lo = np.argsort(linear.frequency)
        Tl, Xl = linear.T[lo], linear.X[lo]
        ref = (np.abs(Tl), np.degrees(np.arctan2(Tl.imag, Tl.real)), np.abs(Xl) * 1e3)
    for k, (ax, (label, y, log)) in enumerate(zip(axes, series)):
        if ref is not None:
            ax.plot(linear.frequency[lo], ref[k], "--", color="0.5", lw=1.0, label="linearised (closed form, plate free)")
        ax.plot(f, y, "-", color="C0", lw=1.4, label="this mount" if ref is not None else None)
        odd = state != "centred"
        if odd.any():
            ax.plot(f[odd], y[odd], "o", mfc="none", color="C1", label="not the centred orbit (marched test)")
        bad = ~conv
        if bad.any():
            ax.plot(f[bad], y[bad], "x", color="k", label="not converged")
        ax.set_ylabel(label)
        ax.set_xscale("log")
        if log:
            ax.set_yscale("log")
            plain_log_ticks(ax.yaxis)
        ax.grid(True, alpha=0.3)
    axes[0].axhline(1.0, color="k", ls=":", lw=0.8)
    plain_log_ticks(axes[-1].xaxis)
    axes[-1].set_xlabel("frequency [Hz]")
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        axes[0].legend(fontsize="small")
    name = f"{title}: " if title else ""
    fig.suptitle(f"{name}{r.mass:g} kg, {r.force:g} N peak; static deflection {r.static_deflection * 1e3:.3g} mm",
                 y=1 - 0.1 / 8)
    save(fig, path)


@deferrable
def plot_forced_history(history, path, gap=None):
    """Time histories of one steady state of the mass on the mount (`core.engine.ForcedHistory`):
    x, the exciting and the transmitted force, P1, P2, Qi, Qd and xd (the cage at +-gap [m]
    when given)."""
    from hem_cli.plots import figure, grid, plot_long, save

    h = history
    fig = figure(figsize=(9, 10), dpi=110)
    t = h.t * 1e3
    series = (("x [mm]", h.x * 1e3), ("P1 [kPa]", h.P1 / 1e3), ("P2 [kPa]", h.P2 / 1e3), ("Qi [cm^3/s]", h.Qi * 1e6),
              ("Qd [cm^3/s]", h.Qd * 1e6), ("xd [mm]", h.xd * 1e3))
    axes = grid(fig, len(series) + 1, top=0.45, bottom=0.55, right=0.2, hgap=0.12).subplots(sharex=True)
    axes[0].plot(t, h.Fe, lw=1.2, label="exciting F0 sin(wt)")
    axes[0].plot(t, h.F, lw=1.2, label="transmitted (dynamic part)")
    axes[0].set_ylabel("force [N]", fontsize="small")
    axes[0].legend(fontsize="x-small", loc="upper right")
    for ax, (label, y) in zip(axes[1:], series):
        plot_long(ax, t, y, lw=1.2)
        ax.set_ylabel(label, fontsize="small")
        if label.startswith("xd") and gap:
            for sign in (1, -1):
                ax.axhline(sign * gap * 1e3, color="k", ls="--", lw=0.8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [ms]")
    p = h.point
    T = complex(p.T[0])
    fig.suptitle(f"{p.frequency[0]:g} Hz, {p.mass:g} kg, {p.force:g} N peak: |T| {abs(T):.4g}, phase "
                 f"{np.degrees(np.angle(T)):.4g} deg, x amplitude {abs(complex(p.X[0])) * 1e3:.4g} mm, state {p.state[0]}",
                 y=1 - 0.1 / 10)
    save(fig, path)
