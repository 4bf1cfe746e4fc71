"""Incompressible Ogden rubber: stresses, strain energy, stability and a robust global fit.

Convention (DESIGN 4.1, "ogden"): the strain energy per undeformed volume is

    W = sum_n mu_n / alpha_n (l1^alpha_n + l2^alpha_n + l3^alpha_n - 3),    l1 l2 l3 = 1,

with mu_n [Pa] and alpha_n [1]; the initial shear modulus is mu0 = 0.5 sum_n mu_n alpha_n [Pa].
Stretches l are L/L0 (> 0; < 1 is compression). Stresses are nominal (force over undeformed area,
[Pa]), tension positive. The three homogeneous load cases and their nominal stress P(l):

    uniaxial     l1 = l, l2 = l3 = l^-1/2    P = sum mu_n (l^(a_n-1) - l^(-a_n/2-1)) = dW/dl
    biaxial      l1 = l2 = l, l3 = l^-2      P = sum mu_n (l^(a_n-1) - l^(-2a_n-1))  = 0.5 dW/dl
    shear        l1 = l, l2 = 1, l3 = 1/l    P = sum mu_n (l^(a_n-1) - l^(-a_n-1))   = dW/dl

("biaxial" is equibiaxial tension, "shear" is pure shear / planar tension.) All three share the
form P = sum mu_n (l^(a_n-1) - l^(-k a_n - 1)) with k = 1/2, 2, 1, which the code uses throughout.

Abaqus and felupe write W = sum 2 mu_i/alpha_i^2 (...), so mu_i = mu_n alpha_n / 2 (`to_abaqus`).

Example
-------
>>> import numpy as np
>>> mu, alpha = (0.63e6, 0.0012e6, -0.01e6), (1.3, 5.0, -2.0)        # Ogden (1972)
>>> round(initial_shear_modulus(mu, alpha))
422500
>>> round(float(nominal_stress("uniaxial", np.array([2.0]), mu, alpha)[0]))
602722
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy.optimize import least_squares

from hem_cli.core import fitstats
from hem_cli.errors import InputError

MODES: tuple[str, ...] = ("uniaxial", "biaxial", "shear")
# exponent factor k in P = mu (l^(a-1) - l^(-k a - 1)); also the W = mu/a (c1 l^a + c2 l^(-k a) + c0 - 3) weights
_K = {"uniaxial": 0.5, "biaxial": 2.0, "shear": 1.0}
_W_COEF = {"uniaxial": (1.0, 2.0, 0.0), "biaxial": (2.0, 1.0, 0.0), "shear": (1.0, 1.0, 1.0)}
_ALIASES = {
    "uniaxial": "uniaxial", "ut": "uniaxial", "tension": "uniaxial", "uniaxial_tension": "uniaxial",
    "biaxial": "biaxial", "equibiaxial": "biaxial", "et": "biaxial", "eb": "biaxial",
    "shear": "shear", "pure_shear": "shear", "pureshear": "shear", "planar": "shear", "ps": "shear",
}
WEIGHTINGS = ("relative", "absolute")
MAX_TERMS = 6


def normalise_mode(mode: str, *, where: str | None = None) -> str:
    """Map a mode name or alias ("equibiaxial", "pure_shear", "planar", ...) to uniaxial|biaxial|shear."""
    key = str(mode).strip().lower().replace("-", "_").replace(" ", "_")
    if key not in _ALIASES:
        raise InputError(f"unknown load case mode {mode!r}", where=where,
                         hint="use uniaxial, biaxial (equibiaxial) or shear (pure shear / planar)")
    return _ALIASES[key]


# ----------------------------------------------------------------------------------------------
# Data


@dataclass(frozen=True)
class LoadCase:
    """One homogeneous test: nominal stress against stretch.

    mode : uniaxial | biaxial | shear (aliases accepted, stored normalised)
    stretch : array [1], L/L0
    stress : array [Pa], nominal stress (force / undeformed area), tension positive
    source : label for messages (file name)
    lines : file line of each point (1-based), for messages; None gives point numbers instead
    """

    mode: str
    stretch: np.ndarray
    stress: np.ndarray
    source: str = "<data>"
    lines: tuple[int, ...] | None = None

    def __post_init__(self):
        object.__setattr__(self, "mode", normalise_mode(self.mode, where=self.source))
        for name in ("stretch", "stress"):
            try:
                arr = np.asarray(getattr(self, name), dtype=float).ravel()
            except (TypeError, ValueError) as exc:
                raise InputError(f"{name} values are not numbers ({exc})", where=self.source) from None
            object.__setattr__(self, name, arr)
        if self.stretch.size != self.stress.size:
            raise InputError(f"{self.stretch.size} stretch values but {self.stress.size} stress values",
                             where=self.source)
        if self.lines is not None:
            lines = tuple(int(x) for x in self.lines)
            if len(lines) != self.stretch.size:
                raise InputError(f"{len(lines)} line numbers for {self.stretch.size} points", where=self.source)
            object.__setattr__(self, "lines", lines)

    def where(self, i: int) -> str:
        """'file:line' of point i, or 'file point i+1' without line numbers."""
        if self.lines is not None:
            return f"{self.source}:{self.lines[i]}"
        return f"{self.source} (point {i + 1})"


@dataclass(frozen=True)
class StabilityCheck:
    """Drucker stability of one homogeneous mode over a stretch range.

    stable : True if dP/dl > 0 at every grid point of stretch_range
    first_unstable_stretch : the unstable grid stretch nearest to 1 (in |ln l|), None if stable
    """

    mode: str
    stable: bool
    first_unstable_stretch: float | None
    stretch_range: tuple[float, float]


@dataclass(frozen=True)
class CaseQuality:
    """Fit quality on one load case, over its usable points.

    n : points used; r2 : coefficient of determination on stress; rms_rel, max_rel : RMS and max of
    |P_model/P_data - 1| over points with non-zero stress [1]; rms_abs : RMS of P_model - P_data [Pa].
    """

    mode: str
    source: str
    n: int
    r2: float
    rms_rel: float
    max_rel: float
    rms_abs: float


@dataclass(frozen=True)
class OgdenFit:
    """Result of `fit_ogden` (convention of this module; SI).

    mu [Pa], alpha [1] : constants, sorted by alpha descending
    mu_stderr, alpha_stderr : standard errors, s^2 (J^T J)^-1 at the optimum; None where not
        estimable (reason in warnings)
    mu0, mu0_stderr [Pa] : initial shear modulus 0.5 sum mu alpha and its standard error
    cost : 0.5 sum r^2 of the weighted residuals; relative: r = P_model/P_data - 1 [1];
        absolute: r = P_model - P_data, so cost is in Pa^2
    condition_number : of J^T J with columns of J scaled to unit norm (2-norm condition)
    correlation : parameter correlation matrix in order (mu_1..mu_N, alpha_1..alpha_N); () if singular
    stability : one StabilityCheck per mode (uniaxial, biaxial, shear) over stability_range
    n_starts : multi-start count used; converged : the final polish met its tolerance
    n_points : residuals used; dof : n_points - 2 N; starts_cost : best cost per start (diagnostic)
    """

    mu: tuple[float, ...]
    alpha: tuple[float, ...]
    mu_stderr: tuple[float | None, ...]
    alpha_stderr: tuple[float | None, ...]
    mu0: float
    mu0_stderr: float | None
    cost: float
    weighting: str
    n_terms: int
    cases: tuple[CaseQuality, ...]
    condition_number: float
    correlation: tuple[tuple[float, ...], ...]
    stability: tuple[StabilityCheck, ...]
    warnings: tuple[str, ...]
    n_starts: int
    converged: bool
    n_points: int = 0
    dof: int = 0
    starts_cost: tuple[float, ...] = field(default=(), repr=False)

    @property
    def abaqus_mu(self) -> tuple[float, ...]:
        """mu_i [Pa] in the Abaqus/felupe convention (mu_i = mu_n alpha_n / 2)."""
        return tuple(float(x) for x in to_abaqus(self.mu, self.alpha))


# ----------------------------------------------------------------------------------------------
# Formulas


def _params(mu, alpha) -> tuple[np.ndarray, np.ndarray]:
    mu = np.atleast_1d(np.asarray(mu, dtype=float))
    alpha = np.atleast_1d(np.asarray(alpha, dtype=float))
    if mu.shape != alpha.shape or mu.ndim != 1:
        raise InputError(f"mu has {mu.size} terms but alpha has {alpha.size}")
    return mu, alpha


def _mode_k(mode: str) -> float:
    return _K[normalise_mode(mode)]


def nominal_stress(mode: str, stretch, mu, alpha) -> np.ndarray:
    """Nominal stress P [Pa] in a homogeneous incompressible mode (module docstring formulas).

    mode : uniaxial | biaxial | shear;  stretch : array [1];  mu : [Pa];  alpha : [1].
    For biaxial, P is the stress in each of the two equal in-plane directions (0.5 dW/dl).
    """
    mu, alpha = _params(mu, alpha)
    k = _mode_k(mode)
    lnl = np.log(np.asarray(stretch, dtype=float))[..., None]
    basis = np.exp((alpha - 1.0) * lnl) - np.exp((-k * alpha - 1.0) * lnl)
    return basis @ mu


def strain_energy(mode: str, stretch, mu, alpha) -> np.ndarray:
    """Strain energy W [J/m^3 = Pa] for the mode's principal stretches at stretch l.

    uniaxial (l, l^-1/2, l^-1/2), biaxial (l, l, l^-2), shear (l, 1, 1/l).
    """
    mu, alpha = _params(mu, alpha)
    mode = normalise_mode(mode)
    k = _K[mode]
    c1, c2, c0 = _W_COEF[mode]
    lnl = np.log(np.asarray(stretch, dtype=float))[..., None]
    terms = (c1 * np.exp(alpha * lnl) + c2 * np.exp(-k * alpha * lnl) + c0 - 3.0) / alpha
    return terms @ mu


def initial_shear_modulus(mu, alpha) -> float:
    """mu0 = 0.5 sum mu_n alpha_n [Pa]."""
    mu, alpha = _params(mu, alpha)
    return float(0.5 * np.sum(mu * alpha))


def to_abaqus(mu, alpha) -> np.ndarray:
    """Abaqus/felupe moduli mu_i = mu_n alpha_n / 2 [Pa], for W = sum 2 mu_i/alpha_i^2 (...)
    with the same alpha_i = alpha_n. Both conventions give the same W and sum mu_i = mu0."""
    mu, alpha = _params(mu, alpha)
    return mu * alpha / 2.0


def from_abaqus(mu_abaqus, alpha) -> np.ndarray:
    """Inverse of `to_abaqus`: mu_n = 2 mu_i / alpha_i [Pa]."""
    mu, alpha = _params(mu_abaqus, alpha)
    return 2.0 * mu / alpha


def tangent_slope(mode: str, stretch, mu, alpha) -> np.ndarray:
    """dP/dl [Pa] of the nominal stress-stretch curve:
    sum mu_n ((a_n - 1) l^(a_n-2) + (k a_n + 1) l^(-k a_n - 2))."""
    mu, alpha = _params(mu, alpha)
    k = _mode_k(mode)
    lnl = np.log(np.asarray(stretch, dtype=float))[..., None]
    d = (alpha - 1.0) * np.exp((alpha - 2.0) * lnl) + (k * alpha + 1.0) * np.exp((-k * alpha - 2.0) * lnl)
    return d @ mu


def drucker_stability(mu, alpha, stretch_range=(0.2, 8.0), n_grid: int = 4001) -> tuple[StabilityCheck, ...]:
    """Drucker stability check per mode (uniaxial, biaxial, shear), incompressible material.

    Criterion implemented: the tangent of the nominal stress-stretch curve of each homogeneous
    mode is positive, dP/dl > 0 (see `tangent_slope`), on a grid of `n_grid` stretches spaced
    uniformly in ln l over `stretch_range` (both the compression part l < 1 and the tension part
    l > 1). Not implemented: the full check (positive definiteness of the Hessian of W with respect
    to the principal logarithmic strains under incompressibility, as Abaqus does), which is
    stricter off these three paths. Note uniaxial compression at l is equibiaxial tension at
    l^-1/2, so the modes overlap in what they test.

    The reported first unstable stretch is the unstable grid point nearest to l = 1 in |ln l|,
    taking the nearest on each side of 1 and then the nearer of the two.
    """
    lo, hi = (float(stretch_range[0]), float(stretch_range[1]))
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise InputError(f"stability stretch range {lo}..{hi} is not an increasing range of positive stretches")
    grid = np.exp(np.linspace(np.log(lo), np.log(hi), int(n_grid)))
    if lo < 1.0 < hi:
        grid = np.union1d(grid, [1.0])
    out = []
    for mode in MODES:
        slope = tangent_slope(mode, grid, mu, alpha)
        bad = (slope <= 0.0) | ~np.isfinite(slope)
        first = None
        if bad.any():
            cand = grid[bad]
            first = float(cand[np.argmin(np.abs(np.log(cand)))])
        out.append(StabilityCheck(mode, not bad.any(), first, (lo, hi)))
    return tuple(out)


def constant_warnings(mu, alpha) -> tuple[str, ...]:
    """Warnings about a set of constants: mu0 <= 0, and degenerate terms (|alpha| < 0.1,
    |mu| > 1000 mu0, or two alphas within 5% of each other, which trade large opposite mu)."""
    mu, alpha = _params(mu, alpha)
    out = []
    mu0 = initial_shear_modulus(mu, alpha)
    if mu0 <= 0:
        out.append(f"initial shear modulus mu0 = {mu0:.4g} Pa <= 0: not a physical material")
    for i in range(mu.size):
        if abs(alpha[i]) < 0.1:
            out.append(f"degenerate term {i + 1}: |alpha| = {abs(alpha[i]):.3g} < 0.1")
        if mu0 > 0 and abs(mu[i]) > 1e3 * mu0:
            out.append(f"degenerate term {i + 1}: |mu| = {abs(mu[i]):.3g} Pa > 1000 mu0")
    for i in range(mu.size):
        for j in range(i + 1, mu.size):
            if abs(alpha[i] - alpha[j]) < 0.05 * max(1.0, abs(alpha[i]), abs(alpha[j])):
                out.append(
                    f"degenerate terms {i + 1} and {j + 1}: nearly equal alpha ({alpha[i]:.4g}, {alpha[j]:.4g})"
                )
    return tuple(out)


# ----------------------------------------------------------------------------------------------
# Fitting


@dataclass(frozen=True)
class _Stack:
    """All usable points of all cases, stacked, with per-point weights."""

    lnl: np.ndarray  # (m, 1) ln stretch
    k: np.ndarray  # (m, 1) mode factor
    data: np.ndarray  # (m,) P_data [Pa]
    w: np.ndarray  # (m,) residual weight: 1/P_data (relative) or 1/scale (absolute)
    case_index: np.ndarray  # (m,) which case
    scale: float  # 1 for relative, Pa scale for absolute


def _validate_case(case: LoadCase) -> np.ndarray:
    """Check one case; return the mask of its usable points (stretch != 1, stress != 0)."""
    if not isinstance(case, LoadCase):
        raise InputError(f"expected a LoadCase, got {type(case).__name__}")
    lam, p = case.stretch, case.stress
    if lam.size == 0:
        raise InputError("load case holds no points", where=case.source)
    for name, arr in (("stretch", lam), ("stress", p)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise InputError(f"{name} is {arr[bad[0]]} (not a finite number)", where=case.where(int(bad[0])))
    bad = np.flatnonzero(lam <= 0)
    if bad.size:
        raise InputError(
            f"stretch {lam[bad[0]]:g} <= 0 (stretch is L/L0 > 0)",
            where=case.where(int(bad[0])),
            hint="if this column is engineering strain, stretch = strain + 1",
        )
    # wrong sign: compression (l < 1) must have P < 0, tension P > 0; near l = 1 noise may flip it
    pmax = float(np.max(np.abs(p)))
    noise = (np.abs(lam - 1.0) <= 0.01) | (np.abs(p) <= 0.01 * pmax)
    wrong = ((lam < 1.0) & (p > 0.0)) | ((lam > 1.0) & (p < 0.0))
    bad = np.flatnonzero(wrong & ~noise)
    if bad.size:
        i = int(bad[0])
        kind = "compression (stretch < 1) with positive" if lam[i] < 1 else "tension (stretch > 1) with negative"
        raise InputError(
            f"{kind} stress: stretch {lam[i]:g}, stress {p[i]:g} Pa",
            where=case.where(i),
            hint="nominal stress must be negative in compression and positive in tension",
        )
    return (lam != 1.0) & (p != 0.0)


def _stack(cases: Sequence[LoadCase], weighting: str) -> _Stack:
    lnl, k, data, idx = [], [], [], []
    for j, case in enumerate(cases):
        use = _validate_case(case)
        lnl.append(np.log(case.stretch[use]))
        data.append(case.stress[use])
        k.append(np.full(int(use.sum()), _K[case.mode]))
        idx.append(np.full(int(use.sum()), j))
    data_a = np.concatenate(data)
    if weighting == "relative":
        w, scale = 1.0 / data_a, 1.0
    else:
        scale = float(np.sqrt(np.mean(data_a**2)))
        w = np.full(data_a.size, 1.0 / scale)
    return _Stack(np.concatenate(lnl)[:, None], np.concatenate(k)[:, None], data_a, w, np.concatenate(idx), scale)


def _basis(s: _Stack, alpha: np.ndarray):
    """Basis F (m, N) with P = F @ mu, and the two exponentials for derivatives."""
    e1 = np.exp((alpha - 1.0) * s.lnl)
    e2 = np.exp((-s.k * alpha - 1.0) * s.lnl)
    return e1 - e2, e1, e2


def _project(s: _Stack, alpha: np.ndarray):
    """Variable projection: mu minimising the weighted residual for given alpha."""
    f = _basis(s, alpha)[0]
    a = s.w[:, None] * f
    b = s.w * s.data
    mu = np.linalg.lstsq(a, b, rcond=None)[0]
    return mu, a @ mu - b


class _VarPro:
    """Residual and exact (Golub-Pereyra) Jacobian of the variable-projection problem in alpha,
    for the last alpha (least_squares asks for both at the same point; the Jacobian is made only
    where it is asked for, not at the trial points least_squares rejects)."""

    def __init__(self, s: _Stack):
        self.s = s
        self.b = s.w * s.data
        self._key = None

    def _eval(self, alpha: np.ndarray):
        key = alpha.tobytes()
        if key == self._key:
            return
        s = self.s
        f, e1, e2 = _basis(s, alpha)
        a = s.w[:, None] * f
        q, rr = np.linalg.qr(a)
        try:
            mu = np.linalg.solve(rr, q.T @ self.b)
        except np.linalg.LinAlgError:
            mu = np.linalg.lstsq(a, self.b, rcond=None)[0]
        r = a @ mu - self.b
        parts = None
        if not np.all(np.isfinite(mu)) or np.abs(np.diag(rr)).min() < 1e-12 * np.abs(np.diag(rr)).max():
            mu = np.linalg.lstsq(a, self.b, rcond=None)[0]
            r = a @ mu - self.b
        else:
            parts = (e1, e2, q, rr, r.copy())  # r as it is now: least_squares owns the array it is given
        self._key, self.mu, self.r, self._parts, self.jac = key, mu, r, parts, None

    def fun(self, alpha):
        self._eval(alpha)
        return self.r

    def jacobian(self, alpha):
        self._eval(alpha)
        if self._parts is None:  # rank-deficient: fall back to forward differences
            h = 1e-7 * np.maximum(1.0, np.abs(alpha))
            r0 = self.r.copy()
            cols = []
            for i in range(alpha.size):
                ah = alpha.copy()
                ah[i] += h[i]
                cols.append((_project(self.s, ah)[1] - r0) / h[i])
            return np.column_stack(cols)
        if self.jac is None:
            s, (e1, e2, q, rr, r) = self.s, self._parts
            d = s.w[:, None] * s.lnl * (e1 + s.k * e2)  # dA/dalpha_k is column k of d
            dm = d * self.mu
            jac = dm - q @ (q.T @ dm)  # P_perp dA_k mu_k
            jac -= q @ np.linalg.solve(rr.T, np.diag(d.T @ r))  # - (A^+)^T e_k (d_k^T r)
            self.jac = jac
        return self.jac


def _residual_full(theta: np.ndarray, s: _Stack, n: int) -> np.ndarray:
    mu, alpha = theta[:n], theta[n:]
    return s.w * (_basis(s, alpha)[0] @ mu - s.data)


def _jacobian_full(theta: np.ndarray, s: _Stack, n: int) -> np.ndarray:
    mu, alpha = theta[:n], theta[n:]
    f, e1, e2 = _basis(s, alpha)
    dfa = s.lnl * (e1 + s.k * e2)  # d basis / d alpha
    return s.w[:, None] * np.hstack([f, dfa * mu])


def _start_alphas(n: int, n_starts: int, alpha_bound: float, alpha_min: float, seed: int) -> np.ndarray:
    """Seeded Latin-hypercube starts for alpha in [-bound, bound], each row sorted descending,
    keeping only rows whose values are away from 0 and from each other (|alpha| and spacing at
    least `gap`). The first start is always the evenly spread row, so n_starts=1 is sensible."""
    rng = np.random.default_rng(seed)
    gap = min(0.5, alpha_bound / (2 * n + 2))
    floor = max(alpha_min, gap)
    spread = np.linspace(alpha_bound, -alpha_bound, n + 2)[1:-1] if n > 1 else np.array([2.0])
    spread = np.where(np.abs(spread) < floor, floor, spread)
    out = [np.clip(spread, -alpha_bound, alpha_bound)]
    for _ in range(100):
        if len(out) >= n_starts:
            break
        u = (rng.permuted(np.tile(np.arange(n_starts), (n, 1)), axis=1).T + rng.random((n_starts, n))) / n_starts
        for row in (2.0 * u - 1.0) * alpha_bound:
            row = np.sort(row)[::-1]
            if np.min(np.abs(row)) < floor or (n > 1 and np.min(-np.diff(row)) < gap):
                continue
            out.append(row)
            if len(out) >= n_starts:
                break
    return np.array(out[:n_starts])


def _sign_bounds(alpha0: np.ndarray, alpha_bound: float, alpha_min: float):
    lo = np.where(alpha0 > 0, alpha_min, -alpha_bound)
    hi = np.where(alpha0 > 0, alpha_bound, -alpha_min)
    return lo, hi


def fit_ogden(
    cases: Sequence[LoadCase],
    n_terms: int = 3,
    weighting: str = "relative",
    *,
    stability_range: tuple[float, float] = (0.2, 8.0),
    n_starts: int = 24,
    seed: int = 0,
    alpha_bound: float = 12.0,
    alpha_min: float = 0.1,
) -> OgdenFit:
    """Fit an N-term incompressible Ogden model to one or more homogeneous load cases.

    Residuals (one per usable point; points at stretch 1 or with zero stress carry no information
    and are skipped):
      weighting="relative" (default, as Abaqus): r = (P_model - P_data) / P_data [1]
      weighting="absolute": r = P_model - P_data [Pa] (optimised divided by the RMS data stress)
    cost = 0.5 sum r^2.

    Method (deterministic): variable projection. For given alpha the model is linear in mu, so mu
    is the linear least-squares solution and only alpha (N values) is searched, by
    `scipy.optimize.least_squares` from `n_starts` seeded Latin-hypercube starts in
    [-alpha_bound, alpha_bound] (well separated, away from 0; each start keeps its signs, with
    |alpha| >= alpha_min). Among all local optima the lowest-cost one that is Drucker-stable over
    `stability_range` in all three modes is kept (the lowest overall if none is stable, with a
    warning); then all 2N parameters are polished jointly with the analytic Jacobian.
    Standard errors: s^2 (J^T J)^-1 with s^2 = 2 cost / (m - 2N).
    """
    cases, n = _checked_fit_input(cases, n_terms, weighting, n_starts, alpha_bound, alpha_min)
    s = _stack(cases, weighting)
    m = s.data.size
    if m < 2 * n:
        counts = ", ".join(f"{c.source}: {int(np.sum(s.case_index == j))}" for j, c in enumerate(cases))
        raise InputError(f"{m} usable points ({counts}) for {2 * n} parameters ({n} terms); need at least {2 * n}",
                         hint="points at stretch 1 or with zero stress are not usable; use fewer terms")
    starts = _start_alphas(n, int(n_starts), alpha_bound, alpha_min, seed)
    best, starts_cost, stable_found = _multistart(s, n, starts, alpha_bound, alpha_min, stability_range)
    polish = _polish(s, n, best, alpha_bound, alpha_min)
    mu, alpha = polish.mu, polish.alpha
    cost = polish.cost_scaled * s.scale**2
    spread = _uncertainty(s, n, mu, alpha, cost, alpha_bound, alpha_min)
    stability = drucker_stability(mu, alpha, stability_range)
    warnings = [*spread.warnings, *_fit_warnings(s, cases, mu, alpha, stability)]
    if not stable_found:
        warnings.append("no start reached a Drucker-stable optimum; the best unstable one is reported")
    if not polish.converged:
        warnings.append(f"final polish did not converge: {polish.message}")
    return OgdenFit(
        mu=tuple(float(x) for x in mu), alpha=tuple(float(x) for x in alpha),
        mu_stderr=spread.mu_stderr, alpha_stderr=spread.alpha_stderr, mu0=initial_shear_modulus(mu, alpha),
        mu0_stderr=spread.mu0_stderr, cost=cost, weighting=weighting, n_terms=n,
        cases=_case_quality(s, cases, mu, alpha), condition_number=spread.condition_number,
        correlation=spread.correlation, stability=stability, warnings=tuple(warnings), n_starts=len(starts),
        converged=polish.converged, n_points=m, dof=m - 2 * n, starts_cost=starts_cost,
    )


def _checked_fit_input(cases, n_terms, weighting, n_starts, alpha_bound, alpha_min) -> tuple[list, int]:
    """The load cases as a list and N, after the checks of the fit's arguments."""
    if isinstance(cases, LoadCase):
        cases = [cases]
    cases = list(cases)
    if not cases:
        raise InputError("no load cases given", hint="give at least one of uniaxial, biaxial, shear")
    if isinstance(n_terms, bool) or not isinstance(n_terms, (int, np.integer)) or not 1 <= n_terms <= MAX_TERMS:
        raise InputError(f"n_terms is {n_terms!r}; must be an integer 1..{MAX_TERMS}")
    if weighting not in WEIGHTINGS:
        raise InputError(f"weighting {weighting!r} is unknown", hint="use relative or absolute")
    if not (np.isfinite(alpha_bound) and alpha_bound > alpha_min > 0):
        raise InputError(f"alpha bounds {alpha_min}..{alpha_bound} are not 0 < alpha_min < alpha_bound")
    if int(n_starts) < 1:
        raise InputError(f"n_starts is {n_starts}; need at least 1")
    return cases, int(n_terms)


def _multistart(s: _Stack, n: int, starts: np.ndarray, alpha_bound: float, alpha_min: float,
                stability_range) -> tuple[tuple, tuple[float, ...], bool]:
    """Variable projection over alpha from each start (each keeping its signs): the optimum kept,
    (cost, stable, alpha, mu) of the lowest-cost Drucker-stable start, else of the lowest; the best
    cost of each start; whether any start ended Drucker-stable."""
    results = []  # (cost, stable, alpha, mu)
    for a0 in starts:
        lo, hi = _sign_bounds(a0, alpha_bound, alpha_min)
        vp = _VarPro(s)
        res = least_squares(vp.fun, a0, jac=vp.jacobian, bounds=(lo, hi), method="trf",
                            x_scale=1.0, xtol=1e-8, ftol=1e-8, gtol=1e-8, max_nfev=100 * n)
        mu, r = _project(s, res.x)
        stable = all(c.stable for c in drucker_stability(mu, res.x, stability_range, n_grid=801))
        results.append((0.5 * float(r @ r), stable, res.x, mu))
    stable_ones = [r for r in results if r[1]]
    best = min(stable_ones if stable_ones else results, key=lambda r: r[0])
    return best, tuple(r[0] for r in results), bool(stable_ones)


@dataclass(frozen=True)
class _Polished:
    """The constants after the joint polish, sorted by alpha descending; 0.5 r^2 of the optimised
    residual; how the polish ended."""

    mu: np.ndarray
    alpha: np.ndarray
    cost_scaled: float
    converged: bool
    message: str


def _polish(s: _Stack, n: int, best: tuple, alpha_bound: float, alpha_min: float) -> _Polished:
    """All 2N parameters polished jointly from the search's optimum (kept if the polish does not
    improve it)."""
    best_cost, _, alpha, mu = best
    lo, hi = _sign_bounds(alpha, alpha_bound, alpha_min)
    theta0 = np.concatenate([mu, alpha])
    lb = np.concatenate([np.full(n, -np.inf), lo])
    ub = np.concatenate([np.full(n, np.inf), hi])
    theta0 = np.clip(theta0, lb, ub)
    pol = least_squares(_residual_full, theta0, jac=_jacobian_full, args=(s, n), bounds=(lb, ub),
                        method="trf", x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
    theta = pol.x
    r = _residual_full(theta, s, n)
    if 0.5 * float(r @ r) > best_cost:  # keep the projected optimum if the polish did not improve it
        theta = np.concatenate([mu, alpha])
    mu, alpha = theta[:n], theta[n:]
    order = np.argsort(-alpha, kind="stable")
    mu, alpha = mu[order], alpha[order]
    r = _residual_full(np.concatenate([mu, alpha]), s, n)
    return _Polished(mu, alpha, 0.5 * float(r @ r), bool(pol.status > 0), pol.message)


@dataclass(frozen=True)
class _Spread:
    """Standard errors (None where not estimable), correlation, condition number and the
    warnings about them."""

    mu_stderr: tuple
    alpha_stderr: tuple
    mu0_stderr: float | None
    correlation: tuple
    condition_number: float
    warnings: tuple[str, ...]


def _uncertainty(s: _Stack, n: int, mu: np.ndarray, alpha: np.ndarray, cost: float, alpha_bound: float,
                 alpha_min: float) -> _Spread:
    """s^2 (J^T J)^-1 at the optimum, with s^2 = 2 cost / (m - 2N); no standard error for an alpha
    at its bound."""
    m = s.data.size
    jac = _jacobian_full(np.concatenate([mu, alpha]), s, n) * s.scale  # J of the reported (unscaled) residual
    dof = m - 2 * n
    warnings: list[str] = []
    cond = fitstats.scaled_condition(jac)
    undefined = fitstats.undefined_reason(m, 2 * n, cond)
    if undefined:
        identifiable = "" if dof <= 0 else "; the constants are not identifiable from these data"
        warnings.append(f"no standard errors: {undefined}{identifiable}")
        return _Spread((None,) * n, (None,) * n, None, (), cond, tuple(warnings))
    cov, inv = fitstats.scaled_covariance(jac, 2.0 * cost / dof)
    corr = fitstats.correlation(inv)  # independent of s^2, so defined for exact data too
    if cond > 1e10:
        warnings.append(f"standard errors unreliable: scaled condition number of J^T J is {cond:.3g}")
    at_bound = np.isclose(alpha, np.where(alpha > 0, alpha_bound, -alpha_bound)) | np.isclose(
        np.abs(alpha), alpha_min)
    se = fitstats.standard_errors(cov)
    alpha_se: list[float | None] = [float(x) for x in se[n:]]
    for i in np.flatnonzero(at_bound):
        alpha_se[i] = None
        warnings.append(f"alpha_{i + 1} = {alpha[i]:g} is at its bound; no standard error for it")
    g = 0.5 * np.concatenate([alpha, mu])
    return _Spread(tuple(float(x) for x in se[:n]), tuple(alpha_se), float(np.sqrt(max(g @ cov @ g, 0.0))),
                   tuple(tuple(float(x) for x in row) for row in corr), cond, tuple(warnings))


def _case_quality(s: _Stack, cases: Sequence[LoadCase], mu: np.ndarray, alpha: np.ndarray) -> tuple[CaseQuality, ...]:
    """R^2 and relative and absolute errors of the fit on each load case."""
    p_model = _basis(s, alpha)[0] @ mu
    quality = []
    for j, case in enumerate(cases):
        sel = s.case_index == j
        d, pm = s.data[sel], p_model[sel]
        rel = pm / d - 1.0
        ss_tot = float(np.sum((d - d.mean()) ** 2))
        r2 = 1.0 - float(np.sum((pm - d) ** 2)) / ss_tot if ss_tot > 0 else float("nan")
        quality.append(CaseQuality(case.mode, case.source, int(sel.sum()), r2,
                                   float(np.sqrt(np.mean(rel**2))), float(np.max(np.abs(rel))),
                                   float(np.sqrt(np.mean((pm - d) ** 2)))))
    return tuple(quality)


def _fit_warnings(s: _Stack, cases: Sequence[LoadCase], mu: np.ndarray, alpha: np.ndarray,
                  stability: tuple[StabilityCheck, ...]) -> list[str]:
    """What the user should know about the constants: one load case only, degenerate terms
    (`constant_warnings`, and terms that contribute nothing over the data), Drucker instability."""
    warnings = []
    modes = sorted({c.mode for c in cases}, key=MODES.index)
    if len(modes) == 1:
        others = ", ".join(x for x in MODES if x != modes[0])
        warnings.append(f"only one load case ({modes[0]}) given: the other modes ({others}) are unconstrained; "
                        "constants are not unique")
    warnings.extend(constant_warnings(mu, alpha))
    contribution = np.max(np.abs(_basis(s, alpha)[0] * mu), axis=0) / np.max(np.abs(s.data))
    for i in np.flatnonzero(contribution < 1e-4):
        warnings.append(f"degenerate term {i + 1}: contributes at most {contribution[i]:.2g} of the largest stress "
                        "over the data; use fewer terms")
    for chk in stability:
        if not chk.stable:
            warnings.append(f"Drucker-unstable in {chk.mode} at stretch {chk.first_unstable_stretch:.4g} "
                            f"(checked {chk.stretch_range[0]:g}..{chk.stretch_range[1]:g})")
    return warnings
