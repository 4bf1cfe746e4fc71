"""Plots of LP sweeps and time histories (a matplotlib Figure on the Agg canvas, see hem_cli.plots)."""

import numpy as np

from hem_cli.plots import deferrable


SWEEP_COLUMNS = ("frequency", "amplitude", "K_dyn", "loss_angle", "state", "converged")  # what plot_sweep reads


def _portable_sweep(args, kwargs):
    """plot_sweep's call with its result reduced to SWEEP_COLUMNS (a SimpleNamespace of arrays,
    the states as str): the plot process unpickles it without importing the solver."""
    from types import SimpleNamespace

    args, kwargs = list(args), dict(kwargs)
    where = (args, 0) if args else (kwargs, "result")
    result = where[0][where[1]]
    where[0][where[1]] = SimpleNamespace(**{name: np.asarray(getattr(result, name), str if name == "state" else None)
                                            for name in SWEEP_COLUMNS})
    return tuple(args), kwargs


@deferrable(portable=_portable_sweep)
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
    from hem_cli.plots import figure, grid, save
    from hem_cli.plots import title as place_title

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
    axes = grid(fig, 3 if overlay else 2, height_ratios=(2, 2, 1) if overlay else (1, 1), top=0.35, right=0.2,
                hgap=0.12).subplots(sharex=True)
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
        color = colors[g] = _curve(a1, a2, x, kd, phi, r.state[m][order], r.converged[m][order], boil[m][order],
                                   marks, label=lab + ("" if direction is None else f", stepped {direction}"))
        if direction is not None:
            _arrows(a1, x, kd, direction, color)
            _arrows(a2, x, phi, direction, color)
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
    _frame(axes, by_amplitude)
    what = f"{freqs[0]:.4g} Hz" if by_amplitude and freqs.size == 1 else ", ".join(f"{a * 1e3:g} mm" for a in amps[:6])
    place_title(a1, f"{title + ': ' if title else ''}Kd and loss angle, {what}", fontsize="medium")
    _legend_below(fig, *a1.get_legend_handles_labels(), marks)
    save(fig, path)


def _curve(a1, a2, x, kd, phi, state, converged, cavitation, marks, marker=None, **line):
    """One curve of Kd [N/mm] on a1 and the loss angle [deg] on a2 over x (increasing), with the
    marks of plot_sweep: points in a state other than centred (state "" where unknown: a measured
    file) as open circles on a shaded span, points not converged as black x, cavitating points
    as CAVITATION_MARK; adds "other", "bad", "cavitation" to `marks` where drawn. line: as for
    ax.plot (label, color, ls); marker: open markers on the points (measured data). The colour."""
    points = {} if marker is None else dict(marker=marker, ms=4, mfc="none")
    curve, = a1.plot(x, kd, **points, **line)
    color = curve.get_color()
    a2.plot(x, phi, **points, **{**line, "label": None, "color": color})
    other = (state != "centred") & (state != "")
    if other.any():
        marks.add("other")
        for ax, y in ((a1, kd), (a2, phi)):
            ax.plot(x[other], y[other], "o", mfc="none", color=color)
            for lo, hi in _spans(x, other):
                ax.axvspan(lo, hi, color=color, alpha=0.08, lw=0)
    bad = ~converged
    if bad.any():
        marks.add("bad")
        a1.plot(x[bad], kd[bad], "kx")
        a2.plot(x[bad], phi[bad], "kx")
    if cavitation.any():
        marks.add("cavitation")
        a1.plot(x[cavitation], kd[cavitation], gid="cavitation", **CAVITATION_MARK)
        a2.plot(x[cavitation], phi[cavitation], gid="cavitation", **CAVITATION_MARK)
    return color


def _frame(axes, by_amplitude):
    """Log x axis with plain 1-2-5 ticks, the axis labels with their units, and the grid."""
    from hem_cli.plots import plain_log_ticks

    axes[0].set_xscale("log")
    plain_log_ticks(axes[-1].xaxis)
    axes[0].set_ylabel("Kd [N/mm]")
    axes[1].set_ylabel("loss angle [deg]")
    axes[-1].set_xlabel("amplitude (peak) [mm]" if by_amplitude else "frequency [Hz]")
    for ax in axes[:2]:
        ax.grid(True, which="both", alpha=0.3)


def _legend_below(fig, handles, labels, marks):
    """The curves' legend with an entry per kind of mark drawn (`marks` of _curve), below the
    axes in 3 columns, the axes' grid raised above its rows (the figure's bottom margin: the x
    tick labels, the x label and the legend, in inches)."""
    from matplotlib.lines import Line2D

    handles, labels = list(handles), list(labels)
    if "other" in marks:
        handles.append(Line2D([], [], marker="o", mfc="none", ls="", color="0.4"))
        labels.append("not the centred periodic state (shaded; see state)")
    if "bad" in marks:
        handles.append(Line2D([], [], marker="x", ls="", color="k"))
        labels.append("not converged")
    if "cavitation" in marks:
        handles.append(Line2D([], [], **CAVITATION_MARK))
        labels.append(CAVITATION_LABEL)
    fig.legend(handles, labels, loc="lower center", ncol=min(3, len(labels)), fontsize="small", frameon=False)
    rows = -(-len(labels) // 3)
    fig.axes[0].get_gridspec().update(bottom=(0.7 + 0.22 * rows) / fig.get_figheight())
    for ax in fig.axes:  # GridSpec.update moves the axes of pyplot's figures only
        ax.set_position(ax.get_subplotspec().get_position(fig))


OVERLAY_COLORS = ("C0", "C1", "C2", "C4", "C5", "C9")  # one per sweep; no red (cavitation) or grey (marks)
OVERLAY_STYLES = ("-", "--", ":", "-.")  # one per amplitude (per frequency over amplitude)
MAX_OVERLAY = len(OVERLAY_COLORS)  # sweeps in one figure: more colours and legend rows no longer read


def overlay_labels(count: int, labels, default=None, where=("sweeps", "labels")) -> list[str]:
    """The legend labels of `count` sweeps: `labels` (one per sweep, distinct), or `default` (a
    list) where labels is empty or None; an InputError for a count of sweeps outside
    1..MAX_OVERLAY, another count of labels, or a label given twice, at `where` (the names of
    the sweeps and of the labels, as the caller knows them)."""
    from hem_cli.errors import InputError

    if not 1 <= count <= MAX_OVERLAY:
        raise InputError(f"{count} sweeps; one figure overlays 1 to {MAX_OVERLAY} legibly (a colour each)",
                         where=where[0], hint="split them over several figures")
    names = [str(n) for n in (labels or default)]
    if len(names) != count:
        raise InputError(f"{len(names)} label{'s' * (len(names) != 1)} for {count} sweep{'s' * (count != 1)}",
                         where=where[1], hint="give one label per sweep, in order")
    twice = next((n for k, n in enumerate(names) if n in names[:k]), None)
    if twice is not None:
        raise InputError(f"'{twice}' labels two sweeps", where=where[1], hint="give each sweep its own label")
    return names


def _columns(sweep):
    """frequency [Hz], amplitude [m], K_dyn [N/m], loss_angle [deg], state, converged, cavitation
    of a SweepResult or of a mapping of those columns (hem_cli.io.sweep_csv.read_sweeps)."""
    from collections.abc import Mapping

    def get(name, default=None):
        value = sweep.get(name, default) if isinstance(sweep, Mapping) else getattr(sweep, name, default)
        return default if value is None else np.asarray(value)

    f = np.asarray(get("frequency"), float)
    return (f, np.asarray(get("amplitude"), float), np.asarray(get("K_dyn"), float), np.asarray(get("loss_angle"), float),
            np.asarray(get("state", np.full(f.size, "")), str), np.asarray(get("converged", np.ones(f.size, bool)), bool),
            np.asarray(get("cavitation", np.zeros(f.size, bool)), bool))


@deferrable
def plot_overlay(sweeps, labels, path, title=None, where=("sweeps", "labels")):
    """Kd [N/mm] and loss angle [deg] of several sweeps in one figure, drawn as plot_sweep draws
    one (log x axis with plain ticks, the same state, convergence and cavitation marks): one
    colour per sweep (OVERLAY_COLORS, at most MAX_OVERLAY sweeps), one line style per amplitude
    (OVERLAY_STYLES, at most 4 amplitudes over all the sweeps; the same amplitude has the same
    style in every sweep), a curve per sweep and amplitude labelled "<label>, <amplitude> mm".
    Over frequency, unless every sweep has fewer frequencies than amplitudes: then over
    amplitude, a curve per sweep and frequency. A sweep with no state (a measured file) is drawn
    as open markers on its line.

    sweeps : SweepResults, or mappings with their columns frequency [Hz], amplitude [m], K_dyn
        [N/m], loss_angle [deg], and optionally state, converged, cavitation (read_sweeps' dict).
    labels : one distinct legend label per sweep. title : the figure's title, or a default.
    Bad input (counts, mixed layouts, too many amplitudes) is an InputError at `where` (the names
    of the sweeps and the labels, as the caller knows them) before anything is written.
    """
    from hem_cli.errors import InputError
    from hem_cli.plots import figure, grid, save
    from hem_cli.plots import title as place_title

    labels = overlay_labels(len(sweeps), labels, where=where)
    data = [_columns(s) for s in sweeps]
    over_amplitude = [np.unique(a).size > np.unique(f).size for f, a, *_ in data]
    if len(set(over_amplitude)) > 1:
        mixed = ", ".join(lab for lab, by in zip(labels, over_amplitude) if by)
        raise InputError(f"{mixed}: an amplitude sweep (fewer frequencies than amplitudes) among sweeps over frequency; "
                         "they share no x axis", where=where[0], hint="overlay amplitude sweeps with amplitude sweeps")
    by_amplitude = over_amplitude[0]
    group_of = [(f if by_amplitude else a) for f, a, *_ in data]
    groups = []  # in the order the sweeps give them: the first sweep's first amplitude solid
    for g in np.concatenate([np.unique(g) for g in group_of]):
        if not np.isclose(g, groups, rtol=1e-6, atol=0).any():
            groups.append(g)
    groups = np.array(groups)
    shown = [f"{g:.4g} Hz" if by_amplitude else f"{g * 1e3:g} mm" for g in groups]
    if groups.size > len(OVERLAY_STYLES):
        raise InputError(f"{groups.size} {'frequencies' if by_amplitude else 'amplitudes'} over the sweeps "
                         f"({', '.join(shown)}); one figure tells {len(OVERLAY_STYLES)} apart (a line style each)",
                         where=where[0], hint="split the sweeps over several figures")
    curves = sum(np.isclose(g[:, None], groups, rtol=1e-6, atol=0).any(axis=0).sum() for g in group_of)
    fig = figure(figsize=(7.5, 6.5 + 0.2 * -(-(curves + 3) // 3)), dpi=120)  # room for the legend's rows
    axes = grid(fig, 2, top=0.35, right=0.2, hgap=0.12).subplots(sharex=True)
    marks = set()
    for k, ((f, a, kd, phi, state, ok, boil), label) in enumerate(zip(data, labels)):
        x_of, g_of = (a * 1e3, f) if by_amplitude else (f, a)
        measured = bool(np.all(state == ""))
        for j, g in enumerate(groups):
            m = np.isclose(g_of, g, rtol=1e-6, atol=0)
            if not m.any():
                continue
            o = np.argsort(x_of[m], kind="stable")
            _curve(axes[0], axes[1], x_of[m][o], kd[m][o] / 1e3, phi[m][o], state[m][o], ok[m][o], boil[m][o], marks,
                   marker="o" if measured else None, label=f"{label}, {shown[j]}", color=OVERLAY_COLORS[k],
                   ls=OVERLAY_STYLES[j], lw=1.0 if measured else 1.5)
    _frame(axes, by_amplitude)
    place_title(axes[0], title or f"Kd and loss angle of {len(data)} sweep{'s' * (len(data) > 1)}", fontsize="medium")
    _legend_below(fig, *axes[0].get_legend_handles_labels(), marks)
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
    from hem_cli.plots import figure, grid, plain_log_ticks, title

    marked = (r.converged & (r.state != "centred")).any() or (~r.converged).any() or boil.any()
    fig = figure(figsize=(11, 4.5), dpi=120)
    axes = grid(fig, 1, 2, top=0.35, right=0.1, bottom=0.95 if marked else 0.55, wgap=0.35).subplots(sharey=True)
    Fg, Ag = np.meshgrid(freqs, amps * 1e3)
    kd = np.full(Fg.shape, np.nan)
    phi = np.full(Fg.shape, np.nan)
    fi = np.searchsorted(freqs, r.frequency)
    ai = np.searchsorted(amps, r.amplitude)
    ok = r.converged
    kd[ai[ok], fi[ok]] = r.K_dyn[ok] / 1e3
    phi[ai[ok], fi[ok]] = r.loss_angle[ok]
    for ax, z, label in ((axes[0], kd, "Kd [N/mm]"), (axes[1], phi, "loss angle [deg]")):
        cs = ax.contourf(Fg, Ag, np.ma.masked_invalid(z), levels=16, cmap="viridis")
        fig.colorbar(cs, ax=ax, label=label)
        other = r.converged & (r.state != "centred")
        ax.plot(r.frequency[other], r.amplitude[other] * 1e3, "o", ms=3, mfc="w", mec="k", mew=0.5,
                ls="none", label="not the centred periodic state" if other.any() else None)
        ax.plot(r.frequency[~ok], r.amplitude[~ok] * 1e3, "rx", label="not converged" if (~ok).any() else None)
        if boil.any():  # unclipped: the marks often sit on the map's edge (the largest amplitude)
            ax.plot(r.frequency[boil], r.amplitude[boil] * 1e3, gid="cavitation", label=CAVITATION_LABEL,
                    clip_on=False, zorder=3, **CAVITATION_MARK)
        ax.set_xscale("log")
        ax.set_yscale("log")
        plain_log_ticks(ax.xaxis)
        plain_log_ticks(ax.yaxis)
        ax.set_xlabel("frequency [Hz]")
        title(ax, label)
    axes[0].set_ylabel("amplitude (peak) [mm]")
    if marked:  # below the maps, where it hides no data
        fig.legend(*axes[1].get_legend_handles_labels(), loc="lower center", ncol=2, fontsize="small")
    return fig


@deferrable
def plot_history(history, path, gap=None, vapour_level=None):
    """Time histories of one periodic steady state, each quantity on its own axis (x, F, P1, P2,
    Qi, Qd, xd with the cage at +-gap when given [m]), and the force-displacement loop;
    vapour_level: the gauge P1 [Pa] at which the upper chamber's absolute pressure is the fluid's
    vapour pressure, drawn on the P1 axis where given."""
    from hem_cli.plots import figure, grid, save, title

    h = history
    fig = figure(figsize=(11, 10), dpi=110)
    cells = grid(fig, 7, 2, width_ratios=(1.6, 1), top=0.45, right=0.2, hgap=0.12, wgap=0.9)
    t = h.t * 1e3
    series = (("x [mm]", h.x * 1e3), ("F [N]", h.F), ("P1 [kPa]", h.P1 / 1e3), ("P2 [kPa]", h.P2 / 1e3),
              ("Qi [cm^3/s]", h.Qi * 1e6), ("Qd [cm^3/s]", h.Qd * 1e6), ("xd [mm]", h.xd * 1e3))
    first = None
    for row, (label, y) in enumerate(series):
        ax = fig.add_subplot(cells[row, 0], sharex=first)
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
    loop = fig.add_subplot(cells[:, 1])
    loop.plot(h.x * 1e3, h.F, lw=1.2)
    loop.set_xlabel("x [mm]")
    loop.set_ylabel("F [N]")
    title(loop, "force-displacement loop", fontsize="small")
    loop.grid(True, alpha=0.3)
    fig.suptitle(f"{h.frequency:g} Hz, {h.amplitude * 1e3:g} mm peak: Kd {abs(h.K) / 1e3:.4g} N/mm, loss angle "
                 f"{np.degrees(np.angle(h.K)):.3g} deg, state {h.state}", y=1 - 0.1 / 10)
    save(fig, path)
