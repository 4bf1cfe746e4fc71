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
