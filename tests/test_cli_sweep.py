"""`hem sweep` / `hem simulate` CLI: output equals the core, CSV columns, and every bad-input path."""

import numpy as np
import pytest

from conftest import ROOT, digest
from hem_cli.core.lp_model import closed_form_stiffness
from hem_cli.params import load_params, lp_params
from hem_cli.tables import read_table
from helpers import example_set

SHANGGUAN = ROOT / "configs/shangguan2006.yaml"
COLUMNS = "frequency [Hz],amplitude [mm],K_storage [N/mm],K_loss [N/mm],K_dyn [N/mm],loss_angle [deg],distortion [-],residual [-],decoupler_offset [-],centred_unstable,state,converged"  # the columns check reads; a sweep writes three more (SWEEP_COLUMNS)


def test_linear_sweep_equals_closed_form(run, tmp_path):
    out = tmp_path / "s.csv"
    result = run(["sweep", SHANGGUAN, "--freq", "1:200", "--points", "40", "--amplitude", "1mm", "--amplitude", "0.1mm",
                  "--linear", "-o", out])
    assert result.exit_code == 0, result.stderr
    assert out.read_text().splitlines()[0] == COLUMNS + ",decoupler_contact [-],P1_abs_min [kPa],cavitation"
    table = read_table(out)
    f = np.geomspace(1, 200, 40)
    K = closed_form_stiffness(lp_params(load_params(SHANGGUAN)), f, force_linear=True)
    assert table.get("frequency") == pytest.approx(np.tile(f, 2), rel=1e-9)
    assert table.get("amplitude") == pytest.approx(np.repeat([1e-3, 1e-4], 40), rel=1e-9)
    assert table.get("K_dyn") == pytest.approx(np.tile(np.abs(K), 2), rel=1e-9)
    assert table.get("loss_angle") == pytest.approx(np.tile(np.degrees(np.angle(K)), 2), rel=1e-8)


def test_frequency_list_and_json(run):
    result = run(["sweep", SHANGGUAN, "--freq", "5,10Hz,20", "--amplitude", "1mm", "--linear", "--format", "json"])
    assert result.exit_code == 0
    import json

    doc = json.loads(result.stdout)
    assert [d["frequency [Hz]"] for d in doc] == [5.0, 10.0, 20.0]


def test_measured_comparison_table(run, tmp_path):
    measured = tmp_path / "m.csv"
    K = closed_form_stiffness(lp_params(load_params(SHANGGUAN)), np.array([5.0, 10.0]), force_linear=True)
    measured.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]\n" + "".join(
        f"{f},1,{abs(k) * 1.1 / 1e3},{np.degrees(np.angle(k)) + 2}\n" for f, k in zip((5.0, 10.0), K)))
    result = run(["sweep", SHANGGUAN, "--freq", "5,10", "--amplitude", "1mm", "--linear", "--measured", measured, "-o", tmp_path / "s.csv"])
    assert result.exit_code == 0, result.stderr
    assert "9.09%" in result.stderr and "2.00 deg" in result.stderr  # |1/1.1 - 1| and the 2 deg shift


@pytest.mark.parametrize(
    "args,match",
    [
        (["--freq", "0:10"], "positive"),
        (["--freq", "10:1"], "empty"),
        (["--freq", "a,b"], "--freq"),
        (["--amplitude", "0mm"], "positive"),
        (["--amplitude", "1"], "has no unit"),
        (["--amplitude", "0.05:2"], "has no unit"),
        (["--amplitude", "0:2mm"], "positive"),
        (["--amplitude", "2:0.05mm"], "empty"),
        (["--amplitude", "0.05:2mm", "--amplitude-points", "1"], "--amplitude-points"),
        (["--amplitude", "1N"], "dimension"),
        (["--points", "0"], "--points"),
    ],
)
def test_bad_sweep_options_exit_3(run, tmp_path, args, match):
    out = tmp_path / "s.csv"
    out.write_text("keep\n")
    result = run(["sweep", SHANGGUAN, "--linear", "-o", out, *args])
    assert result.exit_code == 3 and match in result.stderr, result.stderr
    assert out.read_text() == "keep\n"


def test_missing_parameter_names_key_and_producer(run, tmp_path):
    text = SHANGGUAN.read_text().replace("  C1: {value: 1.6e5, unit: mm^5/N}\n", "")
    p = tmp_path / "p.yaml"
    p.write_text(text)
    result = run(["sweep", p, "--linear"])
    assert result.exit_code == 3
    assert "chamber.C1: missing" in result.stderr and "hem chamber --pv" in result.stderr


def test_non_physical_parameter_exits_3(run, tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text(SHANGGUAN.read_text().replace("Ii: {value: 1.9084e6", "Ii: {value: -1.9084e6"))
    result = run(["sweep", p, "--linear"])
    assert result.exit_code == 3 and "Ii" in result.stderr


def test_simulate_bad_inputs(run):
    assert run(["simulate", SHANGGUAN, "--freq", "0"]).exit_code == 3
    assert run(["simulate", SHANGGUAN, "--freq", "10", "--cycles", "0"]).exit_code == 3
    assert run(["simulate", SHANGGUAN, "--freq", "10", "--amplitude", "-1mm"]).exit_code == 3






def test_amplitude_range_sweep_equals_the_core_and_plots(run, tmp_path):
    """--amplitude lo:hi is --amplitude-points log-spaced amplitudes; the CSV (with its state and
    converged columns) equals the library's sweep; one frequency plots over amplitude, a grid of
    3 x 3 or more as maps."""
    import pandas as pd

    from hem_cli.core.sweep import sweep

    path, p = example_set(tmp_path)
    out = tmp_path / "amp.csv"
    res = run(["sweep", path, "--freq", "10", "--amplitude", "0.05:2mm", "--amplitude-points", "8", "-o", out,
               "--plot", tmp_path / "amp.png"])
    assert res.exit_code == 0, res.stderr
    a = np.geomspace(0.05e-3, 2e-3, 8)
    r = sweep(p, [10.0], a)
    table = pd.read_csv(out)
    assert table["amplitude [mm]"].to_numpy() == pytest.approx(a * 1e3, rel=1e-9)
    assert table["K_dyn [N/mm]"].to_numpy() == pytest.approx(r.K_dyn / 1e3, rel=1e-9)
    assert list(table["state"]) == list(r.state) and table["converged"].all()
    assert (tmp_path / "amp.png").stat().st_size > 10_000
    res = run(["sweep", path, "--freq", "5:100", "--points", "4", "--amplitude", "0.1:1mm", "--amplitude-points", "3",
               "-o", tmp_path / "map.csv", "--plot", tmp_path / "map.png"])
    assert res.exit_code == 0, res.stderr
    assert len(pd.read_csv(tmp_path / "map.csv")) == 12 and (tmp_path / "map.png").stat().st_size > 10_000


def test_measured_overlay_with_plot(run, tmp_path):
    """The README's overlay: --measured with --plot."""
    path, _ = example_set(tmp_path)
    res = run(["sweep", path, "--freq", "5,10,20", "--amplitude", "1mm", "--measured", ROOT / "data/measured_sweep.csv",
               "-o", tmp_path / "s.csv", "--plot", tmp_path / "m.png"])
    assert res.exit_code == 0, res.stderr
    assert (tmp_path / "m.png").stat().st_size > 10_000


def test_check_never_passes_a_point_that_did_not_converge(run, tmp_path):
    """A target that reads a non-converged point is UNDECIDED and fails (exit 4), though its
    number would pass; the same sweep with the point converged passes."""
    spec = tmp_path / "spec.yaml"
    spec.write_text("spec: hem.spec/1\ntargets:\n  kd: {quantity: K_dyn, statistic: max, band: '1:20Hz', amplitude: 1mm, max: 500 N/mm}\n")
    head = ",".join(COLUMNS.split(","))
    rows = ["1,1,400,10,400.1,1.4,0,0,0,false,centred,true", "10,1,420,20,420.5,2.7,0,0,0,false,centred,{}",
            "20,1,450,30,451,3.8,0,0,0,false,centred,true"]
    for flag, code in (("true", 0), ("false", 4)):
        sweep = tmp_path / f"s-{flag}.csv"
        sweep.write_text(head + "\n" + "\n".join(rows).format(flag) + "\n")
        res = run(["check", sweep, "--spec", spec])
        assert res.exit_code == code, res.stderr
        assert ("UNDECIDED" in res.stdout) == (flag == "false")
    sweep.write_text(head + "\n" + "\n".join(rows).format("maybe") + "\n")
    res = run(["check", sweep, "--spec", spec])
    assert res.exit_code == 3 and "converged must be true or false" in res.stderr


def check_csv(path, rows, header=None):
    path.write_text((header or COLUMNS) + "\n" + "\n".join(rows) + "\n")
    return path


ROWS = ["1,1,400,10,400.1,1.4,0,0,0,false,centred,true", "10,1,420,20,420.5,2.7,0,0,0,false,centred,true",
        "20,1,450,30,451,3.8,0,0,0,false,centred,true"]
BAD_10HZ = "10,1,777,20,777,2.7,0,0,0,false,unknown,false"


@pytest.mark.parametrize("header", [COLUMNS, COLUMNS.replace("converged", "Converged"),
                                    COLUMNS.replace(",converged", ",converged [-]"), COLUMNS.replace(",", ", ")])
def test_check_reads_the_converged_column_as_the_others(run, tmp_path, header):
    spec = tmp_path / "spec.yaml"
    spec.write_text("spec: hem.spec/1\ntargets:\n  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 900 N/mm}\n")
    rows = [ROWS[0], BAD_10HZ, ROWS[2]]
    if ", " in header:
        rows = [r.replace(",", ", ") for r in rows]
    res = run(["check", check_csv(tmp_path / "s.csv", rows, header), "--spec", spec])
    assert res.exit_code == 4 and "UNDECIDED" in res.stdout, (res.stdout, res.stderr)


def test_check_refuses_duplicate_points_whatever_their_order(run, tmp_path):
    """The same point in two sweeps, one copy not converged: refused (which would a target read?),
    whichever file comes first."""
    spec = tmp_path / "spec.yaml"
    spec.write_text("spec: hem.spec/1\ntargets:\n  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 900 N/mm}\n")
    good = check_csv(tmp_path / "good.csv", ROWS)
    bad = check_csv(tmp_path / "bad.csv", [BAD_10HZ])
    for files in ((good, bad), (bad, good)):
        res = run(["check", *files, "--spec", spec])
        assert res.exit_code == 3 and "2 rows at 10 Hz and 1 mm" in res.stderr, res.stderr


def test_check_takes_a_failed_point_without_a_number(run, tmp_path):
    """A point that did not converge may hold nan (no number): undecided, exit 4; a converged point
    without a number is bad input, exit 3. The JSON is strict (null, not NaN)."""
    import json

    spec = tmp_path / "spec.yaml"
    spec.write_text("spec: hem.spec/1\ntargets:\n  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 900 N/mm}\n")
    nan_row = "10,1,nan,nan,nan,nan,nan,nan,nan,false,unknown,false"
    res = run(["check", check_csv(tmp_path / "s.csv", [ROWS[0], nan_row, ROWS[2]]), "--spec", spec, "--format", "json"])
    assert res.exit_code == 4, res.stderr
    doc = json.loads(res.stdout, parse_constant=lambda c: pytest.fail(f"not strict JSON: {c}"))
    assert doc[0]["value"] is None and not doc[0]["passed"] and "not converged" in doc[0]["note"]
    assert "1 undecided" in res.stderr
    nan_but_converged = "10,1,nan,nan,nan,nan,nan,nan,nan,false,centred,true"
    res = run(["check", check_csv(tmp_path / "s2.csv", [ROWS[0], nan_but_converged, ROWS[2]]), "--spec", spec])
    assert res.exit_code == 3 and "NaN" in res.stderr and "s2.csv:3" in res.stderr
    res = run(["check", check_csv(tmp_path / "s3.csv", [nan_but_converged, BAD_10HZ.replace("10,", "15,", 1)]),
               "--spec", spec])
    assert res.exit_code == 3 and "at a converged point" in res.stderr and "s3.csv:2" in res.stderr


def test_simulate_takes_one_amplitude_and_sweeps_are_bounded(run):
    res = run(["simulate", SHANGGUAN, "--freq", "10", "--amplitude", "0.05:2mm"])
    assert res.exit_code == 3 and "one amplitude" in res.stderr
    res = run(["sweep", SHANGGUAN, "--freq", "1:200", "--points", "5000", "--amplitude", "0.05:2mm",
               "--amplitude-points", "5", "--linear"])
    assert res.exit_code == 3 and "at most 20000" in res.stderr and res.stdout == ""


def test_report_summaries_leave_out_points_not_converged(tmp_path):
    """report.md's sweep tables read converged points only, and name the others (a failed point's
    nan does not stop the report)."""
    from hem_cli.cli.report import amplitude_summary, sweep_summary

    rows = [ROWS[0], "10,1,nan,nan,nan,nan,nan,nan,nan,false,unknown,false", ROWS[2]]
    table = sweep_summary(check_csv(tmp_path / "s.csv", rows))
    assert "400.1..451 N/mm" in table[2] and "1 (10 Hz)" in table[2]
    amp = ["10,0.1,400,10,400.1,1.4,0,0,0,false,centred,true", "10,0.5,nan,nan,nan,nan,nan,nan,nan,false,unknown,false",
           "10,1,450,30,451,3.8,0,0,0,false,centred,true"]
    table = amplitude_summary(check_csv(tmp_path / "a.csv", amp))
    assert "400.1 -> 451 N/mm" in table[2] and table[2].endswith("| 1 |")


def test_frequencies_outside_the_validated_band_warn_but_run(run, tmp_path):
    """1-200 Hz is where the paper validates the model: beyond, a warning, not a refusal."""
    res = run(["sweep", SHANGGUAN, "--freq", "150,400", "--amplitude", "0.1mm", "--linear", "-o", tmp_path / "s.csv"])
    assert res.exit_code == 0, res.stderr
    assert "1 frequencies outside 1-200 Hz (e.g. 400 Hz)" in res.stderr
    res = run(["sweep", SHANGGUAN, "--freq", "5,50", "--amplitude", "0.1mm", "--linear", "-o", tmp_path / "t.csv"])
    assert "outside" not in res.stderr
