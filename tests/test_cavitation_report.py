"""Cavitation where a user reads the results: `report.md`'s warnings list the cavitating points
(how many, where, the lowest absolute pressure) and the sweep plots mark them, both equal to the
sweep CSV's `cavitation` and `P1_abs_min` columns."""

import shutil

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT

MOUNT = ROOT / "tests" / "fixtures" / "study-mount.yaml"  # the example mount (viscous rubber)


def capture_figures(monkeypatch):
    """The figures the plot functions save, in order (the image is still written)."""
    import hem_cli.plots

    figures, save = [], hem_cli.plots.save

    def keep(fig, path, **kwargs):
        figures.append(fig)
        save(fig, path, **kwargs)

    monkeypatch.setattr(hem_cli.plots, "save", keep)
    return figures


def marks(fig):
    """(x, y) of every point marked as cavitating, per axes: the artists with gid 'cavitation'."""
    out = []
    for ax in fig.axes:
        for line in ax.get_lines():
            if line.get_gid() == "cavitation":
                out.append((ax, np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)))
    return out


def test_report_lists_the_cavitating_points(run, tmp_path):
    """The example mount at 2 mm, 4-15 Hz (the issue's case) through `hem pipeline` with no fitting
    steps: the Warnings section names the sweep, the count, the amplitude and frequencies and the
    lowest absolute pressure, all as in the sweep CSV; the sweep that does not cavitate (0.1 mm)
    and the amplitude sweep (at the 2 mm loss-angle peak, 5 Hz) are not named."""
    from hem_cli.cli.report import cavitation_warnings

    shutil.copy(MOUNT, tmp_path / "m.yaml")
    (tmp_path / "p.yaml").write_text(
        "pipeline: hem.pipeline/1\nparams: m.yaml\nsteps: []\nsweeps:\n"
        "  - {freq: \"4:15\", points: 8, amplitude: 2mm}\n  - {freq: \"4:15\", points: 3, amplitude: 0.1mm}\n")
    res = run(["pipeline", tmp_path / "p.yaml", "--out", tmp_path / "o", "--no-plots"])
    assert res.exit_code == 0, res.stderr
    out = tmp_path / "o"
    table = pd.read_csv(out / "sweep-1.csv")
    hot = table[table["cavitation"]]
    assert 3 <= len(hot) <= 6 < len(table)  # some points, not all (up to 6 are listed one by one)
    report = (out / "report.md").read_text()
    warnings = report.split("## Warnings")[1].split("## ")[0]
    lines = [w for w in warnings.splitlines() if w.startswith("- cavitation")]
    assert len(lines) == 1
    f = hot["frequency [Hz]"].to_numpy()
    worst = hot.loc[hot["P1_abs_min [kPa]"].idxmin()]
    assert lines[0].startswith(f"- cavitation in sweep 1 (`sweep-1.csv`): {len(hot)} of {len(table)} points "
                               f"(2 mm: {len(hot)} points at {', '.join(f'{x:.3g}' for x in f)} Hz); lowest absolute "
                               f"pressure {worst['P1_abs_min [kPa]']:.3g} kPa (at {worst['frequency [Hz]']:.3g} Hz, 2 mm)")
    assert worst["P1_abs_min [kPa]"] < 0  # below vacuum: the LP model's fluid does not boil
    for quiet in ("sweep-2.csv", "amplitude.csv"):
        assert not pd.read_csv(out / quiet)["cavitation"].any()
        assert cavitation_warnings("x", out / quiet, 1800.0) == []


@pytest.mark.parametrize("grid", ["curves", "map"])
def test_sweep_plot_marks_the_cavitating_points(run, tmp_path, monkeypatch, grid):
    """`hem sweep --plot`: on curves (Kd and loss angle over frequency) and on maps (frequency x
    amplitude) the points marked as cavitating are exactly the CSV's cavitating points, at their
    values, with a legend entry; a sweep without cavitation has no such mark."""
    figures = capture_figures(monkeypatch)
    amps = ["--amplitude", "2mm"] if grid == "curves" else ["--amplitude", "0.5:2mm", "--amplitude-points", "3"]
    res = run(["sweep", MOUNT, "--freq", "4:15", "--points", "6", *amps, "-o", tmp_path / "s.csv",
               "--plot", tmp_path / "s.png"])
    assert res.exit_code == 0, res.stderr
    table = pd.read_csv(tmp_path / "s.csv")
    hot = table[table["cavitation"]]
    assert 0 < len(hot) < len(table)
    got = marks(figures[-1])
    assert len(got) == 2  # both panels
    for ax, x, y in got:
        if grid == "curves":
            assert np.allclose(x, hot["frequency [Hz]"])
            column = "K_dyn [N/mm]" if "Kd" in ax.get_ylabel() else "loss_angle [deg]"
            assert np.allclose(y, hot[column])
        else:
            assert np.allclose(x, hot["frequency [Hz]"]) and np.allclose(y, hot["amplitude [mm]"])
    legend = figures[-1].legends[0]
    assert any(t.get_text().startswith("cavitation") for t in legend.get_texts())

    res = run(["sweep", MOUNT, "--freq", "4:15", "--points", "6", "--amplitude", "0.1mm", "-o", tmp_path / "c.csv",
               "--plot", tmp_path / "c.png"])
    assert res.exit_code == 0 and not pd.read_csv(tmp_path / "c.csv")["cavitation"].any()
    assert marks(figures[-1]) == []
