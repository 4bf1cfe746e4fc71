"""Unit parsing, the one place that talks to pint.

Everything inside hem is SI; units live at the edges: CSV headers, YAML values, command-line options.
Unit strings are pint's, with two conveniences: a digit glued to a unit is a power (`cm3/s` is
`cm^3/s`), and `-` or an empty unit means dimensionless. Converted values are rounded to 15
significant digits so that `1.6e5 mm^5/N` becomes 1.6e-10 m^5/N, not 1.6000000000000002e-10.
"""

from __future__ import annotations

import re
from functools import lru_cache

from hem_cli.errors import InputError

_GLUED_POWER = re.compile(r"(?<=[A-Za-z])(\d+)")
DIMENSIONLESS = "1"


@lru_cache(maxsize=1)
def registry():
    import pint

    try:  # the parsed definitions are cached on disk: 0.2 s -> 0.03 s for every later run
        ureg = pint.UnitRegistry(cache_folder=":auto:")
    except Exception:  # an unwritable cache folder must not stop a run
        ureg = pint.UnitRegistry()
    ureg.formatter.default_format = "~"
    return ureg


def normalise_unit(unit: str) -> str:
    unit = unit.strip()
    if unit in ("", "-", "1", "[-]"):
        return DIMENSIONLESS
    return _GLUED_POWER.sub(r"^\1", unit)


@lru_cache(maxsize=512)
def _factor(unit: str, target: str) -> float:
    """Factor f with value_in_target = f * value_in_unit; raises InputError on a bad unit."""
    import pint

    ureg = registry()
    try:
        return float(ureg.Quantity(1.0, normalise_unit(unit)).to(normalise_unit(target)).magnitude)
    except pint.DimensionalityError:
        have = ureg.Quantity(1.0, normalise_unit(unit)).dimensionality
        want = ureg.Quantity(1.0, normalise_unit(target)).dimensionality
        raise InputError(f"unit '{unit}' has dimension {have}; expected {want} (like {target})") from None
    except (pint.UndefinedUnitError, pint.errors.DefinitionSyntaxError, AttributeError, TypeError,
            ValueError, AssertionError, KeyError, IndexError) as exc:
        raise InputError(f"unknown unit '{unit}'", hint="units are pint's, e.g. mm, N/mm, kPa, mm^5/N") from exc
    except Exception as exc:  # pint's tokenizer raises a zoo of exceptions on garbage
        raise InputError(f"unknown unit '{unit}'") from exc


def round15(x: float) -> float:
    return float(f"{x:.15g}")


def conversion_factor(unit: str, target: str) -> float:
    """Multiply a value in `unit` by this to get it in `target` (both pint unit strings)."""
    return _factor(unit, target)


def to_si(value, unit: str, target: str):
    """Convert a number or numpy array from `unit` to the SI unit `target`."""
    f = _factor(unit, target)
    if f == 1.0:
        return value
    if isinstance(value, (int, float)):
        return round15(value * f)
    return value * f


def parse_quantity(text, target: str, *, where: str | None = None) -> float:
    """Parse '2 mm', '2mm', '0.1MPa', '5deg' or a bare number into a float in unit `target`.

    A bare number is taken in `target` itself. Errors name `where` (an option or key).
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return float(text)
    s = str(text).strip()
    m = re.fullmatch(r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*)", s)
    if not m:
        raise InputError(f"'{s}' is not a number with a unit", where=where, hint="write e.g. '2 mm' or '0.1 MPa'")
    number, unit = float(m.group(1)), m.group(2)
    if not unit:
        return number
    try:
        return to_si(number, unit, target)
    except InputError as exc:
        raise InputError(exc.what, where=where, hint=exc.hint) from None


def parse_range(text: str, target: str, *, where: str | None = None) -> tuple[float, float]:
    """Parse 'lo:hi' with an optional unit on either or both ends ('0:5mm', '0mm:5mm')."""
    parts = str(text).split(":")
    if len(parts) != 2:
        raise InputError(f"'{text}' is not a range lo:hi", where=where, hint="write e.g. '0:5mm'")
    lo_s, hi_s = parts[0].strip(), parts[1].strip()
    unit = re.sub(r"^[-+0-9.eE]+\s*", "", hi_s)
    if lo_s and re.fullmatch(r"[-+]?[0-9.]+(?:[eE][-+]?\d+)?", lo_s) and unit:
        lo_s = lo_s + unit
    lo, hi = parse_quantity(lo_s, target, where=where), parse_quantity(hi_s, target, where=where)
    if not lo < hi:
        raise InputError(f"range '{text}' is empty: lo must be below hi", where=where)
    return lo, hi


def from_si(value, unit: str):
    """An SI value expressed in `unit` (the inverse of `to_si`)."""
    return value / conversion_factor(unit, _si_of(unit))


def format_quantity(value: float, unit: str, *, digits: int = 4) -> str:
    """SI value shown in `unit`, e.g. format_quantity(2.903e5, 'N/mm') -> '290.3 N/mm'."""
    return f"{from_si(value, unit):.{digits}g} {unit}"


@lru_cache(maxsize=128)
def _si_of(unit: str) -> str:
    q = registry().Quantity(1.0, normalise_unit(unit)).to_base_units()
    return f"{q.units:~}" or DIMENSIONLESS
