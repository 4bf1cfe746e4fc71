"""Wrong input accepted without a word (issue 27), each from the user's command: exit code, one
line naming where, and no file changed.

YAML read on the 1.2 core schema (no sexagesimals), files that are not regular, design targets
that are ambiguous or read twice, units guessed, measured data, a failing compiler, the wording
of exit 4, options named as typed, and the terminal tables.
"""

from __future__ import annotations

import os
import re
import shutil

import pytest

from conftest import DATA, ROOT, deadline, digest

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


@pytest.mark.parametrize("value", ["6:46:00", "0x10"])
def test_a_yaml_1_1_number_is_not_read_as_one(run, tmp_path, value):
    params = tmp_path / "m.yaml"
    text = SHANGGUAN.read_text()
    params.write_text(re.sub(r"Kr: \{value: [^,]*,", f"Kr: {{value: {value},", text))
    line = next(i for i, s in enumerate(params.read_text().splitlines(), 1) if "Kr:" in s)
    before = digest(params)
    refused(run(["params", "validate", params]), f"{params}:{line}", f"rubber.Kr: '{value}' is not a number")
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
    from hem_cli.io.targets import load_spec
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

    from hem_cli.io.sweep_csv import read_sweeps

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


def test_the_pipeline_report_names_a_target_read_where_the_mount_cavitates(tmp_path, cavitating_sweep):
    from types import SimpleNamespace

    from hem_cli.cli.report import write_report
    from hem_cli.io.sweep_csv import read_sweeps
    from hem_cli.io.targets import evaluate_spec, load_spec
    from hem_cli.params import load_params

    spec = _spec(tmp_path / "spec.yaml", CAVITATION_SPEC.format(own=""))
    results = evaluate_spec(load_spec(str(spec)), read_sweeps([str(cavitating_sweep)]))
    report = tmp_path / "report.md"
    write_report(report, SimpleNamespace(source="p.yaml", base=None, steps=()), load_params(STUDY_MOUNT),
                 STUDY_MOUNT, [(cavitating_sweep, ["--freq", "4:15"])], [], results, plots=False)
    rows = {line.split("|")[1].strip(): line for line in report.read_text().splitlines() if line.startswith("| ")}
    assert "**CAVITATION**" in rows["peak"] and ">= 20 deg" in rows["peak"] and "5 cavitating point(s)" in rows["peak"]
    assert "**CAVITATION**" in rows["kd-10hz"] and "<= 1100 N/mm" in rows["kd-10hz"]
    assert rows["kd-5hz"].rstrip().endswith("| pass |")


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


# ------------------------------------------------------------- options named as typed


@pytest.mark.parametrize("options,where,hint", [
    (["--measure", "1000000000"], "--measure", "fewer --measure cycles"),
    (["--dwell-time", "1e9s"], "--dwell-time", "a shorter --dwell-time"),
    (["--dwell", "100000000"], "--dwell", "a shorter --dwell"),
    (["--measure", "100000000", "--dwell", "100000000"], "--dwell", "a shorter --dwell"),
])
def test_a_stepped_test_too_long_names_the_option_typed(run, tmp_path, options, where, hint):
    out = tmp_path / "s.csv"
    result = run(["sweep", SHANGGUAN, "--protocol", "stepped", *options, "--freq", "10", "--amplitude", "1mm",
                  "-o", out])
    refused(result, where, "the test would march up to", f"hint: {hint}")
    assert not out.exists()


def test_a_stepped_test_too_long_by_its_points_names_points(run):
    refused(run(["sweep", SHANGGUAN, "--protocol", "stepped", "--freq", "1:100", "--points", "20000",
                 "--amplitude", "1mm"]), "--points", "the test would march up to 4.1e+09 steps")


def test_calibrate_names_the_protocol_option_typed(run, tmp_path, existing_out):
    before = digest(existing_out)
    refused(run(["calibrate", SHANGGUAN, "--measured", DATA / "measured_sweep.csv", "--free", "Ii", "--protocol",
                 "stepped", "--measure", "100000000", "-o", existing_out]), "--measure", "the test would march")
    assert digest(existing_out) == before


@pytest.mark.parametrize("freq,item", [("10,20,", "item 3 of 3"), ("10,,20", "item 2 of 3"), (",10", "item 1 of 2")])
def test_a_stray_comma_in_a_frequency_list_is_refused(run, freq, item):
    refused(run(["sweep", SHANGGUAN, "--freq", freq, "--amplitude", "1mm"]), "--freq",
            f"'{freq}' has an empty item ({item})")


# ------------------------------------------------------------- units never guessed


@pytest.mark.parametrize("bounds,hint", [("Ap=0.001:0.02", "--bounds Ap=0.001 m^2:0.02 m^2"),
                                         ("Ap=0.001:", "--bounds Ap=0.001 m^2:"),
                                         ("Ii=:1e7", "--bounds Ii=:1e7 kg/m^4")])
def test_calibrate_bounds_without_a_unit_are_refused(run, existing_out, bounds, hint):
    before = digest(existing_out)
    name = bounds.split("=")[0]
    refused(run(["calibrate", SHANGGUAN, "--measured", DATA / "measured_sweep.csv", "--free", name, "--bounds", bounds,
                 "-o", existing_out]), "--bounds", f"'{bounds}' has no unit", f"hint: write it with its unit, e.g. {hint}")
    assert digest(existing_out) == before


def test_calibrate_bounds_with_units_and_dimensionless_ones_are_read():
    from hem_cli.steps.calibration import parse_bounds

    got = parse_bounds(["Ap=10cm^2:0.02 m^2", "Ri1=0:1e9 N*s/m^5", "gamma=1:9"])
    assert got["Ap"] == pytest.approx((1e-3, 0.02)) and got["Ri1"] == (0.0, 1e9) and got["gamma"] == (1.0, 9.0)


def test_fe_bulk_modulus_without_a_unit_is_refused(run, tmp_path):
    pytest.importorskip("felupe")
    refused(run(["fe", "stiffness", ROOT / "configs/example-spring.yaml", "--params", STUDY_MOUNT, "--bulk", "2e9"]),
            "--bulk", "'2e9' has no unit", "hint: write it with its unit, e.g. --bulk 2e9 Pa or --bulk 2GPa")


# ------------------------------------------------------------- measured data


def _measured_copy(tmp_path, edit=None, extra_line=None):
    lines = (DATA / "measured_sweep.csv").read_text().splitlines()
    if edit:
        number, text = edit
        lines[number - 1] = text
    if extra_line:
        lines.append(lines[extra_line - 1])
    path = tmp_path / "m.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("command", ["calibrate", "sweep"])
def test_a_negative_measured_dynamic_stiffness_is_refused_at_read(run, tmp_path, existing_out, command):
    path = _measured_copy(tmp_path, (4, "1.17704,1,-400,10.2104"))
    before = digest(existing_out)
    args = (["calibrate", SHANGGUAN, "--measured", path, "--free", "Ii", "-o", existing_out] if command == "calibrate"
            else ["sweep", SHANGGUAN, "--freq", "10", "--measured", path])
    refused(run(args), f"{path}:4", "K_dyn [N/mm] = -400: the dynamic stiffness |K*| must be positive")
    assert digest(existing_out) == before


def test_a_zero_dynamic_stiffness_from_storage_and_loss_is_refused(run, tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("frequency [Hz],amplitude [mm],K_storage [N/mm],K_loss [N/mm]\n1,1,400,40\n2,1,0,0\n3,1,420,50\n")
    refused(run(["calibrate", SHANGGUAN, "--measured", path, "--free", "Ii"]), f"{path}:3",
            "K_storage [N/mm] = 0, K_loss [N/mm] = 0: the dynamic stiffness |K*| must be positive")


def test_a_measured_file_given_twice_is_refused(run, tmp_path, existing_out):
    before = digest(existing_out)
    path = DATA / "measured_sweep.csv"
    refused(run(["calibrate", SHANGGUAN, "--measured", path, "--measured", path, "--free", "Ii", "-o", existing_out]),
            str(path), "is given twice as --measured", "a copy carries no noise information")
    assert digest(existing_out) == before


def test_a_copied_measured_row_is_refused_naming_both_lines(run, tmp_path):
    path = _measured_copy(tmp_path, extra_line=7)
    last = len(path.read_text().splitlines())
    refused(run(["calibrate", SHANGGUAN, "--measured", path, "--free", "Ii"]), f"{path}:{last}",
            "the same point exactly as line 7 (frequency, amplitude and K*)")


def test_a_noise_floor_of_exact_copies_is_no_estimate_not_zero():
    import numpy as np

    from hem_cli.core.compare import measured_sweep, noise_floor

    f = np.array([10.0, 10.0, 20.0, 30.0])
    m = measured_sweep(f, np.full(4, 1e-3), K_dyn=np.array([4e5, 4e5, 4.2e5, 4.4e5]), loss_angle=np.full(4, 10.0))
    floor = noise_floor(m)
    assert np.isnan(floor.value) and "exact copies" in floor.method
    smooth = measured_sweep(np.array([10.0, 20.0, 30.0, 40.0]), np.full(4, 1e-3), K_dyn=np.full(4, 4e5),
                            loss_angle=np.full(4, 10.0))
    assert np.isnan(noise_floor(smooth).value) and "no scatter" in noise_floor(smooth).method


# ------------------------------------------------------------- a failing compiler


@pytest.mark.parametrize("cc,status", [("/bin/false", "exit status 1"), ("/bin/true", "exit status 0 but no binary")])
def test_a_failing_compiler_is_bad_input_naming_it(run, tmp_path, monkeypatch, cc, status):
    pytest.importorskip("fmpy")
    from export_mounts import EXAMPLE, write_set

    params = write_set(tmp_path / "mount.yaml", EXAMPLE)
    out = tmp_path / "m.fmu"
    out.write_bytes(b"an old fmu")
    monkeypatch.setenv("CC", cc)
    refused(run(["export", "fmu", params, "-o", out]), "export fmu", f"the C compiler {cc} failed ({status})",
            "hint: set CC to a working C compiler")
    assert out.read_bytes() == b"an old fmu"


def test_a_compiler_that_cannot_run_is_bad_input(run, tmp_path, monkeypatch):
    pytest.importorskip("fmpy")
    from export_mounts import EXAMPLE, write_set

    params = write_set(tmp_path / "mount.yaml", EXAMPLE)
    fake = tmp_path / "cc"
    fake.write_text("not a program\n")
    fake.chmod(0o755)  # executable, but no interpreter line: exec fails
    monkeypatch.setenv("CC", str(fake))
    refused(run(["export", "fmu", params, "-o", tmp_path / "m.fmu"]), "export fmu", f"the C compiler {fake}")
    assert not (tmp_path / "m.fmu").exists()


# ------------------------------------------------------------- tables for people


@pytest.fixture(scope="module")
def sweep_rows_2mm():
    """Rows of the example mount's sweep at 2 mm (cavitating from about 7 Hz) and 0.1 mm."""
    import numpy as np

    from hem_cli.io.sweep_csv import sweep_rows
    from hem_cli.core.sweep import sweep
    from hem_cli.params import cavitation_conditions, load_params, lp_params

    pset = load_params(STUDY_MOUNT)
    result = sweep(lp_params(pset), np.geomspace(4, 15, 4), np.array([2e-3, 1e-4]))
    return sweep_rows(result, *cavitation_conditions(pset))


def _rendered(renderable, width: int) -> str:
    import io

    from rich.console import Console

    console = Console(width=width, file=io.StringIO(), record=True)
    console.print(renderable)
    return console.export_text()


@pytest.mark.parametrize("width,headers", [
    (80, ["f [Hz]", "X [mm]", "Kd [N/mm]", "loss angle [deg]", "state", "flags"]),
    (160, ["f [Hz]", "X [mm]", "Kd [N/mm]", "loss angle [deg]", "K' [N/mm]", "K'' [N/mm]", "state", "offset [gap]",
           "contact [-]", "P1 min [kPa]", "residual [-]", "flags"]),
])
def test_the_sweep_table_is_readable_at_its_width(sweep_rows_2mm, width, headers):
    from hem_cli.cli.render import sweep_table

    rows = list(sweep_rows_2mm)
    rows[1] = rows[1][:11] + (False,) + rows[1][12:]  # one point not converged: its flag must show
    text = _rendered(sweep_table(rows, "sweep of mount.yaml (nonlinear)", width), width)
    lines = text.splitlines()
    assert max(len(line.rstrip()) for line in lines) <= width
    header = next(line for line in lines if "f [Hz]" in line)
    assert [h.strip() for h in header.strip("┃ ").split("┃")] == headers
    body = [[c.strip() for c in line.strip("│ ").split("│")] for line in lines if line.startswith("│")]
    first = [cells for cells in body if cells[0]]  # the first line of each row (a flag may wrap)
    assert len(first) == len(rows)
    for cells, row in zip(first, rows):  # the numbers are the CSV's, to 4 digits
        assert cells[:4] == [f"{row[0]:.4g}", f"{row[1]:.4g}", f"{row[4]:.4g}", f"{row[5]:.4g}"]
        assert cells[headers.index("state")] == row[10]
    flags = " ".join(" ".join(cells[-1] for cells in body[i:i + 3]) for i in range(len(body)))
    assert "NOT CONVERGED" in flags and "cavitates" in flags
    assert sum(row[14] for row in rows) == sum("cavitates" in cells[-1] for cells in body) >= 2


def test_hem_sweep_on_a_terminal_of_80_columns(run, monkeypatch):
    import io

    from rich.console import Console

    monkeypatch.setenv("COLUMNS", "80")
    assert Console(file=io.StringIO()).width == 80
    result = run(["sweep", STUDY_MOUNT, "--freq", "4:15", "--points", "4", "--amplitude", "2mm", "--format", "table"])
    assert result.exit_code == 0, result.stderr
    assert max(len(line) for line in result.stdout.splitlines()) <= 80
    assert "loss angle [deg]" in result.stdout and "…" not in result.stdout and "cavitates" in result.stdout


def test_check_shows_the_bound_with_its_unit(run, tmp_path):
    sweep = _sweep_csv(tmp_path / "s.csv", ["5,1,400,20", "10,1,420,30", "20,1,450,25"])
    spec = _spec(tmp_path / "spec.yaml", "  peak: {quantity: loss_angle, statistic: max, band: '4:25Hz', amplitude: 1mm, "
                 "min: 25deg}\n  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, target: 410 N/mm, tolerance: 5%}\n")
    result = run(["check", sweep, "--spec", spec])
    assert result.exit_code == 0, result.stderr
    assert re.search(r"│ >= 25 deg +│", result.stdout) and re.search(r"│ = 410 \+- 5% N/mm +│", result.stdout)


def test_calibrate_tables_carry_units(run, tmp_path):
    result = run(["calibrate", STUDY_MOUNT, "--measured", DATA / "measured_sweep.csv", "--free", "Ap,Kr", "--linear",
                  "--max-nfev", "20", "-o", tmp_path / "cal.yaml"])
    assert result.exit_code in (0, 4), result.stderr
    from hem_cli.params import load_params

    start = load_params(STUDY_MOUNT).value("chamber.Ap")
    assert f"{start * 1e6:.6g} mm^2" in result.stderr  # Ap in mm^2, as hem params show has it
    assert re.search(r"│ +Kr │ +[0-9.]+ N/mm │ +[0-9.]+ N/mm │ +[0-9.]+ N/mm │", result.stderr)
    assert re.search(r"│ +1 mm │ +25 │", result.stderr) and re.search(r"│ +0\.1 mm │ +25 │", result.stderr)


def test_hems_own_yaml_reads_back_the_same_in_hem_and_in_yaml_1_1():
    import yaml

    from hem_cli.params import dump_params, load_params, parse_params_text
    from hem_cli.yamlio import read_yaml

    pset = load_params(SHANGGUAN)
    text = SHANGGUAN.read_text().replace("name: shangguan2006", "name: '1:50'")
    tricky = parse_params_text(re.sub(r"description: [^\n]*", "description: '1e5'", text, count=1), source="t.yaml")
    assert tricky.text["mount.name"] == "1:50" and tricky.text["mount.description"] == "1e5"
    dumped = dump_params(tricky)
    assert parse_params_text(dumped, source="d.yaml") == tricky
    assert "'1:50'" in dumped and "'1e5'" in dumped  # quoted: YAML 1.1 and 1.2 would read numbers
    assert yaml.safe_load(dumped) == read_yaml(dumped, "d.yaml")[0]
    assert parse_params_text(dump_params(pset), source="p.yaml") == pset
