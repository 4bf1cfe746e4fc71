"""A reader that quits early (issue 27): `hem ... | head -1`, `hem ... 2>&1 | grep -m1 .`.

Every command, each in its cheapest invocation, runs once with ordinary streams (the reference)
and then with stdout, stderr, or both (2>&1) going into a real pipe whose reader goes away: at
once, or after the first line. The command must run on as if nothing happened: the same exit
code, and every file it names (-o, --plot, --junit, --json, a pipeline's or a study's --out)
byte-identical to the reference's. The in-process runs use real kernel pipes (os.pipe; the
writes after the reader closed its end fail with EPIPE, as under a shell); a few runs of the
user's own shell lines (subprocess, `| head -1`) hold the same for the real file descriptors.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys

import pytest

from conftest import DATA, ROOT, digest

MOUNT = ROOT / "configs" / "shangguan2006.yaml"  # complete, viscous rubber: sweeps run on it
STUDY_MOUNT = ROOT / "tests" / "fixtures" / "study-mount.yaml"

PIPELINE = f"""\
pipeline: hem.pipeline/1
params: {MOUNT}
steps:
  - stiffness: {{fd: {DATA / 'spring_fd.csv'}, loss-angle: 4deg, at-frequency: 10Hz, damping: viscous}}
sweeps:
  - {{freq: "5,10", amplitude: 1mm}}
"""

STUDY = f"""\
study: hem.study/1
base: {STUDY_MOUNT}
sweeps:
  - {{freq: "1:50", points: 3, amplitude: 1mm, linear: true}}
variables: {{rubber.Kr: '350:450 N/mm'}}
design: {{method: lhs, n: 2, seed: 1}}
"""

SWEEP_CSV = "frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg],converged\n" \
            "10,1,300,20,true\n20,1,400,30,true\n"
SPEC = "spec: hem.spec/1\ntargets:\n  kd-10hz: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 1100 N/mm}\n"
MEASURED = "".join((DATA / "measured_sweep.csv").read_text().splitlines(keepends=True)[:8])  # 6 points

# Each command in a cheap invocation that names its files (in the working folder, so that a
# file that names another is the same in every run), and some that write their result to
# stdout; the files that a run must write completely. Every command but `fe preload`, whose
# cheapest run (two preloads, each an FE stiffness, P-V and piston run) takes 10 s or more; it
# reports and writes by the same paths as `fe chamber`.
CASES = {
    "fit-ogden": (["fit-ogden", "--uniaxial", DATA / "treloar1944_uniaxial.csv", "--terms", "1", "-o", "o.yaml"],
                  ["o.yaml"]),
    "stiffness": (["stiffness", DATA / "spring_fd.csv", "--params", MOUNT, "-o", "o.yaml", "--plot", "o.png"],
                  ["o.yaml", "o.png"]),
    "stiffness stdout": (["stiffness", DATA / "spring_fd.csv"], []),
    "chamber": (["chamber", "--pv", DATA / "chamber_pv.csv", "--piston", DATA / "chamber_piston.csv",
                 "-o", "o.yaml", "--format", "table"], ["o.yaml"]),
    "identify inertia-track": (["identify", "inertia-track", DATA / "track_level1.csv", DATA / "track_level2.csv",
                                "--params", MOUNT, "-o", "o.yaml"], ["o.yaml"]),
    "identify decoupler": (["identify", "decoupler", DATA / "decoupler_level1.csv", DATA / "decoupler_level2.csv",
                            "--params", MOUNT, "-o", "o.yaml"], ["o.yaml"]),
    "sweep": (["sweep", MOUNT, "--freq", "5,10", "--amplitude", "1mm", "-o", "s.csv"], ["s.csv"]),
    "sweep stdout table": (["sweep", MOUNT, "--freq", "5,10", "--amplitude", "1mm", "--format", "table"], []),
    "simulate": (["simulate", MOUNT, "--freq", "10", "--amplitude", "1mm", "--cycles", "1", "-o", "t.csv"],
                 ["t.csv"]),
    "calibrate": (["calibrate", MOUNT, "--measured", "measured.csv", "--free", "Ii", "--linear", "--max-nfev", "2",
                   "-o", "cal.yaml", "--format", "table"], ["cal.yaml"]),
    "check": (["check", "sweep.csv", "--spec", "spec.yaml", "--junit", "j.xml"], ["j.xml"]),
    "params show": (["params", "show", MOUNT], []),
    "params diff": (["params", "diff", MOUNT, STUDY_MOUNT], []),
    "params validate": (["params", "validate", MOUNT], []),
    "export table": (["export", "table", MOUNT, "--freq", "5,10", "--amplitude", "1mm", "-o", "t.csv",
                      "--json", "t.json"], ["t.csv", "t.json"]),
    "export ss": (["export", "ss", MOUNT, "--amplitude", "1mm", "--band", "2:50", "--points", "8",
                   "-o", "ss.json"], ["ss.json"]),
    "export fmu": (["export", "fmu", MOUNT, "-o", "m.fmu"], ["m.fmu"]),
    "fe stiffness": (["fe", "stiffness", ROOT / "configs" / "example-spring.yaml", "--mesh", "coarse", "--steps", "2",
                      "--stroke", "4mm", "--params", STUDY_MOUNT, "-o", "o.yaml"], ["o.yaml"]),
    "fe chamber": (["fe", "chamber", ROOT / "configs" / "example-spring.yaml", "--mesh", "coarse", "--steps", "4",
                    "--pressure-steps", "2", "--stroke", "4mm", "--params", STUDY_MOUNT, "-o", "o.yaml"], ["o.yaml"]),
    "fe track": (["fe", "track", ROOT / "configs" / "example-track.yaml", "--params", STUDY_MOUNT, "--mesh", "coarse",
                  "--at", "10Hz", "--impedance", "z.csv", "--points", "3", "-o", "o.yaml"], ["o.yaml", "z.csv"]),
    "fe decoupler": (["fe", "decoupler", ROOT / "configs" / "example-decoupler.yaml", "--params", STUDY_MOUNT, "-o", "o.yaml"],
                     ["o.yaml"]),
    "pipeline": (["pipeline", "pipe.yaml", "--out", "out", "--no-plots"],
                 ["out/mount.yaml", "out/sweep-1.csv", "out/amplitude.csv", "out/report.md"]),
    "study": (["study", "study.yaml", "--out", "st", "--executor", "serial", "--no-plots"],
              ["st/results.csv", "st/report.md"]),
    "help": (["sweep", "--help"], []),
}


class QuittingReader(io.RawIOBase):
    """The write end of a real pipe whose reader reads `lines` lines, then quits (closes its end):
    from then on every write fails with EPIPE, as `| head -LINES` does to a writer."""

    def __init__(self, lines: int):
        self.r, self.w = os.pipe()
        self.lines, self.seen = lines, b""
        if lines == 0:
            self._quit()

    def _quit(self):
        os.close(self.r)
        self.r = None

    def writable(self):
        return True

    def fileno(self):
        return self.w

    def isatty(self):
        return False

    def write(self, data):
        data = bytes(data)
        for i in range(0, len(data), 4096):  # drained as it comes: never blocks on a full pipe
            chunk = data[i:i + 4096]
            os.write(self.w, chunk)
            if self.r is not None:
                self.seen += os.read(self.r, len(chunk))
                if self.seen.count(b"\n") >= self.lines:
                    self._quit()
        return len(data)

    def close(self):
        if self.r is not None:
            self._quit()
        os.close(self.w)
        super().close()


def _text(raw):
    return io.TextIOWrapper(io.BufferedWriter(raw), encoding="utf-8", line_buffering=True)


def _hem(args, stdout, stderr, cwd) -> int:
    """hem ARGS in this process with these streams (stdin empty) in the folder `cwd`, as `hem` from
    a shell; its exit code."""
    from hem_cli.cli import app
    from hem_cli.cli.common import State

    saved, here = (sys.stdin, sys.stdout, sys.stderr), os.getcwd()
    sys.stdin, sys.stdout, sys.stderr = io.StringIO(""), stdout, stderr  # stdin: < /dev/null
    State.debug = False
    os.chdir(cwd)
    try:
        app([str(a) for a in args], prog_name="hem")
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 0
    finally:
        sys.stdin, sys.stdout, sys.stderr = saved
        os.chdir(here)
    return 0


def _setup(folder):
    (folder / "pipe.yaml").write_text(PIPELINE)
    (folder / "study.yaml").write_text(STUDY)
    (folder / "sweep.csv").write_text(SWEEP_CSV)
    (folder / "measured.csv").write_text(MEASURED)
    (folder / "spec.yaml").write_text(SPEC)


def _files(folder, names):
    return {n: _content(folder / n) for n in names}


def _content(path):
    """A file's digest; a study's times (its results' `time [s]` column, the seconds in its
    report) left out, as they differ from run to run."""
    if path.parent.name != "st":
        return digest(path)
    text = path.read_text()
    if path.name == "results.csv":
        rows = [line.split(",") for line in text.splitlines()]
        k = rows[0].index("time [s]")
        return [row[:k] + row[k + 1:] for row in rows]
    return _untimed(text)


def _untimed(text: str) -> str:
    return re.sub(r"[\d.]+(e-?\d+)? s\b", "# s", text)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The exit code and files of each case's ordinary run."""
    cache = {}

    def get(case):
        if case not in cache:
            args, files = CASES[case]
            folder = tmp_path_factory.mktemp("reference")
            _setup(folder)
            out, err = io.StringIO(), io.StringIO()
            rc = _hem(args, out, err, folder)
            assert rc in (0, 4), err.getvalue()
            assert not files or all((folder / n).is_file() for n in files), err.getvalue()
            cache[case] = rc, _files(folder, files), out.getvalue(), err.getvalue()
        return cache[case]

    return get


def _broken_run(case, tmp_path, streams: str, lines: int):
    """Run a case with `streams` (stdout, stderr, both) into a pipe whose reader quits after `lines`."""
    args, files = CASES[case]
    _setup(tmp_path)
    raw = QuittingReader(lines)
    pipe = _text(raw)
    other = io.StringIO()
    stdout = pipe if streams in ("stdout", "both") else other
    stderr = (_text(raw) if streams == "both" else pipe) if streams in ("stderr", "both") else other
    try:
        rc = _hem(args, stdout, stderr, tmp_path)
    finally:
        for stream in {id(stdout): stdout, id(stderr): stderr}.values():
            if stream is not other:
                try:
                    stream.flush()
                except OSError:
                    pass
        raw.close()
    return rc, _files(tmp_path, [n for n in files if (tmp_path / n).exists()]), other.getvalue()


@pytest.mark.parametrize("case", list(CASES))
def test_a_reader_that_quits_at_once(case, tmp_path, reference):
    """stdout and stderr both into a pipe nobody reads (`hem ... 2>&1 | true`)."""
    rc, files, ref_out, ref_err = reference(case)
    got_rc, got_files, _ = _broken_run(case, tmp_path, "both", 0)
    assert got_rc == rc
    assert got_files == files


@pytest.mark.parametrize("streams", ["stdout", "stderr", "both"])
@pytest.mark.parametrize("case", ["stiffness", "sweep stdout table", "pipeline", "study"])
def test_a_reader_that_quits_after_the_first_line(case, streams, tmp_path, reference):
    """`| head -1` on stdout, on stderr (`2>&1 >/dev/null`-like), or on both (`2>&1 | head -1`)."""
    rc, files, ref_out, ref_err = reference(case)
    got_rc, got_files, other = _broken_run(case, tmp_path, streams, 1)
    assert got_rc == rc
    assert got_files == files
    if streams == "stdout":  # the stream that stayed is whole
        assert _untimed(other) == _untimed(ref_err)
    elif streams == "stderr":
        assert other == ref_out


# ------------------------------------------------------------------ the user's shell lines


def _shell(line: str, cwd) -> tuple[int, str]:
    """`line` under bash, hem being this tree's: the exit code of its first command, its stdout."""
    hem = f"{sys.executable} -m hem_cli"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(["bash", "-c", line.replace("hem ", f"{hem} ", 1) + "; exit ${PIPESTATUS[0]}"],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    return proc.returncode, proc.stdout


def test_calibrate_into_grep_m1_writes_its_set(tmp_path, reference):
    """`hem calibrate ... -o cal.yaml 2>&1 | grep -m1 .` exited 1 and wrote no cal.yaml (rich's
    Console exits 1 on a broken pipe)."""
    rc, files, _, _ = reference("calibrate")
    _setup(tmp_path)
    args = " ".join(str(a) for a in CASES["calibrate"][0] if a not in ("--format", "table"))
    got, shown = _shell(f"hem {args} 2>&1 | grep -m1 .", tmp_path)
    assert got == rc and shown.count("\n") == 1
    assert _files(tmp_path, ["cal.yaml"]) == files


def test_pipeline_into_head_1_swaps_its_folder_in(tmp_path, reference):
    """`hem pipeline ... --out o --no-plots 2>&1 | head -1` exited 0 leaving only o.partial/."""
    rc, files, _, _ = reference("pipeline")
    _setup(tmp_path)
    got, shown = _shell("hem pipeline pipe.yaml --out out --no-plots 2>&1 | head -1", tmp_path)
    assert got == rc == 0 and shown.startswith("hem pipeline: [1/")
    assert _files(tmp_path, CASES["pipeline"][1]) == files
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("out")) == ["out"]
