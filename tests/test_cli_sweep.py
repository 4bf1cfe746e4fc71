"""`hem sweep` / `hem simulate` CLI: output equals the core, CSV columns, and every bad-input path."""

import numpy as np
import pytest

from conftest import ROOT, digest
from hem_cli.core.lp_model import closed_form_stiffness
from hem_cli.params import load_params, lp_params
from hem_cli.tables import read_table

SHANGGUAN = ROOT / "configs/shangguan2006.yaml"
COLUMNS = "frequency [Hz],amplitude [mm],K_storage [N/mm],K_loss [N/mm],K_dyn [N/mm],loss_angle [deg],distortion [-],residual [-],decoupler_offset [-],centred_unstable,state,converged"


def test_linear_sweep_equals_closed_form(run, tmp_path):
    out = tmp_path / "s.csv"
    result = run(["sweep", SHANGGUAN, "--freq", "1:200", "--points", "40", "--amplitude", "1mm", "--amplitude", "0.1mm",
                  "--linear", "-o", out])
    assert result.exit_code == 0, result.stderr
    assert out.read_text().splitlines()[0] == COLUMNS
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
