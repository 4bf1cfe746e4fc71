"""`hem plot` (plots.sweep.plot_overlay): several sweep CSVs in one figure, each curve holding its
file's columns; plain tick labels on the overlay and the study plots; bad input refused (exit 3)
with nothing written.

The sweeps are the linearised closed form of seeded family mounts (fast), written by the sweep
CSV writer `hem sweep` uses, with a few rows marked (state, convergence, cavitation) by hand.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

import hem_cli as hem
from conftest import ROOT

PLAIN = re.compile(r"^\d+(\.\d+)?$")  # 1, 2, 5, 10, 0.5: no 10^k, no 1e+06


@pytest.fixture
def figures(monkeypatch):
    """The figures hem_cli.plots.save writes, kept for inspection."""
    import hem_cli.plots

    kept, save = [], hem_cli.plots.save

    def keep(fig, path, **kwargs):
        kept.append(fig)
        save(fig, path, **kwargs)

    monkeypatch.setattr(hem_cli.plots, "save", keep)
    return kept


def write_sweep(path, result, marked=()):
    """The sweep CSV of `result`; rows in `marked` off-centre, not converged or cavitating
    (row index -> one of those)."""
    from hem_cli.io.sweep_csv import sweep_csv, sweep_rows

    rows = [list(r) for r in sweep_rows(result)]
    for i, what in dict(marked).items():
        if what == "off-centre":
            rows[i][10] = "off-centre"
        elif what == "not converged":
            rows[i][11] = False
        else:
            rows[i][-1] = True
    path.write_text(sweep_csv([tuple(r) for r in rows]))
    return path


@pytest.fixture
def sweeps(tmp_path):
    """Two family mounts (resistance and spring contact) over 1..200 Hz at 1 mm and 0.1 mm, and
    the results they were written from."""
    from hem_cli.synthetic.family import family

    f = np.geomspace(1, 200, 25)
    mounts = [family(3, "resistance", seed=11)[2], family(3, "spring", seed=12)[0]]
    results = [hem.sweep(p, f, [1e-3, 1e-4], linear=True) for p in mounts]
    paths = [write_sweep(tmp_path / "design-a.csv", results[0], {3: "off-centre", 4: "off-centre", 30: "not converged"}),
             write_sweep(tmp_path / "design-b.csv", results[1], {10: "cavitation", 11: "cavitation"})]
    return paths, results


def curves(ax):
    """The drawn curves of an axes (lines of more than one point, no marks), by (colour, style)."""
    return [line for line in ax.get_lines() if len(line.get_xdata()) > 1 and line.get_linestyle() not in ("None", "")]


def visible_tick_texts(axis):
    lo, hi = sorted(axis.get_view_interval())
    return [t.get_text() for t, v in zip(axis.get_ticklabels(), axis.get_ticklocs()) if lo <= v <= hi and t.get_text()]


def test_each_curve_holds_its_files_columns_and_its_label(run, tmp_path, sweeps, figures):
    (a, b), results = sweeps
    measured = ROOT / "data" / "measured_sweep.csv"
    out = tmp_path / "overlay.png"
    r = run(["plot", a, b, measured, "--label", "resistance", "--label", "spring", "--label", "rig", "-o", out])
    assert r.exit_code == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    fig, = figures
    kd_ax, phi_ax = fig.axes
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    drawn = {line.get_label(): line for line in curves(kd_ax)}
    colours, styles = set(), {}
    for path, label in ((a, "resistance"), (b, "spring"), (measured, "rig")):
        table = pd.read_csv(path, comment="#")
        for amp, part in table.groupby("amplitude [mm]"):
            name = f"{label}, {amp:g} mm"
            assert name in legend
            line = drawn[name]
            part = part.sort_values("frequency [Hz]")
            np.testing.assert_array_equal(line.get_xdata(), part["frequency [Hz]"])
            np.testing.assert_array_equal(line.get_ydata(), part["K_dyn [N/mm]"])
            twin, = [p for p in curves(phi_ax) if p.get_color() == line.get_color()
                     and p.get_linestyle() == line.get_linestyle()]
            np.testing.assert_array_equal(twin.get_ydata(), part["loss_angle [deg]"])
            colours.add((label, line.get_color()))
            styles.setdefault(amp, set()).add(line.get_linestyle())
    assert len({c for _, c in colours}) == 3 and len(colours) == 3  # a colour per file
    assert all(len(s) == 1 for s in styles.values()) and len({s.pop() for s in styles.values()}) == 2  # a style per amplitude
    assert drawn["rig, 1 mm"].get_marker() == "o" and drawn["resistance, 1 mm"].get_marker() in ("None", "", None)
    for mark in ("not the centred periodic state (shaded; see state)", "not converged",
                 "cavitation (P1 below the vapour pressure)"):
        assert mark in legend
    hot = [line for line in kd_ax.get_lines() if line.get_gid() == "cavitation"]
    np.testing.assert_allclose(hot[0].get_xdata(), results[1].frequency[[10, 11]], rtol=1e-9)  # the rows marked
    np.testing.assert_allclose(drawn["resistance, 1 mm"].get_ydata(), results[0].K_dyn[:25] / 1e3, rtol=1e-9)
    assert all(PLAIN.match(t) for t in visible_tick_texts(kd_ax.xaxis) + visible_tick_texts(phi_ax.xaxis))
    assert {"1", "10", "100"} <= set(visible_tick_texts(phi_ax.xaxis))


def test_the_library_draws_results_as_the_cli_draws_their_files(run, tmp_path, sweeps, figures):
    (a, b), results = sweeps
    hem.plot_overlay(results, ["design-a", "design-b"], tmp_path / "lib.png")
    assert run(["plot", a, b, "-o", tmp_path / "cli.svg"]).exit_code == 0  # default labels: the stems
    lib, cli = figures
    for x, y in zip(curves(lib.axes[0]) + curves(lib.axes[1]), curves(cli.axes[0]) + curves(cli.axes[1])):
        assert x.get_color() == y.get_color() and x.get_linestyle() == y.get_linestyle()
        assert x.get_label() == y.get_label() or x.get_label().startswith("_")  # the loss angle's: unlabelled
        np.testing.assert_allclose(x.get_ydata(), y.get_ydata(), rtol=1e-9)  # the CSV's 10 digits
    assert (tmp_path / "cli.svg").read_text().lstrip().startswith("<?xml")


def test_an_amplitude_sweep_overlays_over_amplitude(run, tmp_path, figures):
    from hem_cli.synthetic.family import family

    amps = np.geomspace(5e-5, 2e-3, 9)
    paths = [write_sweep(tmp_path / f"{k}.csv", hem.sweep(p, [8.0, 20.0], amps, linear=True))
             for k, p in enumerate(family(2, "stop", seed=3))]
    assert run(["plot", *paths, "-o", tmp_path / "amp.png"]).exit_code == 0
    ax = figures[0].axes[1]
    assert ax.get_xlabel() == "amplitude (peak) [mm]"
    line = next(line for line in curves(figures[0].axes[0]) if line.get_label() == "0, 8 Hz")
    np.testing.assert_allclose(line.get_xdata(), amps * 1e3, rtol=1e-9)
    assert all(PLAIN.match(t) for t in visible_tick_texts(ax.xaxis))


def test_study_plots_have_plain_tick_labels(tmp_path, figures):
    """bands.png (log frequency) and scatter.png (a log-scale variable in SI, rubber.Kr 1e5..2e6 N/m)."""
    from hem_cli.study.file import load_study
    from hem_cli.study.plots import plot_bands, plot_scatter
    from hem_cli.study.responses import response_names

    shutil_copy = __import__("shutil").copy
    shutil_copy(ROOT / "tests" / "fixtures" / "study-mount.yaml", tmp_path / "mount.yaml")
    (tmp_path / "s.yaml").write_text(
        "study: hem.study/1\nbase: mount.yaml\nsweeps:\n  - {freq: \"1:50\", points: 6, amplitude: 1mm, linear: true}\n"
        "variables:\n  rubber.Kr: {range: \"100:2000 N/mm\", scale: log}\ndesign: {method: lhs, n: 5, seed: 1}\n")
    study = load_study(str(tmp_path / "s.yaml"))
    rng = np.random.default_rng(5)
    names = response_names(study)
    rows = [{"variant": i, "status": "ok", "rubber.Kr": ks, **{n: float(v) for n, v in zip(names, rng.normal(size=len(names)))}}
            for i, ks in enumerate(np.geomspace(1e5, 2e6, 5))]
    plan = study.sweeps[0]
    curves_frame = pd.DataFrame([{"variant": i, "sweep": 1, "frequency [Hz]": f, "amplitude [mm]": 1.0,
                                  "K_dyn [N/mm]": 400 + 10 * i + f, "loss_angle [deg]": 5 + i, "converged": True}
                                 for i in range(5) for f in plan.frequencies])
    assert plot_bands(study, curves_frame, tmp_path / "bands.png")
    assert plot_scatter(study, rows, tmp_path / "scatter.png")
    bands, scatter = figures
    texts = visible_tick_texts(bands.axes[2].xaxis)
    assert {"1", "10"} <= set(texts) and all(PLAIN.match(t) for t in texts)
    texts = visible_tick_texts(scatter.axes[-1].xaxis)
    assert texts and all(PLAIN.match(t) for t in texts), texts


def test_bad_input_exits_3_and_writes_nothing(run, tmp_path, sweeps):
    (a, b), _ = sweeps
    from hem_cli.synthetic.family import family

    five = write_sweep(tmp_path / "five.csv", hem.sweep(family(1, "stop")[0], np.geomspace(1, 50, 6), [2e-3, 5e-4, 3e-4],
                                                        linear=True))
    amp = write_sweep(tmp_path / "amp.csv", hem.sweep(family(1, "stop")[0], [8.0], np.geomspace(1e-4, 1e-3, 5), linear=True))
    history = tmp_path / "history.csv"
    history.write_text("time [s],x [mm],F [N]\n0,0,0\n0.01,1,400\n")
    no_k = tmp_path / "no-k.csv"
    no_k.write_text("frequency [Hz],amplitude [mm],distortion [-]\n5,1,0.01\n10,1,0.02\n")
    image = tmp_path / "old.png"
    image.write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    cases = {
        "2 labels for 1 sweep": [a, "--label", "x", "--label", "y"],
        "1 label for 2 sweeps": [a, b, "--label", "x"],
        "'x' labels two sweeps": [a, b, "--label", "x", "--label", "x"],
        "7 sweeps; one figure overlays 1 to 6": [a] * 7,
        "'design-a' labels two sweeps": [a, a],
        "5 amplitudes over the sweeps": [a, b, five],
        "an amplitude sweep": [a, amp],
        "frequency": [history],
        "is not a sweep CSV": [no_k],
        "": [ROOT / "tests" / "fixtures" / "study-mount.yaml"],
        "not found": [tmp_path / "missing.csv"],
    }
    out = tmp_path / "out.png"
    for needle, argv in cases.items():
        r = run(["plot", *argv, "-o", out])
        assert r.exit_code == 3, (needle, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert lines[0].startswith("hem: error: ") and needle in lines[0].lower() + lines[0], (needle, r.stderr)
        assert all(line.startswith("hint:") for line in lines[1:]), r.stderr
        assert not out.exists()
    r = run(["plot", a, "-o", a])  # an input is never overwritten
    assert r.exit_code == 3 and pd.read_csv(a, comment="#").shape[0] == 50
    r = run(["plot", a, "-o", tmp_path / "x.notaformat"])
    assert r.exit_code == 3 and not (tmp_path / "x.notaformat").exists()
    assert run(["plot", a]).exit_code == 2  # -o is required
