"""The grid of a sweep, as the commands that sweep take it (`--freq`, `--points`, `--spacing`,
`--amplitude`, `--amplitude-points`), the warning outside the model's validated band, and the
exit-4 error for points that did not converge. Used by `hem sweep`, `hem simulate` and
`hem export`."""

from __future__ import annotations

from enum import Enum
from typing import List

from hem_cli.cli.common import warn
from hem_cli.cli.sweep_csv import MAX_AMPLITUDE, MAX_POINTS, MIN_AMPLITUDE
from hem_cli.errors import InputError, NotTrustworthy


class Spacing(str, Enum):
    log = "log"
    linear = "linear"


def parse_frequencies(text: str, points: int, spacing: Spacing):
    """'1:200' (with --points, --spacing) or '5,10,20' -> array [Hz]; units allowed ('1Hz:200Hz'), a bare
    number is Hz; each frequency within units.frequency_limits(), and at most MAX_POINTS of them."""
    import numpy as np

    from hem_cli.units import check_count, parse_frequency, parse_frequency_range, quoted

    check_count(points, where="--points", hi=MAX_POINTS)
    if ":" in text:
        lo, hi = parse_frequency_range(text, where="--freq")
        if points == 1:
            return np.array([lo])
        return np.geomspace(lo, hi, points) if spacing == Spacing.log else np.linspace(lo, hi, points)
    items = text.split(",")
    if not text.strip():
        raise InputError(f"{quoted(text)} is not lo:hi or a list f1,f2,...", where="--freq", hint="write e.g. 1:200 or 5,10,20")
    empty = [i for i, v in enumerate(items, 1) if not v.strip()]
    if empty:
        raise InputError(f"{quoted(text)} has an empty item (item {empty[0]} of {len(items)}): a stray comma?",
                         where="--freq", hint="write the frequencies as 5,10,20")
    if len(items) > MAX_POINTS:
        raise InputError(f"{len(items)} frequencies in the list; at most {MAX_POINTS} in one sweep", where="--freq")
    return np.array([parse_frequency(v, where="--freq") for v in items])


def parse_amplitudes(values: List[str], points: int = 10):
    """Peak amplitudes X of x = X sin(wt) -> array [m]: each a value with a unit ('1mm', '0.1 mm')
    or a range lo:hi with a unit ('0.05:2mm'), `points` log-spaced values from lo to hi; each
    positive, within MIN_AMPLITUDE..MAX_AMPLITUDE."""
    import numpy as np

    from hem_cli.units import check_count, parse_option, parse_option_range

    check_count(points, where="--amplitude-points", lo=2, hi=MAX_POINTS)
    rule = dict(where="--amplitude", sign="positive", lo=MIN_AMPLITUDE, hi=MAX_AMPLITUDE,
                example="--amplitude 1mm or --amplitude 0.05:2mm")
    out = []
    for text in values:
        if ":" in text:
            out.extend(np.geomspace(*parse_option_range(text, "m", **rule), points))
        else:
            out.append(parse_option(text, "m", **rule))
    return np.array(out)


VALIDATED_HZ = (1.0, 200.0)  # the band over which Shangguan & Lu (2006) validate the LP model


def outside_validated_range(freqs) -> None:
    """A warning (not a refusal) for frequencies outside VALIDATED_HZ: the model runs there, but
    beyond 200 Hz the chambers' and rubber's standing waves, which it lacks, start to matter."""
    import numpy as np

    f = np.asarray(freqs, float)
    lo, hi = VALIDATED_HZ
    out = f[(f < lo) | (f > hi)]
    if out.size:
        warn(f"{out.size} frequencies outside {lo:g}-{hi:g} Hz (e.g. {out[0]:g} Hz), the band over which the LP "
             "model was validated (Shangguan & Lu 2006): read those results with care")


def unconverged_error(result) -> NotTrustworthy | None:
    import numpy as np

    bad = np.flatnonzero(~np.asarray(result.converged, bool))
    if bad.size == 0:
        return None
    named = ", ".join(f"{result.frequency[i]:.4g} Hz at {result.amplitude[i] * 1e3:g} mm" for i in bad[:8])
    more = f" and {bad.size - 8} more" if bad.size > 8 else ""
    return NotTrustworthy(f"{bad.size} points did not converge: {named}{more}", where="sweep",
                          hint="their residual column says how far from periodic they are")
