"""Chamber compliances and the equivalent piston area of the rubber spring.

Conventions (SI throughout):
- pressure : [Pa] gauge pressure in the chamber; volume : [m^3] the increase of the chamber volume
  under that pressure (volume change, positive when the chamber swells under positive pressure).
- Compliance C = dV/dP [m^5/N], the slope of a least-squares line V = C P + V0 over a pressure
  window, or the tangent at an operating pressure from a local quadratic fit.
- Nonlinearity [-] = max |V_i - (C P_i + V0)| / (max V - min V) over the window.
- Piston area: x_r [m] displacement of the top of the rubber spring, V_r [m^3] the volume it
  displaces at zero chamber pressure (same sign as x_r). Ap(x) = V_r / x_r [m^2]; the equivalent
  piston area is its plateau value over |x_r| >= min_displacement (Shangguan & Lu find Ap constant
  beyond about 2 mm).
- Lower chamber: C2 = ratio * C1 when no measurement is available (typical ratio 1000).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.core.fitstats import (
    check_in_range,
    as_column,
    fit_line,
    local_tangent,
    paired_columns,
    select_window,
)
from hem_cli.errors import InputError

_SIGN_HINT = (
    "probably a sign convention error: volume is the increase of upper-chamber volume under "
    "positive pressure"
)


@dataclass(frozen=True)
class Compliance:
    """Chamber compliance C = dV/dP.

    C : [m^5/N]; stderr : [m^5/N] from the fit residuals.
    method : "line" (least-squares line over `window`) | "tangent" (at pressure `at`).
    r2, nonlinearity : of the line over the window (always fitted); nonlinearity relative to the
        volume range [-].
    line_slope, line_intercept : [m^5/N], [m^3] the line V = line_slope P + line_intercept.
    at : [Pa] operating pressure (tangent), else None; volume_at : [m^3] fitted volume there.
    window : (lo, hi) [Pa] (clipped to the data); n_points : points of the fit.
    """

    C: float
    stderr: float
    method: str
    r2: float
    nonlinearity: float
    line_slope: float
    line_intercept: float
    at: float | None
    volume_at: float | None
    window: tuple[float, float]
    n_points: int
    warnings: tuple[str, ...]


def volume_from_piston(displacement, face_area: float, *, source: str = "<data>") -> np.ndarray:
    """Volume change V = A S [m^3] from a piston displacement S [m] and face area A [m^2] > 0."""
    a = float(face_area)
    if not np.isfinite(a) or a <= 0:
        raise InputError(f"piston face area must be positive, got {a:g} m^2", where=source)
    return a * as_column(displacement, "piston displacement", source)


def chamber_compliance(
    pressure,
    volume,
    *,
    window=None,
    at: float | None = None,
    tangent_half_width: float | None = None,
    source: str = "<data>",
) -> Compliance:
    """Compliance C = dV/dP [m^5/N] from pressure [Pa] and volume change [m^3].

    window : (lo, hi) [Pa] of the least-squares line (default: all points).
    at : [Pa] tangent at this pressure (`local_tangent`: a local cubic over the window of least
        estimated error, or over |P - at| <= tangent_half_width if given); its stderr includes
        the truncation error. The line's warnings (R^2, nonlinearity) are given only when C is
        the line.
    A negative compliance is an InputError (sign convention of the volume).
    """
    p, v = paired_columns(pressure, volume, "pressure", "volume", source)
    warnings: list[str] = []
    sel, win, w = select_window(p, window, "kPa", 1e-3, source, "pressure")
    warnings += w
    line = fit_line(p[sel], v[sel])
    if line.slope <= 0:
        raise InputError(
            f"compliance from the data is negative ({line.slope:g} m^5/N)", where=source, hint=_SIGN_HINT
        )
    if at is None and line.nonlinearity > 0.05:
        warnings.append(
            f"the data deviate from the line by {100 * line.nonlinearity:.1f}% of the volume range: "
            "narrow the window or give an operating pressure"
        )
    if at is None and line.r2 < 0.99:
        warnings.append(f"R^2 of the line is {line.r2:.4f} (< 0.99)")
    if at is not None:
        at = float(at)
        check_in_range(at, p, "operating pressure at", "kPa", 1e-3, source)
        if tangent_half_width is not None and not tangent_half_width > 0:
            raise InputError(f"tangent_half_width must be positive, got {tangent_half_width:g} Pa", where=source)
        tan = local_tangent(p, v, at, tangent_half_width)
        c, se, v_at, n = tan.slope, tan.stderr, tan.value, tan.n_points
        if c <= 0:
            raise InputError(
                f"compliance at {at * 1e-3:g} kPa is negative ({c:g} m^5/N)", where=source, hint=_SIGN_HINT
            )
        return Compliance(c, se, "tangent", line.r2, line.nonlinearity, line.slope, line.intercept,
                          at, v_at, win, n, tuple(warnings))
    return Compliance(line.slope, line.slope_stderr, "line", line.r2, line.nonlinearity, line.slope,
                      line.intercept, None, None, win, line.n_points, tuple(warnings))


@dataclass(frozen=True)
class PistonArea:
    """Equivalent piston area of the rubber spring.

    Ap : [m^2] plateau value: the mean of Ap(x) = V/x over the plateau points
        |x| >= min_displacement (x = 0 excluded); stderr [m^2] = std / sqrt(n) of those values.
    spread : [-] (max - min) / Ap of a smooth trend Ap(x) = a + b x + c x^2 fitted (as
        V = a x + b x^2 + c x^3) over the plateau, evaluated at the plateau points: the systematic
        variation of Ap, not the noise. Warning when above 2% and the trend is significant
        (F-test of the trend against a constant Ap, p < 0.01), so noise alone does not warn.
    trend_p : [-] p-value of that F-test (nan when the plateau is too small for it).
    scatter : [-] rms of V/x - trend over the plateau relative to Ap (noise level).
    slope, slope_stderr : [m^2] dV/dx of a least-squares line V = slope x + V0 over the plateau.
    n_plateau : plateau points; min_displacement : [m] used.
    """

    Ap: float
    stderr: float
    spread: float
    scatter: float
    trend_p: float
    slope: float
    slope_stderr: float
    n_plateau: int
    min_displacement: float
    warnings: tuple[str, ...]


def piston_area(displacement, volume, *, min_displacement: float = 2e-3, source: str = "<data>") -> PistonArea:
    """Equivalent piston area Ap [m^2] from x_r [m] and displaced volume V_r [m^3] (see PistonArea)."""
    x, v = paired_columns(displacement, volume, "displacement", "volume", source)
    md = float(min_displacement)
    if not np.isfinite(md) or md < 0:
        raise InputError(f"min_displacement must be non-negative, got {md:g} m", where=source)
    sel = (np.abs(x) >= md) & (x != 0)
    n = int(sel.sum())
    if n < 3:
        raise InputError(
            f"the plateau |x| >= {md * 1e3:g} mm holds {n} points; need at least 3 "
            f"(largest |x| is {np.abs(x).max() * 1e3:g} mm)",
            where=source,
            hint="lower min_displacement",
        )
    xp, vp = x[sel], v[sel]
    ratios = vp / xp
    ap = float(ratios.mean())
    if ap <= 0:
        raise InputError(
            f"piston area from the data is negative ({ap:g} m^2)",
            where=source,
            hint="probably a sign convention error: the displaced volume has the sign of the displacement",
        )
    se = float(ratios.std(ddof=1) / np.sqrt(n))
    res = vp - float(np.sum(xp * vp) / np.sum(xp**2)) * xp  # constant-Ap model for the F-test
    deg = 3 if np.ptp(xp) > 0 and np.unique(xp).size >= 4 else 1
    A = np.column_stack([xp ** (k + 1) for k in range(deg)])
    coef, *_ = np.linalg.lstsq(A, vp, rcond=None)
    trend = (A @ coef) / xp
    spread = float(np.ptp(trend) / ap)
    trend_p = float("nan")
    rss1 = float(np.sum((vp - A @ coef) ** 2))
    if deg == 3 and n > 4:
        rss0 = float(np.sum(res**2))
        F = ((rss0 - rss1) / 2) / (rss1 / (n - 3)) if rss1 > 0 else np.inf
        from scipy.special import fdtrc  # scipy.stats.f.sf's own function, without importing scipy.stats (1 s)

        trend_p = float(fdtrc(2, n - 3, F))
    scatter = float(np.sqrt(np.mean((vp / xp - trend) ** 2)) / ap)
    warnings: list[str] = []
    if spread > 0.02 and not trend_p >= 0.01:
        warnings.append(
            f"Ap is not constant over the plateau |x| >= {md * 1e3:g} mm: it varies by "
            f"{100 * spread:.1f}% (> 2%, trend significant at p = {trend_p:.2g})"
        )
    if np.unique(xp).size >= 3:
        line = fit_line(xp, vp)
        slope, slope_se = line.slope, line.slope_stderr
    else:
        slope, slope_se = float("nan"), float("nan")
    return PistonArea(ap, se, spread, scatter, trend_p, float(slope), float(slope_se), n, md, tuple(warnings))


def lower_compliance(C1: float, ratio: float = 1000.0) -> float:
    """C2 = ratio * C1 [m^5/N] (the lower chamber is typically ~1000 times more compliant)."""
    C1, ratio = float(C1), float(ratio)
    if not np.isfinite(C1) or C1 <= 0:
        raise InputError(f"C1 must be positive, got {C1:g} m^5/N")
    if not np.isfinite(ratio) or ratio <= 0:
        raise InputError(f"C2/C1 ratio must be positive, got {ratio:g}")
    return ratio * C1
