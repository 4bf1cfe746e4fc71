"""CSV tables in, SI arrays out (DESIGN section 3).

A header is a quantity name and its unit, `stress [MPa]`, `stress (MPa)` or the suffix form
`nominal_stress_MPa`. Names are matched case-insensitively against the aliases in `QUANTITIES`;
units are pint's and never guessed: a dimensional column without a unit is an error unless the
caller passes the unit (the CLI's `--unit NAME=UNIT`). Lines starting with `#` are comments.
Errors name the file and the line, counted from 1 as an editor does.

Reading uses pyarrow's CSV reader where it is installed (fast on 10^7 rows): an all-numeric file
stays an arrow table, and `get` converts one column with a single pass (copy and unit factor
together) into a new float64 array, with no pandas frame in between. Anything else (text in a
number column, duplicated headers, ragged rows) goes through pandas, with the C engine for files
with comment lines inside the data, so the error messages are the same either way.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from hem_cli.errors import InputError
from hem_cli.units import DIMENSIONLESS, conversion_factor, to_si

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
_ALIAS = {alias: name for name, (_, aliases) in QUANTITIES.items() for alias in aliases}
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
        """Physical 1-based line of data row `row` (comments and blank lines skipped)."""
        if "lines" not in self._line_cache:
            self._line_cache["lines"] = _data_lines(self.path, self.header_line)
        lines = self._line_cache["lines"]
        return lines[row] if row < len(lines) else self.header_line + 1 + row

    def lines(self) -> tuple[int, ...]:
        return tuple(self.line_of(i) for i in range(self.n_rows))

    def require(self, *names: str, what: str | None = None):
        """The first of `names` present, as (name, SI array); InputError if none is."""
        for name in names:
            if name in self.names:
                return name, self.get(name)
        wanted = " or ".join(f"'{n} [{QUANTITIES[n][0]}]'" if QUANTITIES[n][0] != DIMENSIONLESS else f"'{n}'" for n in names)
        found = ", ".join(repr(c) for c in _column_names(self.data))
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
        import pandas as pd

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
        col = self.data[header]
        if not pd.api.types.is_numeric_dtype(col) or pd.api.types.is_bool_dtype(col):
            coerced = pd.to_numeric(col, errors="coerce")
            bad = coerced.isna() & col.notna()
            if bad.any():
                row = int(np.flatnonzero(bad.to_numpy())[0])
                raise InputError(f"'{col.iloc[row]}' in column '{header}' is not a number", where=f"{self.path}:{self.line_of(row)}")
            col = coerced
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
            raw = chunk.to_numpy(zero_copy_only=False)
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


def read_table(path: str | Path, *, units: Mapping[str, str] | None = None) -> Table:
    """Read a CSV file; `units` maps canonical names to units for headers that lack one."""
    import pandas as pd

    path = str(path)
    try:
        with open(path, encoding="utf-8") as fh:
            n_comment = 0
            header = None
            for line in fh:
                stripped = line.strip()
                if not stripped or stripped.startswith("#"):
                    n_comment += 1
                    continue
                header = stripped
                break
    except FileNotFoundError:
        raise InputError("file not found", where=path) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a CSV file", where=path) from None
    except UnicodeDecodeError:
        raise InputError("not a UTF-8 text file", where=path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", where=path) from None
    if header is None:
        raise InputError("file is empty (no header line)", where=path)
    header_line = n_comment + 1
    frame = _read_frame(path, n_comment)
    if len(frame) == 0:
        raise InputError("no data rows below the header", where=f"{path}:{header_line}")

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
            raise InputError(f"unknown quantity '{name}' in a unit override", hint="known: " + ", ".join(QUANTITIES))
        if name in names:
            if found_units[name] and found_units[name] != unit:
                raise InputError(
                    f"column '{names[name]}' already has unit '{found_units[name]}'; the override says '{unit}'",
                    where=f"{path}:{header_line}",
                )
            found_units[name] = unit
    return Table(path, frame, names, found_units, header_line)


def _is_arrow(data) -> bool:
    return type(data).__module__.startswith("pyarrow")


def _column_names(data) -> list:
    return list(data.column_names) if _is_arrow(data) else list(data.columns)


def _read_arrow(path: str, n_comment: int):
    """An all-numeric file as a pyarrow.Table (the null markers pandas uses), else None."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    from pandas._libs.parsers import STR_NA_VALUES

    try:
        table = pacsv.read_csv(path, read_options=pacsv.ReadOptions(skip_rows=n_comment),
                               convert_options=pacsv.ConvertOptions(null_values=sorted(STR_NA_VALUES),
                                                                    strings_can_be_null=True))
    except Exception:  # comment lines inside the data, ragged rows, ...: pandas decides below
        return None
    finally:
        pa.default_memory_pool().release_unused()  # the parse buffers (about 2x the file) back to the OS
    names = table.column_names
    numeric = all(pa.types.is_floating(t) or pa.types.is_integer(t) for t in table.schema.types)
    if not numeric or len(set(names)) != len(names) or any(not str(n).strip() for n in names):
        return None
    return table


def _read_frame(path: str, n_comment: int):
    import pandas as pd

    if _have_pyarrow():
        table = _read_arrow(path, n_comment)
        if table is not None and table.num_rows:
            return table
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


def _have_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def _has_inner_comment(path: str, n_comment: int) -> bool:
    with open(path, encoding="utf-8") as fh:
        for i, line in enumerate(fh):
            if i > n_comment and line.lstrip().startswith("#"):
                return True
    return False


def _data_lines(path: str, header_line: int) -> list[int]:
    """1-based line numbers of the data rows (what pandas reads after the header)."""
    out = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for number, line in enumerate(fh, start=1):
            if number <= header_line:
                continue
            stripped = line.strip()
            if stripped and not stripped.startswith("#"):
                out.append(number)
    return out
