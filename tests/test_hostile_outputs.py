"""Hostile outputs and environments (issue 15, items 3, 4, 7, 8): an input is never overwritten,
output paths are checked before anything runs, every failure of the environment is one line
and exit 3, the pipeline's folder is only ever a complete run, Ctrl-C is exit 130, and usage
errors are one line too.

Grouped by class of problem; each test is named for the input it tries.
"""

from __future__ import annotations

import errno
import os
import shutil
import stat
import subprocess
import sys

import pytest

from conftest import DATA, ROOT, deadline, digest
from hem_cli.params import load_params

FD = DATA / "spring_fd.csv"
MOUNT = ROOT / "configs" / "shangguan2006.yaml"  # a complete set (the paper's viscous rubber): sweeps run on it
MEASURED = DATA / "measured_sweep.csv"


def _copy(src, dst):
    shutil.copy(src, dst)
    return dst


def _lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


def _errors(result) -> list[str]:
    """stderr lines that are errors (progress lines of hem pipeline left out)."""
    return [line for line in _lines(result.stderr) if not line.startswith("hem pipeline: [")]


def _refused(result, option: str, what: str):
    """Exit 3, one error line `hem: error: <option>: ...<what>...` and one hint, no traceback."""
    assert result.exit_code == 3, result.stderr
    first, *rest = _errors(result)
    assert first.startswith(f"hem: error: {option}: ") and what in first, first
    assert len(rest) <= 1 and all(line.startswith("hint: ") for line in rest), result.stderr
    assert "Traceback" not in result.stderr


def _no_temp_files(folder):
    return not [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


@pytest.fixture
def mount(tmp_path):
    return _copy(MOUNT, tmp_path / "mount.yaml")


@pytest.fixture
def fd(tmp_path):
    return _copy(FD, tmp_path / "spring_fd.csv")


# ------------------------------------------------------------------ an input is never an output


def test_stiffness_o_naming_its_csv(run, fd):
    before = digest(fd)
    _refused(run(["stiffness", fd, "-o", fd]), "-o", "is an input of this command (FD.csv)")
    assert digest(fd) == before


def test_sweep_o_naming_its_parameter_set(run, mount):
    before = digest(mount)
    _refused(run(["sweep", mount, "-o", mount, "--freq", "10"]), "-o", "is an input of this command (PARAMS)")
    assert digest(mount) == before


def test_sweep_long_out_naming_measured(run, mount, tmp_path):
    measured = _copy(MEASURED, tmp_path / "measured.csv")
    before = digest(measured)
    _refused(run(["sweep", mount, "--measured", measured, "--out", measured]), "--out", "(--measured)")
    assert digest(measured) == before


def test_calibrate_o_naming_measured(run, mount, tmp_path):
    measured = _copy(MEASURED, tmp_path / "measured.csv")
    before = digest(measured)
    _refused(run(["calibrate", mount, "--measured", measured, "--free", "Ii", "-o", measured]), "-o", "(--measured)")
    assert digest(measured) == before


def test_plot_naming_an_input(run, fd):
    before = digest(fd)
    _refused(run(["stiffness", fd, "--plot", fd]), "--plot", "(FD.csv)")
    assert digest(fd) == before


def test_plot_naming_the_params_set_that_o_updates(run, fd, mount):
    before = digest(mount)
    _refused(run(["stiffness", fd, "--params", mount, "-o", mount, "--plot", mount]), "--plot", "(--params)")
    assert digest(mount) == before


def test_o_naming_the_input_another_way(run, fd, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = digest(fd)
    _refused(run(["stiffness", "./spring_fd.csv", "-o", "spring_fd.csv"]), "-o", "(FD.csv)")
    os.mkdir("sub")
    _refused(run(["stiffness", "spring_fd.csv", "-o", "sub/../spring_fd.csv"]), "-o", "(FD.csv)")
    assert digest(fd) == before


def test_o_a_symlink_to_the_input(run, fd, tmp_path):
    link = tmp_path / "link.csv"
    link.symlink_to(fd)
    before = digest(fd)
    _refused(run(["stiffness", fd, "-o", link]), "-o", "(FD.csv)")
    _refused(run(["stiffness", link, "-o", fd]), "-o", "(FD.csv)")
    assert digest(fd) == before and link.is_symlink()


def test_o_a_hard_link_to_the_input(run, fd, tmp_path):
    hard = tmp_path / "hard.csv"
    os.link(fd, hard)
    before = digest(fd)
    _refused(run(["stiffness", fd, "-o", hard]), "-o", "(FD.csv)")
    assert digest(fd) == before


def test_fe_o_naming_its_geometry(run, tmp_path):
    geometry = _copy(ROOT / "configs" / "example-spring.yaml", tmp_path / "spring.yaml")
    before = digest(geometry)
    _refused(run(["fe", "stiffness", geometry, "-o", geometry]), "-o", "(GEOMETRY.yaml)")
    assert digest(geometry) == before


def test_sweep_o_naming_the_set_read_from_stdin(tmp_path):
    """`hem sweep - -o m.yaml < m.yaml`: stdin is the same file as the output."""
    mount = _copy(MOUNT, tmp_path / "mount.yaml")
    before = digest(mount)
    with open(mount) as stdin:
        proc = subprocess.run([sys.executable, "-m", "hem_cli", "sweep", "-", "--freq", "10", "-o", str(mount)],
                              stdin=stdin, capture_output=True, text=True, env=_env())
    assert proc.returncode == 3 and "hem: error: -o: " in proc.stderr and "(PARAMS)" in proc.stderr, proc.stderr
    assert digest(mount) == before


def test_two_outputs_naming_one_file(run, fd, tmp_path):
    both = tmp_path / "both.png"
    _refused(run(["stiffness", fd, "-o", both, "--plot", both]), "--plot", "is also the file of -o")
    assert not both.exists()


def test_params_o_same_file_updates_the_set_in_place(run, fd, existing_out):
    """The documented exception: a parameter-producing command updates --params in place."""
    result = run(["stiffness", fd, "--params", existing_out, "-o", existing_out])
    assert result.exit_code == 0, result.stderr
    pset = load_params(existing_out)
    assert pset.has("rubber.Ks") and pset.value("chamber.C1") == 1.6e-10


# ------------------------------------------------------------------ output paths, checked first


def test_plot_naming_a_folder(run, fd, tmp_path):
    _refused(run(["stiffness", fd, "--plot", tmp_path]), "--plot", "is a folder, not a file")


def test_o_naming_a_folder(run, fd, tmp_path):
    _refused(run(["stiffness", fd, "-o", tmp_path]), "-o", "is a folder, not a file")
    _refused(run(["sweep", MOUNT, "--freq", "10", "--out", tmp_path]), "--out", "is a folder, not a file")


def test_plot_in_a_missing_folder(run, fd, tmp_path):
    _refused(run(["stiffness", fd, "--plot", tmp_path / "nodir" / "x.png"]), "--plot", "does not exist")
    assert not (tmp_path / "nodir").exists()


def test_sweep_plot_in_a_missing_folder_fails_before_the_sweep_runs(run, tmp_path, monkeypatch):
    import hem_cli.core.sweep

    def never(*args, **kwargs):
        raise AssertionError("the sweep ran before its outputs were checked")

    monkeypatch.setattr(hem_cli.core.sweep, "sweep", never)
    csv = tmp_path / "sweep.csv"
    _refused(run(["sweep", MOUNT, "--points", "50", "-o", csv, "--plot", tmp_path / "nodir" / "x.png"]),
             "--plot", "does not exist")
    assert not csv.exists()


def test_sweep_plot_failing_leaves_no_csv(run, tmp_path, monkeypatch):
    """Order: check every output path, compute, then the plot, then the result."""
    import hem_cli.plots.sweep

    def full(result, path, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(hem_cli.plots.sweep, "plot_sweep", full)
    csv = tmp_path / "sweep.csv"
    result = run(["sweep", MOUNT, "--freq", "10", "-o", csv, "--plot", tmp_path / "s.png"])
    assert result.exit_code == 3 and not csv.exists()
    assert _errors(result)[0] == f"hem: error: {tmp_path / 's.png'}: no space left on device"


def test_plot_with_an_extension_matplotlib_cannot_write(run, fd, tmp_path):
    _refused(run(["stiffness", fd, "--plot", tmp_path / "x.docx"]), "--plot", "not an image format")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_o_in_a_read_only_folder(run, fd, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        _refused(run(["stiffness", fd, "-o", ro / "m.yaml"]), "-o", "is not writable")
    finally:
        ro.chmod(0o755)


def test_o_where_the_folder_refuses_the_write(run, fd, existing_out, monkeypatch):
    """A read-only folder (or file system) at the moment of writing: exit 3, old file intact."""
    import hem_cli.atomic_write

    def denied(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", "whatever.tmp")

    monkeypatch.setattr(hem_cli.atomic_write.tempfile, "mkstemp", denied)
    before = digest(existing_out)
    result = run(["stiffness", fd, "-o", existing_out])
    assert result.exit_code == 3
    assert _errors(result) == [f"hem: error: {existing_out}: permission denied",
                               "hint: check the permissions of the file and of its folder"]
    assert digest(existing_out) == before


@pytest.mark.parametrize("option", ["-o", "--plot"])
def test_full_disk_while_writing(run, fd, tmp_path, monkeypatch, option):
    import hem_cli.atomic_write

    def full(fd_):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(hem_cli.atomic_write.os, "fsync", full)
    target = tmp_path / ("old.yaml" if option == "-o" else "old.png")
    target.write_text("old contents")
    result = run(["stiffness", fd, option, target])
    assert result.exit_code == 3
    assert _errors(result) == [f"hem: error: {target}: no space left on device",
                               "hint: the disk is full: free some space and run again"]
    assert target.read_text() == "old contents" and _no_temp_files(tmp_path)


def test_killed_while_writing_the_plot_leaves_the_old_plot(run, fd, tmp_path, monkeypatch):
    """A kill just before the rename (here Ctrl-C): the old PNG is whole, no temp file is left."""
    import hem_cli.atomic_write

    def killed(src, dst):
        raise KeyboardInterrupt

    png = tmp_path / "plot.png"
    assert run(["stiffness", fd, "--plot", png, "-o", tmp_path / "m.yaml"]).exit_code == 0
    before = digest(png)
    monkeypatch.setattr(hem_cli.atomic_write.os, "replace", killed)
    result = run(["stiffness", fd, "--plot", png, "-o", tmp_path / "m.yaml"])
    assert result.exit_code == 130 and _errors(result) == ["hem: error: interrupted"]
    assert digest(png) == before and _no_temp_files(tmp_path)


# The devices are named through a link in tmp_path: code that renamed over its output would
# replace the link, not the device (as root it would replace /dev/full itself).


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_o_dev_full_is_written_not_replaced(run, fd, tmp_path):
    full = tmp_path / "full"
    full.symlink_to("/dev/full")
    result = run(["stiffness", fd, "-o", full])
    assert result.exit_code == 3 and _errors(result)[0] == f"hem: error: {full}: no space left on device"
    assert full.is_symlink() and stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_o_dev_null_is_written_not_replaced(run, fd, tmp_path):
    null = tmp_path / "null"
    null.symlink_to(os.devnull)
    result = run(["stiffness", fd, "-o", null, "--plot", tmp_path / "p.png"])
    assert result.exit_code == 0, result.stderr
    assert null.is_symlink() and stat.S_ISCHR(os.stat(os.devnull).st_mode)


# ------------------------------------------------------------------ the environment: exit 3, one line


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def _hem(*args, stdin=None, stdout=subprocess.DEVNULL, close=()):
    """Run hem in a child process (closed and full streams need real file descriptors)."""
    def preexec():
        for fd in close:
            os.close(fd)

    return subprocess.run([sys.executable, "-m", "hem_cli", *map(str, args)], stdin=stdin, stdout=stdout,
                          stderr=subprocess.PIPE, text=True, env=_env(), preexec_fn=preexec if close else None)


def test_closed_stdout(fd):
    proc = _hem("stiffness", fd, close=(1,))
    assert proc.returncode == 3
    assert _lines(proc.stderr)[0] == "hem: error: <stdout>: the stream is closed", proc.stderr


def test_closed_stdout_with_o_is_fine(fd, tmp_path):
    proc = _hem("stiffness", fd, "-o", tmp_path / "m.yaml", close=(1,))
    assert proc.returncode == 0, proc.stderr
    assert load_params(tmp_path / "m.yaml").has("rubber.Ks")


def test_closed_stdin_for_params_dash(fd):
    proc = _hem("stiffness", fd, "--params", "-", close=(0,))
    assert proc.returncode == 3
    assert _lines(proc.stderr)[0] == "hem: error: <stdin>: the stream is closed", proc.stderr


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_stdout_on_a_full_disk(fd):
    with open("/dev/full", "w") as full:
        proc = _hem("stiffness", fd, stdout=full)
    assert proc.returncode == 3
    assert _lines(proc.stderr) == ["hem: error: <stdout>: no space left on device",
                                   "hint: the disk is full: free some space and run again"]


@pytest.mark.parametrize("args", [["stiffness", "{dir}"], ["sweep", "{dir}"], ["stiffness", FD, "--params", "{dir}"],
                                  ["check", "{dir}", "--spec", ROOT / "configs" / "example-spec.yaml"]])
def test_a_folder_where_an_input_file_is_expected(run, tmp_path, args):
    result = run([str(a).format(dir=tmp_path) for a in args])
    assert result.exit_code == 3, result.stderr
    assert _errors(result)[0].startswith(f"hem: error: {tmp_path}")


def test_an_unreadable_input(run, mount, monkeypatch):
    """PermissionError reading the set (root reads anything, so it is raised here): exit 3."""
    import builtins

    from hem_cli import yamlio

    def denied(path, *args, **kwargs):
        if str(path) == str(mount):
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return builtins.open(path, *args, **kwargs)

    monkeypatch.setattr(yamlio, "open", denied, raising=False)
    result = run(["sweep", mount, "--freq", "10"])
    assert result.exit_code == 3
    assert _errors(result) == [f"hem: error: {mount}: permission denied",
                               "hint: check the permissions of the file and of its folder"]


def test_ctrl_c_in_a_command(run, fd, existing_out, monkeypatch):
    import hem_cli.core.stiffness

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(hem_cli.core.stiffness, "static_stiffness", interrupted)
    before = digest(existing_out)
    result = run(["stiffness", fd, "--params", existing_out, "-o", existing_out])
    assert result.exit_code == 130 and result.stderr == "hem: error: interrupted\n"
    assert digest(existing_out) == before


# ------------------------------------------------------------------ usage errors: one line, exit 2


@pytest.mark.parametrize("args, first, hint", [
    (["sweep"], "hem: error: PARAMS: missing argument", "hint: see hem sweep --help"),
    (["stiffness"], "hem: error: missing argument FD.csv (a force-displacement test), or --dynamic DYN.csv, or both",
     "hint: see hem stiffness --help"),
    (["calibrate", "m.yaml"], "hem: error: --measured: missing option", "hint: see hem calibrate --help"),
    (["sweep", "m.yaml", "--bogus"], "hem: error: --bogus: no such option", None),
    (["sweep", "m.yaml", "--mesured", "x.csv"], "hem: error: --mesured: no such option",
     "hint: did you mean --measure or --measured? (see hem sweep --help)"),
    (["sweep", "m.yaml", "--points", "abc"], "hem: error: --points: 'abc' is not a valid integer", None),
    (["sweep", "m.yaml", "--points=1e3"], "hem: error: --points: '1e3' is not a valid integer", None),
    (["stiffness", "fd.csv", "--factor", "abc"], "hem: error: --factor: 'abc' is not a valid number", None),
    (["sweep", "m.yaml", "--spacing", "cubic"], "hem: error: --spacing: 'cubic' is not one of 'log', 'linear'", None),
    (["sweep", "m.yaml", "--points"], "hem: error: --points: requires an argument", None),
    (["sweep", "m.yaml", "--linear=yes"], "hem: error: --linear: does not take a value", None),
    (["swep"], "hem: error: swep: no such command", "hint: did you mean 'sweep'? (see hem --help)"),
    (["identify", "track"], "hem: error: track: no such command", None),
    (["params", "show", "a.yaml", "b.yaml"], "hem: error: b.yaml: unexpected argument", "hint: see hem params show --help"),
])
def test_usage_error(run, args, first, hint):
    result = run(args)
    assert result.exit_code == 2
    lines = _lines(result.stderr)
    assert len(lines) == 2 and lines[0] == first, result.stderr
    assert lines[1].startswith("hint: ") and lines[1].endswith("--help)" if "(" in lines[1] else "--help")
    if hint:
        assert lines[1] == hint
    assert result.stdout == ""


def test_help_is_as_before(run):
    result = run(["sweep", "--help"])
    assert result.exit_code == 0 and "Usage: hem sweep" in result.stdout and "--amplitude" in result.stdout
    assert result.stderr == ""


# ------------------------------------------------------------------ pipeline folders


PIPELINE = """\
pipeline: hem.pipeline/1
params: {mount}
steps:
  - stiffness: {{fd: {fd}, loss-angle: 4deg, at-frequency: 10Hz, damping: viscous{extra}}}
sweeps:
{sweeps}
"""


def _pipeline(tmp_path, name="pipe.yaml", extra="", sweeps=1, mount=MOUNT, fd=FD):
    text = PIPELINE.format(mount=mount, fd=fd, extra=extra,
                           sweeps="".join(f'  - {{freq: "{5 * k},{10 * k}", amplitude: 1mm}}\n' for k in range(1, sweeps + 1)))
    path = tmp_path / name
    path.write_text(text)
    return path


def _digests(folder):
    return {p.name: digest(p) for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    """One complete pipeline run (two sweeps), to be copied as the 'old' --out of a re-run."""
    from typer.testing import CliRunner

    from hem_cli.cli import app

    tmp = tmp_path_factory.mktemp("good")
    out = tmp / "out"
    result = CliRunner().invoke(app, ["pipeline", str(_pipeline(tmp, sweeps=2)), "--out", str(out), "--no-plots"])
    assert result.exit_code == 0, result.stderr
    return out


@pytest.fixture
def old_out(good_run, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(good_run, out)
    return out


def test_pipeline_base_set_in_out(run, old_out, tmp_path):
    before = _digests(old_out)
    config = _pipeline(tmp_path, mount=old_out / "mount.yaml")
    _refused(run(["pipeline", config, "--out", old_out]), "--out", "(params:) lies in out/")
    assert _digests(old_out) == before and not (tmp_path / "out.partial").exists()


def test_pipeline_step_input_in_out(run, old_out, tmp_path):
    data = _copy(FD, old_out / "spring_fd.csv")
    before = _digests(old_out)
    config = _pipeline(tmp_path, fd=data)
    _refused(run(["pipeline", config, "--out", old_out]), "--out", "(step stiffness) lies in out/")
    assert _digests(old_out) == before


def test_pipeline_out_holding_other_files(run, old_out, tmp_path):
    (old_out / "notes.txt").write_text("mine")
    before = _digests(old_out)
    _refused(run(["pipeline", _pipeline(tmp_path), "--out", old_out]), "--out", "holds files hem pipeline does not write (notes.txt)")
    assert _digests(old_out) == before


def test_pipeline_out_holding_the_working_directory(run, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _refused(run(["pipeline", _pipeline(tmp_path), "--out", "."]), "--out", "holds the working directory")


def test_pipeline_out_naming_a_file(run, tmp_path):
    config = _pipeline(tmp_path)
    _refused(run(["pipeline", config, "--out", config]), "--out", "is a file, not a folder")


def test_pipeline_failed_rerun_leaves_the_old_folder(run, old_out, tmp_path):
    """A step that fails (exit 3) in a re-run: DIR byte-identical, DIR.partial has the steps before."""
    before = _digests(old_out)
    config = _pipeline(tmp_path, fd=tmp_path / "no_such.csv")
    result = run(["pipeline", config, "--out", old_out])
    assert result.exit_code == 3 and "step 1 (stiffness)" in result.stderr
    assert _errors(result)[-1] == f"hint: {old_out} is as it was; what the steps before it wrote is in {old_out}.partial"
    assert _digests(old_out) == before
    assert load_params(tmp_path / "out.partial" / "mount.yaml").text["mount.name"] == load_params(MOUNT).text["mount.name"]


def test_pipeline_step_exiting_4_leaves_its_values_out(run, tmp_path):
    config = _pipeline(tmp_path, extra=", min-r2: 0.99999999")
    result = run(["pipeline", config, "--out", tmp_path / "out"])
    assert result.exit_code == 4 and "step 1 (stiffness)" in result.stderr
    assert not (tmp_path / "out").exists()
    partial = load_params(tmp_path / "out.partial" / "mount.yaml")
    assert partial.value("rubber.Ks") == load_params(MOUNT).value("rubber.Ks")  # the base set's, not the step's
    assert not any(k.startswith("stiffness") for k in partial.provenance)


def test_pipeline_ctrl_c_in_a_step(run, old_out, tmp_path, monkeypatch):
    import hem_cli.core.stiffness

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(hem_cli.core.stiffness, "static_stiffness", interrupted)
    before = _digests(old_out)
    result = run(["pipeline", _pipeline(tmp_path), "--out", old_out])
    assert result.exit_code == 130 and _errors(result) == ["hem: error: interrupted"], result.stderr
    assert _digests(old_out) == before
    assert (tmp_path / "out.partial" / "mount.yaml").read_text() == load_params_text(MOUNT)


def load_params_text(path):
    from hem_cli.params import dump_params

    return dump_params(load_params(path))


def test_pipeline_ctrl_c_in_a_sweep(run, old_out, tmp_path, monkeypatch):
    import hem_cli.core.sweep

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(hem_cli.core.sweep, "sweep", interrupted)
    before = _digests(old_out)
    result = run(["pipeline", _pipeline(tmp_path), "--out", old_out, "--no-plots"])
    assert result.exit_code == 130 and _errors(result) == ["hem: error: interrupted"], result.stderr
    assert _digests(old_out) == before
    assert load_params(tmp_path / "out.partial" / "mount.yaml").has("rubber.Br")  # the stiffness step ran


def test_pipeline_success_replaces_the_whole_folder(run, old_out, tmp_path):
    """One sweep where the old run had two: no stale sweep-2.csv beside the new set."""
    assert (old_out / "sweep-2.csv").exists()
    (tmp_path / "out.partial").mkdir()  # left by a run that was killed
    (tmp_path / "out.partial" / ".mount.yaml.x1y2.tmp").write_text("half")
    result = run(["pipeline", _pipeline(tmp_path, sweeps=1), "--out", old_out, "--no-plots"])
    assert result.exit_code == 0, result.stderr
    assert sorted(p.name for p in old_out.iterdir()) == ["amplitude.csv", "mount.yaml", "report.md", "sweep-1.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "pipe.yaml"]
    assert f"> {old_out / 'mount.yaml'}" in (old_out / "report.md").read_text()  # names DIR, not DIR.partial


def test_dash_output_is_stdout_not_a_file(run, tmp_path, monkeypatch, fd):
    """-o - writes to stdout (as the input '-' is stdin), never a file named '-'."""
    monkeypatch.chdir(tmp_path)
    result = run(["stiffness", fd, "-o", "-"])
    assert result.exit_code == 0, result.stderr
    assert "rubber:" in result.stdout and not (tmp_path / "-").exists()
    result = run(["sweep", MOUNT, "--freq", "10", "--amplitude", "1mm", "-o", "-"])
    assert result.exit_code == 0, result.stderr
    assert result.stdout.startswith("frequency [Hz],") and not (tmp_path / "-").exists()


# ------------------------------------------------------------------ links, pipes and temporaries (issue 27)


@pytest.mark.parametrize("option", ["-o", "--plot"])
def test_o_a_fifo_without_a_reader_is_refused_at_once(run, fd, tmp_path, option):
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    with deadline(20):
        _refused(run(["stiffness", fd, option, fifo]), option, "is a named pipe (FIFO), not a regular file")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_sweep_o_a_fifo_is_refused_before_the_sweep(run, tmp_path):
    fifo = tmp_path / "sweep.csv"
    os.mkfifo(fifo)
    with deadline(20):
        _refused(run(["sweep", MOUNT, "--freq", "10", "-o", fifo]), "-o", "named pipe (FIFO)")


def test_o_a_symlink_loop_is_refused(run, fd, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    os.symlink("loop2.csv", "loop.csv")
    os.symlink("loop.csv", "loop2.csv")
    result = run(["stiffness", fd, "-o", "loop.csv"])
    _refused(result, "-o", "loop.csv: too many levels of symbolic links")
    assert _errors(result)[1] == "hint: the path is a loop of symbolic links: fix or remove the link"
    assert os.readlink("loop.csv") == "loop2.csv" and os.readlink("loop2.csv") == "loop.csv"


def test_write_atomic_refuses_a_symlink_loop(tmp_path):
    from hem_cli.atomic_write import write_atomic

    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    with pytest.raises(OSError) as caught:
        write_atomic(tmp_path / "a", "x")
    assert caught.value.errno == errno.ELOOP and caught.value.filename == str(tmp_path / "a")
    assert (tmp_path / "a").is_symlink() and _no_temp_files(tmp_path)


def test_o_a_dangling_link_names_the_folder_it_points_into(run, fd, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    os.mkdir("here")
    os.symlink("../missing/m.yaml", "here/m.yaml")
    result = run(["stiffness", fd, "-o", "here/m.yaml"])
    missing = os.path.join(os.path.realpath(tmp_path), "missing")
    _refused(result, "-o", f"folder {missing} does not exist (here/m.yaml is a link to ../missing/m.yaml)")
    assert _errors(result)[1] == f"hint: create it first: mkdir -p {missing}"


def test_o_a_dangling_link_into_a_folder_makes_the_file_it_names(run, fd, tmp_path):
    link = tmp_path / "m.yaml"
    link.symlink_to(tmp_path / "made.yaml")
    assert run(["stiffness", fd, "-o", link]).exit_code == 0
    assert link.is_symlink() and load_params(tmp_path / "made.yaml").has("rubber.Ks")


def test_o_a_255_byte_name_is_written(run, fd, tmp_path):
    name = "m" * 250 + ".yaml"
    assert len(name.encode()) == 255
    result = run(["stiffness", fd, "-o", tmp_path / name])
    assert result.exit_code == 0, result.stderr
    assert load_params(tmp_path / name).has("rubber.Ks") and _no_temp_files(tmp_path)


def test_temporary_names_fit_the_limit_and_stay_recognisable():
    """`.NAME.` + 8 random + `.tmp` within 255 bytes; a long name keeps its start and a digest."""
    from hem_cli.atomic_write import temp_prefix

    assert temp_prefix("m.yaml") == ".m.yaml."
    for name in ("m" * 242 + ".yaml", "é" * 127, "m" * 255):
        prefix = temp_prefix(name)
        assert len(os.fsencode(prefix)) + 8 + len(".tmp") <= 255 and prefix.startswith(".") and prefix.endswith(".")
        assert name.startswith(prefix[1:prefix.rindex("~")]) and len(os.fsencode(prefix)) > 240
    assert temp_prefix("a" * 255) != temp_prefix("a" * 254 + "b")  # the digest tells them apart


def _stale(folder, name, random="k1ll3d_x"):
    path = folder / f".{name}.{random}.tmp"
    path.write_text("half a file")
    return path


def test_the_next_write_sweeps_its_own_stale_temporaries(run, fd, tmp_path):
    mine = [_stale(tmp_path, "m.yaml"), _stale(tmp_path, "m.yaml", "a1b2c3d4")]
    others = [_stale(tmp_path, "other.yaml"), tmp_path / ".m.yaml.backup.tmp", tmp_path / ".m.yaml.k1ll3d_x.tmp.keep",
              tmp_path / "m.yaml.k1ll3d_x.tmp"]
    for path in others[1:]:
        path.write_text("not hem's")
    assert run(["stiffness", fd, "-o", tmp_path / "m.yaml"]).exit_code == 0
    assert not any(p.exists() for p in mine) and all(p.exists() for p in others)


def test_a_temporary_that_a_live_writer_holds_is_not_swept(tmp_path):
    """Two writers of one file: the second leaves the first's temporary (it holds a lock on it)."""
    import fcntl

    from hem_cli.atomic_write import write_atomic

    live = _stale(tmp_path, "m.yaml")
    with open(live) as held:
        fcntl.flock(held.fileno(), fcntl.LOCK_EX)
        write_atomic(tmp_path / "m.yaml", "new")
        assert live.exists()
    write_atomic(tmp_path / "m.yaml", "newer")
    assert not live.exists() and (tmp_path / "m.yaml").read_text() == "newer"


def test_a_write_killed_with_sigkill_is_swept_by_the_next_one(run, fd, tmp_path):
    """SIGKILL while the temporary is being written (here: in fsync) leaves it beside the intact
    old file; the next write of that output removes it."""
    import signal
    import time

    out = tmp_path / "m.yaml"
    out.write_text("old contents")
    child = subprocess.Popen([sys.executable, "-c",
                              "import os, sys, time\n"
                              "os.fsync = lambda fd: time.sleep(120)\n"
                              "from hem_cli.atomic_write import write_atomic\n"
                              "write_atomic(sys.argv[1], 'new contents')\n", str(out)], env=_env())
    try:
        deadline = time.time() + 60
        while not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")] and time.time() < deadline:
            time.sleep(0.05)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    left = [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert len(left) == 1 and left[0].startswith(".m.yaml.") and out.read_text() == "old contents"
    assert run(["stiffness", fd, "-o", out]).exit_code == 0
    assert _no_temp_files(tmp_path) and load_params(out).has("rubber.Ks")


# study folders: a study writes its own files into --out, never through a link


STUDY = """\
study: hem.study/1
base: mount.yaml
sweeps:
  - {freq: "1:50", points: 3, amplitude: 1mm, linear: true}
variables: {rubber.Kr: '350:450 N/mm'}
design: {method: lhs, n: 2, seed: 1}
"""


@pytest.fixture
def study(tmp_path):
    _copy(ROOT / "tests" / "fixtures" / "study-mount.yaml", tmp_path / "mount.yaml")
    (tmp_path / "study.yaml").write_text(STUDY)
    return tmp_path / "study.yaml"


@pytest.mark.parametrize("name, target", [("results.csv", "mount.yaml"), ("best-1.yaml", "study.yaml"),
                                          ("journal.jsonl", "mount.yaml"), ("report.md", "nowhere.md")])
def test_study_out_holding_a_link_is_refused(run, study, tmp_path, name, target):
    out = tmp_path / "o"
    out.mkdir()
    (out / name).symlink_to(tmp_path / target)
    before = {p.name: digest(p) for p in tmp_path.iterdir() if p.is_file()}
    result = run(["study", study, "--out", out, "--executor", "serial"])
    _refused(result, "--out", f"{out / name} is a symbolic link; a study writes its own files in {out}/, never through a link")
    assert {p.name: digest(p) for p in tmp_path.iterdir() if p.is_file()} == before
    assert sorted(p.name for p in out.iterdir()) == [name] and not (tmp_path / "nowhere.md").exists()


def test_study_outputs_replace_a_link_made_while_it_runs(run, study, tmp_path, monkeypatch):
    """A link put into --out after the check (while the variants run): the outputs are renamed
    into place, so the link is replaced and the file it named is untouched."""
    import hem_cli.study.runner

    out = tmp_path / "o"
    real = hem_cli.study.runner.run_study

    def linking(study_, folder, *args, **kwargs):
        result = real(study_, folder, *args, **kwargs)
        (out / "results.csv").symlink_to(tmp_path / "mount.yaml")
        (out / "report.md").symlink_to(tmp_path / "study.yaml")
        return result

    monkeypatch.setattr(hem_cli.study.runner, "run_study", linking)
    before = digest(tmp_path / "mount.yaml"), digest(study)
    result = run(["study", study, "--out", out, "--executor", "serial", "--no-plots"])
    assert result.exit_code == 0, result.stderr
    assert (digest(tmp_path / "mount.yaml"), digest(study)) == before
    assert not (out / "results.csv").is_symlink() and (out / "results.csv").read_text().startswith("variant,key,")
    assert not (out / "report.md").is_symlink() and "# Design study" in (out / "report.md").read_text()
    assert sorted(p.name for p in out.iterdir() if p.name != ".hem-study.lock") == [
        "curves.parquet", "journal.jsonl", "report.md", "results.csv", "results.parquet"]


def test_study_rerun_removes_a_staging_folder_a_kill_left(run, study, tmp_path):
    out = tmp_path / "o"
    assert run(["study", study, "--out", out, "--executor", "serial", "--no-plots"]).exit_code == 0
    (out / ".outputs.k1ll3d").mkdir()
    (out / ".outputs.k1ll3d" / "results.csv").write_text("half")
    assert run(["study", study, "--out", out, "--executor", "serial", "--no-plots"]).exit_code == 0
    assert not [p for p in out.iterdir() if p.name.startswith(".outputs.")]


# pipeline folders: links, the swap, one error line, a broken pipe that is not a reader's


def test_pipeline_out_holding_a_link_is_refused(run, old_out, tmp_path):
    (old_out / "mount.yaml").unlink()
    (old_out / "mount.yaml").symlink_to(MOUNT)
    before = digest(MOUNT)
    _refused(run(["pipeline", _pipeline(tmp_path), "--out", old_out]), "--out",
             "out/mount.yaml is a symbolic link; a run replaces the whole folder and writes no link")
    assert digest(MOUNT) == before and (old_out / "mount.yaml").is_symlink()


def test_pipeline_partial_a_link_is_refused(run, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "mount.yaml").write_text("mine")
    (tmp_path / "out.partial").symlink_to(elsewhere)
    _refused(run(["pipeline", _pipeline(tmp_path), "--out", tmp_path / "out"]), "--out",
             "out.partial is a symbolic link, where a run makes its folder")
    assert (elsewhere / "mount.yaml").read_text() == "mine"


def test_pipeline_step_failure_is_one_error_line(run, tmp_path):
    result = run(["pipeline", _pipeline(tmp_path, fd=tmp_path / "no_such.csv"), "--out", tmp_path / "out"])
    assert result.exit_code == 3
    errors = [line for line in _errors(result) if not line.startswith("hint: ")]
    assert errors == [f"hem: error: {tmp_path / 'pipe.yaml'}: step 1 (stiffness): {os.path.relpath(tmp_path / 'no_such.csv')}: "
                      "CSV file not found"], result.stderr
    assert len(_errors(result)) == 2


def test_pipeline_step_not_trustworthy_is_one_line(run, tmp_path):
    result = run(["pipeline", _pipeline(tmp_path, extra=", min-r2: 0.99999999"), "--out", tmp_path / "out"])
    assert result.exit_code == 4
    first, *rest = _errors(result)
    assert first.startswith(f"hem: not trustworthy: {tmp_path / 'pipe.yaml'}: step 1 (stiffness): ")
    assert rest == [f"hint: {tmp_path / 'out'} is not made; what the steps before it wrote is in {tmp_path / 'out'}.partial"]


def test_a_broken_pipe_that_is_no_reader_of_ours_fails_the_step(run, old_out, tmp_path, monkeypatch):
    """A BrokenPipeError from inside a command (a pipe to a worker, say) is no reader quitting:
    exit 3, and a pipeline keeps its old folder (it used to exit 0 with only DIR.partial)."""
    import hem_cli.core.sweep

    def broken(*args, **kwargs):
        raise BrokenPipeError(errno.EPIPE, "Broken pipe")

    monkeypatch.setattr(hem_cli.core.sweep, "sweep", broken)
    before = _digests(old_out)
    result = run(["pipeline", _pipeline(tmp_path), "--out", old_out, "--no-plots"])
    assert result.exit_code == 3 and _errors(result)[0].endswith("sweep 1: broken pipe"), result.stderr
    assert _digests(old_out) == before
    result = run(["sweep", MOUNT, "--freq", "10"])
    assert result.exit_code == 3 and _errors(result) == ["hem: error: broken pipe", "hint: the reader of the pipe went away"]


def test_pipeline_ctrl_c_between_the_renames_of_the_swap_waits(run, old_out, tmp_path, monkeypatch):
    """SIGINT while DIR is renamed aside: the staging folder still takes its place, then exit 130."""
    import signal

    import hem_cli.cli.pipeline

    real = os.replace

    def replace(src, dst):
        real(src, dst)
        if str(dst) == str(tmp_path / ".out.replaced"):  # DIR renamed aside; the staging folder is next
            signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(hem_cli.cli.pipeline.os, "replace", replace)
    result = run(["pipeline", _pipeline(tmp_path, sweeps=1), "--out", old_out, "--no-plots"])
    monkeypatch.undo()
    assert result.exit_code == 130 and _errors(result)[-1] == "hem: error: interrupted", result.stderr
    assert sorted(p.name for p in old_out.iterdir()) == ["amplitude.csv", "mount.yaml", "report.md", "sweep-1.csv"]
    assert not (tmp_path / "out.partial").exists()


def test_pipeline_killed_between_the_renames_gets_its_folder_back(run, old_out, tmp_path):
    """A kill between the two renames left DIR absent and its files in .DIR.replaced: the next
    run puts them back first, so a run that then fails leaves DIR as it was."""
    before = _digests(old_out)
    os.replace(old_out, tmp_path / ".out.replaced")
    result = run(["pipeline", _pipeline(tmp_path, fd=tmp_path / "no_such.csv"), "--out", old_out])
    assert result.exit_code == 3
    assert _digests(old_out) == before and not (tmp_path / ".out.replaced").exists()


@pytest.mark.parametrize("step, code, first", [
    ("", 0, "hem: warning: the base's pipeline: {spec}: "),  # its targets missed: the set is made, the study runs
    ("steps:\n  - stiffness: {{fd: no_such.csv}}\n", 3, "hem: error: {config}: step 1 (stiffness): "),
])
def test_study_base_pipeline_failing_is_one_line(run, tmp_path, monkeypatch, step, code, first):
    """A study whose base is a pipeline config runs that pipeline nested: its failure is one line."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "pipeline.yaml").write_text(
        f"pipeline: hem.pipeline/1\nparams: {MOUNT}\n" + step.format() +
        'sweeps:\n  - {freq: "5,10", amplitude: 1mm}\n'
        "spec: {targets: {kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 1 N/mm}}}\n")
    (tmp_path / "study.yaml").write_text("study: hem.study/1\nbase: pipeline.yaml\n"
                                         "variables: {rubber.Kr: '350:450 N/mm'}\ndesign: {method: lhs, n: 2, seed: 1}\n")
    result = run(["study", "study.yaml", "--out", "o", "--executor", "serial", "--no-plots"])
    assert result.exit_code == code, result.stderr
    lines = [line for line in _errors(result) if line.startswith("hem: ")]
    said = [line for line in lines if "warning" in line or "error" in line]
    assert said[0].startswith(first.format(spec="pipeline.yaml (spec:)", config="pipeline.yaml")), said
    assert len([line for line in said if line.startswith(("hem: error", "hem: failed", "hem: not trust"))]) == (code != 0)
