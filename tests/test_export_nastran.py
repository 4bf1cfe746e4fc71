"""`hem export nastran`: read back by a bulk-data parser of its own (below: fixed columns, Nastran's
real forms, both field sizes), the PBUSH/PBUSHT/TABLED1 cards give the tables of `hem export table`
within the field's rounding, and Nastran's K (1 + i GE) + i w B rebuilds the closed-form K* of a
linear mount; the CLI writes what the library does; bad input exits 3 (2 for a missing option)
and leaves every file as it was."""

import dataclasses
import functools
import re

import numpy as np
import pytest

from conftest import ROOT, digest
from hem_cli.core.lp_model import viscous_equivalent
from hem_cli.export.nastran import nastran_bushings, real_field
from hem_cli.export.table import stiffness_table
from hem_cli.params import load_params, lp_params
from hem_cli.synthetic.family import family

SET = ROOT / "configs/shangguan2006.yaml"
REAL = re.compile(r"^([+-]?(?:\d+\.\d*|\.\d+))(?:[eEdD]?([+-]\d+)|[eEdD](\d+))?$")


def nastran_value(text):
    """A field as Nastran reads it: blank None, an integer, a real (a decimal point required; the
    exponent as E+n, D+n or a bare +n/-n), else the text."""
    t = text.strip()
    if not t:
        return None
    if re.fullmatch(r"[+-]?\d+", t):
        return int(t)
    m = REAL.match(t)
    if m:
        exponent = m.group(2) or m.group(3) or "0"
        return float(f"{m.group(1)}e{exponent}")
    return t.upper()


def parse_bulk(text):
    """[(name, [fields 2..9 of each small-field line, 8 a line])] of a bulk data deck: '$' lines are
    comments; a line whose first column is blank (small field) or '*' (large field) continues the
    entry above; a name ending in '*' is large field (16-column fields, 4 a line, two lines one
    small-field line); field 10 (columns 73-80) holds continuation marks only."""
    cards = []
    for line in text.splitlines():
        if line.startswith("$") or not line.strip():
            continue
        line = line.ljust(80)[:80]
        head = line[:8].strip()
        large = head.endswith("*") or (head == "*")
        width = 16 if large else 8
        fields = [nastran_value(line[8 + k * width:8 + (k + 1) * width]) for k in range(64 // width)]
        if head and head != "*":
            cards.append((head.rstrip("*").upper(), fields))
        else:
            assert cards, f"a continuation with no entry before it: {line!r}"
            cards[-1][1].extend(fields)
    return cards


def bushings_of(text):
    """{pid: {"K": (component, value), damping: (component, value), tables}} and {tid: (x, y)}."""
    cards = parse_bulk(text)
    tables, props, nominal = {}, {}, {}

    def rows(fields):  # keyword rows: fields 2..9 of the first line, then one small line each
        first, rest = fields[:8], [fields[i:i + 8] for i in range(8, len(fields), 8)]
        pid = first[0]
        out = {first[1]: first[2:8]}
        out.update({r[0]: r[1:7] for r in rest if r[0] is not None})
        return pid, out

    for name, fields in cards:
        if name == "TABLED1":
            tid, xaxis, yaxis = fields[0], fields[1], fields[2]
            assert xaxis == "LINEAR" and yaxis == "LINEAR"
            data = fields[8:]
            end = data.index("ENDT")
            assert end % 2 == 0
            pairs = np.array(data[:end], float).reshape(-1, 2)
            tables[tid] = (pairs[:, 0], pairs[:, 1])
        elif name in ("PBUSH", "PBUSHT"):
            pid, r = rows(fields)
            (props if name == "PBUSHT" else nominal)[pid] = r
    return nominal, props, tables


def component_value(row):
    filled = [(i + 1, v) for i, v in enumerate(row) if v is not None]
    assert len(filled) == 1, row
    return filled[0]


@functools.lru_cache(maxsize=1)
def family_table():
    """A family mount (spring law, seeded), 2 amplitudes x 12 frequencies."""
    return stiffness_table(family(3, "spring", seed=39)[1], np.geomspace(2, 150, 12), np.array([1e-4, 1e-3]))


CASES = [("N-mm-s", "B", False, 1), ("SI", "GE", True, 3), ("N-mm-s", "GE", False, 2), ("SI", "B", True, 1)]


@pytest.mark.parametrize("units,damping,large,component", CASES)
def test_read_back_gives_the_tables_within_the_field_rounding(units, damping, large, component):
    """A family mount (spring law, seeded), 2 amplitudes x 12 frequencies: every K and B/GE value
    read back equals the stiffness table's within 5e-5 (8-character fields hold 5 significant
    digits at least) or 1e-11 (16 characters), in the unit system named, in the component named;
    PBUSH holds the lowest frequency's values; each PBUSHT points at the right tables."""
    table = family_table()
    f = table.frequency
    text = nastran_bushings(table, damping=damping, component=component, pid=7, table_id=100).bulk_data(
        units, large_field=large)
    assert max(len(line) for line in text.splitlines()) <= 72
    nominal, props, tables = bushings_of(text)
    scale = 1e-3 if units == "N-mm-s" else 1.0
    tol = 1e-11 if large else 5e-5
    K1, K2 = table.grid("K_storage"), table.grid("K_loss")
    assert sorted(props) == [7, 8] and sorted(tables) == [100, 101, 102, 103]
    for i, pid in enumerate((7, 8)):
        want_K = K1[i] * scale
        want_D = K2[i] / (2 * np.pi * f) * scale if damping == "B" else K2[i] / K1[i]
        assert component_value(props[pid]["K"]) == (component, 100 + 2 * i)
        assert component_value(props[pid][damping]) == (component if damping == "B" else 1, 101 + 2 * i)
        x, yK = tables[100 + 2 * i]
        _, yD = tables[101 + 2 * i]
        np.testing.assert_allclose(x, f, rtol=tol)
        np.testing.assert_allclose(yK, want_K, rtol=tol)
        np.testing.assert_allclose(yD, want_D, rtol=tol)
        c, k0 = component_value(nominal[pid]["K"])
        assert c == component and k0 == pytest.approx(want_K[0], rel=tol)
        assert component_value(nominal[pid][damping])[1] == pytest.approx(want_D[0], rel=tol)


def test_nastran_complex_stiffness_is_the_closed_form_of_a_linear_mount():
    """No decoupler, Ri2 = 0, a viscous rubber: the model is linear, K* has the closed form of
    DESIGN 4.2; Nastran's K (1 + i GE) + i 2 pi f B from the read-back tables (B from one file, GE
    from another) equals it within 1e-4 at 15 frequencies over 1..300 Hz."""
    p = dataclasses.replace(viscous_equivalent(dataclasses.replace(lp_params(load_params(SET)), chain=None,
                                                                   loss_factor=0.08, Br=0.0), 10.0),
                            decoupler=None, Ri2=0.0)
    f = np.geomspace(1, 300, 15)
    w = 2 * np.pi * f
    closed = (p.Kr + 1j * w * p.Br + (p.Ap ** 2 / p.C1) * (1 / p.C2 - p.Ii * w ** 2 + 1j * w * p.Ri1)
              / (1 / p.C1 + 1 / p.C2 - p.Ii * w ** 2 + 1j * w * p.Ri1))
    table = stiffness_table(p, f, [5e-4])
    for damping in ("B", "GE"):
        _, props, tables = bushings_of(nastran_bushings(table, damping=damping).bulk_data("SI"))
        x, K = tables[props[1]["K"][0]]
        _, D = tables[props[1][damping][0]]
        nastran = K * (1 + 1j * D) if damping == "GE" else K + 1j * 2 * np.pi * x * D
        np.testing.assert_allclose(nastran, closed, rtol=1e-4)


@pytest.mark.parametrize("value", [1.0, -0.5, 2.1234567e5, 1.5e-12, -3.3e12, 199.99999, 6.02e23, 9.99999999e-5])
def test_real_fields_hold_as_many_digits_as_fit(value):
    for width in (8, 16):
        s = real_field(value, width)
        assert len(s) <= width and "." in s
        back = nastran_value(s)
        # at least width - 3 significant digits (sign, point, a 2-digit exponent with its sign take 5)
        assert back == pytest.approx(value, rel=0.5 * 10.0 ** -(width - 6 if value < 0 else width - 5))


def test_cli_writes_what_the_library_does(run, tmp_path):
    out = tmp_path / "mount.bdf"
    res = run(["export", "nastran", SET, "--amplitude", "0.1mm", "--amplitude", "1mm", "--freq", "2:150",
               "--points", "6", "--units", "N-mm-s", "-o", out])
    assert res.exit_code == 0, res.stderr
    assert "2 PBUSH/PBUSHT (PID 1..2)" in res.stderr and res.stdout == ""
    text = out.read_text()
    table = stiffness_table(lp_params(load_params(SET)), np.geomspace(2, 150, 6), [1e-4, 1e-3])
    library = nastran_bushings(table).bulk_data("N-mm-s")

    def cards(t):
        return [line for line in t.splitlines() if not line.startswith("$")]

    assert cards(text) == cards(library)
    assert digest(SET) in text.replace("\n$   ", "") and "hem sweep" in text
    # a bare number is Hz (the documented default), the same cards as with the unit
    res = run(["export", "nastran", SET, "--amplitude", "1mm", "--freq", "5,20", "--units", "SI"])
    res_hz = run(["export", "nastran", SET, "--amplitude", "1mm", "--freq", "5Hz,0.02kHz", "--units", "SI"])
    assert res.exit_code == res_hz.exit_code == 0
    assert cards(res.stdout) == cards(res_hz.stdout) and "frequency [Hz]" in res.stdout


@pytest.mark.parametrize("args,code,message", [
    (["--units", "N-mm-s"], 2, "hem: error: --amplitude: missing option"),
    (["--amplitude", "1mm"], 2, "hem: error: --units: missing option"),
    (["--amplitude", "1mm", "--units", "mm"], 2, "hem: error: --units: 'mm' is not one of 'N-mm-s', 'SI'"),
    (["--amplitude", "1", "--units", "SI"], 3, "hem: error: --amplitude:"),
    (["--amplitude", "1mm", "--units", "SI", "--freq", "5mm:10mm"], 3, "hem: error: --freq:"),
    (["--amplitude", "1mm", "--units", "SI", "--component", "4"], 3, "hem: error: --component:"),
    (["--amplitude", "1mm", "--amplitude", "2mm", "--units", "SI", "--pid", "99999999"], 3, "hem: error: --pid:"),
    (["--amplitude", "1mm", "--units", "SI", "--table-id", "0"], 3, "hem: error: --table-id:"),
    (["--amplitude", "1mm", "--units", "SI", "--pid", "-5"], 3, "hem: error: --pid:"),
    (["--amplitude", "1Hz", "--units", "SI"], 3, "hem: error: --amplitude:"),
    (["--amplitude", "0mm", "--units", "SI"], 3, "hem: error: --amplitude:"),
    (["--amplitude", "1mm", "--units", "SI", "--freq", "nan"], 3, "hem: error: --freq:"),
    (["--amplitude", "1mm", "--units", "SI", "--freq", "200:1"], 3, "hem: error: --freq:"),
    (["--amplitude", "1mm", "--units", "SI", "--damping", "eta"], 2, "hem: error: --damping:"),
    (["--amplitude", "1mm", "--units", "SI", "--freq", "20,5,10"], 3, "hem: error: --freq: a TABLED1 needs"),
    (["--amplitude", "1mm", "--units", "SI", "--freq", "5,5"], 3, "hem: error: --freq: a TABLED1 needs"),
    (["--amplitude", "1mm", "--units", "SI", "--freq", "10"], 3, "hem: error: --freq: a TABLED1 needs"),
])
def test_bad_input_exits_and_writes_nothing(run, tmp_path, args, code, message):
    out = tmp_path / "mount.bdf"
    res = run(["export", "nastran", SET, *args, "--points", "3", "-o", out])
    assert res.exit_code == code and message in res.stderr and res.stderr.count("\n") <= 2, res.stderr
    assert not out.exists()


def test_outputs_that_are_a_folder_or_a_link_to_the_set_are_refused(run, tmp_path):
    copy = tmp_path / "mount.yaml"
    copy.write_text(SET.read_text())
    (tmp_path / "link.bdf").symlink_to(copy)
    before = digest(copy)
    for target in (tmp_path, tmp_path / "link.bdf"):
        res = run(["export", "nastran", copy, "--amplitude", "1mm", "--units", "SI", "-o", target])
        assert res.exit_code == 3 and res.stderr.startswith("hem: error: -o:"), res.stderr
    assert digest(copy) == before


def test_an_input_is_never_overwritten(run, tmp_path):
    copy = tmp_path / "mount.yaml"
    copy.write_text(SET.read_text())
    before = digest(copy)
    res = run(["export", "nastran", copy, "--amplitude", "1mm", "--units", "SI", "--points", "3", "-o", copy])
    assert res.exit_code == 3 and "an input is never overwritten" in res.stderr and digest(copy) == before


def test_ge_needs_a_positive_storage_stiffness():
    """GE = K''/K' is not defined where K' <= 0: refused with the hint to use B (a table with a
    negative storage stiffness made by hand; no mount of the family has one)."""
    from hem_cli.errors import InputError

    table = stiffness_table(family(2, "stop", seed=5)[0], [10.0, 20.0], [1e-3])
    r = table.result
    broken = dataclasses.replace(table, result=dataclasses.replace(r, K_storage=-np.abs(r.K_storage)))
    with pytest.raises(InputError, match="K' > 0") as e:
        nastran_bushings(broken, damping="GE")
    assert "--damping B" in e.value.hint
    assert nastran_bushings(broken, damping="B").bushings[0].damping[0] > 0


def test_a_table_with_a_point_that_is_not_a_number_is_not_written():
    from hem_cli.errors import NotTrustworthy

    table = stiffness_table(family(2, "stop", seed=5)[0], [10.0, 20.0], [1e-3])
    r = table.result
    broken = dataclasses.replace(table, result=dataclasses.replace(r, K_loss=np.array([r.K_loss[0], np.nan])))
    with pytest.raises(NotTrustworthy, match="20 Hz"):
        nastran_bushings(broken)


def test_a_hysteretic_rubber_exports_as_it_is(run, tmp_path):
    """The frequency domain takes a loss factor as it is (no conversion, unlike the FMU and the
    state-space models): the file is written (exit 0), its GE is the set's K''/K', and it is at
    least the rubber's part, eta Kr / K' (the fluid only adds loss)."""
    from export_mounts import EXAMPLE, write_set

    params = write_set(tmp_path / "mount.yaml", EXAMPLE)
    hysteretic = tmp_path / "eta.yaml"
    hysteretic.write_text(params.read_text().replace(f"Br: {EXAMPLE.Br!r} N*s/m", "loss_factor: 0.07"))
    res = run(["export", "nastran", hysteretic, "--amplitude", "0.1mm", "--freq", "1,2", "--units", "SI",
               "--damping", "GE"])
    assert res.exit_code == 0, res.stderr
    assert "convert" not in res.stderr
    table = stiffness_table(lp_params(load_params(hysteretic)), [1.0, 2.0], [1e-4])
    _, props, tables = bushings_of(res.stdout)
    _, ge = tables[props[1]["GE"][0]]
    np.testing.assert_allclose(ge, table.grid("K_loss")[0] / table.grid("K_storage")[0], rtol=5e-5)
    assert ge[0] > 0.07 * EXAMPLE.Kr / table.grid("K_storage")[0, 0]  # at least the rubber's loss
