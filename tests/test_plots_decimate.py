"""Decimated records draw as the full ones: the min/max-per-pixel-column reduction
(hem_cli.plots.decimate), against a brute-force loop and pixel by pixel on the Agg canvas."""

import io

import numpy as np
import pytest

from hem_cli.plots.decimate import decimated, minmax_indices


def _record(n, seed):
    """A random walk with isolated one-sample spikes (the peaks a stride would drop)."""
    rng = np.random.default_rng(seed)
    y = np.cumsum(rng.normal(size=n))
    spikes = rng.choice(n, size=12, replace=False)
    y[spikes] += rng.choice([-1, 1], size=12) * rng.uniform(30, 80, size=12) * y.std()
    return np.linspace(0.0, 4.0, n), y, spikes


def _brute_extremes(x, y, columns):
    """Per column (equal width in x over x's range, the last one closed), the lowest and highest
    y, sample by sample."""
    out = {}
    for xi, yi in zip(x, y):
        c = min(int(columns * (xi - x[0]) / (x[-1] - x[0])), columns - 1)
        lo, hi = out.get(c, (yi, yi))
        out[c] = (min(lo, yi), max(hi, yi))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("n, columns", [(40_000, 640), (20_001, 1650), (7_919, 300)])
def test_every_column_keeps_its_extremes_and_first_and_last(n, columns, seed):
    x, y, spikes = _record(n, seed)
    keep = minmax_indices(x, y, columns)
    assert np.all(np.diff(keep) > 0) and keep[0] == 0 and keep[-1] == n - 1
    assert keep.size <= 4 * columns and set(spikes) <= set(keep)  # every spike survives
    xs, ys = decimated(x, y, columns)
    assert np.array_equal(xs, x[keep]) and np.array_equal(ys, y[keep])
    assert _brute_extremes(xs, ys, columns) == _brute_extremes(x, y, columns)


def test_short_unsorted_or_flat_records_are_kept_whole():
    x, y, _ = _record(1000, 3)
    assert np.array_equal(minmax_indices(x, y, 250), np.arange(1000))  # at most 4 a column
    assert np.array_equal(minmax_indices(x[::-1], y, 10), np.arange(1000))  # x decreasing: not binned
    assert np.array_equal(minmax_indices(np.zeros(1000), y, 10), np.arange(1000))  # no x range
    assert minmax_indices([], [], 5).size == 0


def test_non_finite_samples_are_kept_so_gaps_stay():
    x, y, _ = _record(50_000, 4)
    y[[10, 20_000, 20_001, 49_999]] = [np.nan, np.inf, np.nan, -np.inf]
    keep = minmax_indices(x, y, 100)
    assert {10, 20_000, 20_001, 49_999} <= set(keep)
    finite = np.isfinite(y)
    assert np.nanmax(np.where(finite, y, np.nan)) == y[keep][np.isfinite(y[keep])].max()


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="one sample each"):
        minmax_indices(np.arange(5.0), np.arange(4.0), 2)
    with pytest.raises(ValueError, match="at least 1"):
        minmax_indices(np.arange(5.0), np.arange(5.0), 0)


def _drawn(x, y, *, decimate, antialiased, width=1.0):
    """The pixels of one line, drawn with plots.plot_long (decimated) or ax.plot (every sample),
    on a bare axes `width` of a 640 x 240 px figure wide: an (rows, columns) array of darkness
    0..1 over the axes' columns."""
    from hem_cli.plots import figure, plot_long

    fig = figure(figsize=(6.4, 2.4), dpi=100)
    ax = fig.add_axes((0, 0, width, 1))
    ax.set_axis_off()
    kw = dict(color="k", lw=0.8, antialiased=antialiased)
    (plot_long if decimate else type(ax).plot)(ax, x, y, **kw)
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(y.min() - 0.02 * np.ptp(y), y.max() + 0.02 * np.ptp(y))
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba(), dtype=float) / 255
    return 1 - rgba[:, :int(round(640 * width)), :3].mean(axis=2)


def _column_extent(dark, threshold):
    """Per pixel column, the topmost and bottommost row drawn darker than threshold (-1 if none)."""
    ink = dark > threshold
    rows = np.arange(ink.shape[0])[:, None]
    top = np.where(ink.any(axis=0), np.where(ink, rows, ink.shape[0]).min(axis=0), -1)
    bottom = np.where(ink.any(axis=0), np.where(ink, rows, -1).max(axis=0), -1)
    return top, bottom


def _near(extent, pick):
    """Per column, pick (np.minimum for tops, np.maximum for bottoms) of the extent over the
    column and its two neighbours."""
    padded = np.r_[extent[:1], extent, extent[-1:]]
    return pick(pick(padded[:-2], padded[1:-1]), padded[2:])


@pytest.mark.parametrize("antialiased", [False, True])
@pytest.mark.parametrize("seed", [0, 5])
@pytest.mark.parametrize("width", [1.0, 0.3])
def test_decimated_line_covers_the_same_pixels_per_column(antialiased, seed, width):
    """Rendered on the Agg canvas, the decimated record (at most 4 of its 200 000 samples per
    column of the figure) reaches the record's top and bottom pixel exactly, and in every column
    the top and bottom pixel of the full record within one pixel, or in a neighbouring column
    (a line joining a peak to the next sample kept leans more than the full record's, and its
    width spills into the next column): no peak is lost, none is made up; and over 97 % of the
    columns match within a pixel, on an axes as wide as the figure (a column of samples per
    pixel) as on a narrower one, as in the plots (several columns of samples per pixel)."""
    x, y, _ = _record(200_000, seed)
    full = _drawn(x, y, decimate=False, antialiased=antialiased, width=width)
    fewer = _drawn(x, y, decimate=True, antialiased=antialiased, width=width)
    threshold = 0.3 if antialiased else 0.5
    (t_full, b_full), (t_dec, b_dec) = _column_extent(full, threshold), _column_extent(fewer, threshold)
    assert np.all(t_full >= 0) and np.all(t_dec >= 0)  # a line in every column
    assert t_full.min() == t_dec.min() and b_full.max() == b_dec.max()  # the record's peaks, exactly
    for mine, theirs in (((t_dec, b_dec), (t_full, b_full)), ((t_full, b_full), (t_dec, b_dec))):
        assert np.all(_near(mine[0], np.minimum) <= theirs[0] + 1)  # as high, here or next door
        assert np.all(_near(mine[1], np.maximum) >= theirs[1] - 1)  # as low
    exact = np.mean((np.abs(t_full - t_dec) <= 1) & (np.abs(b_full - b_dec) <= 1))
    assert exact > 0.97


def test_a_stride_would_lose_the_peaks_the_decimation_keeps():
    """The check above can fail: taking every 100th sample (what the whole-record panel did
    before) misses spikes by many pixels."""
    x, y, _ = _record(200_000, 0)
    full = _drawn(x, y, decimate=False, antialiased=False)
    strided = _drawn(x[::100], y[::100], decimate=False, antialiased=False)
    t_full, b_full = _column_extent(full, 0.5)
    t_str, b_str = _column_extent(strided, 0.5)
    assert max(np.max(np.abs(t_full - t_str)), np.max(np.abs(b_full - b_str))) > 20


def _identification_figure(monkeypatch, tmp_path, decimate: bool):
    """The figure `hem identify inertia-track data/track_level1.csv --plot` draws (the whole-record
    panel, its label whitened, decimated to the figure's pixel columns, or, with decimate=False, every sample drawn),
    rendered on its Agg canvas: (rgba array, the whole-record axes' pixel box (x0, y0, x1, y1),
    rows from the top, the record's length)."""
    import hem_cli.plots
    import hem_cli.plots.decimate
    from conftest import DATA
    from hem_cli.cli import app

    kept = []
    with monkeypatch.context() as patch:
        patch.setattr("sys.stdin", io.StringIO(""))  # no set piped in
        patch.setattr(hem_cli.plots, "save", lambda fig, path, **kwargs: kept.append(fig))
        if not decimate:
            patch.setattr(hem_cli.plots.decimate, "decimated",
                          lambda x, y, columns: (np.asarray(x, float), np.asarray(y, float)))
        app(["identify", "inertia-track", str(DATA / "track_level1.csv"), "-o", str(tmp_path / f"i{decimate}.yaml"),
             "--plot", str(tmp_path / "i.png")], standalone_mode=False)
    (fig,) = kept
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba(), dtype=float) / 255
    (whole,) = [ax for ax in fig.axes if "whole record" in ax.get_title()]
    (line,) = whole.get_lines()
    box = whole.get_window_extent()
    height = rgba.shape[0]
    pixels = (int(np.ceil(box.x0)) + 2, height - int(box.y1) + 2, int(box.x1) - 2, height - int(np.ceil(box.y0)) - 2)
    for text in whole.texts:  # the record's name and peak, drawn in the panel: white, to see the line alone
        t = text.get_window_extent()
        rgba[height - int(np.ceil(t.y1)) - 1:height - int(t.y0) + 1, int(t.x0) - 1:int(np.ceil(t.x1)) + 1, :3] = 1.0
    return rgba, pixels, line.get_xdata().size


def test_the_identification_plot_shows_the_whole_records_extremes_as_drawn_in_full(monkeypatch, tmp_path):
    """The identification plot's whole-record panel (a 20 000-sample record decimated to at most
    4 samples a pixel column, rasterized), against the same figure with every sample drawn, on
    the Agg canvas, pixel by pixel: the same panel limits, the record's highest and lowest pixel
    within a pixel, and per pixel column the top and bottom of the line within a pixel, or in a
    neighbouring column (module's line-level test). Elsewhere the figures are the same."""
    full, box, n_full = _identification_figure(monkeypatch, tmp_path, decimate=False)
    fewer, box_dec, n_dec = _identification_figure(monkeypatch, tmp_path, decimate=True)
    assert box == box_dec and n_dec < n_full / 10 and n_dec <= 4 * full.shape[1]
    x0, y0, x1, y1 = box
    extents = []
    for rgba in (full, fewer):
        panel = rgba[y0:y1, x0:x1, :3]
        ink = panel.mean(axis=2) < 0.9  # any ink of the grey line (0.6), not the white or light-blue (0.95) ground
        assert ink.any(axis=0).mean() > 0.85  # a line in every column but the x margins (5 % each side)
        extents.append(_column_extent(ink.astype(float), 0.5))
    drawn = np.flatnonzero((extents[0][0] >= 0) & (extents[1][0] >= 0))
    span = slice(drawn[0], drawn[-1] + 1)  # the columns of the record (the x margins have no line)
    (t_full, b_full), (t_dec, b_dec) = ((t[span], b[span]) for t, b in extents)
    assert np.all(t_full >= 0) and np.all(t_dec >= 0)
    # the record's highest and lowest pixel: within a pixel (a 0.5-px grey line, antialiased: a peak's
    # join leans differently when its neighbours are other samples)
    assert abs(t_full.min() - t_dec.min()) <= 1 and abs(b_full.max() - b_dec.max()) <= 1
    for mine, theirs in (((t_dec, b_dec), (t_full, b_full)), ((t_full, b_full), (t_dec, b_dec))):
        assert np.all(_near(mine[0], np.minimum) <= theirs[0] + 1)
        assert np.all(_near(mine[1], np.maximum) >= theirs[1] - 1)
    outside = np.ones(full.shape[:2], bool)
    outside[y0 - 3:y1 + 3, x0 - 3:x1 + 3] = False
    assert np.abs(full - fewer)[outside].max() == 0  # titles, ticks and the other panels unchanged
