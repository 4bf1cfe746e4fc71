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
from pathlib import Path

from hem_cli.errors import InputError

_GLUED_POWER = re.compile(r"(?<=[A-Za-z])(\d+)")
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
DIMENSIONLESS = "1"
FREQUENCY_DEFAULT = "Hz"  # the one documented default: a bare frequency is Hz, in options, configs and specs
# The unit shown in the hint for a value given without one (engineering units of a mount).
EXAMPLE_UNIT = {"m": "mm", "Pa": "kPa", "N/m": "N/mm", "m^2": "mm^2", "m^5/N": "mm^5/N", "N": "N", "Hz": "Hz",
                "deg": "deg", "rad": "deg", "kg": "g", "s": "s"}


@lru_cache(maxsize=1)
def _pint():
    """The pint module, imported without its dask integration: pint imports dask whenever it is
    installed (0.2 s of every command's start; the study extra installs it), and hem never gives
    pint a dask array. A process that has imported dask already (a study's workers) keeps it."""
    import sys

    hidden = "dask" not in sys.modules
    if hidden:
        sys.modules["dask"] = None  # importlib.util.find_spec("dask") is None: pint's HAS_DASK is False
    try:
        import pint
    finally:
        if hidden and sys.modules.get("dask", 0) is None:
            del sys.modules["dask"]
    return pint


@lru_cache(maxsize=1)
def registry():
    """pint's UnitRegistry, built once per process (its parsed definitions cached on disk)."""
    pint = _pint()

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


class _Answers:
    """pint's answers (conversion factors, SI units) kept on disk, so that a later process that
    asks the same questions does not import pint (0.5 s of CPU, most of a command's start that is
    not scipy's). Only answers are kept, never errors: a bad unit always goes to pint.

    The file (a JSON object) lives in the user's cache folder (XDG_CACHE_HOME, else ~/.cache),
    hem/units-<key>.json, where the key changes with the pint installed and with this module, so
    that a stale answer is never read. It is rewritten atomically (a temporary file and a rename)
    by a process that has asked pint something new; one that cannot write it only misses the
    saving. HEM_UNITS_CACHE=0 in the environment turns it off."""

    def __init__(self):
        self._path: Path | None | bool = False  # False: not looked up yet
        self._data: dict | None = None
        self._new = False

    def path(self) -> Path | None:
        if self._path is False:
            self._path = self._find()
        return self._path

    @staticmethod
    def _find() -> Path | None:
        import hashlib
        import importlib.util
        import os

        if os.environ.get("HEM_UNITS_CACHE", "1") == "0":
            return None
        try:
            spec = importlib.util.find_spec("pint")
            stamp = []
            for origin in (spec.origin, __file__):
                st = os.stat(origin)
                stamp.append(f"{origin}:{st.st_size}:{st.st_mtime_ns}")
        except (ImportError, AttributeError, TypeError, OSError):
            return None
        key = hashlib.sha1("|".join(stamp).encode()).hexdigest()[:16]
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        return Path(base) / "hem" / f"units-{key}.json"

    def data(self) -> dict:
        if self._data is None:
            import json

            self._data = {}
            path = self.path()
            if path is not None:
                try:
                    loaded = json.loads(path.read_text(encoding="utf-8"))
                    if isinstance(loaded, dict):
                        self._data = loaded
                except (OSError, ValueError):
                    pass
        return self._data

    def get(self, question: str):
        return self.data().get(question)

    def put(self, question: str, answer) -> None:
        data = self.data()
        if data.get(question) != answer:
            data[question] = answer
            if not self._new:
                import atexit

                atexit.register(self.write)
            self._new = True

    def write(self) -> None:
        import json
        import os
        import tempfile

        path = self.path()
        if path is None or not self._new:
            return
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            try:  # another process may have added answers meanwhile: keep them
                merged = json.loads(path.read_text(encoding="utf-8"))
                merged = merged if isinstance(merged, dict) else {}
            except (OSError, ValueError):
                merged = {}
            merged.update(self._data)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(merged, f, sort_keys=True)
            os.replace(tmp, path)
            self._new = False
        except OSError:
            pass


_ANSWERS = _Answers()


@lru_cache(maxsize=512)
def _factor(unit: str, target: str) -> float:
    """Factor f with value_in_target = f * value_in_unit; raises InputError on a bad unit.
    pint's answer, kept on disk for later processes (_Answers)."""
    question = f"factor {unit}\n{target}"
    known = _ANSWERS.get(question)
    if isinstance(known, float):
        return known
    f = _pint_factor(unit, target)
    _ANSWERS.put(question, f)
    return f


def _pint_factor(unit: str, target: str) -> float:
    pint = _pint()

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
    """The SI (base) unit of `unit`, as pint writes it; kept on disk like _factor."""
    question = f"si {unit}"
    known = _ANSWERS.get(question)
    if isinstance(known, str):
        return known
    q = registry().Quantity(1.0, normalise_unit(unit)).to_base_units()
    si = f"{q.units:~}" or DIMENSIONLESS
    _ANSWERS.put(question, si)
    return si


# ------------------------------------------------------------- option values
#
# One checker per kind of value a command line carries, so that every command refuses the same
# things the same way: NaN, infinities (also those an overflow makes, 1e999), a unit of the wrong
# dimension, a bare number where the option needs a unit, and values outside the option's stated
# range. Each raises InputError naming the option as the user typed it (`where`) and quoting the
# value as typed; none prints a numpy repr.

_NUMBER_UNIT = re.compile(r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*)")
_SIGNS = {"positive": lambda v: v > 0, "non-negative": lambda v: v >= 0, "non-zero": lambda v: v != 0}


def quoted(text) -> str:
    """A value as the user typed it, in quotes, for a message: characters that would break the one
    line of an error (line breaks, control characters) are escaped."""
    return "'" + "".join(c if c.isprintable() else c.encode("unicode_escape").decode() for c in str(text)) + "'"


def check_count(value: int, *, where: str, lo: int = 1, hi: int) -> int:
    """An integer option (points, cycles, steps, terms) in lo..hi; the cap hi is checked before
    anything is allocated."""
    if value < lo:
        raise InputError(f"{value} is below {lo:,}, the smallest allowed", where=where)
    if value > hi:
        raise InputError(f"{value} is above {hi:,}, the largest allowed", where=where)
    return int(value)


def check_number(value: float, *, where: str, lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False) -> float:
    """A plain-number option (a ratio, a tolerance, an R^2 gate): finite, and lo <= value <= hi
    (lo < value with `lo_open`)."""
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{value} is not a finite number", where=where)
    if lo is not None and (v <= lo if lo_open else v < lo):
        rule = ("positive" if lo_open else "non-negative") if lo == 0 else f"{'above' if lo_open else 'at least'} {lo:g}"
        raise InputError(f"{v:g} must be {rule}", where=where)
    if hi is not None and v > hi:
        raise InputError(f"{v:g} is above {hi:g}, the largest allowed", where=where)
    return v


def parse_option(text, target: str, *, where: str, bare: str | None = None, sign: str | None = None,
                 lo: float | None = None, hi: float | None = None, why: str | None = None,
                 example: str | None = None) -> float:
    """A dimensional option value ('2mm', '0.1 MPa') as a finite float in unit `target`.

    bare : the unit a bare number is taken in (the option's help says so), or None: a bare
        number is refused (the option needs a unit).
    sign : None, "positive", "non-negative" or "non-zero".
    lo, hi : smallest and largest value allowed [target], if the option has such limits; `why`
        is the hint of a value outside them.
    example : what the hint of a malformed value suggests, e.g. "2mm".
    """
    s = str(text).strip()
    hint = (f"write e.g. {example}" if example else "write a number" if target == DIMENSIONLESS
            else f"write a number and a unit, e.g. '2 {target}'")
    m = _NUMBER_UNIT.fullmatch(s) if s.isprintable() else None
    if not m:
        raise InputError(f"{quoted(s)} is not a number with a unit", where=where, hint=hint)
    number, unit = float(m.group(1)), m.group(2).strip()
    if not unit and bare is None and number != 0:  # zero needs no unit
        raise InputError(f"{quoted(s)} has no unit", where=where, hint=unit_hint(number, target))
    try:
        value = to_si(number, unit or bare or target, target)
    except InputError as exc:
        raise InputError(exc.what, where=where, hint=exc.hint) from None
    if not math.isfinite(value):
        raise InputError(f"{quoted(s)} is not finite", where=where)
    if sign is not None and not _SIGNS[sign](value):
        raise InputError(f"{quoted(s)} must be {sign}", where=where)
    if lo is not None and value < lo:
        raise InputError(f"{quoted(s)} is below {format_si(lo, target)}, the smallest allowed", where=where, hint=why)
    if hi is not None and value > hi:
        raise InputError(f"{quoted(s)} is above {format_si(hi, target)}, the largest allowed", where=where, hint=why)
    return value


def parse_option_range(text, target: str, *, where: str, bare: str | None = None, sign: str | None = None,
                       lo: float | None = None, hi: float | None = None, why: str | None = None,
                       example: str | None = None) -> tuple[float, float]:
    """'lo:hi' with a unit on either or both ends ('0:5mm' puts mm on both) -> (lo, hi) in `target`,
    each end as `parse_option`, and lo < hi."""
    parts = str(text).split(":")
    if len(parts) != 2:
        raise InputError(f"{quoted(text)} is not a range lo:hi", where=where, hint=f"write e.g. {example or '0:5mm'}")
    lo_s, hi_s = parts[0].strip(), parts[1].strip()
    lo_m, hi_m = _NUMBER_UNIT.fullmatch(lo_s), _NUMBER_UNIT.fullmatch(hi_s)
    if lo_m and hi_m and hi_m.group(2) and not lo_m.group(2):
        lo_s += hi_m.group(2)  # '0:5mm': the unit of hi applies to a bare lo
    kw = dict(where=where, bare=bare, sign=sign, lo=lo, hi=hi, why=why, example=example)
    low, high = parse_option(lo_s, target, **kw), parse_option(hi_s, target, **kw)
    if not low < high:
        raise InputError(f"range {quoted(text)} is empty: lo must be below hi", where=where)
    return low, high


def frequency_limits() -> tuple[float, float]:
    """[Hz] the one range of every frequency hem takes, on the command line or in a measured sweep:
    the LP model's (hem_cli.core.limits.F_MIN_HZ..F_MAX_HZ, 0.1 Hz .. 1 kHz)."""
    from hem_cli.core.limits import F_MAX_HZ, F_MIN_HZ

    return F_MIN_HZ, F_MAX_HZ


FREQUENCY_HINT = ("the LP model holds from 0.1 Hz (below, a test is quasi-static) to 1 kHz (above, the mount "
                   "has standing waves the model lacks)")


def parse_frequency(text, *, where: str) -> float:
    """A frequency [Hz]: a number with a frequency unit, or a bare number in Hz; within
    `frequency_limits()`."""
    lo, hi = frequency_limits()
    return parse_option(text, "Hz", where=where, bare="Hz", sign="positive", lo=lo, hi=hi, why=FREQUENCY_HINT,
                        example="10Hz")


def parse_frequency_range(text, *, where: str) -> tuple[float, float]:
    """'lo:hi' frequencies [Hz] ('1:200', '1Hz:0.2kHz'), both ends as `parse_frequency`, lo < hi."""
    lo, hi = frequency_limits()
    return parse_option_range(text, "Hz", where=where, bare="Hz", sign="positive", lo=lo, hi=hi, why=FREQUENCY_HINT,
                              example="1:200Hz")


def format_si(value: float, unit: str) -> str:
    """A value in unit `unit` as plain text with its unit, e.g. '0.0196 m', '1000 Hz'."""
    return f"{float(value):.6g} {unit}" if unit != DIMENSIONLESS else f"{float(value):.6g}"
