"""A hostile pass over the study, export and rig-protocol surfaces (issue #27's last item), as a
careless or hostile user meets them from the command line.

Every case asserts the contract of DESIGN.md section 5: the exit code, one error line
`hem: error: <where>: <what>` (and at most a `hint:` line), never `internal error`, and every file
that was there before the command byte-identical after it. One small pipeline run (the example
mount's chain, one short sweep) is shared by the module; commands run in this process, except
where a signal, a second process or a FIFO matters.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from conftest import DATA, ROOT, digest

HEM = [sys.executable, "-m", "hem_cli"]
GOOD_STUDY = """sweeps:
  - {freq: "1:50", points: 6, amplitude: 1mm, linear: true}
variables:
  rubber.Kr: "350:450 N/mm"
design: {method: lhs, n: 3, seed: 2}
"""


# ------------------------------------------------------------------ the shared mount


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A folder with the pipeline's mount.yaml (hysteretic rubber) and sweep, a viscous set, a set
    with the cavitation model, the pipeline config, the spec and the measured files."""
    from typer.testing import CliRunner

    from hem_cli.cli import app

    folder = tmp_path_factory.mktemp("made")
    config = (ROOT / "configs" / "example-mount.yaml").read_text().replace("../data/", f"{DATA}/")
    for name in ("example-mount-base.yaml", "example-design-mount.yaml"):  # the base set and the drawing
        config = config.replace(f" {name}", f" {ROOT / 'configs' / name}")
    config = config.split("sweeps:")[0] + 'sweeps:\n  - {freq: "1:50", points: 4, amplitude: 1mm}\n'
    (folder / "pipeline.yaml").write_text(config)
    r = CliRunner().invoke(app, ["pipeline", str(folder / "pipeline.yaml"), "--out", str(folder / "out"), "--no-plots"])
    assert r.exit_code == 0, r.stderr
    shutil.copy(folder / "out" / "mount.yaml", folder / "mount.yaml")
    shutil.copy(folder / "out" / "sweep-1.csv", folder / "sweep.csv")
    shutil.rmtree(folder / "out")
    shutil.copy(ROOT / "tests" / "fixtures" / "study-mount.yaml", folder / "viscous.yaml")
    text = (folder / "viscous.yaml").read_text()
    (folder / "cavitating.yaml").write_text(text.replace("chamber:\n", "chamber:\n  cavitation: model\n", 1))
    shutil.copy(ROOT / "configs" / "example-spec.yaml", folder / "spec.yaml")
    shutil.copy(DATA / "measured_stepped.csv", folder / "stepped.csv")
    shutil.copy(DATA / "measured_sweep.csv", folder / "settled.csv")
    return folder


@pytest.fixture
def here(made, tmp_path, monkeypatch):
    """This test's copy of the shared files, as the working folder."""
    for f in made.iterdir():
        shutil.copy(f, tmp_path / f.name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def snapshot(folder: Path) -> dict:
    return {p: digest(p) for p in folder.rglob("*") if p.is_file() and not p.is_symlink()}


def assert_untouched(before: dict):
    for path, sha in before.items():
        assert path.exists(), f"{path} was removed"
        assert digest(path) == sha, f"{path} was changed"


def assert_refused(code: int, stderr: str, expect: int = 3, where: str | None = None, what: str | None = None):
    """The exit code and one error line (a hint line may follow), never an internal error."""
    lines = [line for line in stderr.strip().splitlines() if not line.startswith("hem: warning:")]
    assert "internal error" not in stderr and "Traceback" not in stderr, stderr
    assert code == expect, stderr
    assert lines and lines[-1].startswith("hem: error: ") or (len(lines) >= 2 and lines[-2].startswith("hem: error: ")
                                                           and lines[-1].startswith("hint: ")), stderr
    errors = [line for line in lines if line.startswith("hem: error: ")]
    assert len(errors) == 1, stderr
    assert all(line.startswith(("hem: error: ", "hint: ")) or line.startswith("hem ") for line in lines), stderr
    head = errors[0][len("hem: error: "):]
    assert ": " in head, stderr  # <where>: <what>
    if where is not None:
        assert head.split(": ")[0].endswith(where) or where in head.split(": ")[0], stderr
    if what is not None:
        assert what in head, stderr


def refused(run, here, args, expect=3, where=None, what=None, input=None):
    before = snapshot(here)
    r = run(args, input=input)
    assert_refused(r.exit_code, r.stderr, expect, where, what)
    assert_untouched(before)
    return r


# ------------------------------------------------------------------ hem study: the study file


def study_file(here: Path, body: str, base: str = "mount.yaml", head: str = "study: hem.study/1\n") -> Path:
    path = here / "study.yaml"
    path.write_text(head + f"base: {base}\n" + body)
    return path


STUDY_FILES = {
    "no schema line": ("", GOOD_STUDY, "study", "hem.study/1"),
    "unknown schema": ("study: hem.study/9\n", GOOD_STUDY, "study", None),
    "misspelt key": ("study: hem.study/1\n", GOOD_STUDY.replace("variables:", "variabls:"), "variabls", None),
    "bare range": ("study: hem.study/1\n", GOOD_STUDY.replace('"350:450 N/mm"', '"350:450"'), "rubber.Kr", None),
    "wrong unit": ("study: hem.study/1\n", GOOD_STUDY.replace("N/mm", "mm"), "rubber.Kr", None),
    "bare number variable": ("study: hem.study/1\n", GOOD_STUDY.replace('"350:450 N/mm"', "400"), "rubber.Kr", None),
    "inverted range": ("study: hem.study/1\n", GOOD_STUDY.replace("350:450", "450:350"), "rubber.Kr", None),
    "empty range": ("study: hem.study/1\n", GOOD_STUDY.replace("350:450", "400:400"), "rubber.Kr", None),
    "nan range": ("study: hem.study/1\n", GOOD_STUDY.replace("350:450", "nan:450"), "rubber.Kr", None),
    "empty variables": ("study: hem.study/1\n", GOOD_STUDY.replace('  rubber.Kr: "350:450 N/mm"\n', "  {}\n"), "variables", None),
    "null variables": ("study: hem.study/1\n", GOOD_STUDY.replace('variables:\n  rubber.Kr: "350:450 N/mm"\n', "variables:\n"), "variables", None),
    "unknown parameter": ("study: hem.study/1\n", GOOD_STUDY.replace("rubber.Kr", "rubber.Kx"), "rubber.Kx", None),
    "hex points": ("study: hem.study/1\n", GOOD_STUDY.replace("points: 6", "points: 0x6"), "points", None),
    "yes points": ("study: hem.study/1\n", GOOD_STUDY.replace("points: 6", "points: yes"), "points", None),
    "float points": ("study: hem.study/1\n", GOOD_STUDY.replace("points: 6", "points: 6.5"), "points", None),
    "bare amplitude": ("study: hem.study/1\n", GOOD_STUDY.replace("amplitude: 1mm", "amplitude: 1"), "amplitude", None),
    "amplitude in Hz": ("study: hem.study/1\n", GOOD_STUDY.replace("amplitude: 1mm", "amplitude: 1Hz"), "amplitude", None),
    "inverted sweep": ("study: hem.study/1\n", GOOD_STUDY.replace('"1:50"', '"50:1"'), "freq", None),
    "no sweeps": ("study: hem.study/1\n", GOOD_STUDY.replace('sweeps:\n  - {freq: "1:50", points: 6, amplitude: 1mm, linear: true}\n', "sweeps: []\n"), "sweeps", None),
    "huge sweep": ("study: hem.study/1\n", GOOD_STUDY.replace("points: 6", "points: 1000000000"), "points", None),
    "huge design": ("study: hem.study/1\n", GOOD_STUDY.replace("n: 3", "n: 1000000000"), "n", None),
    "zero design": ("study: hem.study/1\n", GOOD_STUDY.replace("n: 3", "n: 0"), "n", None),
    "negative design": ("study: hem.study/1\n", GOOD_STUDY.replace("n: 3", "n: -4"), "n", None),
    "fractional design": ("study: hem.study/1\n", GOOD_STUDY.replace("n: 3", "n: 2.5"), "n", None),
    "unknown method": ("study: hem.study/1\n", GOOD_STUDY.replace("lhs", "monte-carlo"), "method", None),
    "key the method ignores": ("study: hem.study/1\n", GOOD_STUDY.replace("seed: 2", "seed: 2, generations: 3"), "generations", None),
    "duplicate key": ("study: hem.study/1\n", GOOD_STUDY + "design: {method: lhs, n: 4, seed: 1}\n", "design", None),
    "response outside every sweep": ("study: hem.study/1\n", GOOD_STUDY + "responses: {kd_at: [100Hz]}\n", "kd_at", None),
    "response without number": ("study: hem.study/1\n", GOOD_STUDY + "responses: {kd_at: [Hz]}\n", "kd_at", None),
    "missing spec": ("study: hem.study/1\n", GOOD_STUDY + "spec: nowhere.yaml\n", "nowhere.yaml", "not found"),
    "dask scheduler garbage": ("study: hem.study/1\n", GOOD_STUDY + "dask: {scheduler: 'not an address'}\n", "scheduler", None),
    "dask unknown key": ("study: hem.study/1\n", GOOD_STUDY + "dask: {workerz: 2}\n", "workerz", None),
    "dask negative workers": ("study: hem.study/1\n", GOOD_STUDY + "dask: {workers: -2}\n", "workers", None),
}


@pytest.mark.parametrize("case", STUDY_FILES, ids=list(STUDY_FILES))
def test_a_bad_study_file_is_refused_where_it_is_wrong(here, run, case):
    head, body, key, what = STUDY_FILES[case]
    path = study_file(here, body, head=head)
    r = refused(run, here, ["study", path, "--out", here / "o", "--executor", "serial", "--no-plots"], what=what)
    first = r.stderr.splitlines()[0]
    assert key in first or re.search(r"study\.yaml:\d+: ", first), r.stderr  # the key, or the file and line
    assert not (here / "o").exists()


BASES = {
    "sexagesimal value": lambda here: (here / "mount.yaml").write_text(
        (here / "mount.yaml").read_text().replace("Kr: {value: ", "Kr: {value: 6:46:00, was: ", 1)),
    "missing file": lambda here: (here / "mount.yaml").unlink(),
    "a folder": lambda here: ((here / "mount.yaml").unlink(), (here / "mount.yaml").mkdir()),
    "empty file": lambda here: (here / "mount.yaml").write_text(""),
    "garbage bytes": lambda here: (here / "mount.yaml").write_bytes(b"\xff\xfe\x00garbage\x81"),
    "the study itself": None,
}


@pytest.mark.parametrize("case", BASES, ids=list(BASES))
def test_a_bad_base_is_refused(here, run, case):
    if BASES[case] is None:
        path = study_file(here, GOOD_STUDY, base="study.yaml")
    else:
        BASES[case](here)
        path = study_file(here, GOOD_STUDY)
    refused(run, here, ["study", path, "--out", here / "o", "--executor", "serial", "--no-plots"])
    assert not (here / "o").exists()


PIPELINE_BASES = {
    "a step's file missing": ("spring_fd.csv", "missing_fd.csv", "missing_fd.csv"),
    "an unknown step": ("  - chamber:", "  - chamberz:", "chamberz"),
    "a step option in a wrong unit": ("loss-angle: 4deg", "loss-angle: 4mm", "loss-angle"),
    "a step option negative": ("factor: 1.4", "factor: -1.4", "factor"),
    "a step option unknown": ("factor: 1.4", "factr: 1.4", "factr"),
}


@pytest.mark.parametrize("case", PIPELINE_BASES, ids=list(PIPELINE_BASES))
def test_a_base_pipeline_with_a_broken_step_is_one_error_line(here, run, case):
    old, new, what = PIPELINE_BASES[case]
    text = (here / "pipeline.yaml").read_text()
    assert old in text
    (here / "pipeline.yaml").write_text(text.replace(old, new, 1))
    path = study_file(here, GOOD_STUDY, base="pipeline.yaml")
    r = refused(run, here, ["study", path, "--out", here / "o", "--executor", "serial", "--no-plots"])
    assert what in r.stderr, r.stderr
    # what the pipeline's steps made is kept aside, as hem pipeline keeps it; no study output
    assert {p.name for p in (here / "o").iterdir()} <= {"base.partial", ".hem-study.lock"}


def _someone_elses(here):
    (here / "o").mkdir()
    (here / "o" / "thesis.tex").write_text("years of work\n")
    return here / "o"


def _symlink_to_folder(here):
    (here / "elsewhere").mkdir()
    (here / "elsewhere" / "notes.txt").write_text("keep\n")
    (here / "o").symlink_to(here / "elsewhere")
    return here / "o"


def _symlink_to_base(here):
    (here / "o").symlink_to(here / "mount.yaml")
    return here / "o"


OUTS = {
    "the study file": lambda here: here / "study.yaml",
    "the base": lambda here: here / "mount.yaml",
    "a regular file": lambda here: here / "sweep.csv",
    "the folder of the inputs": lambda here: here,
    "someone else's folder": _someone_elses,
    "a link to a folder": _symlink_to_folder,
    "a link to the base": _symlink_to_base,
    "a dangling link": lambda here: ((here / "o").symlink_to(here / "nowhere"), here / "o")[1],
}


@pytest.mark.parametrize("case", OUTS, ids=list(OUTS))
def test_study_out_onto_something_that_is_not_a_study_folder_is_refused(here, run, case):
    path = study_file(here, GOOD_STUDY)
    out = OUTS[case](here)
    links = {p: os.readlink(p) for p in here.rglob("*") if p.is_symlink()}
    r = refused(run, here, ["study", path, "--out", out, "--executor", "serial", "--no-plots"])
    assert r.stderr.startswith((f"hem: error: --out: ", f"hem: error: {out}: ")), r.stderr
    assert {p: os.readlink(p) for p in here.rglob("*") if p.is_symlink()} == links
    assert not (here / "nowhere").exists()


EXECUTORS = {
    "unknown executor": (["--executor", "threads"], 2),
    "zero workers": (["--executor", "pool", "--workers", "0"], 3),
    "negative workers": (["--executor", "pool", "--workers", "-3"], 3),
    "huge workers": (["--executor", "pool", "--workers", "100000"], 3),
    "scheduler with serial": (["--executor", "serial", "--scheduler", "tcp://127.0.0.1:1"], 3),
    "scheduler with pool": (["--executor", "pool", "--scheduler", "tcp://127.0.0.1:1"], 3),
    "workers with serial": (["--executor", "serial", "--workers", "2"], 3),
    "workers with a scheduler": (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], 3),
    "scheduler garbage": (["--executor", "dask", "--scheduler", "nonsense://"], 3),
}


@pytest.mark.parametrize("case", EXECUTORS, ids=list(EXECUTORS))
def test_executor_options_that_mean_nothing_are_refused(here, run, case):
    options, code = EXECUTORS[case]
    path = study_file(here, GOOD_STUDY)
    refused(run, here, ["study", path, "--out", here / "o", "--no-plots", *options], expect=code)
    assert not (here / "o").exists()


# ------------------------------------------------------------------ hem study: the journal


def _results(folder):
    return pd.read_csv(folder / "results.csv", dtype={"error": str}).drop(columns=["time [s]"])


JOURNAL_DAMAGE = {
    "garbage bytes appended": lambda lines: lines + [b"\xff\xfe\x00\x81 garbage"],
    "a row cut in half": lambda lines: lines[:-1] + [lines[-1][: len(lines[-1]) // 2]],
    "a row without key": lambda lines: lines[:-1] + [lines[-1].replace(b'"key"', b'"kee"')],
    "a response edited": lambda lines: lines[:-1] + [lines[-1].replace(b'"ok"', b'"ok", "x": 1', 1)
                                                     if b'"ok"' in lines[-1] else lines[-1][:-2] + b"9}"],
    "an empty line and a bare list": lambda lines: lines + [b"", b"[1, 2, 3]", b"null"],
}


@pytest.fixture(scope="module")
def finished(made, tmp_path_factory):
    """A finished linear study and its results, to damage copies of."""
    from typer.testing import CliRunner

    from hem_cli.cli import app

    folder = tmp_path_factory.mktemp("finished")
    shutil.copy(made / "mount.yaml", folder / "mount.yaml")
    path = study_file(folder, GOOD_STUDY)
    r = CliRunner().invoke(app, ["study", str(path), "--out", str(folder / "o"), "--executor", "serial", "--no-plots"])
    assert r.exit_code == 0, r.stderr
    return folder, _results(folder / "o")


@pytest.mark.parametrize("case", JOURNAL_DAMAGE, ids=list(JOURNAL_DAMAGE))
def test_a_damaged_journal_is_not_trusted_and_the_study_completes(finished, tmp_path, run, case, monkeypatch):
    source, expected = finished
    shutil.copytree(source, tmp_path / "s", symlinks=True)
    here = tmp_path / "s"
    monkeypatch.chdir(here)
    journal = here / "o" / "journal.jsonl"
    journal.write_bytes(b"\n".join(JOURNAL_DAMAGE[case](journal.read_bytes().rstrip(b"\n").split(b"\n"))) + b"\n")
    inputs = {p: digest(p) for p in (here / "study.yaml", here / "mount.yaml")}
    r = run(["study", here / "study.yaml", "--out", here / "o", "--executor", "serial", "--no-plots"])
    assert r.exit_code == 0 and "internal error" not in r.stderr, r.stderr
    assert all(line.startswith(("hem", "hint:", " ")) for line in r.stderr.strip().splitlines()), r.stderr
    pd.testing.assert_frame_equal(_results(here / "o"), expected)
    assert {p: digest(p) for p in inputs} == inputs


def test_two_runs_at_once_and_a_kill_9_then_resume_give_the_fresh_result(made, tmp_path, run):
    """A second run into a folder a live run holds is refused (the first is stopped with SIGSTOP
    while it holds the folder, so the race is decided); the first, killed with SIGKILL while it
    runs variants, resumes to the table of an uninterrupted run."""
    shutil.copy(made / "mount.yaml", tmp_path / "mount.yaml")
    body = GOOD_STUDY.replace("n: 3", "n: 40").replace("points: 6", "points: 200")
    path = study_file(tmp_path, body)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    command = [*HEM, "study", str(path), "--out", str(tmp_path / "o"), "--executor", "serial", "--no-plots"]
    first = subprocess.Popen(command, env=env, stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
    journal = tmp_path / "o" / "journal.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (journal.exists() and len(journal.read_bytes().splitlines()) >= 4):
        time.sleep(0.02)
    first.send_signal(signal.SIGSTOP)
    try:
        assert first.poll() is None, "the first run ended before it was stopped"
        before = snapshot(tmp_path)
        second = run(command[3:])
        assert_refused(second.exit_code, second.stderr, 3)
        assert_untouched(before)
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    inputs = {p: digest(p) for p in (path, tmp_path / "mount.yaml")}
    r = run(command[3:])
    assert r.exit_code == 0 and "from the journal" in r.stderr, r.stderr
    assert " 0 from the journal" not in r.stderr, r.stderr
    resumed = _results(tmp_path / "o")
    shutil.rmtree(tmp_path / "o")
    r = run(command[3:])
    assert r.exit_code == 0, r.stderr
    pd.testing.assert_frame_equal(resumed, _results(tmp_path / "o"))
    assert {p: digest(p) for p in inputs} == inputs


def test_an_unquoted_range_is_read_as_the_range_it_looks_like(here, run):
    """YAML 1.1 would read `freq: 1:50` as the sexagesimal number 110; hem reads YAML 1.2."""
    path = study_file(here, GOOD_STUDY.replace('"1:50"', "1:50"))
    r = run(["study", path, "--out", here / "o", "--executor", "serial", "--no-plots"])
    assert r.exit_code == 0, r.stderr
    curves = pd.read_parquet(here / "o" / "curves.parquet")
    column = next(c for c in curves.columns if c.startswith("frequency"))
    assert sorted(set(curves[column].round(9))) == pytest.approx(list(__import__("numpy").geomspace(1, 50, 6)))


# ------------------------------------------------------------------ hem export


def _link_to_mount(here):
    (here / "link.csv").symlink_to(here / "mount.yaml")
    return "link.csv"


EXPORTS = {
    # table: the grid
    "table zero amplitude": (["table", "mount.yaml", "--freq", "5,10", "--amplitude", "0mm"], "--amplitude"),
    "table negative amplitude": (["table", "mount.yaml", "--freq", "5,10", "--amplitude", "-1mm"], "--amplitude"),
    "table nan amplitude": (["table", "mount.yaml", "--freq", "5,10", "--amplitude", "nan mm"], "--amplitude"),
    "table inf amplitude": (["table", "mount.yaml", "--freq", "5,10", "--amplitude", "inf mm"], "--amplitude"),
    "table 1e999 amplitude": (["table", "mount.yaml", "--freq", "5,10", "--amplitude", "1e999mm"], "--amplitude"),
    "table bare amplitude": (["table", "mount.yaml", "--freq", "5,10", "--amplitude", "1"], "--amplitude"),
    "table amplitude in Hz": (["table", "mount.yaml", "--freq", "5,10", "--amplitude", "1Hz"], "--amplitude"),
    "table inverted amplitudes": (["table", "mount.yaml", "--freq", "5,10", "--amplitude", "2:0.05mm"], "--amplitude"),
    "table zero amplitude points": (["table", "mount.yaml", "--freq", "5,10", "--amplitude-points", "0"], "--amplitude-points"),
    "table zero frequency": (["table", "mount.yaml", "--freq", "0,10", "--amplitude", "1mm"], "--freq"),
    "table nan frequency": (["table", "mount.yaml", "--freq", "nan", "--amplitude", "1mm"], "--freq"),
    "table trailing comma": (["table", "mount.yaml", "--freq", "10,20,", "--amplitude", "1mm"], "--freq"),
    "table frequency in mm": (["table", "mount.yaml", "--freq", "10mm", "--amplitude", "1mm"], "--freq"),
    "table inverted band": (["table", "mount.yaml", "--freq", "200:1", "--amplitude", "1mm"], "--freq"),
    "table zero points": (["table", "mount.yaml", "--freq", "1:200", "--points", "0", "--amplitude", "1mm"], "--points"),
    "table huge grid": (["table", "mount.yaml", "--points", "20000", "--amplitude-points", "20"], "--points"),
    # table: where it writes
    "table -o the set": (["table", "mount.yaml", "--freq", "5", "--amplitude", "1mm", "-o", "mount.yaml"], "-o"),
    "table -o a link to the set": (["table", "mount.yaml", "--freq", "5", "--amplitude", "1mm", "-o", _link_to_mount], "-o"),
    "table -o a folder": (["table", "mount.yaml", "--freq", "5", "--amplitude", "1mm", "-o", "."], "-o"),
    "table --json the set": (["table", "mount.yaml", "--freq", "5", "--amplitude", "1mm", "--json", "mount.yaml"], "--json"),
    "table --json is -o": (["table", "mount.yaml", "--freq", "5", "--amplitude", "1mm", "-o", "t.csv", "--json", "t.csv"], "--json"),
    "table --json a folder": (["table", "mount.yaml", "--freq", "5", "--amplitude", "1mm", "--json", "."], "--json"),
    "table a missing set": (["table", "nowhere.yaml", "--freq", "5", "--amplitude", "1mm"], "nowhere.yaml"),
    "table a CSV as set": (["table", "sweep.csv", "--freq", "5", "--amplitude", "1mm"], "sweep.csv"),
    # ss
    "ss zero band": (["ss", "viscous.yaml", "--amplitude", "1mm", "--band", "0:10"], "--band"),
    "ss single frequency": (["ss", "viscous.yaml", "--amplitude", "1mm", "--band", "10:10"], "--band"),
    "ss inverted band": (["ss", "viscous.yaml", "--amplitude", "1mm", "--band", "50:1"], "--band"),
    "ss 1e999 band": (["ss", "viscous.yaml", "--amplitude", "1mm", "--band", "1:1e999"], "--band"),
    "ss nan band": (["ss", "viscous.yaml", "--amplitude", "1mm", "--band", "nan:10"], "--band"),
    "ss band in mm": (["ss", "viscous.yaml", "--amplitude", "1mm", "--band", "1:10mm"], "--band"),
    "ss one frequency as band": (["ss", "viscous.yaml", "--amplitude", "1mm", "--band", "10"], "--band"),
    "ss too few points": (["ss", "viscous.yaml", "--amplitude", "1mm", "--points", "7"], "--points"),
    "ss too many points": (["ss", "viscous.yaml", "--amplitude", "1mm", "--points", "2001"], "--points"),
    "ss negative points": (["ss", "viscous.yaml", "--amplitude", "1mm", "--points", "-80"], "--points"),
    "ss bare amplitude": (["ss", "viscous.yaml", "--amplitude", "0.1"], "--amplitude"),
    "ss -o the set": (["ss", "viscous.yaml", "--amplitude", "1mm", "-o", "viscous.yaml"], "-o"),
    "ss -o a link to the set": (["ss", "mount.yaml", "--amplitude", "1mm", "-o", _link_to_mount], "-o"),
    "ss --mat is -o": (["ss", "viscous.yaml", "--amplitude", "1mm", "-o", "m.mat", "--mat", "m.mat"], "--mat"),
    "ss --mat the set": (["ss", "viscous.yaml", "--amplitude", "1mm", "--mat", "viscous.yaml"], "--mat"),
    "ss --mat a folder": (["ss", "viscous.yaml", "--amplitude", "1mm", "--mat", "."], "--mat"),
    "ss --mat not .mat": (["ss", "viscous.yaml", "--amplitude", "1mm", "--mat", "models.json"], "--mat"),
    # fmu
    "fmu not .fmu": (["fmu", "viscous.yaml", "-o", "mount.zip"], "-o"),
    "fmu -o the set": (["fmu", "viscous.yaml", "-o", "viscous.yaml"], "-o"),
    "fmu -o a folder": (["fmu", "viscous.yaml", "-o", "made.fmu"], "-o"),
    "fmu -o stdout": (["fmu", "viscous.yaml", "-o", "-"], "-o"),
    "fmu zero rtol": (["fmu", "viscous.yaml", "-o", "m.fmu", "--rtol", "0"], "--rtol"),
    "fmu nan rtol": (["fmu", "viscous.yaml", "-o", "m.fmu", "--rtol", "nan"], "--rtol"),
    "fmu inf rtol": (["fmu", "viscous.yaml", "-o", "m.fmu", "--rtol", "inf"], "--rtol"),
    "fmu damping frequency on viscous": (["fmu", "viscous.yaml", "-o", "m.fmu", "--damping-frequency", "10Hz"], "--damping-frequency"),
    "fmu zero damping frequency": (["fmu", "mount.yaml", "-o", "m.fmu", "--damping-frequency", "0Hz"], "--damping-frequency"),
    "fmu negative damping frequency": (["fmu", "mount.yaml", "-o", "m.fmu", "--damping-frequency", "-10"], "--damping-frequency"),
    "fmu damping frequency in mm": (["fmu", "mount.yaml", "-o", "m.fmu", "--damping-frequency", "10mm"], "--damping-frequency"),
    "fmu nan damping frequency": (["fmu", "mount.yaml", "-o", "m.fmu", "--damping-frequency", "nan"], "--damping-frequency"),
}


@pytest.mark.parametrize("case", EXPORTS, ids=list(EXPORTS))
def test_bad_export_options_and_outputs_are_refused(here, run, case):
    args, where = EXPORTS[case]
    if case == "fmu -o a folder":
        (here / "made.fmu").mkdir()
    args = [a(here) if callable(a) else a for a in args]
    refused(run, here, ["export", *args], where=where)
    assert not any(p.suffix in (".fmu", ".mat") or p.name in ("t.csv",) for p in here.iterdir() if p.is_file())


@pytest.mark.parametrize("cc", ["/bin/false", "/nonexistent/cc", "cc --no-such-flag-at-all"])
def test_a_failing_or_missing_compiler_is_bad_input_and_writes_no_fmu(here, run, cc, monkeypatch):
    monkeypatch.setenv("CC", cc)
    (here / "old.fmu").write_bytes(b"an FMU someone built before\n")
    r = refused(run, here, ["export", "fmu", "viscous.yaml", "-o", "old.fmu"])
    assert "CC" in r.stderr or "compiler" in r.stderr, r.stderr
    assert sorted(p.name for p in here.iterdir()) == sorted(p.name for p in here.iterdir() if not p.name.startswith("."))


def test_a_fifo_as_export_output_is_refused_at_once(here):
    """A FIFO without a reader: the run would block on open; it is refused before anything runs."""
    os.mkfifo(here / "pipe.csv")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([*HEM, "export", "table", "mount.yaml", "--freq", "5", "--amplitude", "1mm", "-o", "pipe.csv"],
                       cwd=here, env=env, capture_output=True, text=True, timeout=60)
    assert_refused(r.returncode, r.stderr, 3, where="-o")


def test_the_cavitation_model_in_a_table_is_flagged_where_it_cavitates(here, run):
    """The set's cavitation model reaches the table (its cavitation column), not only stderr."""
    r = run(["export", "table", "cavitating.yaml", "--freq", "8,10,12", "--amplitude", "2mm", "-o", "t.csv"])
    assert r.exit_code in (0, 4) and "internal error" not in r.stderr, r.stderr
    table = pd.read_csv(here / "t.csv", comment="#")
    assert "cavitation" in table.columns and len(table) == 3


# ------------------------------------------------------------------ the rig protocol

STEP = ["sweep", "viscous.yaml", "--freq", "5,10", "--amplitude", "1mm", "--protocol", "stepped"]
PROTOCOL_OPTIONS = {
    "zero dwell": (["--dwell", "0"], "--dwell"),
    "negative dwell": (["--dwell", "-20"], "--dwell"),
    "huge dwell": (["--dwell", "1000000000"], "--dwell"),
    "zero measure": (["--measure", "0"], "--measure"),
    "negative measure": (["--measure", "-5"], "--measure"),
    "measure beyond the dwell": (["--dwell", "10", "--measure", "11"], "--measure"),
    "huge measure": (["--measure", "1000000000"], "--measure"),
    "negative dwell time": (["--dwell-time", "-2s"], "--dwell-time"),
    "nan dwell time": (["--dwell-time", "nan s"], "--dwell-time"),
    "inf dwell time": (["--dwell-time", "inf s"], "--dwell-time"),
    "1e999 dwell time": (["--dwell-time", "1e999s"], "--dwell-time"),
    "huge dwell time": (["--dwell-time", "1e9s"], "--dwell-time"),
    "bare dwell time": (["--dwell-time", "2"], "--dwell-time"),
    "dwell time in mm": (["--dwell-time", "2mm"], "--dwell-time"),
    "start offset beyond the gap": (["--start-offset", "1.5"], "--start-offset"),
    "start offset below the gap": (["--start-offset", "-1.01"], "--start-offset"),
    "nan start offset": (["--start-offset", "nan"], "--start-offset"),
    "inf start offset": (["--start-offset", "inf"], "--start-offset"),
    "1e999 start offset": (["--start-offset", "1e999"], "--start-offset"),
}
USAGE = {
    "fractional dwell": (["--dwell", "2.5"], "--dwell"),
    "dwell with a unit": (["--dwell", "20cycles"], "--dwell"),
    "start offset with a unit": (["--start-offset", "0.5mm"], "--start-offset"),
    "sideways": (["--direction", "sideways"], "--direction"),
}


@pytest.mark.parametrize("command", ["sweep", "calibrate"])
@pytest.mark.parametrize("case", list(PROTOCOL_OPTIONS) + list(USAGE))
def test_bad_stepped_options_are_refused_as_typed(here, run, command, case):
    options, where = PROTOCOL_OPTIONS.get(case) or USAGE[case]
    if command == "sweep":
        args = [*STEP, *options]
    else:
        args = ["calibrate", "viscous.yaml", "--measured", "stepped.csv", "--free", "inertia_track.Ii",
                "--protocol", "stepped", *options, "-o", "cal.yaml"]
    refused(run, here, args, expect=2 if case in USAGE else 3, where=where)
    assert not (here / "cal.yaml").exists()


@pytest.mark.parametrize("option", [["--dwell", "20"], ["--measure", "5"], ["--start-offset", "0"],
                                    ["--direction", "down"], ["--dwell-time", "2s"]])
def test_a_stepped_option_without_the_stepped_protocol_is_refused(here, run, option):
    refused(run, here, ["sweep", "viscous.yaml", "--freq", "5", "--amplitude", "1mm", *option], where=option[0])


@pytest.mark.parametrize("offset", ["-1", "1"])
def test_the_start_offset_at_either_stop_runs(here, run, offset):
    r = run([*STEP, "--dwell", "4", "--measure", "2", "--start-offset", offset, "--format", "csv"])
    assert r.exit_code in (0, 4) and "internal error" not in r.stderr, r.stderr
    assert r.stdout.splitlines()[0].endswith(f"start_offset={offset}"), r.stdout[:300]


HEADERS = {
    "unknown protocol": ("# protocol: sweepy", "protocol 'sweepy'"),
    "dwell not a number": ("# protocol: stepped direction=up dwell=abc measure=5", "dwell=abc"),
    "zero dwell": ("# protocol: stepped dwell=0 measure=5", "0 is not a whole number"),
    "fractional dwell": ("# protocol: stepped dwell=2.5", "dwell=2.5"),
    "1e999 dwell": ("# protocol: stepped dwell=1e999", "dwell=1e999"),
    "measure beyond the dwell": ("# protocol: stepped dwell=10 measure=99", "measure 99"),
    "nan start offset": ("# protocol: stepped start_offset=nan", "nan"),
    "1e999 start offset": ("# protocol: stepped start_offset=1e999", "inf"),
    "start offset beyond the gap": ("# protocol: stepped start_offset=2", "2 is not a fraction"),
    "bare dwell time": ("# protocol: stepped dwell_time=5", "dwell_time"),
    "dwell time in mm": ("# protocol: stepped dwell_time=5mm", "mm"),
    "negative dwell time": ("# protocol: stepped dwell_time=-1s", "-1"),
    "sideways": ("# protocol: stepped direction=sideways", "sideways"),
    "unknown key": ("# protocol: stepped dwel=20", "dwel=20"),
    "key without value": ("# protocol: stepped dwell", "'dwell'"),
    "a key twice": ("# protocol: stepped dwell=20 dwell=5", "dwell"),
    "two protocol lines": ("# protocol: stepped dwell=20\n# protocol: stepped dwell=30", "protocol"),
}


def _with_header(here, name, header, source="stepped.csv"):
    lines = (here / source).read_text().splitlines()
    body = [line for line in lines if not line.startswith("# protocol:")]
    (here / name).write_text("\n".join([body[0], header, *body[1:]]) + "\n")
    return name


@pytest.mark.parametrize("case", HEADERS, ids=list(HEADERS))
def test_a_malformed_protocol_header_is_refused_at_its_line(here, run, case):
    header, what = HEADERS[case]
    name = _with_header(here, "m.csv", header)
    refused(run, here, ["calibrate", "viscous.yaml", "--measured", name, "--free", "inertia_track.Ii", "-o", "cal.yaml"],
            where=f"m.csv:{3 if case == 'two protocol lines' else 2}", what=what)
    assert not (here / "cal.yaml").exists()


def test_files_that_state_different_protocols_are_refused(here, run):
    settled = _with_header(here, "s.csv", "# protocol: settled", source="settled.csv")
    refused(run, here, ["calibrate", "viscous.yaml", "--measured", "stepped.csv", "--measured", settled,
                        "--free", "inertia_track.Ii", "-o", "cal.yaml"], what="different protocols")


@pytest.fixture(scope="module")
def stepped_csv(made, tmp_path_factory):
    """hem sweep --protocol stepped of the viscous set at the spec's frequencies, as a CSV."""
    from typer.testing import CliRunner

    from hem_cli.cli import app

    folder = tmp_path_factory.mktemp("stepped")
    out = folder / "stepped-sweep.csv"
    r = CliRunner().invoke(app, ["sweep", str(made / "viscous.yaml"), "--freq", "1,4,6,8,10,12,15,100",
                                 "--amplitude", "1mm", "--amplitude", "0.1mm", "--protocol", "stepped",
                                 "--dwell", "6", "--measure", "2", "-o", str(out)])
    assert r.exit_code in (0, 4), r.stderr
    return out


CHECK_EDITS = {
    "a row repeated": lambda lines: lines + [lines[-1]],
    "the protocol line malformed": lambda lines: ["# protocol: stepped dwell=zero", *lines[1:]],
    "a second protocol line": lambda lines: [lines[0], "# protocol: stepped dwell=50", *lines[1:]],
    "a K_dyn of nan": lambda lines: lines[:3] + [",".join(v if i != 4 else "nan" for i, v in enumerate(lines[3].split(",")))]
    + lines[4:],
    "a K_dyn without unit": lambda lines: [lines[0], lines[1].replace("K_dyn [N/mm]", "K_dyn"), *lines[2:]],
}


@pytest.mark.parametrize("case", CHECK_EDITS)
def test_hem_check_on_a_damaged_stepped_csv_is_refused(here, run, stepped_csv, case):
    lines = stepped_csv.read_text().splitlines()
    assert lines[0].startswith("# protocol: stepped")
    (here / "s.csv").write_text("\n".join(CHECK_EDITS[case](lines)) + "\n")
    refused(run, here, ["check", "s.csv", "--spec", "spec.yaml"], where="s.csv")


def test_hem_check_on_a_stepped_csv_reads_it_as_written(here, run, stepped_csv):
    shutil.copy(stepped_csv, here / "s.csv")
    before = snapshot(here)
    r = run(["check", "s.csv", "--spec", "spec.yaml", "--format", "json"])
    assert r.exit_code in (0, 4) and "internal error" not in r.stderr, r.stderr
    assert_untouched(before)


def test_executor_serial_runs_here_though_the_study_names_a_scheduler(here, run):
    """--executor serial means this process: the study's dask: block is for the dask executor (it
    was used anyway, a 30 s wait for an unreachable scheduler and then an error)."""
    path = study_file(here, GOOD_STUDY + "dask: {scheduler: 'tcp://127.0.0.1:1'}\n")
    before = snapshot(here)
    r = run(["study", path, "--out", here / "o", "--executor", "serial", "--no-plots"])
    assert r.exit_code == 0 and "1 serial worker" in r.stderr, r.stderr
    assert_untouched(before)
    assert len(_results(here / "o")) == 3
