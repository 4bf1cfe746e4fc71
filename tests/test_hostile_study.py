"""hem study under hostile or careless use: an edited or damaged journal, two runs into one
folder, Ctrl-C (a real subprocess and SIGINT), variables the model ignores, design keys a method
does not use, errors that must say where, the counts of a run, cavitating points.

Studies run in this process (the serial executor) on the linearised model (its closed form) where
the test is about the study, not the orbit solver; the Ctrl-C test runs `hem study` itself.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT
from helpers import LINEAR, MOUNT, SPEC, results, write_study

BODY = LINEAR + """variables:
  rubber.Kr: "350:450 N/mm"
  chamber.C1: "1.3e5:1.9e5 mm^5/N"
design: {method: lhs, n: 6, seed: 3}
"""


def _study(tmp_path, run, body=BODY, out="out"):
    path = write_study(tmp_path, body)
    r = run(["study", path, "--out", tmp_path / out, "--executor", "serial", "--no-plots"])
    return path, r


def _error(r, code: int = 3) -> str:
    """The one error line of a refused run (a hint line may follow)."""
    lines = r.stderr.strip().splitlines()
    assert r.exit_code == code, r.stderr
    assert lines[0].startswith("hem: error: ") and len(lines) <= 2, r.stderr
    assert all(line.startswith("hint: ") for line in lines[1:]), r.stderr
    return lines[0]


def _journal(folder):
    return (folder / "journal.jsonl").read_text().splitlines()


def _table(folder):
    return pd.read_csv(folder / "results.csv", dtype={"error": str}).drop(columns=["time [s]"])


# ------------------------------------------------------------------ the journal


def test_a_row_edited_in_the_journal_is_run_again_not_trusted(tmp_path, run):
    path, first = _study(tmp_path, run)
    assert first.exit_code == 0, first.stderr
    out = tmp_path / "out"
    clean = _table(out)
    lines = _journal(out)
    row = json.loads(lines[2])
    row["peak_loss_angle@1mm"] = 99.0  # a response edited, key and digest unchanged
    lines[2] = json.dumps(row)
    row = json.loads(lines[4])
    row["rubber.Kr"] = 1.0  # an input edited, its key unchanged
    lines[4] = json.dumps(row)
    (out / "journal.jsonl").write_text("\n".join(lines) + "\n")
    again = run(["study", path, "--out", out, "--executor", "serial", "--no-plots"])
    assert again.exit_code == 0, again.stderr
    assert "2 rows not as hem wrote them" in again.stderr and "line 3" in again.stderr
    assert "(2 run, 5 from the journal)" in again.stderr  # 6 variants and the base design
    pd.testing.assert_frame_equal(_table(out), clean)
    assert 99.0 not in _table(out)["peak_loss_angle@1mm [deg]"].to_list()
    third = run(["study", path, "--out", out, "--executor", "serial", "--no-plots"])  # the journal was mended
    assert "not as hem wrote" not in third.stderr and "(0 run, 7 from the journal)" in third.stderr
    assert len(_journal(out)) == 8


@pytest.mark.parametrize("damage", [
    b"\xff\xfe\x00garbage\x9c\n",  # random bytes (not UTF-8)
    b'{"variant": 3, "rubber.Kr": 400000.0}\n',  # a row without key
    b"[1, 2, 3]\n",  # JSON, not a row
    b'{"key": 5, "digest": null}\n',
    b"[" * 100000 + b"\n",  # nested past the JSON reader's depth
])
def test_damaged_journal_lines_are_dropped_and_run_again(tmp_path, run, damage):
    path, first = _study(tmp_path, run)
    out = tmp_path / "out"
    clean = _table(out)
    lines = (out / "journal.jsonl").read_bytes().split(b"\n")
    lines[3] = damage.rstrip(b"\n")  # a row replaced by the damage
    (out / "journal.jsonl").write_bytes(b"\n".join(lines))
    again = run(["study", path, "--out", out, "--executor", "serial", "--no-plots"])
    assert again.exit_code == 0, again.stderr
    assert "1 row not as hem wrote it" in again.stderr and "line 4" in again.stderr
    assert "(1 run, 6 from the journal)" in again.stderr
    pd.testing.assert_frame_equal(_table(out), clean)


def test_a_row_of_another_study_pasted_in_is_not_trusted(tmp_path, run):
    """The digest binds a row to its study: a row of another study's journal with the same inputs
    (another sweep, so other responses) is refused."""
    other = BODY.replace("points: 15, amplitude: 1mm", "points: 9, amplitude: 1mm")
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    path_a, ra = _study(tmp_path / "a", run)
    _, rb = _study(tmp_path / "b", run, body=other)
    assert ra.exit_code == rb.exit_code == 0
    a, b = tmp_path / "a" / "out", tmp_path / "b" / "out"
    lines = _journal(a)
    lines[1] = _journal(b)[1]  # the same variant (same design, seed and ranges), another study's row
    assert json.loads(lines[1])["key"] == json.loads(_journal(a)[1])["key"]
    (a / "journal.jsonl").write_text("\n".join(lines) + "\n")
    again = run(["study", path_a, "--out", a, "--executor", "serial", "--no-plots"])
    assert again.exit_code == 0 and "1 row not as hem wrote it" in again.stderr


def test_a_journal_whose_header_is_damaged_is_refused(tmp_path, run):
    path, first = _study(tmp_path, run)
    out = tmp_path / "out"
    data = (out / "journal.jsonl").read_bytes()
    (out / "journal.jsonl").write_bytes(b"\x89\xff" + data[2:])
    r = run(["study", path, "--out", out, "--executor", "serial", "--no-plots"])
    assert "is not a study journal" in _error(r) and "journal.jsonl" in r.stderr


def test_a_journal_that_is_a_link_is_refused_and_its_target_left_alone(tmp_path, run):
    path, first = _study(tmp_path, run)
    out = tmp_path / "out"
    victim = tmp_path / "victim.jsonl"
    victim.write_bytes((out / "journal.jsonl").read_bytes())
    (out / "journal.jsonl").unlink()
    (out / "journal.jsonl").symlink_to(victim)
    before = victim.read_bytes()
    r = run(["study", path.with_name("study.yaml"), "--out", out, "--executor", "serial", "--no-plots"])
    assert r.exit_code == 3, r.stderr
    assert victim.read_bytes() == before


_HOLD = """
import fcntl, os, sys, time
fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT)
fcntl.flock(fd, fcntl.LOCK_EX)
print("held", flush=True)
time.sleep(60)
"""


def test_a_second_run_into_a_held_folder_is_refused_and_a_killed_runs_lock_does_not_block(tmp_path, run):
    from hem_cli.study.runner import LOCK

    path = write_study(tmp_path, BODY)
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(out / LOCK)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"  # another run, holding the folder
        r = run(["study", path, "--out", out, "--executor", "serial", "--no-plots"])
        line = _error(r)
        assert str(out) in line and "another hem study run holds this folder" in line
        assert not (out / "journal.jsonl").exists()  # nothing computed, nothing appended
    finally:
        holder.kill()  # killed as a run is: the OS drops its lock
        holder.wait()
        holder.stdout.close()
    assert (out / LOCK).exists()  # the stale lock file stays, and does not block
    r = run(["study", path, "--out", out, "--executor", "serial", "--no-plots"])
    assert r.exit_code == 0, r.stderr
    assert len(_journal(out)) == 8  # header, 6 variants, the base: no duplicate rows


# ------------------------------------------------------------------ the counts


def test_duplicate_design_points_are_counted_as_duplicates_not_journal_hits(tmp_path, run):
    from hem_cli.study.designs import sample
    from hem_cli.study.file import load_study
    from hem_cli.study.runner import base_values
    from hem_cli.study.variant import variant_key

    body = LINEAR + """variables:
  rubber.Kr: "350:450 N/mm"
  chamber.C1: "1.3e5:1.9e5 mm^5/N"
design: {method: morris, n: 6, levels: 4, seed: 2}
"""
    path = write_study(tmp_path, body)
    study = load_study(str(path))
    keys = [variant_key(v) for v in sample(study).values] + [variant_key(base_values(study))]
    unique = len(set(keys))
    assert unique < len(keys) - 1  # Morris trajectories on a grid meet: this design has duplicates
    r = run(["study", path, "--out", tmp_path / "out", "--executor", "serial", "--no-plots"])
    assert r.exit_code == 0, r.stderr
    dup = len(keys) - unique
    assert f"({unique} run, 0 from the journal, {dup} duplicates of others (computed once))" in r.stderr
    assert len(_journal(tmp_path / "out")) == 1 + unique  # each computed once
    again = run(["study", path, "--out", tmp_path / "out", "--executor", "serial", "--no-plots"])
    assert f"(0 run, {unique} from the journal, {dup} duplicates" in again.stderr
    report = (tmp_path / "out" / "report.md").read_text()
    assert f"found in the journal {unique}, duplicates of another variant {dup}" in report


# ------------------------------------------------------------------ cavitation


def test_cavitating_points_are_counted_per_variant_as_hem_sweep_flags_them(tmp_path, run):
    """n_cavitating of a variant equals the count of `hem sweep`'s cavitation column on that
    variant's set (best-1.yaml, written from the row): the example mount's closed decoupler
    cavitates at 2 mm above about 7 Hz."""
    body = """sweeps:
  - {freq: "4:15", points: 5, amplitude: 2mm}
variables:
  chamber.C1: "1.4e5:1.8e5 mm^5/N"
spec:
  targets:
    peak-2mm: {quantity: loss_angle, statistic: max, band: "4:15Hz", amplitude: 2mm, min: 20deg}
design: {method: factorial, levels: 2}
"""
    path, r = _study(tmp_path, run, body=body)
    assert r.exit_code in (0, 4), r.stderr
    out = tmp_path / "out"
    table = pd.read_csv(out / "results.csv")
    assert table["n_cavitating"].min() > 0 and "2 of 2 variants have sweep points where the upper chamber cavitates" in r.stderr
    best = table.set_index("variant").loc[int(table["min_margin [-]"].idxmax())]
    csv = tmp_path / "best.csv"
    assert run(["sweep", out / "best-1.yaml", "--freq", "4:15", "--points", "5", "--amplitude", "2mm", "-o", csv]).exit_code == 0
    flagged = pd.read_csv(csv, comment="#")["cavitation"]
    assert 0 < flagged.sum() < flagged.size and best["n_cavitating"] == flagged.sum()
    assert "variants have sweep points where the upper chamber's absolute pressure" in (out / "report.md").read_text()


# ------------------------------------------------------------------ variables that do not act


def _hysteretic_mount(folder):
    """The example mount with its rubber hysteretic (rubber.loss_factor = tan 4 deg, as hem
    stiffness --loss-angle writes it), Br still in the set."""
    text = MOUNT.read_text().replace("  Br: {value: 451.92412718054504",
                                     "  loss_factor: {value: 0.06992681194351041, unit: '1'}\n  Br: {value: 451.92412718054504")
    (folder / "hyst.yaml").write_text(text)
    return folder / "hyst.yaml"


def test_a_variable_the_model_ignores_is_refused_as_calibrate_refuses_it(tmp_path, run):
    from hem_cli.core.relevance import inactive
    from hem_cli.params import load_params, lp_params

    hyst = _hysteretic_mount(tmp_path)
    path = write_study(tmp_path, BODY.replace('rubber.Kr: "350:450 N/mm"', 'rubber.Br: "360:540 N*s/m"'))
    path.write_text(path.read_text().replace("base: mount.yaml", "base: hyst.yaml"))
    r = run(["study", path, "--out", tmp_path / "out", "--executor", "serial"])
    line = _error(r)
    why = inactive(lp_params(load_params(hyst)), "rubber.Br").why
    assert line == f"hem: error: {path}:7: variables.rubber.Br: {why}"
    assert "hint: vary rubber.loss_factor instead" in r.stderr and not (tmp_path / "out").exists()
    cal = run(["calibrate", hyst, "--measured", ROOT / "data" / "measured_sweep.csv", "--free", "Br",
               "-o", tmp_path / "cal.yaml"])
    assert _error(cal) == f"hem: error: --free: cannot free Br: {why}" and "free loss_factor instead" in cal.stderr


@pytest.mark.parametrize("variable, message", [
    ('rubber.Ks: "250:330 N/mm"', "rubber.Ks has no effect here"),  # no preload, no dynamic_ratio target
    ('fluid.density: "1000:1100 kg/m^3"', "the LP model does not read fluid.density"),
    ('rubber.dynamic_factor: "1.2:1.6"', "the LP model does not read rubber.dynamic_factor"),
    ('chamber.gas_volume: "50:150 mm^3"', "it is the gas of chamber.cavitation: model"),  # the set only flags it
    ('inertia_track.Ri2: "8e10:1.2e11 N*s^2/m^8"', "the linearised model does not depend on inertia_track.Ri2"),
    ('decoupler.gap: "0.8:1.2 mm"', "the linearised model does not depend on decoupler.gap"),
])
def test_variables_without_effect_on_the_base_set_are_refused(tmp_path, run, variable, message):
    path = write_study(tmp_path, LINEAR + f"variables:\n  {variable}\n  rubber.Kr: \"350:450 N/mm\"\n"
                       "design: {method: lhs, n: 2, seed: 1}\n")
    r = run(["study", path, "--out", tmp_path / "out", "--executor", "serial"])
    assert message in _error(r) and f"{path}:7: variables." in r.stderr


def test_what_acts_is_judged_on_the_variants_model(tmp_path):
    """rubber.loss_factor on a viscous base makes every variant hysteretic: it acts, and Br beside it
    does not; Ks acts under a preload (the cavitation count's static pressure); a decoupler key on a
    set without a decoupler does not; an uncertainty design's own choice of variables leaves out
    what does not act."""
    from hem_cli.errors import InputError
    from hem_cli.study.file import load_study

    def load(variables, base="mount.yaml", sweeps=LINEAR, design="{method: lhs, n: 2, seed: 1}"):
        path = write_study(tmp_path, sweeps + variables + f"design: {design}\n")
        path.write_text(path.read_text().replace("base: mount.yaml", f"base: {base}"))
        return load_study(str(path))

    assert load('variables: {rubber.loss_factor: "0.05:0.09"}\n').names == ("rubber.loss_factor",)
    with pytest.raises(InputError, match="the rubber is hysteretic"):
        load('variables: {rubber.loss_factor: "0.05:0.09", rubber.Br: "360:540 N*s/m"}\n')
    assert load('variables: {rubber.Ks: "250:330 N/mm", mount.preload: "500:1500 N"}\n').names[0] == "rubber.Ks"
    text = MOUNT.read_text()  # the mount without its decoupler
    (tmp_path / "bare.yaml").write_text(text[:text.index("\ndecoupler:\n")] + text[text.index("\nprovenance:\n"):])
    with pytest.raises(InputError, match="the set has no decoupler, so decoupler.Rd1 has no effect"):
        load('variables: {decoupler.Rd1: "3e6:4.5e6 N*s/m^5"}\n', base="bare.yaml")
    (tmp_path / "bubble.yaml").write_text(MOUNT.read_text().replace("\nchamber:\n", "\nchamber:\n  cavitation: model\n"))
    assert load('variables: {chamber.gas_volume: "50:150 mm^3"}\n', base="bubble.yaml").names == ("chamber.gas_volume",)
    implicit = load("", design="{method: uncertainty, n: 4, seed: 1}")
    assert "rubber.Ks" not in implicit.names and "rubber.ogden.mu0" not in implicit.names
    assert "inertia_track.Ri2" not in implicit.names and "inertia_track.Ii" in implicit.names  # linear sweeps


def test_the_example_sobol_study_varies_only_what_acts_on_the_example_mount(tmp_path):
    from hem_cli.study.file import load_study

    from export_mounts import CHAIN, write_set

    base = write_set(tmp_path / "chain.yaml", CHAIN)  # the example mount's rubber: a Maxwell chain
    text = (ROOT / "configs" / "example-sobol.yaml").read_text()
    (tmp_path / "sobol.yaml").write_text(text.replace("base: ../out/mount.yaml", f"base: {base}")
                                         .replace("spec: example-spec.yaml", f"spec: {SPEC}"))
    study = load_study(str(tmp_path / "sobol.yaml"))
    assert "rubber.chain.loss_angle" in study.names and "rubber.loss_factor" not in study.names
    assert len(study.names) == 8


# ------------------------------------------------------------------ the study file


@pytest.mark.parametrize("edit, message, where", [
    (("study: hem.study/1\n", ""), "needs study: hem.study/1", None),
    (("seed: 3}", "seed: 3, generations: 3}"), "design.generations: design lhs does not use it", "design.generations"),
    (("seed: 3}", "seed: 3, levels: 3}"), "design.levels: design lhs does not use it", "design.levels"),
    (("seed: 3}", "seed: 3, sed: 4}"), "design.sed: unknown key", "design.sed"),
    (('"350:450 N/mm"', '{range: "350:450 N/mm", levels: 3}'), "variables.rubber.Kr.levels: design lhs does not use it",
     "variables.rubber.Kr"),
    (("design:", "dask: {scheduler: 'head:8786'}\ndesign:"), "dask.scheduler: 'head:8786' is not a scheduler address",
     "dask.scheduler"),
])
def test_keys_a_study_does_not_use_are_refused_where_they_are(tmp_path, run, edit, message, where):
    path = write_study(tmp_path, BODY)
    text = path.read_text()
    assert edit[0] in text
    path.write_text(text.replace(edit[0], edit[1], 1))
    r = run(["study", path, "--out", tmp_path / "out", "--executor", "serial"])
    line = _error(r)
    assert message in line, line
    if where is not None:
        from hem_cli.yamlio import read_yaml

        lines = read_yaml(path.read_text(), str(path))[1]
        assert line.startswith(f"hem: error: {path}:{lines[where]}: "), line
    assert "--scheduler" not in line
    if "sed" in message:
        assert "did you mean 'seed'?" in r.stderr
    if "generations" in message:
        assert "generations is for method optimise" in r.stderr


@pytest.mark.parametrize("track, key", [
    ("{section: {shape: circle, diameter: 8 mm}, length: 110 mm, bends: -1}", "bends"),
    ("{section: {shape: circle, diameter: 0 mm}, length: 110 mm, bends: 2}", "section.diameter"),
    ("{section: {shape: circle, diameter: 8 mm}, length: 0 mm, bends: 2}", "length"),
    ("{section: {shape: circle, diameter: 8 mm}, length: 110 mm, area: 60 mm^2}", "area"),
])
def test_track_geometry_errors_name_file_line_and_key(tmp_path, run, track, key):
    path = write_study(tmp_path, LINEAR + f"geometry:\n  inertia_track:\n    {track}\n" + """variables:
  inertia_track.length: "90:130 mm"
design: {method: lhs, n: 2, seed: 1}
""")
    r = run(["study", path, "--out", tmp_path / "out", "--executor", "serial"])
    assert _error(r).startswith(f"hem: error: {path}:8: geometry.inertia_track.{key}: ")


def test_the_points_of_one_variant_are_capped(tmp_path, run):
    from hem_cli.study.file import MAX_VARIANT_POINTS

    sweeps = "sweeps:\n" + "".join('  - {freq: "1:200", points: 5000, amplitude: 1mm, linear: true}\n' for _ in range(5))
    path = write_study(tmp_path, sweeps + 'variables: {rubber.Kr: "350:450 N/mm"}\ndesign: {method: lhs, n: 2, seed: 1}\n')
    r = run(["study", path, "--out", tmp_path / "out", "--executor", "serial"])
    assert f"25,000 sweep points per variant; at most {MAX_VARIANT_POINTS:,}" in _error(r)
    assert r.stderr.startswith(f"hem: error: {path}:3: ")


# ------------------------------------------------------------------ Ctrl-C


SLOW_BODY = """sweeps:
  - {freq: "2:40", points: 16, amplitude: 1mm}
variables:
  rubber.Kr: "350:450 N/mm"
  chamber.C1: "1.3e5:1.9e5 mm^5/N"
design: {method: lhs, n: 64, seed: 5}
dask: {batch: 1}
"""


def _interrupted(tmp_path, name: str, group: bool, executor: str, wait_rows: int) -> tuple[int, str, int]:
    """Start `hem study` (its own process group, SIGINT at its default as under a shell), wait
    for `wait_rows` journal rows, send SIGINT to the group (as a terminal does) or to hem alone;
    (exit code, stderr, journal rows)."""
    path = tmp_path / "study.yaml"
    out = tmp_path / name
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "hem_cli", "study", str(path), "--out", str(out), "--executor",
                             executor, "--workers", "2", "--no-plots"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, env=env, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            journal = out / "journal.jsonl"
            if journal.exists() and len(journal.read_bytes().splitlines()) > wait_rows:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the study ended before the signal"
        (os.killpg if group else os.kill)(proc.pid, signal.SIGINT)
        err = proc.communicate(timeout=30)[1].decode()
        code = proc.returncode
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    deadline = time.monotonic() + 5  # no worker of it is left (its resource tracker goes at once too)
    while True:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        assert time.monotonic() < deadline, "workers outlived hem"
        time.sleep(0.05)
    rows = [json.loads(line) for line in (out / "journal.jsonl").read_text().splitlines()[1:]]
    return code, err, len(rows)


@pytest.mark.slow
def test_ctrl_c_exits_130_with_one_line_every_time_and_keeps_the_finished_rows(tmp_path):
    """Ctrl-C as a terminal sends it (to the process group: hem and its workers) and SIGINT to hem
    alone, on a pool of two workers, at different moments (the workers starting, rows written):
    exit 130, exactly `hem: error: interrupted`, no worker left, every finished row kept and
    trusted."""
    from hem_cli.study.file import load_study
    from hem_cli.study.runner import Journal

    write_study(tmp_path, SLOW_BODY)
    for k, (group, wait_rows) in enumerate([(True, 0), (False, 0), (False, 1)]):
        code, err, rows = _interrupted(tmp_path, f"out{k}", group, "pool", wait_rows)
        assert (code, err) == (130, "hem: error: interrupted\n"), (k, err)
        assert rows >= wait_rows
    journal = Journal(tmp_path / "out2", load_study(str(tmp_path / "study.yaml")))
    assert journal.dropped == 0 and len(journal.rows) >= 1  # the rows written before Ctrl-C, all trusted


@pytest.mark.slow
def test_ctrl_c_on_a_dask_study_exits_130_with_one_line(tmp_path):
    """The same on a Dask LocalCluster of two workers, its workers busy (68 lines and 4
    tracebacks before, and one run in three that went on to exit 0)."""
    pytest.importorskip("distributed")
    write_study(tmp_path, SLOW_BODY)
    for k, group in enumerate((True, False)):
        code, err, rows = _interrupted(tmp_path, f"dask{k}", group, "dask", 0)
        assert (code, err) == (130, "hem: error: interrupted\n"), (k, err)
