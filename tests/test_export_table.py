"""`hem export table`: the grid equals what its header's `hem sweep` command writes, the JSON
equals the library's table in SI, and bad input leaves every file as it was."""

import json
import shlex

import numpy as np
import pytest

from conftest import ROOT, digest
from hem_cli.export.table import stiffness_table
from hem_cli.params import load_params, lp_params

SET = ROOT / "configs/shangguan2006.yaml"


def test_table_equals_its_header_sweep_and_the_library(run, tmp_path):
    out, doc_path = tmp_path / "table.csv", tmp_path / "table.json"
    res = run(["export", "table", SET, "--freq", "2:150", "--points", "6", "--amplitude", "0.1mm",
               "--amplitude", "0.3:1mm", "--amplitude-points", "2", "-o", out, "--json", doc_path])
    assert res.exit_code == 0, res.stderr
    lines = out.read_text().splitlines()
    command = lines[1].removeprefix("# the same grid: ")
    assert command.startswith("hem sweep ")
    again = tmp_path / "sweep.csv"
    res = run([*shlex.split(command)[1:], "-o", again])
    assert res.exit_code == 0, res.stderr
    assert lines[2:] == again.read_text().splitlines()  # the same columns and numbers, digit for digit

    f, a = np.geomspace(2, 150, 6), np.array([1e-4, 3e-4, 1e-3])
    table = stiffness_table(lp_params(load_params(SET)), f, a)
    doc = json.loads(doc_path.read_text())
    assert doc["schema"] == "hem.stiffness-table/1" and doc["amplitude"]["unit"] == "m"
    np.testing.assert_allclose(doc["frequency"]["values"], f, rtol=1e-12)
    np.testing.assert_allclose(doc["amplitude"]["values"], a, rtol=1e-12)
    q = doc["quantities"]
    assert q["K_dyn"]["unit"] == "N/m" and np.shape(q["K_dyn"]["values"]) == (3, 6)
    np.testing.assert_allclose(q["K_dyn"]["values"], table.result.K_dyn.reshape(3, 6), rtol=1e-12)
    # row i is amplitude i: the 1 mm row is the last block of the CSV, in N/mm there
    csv_1mm = np.array([float(line.split(",")[4]) for line in lines[-6:]])
    np.testing.assert_allclose(np.array(q["K_dyn"]["values"][2]) / 1e3, csv_1mm, rtol=1e-9)
    np.testing.assert_allclose(q["damping"]["values"],
                               np.array(q["K_loss"]["values"]) / (2 * np.pi * f[None, :]), rtol=1e-12)
    assert q["state"]["values"][0][0] == "centred" and q["converged"]["values"][0][0] is True
    assert doc["sweep_commands"] == [command] and doc["provenance"]["inputs"][0]["sha256"] == digest(SET)
    frame = table.to_frame()
    assert len(frame) == 18 and frame["K_dyn"].iloc[-1] == table.result.K_dyn[-1]


@pytest.mark.parametrize("args,where", [
    (["--amplitude", "1"], "--amplitude"),
    (["--freq", "0:10"], "--freq"),
])
def test_bad_options_exit_3(run, tmp_path, args, where):
    res = run(["export", "table", SET, *args, "-o", tmp_path / "t.csv"])
    assert res.exit_code == 3 and res.stderr.startswith(f"hem: error: {where}:"), res.stderr
    assert not (tmp_path / "t.csv").exists()


def test_an_input_is_never_overwritten(run, tmp_path):
    copy = tmp_path / "mount.yaml"
    copy.write_text(SET.read_text())
    before = digest(copy)
    for option in ("-o", "--json"):
        res = run(["export", "table", copy, "--points", "3", "--amplitude", "1mm", option, copy])
        assert res.exit_code == 3 and "an input is never overwritten" in res.stderr
        assert digest(copy) == before
