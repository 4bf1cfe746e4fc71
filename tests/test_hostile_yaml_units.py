"""Hostile inputs (issue 15), the YAML readers, the design spec and units: each input is refused
with exit 3 and one `hem: error: <where>: <what>` line (plus `hint:`), nothing written, or accepted
with the value it means. Grouped by class of problem; each test is named for the input it tries."""

import json
import time

import pytest

from conftest import DATA, ROOT, digest
from hem_cli.errors import InputError
from hem_cli.fe.geometry import load_geometry
from hem_cli.params import parse_params_text

SHANGGUAN = ROOT / "configs" / "shangguan2006.yaml"
# A sweep whose numbers are known: K_dyn 400, 600, 800 N/mm and loss angle 5, 30, 10 deg at 1, 10, 100 Hz.
SWEEP = ("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg],converged\n"
         "1,1,400,5,true\n10,1,600,30,true\n100,1,800,10,true\n")
CONICAL = ("schema: hem.spring/1\nname: g\nconical:\n  insert_radius: 30 mm\n  insert_height: 50 mm\n"
           "  housing_radius: 50 mm\n  housing_height: 50 mm\n  rise: 40 mm\n")


@pytest.fixture
def sweep(tmp_path):
    path = tmp_path / "sweep.csv"
    path.write_text(SWEEP)
    return path


def _spec(tmp_path, body: str, name="spec.yaml"):
    path = tmp_path / name
    path.write_text("spec: hem.spec/1\ntargets:\n" + body)
    return path


def _refused(result, where: str, what: str, hint: str | None = None):
    """Exit 3, nothing on stdout, exactly `hem: error: WHERE: WHAT...` and the hint line if given."""
    assert result.exit_code == 3, result.stderr
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    errors = [line for line in lines if line.startswith("hem: error:")]
    assert len(errors) == 1, result.stderr
    assert errors[0].startswith(f"hem: error: {where}: {what}"), result.stderr
    if hint is not None:
        assert lines[lines.index(errors[0]) + 1] == f"hint: {hint}", result.stderr
    return errors[0]


def _check(run, sweep, spec):
    return run(["check", sweep, "--spec", spec, "--format", "json"])


# ------------------------------------------------------------------ 1. units are never guessed: the spec


def test_spec_bare_min_is_refused_not_read_as_n_per_m(run, tmp_path, sweep):
    """The issue's example: `min: 1000` was 1000 N/m, so 800 N/mm passed."""
    spec = _spec(tmp_path, "  kd: {quantity: K_dyn, at: 100Hz, amplitude: 1mm, min: 1000}\n")
    _refused(_check(run, sweep, spec), f"{spec}:3", "targets.kd.min: '1000' has no unit",
             "write it with its unit: 'min: 1000 N/mm' or 'min: 1000 N/m'")
    spec.write_text(spec.read_text().replace("min: 1000", "min: 1000 N/mm"))
    assert _check(run, sweep, spec).exit_code == 4  # the design fails, as it does


def test_spec_bare_tolerance_is_refused_not_1000_percent(run, tmp_path, sweep):
    spec = _spec(tmp_path, "  kd:\n    quantity: K_dyn\n    at: 10Hz\n    amplitude: 1mm\n    target: 700 N/mm\n"
                           "    tolerance: 10\n")
    _refused(_check(run, sweep, spec), f"{spec}:8", "targets.kd.tolerance: '10' has no unit",
             "write tolerance: 10% (relative) or 10 N/mm (absolute)")


def test_spec_tolerance_in_percent_is_relative(run, tmp_path, sweep):
    spec = _spec(tmp_path, "  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, target: 700 N/mm, tolerance: 10%}\n")
    result = _check(run, sweep, spec)
    assert result.exit_code == 4  # 600 is 14.3 % below 700
    (doc,) = json.loads(result.stdout)
    assert doc["margin"] == pytest.approx(0.10 - 100 / 700) and doc["bound"] == "= 700000 +- 10%"


def test_spec_tolerance_in_the_quantity_unit_is_absolute(run, tmp_path, sweep):
    spec = _spec(tmp_path, "  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, target: 700 N/mm, tolerance: 150 N/mm}\n"
                           "  phi: {quantity: loss_angle, at: 10Hz, amplitude: 1mm, target: 28deg, tolerance: 1deg}\n")
    result = _check(run, sweep, spec)
    assert result.exit_code == 4, result.stderr
    doc = {d["target"]: d for d in json.loads(result.stdout)}
    assert doc["kd"]["passed"] and doc["kd"]["margin"] == pytest.approx(50e3)  # N/m inside +-150 N/mm
    assert not doc["phi"]["passed"] and doc["phi"]["margin"] == pytest.approx(-1.0)  # 30 deg is 2 off 28


def test_spec_zero_target_with_relative_tolerance_exits_3_not_1(run, tmp_path, sweep):
    """The issue's example: `target: 0 N/mm` with a relative tolerance was a ZeroDivisionError."""
    spec = _spec(tmp_path, "  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, target: 0 N/mm, tolerance: 10%}\n")
    _refused(_check(run, sweep, spec), f"{spec}:3", "targets.kd: a relative tolerance (%) needs a non-zero target")
    spec.write_text(spec.read_text().replace("tolerance: 10%", "tolerance: 1000 N/mm"))
    assert _check(run, sweep, spec).exit_code == 0  # absolute: |600 - 0| <= 1000 N/mm


@pytest.mark.parametrize("body,key,what", [
    ("{quantity: loss_angle, at: 10Hz, amplitude: 1mm, min: 25}", "min", "'25' has no unit"),
    ("{quantity: loss_angle, at: 10Hz, amplitude: 1mm, min: 25%}", "min", "unit '%' has dimension dimensionless"),
    ("{quantity: K_dyn, at: 10Hz, amplitude: 1, max: 900 N/mm}", "amplitude", "'1' has no unit"),
    ("{quantity: K_dyn, at: 10Hz, amplitude: 1mm, target: 600000, tolerance: 5%}", "target", "'600000' has no unit"),
    ("{quantity: K_dyn, at: 10Hz, amplitude: 1mm, target: 600 N/mm, tolerance: -5%}", None, "tolerance must not be"),
    ("{quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 900 N/mm, tolerance: 5%}", None, "tolerance goes with target"),
    ("{quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: .inf}", "max", "'inf' is not a finite number"),
    ("{quantity: K_dyn, at: 10Hz, amplitude: 1mm, target: 600 N/mm, tolerance: 5 N}", "tolerance", "unit 'N' has"),
])
def test_spec_values_without_their_unit(run, tmp_path, sweep, body, key, what):
    spec = _spec(tmp_path, f"  kd: {body}\n")
    _refused(_check(run, sweep, spec), f"{spec}:3", f"targets.kd.{key}: {what}" if key else f"targets.kd: {what}")


def test_spec_bare_frequencies_are_hz(run, tmp_path, sweep):
    """The one documented default: a frequency is Hz (at:, band:), echoed as Hz in the table."""
    spec = _spec(tmp_path, "  kd: {quantity: K_dyn, at: 10, amplitude: 1mm, max: 700 N/mm}\n"
                           "  phi: {quantity: loss_angle, statistic: max, band: '2:50', amplitude: 1mm, min: 25deg}\n")
    result = run(["check", sweep, "--spec", spec])
    assert result.exit_code == 0, result.stderr
    assert "10 Hz" in result.stdout and "max over 2-50 Hz" in result.stdout


# ------------------------------------------------------------------ 1. units are never guessed: options, sets, files


@pytest.mark.parametrize("args,where,what", [
    (["--at", "4"], "--at", "'4' has no unit"),
    (["--at-force", "1500"], "--at-force", "'1500' has no unit"),
    (["--damping", "500"], "--damping", "'500' has no unit"),
    (["--loss-angle", "5%", "--at-frequency", "10Hz"], "--loss-angle", "unit '%' has dimension dimensionless"),
    (["--loss-angle", "4deg", "--at-frequency", "60rad/s"], "--at-frequency", "unit 'rad/s' has dimension"),
])
def test_stiffness_options_without_their_unit(run, existing_out, args, where, what):
    before = digest(existing_out)
    _refused(run(["stiffness", DATA / "spring_fd.csv", *args, "-o", existing_out]), where, what)
    assert digest(existing_out) == before


def test_stiffness_documented_defaults_are_echoed_in_the_output(run):
    """--range (m) and --loss-angle (deg) keep their documented default, and the output says it."""
    result = run(["stiffness", DATA / "spring_fd.csv", "--range", "0:0.005", "--loss-angle", "4",
                  "--at-frequency", "10"])
    assert result.exit_code == 0, result.stderr
    method = parse_params_text(result.stdout).provenance["stiffness-1"]["method"]
    assert "over 0..5 mm" in method and "constant loss angle 4 deg" in method and "|K*| = Kr at 10 Hz" in method


def test_identify_cross_check_lengths_without_unit(run, existing_out):
    records = [DATA / f"track_level{i}.csv" for i in (1, 2, 3)]
    _refused(run(["identify", "inertia-track", *records, "--length", "0.2", "--area", "1cm^2", "--density", "1070kg/m^3",
                  "--viscosity", "5mPa*s", "-o", existing_out]),
             "--length", "'0.2' has no unit", "write it with its unit: '0.2 mm' or '0.2 m'")


def test_sweep_bare_frequency_is_hz(run):
    result = run(["sweep", SHANGGUAN, "--freq", "10", "--amplitude", "1mm", "--linear", "--format", "json"])
    assert result.exit_code == 0, result.stderr


def test_parameter_bare_number_is_refused_but_zero_is_zero(tmp_path):
    with pytest.raises(InputError, match="has no unit") as err:
        parse_params_text("schema: hem.params/1\nrubber:\n  Ks: 2.9e5\n", source="m.yaml")
    assert err.value.where == "m.yaml:3" and "unit: N/m" in err.value.hint
    assert parse_params_text("inertia_track:\n  Ri2: 0\n").value("inertia_track.Ri2") == 0.0
    with pytest.raises(InputError, match="has no unit"):  # a stderr without unit is not zero
        parse_params_text("inertia_track:\n  Ri2: {value: 0, stderr: 3}\n")


def test_parameter_out_of_float_range_after_conversion():
    with pytest.raises(InputError, match="out of range"):
        parse_params_text("rubber:\n  Ks: {value: 1e305, unit: kN/mm}\n")


def test_geometry_bare_length_is_refused_not_metres(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(CONICAL.replace("rise: 40 mm", "rise: 40"))
    with pytest.raises(InputError, match="'40' has no unit") as err:
        load_geometry(path)
    assert err.value.where == f"{path}:8: conical.rise"
    path.write_text(CONICAL.replace("rise: 40 mm", "rise: {value: 40}"))
    with pytest.raises(InputError, match=r"\{value: ..., unit: ...\}"):
        load_geometry(path)
    path.write_text(CONICAL.replace("rise: 40 mm", "rise: {value: 40, unit: mm}"))
    assert load_geometry(path).points == load_geometry(ROOT / "configs/example-spring.yaml").points


def test_geometry_polygon_zero_needs_no_unit(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text("schema: hem.spring/1\npolygon:\n  points: [[10 mm, 0], [40 mm, 0], [40 mm, 30 mm], [10 mm, 30 mm]]\n"
                    "  tags: [cavity, housing, free, insert]\n")
    assert load_geometry(path).points[0] == (0.01, 0.0)


def test_geometry_polygon_with_too_many_points(tmp_path):
    path = tmp_path / "g.yaml"
    points = ", ".join(f"[{i} mm, {i % 2} mm]" for i in range(1001))
    path.write_text(f"polygon:\n  points: [{points}]\n  tags: [free]\n")
    with pytest.raises(InputError, match="1001 points; at most 1000"):
        load_geometry(path)


# ------------------------------------------------------------------ 2. duplicate keys


def test_duplicate_spec_target(run, tmp_path, sweep):
    """The last of two `kd` targets won: the stricter first one was never checked."""
    spec = _spec(tmp_path, "  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 100 N/mm}\n"
                           "  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 1000 N/mm}\n")
    _refused(_check(run, sweep, spec), f"{spec}:4", "duplicate key 'targets.kd' (first at line 3)",
             "each key may appear once in a mapping; remove one")


def test_duplicate_key_inside_a_flow_mapping(run, tmp_path, sweep):
    spec = _spec(tmp_path, "  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 100 N/mm, max: 1000 N/mm}\n")
    _refused(_check(run, sweep, spec), f"{spec}:3", "duplicate key 'targets.kd.max' (first at line 3)")


def test_duplicate_parameter_leaves_the_output_alone(run, tmp_path, existing_out):
    params = tmp_path / "dup.yaml"
    params.write_text("schema: hem.params/1\nchamber:\n  C1: {value: 1.6e-10, unit: m^5/N}\n"
                      "  C1: {value: 1.6e-12, unit: m^5/N}\n")
    before = digest(existing_out)
    _refused(run(["stiffness", DATA / "spring_fd.csv", "--params", params, "-o", existing_out]),
             f"{params}:4", "duplicate key 'chamber.C1' (first at line 3)")
    assert digest(existing_out) == before


def test_duplicate_keys_that_yaml_reads_as_equal(tmp_path):
    with pytest.raises(InputError, match=r"duplicate key 'mount.True' \(first at line 2\)"):
        parse_params_text("mount:\n  1: a\n  true: b\n", source="m.yaml")


def _config(tmp_path, steps: str, **top):
    path = tmp_path / "pipe.yaml"
    head = "".join(f"{k}: {v}\n" for k, v in top.items())
    path.write_text(f"pipeline: hem.pipeline/1\n{head}params: {SHANGGUAN}\nsteps:\n{steps}")
    return path


def test_duplicate_pipeline_option_runs_nothing(run, tmp_path):
    config = _config(tmp_path, f"  - stiffness:\n      fd: {DATA / 'spring_fd.csv'}\n      loss-angle: 4deg\n"
                               "      at-frequency: 10Hz\n      loss-angle: 6deg\n")
    out = tmp_path / "out"
    _refused(run(["pipeline", config, "--out", out]), f"{config}:8",
             "duplicate key 'steps[1].stiffness.loss-angle' (first at line 6)")
    assert not out.exists()


def test_pipeline_option_spelled_two_ways(run, tmp_path):
    config = _config(tmp_path, f"  - stiffness: {{fd: {DATA / 'spring_fd.csv'}, loss-angle: 4deg, loss_angle: 6deg,"
                               " at-frequency: 10Hz}\n")
    out = tmp_path / "out"
    _refused(run(["pipeline", config, "--out", out]), f"{config}:4 steps[1] (stiffness)",
             "'loss_angle' and 'loss-angle' are the same option --loss-angle")
    assert not out.exists()


def test_pipeline_list_for_a_single_option(run, tmp_path):
    """Two values for --loss-angle: the command would keep the last."""
    config = _config(tmp_path, f"  - stiffness: {{fd: {DATA / 'spring_fd.csv'}, loss-angle: [4deg, 6deg], "
                               "at-frequency: 10Hz}\n")
    _refused(run(["pipeline", config, "--out", tmp_path / "out"]), f"{config}:4 steps[1] (stiffness)",
             "'loss-angle' takes one value, not a list", "hem stiffness --loss-angle is not repeatable")


def test_pipeline_flag_takes_true_or_false_only(run, tmp_path):
    config = tmp_path / "pipe.yaml"
    config.write_text(f"pipeline: hem.pipeline/1\nparams: {SHANGGUAN}\nsweeps:\n  - {{freq: '1:5', linear: 'false'}}\n")
    _refused(run(["pipeline", config, "--out", tmp_path / "out"]), f"{config}:4 sweeps[1]",
             "'linear' is a flag: true or false, not 'false'")


def test_duplicate_geometry_field(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(CONICAL + "  rise: 10 mm\n")
    with pytest.raises(InputError, match=r"duplicate key 'conical.rise' \(first at line 8\)") as err:
        load_geometry(path)
    assert err.value.where == f"{path}:9"


def test_inline_spec_errors_name_the_config_line(run, tmp_path):
    config = tmp_path / "pipe.yaml"
    config.write_text(f"pipeline: hem.pipeline/1\nparams: {SHANGGUAN}\nspec:\n  targets:\n"
                      "    kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 900}\n")
    _refused(run(["pipeline", config, "--out", tmp_path / "out"]), f"{config}:5", "targets.kd.max: '900' has no unit")


# ------------------------------------------------------------------ 2. anchors and aliases


BOMB = "".join(f"  l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]\n" for i in range(1, 10))


def test_alias_bomb_under_provenance_is_refused_at_once(run, tmp_path, existing_out):
    """The issue's example: nine levels of nine aliases (387 million items) exhausted memory."""
    params = tmp_path / "bomb.yaml"
    params.write_text("schema: hem.params/1\nprovenance:\n  l0: &l0 {command: x}\n" + BOMB)
    before = digest(existing_out)
    start = time.perf_counter()
    _refused(run(["stiffness", DATA / "spring_fd.csv", "--params", params, "-o", existing_out]),
             f"{params}:3", "YAML anchors and aliases (&name, *name) are not allowed", "write each value out in full")
    assert time.perf_counter() - start < 2.0
    assert digest(existing_out) == before


def test_alias_in_a_spec(run, tmp_path, sweep):
    spec = _spec(tmp_path, "  a: &t {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 900 N/mm}\n  b: *t\n")
    _refused(_check(run, sweep, spec), f"{spec}:3", "YAML anchors and aliases")


def test_merge_key_in_a_parameter_set():
    with pytest.raises(InputError, match=r"merge keys \(<<\) are not allowed"):
        parse_params_text("rubber:\n  <<: {Ks: 1 N/m}\n", source="m.yaml")


def test_alias_in_a_geometry(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(CONICAL.replace("insert_height: 50 mm", "insert_height: &h 50 mm").replace(
        "housing_height: 50 mm", "housing_height: *h"))
    with pytest.raises(InputError, match="anchors and aliases"):
        load_geometry(path)


# ------------------------------------------------------------------ 6. unknown schemas


def test_unknown_geometry_schema(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(CONICAL.replace("hem.spring/1", "hem.spring/7"))
    with pytest.raises(InputError, match="schema: 'hem.spring/7' is not a schema this version reads") as err:
        load_geometry(path)
    assert err.value.where == f"{path}:1" and "hem.spring/1 (spring geometry)" in err.value.hint


def test_unknown_parameter_set_schema(run, tmp_path):
    params = tmp_path / "m.yaml"
    params.write_text("schema: hem.params/7\n")
    from hem_cli.yamlio import SCHEMAS

    assert list(SCHEMAS)[:5] == ["hem.params/1", "hem.spec/1", "hem.pipeline/1", "hem.spring/1", "hem.study/1"]
    _refused(run(["params", "validate", params]), f"{params}:1", "schema: 'hem.params/7' is not a schema this version reads",
             "a parameter set has schema: hem.params/1; known schemas: hem.params/1 (parameter set), hem.spec/1 (spec), "
             "hem.pipeline/1 (pipeline config), hem.spring/1 (spring geometry), hem.study/1 (study)"
             + "".join(f", {s} ({k})" for s, k in list(SCHEMAS.items())[5:]))


def test_unknown_spec_schema_lists_the_known_ones(run, tmp_path, sweep):
    spec = tmp_path / "spec.yaml"
    spec.write_text("spec: hem.spec/2\ntargets:\n  kd: {quantity: K_dyn, at: 10Hz, amplitude: 1mm, max: 9 N/mm}\n")
    result = _check(run, sweep, spec)
    _refused(result, f"{spec}:1", "spec: 'hem.spec/2' is not a schema this version reads")
    assert "known schemas: hem.params/1 (parameter set), hem.spec/1 (spec)" in result.stderr


def test_a_parameter_set_given_as_a_pipeline_config(run, tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text("pipeline: hem.params/1\n")
    _refused(run(["pipeline", config, "--out", tmp_path / "out"]), f"{config}:1",
             "pipeline: 'hem.params/1' is a parameter set, not a pipeline config", "a pipeline config has pipeline: hem.pipeline/1")


# ------------------------------------------------------------------ 6. implausible magnitudes


HUGE = "schema: hem.params/1\nrubber:\n  Ks: {value: 2.9e35, unit: N/m}\n  Kr: {value: 1e30, unit: N/m}\n"


def test_params_validate_warns_about_implausible_magnitudes(run, tmp_path):
    params = tmp_path / "m.yaml"
    params.write_text(HUGE)
    result = run(["params", "validate", params])
    assert result.exit_code == 0 and result.stdout.startswith(f"{params}: 0 errors,")
    assert ("warning: rubber.Ks: 2.9e+35 N/m is outside the plausible range of an engine mount "
            "(1000..1e+08 N/m): a unit slip?") in result.stderr.splitlines()
    assert any(line.startswith("warning: rubber.Kr: 1e+30 N/m is outside") for line in result.stderr.splitlines())
    assert result.stderr.count("rubber.Ks: 2.9e+35") == 1  # once, not also as a load warning
    assert run(["params", "validate", params, "--strict"]).exit_code == 4


def test_commands_that_load_the_set_warn_too(run, tmp_path):
    params = tmp_path / "m.yaml"
    params.write_text(SHANGGUAN.read_text().replace("Kr: {value: 406.42, unit: N/mm", "Kr: {value: 1e30, unit: N/m"))
    result = run(["sweep", params, "--freq", "10", "--amplitude", "1mm", "--linear"])
    assert result.exit_code == 0, result.stderr
    assert (f"hem: warning: {params}: rubber.Kr: 1e+30 N/m is outside the plausible range of an engine mount "
            "(1000..1e+08 N/m): a unit slip?") in result.stderr.splitlines()


@pytest.mark.parametrize("path", ["configs/shangguan2006.yaml", "configs/example-mount-base.yaml"])
def test_shipped_sets_are_plausible(run, path):
    result = run(["params", "validate", ROOT / path])
    assert result.exit_code == 0 and "plausible" not in result.stderr


@pytest.mark.parametrize("contact", ["stop", "resistance", "spring"])
def test_the_family_of_plausible_mounts_lies_inside_the_ranges(contact):
    """The ranges are generous: every mount of issue 14's family is well inside (a factor 3 at least)."""
    from hem_cli.sanity import PLAUSIBLE, PLAUSIBLE_CONTACT
    from hem_cli.synthetic.family import family

    ranges = {**PLAUSIBLE, **PLAUSIBLE_CONTACT[contact]}
    for m in family(100, contact):
        d = m.decoupler
        values = {"rubber.Kr": m.Kr, "rubber.Br": m.Br, "chamber.Ap": m.Ap, "chamber.C1": m.C1, "chamber.C2": m.C2,
                  "inertia_track.Ii": m.Ii, "inertia_track.Ri1": m.Ri1, "inertia_track.Ri2": m.Ri2,
                  "decoupler.Id": d.Id, "decoupler.Rd1": d.Rd1, "decoupler.Rd2": d.Rd2, "decoupler.Ad": d.Ad,
                  "decoupler.gap": d.gap, "decoupler.E": d.E, "decoupler.gamma": d.gamma}
        for key, v in values.items():
            lo, hi = ranges[key]
            assert v == 0 or 3 * lo <= v <= hi / 3, (key, v)


# ------------------------------------------------------------------ 8. files that are not UTF-8 YAML mappings


def _files(tmp_path, sweep):
    """command line for each kind of YAML file, given the file."""
    return {
        "params": lambda f: ["stiffness", DATA / "spring_fd.csv", "--params", f],
        "spec": lambda f: ["check", sweep, "--spec", f],
        "config": lambda f: ["pipeline", f, "--out", tmp_path / "out"],
        "validate": lambda f: ["params", "validate", f],
    }


@pytest.mark.parametrize("kind", ["params", "spec", "config", "validate"])
def test_latin1_file_exits_3_naming_the_line(run, tmp_path, sweep, kind):
    path = tmp_path / "latin1.yaml"
    path.write_bytes(b"# made on a 1990s workstation\n# caf\xe9\nschema: hem.params/1\n")
    _refused(run(_files(tmp_path, sweep)[kind](path)), f"{path}:2", "is not UTF-8 text (byte 0xe9; latin-1?)",
             "save the file as UTF-8")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kind", ["params", "spec", "config"])
def test_binary_file(run, tmp_path, sweep, kind):
    path = tmp_path / "blob.yaml"
    path.write_bytes(bytes(range(256)) * 4)
    _refused(run(_files(tmp_path, sweep)[kind](path)), str(path), "is a binary file, not a")


def test_utf16_file(run, tmp_path, sweep):
    path = tmp_path / "u16.yaml"
    path.write_text("schema: hem.params/1\n", encoding="utf-16")
    _refused(run(["params", "validate", path]), str(path), "is UTF-16 text; hem reads UTF-8")


@pytest.mark.parametrize("kind,what", [("params", "parameter set"), ("spec", "spec"), ("config", "pipeline config"),
                                       ("validate", "parameter set")])
def test_empty_file(run, tmp_path, sweep, kind, what):
    path = tmp_path / "empty.yaml"
    path.write_text("# nothing here\n")
    _refused(run(_files(tmp_path, sweep)[kind](path)), str(path), f"is empty: no {what} in it")


@pytest.mark.parametrize("kind", ["params", "spec", "config"])
def test_top_level_list(run, tmp_path, sweep, kind):
    path = tmp_path / "list.yaml"
    path.write_text("- schema: hem.params/1\n")
    line = _refused(run(_files(tmp_path, sweep)[kind](path)), str(path), "is not a ")
    assert line.endswith("its top level is a list, not a YAML mapping")


@pytest.mark.parametrize("kind,what", [("params", "parameter set"), ("spec", "spec"), ("config", "pipeline config")])
def test_directory_where_a_file_is_expected(run, tmp_path, sweep, kind, what):
    path = tmp_path / "dir.yaml"
    path.mkdir()
    _refused(run(_files(tmp_path, sweep)[kind](path)), str(path), f"is a directory, not a {what}")


def test_oversized_file_is_refused_before_parsing(run, tmp_path):
    path = tmp_path / "huge.yaml"
    with open(path, "wb") as fh:  # sparse: 2 GB on paper, nothing on disk
        fh.truncate(2 * 2**30)
    start = time.perf_counter()
    _refused(run(["params", "validate", path]), str(path), "is larger than 1 MiB: not a parameter set")
    assert time.perf_counter() - start < 2.0


def test_oversized_set_on_stdin_is_refused(run):
    result = run(["params", "validate", "-"], input="# " + "x" * 2**20 + "\n")
    _refused(result, "<stdin>", "is larger than 1 MiB: not a YAML document")


def test_geometry_file_problems(tmp_path):
    path = tmp_path / "g.yaml"
    for data, what in [(b"name: caf\xe9\n", "is not UTF-8 text"), (b"", "is empty: no spring geometry"),
                       (b"[1, 2]\n", "its top level is a list")]:
        path.write_bytes(data)
        with pytest.raises(InputError, match=what):
            load_geometry(path)
    with pytest.raises(InputError, match="is a directory, not a spring geometry"):
        load_geometry(tmp_path)


def test_an_empty_set_from_a_pipe_is_still_the_start_of_a_chain(run):
    """Piped empty stdin starts a chain (DESIGN 5); only a file a user named must hold a set."""
    result = run(["stiffness", DATA / "spring_fd.csv"], input="")
    assert result.exit_code == 0, result.stderr
    assert parse_params_text(result.stdout).has("rubber.Ks")
