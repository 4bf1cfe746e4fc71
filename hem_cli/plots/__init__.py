"""Plots: matplotlib Figures on the Agg canvas (no pyplot state, no backend switch), written atomically.

Every plot module makes its figure with `figure()` and writes it with `save()`: the image is
rendered into memory first, then written like `-o` (a temporary file and a rename, see
params.write_atomic), so a failure or a kill never leaves a truncated image.
"""

from __future__ import annotations

from pathlib import Path


def figure(**kwargs):
    """A matplotlib Figure with its own Agg canvas (kwargs as for Figure, e.g. figsize)."""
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

    buffer = io.BytesIO()
    fig.savefig(buffer, format=plot_format(path), **kwargs)
    write_atomic(path, buffer.getvalue())


def plain_log_ticks(axis):
    """Ticks of a log axis at 1, 2, 5 x 10^k, labelled as plain numbers (1, 2, 5, 10, 20, ...)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())
