"""The plots' fixed layout (hem_cli.plots.grid: margins in inches, no tight_layout pass) keeps
every label on the figure and off the other panels, and the PNG writer (plots.png_bytes) writes
the pixels matplotlib draws."""

import io

import numpy as np
import pytest

import hem_cli.plots
from hem_cli.plots import DRAWING_RC, IMAGE_FORMATS, figure, grid, png_bytes, save


def _figures(monkeypatch, draw):
    """The figures `draw()` saves, drawn on their canvas (save() replaced by a collector)."""
    kept = []
    monkeypatch.setattr(hem_cli.plots, "save", lambda fig, path, **kwargs: kept.append(fig))
    draw()
    for fig in kept:
        fig.canvas.draw()
    return kept


def _texts(fig):
    """(text, window extent, the axes it labels or None) of every visible, non-empty text."""
    out = []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            ticks = [t.label1 for t in axis.get_major_ticks()] + [t.label2 for t in axis.get_major_ticks()]
            lo, hi = sorted(axis.get_view_interval())
            locs = [t.get_loc() for t in axis.get_major_ticks()] * 2
            for text, loc in zip(ticks, locs):
                if text.get_visible() and text.get_text() and lo - 1e-9 * abs(hi - lo) <= loc <= hi + 1e-9 * abs(hi - lo):
                    out.append((text, ax))
            if axis.label.get_visible() and axis.label.get_text():
                out.append((axis.label, ax))
        if ax.title.get_text():
            out.append((ax.title, ax))
    out += [(t, None) for t in fig.texts if t.get_visible() and t.get_text()]
    renderer = fig.canvas.get_renderer()
    return [(t.get_text(), t.get_window_extent(renderer), ax) for t, ax in out]


def _check_layout(fig):
    """Every text inside the figure; a tick label or axis label of one axes inside no other axes
    (twins and colorbars aside: they share the panel)."""
    width, height = fig.bbox.width, fig.bbox.height
    for text, box, owner in _texts(fig):
        assert box.x0 >= -1 and box.y0 >= -1 and box.x1 <= width + 1 and box.y1 <= height + 1, \
            f"'{text}' leaves the figure: {box} in {width} x {height}"
        if owner is None:
            continue
        for ax in fig.axes:
            if ax is owner or ax.bbox.bounds == owner.bbox.bounds or not ax.get_visible():
                continue
            if ax in owner.get_shared_x_axes().get_siblings(owner) and text == owner.get_title():
                continue
            if getattr(ax, "_colorbar", None) is not None or ax.get_label() == "<colorbar>":
                continue
            other = ax.bbox
            overlap = min(box.x1, other.x1) - max(box.x0, other.x0), min(box.y1, other.y1) - max(box.y0, other.y0)
            assert min(overlap) <= 1, f"'{text}' of one panel lies on another panel ({box} on {other})"


def test_identification_and_stiffness_figures_keep_their_labels_on_the_figure(monkeypatch, tmp_path):
    """The 9-panel identification figure of the bundled track records and the stiffness plot."""
    from conftest import DATA
    from hem_cli.cli import app

    def draw():
        monkeypatch.setattr("sys.stdin", io.StringIO(""))
        for kind, stem in (("inertia-track", "track"), ("decoupler", "decoupler")):
            app(["identify", kind, *(str(DATA / f"{stem}_level{k}.csv") for k in (1, 2, 3)),
                 "-o", str(tmp_path / f"{kind}.yaml"), "--plot", str(tmp_path / f"{kind}.png")], standalone_mode=False)
        from hem_cli.core.stiffness import static_stiffness
        from hem_cli.plots.stiffness import plot_stiffness

        x = np.linspace(0.0, 8e-3, 50)
        force = 2e5 * x + 3.0 * np.sin(700 * x)
        plot_stiffness(static_stiffness(x, force), x, force, tmp_path / "s.png")

    figures = _figures(monkeypatch, draw)
    assert len(figures) == 3 and len(figures[0].axes) == 9
    for fig in figures:
        assert fig.get_layout_engine() is None  # laid out by its grid, not by a layout pass
        _check_layout(fig)


def test_the_check_finds_a_label_off_the_figure():
    """The check above can fail: a long y tick label in a margin too narrow for it."""
    fig = figure(figsize=(4, 3), dpi=100)
    ax = grid(fig, left=0.2).subplots()
    ax.plot([0, 1], [0, 123456.5])
    ax.set_ylabel("force [N]")
    fig.canvas.draw()
    with pytest.raises(AssertionError, match="leaves the figure"):
        _check_layout(fig)


def test_grid_margins_and_gaps_are_the_inches_asked_for():
    fig = figure(figsize=(8, 6), dpi=100)
    axes = grid(fig, 3, 2, left=1.0, right=0.5, top=0.4, bottom=0.6, hgap=0.3, wgap=0.8).subplots()
    boxes = np.array([[ax.get_position().bounds for ax in row] for row in axes])  # x0, y0, w, h [figure]
    x0, y0, w, h = (boxes[..., k] for k in range(4))
    assert np.allclose(x0[:, 0] * 8, 1.0) and np.allclose((x0[:, 1] + w[:, 1]) * 8, 7.5)
    assert np.allclose(y0[-1] * 6, 0.6) and np.allclose((y0[0] + h[0]) * 6, 5.6)
    assert np.allclose((x0[:, 1] - x0[:, 0] - w[:, 0]) * 8, 0.8)
    assert np.allclose((y0[:-1] - y0[1:] - h[1:]) * 6, 0.3)


def test_png_bytes_are_the_pixels_matplotlib_draws(tmp_path):
    """save() writes the canvas's RGBA pixels: decoded by PIL, equal to matplotlib's own PNG of the
    same figure, with its resolution; a bad image is refused."""
    import matplotlib
    from PIL import Image

    fig = figure(figsize=(3.3, 2.1), dpi=110)
    ax = grid(fig).subplots()
    ax.plot([1, 2, 3], [3, -1, 2], lw=2)
    ax.fill_between([1, 2, 3], [0, 1, 0], alpha=0.3)
    ax.set_title("ÄÖ° x")
    save(fig, tmp_path / "ours.png")
    theirs = io.BytesIO()
    with matplotlib.rc_context(DRAWING_RC):  # the glyphs unhinted, as save draws them
        fig.savefig(theirs, format="png")
    ours = Image.open(tmp_path / "ours.png")
    assert ours.size == (363, 231) and ours.mode == "RGBA"
    assert np.array_equal(np.asarray(ours), np.asarray(Image.open(theirs)))
    assert np.allclose(ours.info["dpi"], 110, atol=0.01)
    rng = np.random.default_rng(3)
    noise = rng.integers(0, 256, size=(17, 9, 4), dtype=np.uint8)  # incompressible, odd sizes
    assert np.array_equal(np.asarray(Image.open(io.BytesIO(png_bytes(noise)))), noise)
    with pytest.raises(ValueError, match="4 channels"):
        png_bytes(noise[..., :3])


def test_the_formats_known_without_matplotlib_are_formats_matplotlib_writes():
    from matplotlib.backend_bases import FigureCanvasBase

    assert IMAGE_FORMATS <= set(FigureCanvasBase.get_supported_filetypes())
