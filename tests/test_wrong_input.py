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


# ------------------------------------------------------------- hem check


def _sweep_csv(path, rows, header="frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]"):
    path.write_text("# a sweep\n" + header + "\n" + "".join(f"{r}\n" for r in rows))
    return path


def _spec(path, body: str, schema: bool = True):
    path.write_text(("spec: hem.spec/1\n" if schema else "") + "targets:\n" + body)
    return path


def test_check_refuses_two_rows_at_one_frequency_and_amplitude(run, tmp_path):
    sweep = _sweep_csv(tmp_path / "s.csv", ["50,0.1,600,10", "100,0.1,5000,12", "200,0.1,700,14", "100,0.1,669,12"])
    spec = _spec(tmp_path / "spec.yaml", "  kd: {quantity: K_dyn, at: 100Hz, amplitude: 0.1mm, max: 1100 N/mm}\n")
    junit = tmp_path / "t.xml"
    refused(run(["check", sweep, "--spec", spec, "--junit", junit]), f"{sweep}:4",
            "2 rows at 100 Hz and 0.1 mm (also line 6)", "one row per frequency and amplitude")
    assert not junit.exists()


def test_check_refuses_the_same_point_in_two_files(run, tmp_path):
    one = _sweep_csv(tmp_path / "a.csv", ["50,0.1,600,10", "100,0.1,650,12"])
    two = _sweep_csv(tmp_path / "b.csv", ["100,0.1,669,12", "200,0.1,700,14"])
    spec = _spec(tmp_path / "spec.yaml", "  kd: {quantity: K_dyn, at: 100Hz, amplitude: 0.1mm, max: 1100 N/mm}\n")
    refused(run(["check", one, two, "--spec", spec]), f"{one}:4", f"(also {two}:3)")
    # the same file twice is the same mistake
    refused(run(["check", one, one, "--spec", spec]), f"{one}:3", "(also the same line again: the file is given twice)")


@pytest.mark.parametrize("body,message", [
    ("  kd: {quantity: K_dyn, at: 100Hz, band: '50:200Hz', amplitude: 0.1mm, max: 1100 N/mm}\n",
     "has both at: and band:"),
    ("  kd: {quantity: K_dyn, statistic: max, at: 100Hz, band: '50:200Hz', amplitude: 0.1mm, max: 1100 N/mm}\n",
     "has both at: and band:"),
    ("  kd: {quantity: K_dyn, at: 100Hz, amplitude: 0.1mm, target: 650 N/mm}\n",
     "target needs a tolerance"),
    ("  kd: {quantity: K_dyn, at: 100Hz, amplitude: 0.1mm, min: 800 N/mm, max: 500 N/mm}\n",
     "min is above max"),
    ("  kd: {quantity: K_dyn, at: 100Hz, amplitude: 0.1mm, max: 1100 N/mm, allow_cavitation: yes}\n",
     "allow_cavitation: 'yes' is not true or false"),
])
def test_check_refuses_ambiguous_targets(run, tmp_path, body, message):
    sweep = _sweep_csv(tmp_path / "s.csv", ["50,0.1,600,10", "100,0.1,650,12", "200,0.1,700,14"])
    spec = _spec(tmp_path / "spec.yaml", body)
    refused(run(["check", sweep, "--spec", spec]), f"{spec}:3", "targets.kd", message)


def test_check_refuses_a_spec_that_does_not_say_it_is_one(run, tmp_path):
    sweep = _sweep_csv(tmp_path / "s.csv", ["50,0.1,600,10", "100,0.1,650,12", "200,0.1,700,14"])
    spec = _spec(tmp_path / "spec.yaml", "  kd: {quantity: K_dyn, at: 100Hz, amplitude: 0.1mm, max: 1100 N/mm}\n",
                 schema=False)
    refused(run(["check", sweep, "--spec", spec]), str(spec), "has no spec: hem.spec/1 line",
            "hint: add the line 'spec: hem.spec/1'")
    spec.write_text("spec: hem.spec/1\n" + spec.read_text())
    assert run(["check", sweep, "--spec", spec]).exit_code == 0


def test_bundled_specs_and_configs_state_their_schema():
    from hem_cli.cli.targets import load_spec
    from hem_cli.yamlio import read_yaml

    for path in sorted((ROOT / "configs").glob("*.yaml")):
        data, _ = read_yaml(path.read_text(), str(path))
        assert {"schema", "spec", "pipeline", "study"} & set(data), path
        if "targets" in data:
            assert data.get("spec") == "hem.spec/1"
            assert load_spec(str(path))


@pytest.fixture(scope="module")
def cavitating_sweep(tmp_path_factory):
    """The example mount at 2 mm over 4-15 Hz (it cavitates from about 7 Hz), as hem sweep writes it."""
    from typer.testing import CliRunner

    from hem_cli.cli import app

    csv = tmp_path_factory.mktemp("cav") / "sweep.csv"
    result = CliRunner().invoke(app, ["sweep", str(STUDY_MOUNT), "--freq", "4:15", "--points", "8",
                                      "--amplitude", "2mm", "-o", str(csv)])
    assert result.exit_code == 0, result.stderr
    assert "cavitation at 5 points" in result.stderr
    return csv


CAVITATION_SPEC = ("  peak: {{quantity: loss_angle, statistic: max, band: '4:15Hz', amplitude: 2mm, min: 20deg{own}}}\n"
                   "  kd-5hz: {{quantity: K_dyn, at: 5Hz, amplitude: 2mm, max: 1100 N/mm}}\n"
                   "  kd-10hz: {{quantity: K_dyn, at: 10Hz, amplitude: 2mm, max: 1100 N/mm}}\n")


def test_check_fails_a_target_read_where_the_mount_cavitates(run, tmp_path, cavitating_sweep):
    import json
    import xml.etree.ElementTree as ET

    from hem_cli.cli.sweep_csv import read_sweeps

    columns = read_sweeps([str(cavitating_sweep)])
    cavitates = columns["frequency"][columns["cavitation"]]
    assert cavitates.min() == pytest.approx(7.048, rel=1e-3) and cavitates.size == 5
    spec = _spec(tmp_path / "spec.yaml", CAVITATION_SPEC.format(own=""))
    junit = tmp_path / "t.xml"
    result = run(["check", cavitating_sweep, "--spec", spec, "--junit", junit])
    assert result.exit_code == 4
    assert result.stderr.startswith(f"hem: failed: {spec}: 2 of 3 targets missed (2 at cavitating points): "
                                    "peak, kd-10hz\nhint: allow_cavitation: true"), result.stderr
    assert re.search(r"peak .* 27\.4 deg .* >= 20 deg .* \+7\.399 deg .* CAVITATION", result.stdout)
    assert re.search(r"kd-5hz .* pass", result.stdout)  # its neighbours, 4.83 and 5.84 Hz, do not cavitate
    assert "peak: read at 5 cavitating point(s) (7.048 Hz, 8.513 Hz, 10.28 Hz, 12.42 Hz)" in result.stdout
    cases = {c.get("name"): c for c in ET.parse(junit).getroot().iter("testcase")}
    assert cases["peak"].find("failure").get("type") == "cavitation"
    assert cases["kd-10hz"].find("failure").get("type") == "cavitation"
    assert cases["kd-5hz"].find("failure") is None
    # allowed for the whole spec: the numbers decide, and the output still says where it cavitates
    spec.write_text("allow_cavitation: true\n" + spec.read_text())
    result = run(["check", cavitating_sweep, "--spec", spec, "--format", "json"])
    assert result.exit_code == 0, result.stderr
    doc = {d["target"]: d for d in json.loads(result.stdout)}
    assert doc["peak"]["result"] == "pass, cavitates" and doc["peak"]["value"] == pytest.approx(27.3987, rel=1e-4)
    assert doc["kd-10hz"]["cavitation"].startswith("read at 2 cavitating point(s) (8.513 Hz, 10.28 Hz)")
    # allowed for one target only
    spec = _spec(tmp_path / "spec.yaml", CAVITATION_SPEC.format(own=", allow_cavitation: true"))
    result = run(["check", cavitating_sweep, "--spec", spec])
    assert result.exit_code == 4 and "1 of 3 targets missed (1 at cavitating points): kd-10hz" in result.stderr


# ------------------------------------------------------------- wording of exit 4


def test_a_missed_target_is_failed_not_untrustworthy(run, tmp_path):
    sweep = _sweep_csv(tmp_path / "s.csv", ["50,0.1,600,10", "100,0.1,1200,12", "200,0.1,700,14"])
    spec = _spec(tmp_path / "spec.yaml", "  kd: {quantity: K_dyn, at: 100Hz, amplitude: 0.1mm, max: 1100 N/mm}\n")
    result = run(["check", sweep, "--spec", spec])
    assert result.exit_code == 4
    assert result.stderr == f"hem: failed: {spec}: 1 of 1 targets missed: kd\n"


def test_params_that_differ_say_differ(run, tmp_path):
    other = tmp_path / "other.yaml"
    other.write_text(SHANGGUAN.read_text().replace("406.42", "410"))
    result = run(["params", "diff", SHANGGUAN, other])
    assert result.exit_code == 4
    assert result.stderr == f"hem: differ: {SHANGGUAN} vs {other}: 1 value differs beyond rtol 1e-09\n"
    assert "rubber.Kr: 406.42 N/mm -> 410 N/mm" in result.stdout
