"""Wrong input accepted without a word (issue 27), each from the user's command: exit code, one
line naming where, and no file changed.

YAML read on the 1.2 core schema (no sexagesimals), files that are not regular, design targets
that are ambiguous or read twice, units guessed, measured data, a failing compiler, the wording
of exit 4, options named as typed, and the terminal tables.
"""

from __future__ import annotations

import os
import re
import signal
import shutil
from contextlib import contextmanager

import pytest

from conftest import DATA, ROOT, digest

SHANGGUAN = ROOT / "configs/shangguan2006.yaml"
STUDY_MOUNT = ROOT / "tests/fixtures/study-mount.yaml"
ERROR_LINE = re.compile(r"hem: error: [^\n]+\n(hint: [^\n]*\n)?")


def refused(result, where: str, *fragments: str) -> str:
    """Exit 3 with exactly one error line (and an optional hint) naming `where`."""
    assert result.exit_code == 3, (result.exit_code, result.stderr)
    err = result.stderr
    assert ERROR_LINE.fullmatch(err), err
    assert err.startswith(f"hem: error: {where}: "), err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    return err


@contextmanager
def deadline(seconds: int):
    """Fail (instead of hanging the suite) when the body blocks longer than `seconds`."""
    def expired(signum, frame):
        raise AssertionError(f"blocked for more than {seconds} s")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


# ------------------------------------------------------------- YAML 1.2 core schema


def test_yaml_scalars_follow_the_core_schema_not_yaml_1_1():
    from hem_cli.yamlio import read_yaml

    text = ("a: 1:50\nb: 6:46:00\nc: 0x10\nd: 010\ne: yes\nf: off\ng: 1e5\nh: 1_000\ni: 2026-01-01\n"
            "j: true\nk: ~\nl: -.5\nm: .inf\nn: [1, +2, -3]\no: '1:50'\n")
    data, _ = read_yaml(text, "t.yaml")
    assert data == {"a": "1:50", "b": "6:46:00", "c": "0x10", "d": 10, "e": "yes", "f": "off", "g": 1e5,
                    "h": "1_000", "i": "2026-01-01", "j": True, "k": None, "l": -0.5, "m": float("inf"),
                    "n": [1, 2, -3], "o": "1:50"}
    assert isinstance(data["g"], float) and isinstance(data["d"], int)
    import yaml

    assert yaml.safe_load("a: 1:50")["a"] == 110  # PyYAML's own loader is left as it is


def test_a_sexagesimal_looking_value_is_not_24360(run, tmp_path):
    params = tmp_path / "m.yaml"
    text = SHANGGUAN.read_text()
    params.write_text(re.sub(r"Kr: \{value: [^,]*,", "Kr: {value: 6:46:00,", text))
    line = next(i for i, s in enumerate(params.read_text().splitlines(), 1) if "Kr:" in s)
    before = digest(params)
    refused(run(["params", "validate", params]), f"{params}:{line}", "rubber.Kr: '6:46:00' is not a number")
    assert digest(params) == before


@pytest.mark.parametrize("freq", ["1:50", '"1:50"', "'1Hz:50Hz'"])
def test_a_study_sweep_range_without_quotes_is_the_range(tmp_path, freq):
    from hem_cli.study.file import load_study

    shutil.copy(STUDY_MOUNT, tmp_path / "mount.yaml")
    path = tmp_path / "study.yaml"
    path.write_text("study: hem.study/1\nbase: mount.yaml\n"
                    f"sweeps:\n  - {{freq: {freq}, points: 5, amplitude: 1mm}}\n"
                    "variables:\n  rubber.Kr: '330:490 N/mm'\ndesign: {method: lhs, n: 4, seed: 1}\n")
    study = load_study(str(path))
    (sweep,) = study.sweeps
    assert sweep.frequencies.tolist() == pytest.approx([1, 50 ** 0.25, 50 ** 0.5, 50 ** 0.75, 50])
    assert sweep.amplitudes.tolist() == [1e-3]


# ------------------------------------------------------------- files that are not regular


@pytest.mark.parametrize("command", [["params", "validate"], ["params", "show"], ["study"], ["check", "--spec"],
                                     ["sweep"]])
def test_a_fifo_is_refused_at_once_not_waited_on(run, tmp_path, command):
    fifo = tmp_path / "input.yaml"
    os.mkfifo(fifo)
    if command == ["check", "--spec"]:
        args = ["check", DATA / "measured_sweep.csv", "--spec", fifo]
    elif command == ["sweep"]:
        args = ["sweep", fifo, "--freq", "10", "--amplitude", "1mm"]
    else:
        args = [*command, fifo] + (["--out", tmp_path / "o"] if command == ["study"] else [])
    with deadline(20):
        result = run(args)
    refused(result, str(fifo), "is not a regular file (a pipe or a device)", "hint: write it to a file first")
    assert not (tmp_path / "o").exists()
