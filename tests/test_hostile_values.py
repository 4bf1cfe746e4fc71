"""Hostile inputs (issue 15): CSV columns, bounded resources, option values, message form.

Every bad input exits 3 with one line `hem: error: <where>: <what>` (and perhaps a hint), where
`<where>` is the file (with its line) or the option as typed; nothing is written, no input changes.
"""

from __future__ import annotations

import re

import pytest

from conftest import DATA, ROOT, digest

SHANGGUAN = ROOT / "configs/shangguan2006.yaml"
FD = DATA / "spring_fd.csv"
ERROR_LINE = re.compile(r"hem: error: [^:\n]+(:\d+)?: \S[^\n]*\n(hint: [^\n]*\n)?")


def refused(result, where: str, *fragments: str) -> str:
    """Assert exit 3 with exactly one error line (plus an optional hint) naming `where`."""
    assert result.exit_code == 3, (result.exit_code, result.stderr)
    err = result.stderr
    assert ERROR_LINE.fullmatch(err), err
    assert err.startswith(f"hem: error: {where}: "), err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    assert "np.float64" not in err and "Warning" not in err
    return err


def fd_csv(tmp_path, header: str, rows=("0,0", "1,100", "2,200", "3,300"), comments: str = ""):
    path = tmp_path / "fd.csv"
    path.write_text(comments + header + "\n" + "\n".join(rows) + "\n")
    return path


# ------------------------------------------------------------- duplicate CSV columns


class TestDuplicateColumns:
    def test_same_header_twice_names_file_line_and_both_positions(self, run, tmp_path, existing_out):
        path = fd_csv(tmp_path, "displacement [mm],force [N],force [N]", ("0,0,1", "1,100,2", "2,200,3"),
                      comments="# rig export\n")
        before = digest(existing_out)
        res = run(["stiffness", path, "-o", existing_out])
        refused(res, f"{path}:2", "columns 2 and 3 are both 'force [N]'")
        assert digest(existing_out) == before

    def test_headers_naming_the_same_quantity_in_other_units(self, run, tmp_path):
        path = fd_csv(tmp_path, "displacement [mm],force [N],Force [kN]", ("0,0,0", "1,100,0.1", "2,200,0.2"))
        refused(run(["stiffness", path]), f"{path}:1",
                "columns 2 and 3 ('force [N]' and 'Force [kN]') are both the quantity force")

    def test_alias_and_suffix_form_are_the_same_quantity(self, run, tmp_path):
        path = fd_csv(tmp_path, "load_N,displacement [mm],force (kN)", ("0,0,0", "1,1,0.001", "2,2,0.002"))
        refused(run(["stiffness", path]), f"{path}:1", "columns 1 and 3", "quantity force")

    def test_duplicate_column_hem_does_not_use(self, run, tmp_path):
        path = fd_csv(tmp_path, "displacement [mm],force [N],comment,comment", ("0,0,a,b", "1,100,a,b", "2,200,a,b"))
        refused(run(["stiffness", path]), f"{path}:1", "columns 3 and 4 are both 'comment'")

    def test_unnamed_trailing_columns_are_not_duplicates(self, run, tmp_path):
        path = fd_csv(tmp_path, "displacement [mm],force [N],,", ("0,0,,", "1,100,,", "2,200,,", "3,300,,"))
        res = run(["stiffness", path])
        assert res.exit_code == 0, res.stderr

    def test_duplicate_in_a_measured_sweep_for_calibrate(self, run, tmp_path):
        path = tmp_path / "m.csv"
        path.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],kd [N/m],loss_angle [deg]\n10,1,400,4e5,10\n")
        refused(run(["sweep", SHANGGUAN, "--freq", "10", "--measured", path]), f"{path}:1",
                "columns 3 and 4", "quantity K_dyn")


# ------------------------------------------------------------- bounded reading


class TestBoundedReading:
    def test_sparse_2gb_file_is_refused_by_its_size(self, run, tmp_path):
        path = tmp_path / "huge.csv"
        with open(path, "wb") as fh:
            fh.truncate(2 * 2**30)
        refused(run(["stiffness", path]), str(path), "2048 MiB", "up to 512 MiB")

    def test_line_without_a_break_is_refused_before_parsing(self, run, tmp_path):
        path = tmp_path / "nul.csv"
        with open(path, "wb") as fh:
            fh.truncate(3 * 2**20)  # NUL bytes, no line break
        refused(run(["stiffness", path]), f"{path}:1", "line longer than 1 MiB")

    def test_long_data_line_names_its_line(self, run, tmp_path):
        path = tmp_path / "long.csv"
        path.write_bytes(b"displacement [mm],force [N]\n0,1\n" + b"1" * (2**20 + 10) + b"\n2,3\n")
        refused(run(["stiffness", path]), f"{path}:3", "line longer than 1 MiB")

    def test_too_many_values_is_refused_while_counting(self, run, tmp_path, monkeypatch):
        import hem_cli.tables as tables

        monkeypatch.setattr(tables, "MAX_VALUES", 100_000)
        monkeypatch.setattr(tables, "MAX_LINE_BYTES", 4096)
        path = fd_csv(tmp_path, "displacement [mm],force [N]", [f"{i},{i}" for i in range(60_000)])
        refused(run(["stiffness", path]), str(path), "more than 50,000 rows of 2 columns", "100,000 values")

    def test_100k_distinct_headers_fail_fast(self, run, tmp_path):
        import time

        path = fd_csv(tmp_path, ",".join(f"c{i}" for i in range(100_000)), (",".join(["1"] * 100_000),))
        t0 = time.perf_counter()
        refused(run(["stiffness", path]), f"{path}:1", "100000 columns; hem reads at most 1000")
        assert time.perf_counter() - t0 < 5

    def test_too_many_columns(self, run, tmp_path):
        path = fd_csv(tmp_path, ",".join(f"c{i}" for i in range(1001)), (",".join(["1"] * 1001),))
        refused(run(["stiffness", path]), f"{path}:1", "1001 columns; hem reads at most 1000")

    def test_many_duplicate_headers_fail_fast(self, run, tmp_path):
        import time

        path = fd_csv(tmp_path, ",".join(["force [N]"] * 1000), (",".join(["1"] * 1000),))
        t0 = time.perf_counter()
        refused(run(["stiffness", path]), f"{path}:1", "columns 1 and 2 are both 'force [N]'")
        assert time.perf_counter() - t0 < 5

    def test_a_pipe_is_not_read(self, run, tmp_path):
        import os

        fifo = tmp_path / "fifo.csv"
        os.mkfifo(fifo)
        refused(run(["stiffness", fifo]), str(fifo), "not a regular file")

    def test_missing_column_message_lists_a_few_columns(self, run, tmp_path):
        path = fd_csv(tmp_path, ",".join(f"c{i} [mm]" for i in range(500)), (",".join(["1"] * 500),))
        err = refused(run(["stiffness", path]), f"{path}:1", "no displacement column", "and 488 more")
        assert len(err) < 500
