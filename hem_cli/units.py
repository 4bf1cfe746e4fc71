"""Unit parsing, the one place that talks to pint.

Everything inside hem is SI; units live at the edges: CSV headers, YAML values, command-line options.
Unit strings are pint's, with two conveniences: a digit glued to a unit is a power (`cm3/s` is
`cm^3/s`), and `-` or an empty unit means dimensionless. Converted values are rounded to 15
significant digits so that `1.6e5 mm^5/N` becomes 1.6e-10 m^5/N, not 1.6000000000000002e-10.

Units are never guessed. A number without a unit is taken only where nothing is guessed: zero (the
same in every unit), a dimensionless quantity, or a field whose documented default unit the caller
names (`default=`; frequencies take Hz, FREQUENCY_DEFAULT). Anything else is refused with a hint
showing the value with a unit. Angles are not dimensionless here: pint counts a radian as 1, which
would read `5%` as 0.05 rad and `1 rad/s` as 1 Hz; both are dimension errors (an angle is an angle).
"""

from __future__ import annotations

import math
import re
from functools import lru_cache

from hem_cli.errors import InputError

_GLUED_POWER = re.compile(r"(?<=[A-Za-z])(\d+)")
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
DIMENSIONLESS = "1"
FREQUENCY_DEFAULT = "Hz"  # the one documented default: a bare frequency is Hz, in options, configs and specs
# The unit shown in the hint for a value given without one (engineering units of a mount).
EXAMPLE_UNIT = {"m": "mm", "Pa": "kPa", "N/m": "N/mm", "m^2": "mm^2", "m^5/N": "mm^5/N", "N": "N", "Hz": "Hz",
                "deg": "deg", "rad": "deg", "kg": "g", "s": "s"}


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
        given, wanted = ureg.Quantity(1.0, normalise_unit(unit)), ureg.Quantity(1.0, normalise_unit(target))
        if _angle_power(given) != _angle_power(wanted):
            raise pint.DimensionalityError(given.units, wanted.units)
        return float(given.to(wanted.units).magnitude)
    except pint.DimensionalityError:
        have = _dimension_text(ureg.Quantity(1.0, normalise_unit(unit)))
        want = _dimension_text(ureg.Quantity(1.0, normalise_unit(target)))
        raise InputError(f"unit '{unit}' has dimension {have}; expected {want} (like {target})") from None
    except (pint.UndefinedUnitError, pint.errors.DefinitionSyntaxError, AttributeError, TypeError,
            ValueError, AssertionError, KeyError, IndexError) as exc:
        raise InputError(f"unknown unit '{unit}'", hint="units are pint's, e.g. mm, N/mm, kPa, mm^5/N") from exc
    except Exception as exc:  # pint's tokenizer raises a zoo of exceptions on garbage
        raise InputError(f"unknown unit '{unit}'") from exc


def _angle_power(quantity) -> float:
    """The power of radian in a quantity's root units (deg: 1, rad/s: 1, %: 0, Hz: 0)."""
    return dict(quantity.to_root_units().unit_items()).get("radian", 0)


def _dimension_text(quantity) -> str:
    power = _angle_power(quantity)
    angle = "" if not power else "[angle]" if power == 1 else f"[angle]^{power:g}"
    text = str(quantity.dimensionality)
    if angle:
        return angle if text == "dimensionless" else f"{angle} * {text}"
    return text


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


def parse_quantity(text, target: str, *, where: str | None = None, default: str | None = None) -> float:
    """Parse '2 mm', '2mm', '0.1MPa', '5deg' into a float in unit `target`.

    A number without a unit (text or a YAML number) is taken only where no unit is guessed: zero, a
    dimensionless `target`, or in `default`, the field's documented default unit; a frequency
    (`target` Hz) takes Hz unless told otherwise. Else it is refused, with a hint showing it with
    a unit. Non-finite values are refused. Errors name `where` (an option, or file:line: key).
    """
    if isinstance(text, bool):
        raise InputError(f"'{text}' is not a number with a unit", where=where, hint=unit_hint(1, target))
    if isinstance(text, (int, float)):
        try:
            number, unit = float(text), ""
        except OverflowError:  # an int beyond floats: refused below as not finite
            number, unit = math.inf if text > 0 else -math.inf, ""
    else:
        s = str(text).strip()
        m = re.fullmatch(rf"({_NUMBER})\s*(.*)", s)
        if not m:
            raise InputError(f"'{s}' is not a number with a unit", where=where, hint=unit_hint(1, target))
        number, unit = float(m.group(1)), m.group(2)
    if not math.isfinite(number):
        raise InputError(f"'{text}' is not a finite number", where=where)
    if not unit:
        if number == 0 or normalise_unit(target) == DIMENSIONLESS:
            return number
        if default is None and normalise_unit(target) == FREQUENCY_DEFAULT:
            default = FREQUENCY_DEFAULT
        if default is None:
            raise NoUnit(f"'{text}' has no unit (units are never guessed)", where=where, hint=unit_hint(number, target))
        unit = default
    try:
        value = to_si(number, unit, target)
    except InputError as exc:
        raise InputError(exc.what, where=where, hint=exc.hint) from None
    if not math.isfinite(value):
        raise InputError(f"'{text}' is out of range in {target}", where=where)
    return value


class NoUnit(InputError):
    """A dimensional value given as a bare number: callers may restate it (a range, a spec key)."""


def unit_hint(number: float, target: str, key: str = "") -> str:
    """'write it with its unit: '5 mm' or '5 m'': the choice shown, not made."""
    forms = dict.fromkeys((EXAMPLE_UNIT.get(target, target), target))
    return "write it with its unit: " + " or ".join(f"'{key}{number:g} {u}'" for u in forms)


def parse_range(text: str, target: str, *, where: str | None = None, default: str | None = None) -> tuple[float, float]:
    """Parse 'lo:hi' with a unit on either or both ends ('0:5mm', '0mm:5mm'); the unit of hi applies
    to a bare lo. A range without any unit follows `parse_quantity`'s rule (zero, dimensionless, or
    `default`)."""
    parts = str(text).split(":")
    if len(parts) != 2:
        raise InputError(f"'{text}' is not a range lo:hi", where=where, hint="write e.g. '0:5mm'")
    lo_s, hi_s = parts[0].strip(), parts[1].strip()
    unit = re.sub(r"^[-+0-9.eE]+\s*", "", hi_s)
    if lo_s and re.fullmatch(_NUMBER, lo_s) and unit:
        lo_s = lo_s + unit
    try:
        lo = parse_quantity(lo_s, target, where=where, default=default)
        hi = parse_quantity(hi_s, target, where=where, default=default)
    except NoUnit:
        example = EXAMPLE_UNIT.get(target, target)
        raise InputError(f"'{text}' has no unit (units are never guessed)", where=where,
                         hint=f"write it with its unit, e.g. '{lo_s or 0}:{hi_s}{example}'") from None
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
