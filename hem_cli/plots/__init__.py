"""Plots: matplotlib Figures on the Agg canvas (no pyplot state, no backend switch), written atomically.

Every plot module makes its figure with `figure()` and writes it with `save()`: the image is
rendered into memory first, then written like `-o` (a temporary file and a rename, see
params.write_atomic), so a failure or a kill never leaves a truncated image.

A figure is laid out once and drawn once: made at the resolution it is saved at (`figure(dpi=)`,
so the layout's text measurements serve the drawing), laid out by one `tight_layout` call, and
saved by one `savefig`, which then draws it a single time (`save` drops the placeholder layout
engine `tight_layout` leaves behind, which would make `savefig` draw it twice). Long records are
drawn through `decimate.minmax_indices`, reduced to what the figure's pixel columns can show.
A PNG is written with zlib level 1 (`PNG_COMPRESS_LEVEL`): 4-24 % larger than at the default
level 6, the same pixels, in 0.4 of its encoding time.

A job that draws several plots between computations (`hem pipeline`) can draw them in a second
process while it computes on (`drawing_in_background`): each plot function is `deferrable`.
"""

from __future__ import annotations

import functools
from pathlib import Path

PNG_COMPRESS_LEVEL = 1  # zlib level of a PNG: 1 encodes in a third of level 6's time (PIL's default)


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
    from matplotlib.backend_bases import FigureCanvasBase

    from hem_cli.errors import InputError

    suffix = Path(str(path)).suffix.lower().lstrip(".")
    supported = FigureCanvasBase.get_supported_filetypes()
    if suffix and suffix not in supported:
        raise InputError(f"{path}: '.{suffix}' is not an image format matplotlib writes", where=where or str(path),
                         hint="use .png (or one of " + ", ".join(f".{s}" for s in sorted(supported)) + ")")
    return suffix or "png"


def save(fig, path, **kwargs) -> None:
    """Render `fig` in the format of `path`'s extension (kwargs as for Figure.savefig) and write it atomically."""
    import io

    from hem_cli.params import write_atomic

    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):  # laid out already: draw once
        fig.set_layout_engine(None)
    buffer = io.BytesIO()
    fmt = plot_format(path)
    if fmt == "png":
        kwargs.setdefault("pil_kwargs", {"compress_level": PNG_COMPRESS_LEVEL})
    fig.savefig(buffer, format=fmt, **kwargs)
    write_atomic(path, buffer.getvalue())


def pixel_columns(fig) -> int:
    """The figure's width in pixels: no axes in it has more pixel columns, so a record decimated
    to this many columns over its x range (decimate.minmax_indices) draws as the full one."""
    return max(1, int(round(fig.get_figwidth() * fig.dpi)))


def plot_long(ax, x, y, *args, **kwargs):
    """ax.plot of a record decimated to the figure's pixel columns (every extreme kept)."""
    from hem_cli.plots.decimate import decimated

    return ax.plot(*decimated(x, y, pixel_columns(ax.get_figure())), *args, **kwargs)


def plain_log_ticks(axis):
    """Ticks of a log axis at 1, 2, 5 x 10^k, labelled as plain numbers (1, 2, 5, 10, 20, ...),
    and no minor ticks (the 1-2-5 ticks are the grid; each tick is an artist to lay out)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter, NullLocator

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.12g}"))  # 1000000, not 1e+06
    axis.set_minor_locator(NullLocator())
    axis.set_minor_formatter(NullFormatter())


# ------------------------------------------------------------------ drawing in a second process

_DRAWER = None  # the BackgroundDrawer of this process while `drawing_in_background` is active


def deferrable(function):
    """A plot function that, while `drawing_in_background` is active, is drawn by the background
    process (it returns None at once; the image exists when the block ends); else drawn here."""

    @functools.wraps(function)
    def draw(*args, **kwargs):
        if _DRAWER is None:
            return function(*args, **kwargs)
        _DRAWER.submit(function.__module__, function.__name__, args, kwargs)
        return None

    return draw


class drawing_in_background:
    """A block whose plots (`deferrable` functions) are drawn by one forked process, in the order
    they are asked for, while this one goes on: the block ends when every plot is written, and
    raises the first plot's error, if any (the worker draws the rest). An error in the block
    waits for the plots asked for before it (its error is the one raised); Ctrl-C stops the
    worker at once. Where fork is not available, or `enabled` is false, the
    plots are drawn in this process, as without the block.

    The worker is forked when the block starts (before the job loads its compiled kernels or
    its threads) and imports matplotlib then, while the job's first step computes."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self.drawer = None

    def __enter__(self):
        global _DRAWER
        import multiprocessing

        if self.enabled and _DRAWER is None and "fork" in multiprocessing.get_all_start_methods():
            self.drawer = _DRAWER = BackgroundDrawer()
        return self

    def __exit__(self, kind, exc, tb):
        global _DRAWER
        if self.drawer is None:
            return False
        _DRAWER = None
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
