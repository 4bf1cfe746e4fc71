import numpy as np
import pytest

from hem_cli.errors import InputError
from hem_cli.tables import parse_header, read_table
from hem_cli.units import format_quantity, parse_quantity, parse_range, to_si


def test_units_convert_to_si_and_back():
    assert parse_quantity("1.6e5 mm^5/N", "m^5/N") == 1.6e-10
    assert parse_quantity("2mm", "m") == 0.002
    assert parse_quantity("5 deg", "rad") == pytest.approx(np.pi / 36)
    assert parse_quantity(3.0, "m", default="m") == 3.0  # a bare number only with a documented default
    assert parse_quantity("10", "Hz") == 10.0  # a bare frequency is Hz
    assert to_si(np.array([1.0, 2.0]), "cm3/s", "m^3/s") == pytest.approx([1e-6, 2e-6])
    assert format_quantity(2.903e5, "N/mm") == "290.3 N/mm"
    assert parse_range("0:5mm", "m") == (0.0, 0.005)
    assert parse_range("-2mm:3mm", "m") == (-0.002, 0.003)


@pytest.mark.parametrize("text,msg", [("5 N", "dimension"), ("5 furlongz", "unknown unit"), ("abc", "not a number")])
def test_units_errors_name_the_option(text, msg):
    with pytest.raises(InputError, match=msg) as err:
        parse_quantity(text, "m", where="--at")
    assert err.value.where == "--at"


def test_range_must_be_ordered():
    with pytest.raises(InputError, match="empty"):
        parse_range("5:1mm", "m")


@pytest.mark.parametrize(
    "header,expected",
    [
        ("stress [MPa]", ("stress", "MPa")),
        ("nominal_stress_MPa", ("stress", "MPa")),
        ("Force (kN)", ("force", "kN")),
        ("q_cm3/s", ("q", "cm3/s")),
        ("stretch", ("stretch", None)),
        ("K_dyn [N/mm]", ("K_dyn", "N/mm")),
        ("unrelated", (None, None)),
    ],
)
def test_headers(header, expected):
    assert parse_header(header) == expected


def test_read_table_converts_and_skips_comments(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("# synthetic\nstretch,nominal_stress_MPa\n1.0,0\n# a comment inside\n1.5,0.25\n")
    table = read_table(path)
    assert table.get("stretch") == pytest.approx([1.0, 1.5])
    assert table.get("stress") == pytest.approx([0.0, 0.25e6])
    assert table.lines() == (3, 5)


def test_read_table_unit_override(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("displacement,force\n1,2\n")
    assert read_table(path, units={"displacement": "mm", "force": "kN"}).get("force") == pytest.approx([2000.0])
    with pytest.raises(InputError, match="no unit") as err:
        read_table(path).get("force")
    assert "--unit force=UNIT" in err.value.hint


@pytest.mark.parametrize(
    "text,match,line",
    [
        ("", "empty", None),
        ("stretch,stress [MPa]\n", "no data rows", 1),
        ("stretch,stress [MPa]\n1,0\n1.2,abc\n", "'abc' in column 'stress \\[MPa\\]' is not a number", 3),
        ("stretch,stress [MPa]\n1,0\n1.2,nan\n", "NaN", 3),
        ("stretch,stress [MPa]\n1,0\n1.2,inf\n", "inf", 3),
        ("stretch,stress [furlongz]\n1,0\n", "unknown unit", 1),
        ("stretch,stress [mm]\n1,0\n", "dimension", 1),
    ],
)
def test_read_table_errors_name_file_and_line(tmp_path, text, match, line):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as err:
        read_table(path).get("stress")
    assert str(path) in str(err.value)
    if line is not None:
        assert err.value.where == f"{path}:{line}"


def test_missing_file_and_missing_column(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_table(tmp_path / "nope.csv")
    path = tmp_path / "t.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(InputError, match="no stress column") as err:
        read_table(path).require("stress")
    assert "stress [Pa]" in err.value.hint


def test_large_file_reads_fast_path(tmp_path):
    path = tmp_path / "big.csv"
    n = 200_000
    x = np.arange(n) * 1e-4
    np.savetxt(path, np.column_stack([x, 2 * x]), delimiter=",", header="time [s],dp [kPa]", comments="")
    table = read_table(path)
    assert table.n_rows == n
    assert table.get("dp")[-1] == pytest.approx(2 * x[-1] * 1e3)
