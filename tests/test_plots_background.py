"""Plots drawn by a second process while the job computes (hem_cli.plots.drawing_in_background,
as `hem pipeline` draws them): the same image bytes as drawn in process, every plot written when
the block ends, a plot's error raised there, and a failing job's earlier plots still written."""

import numpy as np
import pytest

import hem_cli.plots
from hem_cli.plots import drawing_in_background
from hem_cli.plots.stiffness import plot_stiffness


def _stiffness_plot(path, Ks=2.0e5):
    """The stiffness plot of a straight line of slope Ks through 50 points (the library's fit)."""
    from hem_cli.core.stiffness import static_stiffness

    x = np.linspace(0.0, 8e-3, 50)
    force = Ks * x + 3.0 * np.sin(700 * x)
    plot_stiffness(static_stiffness(x, force), x, force, path)


def test_a_plot_drawn_in_the_background_is_the_plot_drawn_here(tmp_path):
    """The image bytes are those of the same plot drawn in this process; while the block runs the
    call returns at once (the file is written when the block ends)."""
    _stiffness_plot(tmp_path / "here.png")
    with drawing_in_background() as block:
        assert block.drawer is None and hem_cli.plots._BLOCK is block  # forked at the first plot
        _stiffness_plot(tmp_path / "there.png")
        assert block.drawer is not None and not (tmp_path / "there.png").exists()
        _stiffness_plot(tmp_path / "there-2.png", Ks=3.0e5)
    assert hem_cli.plots._BLOCK is None
    assert (tmp_path / "there.png").read_bytes() == (tmp_path / "here.png").read_bytes()
    assert (tmp_path / "there-2.png").read_bytes() != (tmp_path / "here.png").read_bytes()
    assert not block.drawer._process.is_alive()


def test_disabled_or_nested_the_plots_are_drawn_in_process(tmp_path):
    with drawing_in_background(False) as block:
        assert block.drawer is None
        _stiffness_plot(tmp_path / "a.png")
        assert (tmp_path / "a.png").exists()  # drawn at the call
    with drawing_in_background() as outer, drawing_in_background() as inner:
        _stiffness_plot(tmp_path / "b.png")
        assert outer.drawer is not None and inner.drawer is None  # one worker: the inner block adds none
    with drawing_in_background() as block:
        pass
    assert block.drawer is None  # no plot, no process
    assert (tmp_path / "b.png").exists()


def test_a_plots_error_is_raised_when_the_block_ends(tmp_path):
    """A plot the worker cannot write (its folder does not exist) raises the plot's own error (hem's
    InputError, as in process) at the end of the block; the plot after it is still drawn."""
    from hem_cli.errors import InputError

    with pytest.raises(InputError, match="missing does not exist"):
        with drawing_in_background():
            _stiffness_plot(tmp_path / "missing" / "a.png")
            _stiffness_plot(tmp_path / "b.png")
    assert (tmp_path / "b.png").exists()
    assert hem_cli.plots._BLOCK is None


def test_a_failing_job_keeps_the_plots_asked_for_before_it(tmp_path):
    """An error in the block (a step that fails) is the error raised; the plots asked for
    before it are written first (DIR.partial of a failed pipeline holds them)."""
    from hem_cli.errors import InputError

    with pytest.raises(InputError, match="step 3"):
        with drawing_in_background():
            _stiffness_plot(tmp_path / "a.png")
            raise InputError("step 3 failed")
    assert (tmp_path / "a.png").exists()


def test_a_sweep_plot_is_sent_without_the_solvers_classes(tmp_path):
    """plot_sweep's result goes to the plot process as its columns (no hem_cli.core class in the
    pickle: unpickling imports no solver, numba), and draws the same image as the SweepResult."""
    import pickle

    from hem_cli.core.sweep import sweep
    from hem_cli.synthetic.measured import true_params
    from hem_cli.plots.sweep import _portable_sweep, plot_sweep

    result = sweep(true_params(), np.geomspace(2.0, 40.0, 6), [1e-3], linear=True)
    args, kwargs = _portable_sweep((result, tmp_path / "x.png"), {"title": "t"})
    assert b"hem_cli" not in pickle.dumps((args, kwargs)) and kwargs == {"title": "t"}
    plot_sweep(result, tmp_path / "here.png", title="t")
    with drawing_in_background():
        plot_sweep(result, tmp_path / "there.png", title="t")
    assert (tmp_path / "there.png").read_bytes() == (tmp_path / "here.png").read_bytes()
