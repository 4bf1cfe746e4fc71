"""What the commands that sweep say about a sweep's result: the warning outside the model's
validated band, and the exit-4 error for points that did not converge. Used by `hem sweep`,
`hem simulate` and `hem export`."""

from __future__ import annotations

from hem_cli.cli.common import warn
from hem_cli.errors import NotTrustworthy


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
