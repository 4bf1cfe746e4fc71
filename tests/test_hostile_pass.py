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
    config = config.replace("example-mount-base.yaml", str(ROOT / "configs" / "example-mount-base.yaml"))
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
    """A second run into a folder a live run holds is refused; the first, killed with SIGKILL at a
    moment it is running variants, resumes to the table of an uninterrupted run."""
    shutil.copy(made / "mount.yaml", tmp_path / "mount.yaml")
    body = GOOD_STUDY.replace("n: 3", "n: 40").replace("points: 6", "points: 200")
    path = study_file(tmp_path, body)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    command = [*HEM, "study", str(path), "--out", str(tmp_path / "o"), "--executor", "serial", "--no-plots"]
    first = subprocess.Popen(command, env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL)
    journal = tmp_path / "o.partial" / "journal.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (journal.exists() and len(journal.read_bytes().splitlines()) >= 3):
        time.sleep(0.05)
    before = {p: digest(p) for p in (path, tmp_path / "mount.yaml")}
    second = subprocess.run(command, env=env, capture_output=True, text=True, timeout=60)
    alive = first.poll() is None
    first.send_signal(signal.SIGKILL)
    first.wait()
    if alive:
        assert_refused(second.returncode, second.stderr, 3, where="o")
    r = run(command[3:])
    assert r.exit_code == 0, r.stderr
    resumed = _results(tmp_path / "o")
    shutil.rmtree(tmp_path / "o")
    r = run(command[3:])
    assert r.exit_code == 0, r.stderr
    pd.testing.assert_frame_equal(resumed, _results(tmp_path / "o"))
    assert {p: digest(p) for p in before} == before


def test_an_unquoted_range_is_read_as_the_range_it_looks_like(here, run):
    """YAML 1.1 would read `freq: 1:50` as the sexagesimal number 110; hem reads YAML 1.2."""
    path = study_file(here, GOOD_STUDY.replace('"1:50"', "1:50"))
    r = run(["study", path, "--out", here / "o", "--executor", "serial", "--no-plots"])
    assert r.exit_code == 0, r.stderr
    curves = pd.read_parquet(here / "o" / "curves.parquet")
    column = next(c for c in curves.columns if c.startswith("frequency"))
    assert sorted(set(curves[column].round(9))) == pytest.approx(list(__import__("numpy").geomspace(1, 50, 6)))
