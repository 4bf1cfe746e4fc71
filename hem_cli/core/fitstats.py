"""Least-squares statistics shared by the fits (Ogden, stiffness, chamber, identification,
calibration).

- Lines and local tangents: `fit_line` (slope, its standard error from the residual scatter,
  R^2, nonlinearity) and `local_tangent` (the slope of a local cubic, with its truncation error),
  with the checks of the columns and windows they are fitted over.
- From a Jacobian J of the residuals at the optimum and the residual variance s^2:
  `covariance` s^2 (J^T J)^-1, `standard_errors`, `correlation`, and `scaled_condition`, the
  condition number of J^T J with the columns of J scaled to unit norm (independent of the
  parameters' units). `undefined_reason` says why no standard errors can be given.
- `Estimate`, one fitted parameter as every fit reports it, and the identifiability rule the fits
  share: a parameter the data do not determine has a relative standard error above
  MAX_REL_STDERR = 50 % (`stderr_too_large`, NaN included) or |correlation| above
  MAX_CORRELATION = 0.99 with another free parameter (`too_correlated`): only a combination is
  determined.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError


@dataclass(frozen=True)
class LineFit:
    """Least-squares line y = slope x + intercept with diagnostics."""

    slope: float
    intercept: float
    slope_stderr: float
    r2: float
    nonlinearity: float  # max |y - line| / (max y - min y)
    n_points: int


def as_column(values, name: str, source: str) -> np.ndarray:
    """1-D float array; InputError on NaN/inf or too few values."""
    a = np.asarray(values, dtype=float).ravel()
    if a.size < 3:
        raise InputError(f"{name} has {a.size} values; need at least 3", where=source)
    bad = ~np.isfinite(a)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"{name} has a non-finite value (NaN or inf) at row {i + 1}", where=source)
    return a


def paired_columns(x, y, xname: str, yname: str, source: str) -> tuple[np.ndarray, np.ndarray]:
    x = as_column(x, xname, source)
    y = as_column(y, yname, source)
    if x.size != y.size:
        raise InputError(f"{xname} has {x.size} values but {yname} has {y.size}", where=source)
    if np.ptp(x) == 0:
        raise InputError(
            f"{xname} is constant ({x[0]:g}); a slope d{yname}/d{xname} needs varying {xname}",
            where=source,
        )
    if np.ptp(y) == 0:
        raise InputError(f"{yname} is constant ({y[0]:g}); the slope would be zero", where=source)
    return x, y


def fit_line(x: np.ndarray, y: np.ndarray) -> LineFit:
    """Least-squares line through (x, y); slope stderr from the residual scatter."""
    n = x.size
    xm, ym = x.mean(), y.mean()
    sxx = float(np.sum((x - xm) ** 2))
    slope = float(np.sum((x - xm) * (y - ym)) / sxx)
    intercept = float(ym - slope * xm)
    res = y - (slope * x + intercept)
    ss_res = float(np.sum(res**2))
    ss_tot = float(np.sum((y - ym) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0
    se = float(np.sqrt(ss_res / (n - 2) / sxx)) if n > 2 else float("nan")
    yr = float(np.ptp(y))
    nonlin = float(np.max(np.abs(res)) / yr) if yr > 0 else 0.0
    return LineFit(slope, intercept, se, r2, nonlin, n)


@dataclass(frozen=True)
class LocalTangent:
    """Tangent dy/dx at a point from a local polynomial fit (see `local_tangent`).

    slope : dy/dx at the point.
    stderr : root of the estimated mean squared error of the slope: the fit's variance plus the
        squared truncation error (the curvature in the window that the cubic does not follow).
    truncation : the estimated truncation error (>= 0), included in stderr.
    value : y at the point (the fit's constant term).
    half_width : the largest |x - at| in the window (x units).
    n_points : points in the window.
    """

    slope: float
    stderr: float
    truncation: float
    value: float
    half_width: float
    n_points: int

_TANGENT_DEGREE = 3  # local cubic: its slope at the centre of a symmetric window is exact to O(h^4)

_TANGENT_MIN_POINTS = 8  # the degree-5 check fit of the truncation error needs >= 7


def _poly_slope(u: np.ndarray, y: np.ndarray, degree: int) -> tuple[float, float, float]:
    """(slope, slope variance, constant) of a least-squares polynomial in u at u = 0."""
    A = np.vander(u, degree + 1, increasing=True)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    dof = u.size - degree - 1
    var = float(np.sum(res**2)) / dof * float(np.linalg.pinv(A.T @ A)[1, 1]) if dof > 0 else 0.0
    return float(coef[1]), var, float(coef[0])


def local_tangent(x: np.ndarray, y: np.ndarray, at: float, half_width: float | None = None) -> LocalTangent:
    """Tangent dy/dx at `at` from a local cubic least-squares fit in (x - at).

    The rule: a cubic over the points with |x - at| <= h. The truncation error of its slope s3 is
    estimated by the change to the slope s5 of a degree-5 fit over the same points: bias^2 =
    (s5 - s3)^2, whose expectation is the squared truncation error plus Var(s5) - Var(s3) (the
    variance of the difference of nested least-squares slopes): a cautious estimate, so that the
    selection below does not favour windows whose noise hides their curvature. The estimated mean
    squared error of the slope is Var(s3) + bias^2. h is `half_width` if given, else the window of
    the k nearest points that minimises that error, over k on a geometric ladder from 8 points to
    all of them (the widest, on ties: on a cubic that is all the points). Fewer than 8 points: one
    cubic (or lower) fit through all of them and no truncation estimate.
    """
    d = np.asarray(x, float) - float(at)
    y = np.asarray(y, float)
    order = np.argsort(np.abs(d), kind="stable")
    n = d.size
    if half_width is not None:
        ladder = [int(np.sum(np.abs(d) <= half_width))]
    else:
        ladder = sorted({int(k) for k in np.geomspace(min(_TANGENT_MIN_POINTS, n), n, 16).round()})
    best = None
    for k in ladder:
        sel = order[:max(k, min(n, 5))]
        t = d[sel]
        scale = float(np.max(np.abs(t))) or 1.0
        u = t / scale
        deg = min(_TANGENT_DEGREE, sel.size - 2)
        s3, v3, y0 = _poly_slope(u, y[sel], deg)
        bias2 = 0.0
        if sel.size >= _TANGENT_MIN_POINTS:
            s5, v5, _ = _poly_slope(u, y[sel], 5)
            bias2 = (s5 - s3) ** 2
        mse = v3 + bias2
        cand = LocalTangent(s3 / scale, float(np.sqrt(mse)) / scale, float(np.sqrt(bias2)) / scale, y0,
                            scale, int(sel.size))
        if best is None or cand.stderr <= best.stderr * (1 + 1e-9):
            best = cand
    return best


def select_window(x: np.ndarray, window, unit_label: str, scale: float, source: str, what: str):
    """Indices with lo <= x <= hi, the (clipped) window and warnings.

    A window entirely outside the data is an error; one reaching past the data is clipped with a
    warning. `scale`/`unit_label` only format messages (e.g. 1e3, "mm").
    """
    warnings: list[str] = []
    xmin, xmax = float(x.min()), float(x.max())
    if window is None:
        return np.ones(x.size, bool), (xmin, xmax), warnings
    lo, hi = (float(v) for v in window)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise InputError(f"{what} window {lo}..{hi} is not finite", where=source)
    if lo > hi:
        lo, hi = hi, lo
    if lo == hi:
        raise InputError(f"{what} window {lo * scale:g}..{hi * scale:g} {unit_label} is empty", where=source)
    fmt = lambda v: f"{v * scale:g}"  # noqa: E731
    if hi < xmin or lo > xmax:
        raise InputError(
            f"{what} window {fmt(lo)}..{fmt(hi)} {unit_label} is outside the data "
            f"({fmt(xmin)}..{fmt(xmax)} {unit_label})",
            where=source,
        )
    tol = 1e-9 * (xmax - xmin)
    if lo < xmin - tol or hi > xmax + tol:
        warnings.append(
            f"{what} window {fmt(lo)}..{fmt(hi)} {unit_label} reaches past the data "
            f"({fmt(xmin)}..{fmt(xmax)} {unit_label}); clipped"
        )
        lo, hi = max(lo, xmin), min(hi, xmax)
    sel = (x >= lo - tol) & (x <= hi + tol)
    n = int(sel.sum())
    if n < 3:
        raise InputError(
            f"{what} window {fmt(lo)}..{fmt(hi)} {unit_label} holds {n} points; need at least 3",
            where=source,
        )
    if np.ptp(x[sel]) == 0:
        raise InputError(f"all points in the {what} window have the same value", where=source)
    return sel, (lo, hi), warnings


def check_in_range(v: float, x: np.ndarray, name: str, unit: str, scale: float, source: str) -> None:
    lo, hi = float(x.min()), float(x.max())
    if not np.isfinite(v) or v < lo or v > hi:
        raise InputError(
            f"{name} = {v * scale:g} {unit} is outside the data range {lo * scale:g}..{hi * scale:g} {unit}",
            where=source,
        )


# ---------------------------------------------------------------------------------------------
# covariance, standard errors and correlation from a Jacobian


def residual_variance(residuals, n_params: int) -> float:
    """s^2 = sum r^2 / (m - n), m residuals and n parameters (at least one degree of freedom)."""
    r = np.asarray(residuals, float)
    return float(r @ r) / max(r.size - n_params, 1)


def covariance(J: np.ndarray, s2: float, *, rcond: float = 1e-10) -> np.ndarray:
    """s^2 (J^T J)^-1 by SVD of J; infinite variance along the directions whose singular value is
    below `rcond` of the largest (the parameters with a weight above 1e-6 in such a direction
    get inf rows and columns)."""
    _, S, Vt = np.linalg.svd(J, full_matrices=False)
    good = S > rcond * S[0] if S.size and S[0] > 0 else np.zeros(S.size, bool)
    cov = (Vt[good].T / S[good] ** 2) @ Vt[good] * s2
    if np.any(~good):
        null = np.abs(Vt[~good]).max(axis=0) > 1e-6
        cov[null, :] = np.inf
        cov[:, null] = np.inf
    return cov


def scaled_covariance(J: np.ndarray, s2: float) -> tuple[np.ndarray, np.ndarray]:
    """(s^2 (J^T J)^-1, (Js^T Js)^-1) with Js = J with its columns scaled to unit norm: the
    covariance of parameters of very different units (Pa and 1), and the scaled inverse, which
    gives the correlation also for exact data (s^2 = 0). J must have full column rank
    (`scaled_condition` finite)."""
    colnorm = np.linalg.norm(J, axis=0)
    js = J / colnorm
    inv = np.linalg.inv(js.T @ js)
    return s2 * inv / np.outer(colnorm, colnorm), inv


def scaled_condition(J: np.ndarray) -> float:
    """The 2-norm condition number of J^T J with the columns of J scaled to unit norm (inf when a
    column is zero or J is rank-deficient)."""
    colnorm = np.linalg.norm(J, axis=0)
    if np.any(colnorm == 0):
        return float("inf")
    sv = np.linalg.svd(J / colnorm, compute_uv=False)
    return float((sv[0] / sv[-1]) ** 2) if sv[-1] > 0 else float("inf")


def standard_errors(cov: np.ndarray) -> np.ndarray:
    """sqrt of the diagonal of a covariance (negative round-off clipped to 0; inf stays inf)."""
    return np.sqrt(np.clip(np.diag(cov), 0, None))


def correlation(cov: np.ndarray) -> np.ndarray:
    """The correlation matrix of a covariance (or of any matrix proportional to one): NaN where a
    variance is zero or infinite, 1 on the diagonal."""
    sd = standard_errors(cov)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr[~np.isfinite(corr)] = np.nan
    np.fill_diagonal(corr, 1.0)
    return corr


MAX_CONDITION = 1e14  # scaled condition number of J^T J beyond which it counts as singular


def undefined_reason(n_residuals: int, n_params: int, condition: float) -> str | None:
    """Why standard errors cannot be given (None when they can): no degrees of freedom left, or
    J^T J singular (scaled condition number above MAX_CONDITION)."""
    if n_residuals - n_params <= 0:
        return f"{n_residuals} residuals for {n_params} parameters leave no degrees of freedom"
    if not np.isfinite(condition) or condition > MAX_CONDITION:
        return f"J^T J is singular (scaled condition number {condition:.3g})"
    return None



# ---------------------------------------------------------------------------------------------
# estimates and the identifiability rule

MAX_REL_STDERR = 0.5  # relative standard error above which a parameter is not determined
MAX_CORRELATION = 0.99  # |correlation| with another free parameter above which only a combination is


def stderr_too_large(rel_stderr: float) -> bool:
    """The identifiability rule's first half: relative standard error above MAX_REL_STDERR (or NaN)."""
    return not rel_stderr <= MAX_REL_STDERR


def too_correlated(correlation: float) -> bool:
    """The rule's second half: |correlation| with another free parameter above MAX_CORRELATION
    (a NaN correlation, of a parameter with infinite variance, is not)."""
    return bool(np.isfinite(correlation) and abs(correlation) > MAX_CORRELATION)


@dataclass(frozen=True)
class Estimate:
    """One parameter of a fit, in its SI unit.

    value, stderr : the estimate and its standard error (nan when not fitted; inf when J^T J is
    singular along it). identifiable : the data determine it (the rule above, plus a fit's own
    checks); note : why not ("" when it is; "fixed" for a parameter held by the caller).
    fixed : held at a given value, not fitted. ci95 : 95 % interval, where the fit gives one.
    rel_stderr : |stderr / value| (inf at value 0; 0 for a fixed parameter).
    A calibration adds: key (the parameter-set key), start, lower, upper (its bounds), scaling
    ("log" or "linear"), sensitivity (rms over the stacked residuals of dr/du, u the scaled
    variable) and at_bound (the value sits on a bound: its stderr then means little).
    """

    name: str
    value: float
    stderr: float
    unit: str = ""
    identifiable: bool = True
    note: str = ""
    fixed: bool = False
    ci95: tuple[float, float] | None = None
    key: str = ""
    start: float = math.nan
    lower: float = -math.inf
    upper: float = math.inf
    scaling: str = ""
    sensitivity: float = math.nan
    at_bound: bool = False

    @property
    def rel_stderr(self) -> float:
        if self.fixed:
            return 0.0
        return abs(self.stderr / self.value) if self.value else math.inf

    @property
    def determined(self) -> bool:
        """The calibration's word for identifiable."""
        return self.identifiable

    @property
    def reason(self) -> str | None:
        """Why the parameter is not determined (None when it is)."""
        return self.note or None
