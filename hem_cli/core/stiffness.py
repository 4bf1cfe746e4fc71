"""Static and dynamic stiffness of the rubber spring from a force–displacement test.

Conventions (SI throughout):
- displacement : [m], force : [N]. Loading is the motion away from the first sample (the unloaded
  state); a test loop goes out to a turning point and back. Either sign of motion is accepted.
- Static stiffness Ks = dF/dx [N/m], either the slope of a least-squares line F = Ks x + F0 over a
  window of displacement, or the tangent at an operating point from a local cubic fit (`local_tangent`).
- Nonlinearity [-] = max |F_i - (Ks x_i + F0)| over the window / (max F - min F over the window):
  the largest deviation of the data from the fitted line relative to the force range.
- Hysteresis energy per cycle [J] = |closed-loop integral of F dx| (shoelace area of the loop);
  relative to the work of loading W = integral of F dx along the loading branch.
- Dynamic stiffness Kr = dynamic_factor * Ks; viscous damping Br = Kr tan(phi) / w with
  w = 2 pi f, phi the rubber loss angle at frequency f (Kr and Br give loss angle phi at f).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.core.fitstats import (LocalTangent, as_column, check_in_range, fit_line, local_tangent, paired_columns,
                                   select_window)
from hem_cli.errors import InputError

BRANCHES = ("loading", "unloading", "mean")


# ---------------------------------------------------------------------------------------------
# branches and hysteresis


@dataclass(frozen=True)
class Branches:
    """Index arrays of the loading and unloading branches of a test (in sample order).

    loading : samples 0..turn (the turning point included in both branches when is_loop).
    unloading : samples turn..end (empty when not a loop).
    turn : index of the turning point (largest |x - x[0]|).
    is_loop : True when the unloading part spans at least half of the loading travel.
    """

    loading: np.ndarray
    unloading: np.ndarray
    turn: int
    is_loop: bool


def _reversals(x: np.ndarray, threshold: float) -> int:
    """Number of direction reversals larger than `threshold` (a zig-zag counter that ignores noise)."""
    count, direction = 0, 0
    ref = x[0]
    for v in x[1:]:
        if direction >= 0 and v < ref - threshold:
            count += direction > 0
            direction, ref = -1, v
        elif direction <= 0 and v > ref + threshold:
            count += direction < 0
            direction, ref = 1, v
        elif (direction > 0 and v > ref) or (direction < 0 and v < ref):
            ref = v
    return count


def split_branches(displacement, force=None, *, source: str = "<data>") -> Branches:
    """Detect the loading and unloading branches of one test loop.

    The turning point is the sample farthest from the first one, |x - x[0]| largest. The samples
    after it form the unloading branch if they return over at least half the travel (is_loop);
    a short tail is ignored (is_loop False, loading = all samples up to the turn). More than one
    direction reversal (beyond 5% of the travel, so noise does not count) is an InputError: give
    one loop.
    """
    x = as_column(displacement, "displacement", source)
    if force is not None:
        paired_columns(x, force, "displacement", "force", source)
    travel = float(np.ptp(x))
    if travel == 0:
        raise InputError("displacement is constant; a stiffness needs varying displacement", where=source)
    n_rev = _reversals(x, 0.05 * travel)
    if n_rev > 1:
        raise InputError(
            f"displacement is not monotonic within a branch: it reverses direction {n_rev} times",
            where=source,
            hint="give one loading branch, or one loop (loading then unloading)",
        )
    dist = np.abs(x - x[0])
    turn = int(np.argmax(dist))
    back = dist[turn] - dist[turn:].min()
    is_loop = x.size - turn >= 3 and back >= 0.5 * dist[turn]
    loading = np.arange(0, turn + 1)
    unloading = np.arange(turn, x.size) if is_loop else np.arange(0)
    return Branches(loading, unloading, turn, bool(is_loop))


@dataclass(frozen=True)
class Hysteresis:
    """Loop energetics.

    energy : [J] area enclosed by the loop, |closed integral of F dx| (energy dissipated per cycle).
    work_loading : [J] |integral of F dx| along the loading branch.
    relative : [-] energy / work_loading.
    max_force_gap : [N] largest |F_loading(x) - F_unloading(x)| over the common displacement range,
        from smooth (degree-5 polynomial) fits of both branches, so noise does not inflate it.
    at_displacement : [m] where the gap is largest.
    """

    energy: float
    work_loading: float
    relative: float
    max_force_gap: float
    at_displacement: float


def _smooth(x: np.ndarray, y: np.ndarray):
    deg = int(min(5, x.size - 1))
    return np.polynomial.Polynomial.fit(x, y, deg)


def hysteresis(displacement, force, branches: Branches | None = None, *, source: str = "<data>") -> Hysteresis:
    """Hysteresis of a test loop (see `Hysteresis`). InputError if the data are not a loop."""
    x, f = paired_columns(displacement, force, "displacement", "force", source)
    b = branches or split_branches(x, f, source=source)
    if not b.is_loop:
        raise InputError("the data are not a loop (no unloading branch); no hysteresis", where=source)
    # shoelace area of the closed polygon loading -> unloading -> back to the start
    energy = float(0.5 * abs(np.sum(x * np.roll(f, -1) - np.roll(x, -1) * f)))
    xl, fl = x[b.loading], f[b.loading]
    xu, fu = x[b.unloading], f[b.unloading]
    work = float(abs(np.trapezoid(fl, xl)))
    lo = max(xl.min(), xu.min())
    hi = min(xl.max(), xu.max())
    grid = np.linspace(lo, hi, 401)
    gap = np.abs(_smooth(xl, fl)(grid) - _smooth(xu, fu)(grid))
    i = int(np.argmax(gap))
    rel = energy / work if work > 0 else float("nan")
    return Hysteresis(energy, work, float(rel), float(gap[i]), float(grid[i]))


# ---------------------------------------------------------------------------------------------
# static stiffness


@dataclass(frozen=True)
class StaticStiffness:
    """Static stiffness of the rubber spring.

    Ks : [N/m] the result: line slope (method "line") or tangent at the operating point ("tangent").
    Ks_stderr : [N/m] standard error of Ks: from the fit residuals (line); the root of the
        estimated mean squared error, truncation included (tangent).
    method : "line" | "tangent".
    r2, nonlinearity : of the least-squares line over `window` (always fitted); nonlinearity is
        max |F - line| / force range over the window [-].
    line_slope, line_intercept : [N/m], [N] the line F = line_slope x + line_intercept.
    secant : [N/m] method "line": (F(hi) - F(lo)) / (hi - lo) over the window; method "tangent":
        (F(at) - F(x0)) / (at - x0) from the branch start x0. F values from a smooth cubic fit.
    tangent : [N/m] method "line": dF/dx at the window midpoint (smooth cubic fit over the window);
        method "tangent": equal to Ks (`local_tangent` at `at`).
    at, force_at : [m], [N] operating point of the tangent (None for method "line").
    window : (lo, hi) [m] displacement window of the line (clipped to the data).
    n_points : points in the window (line) or in the local fit (tangent).
    tangent_fit : method "tangent": the local fit (its window and truncation error), else None.
    branch : "loading" | "unloading" | "mean" (branch used; "loading" for a single branch).
    hysteresis : Hysteresis when the data are a loop, else None.
    """

    Ks: float
    Ks_stderr: float
    method: str
    r2: float
    nonlinearity: float
    line_slope: float
    line_intercept: float
    secant: float
    tangent: float
    at: float | None
    force_at: float | None
    window: tuple[float, float]
    n_points: int
    branch: str
    is_loop: bool
    hysteresis: Hysteresis | None
    warnings: tuple[str, ...]
    tangent_fit: LocalTangent | None = None


def branch_data(x: np.ndarray, f: np.ndarray, b: Branches, branch: str, source: str):
    """(x, F) of the chosen branch, sorted by x. "mean" averages loading and unloading forces on the
    loading displacements within the common range (unloading interpolated linearly)."""
    if branch not in BRANCHES:
        raise InputError(f"unknown branch {branch!r}; use one of {', '.join(BRANCHES)}", where=source)
    if branch != "loading" and not b.is_loop:
        raise InputError(
            f"branch {branch!r} needs a loop (loading then unloading); the data have one branch",
            where=source,
        )

    def sort(idx):
        o = np.argsort(x[idx], kind="stable")
        return x[idx][o], f[idx][o]

    xl, fl = sort(b.loading)
    if branch == "loading":
        return xl, fl
    xu, fu = sort(b.unloading)
    if branch == "unloading":
        return xu, fu
    keep = (xl >= xu.min()) & (xl <= xu.max())
    return xl[keep], 0.5 * (fl[keep] + np.interp(xl[keep], xu, fu))


def _find_x_at_force(x: np.ndarray, f: np.ndarray, target: float, source: str) -> float:
    """Displacement where the (x-sorted) branch reaches `target` force: the mean of all crossings,
    which must lie close together (else the force is not monotonic there)."""
    if not (f.min() <= target <= f.max()):
        raise InputError(
            f"at_force = {target:g} N is outside the force range {f.min():g}..{f.max():g} N of the branch",
            where=source,
        )
    d = f - target
    xs = [float(x[i]) for i in np.flatnonzero(d == 0)]
    s = np.flatnonzero(d[:-1] * d[1:] < 0)
    xs += [float(x[i] - d[i] * (x[i + 1] - x[i]) / (d[i + 1] - d[i])) for i in s]
    xs = np.array(sorted(xs))
    if np.ptp(xs) > 0.05 * np.ptp(x):
        raise InputError(
            f"force is not monotonic in displacement: {target:g} N is reached at "
            f"{xs.min() * 1e3:g} and {xs.max() * 1e3:g} mm",
            where=source,
            hint="give the operating point as a displacement (at) instead",
        )
    return float(xs.mean())


def _cubic(x: np.ndarray, y: np.ndarray):
    return np.polynomial.Polynomial.fit(x, y, int(min(3, x.size - 1)))


def static_stiffness(
    displacement,
    force,
    *,
    window=None,
    at: float | None = None,
    at_force: float | None = None,
    branch: str = "loading",
    tangent_half_width: float | None = None,
    source: str = "<data>",
) -> StaticStiffness:
    """Static stiffness Ks [N/m] of the rubber spring from force [N] vs displacement [m].

    window : (lo, hi) [m] of the least-squares line F = Ks x + F0 (default: the whole branch).
    at : [m] operating point: Ks is the tangent dF/dx there (`local_tangent`: a local cubic over
        the window of least estimated error, or within tangent_half_width [m] of `at` if given);
        Ks_stderr includes the truncation error.
    at_force : [N] operating point given as a force (mutually exclusive with `at`).
    branch : "loading" (default), "unloading" or "mean" of the two, for a test loop.
    The line over `window` is always fitted and reported (r2, nonlinearity), also for a tangent;
    its warnings (R^2, nonlinearity) are given only when Ks is the line.
    """
    x, f = paired_columns(displacement, force, "displacement", "force", source)
    if at is not None and at_force is not None:
        raise InputError("give the operating point as at or at_force, not both", where=source)
    b = split_branches(x, f, source=source)
    xb, fb = branch_data(x, f, b, branch, source)
    if xb.size < 3 or np.ptp(xb) == 0:
        raise InputError(f"the {branch} branch has fewer than 3 distinct displacements", where=source)
    warnings: list[str] = []
    sel, win, w = select_window(xb, window, "mm", 1e3, source, "displacement")
    warnings += w
    line = fit_line(xb[sel], fb[sel])
    if at is None and at_force is None:  # the line's quality concerns Ks only when Ks is the line
        if line.slope <= 0:
            warnings.append(f"the fitted stiffness {line.slope:g} N/m is not positive: check the sign of force")
        if line.nonlinearity > 0.05:
            warnings.append(
                f"the data deviate from the line by {100 * line.nonlinearity:.1f}% of the force range: "
                "narrow the window or give an operating point"
            )
        if line.r2 < 0.99:
            warnings.append(f"R^2 of the line is {line.r2:.4f} (< 0.99)")

    hyst = hysteresis(x, f, b, source=source) if b.is_loop else None
    if at_force is not None:
        at = _find_x_at_force(xb, fb, float(at_force), source)
    if at is not None:
        at = float(at)
        check_in_range(at, xb, "operating point at", "mm", 1e3, source)
        if tangent_half_width is not None and not tangent_half_width > 0:
            raise InputError(f"tangent_half_width must be positive, got {tangent_half_width:g} m", where=source)
        tan = local_tangent(xb, fb, at, tangent_half_width)
        ks, se, f_at, n = tan.slope, tan.stderr, tan.value, tan.n_points
        if ks <= 0:
            warnings.append(f"the tangent stiffness {ks:g} N/m is not positive: check the sign of force")
        x0 = float(x[0])
        smooth = _cubic(xb, fb)
        secant = (float(smooth(at)) - float(smooth(x0))) / (at - x0) if at != x0 else ks
        return StaticStiffness(
            ks, se, "tangent", line.r2, line.nonlinearity, line.slope, line.intercept,
            float(secant), ks, at, f_at, win, n, branch, b.is_loop, hyst, tuple(warnings), tan,
        )
    lo, hi = win
    smooth = _cubic(xb[sel], fb[sel])
    secant = (float(smooth(hi)) - float(smooth(lo))) / (hi - lo)
    tangent = float(smooth.deriv()(0.5 * (lo + hi)))
    return StaticStiffness(
        line.slope, line.slope_stderr, "line", line.r2, line.nonlinearity, line.slope,
        line.intercept, float(secant), tangent, None, None, win, line.n_points, branch, b.is_loop,
        hyst, tuple(warnings),
    )


# ---------------------------------------------------------------------------------------------
# dynamic stiffness and damping


DAMPING_FORMS = ("chain", "viscous", "hysteretic")  # how a loss angle becomes rubber damping (rubber_dynamics)
CHAIN_REFERENCE_HZ = 10.0  # the chain's reference frequency (|K*| = Kr there) when at_frequency is not given


@dataclass(frozen=True)
class RubberDynamics:
    """Dynamic rubber parameters: Kr and one form of rubber damping (or none).

    chain : core.rubber.ChainFit of the loss angle (form "chain"), None otherwise.
    Ks : [N/m] static stiffness given.
    Kr : [N/m] = dynamic_factor * Ks.
    Br : [N s/m] viscous damping, Kr tan(loss_angle) / (2 pi at_frequency) (form "viscous"), or
        `damping` as given; None otherwise.
    loss_factor : [-] hysteretic loss factor eta, tan(loss_angle) (form "hysteretic") or as given;
        None otherwise. The LP model then uses Br = eta Kr / w at each excitation frequency w.
    dynamic_factor : [-]. loss_angle : [rad] and at_frequency : [Hz] as given (None otherwise).
    form : "chain" (chain set), "hysteretic" (loss_factor set), "viscous" (Br set) or None (no
        damping given).
    """

    Ks: float
    Kr: float
    Br: float | None
    dynamic_factor: float
    loss_factor: float | None
    loss_angle: float | None
    at_frequency: float | None
    warnings: tuple[str, ...]
    form: str | None = None
    chain: object | None = None


def rubber_dynamics(
    Ks: float,
    *,
    factor: float = 1.4,
    loss_angle: float | None = None,
    at_frequency: float | None = None,
    damping: float | None = None,
    loss_factor: float | None = None,
    form: str = "chain",
) -> RubberDynamics:
    """Kr = factor * Ks [N/m] and the rubber's damping, given in one of three ways.

    Ks : [N/m] > 0. factor : [-] > 0 (warning outside 1.2..1.6, the range reported for rubber
    springs). The damping, at most one of:
    - loss_angle : [rad] in (0, pi/2) (warning outside 3..6 degrees), read by `form`:
      "chain" (the default): the causal generalized Maxwell chain of that constant loss angle with
      |K*| = Kr at at_frequency [Hz] (default CHAIN_REFERENCE_HZ), `core.rubber.fit_loss_angle`;
      "hysteretic": loss factor eta = tan(loss_angle), the same loss angle at every
      frequency (at_frequency [Hz], where the angle was measured, is only recorded);
      "viscous" (the paper's): Br = Kr tan(loss_angle) / w, w = 2 pi at_frequency (needed), a
      rubber loss angle atan(w Br / Kr) that grows with frequency.
    - damping : [N s/m] >= 0, a viscous Br given directly.
    - loss_factor : [-] >= 0, a hysteretic eta given directly (warning outside tan 3..6 deg =
      0.052..0.105).
    Rubber alone, hysteretic: K* = Kr (1 + j eta), loss angle atan(eta), Kd = Kr sqrt(1 + eta^2) at
    every frequency; viscous: K* = Kr + j w Br; chain: Kd = Kr at at_frequency, the loss angle
    within 0.05 deg of loss_angle over 1-200 Hz and the storage rising with frequency.
    """
    warnings: list[str] = []
    Ks, factor = _checked_stiffness(Ks, factor, form, warnings)
    Kr = factor * Ks
    given = [name for name, v in (("loss_angle", loss_angle), ("damping", damping), ("loss_factor", loss_factor))
             if v is not None]
    if len(given) > 1:
        raise InputError(f"give one of loss_angle, damping, loss_factor for the rubber's damping, not {' and '.join(given)}")
    fr = None
    if at_frequency is not None:
        fr = float(at_frequency)
        if not np.isfinite(fr) or fr <= 0:
            raise InputError(f"at_frequency must be positive, got {fr:g} Hz")
    Br = eta = used = chain = None
    if loss_angle is not None:
        Br, eta, chain, fr = _loss_angle_damping(float(loss_angle), Kr, fr, form, warnings)
        used = form
    elif fr is not None:
        warnings.append("at_frequency is ignored without loss_angle")
    if damping is not None:
        Br, used = float(damping), "viscous"
        if not np.isfinite(Br) or Br < 0:
            raise InputError(f"damping must be non-negative, got {Br:g} N*s/m")
    if loss_factor is not None:
        eta, used = float(loss_factor), "hysteretic"
        if not np.isfinite(eta) or eta < 0:
            raise InputError(f"loss factor must be non-negative, got {eta:g}")
        if not np.tan(np.radians(3)) <= eta <= np.tan(np.radians(6)):
            warnings.append(f"loss factor {eta:g} is outside 0.052..0.105 (tan of 3..6 deg)")
    return RubberDynamics(
        Ks, float(Kr), None if Br is None else float(Br), factor, eta,
        None if loss_angle is None else float(loss_angle), fr, tuple(warnings), used, chain,
    )


def _checked_stiffness(Ks, factor, form: str, warnings: list[str]) -> tuple[float, float]:
    """Ks [N/m] and the dynamic factor as floats, both positive, and the damping form known; a
    warning for a factor outside the range reported for rubber springs."""
    Ks = float(Ks)
    if not np.isfinite(Ks) or Ks <= 0:
        raise InputError(f"Ks must be positive, got {Ks:g} N/m")
    factor = float(factor)
    if not np.isfinite(factor) or factor <= 0:
        raise InputError(f"dynamic factor must be positive, got {factor:g}")
    if form not in DAMPING_FORMS:
        raise InputError(f"damping form must be one of {', '.join(DAMPING_FORMS)}, got {form!r}")
    if not 1.2 <= factor <= 1.6:
        warnings.append(f"dynamic factor {factor:g} is outside 1.2..1.6, the range reported for rubber springs")
    return Ks, factor


def _loss_angle_damping(phi: float, Kr: float, fr: float | None, form: str, warnings: list[str]):
    """(Br, eta, chain, at_frequency) of a loss angle phi [rad] read in `form` (`rubber_dynamics`)."""
    if not np.isfinite(phi) or not 0 < phi < np.pi / 2:
        raise InputError(f"loss angle must be in (0, 90) deg, got {np.degrees(phi):g} deg")
    deg = np.degrees(phi)
    if not 3.0 <= deg <= 6.0:
        warnings.append(f"rubber loss angle {deg:g} deg is outside 3..6 deg, the typical range")
    if form == "viscous":
        if fr is None:
            raise InputError("a viscous loss angle needs at_frequency (Br = Kr tan(phi) / (2 pi f))")
        return Kr * np.tan(phi) / (2 * np.pi * fr), None, None, fr
    if form == "chain":
        from hem_cli.core.rubber import fit_loss_angle

        fr = CHAIN_REFERENCE_HZ if fr is None else fr
        return None, None, fit_loss_angle(phi, Kr, fr), fr
    return None, float(np.tan(phi)), None, fr
