"""Design targets on a dynamic-stiffness sweep, for `hem check` (pass/fail in mount-design CI).

A target reads one quantity of the sweep (K_dyn [N/m] or loss_angle [deg], also K_storage,
K_loss, and dynamic_ratio = K_dyn / Ks [-] against the static stiffness) at one amplitude,
reduced by a statistic:
- `max` / `min` over a frequency band [lo, hi] (sweep points inside the band, ends included),
  interpolated between grid points (`extremum`);
- `max_frequency` / `min_frequency`: the frequency [Hz] of that maximum / minimum (the loss-angle
  peak's frequency, a Kd notch's), interpolated the same way; its bounds are in Hz;
- `at` a frequency, interpolated linearly in log frequency between the neighbouring points.
and compares it with a bound: `min` (value >= min), `max` (value <= max) or `target` with a
`tolerance`, relative (|value / target - 1| <= tolerance; a zero target has none) or absolute in
the quantity's unit (|value - target| <= tolerance); a target always has its tolerance (0 for an
exact one), min <= max, and either `at` or `band`. The margin is how far the value is inside its
bound, in the quantity's unit (negative when the target is missed); for a relative tolerance it is
the tolerance left, relative.
Amplitudes match a sweep amplitude to 1e-6 relative; a target at an amplitude or frequency the
sweep does not cover is an input error, never a silent pass. A target that reads a point not
converged is undecided; one that reads a point where the upper chamber cavitates (the LP model's
incompressible fluid does not hold there) fails unless it has `allow_cavitation`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError

QUANTITIES = ("K_dyn", "loss_angle", "K_storage", "K_loss", "dynamic_ratio")  # dynamic_ratio: K_dyn / Ks [-]
STATISTICS = ("max", "min", "at", "max_frequency", "min_frequency")
FREQUENCY_STATISTICS = ("max_frequency", "min_frequency")


@dataclass(frozen=True)
class Target:
    name: str
    quantity: str
    statistic: str
    amplitude: float  # [m]
    band: tuple[float, float] | None = None  # [Hz], for max/min
    at: float | None = None  # [Hz], for at
    min: float | None = None
    max: float | None = None
    target: float | None = None
    tolerance: float | None = None  # with target: relative, or absolute in the quantity's unit
    relative: bool = True  # the tolerance is relative (given in %)
    allow_cavitation: bool = False  # a value read at cavitating points may pass

    @property
    def reads_frequency(self) -> bool:
        """The value (and its bounds) is a frequency [Hz], not the quantity."""
        return self.statistic in FREQUENCY_STATISTICS

    @property
    def margin_is_relative(self) -> bool:
        """The margin is a fraction (a target with a relative tolerance), not in the quantity's unit."""
        return self.target is not None and self.tolerance is not None and self.relative


@dataclass(frozen=True)
class TargetResult:
    target: Target
    value: float
    frequency: float  # [Hz] where a max/min was found, or the `at` frequency
    passed: bool
    margin: float
    bound: str  # e.g. ">= 40", "<= 3.5e5", "= 3e5 +- 10%"
    note: str = ""  # why a target is not decided (points it reads did not converge)
    cavitation: str = ""  # the cavitating points it reads, if any (a failure unless allowed)

    @property
    def verdict(self) -> str:
        """pass, FAIL, UNDECIDED (points not converged) or CAVITATION (read where the model does not
        hold); 'pass, cavitates' where cavitation is allowed."""
        if self.note:
            return "UNDECIDED"
        if self.cavitation and not self.target.allow_cavitation:
            return "CAVITATION"
        if not self.passed:
            return "FAIL"
        return "pass, cavitates" if self.cavitation else "pass"


def extremum(frequency, values, kind: str) -> tuple[float, float]:
    """(frequency, value) of the largest ("max") or smallest ("min") of values over sorted
    frequencies, refined between grid points: the parabola in ln f through the extreme point and
    its two neighbours, its vertex kept between those neighbours; at an end of the range, or where
    the parabola does not curve the right way, the grid point itself."""
    f, v = np.asarray(frequency, float), np.asarray(values, float)
    i = int(np.argmax(v) if kind == "max" else np.argmin(v))
    if 0 < i < f.size - 1:
        u = np.log(f[i - 1:i + 2])
        c2, c1, c0 = np.polyfit(u - u[1], v[i - 1:i + 2], 2)
        if (c2 < 0) if kind == "max" else (c2 > 0):
            du = float(np.clip(-c1 / (2 * c2), u[0] - u[1], u[2] - u[1]))
            return float(f[i] * np.exp(du)), float(c0 + c1 * du + c2 * du * du)
    return float(f[i]), float(v[i])


def evaluate(target: Target, frequency, amplitude, values, converged=None, cavitation=None) -> TargetResult:
    """Evaluate one target on sweep columns (frequency [Hz], amplitude [m], the quantity's values).

    converged : bool per point (None: all). A target that reads a point not converged (one in
    its band, or a neighbour of its `at` frequency) is not decided: it fails, with value nan and
    a note, since the number is not trustworthy.
    cavitation : bool per point (None: none). A target that reads a cavitating point fails, with
    its value and margin and the points named, unless target.allow_cavitation.
    """
    ok = np.ones(len(frequency), bool) if converged is None else np.asarray(converged, bool)
    cav = np.zeros(len(frequency), bool) if cavitation is None else np.asarray(cavitation, bool)
    frequency, amplitude, values = (np.asarray(a, dtype=float) for a in (frequency, amplitude, values))
    rows = np.flatnonzero(np.isclose(amplitude, target.amplitude, rtol=1e-6, atol=0.0))
    if rows.size == 0:
        have = ", ".join(f"{a * 1e3:g} mm" for a in np.unique(amplitude))
        raise InputError(f"no sweep points at amplitude {target.amplitude * 1e3:g} mm (the sweep has {have})",
                         where=target.name)
    f, v, good, cavitates = frequency[rows], values[rows], ok[rows], cav[rows]
    order = np.argsort(f)
    f, v, good, cavitates = f[order], v[order], good[order], cavitates[order]
    if target.statistic == "at":
        if not f[0] <= target.at <= f[-1]:
            raise InputError(f"{target.at:g} Hz is outside the sweep ({f[0]:g}..{f[-1]:g} Hz)", where=target.name)
        value = float(np.interp(np.log(target.at), np.log(f), v))
        where_f = target.at
        k = int(np.searchsorted(f, target.at))
        used = np.isin(f, f[max(k - 1, 0):k + 1])  # every row at the neighbouring frequencies
    else:
        lo, hi = target.band
        used = (f >= lo * (1 - 1e-9)) & (f <= hi * (1 + 1e-9))
        if not used.any():
            raise InputError(f"no sweep points in {lo:g}..{hi:g} Hz", where=target.name)
        where_f, value = extremum(f[used], v[used], "max" if target.statistic.startswith("max") else "min")
        if target.reads_frequency:
            value = where_f
    bad = used & ~good
    if bad.any():
        note = (f"{bad.sum()} point(s) not converged ({', '.join(f'{x:.4g} Hz' for x in f[bad][:4])}): "
                "not decided")
        return TargetResult(target, float("nan"), where_f, False, float("nan"), bound_text(target), note)
    if target.margin_is_relative:
        margin = target.tolerance - abs(value / target.target - 1.0)
    elif target.target is not None:
        margin = (target.tolerance or 0.0) - abs(value - target.target)
    else:
        margins = []
        if target.min is not None:
            margins.append(value - target.min)
        if target.max is not None:
            margins.append(target.max - value)
        margin = min(margins)
    hit = used & cavitates
    cavitation = (f"read at {hit.sum()} cavitating point(s) ({', '.join(f'{x:.4g} Hz' for x in f[hit][:4])}), "
                  "where the LP model does not hold") if hit.any() else ""
    passed = margin >= 0 and (not cavitation or target.allow_cavitation)
    return TargetResult(target, value, where_f, passed, float(margin), bound_text(target), cavitation=cavitation)


def bound_text(target: Target, scale: float = 1.0, spec: str = "g") -> str:
    """The target's bound as text, values times `scale` in format `spec`: '>= 25', '= 410 +- 10%',
    '= 410 +- 20' (an absolute tolerance), '= 410' (exact)."""
    if target.target is not None:
        text = f"= {target.target * scale:{spec}}"
        if target.tolerance is None:
            return text
        if target.relative:
            return f"{text} +- {100 * target.tolerance:g}%"
        return f"{text} +- {target.tolerance * scale:{spec}}"
    parts = []
    if target.min is not None:
        parts.append(f">= {target.min * scale:{spec}}")
    if target.max is not None:
        parts.append(f"<= {target.max * scale:{spec}}")
    return " and ".join(parts)


# What makes a target one that cannot be evaluated, checked in this order: (refused when, what, hint).
TARGET_REFUSALS = (
    (lambda t: t.quantity not in QUANTITIES,
     lambda t: f"unknown quantity '{t.quantity}'; one of {', '.join(QUANTITIES)}", None),
    (lambda t: t.statistic not in STATISTICS,
     lambda t: f"unknown statistic '{t.statistic}'; one of {', '.join(STATISTICS)}", None),
    (lambda t: t.statistic == "at" and t.at is None, "statistic 'at' needs at: FREQUENCY", None),
    (lambda t: t.at is not None and t.band is not None,
     "has both at: and band:; give at: for the value at one frequency, or band: (with "
     "statistic: max, min, max_frequency or min_frequency) for one over a band", None),
    (lambda t: t.statistic != "at" and t.band is None, lambda t: f"statistic '{t.statistic}' needs band: lo:hi", None),
    (lambda t: t.target is None and t.min is None and t.max is None,
     "needs a bound: min, max, or target with tolerance", None),
    (lambda t: t.target is not None and (t.min is not None or t.max is not None),
     "give either target (with tolerance) or min/max, not both", None),
    (lambda t: t.tolerance is not None and t.target is None,
     "tolerance goes with target: give target too, or use min/max", None),
    (lambda t: t.target is not None and t.tolerance is None,
     "target needs a tolerance: a computed value never equals a number exactly",
     "add e.g. tolerance: 10% (relative) or an absolute one in the quantity's unit; tolerance: 0 only if you mean it"),
    (lambda t: t.min is not None and t.max is not None and t.min > t.max,
     "min is above max: no value can pass", "swap min and max"),
    (lambda t: t.tolerance is not None and not t.tolerance >= 0, "tolerance must not be negative", None),
    (lambda t: t.margin_is_relative and t.target == 0,
     "a relative tolerance (%) needs a non-zero target; this target is 0",
     "give the tolerance in the quantity's unit (e.g. 20 N/mm, 2 deg), not in %"),
    (lambda t: not t.amplitude > 0, "amplitude must be positive", None),
)


def check_target(target: Target) -> None:
    """Raise InputError for a target that cannot be evaluated (the first of TARGET_REFUSALS it meets)."""
    for refused, what, hint in TARGET_REFUSALS:
        if refused(target):
            raise InputError(what(target) if callable(what) else what, where=target.name, hint=hint)
