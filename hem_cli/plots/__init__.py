"""Plots: matplotlib Figures on the Agg canvas (no pyplot state, no backend switch), written atomically.

Every plot module makes its figure with `figure()` and writes it with `save()`: the image is
rendered into memory first, then written like `-o` (a temporary file and a rename, see
params.write_atomic), so a failure or a kill never leaves a truncated image.

A figure is laid out once and drawn once: made at the resolution it is saved at (`figure(dpi=)`,
so the layout's text measurements serve the drawing), laid out by one `tight_layout` call, and
saved by one `savefig`, which then draws it a single time (`save` drops the placeholder layout
engine `tight_layout` leaves behind, which would make `savefig` draw it twice). Long records are
drawn through `decimate.minmax_indices`, reduced to what the figure's pixel columns can show.
"""

from __future__ import annotations

from pathlib import Path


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
    fig.savefig(buffer, format=plot_format(path), **kwargs)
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
