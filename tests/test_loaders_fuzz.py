"""Random text into the loaders: they raise only the project's own InputError, never anything else."""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import DATA, ROOT

from hem_cli.errors import InputError
from hem_cli.params import parse_params_text
from hem_cli.tables import read_table

KEYS = ["schema", "mount", "rubber", "chamber", "C1", "Ap", "value", "unit", "ogden", "mu", "alpha", "decoupler",
        "contact", "E", "provenance", "stderr", ":", "-", "{", "}", "[", "]", ",", "\n", "  ", "mm^5/N", "1e5", "abc",
        "!!python/object", "&a", "*a", "'", '"', "#", "null", "~", "yes", "2001-01-01", "0x1F", ".inf"]
CSV_BITS = ["stretch", "stress [MPa]", "force", "displacement [mm]", ",", "\n", "#", "1.5", "-2", "nan", "inf", "abc",
            "[", "]", "_MPa", '"', "  ", "1e400", "\t", ";", "0"]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(KEYS) | st.text(max_size=5), max_size=40).map("".join))
def test_params_loader_raises_only_input_errors(text):
    try:
        parse_params_text(text, source="fuzz.yaml")
    except InputError:
        pass


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.sampled_from(CSV_BITS) | st.text(max_size=4), max_size=40).map("".join))
def test_table_loader_raises_only_input_errors(tmp_path, text):
    path = tmp_path / "fuzz.csv"
    path.write_text(text, encoding="utf-8", errors="surrogatepass") if False else path.write_bytes(text.encode("utf-8", "replace"))
    try:
        table = read_table(path)
        for name in ("stretch", "stress", "force", "displacement"):
            table.get(name)
    except InputError:
        pass


# ------------------------------------------------------------------ the YAML readers, spec, geometry, config, options
# Each input is accepted or refused with the project's InputError (exit 3), never anything else.

import math  # noqa: E402

import yaml  # noqa: E402

from hem_cli.io.targets import load_spec_text  # noqa: E402
from hem_cli.fe.geometry import geometry_from_dict, load_geometry  # noqa: E402
from hem_cli.units import parse_quantity, parse_range  # noqa: E402
from hem_cli.yamlio import decode, read_yaml  # noqa: E402

pytestmark = pytest.mark.slow  # hypothesis draws hundreds of inputs per test

SPEC_BITS = ["spec", "targets", "kd", "quantity", "K_dyn", "loss_angle", "K_loss", "statistic", "max", "min", "at",
             "band", "amplitude", "target", "tolerance", ": ", "\n  ", "\n    ", "{", "}", "[", "]", ", ", "1mm", "10Hz",
             "4:15Hz", "10%", "0", "400 N/mm", "25deg", "-5%", "0 N/mm", "1e400", ".nan", "&a ", "*a", "<<: ", "!!str ",
             "hem.spec/1", "hem.spec/9", "'", '"', "#", "~", "- "]
UNITS = ["mm", "m", "N/mm", "N/m", "Hz", "kHz", "deg", "rad", "rad/s", "%", "kPa", "mm^5/N", "1", "-", "", " ",
         "furlong", "m^1e9", "km^400", "(", "**", "1/0", "e", "E5", "nan", "inf"]
TARGET_UNITS = ["m", "Hz", "deg", "N/m", "Pa", "1", "m^5/N", "N*s/m"]
VALUES = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=True),
                   st.text(max_size=8), st.sampled_from(["1mm", "10Hz", "10%", "400 N/mm", "0", "25deg", "2:20Hz"]))
KEY = st.sampled_from(["quantity", "statistic", "amplitude", "band", "at", "min", "max", "target", "tolerance",
                       "name", "schema", "conical", "polygon", "mesh", "points", "tags", "size", "rise",
                       "insert_radius", "value", "unit", "spec", "targets"]) | st.text(max_size=4)
DOCS = st.recursive(VALUES, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(KEY, inner, max_size=5),
                    max_leaves=25)


def _only_input_errors(call, *args, **kwargs):
    try:
        return call(*args, **kwargs)
    except InputError:
        return None


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(SPEC_BITS) | st.text(max_size=4), max_size=40).map("".join))
def test_spec_loader_raises_only_input_errors(text):
    _only_input_errors(load_spec_text, text, "fuzz.yaml")


@settings(max_examples=300, deadline=None)
@given(DOCS)
def test_spec_loader_on_documents(doc):
    _only_input_errors(load_spec_text, yaml.safe_dump({"targets": {"t": doc}}), "fuzz.yaml")
    _only_input_errors(load_spec_text, yaml.safe_dump(doc), "fuzz.yaml")


@settings(max_examples=300, deadline=None)
@given(DOCS)
def test_geometry_loader_on_documents(doc):
    _only_input_errors(geometry_from_dict, doc, source="fuzz.yaml")
    _only_input_errors(geometry_from_dict, {"conical": doc}, source="fuzz.yaml")
    _only_input_errors(geometry_from_dict, {"polygon": {"points": doc, "tags": doc}}, source="fuzz.yaml")


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=64) | st.lists(st.sampled_from([b"a: 1\n", b"\xe9", b"\x00", b"\xff\xfe", b"# c\n", b"-"]),
                                         max_size=10).map(b"".join))
def test_file_bytes_are_text_or_refused(raw):
    text = _only_input_errors(decode, raw, "fuzz.yaml", "spec")
    if text is not None:
        _only_input_errors(read_yaml, text, "fuzz.yaml")


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.sampled_from(SPEC_BITS + KEYS) | st.text(max_size=4), max_size=30).map("".join))
def test_geometry_files_raise_only_input_errors(tmp_path, text):
    path = tmp_path / "g.yaml"
    path.write_bytes(text.encode("utf-8", "replace"))
    _only_input_errors(load_geometry, path)


@settings(max_examples=400, deadline=None)
@given(st.one_of(st.floats(allow_nan=True), st.integers(-10**400, 10**400), st.booleans(),
                 st.tuples(st.sampled_from(["", "-", "+", "1", "0", "2.5", ".5", "1e400", "1e-400", "nan", "x"]),
                           st.sampled_from(["", " "]), st.sampled_from(UNITS)).map("".join)),
       st.sampled_from(TARGET_UNITS))
def test_option_parsers_return_finite_floats_or_refuse(text, target):
    value = _only_input_errors(parse_quantity, text, target, where="--x")
    assert value is None or (isinstance(value, float) and math.isfinite(value))
    pair = _only_input_errors(parse_range, f"0:{text}", target, where="--x")
    assert pair is None or (all(math.isfinite(v) for v in pair) and pair[0] < pair[1])


CONFIG_BITS = ["pipeline: hem.pipeline/1\n", "params: ", "steps:\n", "  - stiffness: ", "  - chamber: {pv: x}\n",
               "sweeps:\n", "  - {freq: '1:5', linear: true}\n", "{fd: x, loss-angle: 4deg, loss_angle: 5deg}\n",
               "spec:\n", "  targets: {a: {quantity: K_dyn, at: 1, amplitude: 1mm, max: 1 N/mm}}\n", "[1, 2]",
               "x.yaml\n", "~\n", "{", "}", ": ", "- ", "\n", "  ", "&a ", "*a", "\x00", "linear: yes"]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.sampled_from(CONFIG_BITS) | st.text(max_size=4), max_size=12).map("".join))
def test_pipeline_config_is_planned_or_refused(tmp_path, text):
    from hem_cli.cli.pipeline import load_plan

    path = tmp_path / "pipe.yaml"
    path.write_bytes(text.encode("utf-8", "replace"))
    _only_input_errors(load_plan, str(path))


BOUNDS = st.sampled_from(["400 N/mm", "25deg", "0", "5", "1e-300 N/m", "5e-324 N/m", "1e308 kN/mm", "10%", "-1 N/mm",
                          "0 N/mm", "2 rad", "1 N/mm", "1000 N/mm", "10 deg", None, True, 5, 1e308])
TARGETS = st.fixed_dictionaries(
    {"quantity": st.sampled_from(["K_dyn", "loss_angle", "K_loss"]), "amplitude": st.sampled_from(["1mm", "1", "2mm"])},
    optional={"statistic": st.sampled_from(["at", "max", "min", "mean"]),
              "at": st.sampled_from(["10Hz", "1", "5Hz", "1000Hz", "0", "-1Hz", None, [1]]),
              "band": st.sampled_from(["1:10Hz", "2:20", "10:1Hz", "0:0", "1:1e9Hz", 5, None]),
              "min": BOUNDS, "max": BOUNDS, "target": BOUNDS,
              "tolerance": st.sampled_from(["10%", "0", "0%", "5", "2 deg", "150 N/mm", "-5%", "10 ppm", "3 rad",
                                            0.1, ".nan", None])})


@pytest.mark.slow
@pytest.mark.cli
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.lists(st.sampled_from(SPEC_BITS) | st.text(max_size=4), max_size=30).map("".join),
                 st.dictionaries(st.text(max_size=3), TARGETS, min_size=1, max_size=2).map(
                     lambda t: yaml.safe_dump({"targets": t}))))
def test_check_command_exits_0_3_or_4(tmp_path, text):
    """Through the CLI: a fuzzed spec on a real sweep is checked (0, or 4 for a missed target) or
    refused with exit 3 and one error line, never an internal error (1) or a traceback."""
    from typer.testing import CliRunner

    from hem_cli.cli import app

    sweep, spec = tmp_path / "sweep.csv", tmp_path / "spec.yaml"
    sweep.write_text("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]\n1,1,400,5\n10,1,600,30\n")
    spec.write_bytes(text.encode("utf-8", "replace"))
    result = CliRunner().invoke(app, ["check", str(sweep), "--spec", str(spec)])
    assert result.exit_code in (0, 3, 4), result.stderr
    assert "Traceback" not in result.stderr and "internal error" not in result.stderr
    if result.exit_code == 3:
        assert sum(line.startswith("hem: error:") for line in result.stderr.splitlines()) == 1


# ------------------------------------------------------------- CSV columns and option values (issue 15)

import math  # noqa: E402
import warnings  # noqa: E402

from hem_cli.tables import parse_header  # noqa: E402
from hem_cli.units import (check_count, check_number, parse_frequency, parse_frequency_range,  # noqa: E402
                           parse_option, parse_option_range)

HEADER_CELLS = ["displacement [mm]", "force [N]", "Force [kN]", "load_N", " force [N]", "stretch", "strain [-]",
                "stress [MPa]", "comment", "comment", "", "x", "time [s]", "nan", '"force [N]"']
SHANGGUAN = ROOT / "configs/shangguan2006.yaml"
CELLS = ["0", "1.5", "-2", "", "nan", "inf", "abc", "1e400", "true"]


def _duplicated(header: list[str]) -> bool:
    keys = [(lambda n: ("q", n) if n else ("t", c))(parse_header(c)[0]) for c in (c.strip() for c in header) if c]
    return len(keys) != len(set(keys))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.sampled_from(HEADER_CELLS), min_size=1, max_size=6),
       st.lists(st.lists(st.sampled_from(CELLS), min_size=1, max_size=7), max_size=5))
def test_table_loader_refuses_exactly_the_duplicate_columns(tmp_path, header, rows):
    import csv

    path = tmp_path / "cols.csv"
    path.write_text(",".join(header) + "\n" + "".join(",".join(r) + "\n" for r in rows))
    with open(path) as fh:
        cells = next(csv.reader([fh.readline().strip()]))
    try:
        table = read_table(path)
        for name in list(table.names):
            table.get(name)
    except InputError as exc:
        if _duplicated(cells):
            assert exc.where == f"{path}:1" and " are both " in exc.what, exc
        return
    assert not _duplicated(cells)


VALUE_BITS = ["1", "-2", "0", "1e999", "1e-320", "nan", "inf", "5", ".5", "e", "mm", "Hz", "kHz", "N", "deg", "kg/m^3",
              " ", ":", "/", "^", "*", "abc", "2.5e3", "%", "m^2", "1:200", ",", "+", "-"]
TEXT = st.lists(st.sampled_from(VALUE_BITS) | st.text(max_size=3), max_size=6).map("".join)


def _finite(*values):
    return all(math.isfinite(v) for v in values)


@settings(max_examples=400, deadline=None)
@given(TEXT)
def test_option_parsers_give_a_finite_value_or_an_input_error_naming_the_option(text):
    calls = [
        lambda: parse_option(text, "m", where="--x", bare="m"),
        lambda: parse_option(text, "m", where="--x", sign="positive", lo=1e-9, hi=0.1),
        lambda: parse_option(text, "N*s/m^5", where="--x", bare="N*s/m^5", sign="non-negative"),
        lambda: parse_option(text, "1", where="--x", bare="1", sign="non-zero"),
        lambda: parse_option_range(text, "Pa", where="--x", bare="Pa"),
        lambda: parse_frequency(text, where="--x"),
        lambda: parse_frequency_range(text, where="--x"),
    ]
    for call in calls:
        try:
            value = call()
        except InputError as exc:
            assert exc.where == "--x" and "np.float64" not in exc.what
            continue
        values = value if isinstance(value, tuple) else (value,)
        assert _finite(*values)
        if isinstance(value, tuple):
            assert value[0] < value[1]


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True) | st.integers(-10**30, 10**30))
def test_number_and_count_checks(value):
    try:
        assert math.isfinite(check_number(value, where="--x", lo=0.0, hi=1.0))
    except InputError as exc:
        assert exc.where == "--x"
    if isinstance(value, int):
        try:
            assert 1 <= check_count(value, where="--n", hi=20000) <= 20000
        except InputError as exc:
            assert exc.where == "--n"


@pytest.fixture(scope="module")
def runner():
    from typer.testing import CliRunner

    from hem_cli.cli import app
    from hem_cli.cli.common import State

    def _run(args):
        State.debug = False
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)  # a numpy warning would be an exit 1
            return CliRunner().invoke(app, [str(a) for a in args])

    return _run


def _accepted_or_refused(result, ok=(0,)):
    assert result.exit_code in (*ok, 3), (result.exit_code, result.stderr)
    if result.exit_code == 3:
        lines = result.stderr.splitlines()
        assert lines[0].startswith("hem: error: ") and len(lines) <= 2, result.stderr
        assert all(line.startswith("hint: ") for line in lines[1:]), result.stderr


@settings(max_examples=60, deadline=None)
@given(TEXT, TEXT)
def test_sweep_options_exit_0_or_3(runner, freq, amplitude):
    _accepted_or_refused(runner(["sweep", SHANGGUAN, "--linear", f"--freq={freq}", f"--amplitude={amplitude}"]))


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["--range", "--at", "--at-force", "--damping"]), TEXT)
def test_stiffness_options_exit_0_or_3(runner, option, value):
    _accepted_or_refused(runner(["stiffness", DATA / "spring_fd.csv", f"{option}={value}"]))


@settings(max_examples=25, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_rtol_and_min_r2_exit_0_3_or_4(runner, value):
    _accepted_or_refused(runner(["params", "diff", SHANGGUAN, SHANGGUAN, f"--rtol={value!r}"]))
    _accepted_or_refused(runner(["chamber", "--pv", DATA / "chamber_pv.csv", f"--min-r2={value!r}"]), ok=(0, 4))
