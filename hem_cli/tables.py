"""CSV tables in, SI arrays out (DESIGN section 3).

A header is a quantity name and its unit, `stress [MPa]`, `stress (MPa)` or the suffix form
`nominal_stress_MPa`. Names are matched case-insensitively against the aliases in `QUANTITIES`;
units are pint's and never guessed: a dimensional column without a unit is an error unless the
caller passes the unit (the CLI's `--unit NAME=UNIT`). Lines starting with `#` are comments.
Errors name the file and the line, counted from 1 as an editor does.

Reading uses pyarrow's CSV reader (fast on 10^7 rows): an all-numeric file becomes an arrow
table of float64 columns, and `get` converts one column with a single pass (copy and unit
factor together) into a new float64 array, with no pandas frame in between. Anything else (text
in a number column, ragged rows) goes through pandas, with the C engine for files with comment
lines inside the data, so the error messages are the same either way.

A column appears once: two headers that are the same text, or that name the same quantity
(`force [N]` and `Force [kN]`), are an error naming both positions.

Bounded resources: a file is at most MAX_FILE_BYTES (512 MiB, from its size on disk, before it
is opened), has at most MAX_COLUMNS columns (header handling is linear in them), no line longer
than MAX_LINE_BYTES (1 MiB) and at most MAX_VALUES data values (rows x columns: 10^7 rows of 5
columns), or fewer rows where the caller says so (`max_rows`). The readers take a whole file at
once, so one streaming pass over the bytes counts its lines and their lengths first, wherever
the file is large enough to break a limit. Peak memory: about 1.6 times a numeric file, 4 times
one with text columns, under 1.8 GB at the limits (benchmarks/bench_table_memory.py).
"""

from __future__ import annotations

import csv
import itertools
import math
import re
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from hem_cli.errors import InputError
from hem_cli.units import DIMENSIONLESS, conversion_factor, quoted, to_si

# canonical name -> (unit the caller receives, aliases)
QUANTITIES: dict[str, tuple[str, tuple[str, ...]]] = {
    "stretch": (DIMENSIONLESS, ("stretch", "lambda", "stretch_ratio")),
    "strain": (DIMENSIONLESS, ("strain", "engineering_strain", "eng_strain", "nominal_strain")),
    "stress": ("Pa", ("stress", "nominal_stress", "engineering_stress")),
    "force": ("N", ("force", "load")),
    "displacement": ("m", ("displacement", "disp", "deflection", "x", "x_r", "stroke", "s")),
    "pressure": ("Pa", ("pressure", "p")),
    "volume": ("m^3", ("volume", "v", "volume_change", "dv", "v_r")),
    "time": ("s", ("time", "t")),
    "dp": ("Pa", ("dp", "delta_p", "pressure_difference", "p1_minus_p2")),
    "p1": ("Pa", ("p1", "upper_pressure")),
    "p2": ("Pa", ("p2", "lower_pressure")),
    "q": ("m^3/s", ("q", "flow", "flow_rate", "qi", "qd")),
    "frequency": ("Hz", ("frequency", "freq")),
    "amplitude": ("m", ("amplitude", "amp")),
    "K_storage": ("N/m", ("k_storage", "storage_stiffness", "k'")),
    "K_loss": ("N/m", ("k_loss", "loss_stiffness", "k''")),
    "K_dyn": ("N/m", ("k_dyn", "kd", "dynamic_stiffness", "k_dynamic")),
    "loss_angle": ("deg", ("loss_angle", "phase", "phi")),
    "distortion": (DIMENSIONLESS, ("distortion",)),
    "residual": (DIMENSIONLESS, ("residual",)),
    "decoupler_offset": (DIMENSIONLESS, ("decoupler_offset",)),
}
MAX_FILE_BYTES = 512 * 2**20  # size on disk, checked before the file is opened
MAX_COLUMNS = 1000
MAX_LINE_BYTES = 2**20  # any line: comment, header or data row
MAX_VALUES = 50_000_000  # data rows x columns: 10^7 rows of 5 columns, 0.4 GB as float64
# the cells read as missing (NaN): pandas' default markers, so both readers agree
NULL_MARKERS = ("", "#N/A", "#N/A N/A", "#NA", "-1.#IND", "-1.#QNAN", "-NaN", "-nan", "1.#IND", "1.#QNAN",
                "<NA>", "N/A", "NA", "NULL", "NaN", "None", "n/a", "nan", "null")

_ALIAS = {alias: name for name, (_, aliases) in QUANTITIES.items() for alias in aliases}
_COERCE_ROWS = 2**20  # rows of a text column converted to numbers at a time
_SHOWN_COLUMNS = 12  # columns a "no such column" message lists
_BRACKETED = re.compile(r"^(.*?)\s*[\[(]\s*(.*?)\s*[\])]\s*$")


def _normalise_name(name: str) -> str:
    return re.sub(r"[\s\-]+", "_", name.strip().lower())


def parse_header(header: str) -> tuple[str | None, str | None]:
    """`'stress [MPa]'` -> ('stress', 'MPa'); `'nominal_stress_MPa'` -> ('stress', 'MPa').

    Returns (canonical name or None, unit or None).
    """
    m = _BRACKETED.match(header)
    if m:
        return _ALIAS.get(_normalise_name(m.group(1))), m.group(2)
    whole = _normalise_name(header)
    if whole in _ALIAS:
        return _ALIAS[whole], None
    parts = header.strip().split("_")
    for k in range(len(parts) - 1, 0, -1):
        name = _ALIAS.get(_normalise_name("_".join(parts[:k])))
        if name:
            return name, "_".join(parts[k:])
    return None, None


@dataclass(frozen=True)
class Table:
    """A CSV file read into memory; `get`/`require` return validated SI arrays."""

    path: str
    data: object  # the raw numbers: a pyarrow.Table (all-numeric file, fast path) or a pandas.DataFrame
    names: Mapping[str, str]  # canonical name -> header in the file
    units: Mapping[str, str | None]  # canonical name -> unit from the header or override
    header_line: int
    _line_cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def frame(self):
        """The raw numbers as a pandas.DataFrame (converted on first use when read by pyarrow)."""
        if not _is_arrow(self.data):
            return self.data
        if "frame" not in self._line_cache:
            self._line_cache["frame"] = self.data.to_pandas()
        return self._line_cache["frame"]

    @property
    def n_rows(self) -> int:
        return len(self.data)

    def has(self, name: str) -> bool:
        return name in self.names

    def line_of(self, row: int) -> int:
        """Physical 1-based line of data row `row` (comments and blank lines skipped); without the
        table of all lines (`lines`), one pass over the file that keeps nothing."""
        lines = self._line_cache.get("lines")
        if lines is None:
            lines = _data_line_numbers(self.path, self.header_line)
            return next(itertools.islice(lines, row, None), self.header_line + 1 + row)
        return lines[row] if row < len(lines) else self.header_line + 1 + row

    def lines(self) -> tuple[int, ...]:
        """Physical 1-based lines of all data rows."""
        if "lines" not in self._line_cache:
            self._line_cache["lines"] = array("q", _data_line_numbers(self.path, self.header_line))
        return tuple(self.line_of(i) for i in range(self.n_rows))

    def require(self, *names: str, what: str | None = None):
        """The first of `names` present, as (name, SI array); InputError if none is."""
        for name in names:
            if name in self.names:
                return name, self.get(name)
        wanted = " or ".join(f"'{n} [{QUANTITIES[n][0]}]'" if QUANTITIES[n][0] != DIMENSIONLESS else f"'{n}'" for n in names)
        columns = _column_names(self.data)
        found = ", ".join(repr(c) for c in columns[:_SHOWN_COLUMNS])
        if len(columns) > _SHOWN_COLUMNS:
            found += f" and {len(columns) - _SHOWN_COLUMNS} more"
        raise InputError(
            f"no {what or names[0]} column (found {found})",
            where=f"{self.path}:{self.header_line}",
            hint=f"name a column {wanted}",
        )

    def get(self, name: str):
        """SI float64 array of the column for quantity `name`, or None if absent.

        The array is new on every call (never a view of the table), so the caller may change it in place.
        """
        import numpy as np

        if name not in self.names:
            return None
        header = self.names[name]
        target, _ = QUANTITIES[name]
        unit = self.units.get(name)
        if unit is None and target != DIMENSIONLESS:
            raise InputError(
                f"column '{header}' has no unit",
                where=f"{self.path}:{self.header_line}",
                hint=f"write e.g. '{name} [{target}]' in the header, or pass --unit {name}=UNIT",
            )
        if _is_arrow(self.data):
            return self._get_arrow(header, unit, target)
        import pandas as pd  # a file with text or comments inside: read by pandas

        col = self.data[header]
        if not pd.api.types.is_numeric_dtype(col) or pd.api.types.is_bool_dtype(col):
            values = self._coerce(col, header)
        else:
            values = col.to_numpy(dtype=float)
        finite = np.isfinite(values)
        if not finite.all():
            row = int(np.flatnonzero(~finite)[0])
            shown = "NaN or an empty cell" if np.isnan(values[row]) else f"{values[row]}"
            raise InputError(f"column '{header}' holds {shown}", where=f"{self.path}:{self.line_of(row)}")
        try:
            out = to_si(values, unit or DIMENSIONLESS, target)
        except InputError as exc:
            raise InputError(f"column '{header}': {exc.what}", where=f"{self.path}:{self.header_line}", hint=exc.hint) from None
        return out.copy() if out is values else out  # factor 1: values may be a view of the frame

    def _coerce(self, col, header: str):
        """A text (or bool) column as float64, slice by slice (pandas makes a Python object of
        every cell it converts); InputError naming the line of the first cell that is no number."""
        import numpy as np
        import pandas as pd

        values = np.empty(len(col))
        for start in range(0, len(col), _COERCE_ROWS):
            part = col.iloc[start:start + _COERCE_ROWS]
            coerced = pd.to_numeric(part, errors="coerce")
            bad = (coerced.isna() & part.notna()).to_numpy()
            if bad.any():
                row = start + int(np.flatnonzero(bad)[0])
                raise InputError(f"'{col.iloc[row]}' in column '{header}' is not a number", where=f"{self.path}:{self.line_of(row)}")
            values[start:start + len(part)] = coerced.to_numpy(dtype=float)
        return values

    def _get_arrow(self, header: str, unit: str | None, target: str):
        """`get` for a numeric arrow column: nulls (empty cells, 'nan') and non-finite values are
        errors naming the line; copy and unit factor in one pass, chunk by chunk (in cache)."""
        import numpy as np

        column = self.data.column(header)
        if column.null_count:
            row = int(np.flatnonzero(column.is_null().to_numpy(zero_copy_only=False))[0])
            raise InputError(f"column '{header}' holds NaN or an empty cell", where=f"{self.path}:{self.line_of(row)}")
        try:
            factor = conversion_factor(unit or DIMENSIONLESS, target)
        except InputError as exc:
            raise InputError(f"column '{header}': {exc.what}", where=f"{self.path}:{self.header_line}", hint=exc.hint) from None
        out = np.empty(len(column))
        i = 0
        for chunk in column.chunks:
            raw = _float64_view(chunk)
            part = out[i:i + raw.size]
            if factor == 1.0:
                part[...] = raw
            else:
                np.multiply(raw, factor, out=part)
            # a finite sum means every value is finite (an overflowing sum only costs the exact check)
            if not math.isfinite(float(part.sum())) and not np.isfinite(part).all():
                row = i + int(np.flatnonzero(~np.isfinite(part))[0])
                shown = f"{raw[row - i]}"
                raise InputError(f"column '{header}' holds {shown}", where=f"{self.path}:{self.line_of(row)}")
            i += raw.size
        return out


def _float64_view(chunk):
    """The values of a float64 pyarrow array without nulls as a read-only numpy view of its data
    buffer (no copy; unlike Array.to_numpy, which imports pandas, half a second of a command's
    start)."""
    import numpy as np

    return np.frombuffer(chunk.buffers()[1], dtype=np.float64, count=len(chunk), offset=8 * chunk.offset)


def read_table(path: str | Path, *, units: Mapping[str, str] | None = None, max_rows: int | None = None) -> Table:
    """Read a CSV file; `units` maps canonical names to units for headers that lack one (--unit);
    `max_rows` is the caller's own limit on the data rows (what its computation can hold).

    The limits of the module docstring are checked first, in this order: size on disk, header
    (line length, column count, duplicate columns), number of values and rows; then the data are
    parsed.
    """
    path = str(path)
    size = _file_size(path)
    header_line, header = _read_header(path)
    _check_header(header, path, header_line)
    frame = _read_frame(path, size, header_line, header, max_rows)
    if len(frame) == 0:
        raise InputError("no data rows below the header", where=f"{path}:{header_line}")
    if len(frame) > _row_limit(len(header), max_rows):
        raise _too_many_rows(path, len(header), max_rows)

    names: dict[str, str] = {}
    found_units: dict[str, str | None] = {}
    for col in _column_names(frame):
        name, unit = parse_header(str(col))
        if name is None:
            continue
        if name in names:
            raise InputError(f"columns '{names[name]}' and '{col}' are both {name}", where=f"{path}:{header_line}")
        names[name] = str(col)
        found_units[name] = unit or None
    for name, unit in (units or {}).items():
        if name not in QUANTITIES:
            raise InputError(f"unknown quantity '{name}' in a unit override", where="--unit",
                             hint="known: " + ", ".join(QUANTITIES))
        if name in names:
            if found_units[name] and found_units[name] != unit:
                raise InputError(
                    f"column '{names[name]}' already has unit '{found_units[name]}'; the override says '{unit}'",
                    where=f"{path}:{header_line}",
                )
            found_units[name] = unit
    return Table(path, frame, names, found_units, header_line)


def _mib(n_bytes: int) -> str:
    return f"{n_bytes / 2**20:.4g} MiB"


def _file_size(path: str) -> int:
    """Size in bytes of a regular file no larger than MAX_FILE_BYTES; InputError otherwise."""
    from hem_cli.files import regular_file

    try:
        info = regular_file(path, "CSV file", why="; hem reads a CSV file more than once")
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", where=path) from None
    if info.st_size > MAX_FILE_BYTES:
        raise InputError(f"the file is {_mib(info.st_size)}; hem reads CSV files up to {_mib(MAX_FILE_BYTES)}",
                         where=path, hint="split it into shorter files, or drop the columns hem does not use")
    return info.st_size


def _read_header(path: str) -> tuple[int, list[str]]:
    """(1-based line, cells) of the header: the first line that is neither blank nor a # comment."""
    try:
        with open(path, encoding="utf-8-sig") as fh:  # a byte-order mark is no part of the first name
            number = 0
            while line := fh.readline(MAX_LINE_BYTES + 1):
                number += 1
                if len(line) > MAX_LINE_BYTES:
                    raise _long_line(path, number)
                stripped = line.strip()
                if stripped and not stripped.startswith("#"):
                    try:  # strict: a quoted name must close on its line (else it runs on into the data)
                        return number, next(csv.reader([stripped], strict=True))
                    except csv.Error as exc:
                        raise InputError(f"the header is not one line of CSV: {exc}", where=f"{path}:{number}") from None
    except UnicodeDecodeError:
        raise InputError("not a UTF-8 text file", where=path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", where=path) from None
    raise InputError("file is empty (no header line)", where=path)


def _long_line(path: str, number: int) -> InputError:
    return InputError(f"line longer than {_mib(MAX_LINE_BYTES)}; hem reads lines up to that length",
                      where=f"{path}:{number}")


def _check_header(header: list[str], path: str, line: int) -> None:
    """At most MAX_COLUMNS columns, and no column twice: the same text, or the same quantity.

    Columns are named by their 1-based position. One pass with a dict: linear in the columns.
    """
    where = f"{path}:{line}"
    if len(header) > MAX_COLUMNS:
        raise InputError(f"{len(header)} columns; hem reads at most {MAX_COLUMNS}", where=where,
                         hint="drop the columns hem does not use")
    seen: dict[tuple[str, str], int] = {}
    for position, cell in enumerate(header, start=1):
        text = cell.strip()
        if not text:
            continue  # an unnamed column (a trailing comma) names nothing
        name, _ = parse_header(text)
        key = ("quantity", name) if name else ("text", text)
        if key not in seen:
            seen[key] = position
            continue
        first = seen[key]
        before = header[first - 1].strip()
        what = (f"are both {quoted(text)}" if before == text
                else f"({quoted(before)} and {quoted(text)}) are both the quantity {name}")
        raise InputError(f"columns {first} and {position} {what}", where=where,
                         hint="each column appears once: delete or rename one of them")


def _row_limit(n_columns: int, max_rows: int | None) -> int:
    """The most data rows a file of `n_columns` may have: MAX_VALUES, and the caller's `max_rows`."""
    by_values = MAX_VALUES // max(n_columns, 1)
    return by_values if max_rows is None else min(by_values, max_rows)


def _too_many_rows(path: str, n_columns: int, max_rows: int | None) -> InputError:
    limit = _row_limit(n_columns, max_rows)
    if limit == max_rows:
        return InputError(f"more than {limit:,} data rows; this command reads at most {limit:,}", where=path,
                          hint="thin it out (every k-th row), or split it")
    return InputError(f"more than {limit:,} rows of {n_columns} column{'s' if n_columns > 1 else ''}; hem reads at "
                      f"most {MAX_VALUES:,} values (rows x columns)", where=path,
                      hint="split it into shorter files, or drop the columns hem does not use")


def _check_values(path: str, size: int, header_line: int, n_columns: int, max_rows: int | None) -> None:
    """One streaming pass over the bytes: no line longer than MAX_LINE_BYTES, and no more rows than
    `_row_limit` (lines below the header; comment lines count, an upper bound). The guard of the
    pandas readers, which read a whole file at once.

    A file no larger than MAX_LINE_BYTES cannot break the first limit and is not read (its rows are
    counted once parsed).
    """
    if size <= MAX_LINE_BYTES:
        return
    limit = _row_limit(n_columns, max_rows)
    lines = 0  # line breaks seen so far
    run = 0  # bytes since the last line break
    with open(path, "rb") as fh:
        while chunk := fh.read(MAX_LINE_BYTES):
            first = chunk.find(b"\n")
            if first < 0:
                run += len(chunk)
                if run > MAX_LINE_BYTES:
                    raise _long_line(path, lines + 1)
                continue
            if run + first > MAX_LINE_BYTES:
                raise _long_line(path, lines + 1)
            lines += chunk.count(b"\n")
            run = len(chunk) - chunk.rfind(b"\n") - 1
            if lines - header_line + (run > 0) > limit:
                raise _too_many_rows(path, n_columns, max_rows)


def _is_arrow(data) -> bool:
    return type(data).__module__.startswith("pyarrow")


def _column_names(data) -> list:
    return list(data.column_names) if _is_arrow(data) else list(data.columns)


def _read_arrow(path: str, header_line: int, header: list[str]):
    """An all-numeric file as a pyarrow.Table of float64 columns named `header` (NULL_MARKERS are
    missing values), else None (text, comment lines inside the data, ragged rows, a line longer
    than a block): the pandas readers decide then. The column types are given, not inferred: half
    the time and half the memory of an inferring read (0.9 s and 0.58 GB for a 10^7-row record)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    if any(not name.strip() for name in header):
        return None
    try:
        return pacsv.read_csv(path, read_options=pacsv.ReadOptions(skip_rows=header_line, column_names=header),
                              convert_options=pacsv.ConvertOptions(
                                  null_values=list(NULL_MARKERS), strings_can_be_null=True,
                                  column_types={name: pa.float64() for name in header}))
    except Exception:  # pyarrow raises several kinds on what it cannot read as numbers
        return None
    finally:
        pa.default_memory_pool().release_unused()  # the parse buffers back to the OS


def _read_frame(path: str, size: int, header_line: int, header: list[str], max_rows: int | None):
    """The data below the header: a pyarrow.Table (all numbers, `_read_arrow`) or a pandas.DataFrame.

    Either reader takes the whole file at once, so `_check_values` bounds it first wherever the
    file could break a limit: its rows where its size allows more than `_row_limit` of them (a
    row of n columns takes at least max(n, 2) bytes), its lines before pandas reads it.
    """
    counted = size + 1 > _row_limit(len(header), max_rows) * max(len(header), 2)
    if counted:
        _check_values(path, size, header_line, len(header), max_rows)
    table = _read_arrow(path, header_line, header)
    if table is not None and table.num_rows:
        return table
    if not counted:
        _check_values(path, size, header_line, len(header), max_rows)
    import pandas as pd  # only where pyarrow's all-numbers read does not serve

    n_comment = header_line - 1
    try:
        frame = pd.read_csv(path, skiprows=n_comment, engine="pyarrow")
    except Exception:  # comment lines inside the data, ragged rows: let the C engine say what
        frame = None
    textual = frame is not None and not all(pd.api.types.is_numeric_dtype(d) for d in frame.dtypes)
    if frame is not None and not (textual and _has_inner_comment(path, n_comment)):
        return frame
    try:
        return pd.read_csv(path, skiprows=n_comment, comment="#", skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"malformed CSV: {str(exc).strip().splitlines()[-1]}", where=path) from None


def _has_inner_comment(path: str, n_comment: int) -> bool:
    with open(path, encoding="utf-8") as fh:
        for i, line in enumerate(fh):
            if i > n_comment and line.lstrip().startswith("#"):
                return True
    return False


def _data_line_numbers(path: str, header_line: int):
    """The 1-based line numbers of the data rows (what pandas reads after the header), one by one."""
    with open(path, encoding="utf-8", errors="replace") as fh:
        for number, line in enumerate(fh, start=1):
            if number <= header_line:
                continue
            stripped = line.strip()
            if stripped and not stripped.startswith("#"):
                yield number
