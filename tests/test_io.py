"""The file formats below the commands (`hem_cli.io`) held against the commands that take the same
options: a study's and a pipeline's sweeps are read as `hem sweep` reads its command line."""

from __future__ import annotations

import pytest
import typer

from conftest import ROOT
from hem_cli.errors import InputError
from hem_cli.io.plan import SWEEP_COMMAND, SWEEP_KEYS, load_plan
from hem_cli.io.sweep_options import GRID_DEFAULTS, grid_options


def _sweep_command():
    from hem_cli.cli import app

    return typer.main.get_command(app).commands["sweep"]


# the grid options as written by a config (one list per case), good and bad
GRIDS = [
    [], ["--freq", "1:50", "--points", "50", "--amplitude", "1mm"], ["--points", " 7"], ["--points", "1_0"],
    ["--points", "+4"], ["--points", "1.0"], ["--points", "3", "--points", "4"], ["--freq", "1:5", "--freq", "2:9"],
    ["--spacing", "linear"], ["--spacing", "log", "--spacing", "linear"], ["--linear"], ["--freq", "--linear"],
    ["--amplitude", "1mm", "--amplitude", "0.1:2mm"], ["--amplitude-points", "12"], ["--freq", "-5"],
    ["--points", "x"], ["--points", "1.5"], ["--points", ""], ["--points", "٣"], ["--points", "0x10"],
    ["--points", "True"], ["--points", "1e3"], ["--spacing", "foo"], ["--spacing", "LOG"], ["--spacing", "it's"],
    ["--spacing", "bad", "--spacing", "log"], ["--spacing", ""], ["--points", "x", "--spacing", "foo"],
    ["--spacing", "foo", "--points", "x"], ["--amplitude-points", "2.5"],
]


def _by_command(argv):
    """The grid options as `hem sweep`'s own parser reads them, or its error message."""
    try:
        p = _sweep_command().make_context("sweep", ["-", *argv], resilient_parsing=False).params
    except Exception as exc:  # the message a study shows (`study.file._sweep` before io)
        return f"{getattr(exc, 'message', None) or exc}"
    return {k: (list(p[k]) or None if k == "amplitude" else p[k]) for k in GRID_DEFAULTS}


@pytest.mark.parametrize("argv", GRIDS, ids=lambda a: " ".join(a) or "defaults")
def test_grid_options_read_as_hem_sweep_reads_them(argv):
    want = _by_command(argv)
    try:
        got = grid_options(argv)
    except InputError as exc:
        assert exc.where is None
        got = exc.what
    assert got == want


def test_the_sweep_options_a_plan_takes_are_those_of_hem_sweep():
    params = {p.name: p for p in _sweep_command().params}
    assert [o.name for o in SWEEP_COMMAND.params] == list(SWEEP_KEYS)
    for option in SWEEP_COMMAND.params:
        p = params[option.name]
        assert (tuple(p.opts), bool(p.multiple), bool(p.is_flag), p.param_type_name) == \
            (option.opts, option.multiple, option.is_flag, option.param_type_name)


def test_a_plan_read_without_the_commands_has_the_same_sweeps_and_spec(monkeypatch):
    from hem_cli.cli.pipeline import load_plan as load_checked

    monkeypatch.chdir(ROOT)
    config = "configs/example-mount.yaml"
    checked, unchecked = load_checked(config), load_plan(config)
    assert checked.sweeps and checked.steps and checked.spec
    assert (unchecked.sweeps, unchecked.spec, unchecked.spec_source, unchecked.base) == \
        (checked.sweeps, checked.spec, checked.spec_source, checked.base)
    assert [s.command for s in unchecked.steps] == [s.command for s in checked.steps]
    assert all(s.argv is None for s in unchecked.steps) and all(s.argv is not None for s in checked.steps)


def test_a_plan_read_without_the_commands_still_refuses_a_bad_sweep(tmp_path):
    config = tmp_path / "p.yaml"
    config.write_text("pipeline: hem.pipeline/1\nsteps:\n  - chamber: {pv: x.csv}\nsweeps:\n"
                      "  - {freq: '1:5', points: [3, 4]}\n")
    with pytest.raises(InputError, match="'points' takes one value, not a list") as err:
        load_plan(str(config))
    assert err.value.hint == "hem sweep --points is not repeatable"
