"""The mount as Nastran bulk data: a frequency-dependent bushing (PBUSH + PBUSHT + TABLED1) per amplitude.

The entries are those of the MSC Nastran Quick Reference Guide (Bulk Data Entries PBUSH, PBUSHT,
TABLED1); Simcenter/NX Nastran's reference and the public ones of Autodesk Nastran
(help.autodesk.com, NSTRN-Reference) and Altair OptiStruct (help.altair.com, Bulk Data Entries)
define the same fields:

    PBUSH   PID  "K"  K1..K6  /  "B"  B1..B6  /  "GE"  GE1..   the nominal values (statics, modes)
    PBUSHT  PID  "K"  TKID1..TKID6  /  "B"  TBID1..TBID6  /  "GE"  TGEID1
            tables of stiffness, viscous damping [force / velocity] and structural damping over
            frequency [Hz]; used in frequency response, with the PBUSH of the same PID
    TABLED1 TID  XAXIS YAXIS  /  x1 y1 x2 y2 ... ENDT    linear interpolation in the table, linear
            extrapolation outside it (from the two end points)

The bushing's complex stiffness in Nastran's frequency response is K(f) (1 + i GE(f)) + i w B(f),
w = 2 pi f, and hem's is K* = K' + i K'' (`hem_cli.export.table`: the settled periodic state's
first harmonic, x = X sin(wt), X the peak). So K(f) = K'(f), and the loss goes either into

    B(f)  = K''(f) / w      (damping "B", the default: defined for any K', per component everywhere)
    GE(f) = K''(f) / K'(f)  (damping "GE": the loss factor, tan of the loss angle; needs K' > 0)

One PID a peak amplitude (pid, pid + 1, ...), each with its two tables (table_id + 2 i for K,
table_id + 2 i + 1 for B or GE). Only the mount's axis, `component` (1, 2 or 3 of the CBUSH's
element system), is filled: the model has nothing to say about the other directions. A GE table
goes in TGEID1 and a nominal GE in GE1, which every variant of PBUSH/PBUSHT reads (element
damping i GE [K], and only the axis has a K). The nominal PBUSH values are the table's first
point (its lowest frequency): what statics and a modal solution's modes use.

Units at the edge: the tables are SI inside (`BushingTables`); `bulk_data` writes them in the unit
system the user names (N-mm-s: N/mm, N*s/mm; SI: N/m, N*s/m; Hz in both, the time unit being s).
Fields are small (8 characters, 8 data fields a line, the continuation lines' first field blank)
or large (16 characters, the name followed by '*', 4 data fields a line, continuation lines
starting with '*'); each real is written with as many digits as its field holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError, NotTrustworthy
from hem_cli.export.table import StiffnessTable

__all__ = ["UNIT_SYSTEMS", "DAMPING_FORMS", "BushingTables", "NastranBushings", "nastran_bushings", "check_choices",
           "check_frequencies",
           "real_field", "card"]

# name -> (stiffness unit, damping unit, the factor from SI: N/m and N*s/m to them)
UNIT_SYSTEMS = {"N-mm-s": ("N/mm", "N*s/mm", 1e-3), "SI": ("N/m", "N*s/m", 1.0)}
DAMPING_FORMS = ("B", "GE")
MAX_ID = 99_999_999  # an integer in an 8-character field


@dataclass(frozen=True)
class BushingTables:
    """One PBUSH/PBUSHT pair, SI: amplitude [m] (peak), frequency (nf,) [Hz], stiffness K' (nf,)
    [N/m], damping (nf,): B = K''/w [N*s/m] or GE = K''/K' [1] (`NastranBushings.damping`), and the
    TABLED1 ids of the two tables."""

    pid: int
    amplitude: float
    frequency: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    stiffness_table_id: int
    damping_table_id: int


@dataclass(frozen=True)
class NastranBushings:
    """The bushings of one export: damping "B" or "GE", the axis `component` (1..3), and one
    `BushingTables` per amplitude of `table` (the sweep they come from)."""

    damping: str
    component: int
    bushings: tuple
    table: StiffnessTable

    def bulk_data(self, units: str, *, large_field: bool = False, comments=()) -> str:
        """The bulk data entries in `units` (a key of UNIT_SYSTEMS), with `comments` as '$' lines
        first; each PBUSH with its PBUSHT and two TABLED1."""
        if units not in UNIT_SYSTEMS:
            raise ValueError(f"units {units!r}: one of {', '.join(UNIT_SYSTEMS)}")
        k_unit, b_unit, factor = UNIT_SYSTEMS[units]
        d_factor = factor if self.damping == "B" else 1.0
        d_unit = b_unit if self.damping == "B" else "1"
        notes = [*comments, f"units: {units}; stiffness K [{k_unit}], "
                 + (f"damping B [{b_unit}]" if self.damping == "B" else "structural damping GE [1]")
                 + f", frequency [Hz]; the mount's axis is component {self.component}"]
        lines = _comment_lines(notes)
        axis = self.component - 1
        for b in self.bushings:
            k, d = b.stiffness * factor, b.damping * d_factor
            d_slot = axis if self.damping == "B" else 0
            lines += _comment_lines([f"amplitude {b.amplitude * 1e3:.6g} mm (peak): PID {b.pid}, K(f) in TABLED1 "
                                     f"{b.stiffness_table_id}, {self.damping}(f) [{d_unit}] in TABLED1 "
                                     f"{b.damping_table_id}"])
            second = [3 + axis]  # the damping row starts a line of its own
            lines += card("PBUSH", [b.pid, "K", *_slot(axis, k[0]), self.damping, *_slot(d_slot, d[0])],
                          large_field, rows=second)
            lines += card("PBUSHT", [b.pid, "K", *_slot(axis, b.stiffness_table_id),
                                     self.damping, *_slot(d_slot, b.damping_table_id)], large_field, rows=second)
            for tid, y in ((b.stiffness_table_id, k), (b.damping_table_id, d)):
                pairs = [v for xy in zip(b.frequency, y) for v in xy]
                lines += card("TABLED1", [tid, "LINEAR", "LINEAR", None, None, None, None, None, *pairs, "ENDT"],
                              large_field)
        return "\n".join(lines) + "\n"


def _comment_lines(texts) -> list:
    """'$' comment lines of at most 72 characters (what every Nastran reads of a line)."""
    import textwrap

    out = []
    for text in texts:
        out += [f"$ {line}" for line in textwrap.wrap(str(text), 70, subsequent_indent="  ")] or ["$"]
    return out


def _slot(index: int, value) -> list:
    """Six fields with `value` at `index` (0-based) and blanks before it (none after: a line ends there)."""
    return [None] * index + [value]


def check_choices(amplitudes: int, *, damping: str, component: int, pid: int, table_id: int) -> None:
    """InputError unless damping is B or GE, component 1..3, and the ids of `amplitudes` bushings
    (pid.., table_id.. two each) fit an 8-character integer field."""
    if damping not in DAMPING_FORMS:
        raise InputError(f"{damping!r} is not B or GE", where="--damping")
    if component not in (1, 2, 3):
        raise InputError(f"component {component}: the mount's axis is a translation, 1, 2 or 3", where="--component")
    for name, first, count in (("--pid", pid, amplitudes), ("--table-id", table_id, 2 * amplitudes)):
        if not (0 < first and first + count - 1 <= MAX_ID):
            raise InputError(f"{first}..{first + count - 1}: ids are integers 1..{MAX_ID} (8 characters)", where=name)


def check_frequencies(frequencies_hz) -> None:
    """InputError unless the table's frequencies increase strictly (TABLED1 reads a repeated x as a
    jump, and x must run one way)."""
    f = np.asarray(frequencies_hz, float)
    if f.size < 2 or np.any(np.diff(f) <= 0):
        raise InputError(f"a TABLED1 needs at least 2 frequencies in increasing order, each once; got "
                         f"{', '.join(f'{v:g}' for v in f[:6])}{' ...' if f.size > 6 else ''} Hz", where="--freq",
                         hint="e.g. --freq 1:200 --points 40, or a list 5,10,20")


def nastran_bushings(table: StiffnessTable, *, damping: str = "B", component: int = 1, pid: int = 1,
                     table_id: int = 1) -> NastranBushings:
    """The PBUSH/PBUSHT/TABLED1 data of `table` (`hem_cli.export.table.stiffness_table`), one PID an
    amplitude. damping "B" (K''/w) or "GE" (K''/K'); component 1..3 the mount's axis in the CBUSH's
    element system; pid, table_id the first ids. InputError for ids that do not fit their field,
    and for GE where K' <= 0 (GE is not defined there: use B); NotTrustworthy where K* is not
    finite."""
    check_choices(table.amplitude.size, damping=damping, component=component, pid=pid, table_id=table_id)
    f = table.frequency
    check_frequencies(f)
    K1, K2 = table.grid("K_storage"), table.grid("K_loss")
    if not (np.all(np.isfinite(K1)) and np.all(np.isfinite(K2))):
        i, j = np.argwhere(~(np.isfinite(K1) & np.isfinite(K2)))[0]
        raise NotTrustworthy(f"K* is not a number at {table.amplitude[i] * 1e3:g} mm, {f[j]:.4g} Hz: a table "
                             "cannot hold it", where="export nastran", hint="leave that point out of --freq")
    if damping == "GE" and np.any(K1 <= 0):
        i, j = np.argwhere(K1 <= 0)[0]
        raise InputError(f"GE = K''/K' needs K' > 0; at {table.amplitude[i] * 1e3:g} mm, {f[j]:.4g} Hz "
                         f"K' = {K1[i, j]:.4g} N/m", where="--damping", hint="use --damping B (K''/w)")
    out = []
    for i, a in enumerate(table.amplitude):
        d = K2[i] / (2 * np.pi * f) if damping == "B" else K2[i] / K1[i]
        out.append(BushingTables(pid + i, float(a), f.copy(), K1[i].copy(), d, table_id + 2 * i, table_id + 2 * i + 1))
    return NastranBushings(damping, component, tuple(out), table)


# ----------------------------------------------------------------- the field format


def real_field(value: float, width: int) -> str:
    """`value` as a Nastran real in at most `width` characters, with as many significant digits as
    fit: a decimal point always, the exponent as E+n or, to save a character, as +n ('1.2346+5')."""
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{v!r} is not a finite number")
    if v == 0.0:
        return "0."
    best, best_err = None, np.inf
    for digits in range(width, 0, -1):  # fixed point: '123.456', '.001234'
        s = f"{v:.{digits - 1}f}"
        if "." not in s:
            s += "."
        s = s.replace("0.", ".", 1) if s.startswith(("0.", "-0.")) else s
        if len(s) <= width and s not in (".", "-.") and float(s) != 0.0:
            err = abs(float(s) - v)
            if err <= best_err:  # the same value in fewer characters: no trailing zeros
                best, best_err = s, err
    for digits in range(width, -1, -1):  # mantissa and exponent: '1.2346+5', '-1.23-12'
        m = f"{v:.{digits}e}"
        mant, exp = m.split("e")
        e = int(exp)
        mant = mant.rstrip("0") if "." in mant else mant + "."
        s = f"{mant}{'+' if e >= 0 else '-'}{abs(e)}"
        if len(s) <= width:
            err = abs(float(f"{mant}e{e}") - v)
            if err < best_err:
                best, best_err = s, err
            break
    if best is None:
        raise ValueError(f"{v!r} does not fit in {width} characters")
    return best


def _field(value, width: int) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(int(value))
    return real_field(value, width)


def card(name: str, fields, large_field: bool = False, rows=None) -> list:
    """The lines of one bulk data entry: `name` in field 1, `fields` from field 2 on (None blank;
    ints as integers, floats as reals, str as text). Small field: 8 data fields a line; large:
    4 a line (two lines a small line). rows: the indices in `fields` that must start a new small
    line (e.g. the "B" row of a PBUSH), else lines are filled."""
    width, per = (16, 4) if large_field else (8, 8)
    fields = list(fields)
    starts = sorted(set(rows or ()))
    logical, row = [], []  # small-field lines of 8 fields
    for i, v in enumerate(fields):
        if (len(row) == 8) or (i in starts and row):
            logical.append(row)
            row = []
        row.append(v)
    logical.append(row)
    lines = []
    head = (name + "*") if large_field else name
    for n, row in enumerate(logical):
        if large_field and n < len(logical) - 1:
            row = row + [None] * (8 - len(row))  # both halves, so that the next row starts a small line
        texts = [_field(v, width) for v in row]
        for k in range(0, max(len(texts), 1), per):
            chunk = texts[k:k + per]
            if any(len(t) > width for t in chunk):
                raise ValueError(f"{name}: a field wider than {width} characters: {chunk}")
            first = head if (n == 0 and k == 0) else ("*" if large_field else "")
            lines.append((f"{first:<8}" + "".join(f"{t:<{width}}" for t in chunk)).rstrip())
    return lines
