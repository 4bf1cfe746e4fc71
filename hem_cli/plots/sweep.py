"""Plots of LP sweeps and time histories (a matplotlib Figure on the Agg canvas, see hem_cli.plots)."""

import numpy as np


def plot_sweep(result, path, measured=None, direction=None):
    """Kd [N/mm] and loss angle [deg] of a sweep, in the layout its grid calls for:

    - over frequency (log axis), one curve per amplitude (the usual sweep);
    - over amplitude (log axis), one curve per frequency, when there are fewer frequencies than
      amplitudes (an amplitude sweep);
    - as filled contour maps over log frequency x log amplitude, when there are at least 3 of
      each on a full grid (a map).
    Non-converged points are marked x; points in a state other than centred are marked with
    open circles on the curves (their state is in the CSV). measured : a MeasuredSweep
    (frequency [Hz], amplitude [m], K complex [N/m]), overlaid as markers on frequency curves,
    labelled with its file name (a rig's data, or the opposite direction of a stepped test).
    direction : "up" or "down" for a stepped test: arrowheads along the curves in the order the
    test stepped.
    """
    from hem_cli.plots import figure, save

    r = result
    freqs, amps = np.unique(r.frequency), np.unique(r.amplitude)
    full = freqs.size * amps.size == r.frequency.size
    if full and freqs.size >= 3 and amps.size >= 3:
        fig = _map(r, freqs, amps)
    else:
        by_amplitude = amps.size > freqs.size
        fig = figure(figsize=(7, 6))
        a1, a2 = fig.subplots(2, 1, sharex=True)
        groups, x_of = (freqs, r.amplitude * 1e3) if by_amplitude else (amps, r.frequency)
        for g in groups:
            m = (r.frequency == g) if by_amplitude else (r.amplitude == g)
            order = np.argsort(x_of[m])
            lab = f"{g:.4g} Hz" if by_amplitude else f"{g * 1e3:g} mm"
            x = x_of[m][order]
            kd, phi = r.K_dyn[m][order] / 1e3, r.loss_angle[m][order]
            line, = a1.plot(x, kd, label=lab + ("" if direction is None else f", stepped {direction}"))
            a2.plot(x, phi, color=line.get_color(), label=lab)
            if direction is not None:
                _arrows(a1, x, kd, direction, line.get_color())
                _arrows(a2, x, phi, direction, line.get_color())
            other = (r.state[m][order] != "centred")
            if other.any():
                a1.plot(x[other], kd[other], "o", mfc="none", color=line.get_color())
                a2.plot(x[other], phi[other], "o", mfc="none", color=line.get_color())
            bad = ~r.converged[m][order]
            a1.plot(x[bad], kd[bad], "kx")
            a2.plot(x[bad], phi[bad], "kx")
        if measured is not None and not by_amplitude:
            from pathlib import Path

            K = np.asarray(measured.K)
            name = Path(str(measured.source)).name
            a1.plot(measured.frequency, np.abs(K) / 1e3, "o", mfc="none", color="k", label=name)
            a2.plot(measured.frequency, np.degrees(np.arctan2(K.imag, K.real)), "o", mfc="none",
                    color="k", label=name)
        a1.set_xscale("log")
        _plain_log_ticks(a2.xaxis)
        a1.set_ylabel("Kd [N/mm]")
        a2.set_ylabel("loss angle [deg]")
        a2.set_xlabel("amplitude (peak) [mm]" if by_amplitude else "frequency [Hz]")
        a1.legend(fontsize="small")
        a1.grid(True, which="both", alpha=0.3)
        a2.grid(True, which="both", alpha=0.3)
        a1.set_title("Kd and loss angle; o: not the centred periodic state, x: not converged",
                     fontsize="small")
        fig.tight_layout()
    save(fig, path, dpi=120)


def _plain_log_ticks(axis):
    """Ticks of a log axis at 1, 2, 5 x 10^k, labelled as plain numbers (1, 2, 5, 10, 20, ...)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _arrows(ax, x, y, direction, color, every=8):
    """Arrowheads on a curve (x increasing) pointing the way a stepped test went."""
    idx = np.arange(every // 2, x.size - 1, every)
    for i in idx:
        a, b = (i, i + 1) if direction == "up" else (i + 1, i)
        ax.annotate("", xy=(x[b], y[b]), xytext=(x[a], y[a]),
                    arrowprops=dict(arrowstyle="-|>", color=color, lw=0, mutation_scale=12))


def _map(r, freqs, amps):
    """Filled contours of Kd and the loss angle over (frequency, amplitude), log axes."""
    from hem_cli.plots import figure

    fig = figure(figsize=(11, 4.5))
    axes = fig.subplots(1, 2, sharey=True)
    Fg, Ag = np.meshgrid(freqs, amps * 1e3)
    kd = np.full(Fg.shape, np.nan)
    phi = np.full(Fg.shape, np.nan)
    fi = np.searchsorted(freqs, r.frequency)
    ai = np.searchsorted(amps, r.amplitude)
    ok = r.converged
    kd[ai[ok], fi[ok]] = r.K_dyn[ok] / 1e3
    phi[ai[ok], fi[ok]] = r.loss_angle[ok]
    for ax, z, title in ((axes[0], kd, "Kd [N/mm]"), (axes[1], phi, "loss angle [deg]")):
        cs = ax.contourf(Fg, Ag, np.ma.masked_invalid(z), levels=16, cmap="viridis")
        fig.colorbar(cs, ax=ax, label=title)
        other = r.converged & (r.state != "centred")
        ax.plot(r.frequency[other], r.amplitude[other] * 1e3, "o", ms=3, mfc="w", mec="k", mew=0.5,
                ls="none", label="not the centred periodic state")
        ax.plot(r.frequency[~ok], r.amplitude[~ok] * 1e3, "rx", label="not converged")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("frequency [Hz]")
        ax.set_title(title)
    axes[0].set_ylabel("amplitude (peak) [mm]")
    marked = (r.converged & (r.state != "centred")).any() or (~r.converged).any()
    if marked:  # below the maps, where it hides no data
        fig.legend(*axes[1].get_legend_handles_labels(), loc="lower center", ncol=2, fontsize="small")
    fig.tight_layout(rect=(0, 0.07 if marked else 0, 1, 1))
    return fig


def plot_history(history, path, gap=None):
    """Time histories of one periodic steady state, each quantity on its own axis (x, F, P1, P2,
    Qi, Qd, xd with the cage at +-gap when given [m]), and the force-displacement loop."""
    from hem_cli.plots import figure, save

    h = history
    fig = figure(figsize=(11, 10))
    grid = fig.add_gridspec(7, 2, width_ratios=(1.6, 1))
    t = h.t * 1e3
    series = (("x [mm]", h.x * 1e3), ("F [N]", h.F), ("P1 [kPa]", h.P1 / 1e3), ("P2 [kPa]", h.P2 / 1e3),
              ("Qi [cm^3/s]", h.Qi * 1e6), ("Qd [cm^3/s]", h.Qd * 1e6), ("xd [mm]", h.xd * 1e3))
    first = None
    for row, (label, y) in enumerate(series):
        ax = fig.add_subplot(grid[row, 0], sharex=first)
        first = first or ax
        ax.plot(t, y, lw=1.2)
        ax.set_ylabel(label, fontsize="small")
        ax.grid(True, alpha=0.3)
        if row < len(series) - 1:
            ax.tick_params(labelbottom=False)
        if label.startswith("xd") and gap:
            for sign in (1, -1):
                ax.axhline(sign * gap * 1e3, color="k", ls="--", lw=0.8)
            ax.text(t[0], gap * 1e3, " cage (+-gap)", va="bottom", fontsize="x-small")
    ax.set_xlabel("t [ms]")
    loop = fig.add_subplot(grid[:, 1])
    loop.plot(h.x * 1e3, h.F, lw=1.2)
    loop.set_xlabel("x [mm]")
    loop.set_ylabel("F [N]")
    loop.set_title("force-displacement loop", fontsize="small")
    loop.grid(True, alpha=0.3)
    fig.suptitle(f"{h.frequency:g} Hz, {h.amplitude * 1e3:g} mm peak: Kd {abs(h.K) / 1e3:.4g} N/mm, loss angle "
                 f"{np.degrees(np.angle(h.K)):.3g} deg, state {h.state}")
    fig.tight_layout()
    save(fig, path, dpi=110)
