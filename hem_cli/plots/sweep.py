"""Plots of LP sweeps and time histories (a matplotlib Figure on the Agg canvas, see hem_cli.plots)."""

import numpy as np


def plot_sweep(result, path, measured=None, direction=None, title=None, cavitation=None):
    """Kd [N/mm] and loss angle [deg] of a sweep, in the layout its grid calls for:

    - over frequency (log axis), one curve per amplitude (the usual sweep);
    - over amplitude (log axis), one curve per frequency, when there are fewer frequencies than
      amplitudes (an amplitude sweep);
    - as filled contour maps over log frequency x log amplitude, when there are at least 3 of
      each on a full grid (a map).
    On curves: points in a state other than centred are open circles on a shaded span, points
    not converged black x (both in the legend when present); the legend sits below the axes.
    measured : a MeasuredSweep (frequency [Hz], amplitude [m], K complex [N/m]), overlaid as
    markers on frequency curves, labelled with its file name (a rig's data, or the opposite
    direction of a stepped test), with a panel of the Kd error per amplitude [%] where its
    points match the sweep's. direction : "up" or "down" for a stepped test: arrowheads along
    the curves in the order the test stepped. title : the mount's name, for the title.
    cavitation : bool per point (the sweep CSV's cavitation column), or None: those points are
    marked with red triangles (CAVITATION_MARK), on curves and maps, with a legend entry.
    """
    from matplotlib.lines import Line2D

    from hem_cli.plots import figure, plain_log_ticks, save

    r = result
    boil = np.zeros(r.frequency.size, bool) if cavitation is None else np.asarray(cavitation, bool)
    freqs, amps = np.unique(r.frequency), np.unique(r.amplitude)
    full = freqs.size * amps.size == r.frequency.size
    if full and freqs.size >= 3 and amps.size >= 3:
        save(_map(r, freqs, amps, boil), path)
        return
    by_amplitude = amps.size > freqs.size
    overlay = measured is not None and not by_amplitude
    fig = figure(figsize=(7.5, 8.5 if overlay else 7), dpi=120)
    axes = fig.subplots(3 if overlay else 2, 1, sharex=True,
                        gridspec_kw={"height_ratios": (2, 2, 1) if overlay else (1, 1)})
    a1, a2 = axes[0], axes[1]
    groups, x_of = (freqs, r.amplitude * 1e3) if by_amplitude else (amps, r.frequency)
    marks = set()
    colors = {}
    for g in groups:
        m = (r.frequency == g) if by_amplitude else (r.amplitude == g)
        order = np.argsort(x_of[m])
        lab = f"{g:.4g} Hz" if by_amplitude else f"{g * 1e3:g} mm"
        x = x_of[m][order]
        kd, phi = r.K_dyn[m][order] / 1e3, r.loss_angle[m][order]
        line, = a1.plot(x, kd, label=lab + ("" if direction is None else f", stepped {direction}"))
        color = colors[g] = line.get_color()
        a2.plot(x, phi, color=color)
        if direction is not None:
            _arrows(a1, x, kd, direction, color)
            _arrows(a2, x, phi, direction, color)
        other = r.state[m][order] != "centred"
        if other.any():
            marks.add("other")
            for ax, y in ((a1, kd), (a2, phi)):
                ax.plot(x[other], y[other], "o", mfc="none", color=color)
                for lo, hi in _spans(x, other):
                    ax.axvspan(lo, hi, color=color, alpha=0.08, lw=0)
        bad = ~r.converged[m][order]
        if bad.any():
            marks.add("bad")
            a1.plot(x[bad], kd[bad], "kx")
            a2.plot(x[bad], phi[bad], "kx")
        hot = boil[m][order]
        if hot.any():
            marks.add("cavitation")
            a1.plot(x[hot], kd[hot], gid="cavitation", **CAVITATION_MARK)
            a2.plot(x[hot], phi[hot], gid="cavitation", **CAVITATION_MARK)
    if overlay:
        from pathlib import Path

        from hem_cli.core.compare import amplitude_groups

        K = np.asarray(measured.K)
        name = Path(str(measured.source)).name
        a3 = axes[2]
        for k, rows in enumerate(amplitude_groups(np.asarray(measured.amplitude, float))):
            X = measured.amplitude[rows[0]]
            color = next((c for a, c in colors.items() if np.isclose(a, X, rtol=1e-6)), "k")
            a1.plot(measured.frequency[rows], np.abs(K[rows]) / 1e3, "o", mfc="none", color=color,
                    label=name if k == 0 else None)
            a2.plot(measured.frequency[rows], np.degrees(np.angle(K[rows])), "o", mfc="none", color=color)
            m = np.isclose(r.amplitude, X, rtol=1e-6)
            if m.sum() < 2:
                continue
            o = np.argsort(r.frequency[m])
            f_r = measured.frequency[rows]
            inside = (f_r >= r.frequency[m][o][0]) & (f_r <= r.frequency[m][o][-1])
            model = np.exp(np.interp(np.log(f_r[inside]), np.log(r.frequency[m][o]), np.log(r.K_dyn[m][o])))
            err = 100 * (model / np.abs(K[rows][inside]) - 1)
            a3.plot(f_r[inside], err, "o-", ms=3, lw=0.8, color=color)
        a3.axhline(0, color="k", lw=0.6)
        a3.set_ylabel(f"Kd error vs {name} [%]", fontsize="small")
        a3.grid(True, which="both", alpha=0.3)
    a1.set_xscale("log")
    plain_log_ticks(axes[-1].xaxis)
    a1.set_ylabel("Kd [N/mm]")
    a2.set_ylabel("loss angle [deg]")
    axes[-1].set_xlabel("amplitude (peak) [mm]" if by_amplitude else "frequency [Hz]")
    a1.grid(True, which="both", alpha=0.3)
    a2.grid(True, which="both", alpha=0.3)
    handles, labels = a1.get_legend_handles_labels()
    if "other" in marks:
        handles.append(Line2D([], [], marker="o", mfc="none", ls="", color="0.4"))
        labels.append("not the centred periodic state (shaded; see state)")
    if "bad" in marks:
        handles.append(Line2D([], [], marker="x", ls="", color="k"))
        labels.append("not converged")
    if "cavitation" in marks:
        handles.append(Line2D([], [], **CAVITATION_MARK))
        labels.append(CAVITATION_LABEL)
    what = f"{freqs[0]:.4g} Hz" if by_amplitude and freqs.size == 1 else ", ".join(f"{a * 1e3:g} mm" for a in amps[:6])
    a1.set_title(f"{title + ': ' if title else ''}Kd and loss angle, {what}", fontsize="medium")
    fig.legend(handles, labels, loc="lower center", ncol=min(3, len(labels)), fontsize="small", frameon=False)
    fig.tight_layout(rect=(0, 0.04 + 0.025 * ((len(labels) - 1) // 3), 1, 1))
    save(fig, path)


CAVITATION_MARK = dict(marker="v", ms=7, mfc="none", mec="tab:red", mew=1.2, ls="none")
CAVITATION_LABEL = "cavitation (P1 below the vapour pressure)"


def _spans(x, flag):
    """(lo, hi) x-ranges of the runs of True in flag, each widened to its neighbours' midpoints."""
    out = []
    i = 0
    while i < x.size:
        if flag[i]:
            j = i
            while j + 1 < x.size and flag[j + 1]:
                j += 1
            lo = np.sqrt(x[i - 1] * x[i]) if i > 0 else x[i]
            hi = np.sqrt(x[j] * x[j + 1]) if j + 1 < x.size else x[j]
            out.append((lo, hi))
            i = j + 1
        else:
            i += 1
    return out


def _arrows(ax, x, y, direction, color, every=8):
    """Arrowheads on a curve (x increasing) pointing the way a stepped test went."""
    idx = np.arange(every // 2, x.size - 1, every)
    for i in idx:
        a, b = (i, i + 1) if direction == "up" else (i + 1, i)
        ax.annotate("", xy=(x[b], y[b]), xytext=(x[a], y[a]),
                    arrowprops=dict(arrowstyle="-|>", color=color, lw=0, mutation_scale=12))


def _map(r, freqs, amps, boil):
    """Filled contours of Kd and the loss angle over (frequency, amplitude), log axes."""
    from hem_cli.plots import figure

    fig = figure(figsize=(11, 4.5), dpi=120)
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
                ls="none", label="not the centred periodic state" if other.any() else None)
        ax.plot(r.frequency[~ok], r.amplitude[~ok] * 1e3, "rx", label="not converged" if (~ok).any() else None)
        if boil.any():  # unclipped: the marks often sit on the map's edge (the largest amplitude)
            ax.plot(r.frequency[boil], r.amplitude[boil] * 1e3, gid="cavitation", label=CAVITATION_LABEL,
                    clip_on=False, zorder=3, **CAVITATION_MARK)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("frequency [Hz]")
        ax.set_title(title)
    axes[0].set_ylabel("amplitude (peak) [mm]")
    marked = (r.converged & (r.state != "centred")).any() or (~r.converged).any() or boil.any()
    if marked:  # below the maps, where it hides no data
        fig.legend(*axes[1].get_legend_handles_labels(), loc="lower center", ncol=2, fontsize="small")
    fig.tight_layout(rect=(0, 0.07 if marked else 0, 1, 1))
    return fig


def plot_history(history, path, gap=None, vapour_level=None):
    """Time histories of one periodic steady state, each quantity on its own axis (x, F, P1, P2,
    Qi, Qd, xd with the cage at +-gap when given [m]), and the force-displacement loop;
    vapour_level: the gauge P1 [Pa] at which the upper chamber's absolute pressure is the fluid's
    vapour pressure, drawn on the P1 axis where given."""
    from hem_cli.plots import figure, save

    h = history
    fig = figure(figsize=(11, 10), dpi=110)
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
        if label.startswith("P1") and vapour_level is not None:
            ax.axhline(vapour_level / 1e3, color="C3", ls="--", lw=0.8)
            ax.text(t[0], vapour_level / 1e3, " vapour pressure", va="bottom", fontsize="x-small", color="C3")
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
    save(fig, path)
