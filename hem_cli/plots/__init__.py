"""Plots: matplotlib Figures on the Agg canvas (no pyplot state, no backend switch), written atomically.

Every plot module makes its figure with `figure()` and writes it with `save()`: the image is
rendered into memory first, then written like `-o` (a temporary file and a rename, see
params.write_atomic), so a failure or a kill never leaves a truncated image.

A figure is laid out once and drawn once: made at the resolution it is saved at (`figure(dpi=)`),
laid out by fixed margins and gaps in inches (`grid`; no tight or constrained layout, each of
which is a drawing pass of every tick and label), titles placed rather than searched for
(`title`), and drawn a single time on its canvas (`save`). Long records are
drawn through `decimate.minmax_indices`, reduced to what the figure's pixel columns can show.
A PNG is written by `png_bytes` from the canvas's pixels: unfiltered rows deflated at zlib level 1
(`PNG_COMPRESS_LEVEL`), the same pixels as matplotlib's PNG, in a fifth of the time PIL takes at
its default level 6.

A job that draws several plots between computations (`hem pipeline`) can draw them in a second
process while it computes on (`drawing_in_background`): each plot function is `deferrable`.
"""

from __future__ import annotations

import functools
from pathlib import Path

# the formats matplotlib's Agg, PDF, PS, SVG and PGF backends write (FigureCanvasBase.filetypes)
IMAGE_FORMATS = frozenset({"eps", "jpg", "jpeg", "pdf", "pgf", "png", "ps", "raw", "rgba", "svg", "svgz", "tif",
                           "tiff", "webp"})
PNG_COMPRESS_LEVEL = 1  # zlib level of a PNG: 1 encodes in a third of level 6's time (PIL's default)
# what a figure is drawn with (save): glyphs unhinted, 15 % of a text-heavy figure's drawing time
DRAWING_RC = {"text.hinting": "none"}


def figure(**kwargs):
    """A matplotlib Figure with its own Agg canvas (kwargs as for Figure, e.g. figsize, dpi: the
    dpi it is saved at)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def plot_format(path, where: str | None = None) -> str:
    """The image format of `path` by its extension (png without one); an InputError if matplotlib
    cannot write it."""
    suffix = Path(str(path)).suffix.lower().lstrip(".")
    if suffix in IMAGE_FORMATS or not suffix:  # known without importing matplotlib (0.3 s of CPU)
        return suffix or "png"
    from matplotlib.backend_bases import FigureCanvasBase

    from hem_cli.errors import InputError

    supported = FigureCanvasBase.get_supported_filetypes()
    if suffix and suffix not in supported:
        raise InputError(f"{path}: '.{suffix}' is not an image format matplotlib writes", where=where or str(path),
                         hint="use .png (or one of " + ", ".join(f".{s}" for s in sorted(supported)) + ")")
    return suffix or "png"


def save(fig, path, **kwargs) -> None:
    """Render `fig` in the format of `path`'s extension (kwargs as for Figure.savefig; drawn with
    DRAWING_RC) and write it atomically. A PNG without kwargs: the figure drawn once on its Agg
    canvas, its glyphs unhinted (the font's outlines as they are, not fitted to the pixel grid:
    the same text, rendered in 85 % of the time), its RGBA pixels written by `png_bytes`."""
    import io

    from hem_cli.params import write_atomic

    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):  # laid out already: draw once
        fig.set_layout_engine(None)
    from matplotlib import rc_context

    fmt = plot_format(path)
    if fmt == "png" and not kwargs:
        import numpy as np

        with rc_context(DRAWING_RC):
            fig.canvas.draw()
        write_atomic(path, png_bytes(np.asarray(fig.canvas.buffer_rgba()), fig.dpi))
        return
    buffer = io.BytesIO()
    if fmt == "png":
        kwargs.setdefault("pil_kwargs", {"compress_level": PNG_COMPRESS_LEVEL})
    with rc_context(DRAWING_RC):
        fig.savefig(buffer, format=fmt, **kwargs)
    write_atomic(path, buffer.getvalue())


def png_bytes(rgba, dpi: float | None = None) -> bytes:
    """A PNG file of an (rows, columns, 4) uint8 RGBA image: 8 bits a channel, every row unfiltered
    (filter type 0), one zlib stream at PNG_COMPRESS_LEVEL, and the resolution `dpi` (a pHYs
    chunk) where given (PNG specification, 2nd ed., W3C 2003). A plot is mostly runs of one
    colour, which deflate packs without a filter: about the size of PIL's PNG of the same pixels,
    in half its time (PIL filters each row adaptively)."""
    import struct
    import zlib

    import numpy as np

    rgba = np.ascontiguousarray(rgba, dtype=np.uint8)
    rows, columns, channels = rgba.shape
    if channels != 4:
        raise ValueError(f"an RGBA image has 4 channels, not {channels}")
    raw = np.zeros((rows, 1 + 4 * columns), np.uint8)  # each row: its filter type (0) and its pixels
    raw[:, 1:] = rgba.reshape(rows, -1)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    head = chunk(b"IHDR", struct.pack(">IIBBBBB", columns, rows, 8, 6, 0, 0, 0))  # 8-bit RGBA, no interlace
    if dpi is not None:
        per_metre = int(round(dpi / 0.0254))
        head += chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1))
    return (b"\x89PNG\r\n\x1a\n" + head + chunk(b"IDAT", zlib.compress(raw.tobytes(), PNG_COMPRESS_LEVEL))
            + chunk(b"IEND", b""))


def grid(fig, nrows: int = 1, ncols: int = 1, *, left: float = 0.85, right: float = 0.25, top: float = 0.4,
         bottom: float = 0.6, hgap: float = 0.45, wgap: float = 0.9, **kwargs):
    """A GridSpec over `fig` within fixed margins and gaps [inches] (kwargs as for GridSpec, e.g.
    height_ratios): the figure's one layout, computed without measuring its text (no
    tight_layout or constrained layout, each a drawing pass of every tick and label). The
    margins hold what sits outside the axes: left the y tick labels and the y label (0.85 in: a
    6-character tick label at 10 pt), bottom the x tick labels and the x label, top the title(s),
    hgap / wgap what sits between two rows / columns."""
    width, height = fig.get_size_inches()

    def space(gap, total, count):  # GridSpec's hspace / wspace: a gap as a fraction of the mean cell
        return gap * count / (total - gap * (count - 1)) if count > 1 else 0.0

    return fig.add_gridspec(nrows, ncols, left=left / width, right=1 - right / width, bottom=bottom / height,
                            top=1 - top / height, hspace=space(hgap, height - top - bottom, nrows),
                            wspace=space(wgap, width - left - right, ncols), **kwargs)


def title(ax, text: str, **kwargs):
    """ax.set_title at the top of the axes (kwargs as for set_title): placed, not searched for a
    place clear of top ticks (which matplotlib does per title and draw, measuring every
    tick label of the axes and its twins)."""
    return ax.set_title(text, y=1.0, **kwargs)


def pixel_columns(fig) -> int:
    """The figure's width in pixels: no axes in it has more pixel columns, so a record decimated
    to this many columns over its x range (decimate.minmax_indices) draws as the full one."""
    return max(1, int(round(fig.get_figwidth() * fig.dpi)))


def plot_long(ax, x, y, *args, **kwargs):
    """ax.plot of a record decimated to the figure's pixel columns (every extreme kept)."""
    from hem_cli.plots.decimate import decimated

    return ax.plot(*decimated(x, y, pixel_columns(ax.get_figure())), *args, **kwargs)


@functools.cache
def _in_view_class():
    from matplotlib.ticker import Locator

    class InView(Locator):
        """The ticks of another locator that lie within the axis's view (matplotlib makes a tick,
        five artists, for every location a locator gives, MaxNLocator's and LogLocator's beyond
        the view included, and draws only those within)."""

        def __init__(self, locator):
            self.locator = locator

        def set_axis(self, axis):
            super().set_axis(axis)
            self.locator.set_axis(axis)

        def __call__(self):
            lo, hi = sorted(self.axis.get_view_interval())
            slack = 1e-9 * (abs(lo) + abs(hi))
            return [v for v in self.locator() if lo - slack <= v <= hi + slack]

        def tick_values(self, vmin, vmax):
            return self.locator.tick_values(vmin, vmax)

        def view_limits(self, vmin, vmax):
            return self.locator.view_limits(vmin, vmax)

    return InView


def few_ticks(axis, count: int = 4, **kwargs) -> None:
    """At most `count` + 1 major ticks on `axis` at 1, 2, 2.5, 5 x 10^k (MaxNLocator; kwargs as
    for it), only those within the view made: each tick is five artists to make and draw."""
    from matplotlib.ticker import MaxNLocator

    axis.set_major_locator(_in_view_class()(MaxNLocator(count, **{"steps": [1, 2, 2.5, 5, 10], **kwargs})))


def plain_log_ticks(axis):
    """Ticks of a log axis at 1, 2, 5 x 10^k within the view, labelled as plain numbers (1, 2, 5,
    10, 20, ...), and no minor ticks (the 1-2-5 ticks are the grid; each tick is an artist to lay out)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter, NullLocator

    axis.set_major_locator(_in_view_class()(LogLocator(base=10, subs=(1.0, 2.0, 5.0))))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.12g}"))  # 1000000, not 1e+06
    axis.set_minor_locator(NullLocator())
    axis.set_minor_formatter(NullFormatter())


# ------------------------------------------------------------------ drawing in a second process

_BLOCK = None  # the active drawing_in_background block of this process


def deferrable(function=None, *, portable=None):
    """A plot function that, while `drawing_in_background` is active, is drawn by the background
    process (it returns None at once; the image exists when the block ends); else drawn here.
    portable : a function of a call's (args, kwargs) giving the (args, kwargs) sent to that
    process, e.g. a result reduced to the arrays the plot reads, so that unpickling them imports
    none of the modules that made it (the solver's numba: 0.3 s of CPU)."""
    if function is None:
        return functools.partial(deferrable, portable=portable)

    @functools.wraps(function)
    def draw(*args, **kwargs):
        if _BLOCK is None:
            return function(*args, **kwargs)
        if portable is not None:
            args, kwargs = portable(args, kwargs)
        _BLOCK.worker().submit(function.__module__, function.__name__, args, kwargs)
        return None

    return draw


class drawing_in_background:
    """A block whose plots (`deferrable` functions) are drawn by one forked process, in the order
    they are asked for, while this one goes on: the block ends when every plot is written, and
    raises the first plot's error, if any (the worker draws the rest). An error in the block
    waits for the plots asked for before it (its error is the one raised); Ctrl-C stops the
    worker at once. Where fork is not available, or `enabled` is false, the
    plots are drawn in this process, as without the block.

    The worker is forked when the first plot is asked for (`drawer` is None until then): it
    inherits the modules the job has imported by then, among them those a plot's arguments
    need to be unpickled (a step's result and its module's imports: scipy for a fit), and imports
    matplotlib itself, while the job computes on. A block without plots forks nothing."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self.active = False
        self.drawer = None

    def __enter__(self):
        global _BLOCK
        import multiprocessing

        if self.enabled and _BLOCK is None and "fork" in multiprocessing.get_all_start_methods():
            _BLOCK = self
            self.active = True
        return self

    def worker(self) -> BackgroundDrawer:
        """The block's drawing process, forked at the first call."""
        if self.drawer is None:
            self.drawer = BackgroundDrawer()
        return self.drawer

    def __exit__(self, kind, exc, tb):
        global _BLOCK
        if not self.active:
            return False
        _BLOCK = None
        if self.drawer is None:
            return False
        if kind is None:
            self.drawer.finish()
        elif issubclass(kind, Exception):  # a failed step: the plots of the steps before it are drawn
            try:
                self.drawer.finish()
            except Exception:  # the step's error is the one to report
                pass
        else:  # Ctrl-C, exit
            self.drawer.stop()
        return False


class BackgroundDrawer:
    """One forked process that draws the plots it is sent (module, function name, arguments)."""

    def __init__(self):
        import multiprocessing

        context = multiprocessing.get_context("fork")
        self._tasks = context.Queue()
        self._done = context.Queue()
        self._sent = 0
        self._process = context.Process(target=_serve, args=(self._tasks, self._done), name="hem-plots",
                                        daemon=True)
        self._process.start()

    def submit(self, module: str, name: str, args, kwargs) -> None:
        self._tasks.put((module, name, args, kwargs))
        self._sent += 1

    def finish(self) -> None:
        """Wait for every plot; raise the first one's error (a plot worker that died: a HemError)."""
        import queue

        from hem_cli.errors import HemError

        self._tasks.put(None)
        errors = []
        received = 0
        while received < self._sent:
            try:
                error = self._done.get(timeout=0.5)
            except queue.Empty:
                if not self._process.is_alive():
                    raise HemError(f"the plot process ended (exit {self._process.exitcode}) before it drew "
                                   f"{self._sent - received} of {self._sent} plots") from None
                continue
            received += 1
            if error is not None:
                errors.append(error)
        self._process.join()
        self._tasks.close()
        self._done.close()
        if errors:
            raise errors[0]

    def stop(self) -> None:
        self._process.terminate()
        self._process.join()
        self._tasks.cancel_join_thread()
        self._tasks.close()
        self._done.close()


def _serve(tasks, done) -> None:
    """The plot process: matplotlib imported first, then each task drawn; None ends it. Each
    task's answer is None or its exception (a RuntimeError with the traceback where the
    exception does not pickle). Ctrl-C is the job's to handle: the job stops this process."""
    import importlib
    import pickle
    import signal
    import traceback

    global _BLOCK
    _BLOCK = None  # forked inside the block: this process draws what it is sent itself
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import matplotlib.backends.backend_agg  # noqa: F401  (while the job's first step computes)

    while (task := tasks.get()) is not None:
        module, name, args, kwargs = task
        try:
            getattr(importlib.import_module(module), name)(*args, **kwargs)
            error = None
        except BaseException as exc:  # noqa: BLE001 - sent to the job, which raises it
            error = exc
            try:
                pickle.loads(pickle.dumps(exc))
            except Exception:
                error = RuntimeError("".join(traceback.format_exception(exc)))
        done.put(error)
    done.close()
    done.join_thread()
