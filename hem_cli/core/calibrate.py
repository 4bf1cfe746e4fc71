"""Calibration: LP parameters tuned so the model matches a measured dynamic-stiffness sweep.

Problem (weighted nonlinear least squares on the complex stiffness K* = K' + j K'' [N/m]): with the
free parameters p_k, the measured points i (frequency f_i, peak amplitude X_i, K*_i) and the model
K(p; f_i, X_i) (the nonlinear periodic-steady-state sweep by default, or the linear closed form),

    minimise  0.5 sum_i (Re r_i^2 + Im r_i^2),   r_i = (K(p; f_i, X_i) - K*_i) / |K*_i|

so every point counts by its relative error (1 Hz and 200 Hz alike). Parameters are scaled: a
parameter with a positive start value p0 is fitted as u = ln(p / p0) (positive by construction,
its bounds ln(lo/p0)..ln(hi/p0)); one that starts at zero (a non-negative resistance, say) as
u = p / s with s the finite upper bound, which must then be given. Solver: scipy's
`least_squares(method="trf")` with those bounds, x_scale 1 (the u are of order one), and a
forward-difference Jacobian in u (step `diff_step`, backwards at an upper bound).

Uncertainty: s^2 = 2 cost / (2N - n) (N points, n free parameters), covariance of u
s^2 (J^T J)^-1 (by SVD; directions with singular value below 1e-10 of the largest have infinite
variance), mapped back by the delta method: stderr(p) = p stderr(u) (log), s stderr(u) (linear).

Parameters the data cannot determine, decided at the solution from the Jacobian: a column of J
that is near zero (||J_k|| <= 1e-6 max_j ||J_j||: the curve does not depend on it), a relative
standard error above 50 %, or |correlation| > 0.99 with another free parameter (only the
combination is determined). Such a parameter is not returned with an error bar: it is put back to
its start value and held there, the rest is refitted, and the check repeats (a correlated pair
loses the member with the larger relative error). Its estimate says `determined = False` and why.

Validity range: measured frequencies must lie in [F_MIN_HZ, F_MAX_HZ] = [0.1 Hz, 1 kHz]. Below
0.1 Hz a test is quasi-static (the fluid does nothing an LP model could be calibrated on, and one
period of the sweep takes over 10 s of model time); above 1 kHz the rubber and the fluid have
standing waves (the chambers are no longer lumped) that the LP model does not have.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, Mapping, Sequence

import numpy as np

from hem_cli.core import fitstats
from hem_cli.core.compare import AmplitudeErrors, MeasuredSweep, amplitude_groups, noise_floor, sweep_errors
from hem_cli.core.lp_model import LPParams, rubber_form, validate_params
from hem_cli.core.parameters import by_key, by_name
from hem_cli.core.relevance import inactive
from hem_cli.errors import InputError

__all__ = [
    "FREE_KEYS",
    "F_MIN_HZ",
    "F_MAX_HZ",
    "ParameterEstimate",
    "AmplitudeResiduals",
    "CalibrationResult",
    "SweepModel",
    "SteppedModel",
    "combine",
    "free_name",
    "get_value",
    "with_values",
    "default_bounds",
    "calibrate",
]

F_MIN_HZ = 0.1
F_MAX_HZ = 1000.0

# Short name (the LPParams / Decoupler field) -> parameter-set key (DESIGN 2), from core.parameters.
FREE_KEYS: dict[str, str] = {name: p.key for name, p in by_name.items()}
_DECOUPLER = tuple(name for name, p in by_name.items() if p.in_decoupler)
_POSITIVE = tuple(name for name, p in by_name.items() if p.sign == "positive")  # the rest are non-negative
SENSITIVITY_FLOOR = 1e-6
MAX_REL_STDERR = 0.5
MAX_CORRELATION = 0.99
MAX_REPLANS = 4
ROBUST_SCALE = 0.03  # soft-L1 scale of the first nonlinear pass: 3 % relative
# least_squares' step tolerance on held grids: 1e-4 in ln p, far below any standard error; the held
# model is smooth only to its shooting tolerance, so a tighter one ends in a run of rejected steps
HELD_XTOL = 1e-4
SHORT_PASS = 5  # function evaluations of a pass whose held decisions may still change
FAR_ABOVE_NOISE = 2.0  # a fit whose rms residual exceeds this times the noise floor: a local minimum or model error
HELD_FTOL = 1e-6  # and relative cost change: 1e-6 of a cost that is at the noise level


@dataclass(frozen=True)
class ParameterEstimate:
    """One free parameter. value, start, stderr, lower, upper in the parameter's SI unit.

    determined : False when the data cannot fix it; then value == start (held) and `reason` says
    why. stderr : standard error (nan when held; inf when J^T J is singular along it).
    sensitivity : rms over the stacked residuals of dr/du for u its scaled variable [-]
    (u = ln p: the rms relative change of K* per unit change of ln p).
    at_bound : the fitted value sits on one of its bounds (its stderr then means little).
    """

    name: str
    key: str
    start: float
    value: float
    stderr: float
    lower: float
    upper: float
    scaling: str  # "log" or "linear"
    determined: bool = True
    reason: str | None = None
    sensitivity: float = float("nan")
    at_bound: bool = False

    @property
    def rel_stderr(self) -> float:
        return abs(self.stderr / self.value) if self.value else float("inf")


@dataclass(frozen=True)
class AmplitudeResiduals:
    """rms and max of |K_model - K_meas| / |K_meas| over one amplitude's points, before and after."""

    amplitude: float  # [m]
    n: int
    rms_before: float
    rms_after: float
    max_after: float


@dataclass(frozen=True)
class CalibrationResult:
    """The calibration (see module docstring).

    params, start : calibrated and starting LPParams. estimates : one per freed parameter, in the
    order given. correlation : matrix over `correlation_names` (the determined parameters of the
    final fit). K_start, K_final : model K* [N/m] at the measured points. cost_start, cost :
    0.5 sum r^2. rms_rel_start, rms_rel : sqrt(mean |r_i|^2) before and after. noise : s, the rms residual per real
    component with the dof correction [-]. nfev : model evaluations (including the Jacobian's).
    converged, status, message : from least_squares (status > 0 converged) of the final fit.
    noise_floor, noise_floor_method : the data's noise as an rms relative residual, estimated
    without the model (`compare.noise_floor`), and how. far_above_noise : rms_rel is more than
    FAR_ABOVE_NOISE times the noise floor: the fit ended in a local minimum, or the model cannot
    follow the data (False when the floor is unknown).
    """

    params: LPParams
    start: LPParams
    estimates: tuple[ParameterEstimate, ...]
    correlation: np.ndarray
    correlation_names: tuple[str, ...]
    K_start: np.ndarray
    K_final: np.ndarray
    residuals: tuple[AmplitudeResiduals, ...]
    errors_before: tuple[AmplitudeErrors, ...]
    errors_after: tuple[AmplitudeErrors, ...]
    cost_start: float
    cost: float
    rms_rel_start: float
    rms_rel: float
    noise: float
    n_points: int
    nfev: int
    converged: bool
    status: int
    message: str
    method: str
    warnings: tuple[str, ...] = ()
    noise_floor: float = float("nan")
    noise_floor_method: str = ""

    @property
    def far_above_noise(self) -> bool:
        return bool(self.rms_rel > FAR_ABOVE_NOISE * self.noise_floor)

    def worst_points(self, measured: MeasuredSweep, k: int = 5) -> list[tuple[float, float, float]]:
        """The k measured points the fit misses most: (frequency [Hz], amplitude [m], |r|)."""
        r = np.abs((self.K_final - measured.K) / measured.K)
        return [(float(measured.frequency[i]), float(measured.amplitude[i]), float(r[i]))
                for i in np.argsort(-r, kind="stable")[:k]]

    @property
    def undetermined(self) -> tuple[ParameterEstimate, ...]:
        return tuple(e for e in self.estimates if not e.determined)


# ------------------------------------------------------------------ parameters by name


def free_name(name: str) -> str:
    name = str(name).strip()
    if name in FREE_KEYS:
        return name
    for short, key in FREE_KEYS.items():
        if name == key:
            return short
    from hem_cli.suggest import did_you_mean

    close = did_you_mean(name, list(FREE_KEYS) + list(FREE_KEYS.values()), cutoff=0.5)
    hint = f"{close} " if close else ""
    raise InputError(f"'{name}' is not a parameter that can be freed", where="--free",
                     hint=f"{hint}one of: {', '.join(FREE_KEYS)}")


def get_value(params: LPParams, name: str) -> float | None:
    """The value of parameter `name` (short name or set key); None if absent (no decoupler, no eta)."""
    name = free_name(name)
    if name in _DECOUPLER:
        return None if params.decoupler is None else float(getattr(params.decoupler, name))
    if name == "loss_angle" and params.chain is not None:  # the chain's own where the set names none
        return float(rubber_form(params).loss_angle)
    v = getattr(params, name)
    return None if v is None else float(v)


def with_values(params: LPParams, values: Mapping[str, float]) -> LPParams:
    """A copy of `params` with the named parameters replaced."""
    top = {k: float(v) for k, v in values.items() if free_name(k) not in _DECOUPLER}
    dec = {k: float(v) for k, v in values.items() if free_name(k) in _DECOUPLER}
    out = replace(params, **{free_name(k): v for k, v in top.items()})
    if dec:
        out = replace(out, decoupler=replace(out.decoupler, **{free_name(k): v for k, v in dec.items()}))
    return out


def default_bounds(params: LPParams, name: str) -> tuple[float, float]:
    """Physical bounds of `name`: (0, inf) for every parameter, plus Ad < Ap (the plate fits).

    Ap > Ad and Ad < Ap use the other's start value (so both may be freed together). The set holds
    no housing area: give the upper limit of Ap with `bounds` (--bounds Ap=:90cm^2).
    """
    name = free_name(name)
    lo, hi = 0.0, math.inf
    if name == "loss_angle" and params.chain is not None:  # K_inf >= 0: tan(phi) <= Im D / Re D of its branches
        D = rubber_form(params).K_ref - rubber_form(params).K_inf
        hi = 0.999 * math.atan2(D.imag, D.real)
    d = params.decoupler
    if name == "Ap" and d is not None:
        lo = d.Ad
    if name == "Ad":
        hi = params.Ap
    return lo, hi


def combine(sweeps: Sequence[MeasuredSweep]) -> MeasuredSweep:
    """Several measured sweeps as one (rows concatenated; source names joined by ', ')."""
    if not sweeps:
        raise InputError("no measured sweep given", where="--measured")
    if len(sweeps) == 1:
        return sweeps[0]
    return MeasuredSweep(np.concatenate([m.frequency for m in sweeps]), np.concatenate([m.amplitude for m in sweeps]),
                         np.concatenate([m.K for m in sweeps]), ", ".join(m.source for m in sweeps))


# ------------------------------------------------------------------ model at the measured points


class SweepModel:
    """K*(params) [N/m] at the measured points by `core.sweep`, one call per amplitude.

    linear=False: the nonlinear periodic steady state; `converged` holds the per-point flags of
    the last call. linear=True: the closed form of the linearised model.

    Held grids (nonlinear, `hold`): the default sweep adapts its grid per point (error-based
    re-gridding, step doubling until K* changes by < ktol, refinement until a Floquet verdict has
    settled, the choice of centred or drifted orbit), so K*(p) is smooth only to about ktol
    (1e-3) and jumps where a decision flips; a finite-difference Jacobian sees that noise.
    `hold(params)` runs the default sweep at `params` (returned: the adaptive K*) and records per
    point its time grid, step count, orbit (centred: half-period shooting; drifted: full
    period), state and shooting Jacobian (`sweep.plan_orbits`); until `release()`, a call then
    solves the periodic orbits on those fixed grids (`sweep.resolve_orbits`: chord Newton from the
    states of the previous call, same branch, no decision taken), which is smooth in the
    parameters to the shooting tolerance (rtol 1e-9) and many times cheaper.
    """

    def __init__(self, measured: MeasuredSweep, *, linear: bool = False):
        self.measured = measured
        self.linear = linear
        self.groups = amplitude_groups(np.asarray(measured.amplitude, float))
        self.converged = np.ones(len(measured.frequency), bool)
        self.usable = np.ones(len(measured.frequency), bool)  # solved by the last hold()
        self.calls = 0
        self._plan: list | None = None

    @property
    def held(self) -> bool:
        return self._plan is not None

    def hold(self, params: LPParams) -> np.ndarray:
        """The default (adaptive) sweep at `params`; later calls reuse its grids (see class doc)."""
        from hem_cli.core.orbits import plan_orbits

        m = self.measured
        K = np.empty(len(m.frequency), complex)
        ok = np.ones(len(m.frequency), bool)
        plans = []
        for g, rows in enumerate(self.groups):
            # warm start from the last held states: the fit has moved them here
            o, plan = plan_orbits(params, m.frequency[rows], np.full(rows.size, m.amplitude[rows[0]]),
                                  start=None if self._plan is None else self._plan[g])
            K[rows] = o.K
            ok[rows] = o.converged & o.periodic  # a marched test's reading is not held
            plans.append(plan)
        self._plan = plans
        self.converged = ok
        self.usable = ok.copy()
        self.calls += 1
        return K

    def release(self) -> None:
        self._plan = None

    def _held(self, params: LPParams, near: bool) -> np.ndarray:
        from hem_cli.core.orbits import resolve_orbits

        m = self.measured
        K = np.full(len(m.frequency), np.nan + 0j)
        ok = np.zeros(len(m.frequency), bool)
        for g, (rows, plan) in enumerate(zip(self.groups, self._plan)):
            K[rows], ok[rows], new = resolve_orbits(params, plan, near=near)
            # the next call starts from these states: a fit moves in small steps, and a warm start
            # changes K* only at the shooting tolerance
            self._plan[g] = new
        self.converged = ok
        return K

    def __call__(self, params: LPParams, near: bool = False) -> np.ndarray:
        """K* at params; near=True (held grids): params a finite-difference step from the last
        call's, solved to second order in that step (`sweep.resolve_orbits(near=True)`)."""
        self.calls += 1
        if self._plan is not None and not self.linear:
            return self._held(params, near)
        from hem_cli.core.sweep import sweep

        m = self.measured
        K = np.empty(len(m.frequency), complex)
        ok = np.ones(len(m.frequency), bool)
        for rows in self.groups:
            r = sweep(params, m.frequency[rows], np.array([m.amplitude[rows[0]]]), linear=self.linear)
            K[rows] = r.K_storage + 1j * r.K_loss
            ok[rows] = r.converged
        self.converged = ok
        return K


class SteppedModel:
    """K*(params) [N/m] at the measured points as a stepped-sine test measures them
    (`core.stepped`, one test per amplitude; `compare.model_at`).

    The first call takes the steps per period the test needs (doubled until the measured cycles'
    K* changes by < ktol); later calls march on those steps exactly (no check, no doubling), so
    K*(p) is a finite-time flow of the model: smooth in the parameters, to rounding, which the
    finite-difference Jacobian needs. `converged` holds the per-point flags of the last call.
    """

    def __init__(self, measured: MeasuredSweep, protocol):
        self.measured = measured
        self.protocol = protocol
        self.converged = np.ones(len(measured.frequency), bool)
        self.steps: int | None = None
        self.calls = 0

    def __call__(self, params: LPParams, near: bool = False) -> np.ndarray:
        from hem_cli.core.compare import model_at

        self.calls += 1
        if self.steps is None:
            m = model_at(params, self.measured, protocol=self.protocol)
            self.steps = int(m.steps.max())
        else:
            m = model_at(params, self.measured, protocol=self.protocol, steps_per_period=self.steps,
                         max_steps=self.steps, check=False)
        self.converged = m.converged
        return m.K


# ------------------------------------------------------------------ the fit


@dataclass
class _Var:
    name: str
    start: float
    lo: float
    hi: float
    log: bool
    scale: float  # linear scaling: p = scale * u; log: p = start * exp(u)

    def p(self, u: float) -> float:
        return self.start * math.exp(u) if self.log else self.scale * u

    def u(self, p: float) -> float:
        return math.log(p / self.start) if self.log else p / self.scale

    def ubounds(self) -> tuple[float, float]:
        if self.log:
            lo = math.log(self.lo / self.start) if self.lo > 0 else -math.inf
            hi = math.log(self.hi / self.start) if math.isfinite(self.hi) else math.inf
            return lo, hi
        return self.lo / self.scale, (self.hi / self.scale if math.isfinite(self.hi) else math.inf)


def _check_measured(measured: MeasuredSweep, source: str) -> None:
    f = np.asarray(measured.frequency, float)
    K = np.asarray(measured.K, complex)
    if f.size == 0:
        raise InputError("the measured sweep has no points", where=source)
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(K)) and np.all(np.isfinite(measured.amplitude))):
        raise InputError("the measured sweep has non-finite values", where=source)
    if np.any(np.abs(K) == 0):
        raise InputError("a measured stiffness is zero (relative errors need |K*| > 0)", where=source)
    out = (f < F_MIN_HZ) | (f > F_MAX_HZ)
    if np.any(out):
        bad = f[out]
        raise InputError(f"{bad.size} measured points lie outside the model's range {F_MIN_HZ:g} Hz..{F_MAX_HZ:g} Hz "
                         f"(e.g. {bad[0]:g} Hz)", where=source,
                         hint="below 0.1 Hz a test is quasi-static, above 1 kHz the mount has standing waves "
                              "the LP model lacks; drop those rows")


def _make_vars(params: LPParams, free: Sequence[str], bounds: Mapping[str, tuple[float, float]], linear: bool,
               source: str) -> list[_Var]:
    names = [free_name(n) for n in free]
    if not names:
        raise InputError("no parameter to free", where="--free", hint="e.g. --free Ii,Ri1,C1,Ap")
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise InputError(f"'{dup[0]}' is freed twice", where="--free")
    for b in bounds:
        if free_name(b) not in names:
            raise InputError(f"bounds given for '{b}', which is not freed", where="--bounds",
                             hint=f"add it to --free ({','.join(names)})")
    out = []
    for n in names:
        start = get_value(params, n)
        if start is None:
            what = ("the set has no decoupler" if n in _DECOUPLER else "the rubber is not a chain" if n == "loss_angle"
                    else "rubber.loss_factor is not in the set")
            raise InputError(f"cannot free {n}: {what}", where="--free", hint=f"give {FREE_KEYS[n]} a start value")
        idle = inactive(params, FREE_KEYS[n], linear=linear)
        if idle is not None:
            instead = [by_key[k].name or k for k in idle.instead]
            raise InputError(f"cannot free {n}: {idle.why}", where="--free",
                             hint=f"free {', '.join(instead)} instead" if instead else
                             "drop --linear to calibrate the nonlinear model" if linear else None)
        if n == "gamma" and params.decoupler is not None and params.decoupler.contact == "spring":
            raise InputError("cannot free gamma with the spring contact: it must stay an odd integer",
                             where="--free")
        lo, hi = default_bounds(params, n)
        given = bounds.get(n) or next((v for k, v in bounds.items() if free_name(k) == n), None)
        if given is not None:
            glo, ghi = float(given[0]), float(given[1])
            if not glo < ghi:
                raise InputError(f"{n}: bounds {glo:g}..{ghi:g} are empty", where="--bounds")
            if glo < lo or ghi > hi:
                kind = "positive" if n in _POSITIVE else "non-negative"
                raise InputError(f"{n}: bounds {glo:g}..{ghi:g} leave the physical range {lo:g}..{hi:g}",
                                 where="--bounds", hint=f"{n} must be {kind}" + (
                                     " and Ad < Ap" if n in ("Ap", "Ad") else ""))
            lo, hi = max(lo, glo), min(hi, ghi)
        if not (lo <= start <= hi) or (start == lo and n in _POSITIVE):
            raise InputError(f"{n}: the start value {start:g} lies outside the bounds {lo:g}..{hi:g}",
                             where="--bounds", hint="widen the bounds or change the start value in the set")
        if start > 0:
            out.append(_Var(n, start, lo, hi, True, start))
        else:
            if not math.isfinite(hi):
                raise InputError(f"{n} starts at 0, so its scale is unknown", where="--bounds",
                                 hint=f"give an upper bound, e.g. --bounds {n}=0:1e9, or a positive start value")
            out.append(_Var(n, start, lo, hi, False, hi))
    return out


def _residuals(K: np.ndarray, Km: np.ndarray) -> np.ndarray:
    r = (K - Km) / np.abs(Km)
    return np.concatenate([r.real, r.imag])


def calibrate(params: LPParams, measured: MeasuredSweep, free: Sequence[str], *,
              bounds: Mapping[str, tuple[float, float]] | None = None, linear: bool = False,
              model: Callable[[LPParams], np.ndarray] | None = None, max_nfev: int | None = None,
              diff_step: float | None = None, tol: float = 1e-8, source: str | None = None,
              noise: float | None = None) -> CalibrationResult:
    """Fit the freed parameters of `params` to `measured` (see module docstring for the method).

    params : LPParams, the start (every value not freed stays as it is).
    measured : MeasuredSweep, frequency [Hz] in [0.1, 1000], amplitude [m] (peak), K* [N/m].
    free : short names (FREE_KEYS) or set keys of the parameters to fit.
    bounds : {name: (lo, hi)} in SI, intersected with the physical bounds (default_bounds).
    linear : with the default model, calibrate the linearised model (closed form) instead of
        the nonlinear sweep.
    model : callable params -> complex K* [N/m] at the measured points (default SweepModel).
    max_nfev : cap on least_squares' function evaluations per fit (default 100 n_free).
    diff_step : forward-difference step in the scaled variables u (default 1e-3 with the
        nonlinear sweep on held grids, 1e-5 otherwise).
    With the default nonlinear model the fit runs on held grids (SweepModel.hold at the start
    values), which makes K*(p) smooth; at the solution the default adaptive sweep is run again
    (it gives K_final and the errors reported) and, when it differs from the held-grid model by
    more than a quarter of the noise (rms), the grids are re-taken there and the fit repeated
    (at most MAX_REPLANS = 4 times) before the undetermined parameters are judged. The first of
    these passes uses a robust loss (soft L1, scale ROBUST_SCALE = 3 %): held decisions taken at
    the start can be wrong for the data (a point where the data show the plate drifted off centre
    while the start's centred orbit is stable: K* 20-40 % apart), and such points must not pull
    the first fit away from the rest; the grids and decisions are then re-taken at its result and
    the fit repeated with the plain loss, which gives the estimates and their errors.
    noise : the data's noise floor as a relative rms (default: estimated, `compare.noise_floor`).
    With a SteppedModel (the stepped-sine protocol) the fit runs by continuation in the protocol:
    first on the settled model (held grids, cheap, with the same options), then on the stepped
    test from that result, or from the start where that is better for the stepped test, with
    diff_step 1e-3 (the stepped test's K* is smooth in the parameters but, where the plate
    rattles, rough below that scale) and tol 1e-5 by default; the result reports the given start.
    Raises InputError for bad input; a fit that stops without converging returns
    converged = False, and one whose residual stays far above the noise floor far_above_noise
    (the caller decides what to do with them).
    """
    if isinstance(model, SteppedModel):
        return _by_continuation(params, measured, free, model, bounds=bounds, max_nfev=max_nfev,
                                diff_step=diff_step, tol=tol, source=source, noise=noise)
    return _calibrate(params, measured, free, bounds=bounds, linear=linear, model=model, max_nfev=max_nfev,
                      diff_step=diff_step, tol=tol, source=source, noise=noise)


def _calibrate(params: LPParams, measured: MeasuredSweep, free: Sequence[str], *,
              bounds: Mapping[str, tuple[float, float]] | None = None, linear: bool = False,
              model: Callable[[LPParams], np.ndarray] | None = None, max_nfev: int | None = None,
              diff_step: float | None = None, tol: float = 1e-8, source: str | None = None,
              noise: float | None = None) -> CalibrationResult:
    """calibrate() on one model (no continuation)."""
    from scipy.optimize import least_squares

    source = source or measured.source
    if noise is not None and not (math.isfinite(noise) and 0 < noise < 1):
        raise InputError(f"noise floor {noise:g} must be a relative rms in (0, 1)", where="--noise")
    validate_params(params, source="start parameters")
    _check_measured(measured, source)
    bounds = dict(bounds or {})
    if model is None:
        model = SweepModel(measured, linear=linear)
    hold = isinstance(model, SweepModel) and not model.linear
    if diff_step is None:
        diff_step = 1e-3 if hold else 1e-5
    variables = _make_vars(params, free, bounds, linear, source)
    Km = np.asarray(measured.K, complex)
    N = Km.size
    if 2 * N <= len(variables):
        raise InputError(f"{N} measured points (2 N = {2 * N} residuals) cannot fix {len(variables)} parameters",
                         where=source)

    warnings: list[str] = []
    nfev = [0]

    def evaluate(P: LPParams, near: bool = False) -> np.ndarray:
        nfev[0] += 1
        K = np.asarray(model(P, near=True) if (near and hold) else model(P), complex)
        if K.shape != Km.shape:
            raise InputError(f"the model returned {K.shape} values for {Km.shape} points")
        return K

    if hold:
        nfev[0] += 1
        K_start = model.hold(params)
    else:
        K_start = evaluate(params)
    r_start = _residuals(K_start, Km)
    if hold:
        r_start[np.tile(~model.usable, 2)] = 0.0
    if not np.all(np.isfinite(r_start)):
        raise InputError("the model is not finite at the start parameters", where="start parameters")
    cost_start = 0.5 * float(r_start @ r_start)

    held: dict[str, str] = {}  # name -> reason, parameters put back to their start and held
    held_stats: dict[str, tuple[float, float]] = {}  # name -> (stderr, sensitivity) when held
    current = {v.name: v.start for v in variables}
    fit = best = None  # best: the pass with the lowest cost of the adaptive sweep
    replans = 0

    def finalized(f: FitPass) -> FitPass:  # a pass's summary with the errors from a finite-difference Jacobian
        return replace(f.finalize(), K_adaptive=f.K_adaptive, points_ok=f.points_ok, cost_adaptive=f.cost_adaptive)

    robust = hold  # first pass (nonlinear): robust loss, see the docstring
    short = hold  # passes on decisions still changing: a few iterations, then re-take them
    while True:  # each pass holds at least one more parameter (or re-takes the grids)
        active = [v for v in variables if v.name not in held]
        if not active:
            fit = None
            break
        cap = max_nfev or 100 * len(active)
        fit = _fit(params, active, current, held_values={n: get_value(params, n) for n in held},
                   evaluate=evaluate, Km=Km, max_nfev=min(cap, SHORT_PASS) if short else cap,
                   diff_step=diff_step, tol=max(tol, HELD_FTOL) if hold else tol,
                   xtol=max(tol, HELD_XTOL) if hold else tol, least_squares=least_squares, robust=robust,
                   broyden=hold, excluded=(lambda: np.tile(~model.usable, 2)) if hold else None,
                   exploratory=short)
        current.update(fit.values)
        if hold:  # the adaptive sweep at the fitted values, and grids re-taken there
            nfev[0] += 1
            K_adapt = model.hold(fit.params)
            r_adapt = _residuals(K_adapt, Km)
            fit = replace(fit, K_adaptive=K_adapt, points_ok=model.converged.copy(),
                          cost_adaptive=0.5 * float(r_adapt @ r_adapt))
            gap = math.sqrt(np.mean(np.abs((K_adapt - fit.K) / Km) ** 2))
            if robust:
                robust = False
                continue
            worse = best is not None and fit.cost_adaptive >= best.cost_adaptive
            if not worse:
                best = fit
            if worse:
                # re-taken decisions made it no better (points at a drift boundary flip between
                # branches). Once more from here while re-takes remain: the next pass, on the
                # decisions taken here, can still undo the flips (measured: a pass that landed
                # 2 % from the truth at a cost above the previous one's, then 1 % rms). Else the
                # best pass stands, and the search is over
                if replans < MAX_REPLANS:
                    replans += 1
                    continue
                flips = int(np.sum(np.abs(K_adapt / best.K_adaptive - 1) > 0.05))
                fit = replace(finalized(best), converged=True, status=1,
                           message="re-taking the held orbit decisions no longer lowers the cost; the best "
                                   "pass is kept")
                current.update(fit.values)
                warnings.append(f"the fitted parameters sit where {flips} measured points change between the "
                                f"centred and the drifted orbit; of the passes, the one with the lowest cost "
                                f"of the adaptive sweep is reported")
            elif gap > 0.25 * fit.noise and replans < MAX_REPLANS:
                # held decisions (centred or drifted orbit, grids) taken far from here: fit again
                # on the new ones before judging which parameters the data determine
                replans += 1
                continue
            elif short and not fit.settled:  # the decisions have settled: fit to convergence on them
                short = False
                continue
            elif short:  # and the short pass had converged in effect: its errors, by differences
                fit = finalized(fit)
        flagged = _diagnose(active, fit, N)
        if not flagged:
            break
        zero = [n for n, (kind, _) in flagged.items() if kind == "zero"]
        if zero:
            drop = zero
        else:  # one at a time: of a correlated pair only the worse member goes
            drop = [max(flagged, key=lambda n: (flagged[n][0] != "corr", fit.rel[n]))]
        best = None
        for n in drop:
            held[n] = flagged[n][1]
            held_stats[n] = (fit.stderr[n], fit.sens[n])
            current[n] = next(v.start for v in variables if v.name == n)
    if fit is None:  # every parameter held: the start is the answer
        final = with_values(params, {v.name: v.start for v in variables})
        K_final = K_start
        conv, status, message = True, 1, "no parameter could be determined; all held at their start values"
        names: tuple[str, ...] = ()
        corr = np.zeros((0, 0))
        stderr, sens, atb = {}, {}, {}
    else:
        final = fit.params
        K_final = fit.K if fit.K_adaptive is None else fit.K_adaptive
        conv, status, message = fit.converged, fit.status, fit.message
        names = tuple(fit.names)
        corr = fit.corr
        stderr, sens, atb = fit.stderr, fit.sens, fit.at_bound
        if not conv:
            warnings.append(f"least squares stopped without converging after {nfev[0]} model evaluations: {message}")

    estimates = []
    for v in variables:
        if v.name in held:
            se, sn = held_stats[v.name]
            estimates.append(ParameterEstimate(v.name, FREE_KEYS[v.name], v.start, v.start, float("nan"), v.lo, v.hi,
                                               "log" if v.log else "linear", False, held[v.name], sn, False))
            warnings.append(f"{v.name} cannot be determined from the data ({held[v.name]}); kept at its start value "
                            f"{v.start:.6g}")
        else:
            val = current[v.name]
            estimates.append(ParameterEstimate(v.name, FREE_KEYS[v.name], v.start, val, stderr[v.name], v.lo, v.hi,
                                               "log" if v.log else "linear", True, None, sens[v.name], atb[v.name]))
            if atb[v.name]:
                warnings.append(f"{v.name} = {val:.6g} sits on its bound; its standard error is not meaningful")
    r = _residuals(K_final, Km)
    cost = 0.5 * float(r @ r)
    floor = noise_floor(measured, noise)
    dof = max(2 * N - len(names), 1)
    noise = math.sqrt(2 * cost / dof)
    rel = np.abs((K_final - Km) / Km)
    rel0 = np.abs((K_start - Km) / Km)
    per_amp = tuple(AmplitudeResiduals(float(measured.amplitude[g[0]]), len(g), float(np.sqrt(np.mean(rel0[g] ** 2))),
                                       float(np.sqrt(np.mean(rel[g] ** 2))), float(rel[g].max()))
                    for g in amplitude_groups(np.asarray(measured.amplitude, float)))
    if hold:
        if fit is None:
            model.hold(final)  # the flags of the final parameters
        else:
            model.converged = fit.points_ok
        model.release()
    if isinstance(model, SweepModel) and not model.linear:
        bad = np.flatnonzero(~model.converged)
        if bad.size:
            warnings.append(f"the sweep did not converge at {bad.size} measured points of the final model "
                            f"(e.g. {measured.frequency[bad[0]]:g} Hz, {measured.amplitude[bad[0]] * 1e3:g} mm)")
    kind = ("the linearised model (closed form)" if (isinstance(model, SweepModel) and model.linear) else
            "the nonlinear periodic-steady-state sweep" if isinstance(model, SweepModel) else
            f"the {model.protocol.describe()} ({model.steps} steps/period)" if isinstance(model, SteppedModel)
            else "a given model")
    if isinstance(model, SteppedModel):
        bad = np.flatnonzero(~model.converged)
        if bad.size:
            warnings.append(f"the stepped test failed at {bad.size} measured points of the final model "
                            f"(e.g. {measured.frequency[bad[0]]:g} Hz, {measured.amplitude[bad[0]] * 1e3:g} mm)")
    method = (f"weighted nonlinear least squares (scipy least_squares, trf) on the complex stiffness of {kind}: "
              f"stacked Re/Im of (K_model - K_meas)/|K_meas|, {N} points; log-scaled parameters within physical "
              f"bounds; covariance s^2 (J^T J)^-1 mapped back by the delta method; undetermined parameters "
              f"(|J col| < {SENSITIVITY_FLOOR:g} max, rel. stderr > {MAX_REL_STDERR:.0%}, "
              f"|corr| > {MAX_CORRELATION}) held at their start values")
    return CalibrationResult(final, params, tuple(estimates), corr, names, K_start, K_final, per_amp,
                             sweep_errors(K_start, measured), sweep_errors(K_final, measured), cost_start, cost,
                             float(np.sqrt(np.mean(rel0 ** 2))), float(np.sqrt(np.mean(rel ** 2))), noise, N, nfev[0], bool(conv), int(status),
                             str(message), method, tuple(warnings), floor.value, floor.method)


def _by_continuation(params, measured, free, model: SteppedModel, *, bounds, max_nfev, diff_step, tol, source,
                     noise) -> CalibrationResult:
    """calibrate() with a SteppedModel: the settled fit, then the stepped one from there (see
    calibrate); the result's start, K_start and errors before are those of the given start."""
    pre = calibrate(params, measured, free, bounds=bounds, max_nfev=max_nfev, source=source, noise=noise)
    Km = np.asarray(measured.K, complex)
    K0, K1 = model(params), model(pre.params)
    cost = [float(np.sum(np.abs((K - Km) / Km) ** 2)) for K in (K0, K1)]
    begin = pre.params if cost[1] < cost[0] else params
    res = _calibrate(begin, measured, free, bounds=bounds, model=model, max_nfev=max_nfev,
                     diff_step=1e-3 if diff_step is None else diff_step, tol=max(tol, 1e-5), source=source,
                     noise=noise)
    rel0 = np.abs((K0 - Km) / Km)
    groups = amplitude_groups(np.asarray(measured.amplitude, float))
    residuals = tuple(replace(r, rms_before=float(np.sqrt(np.mean(rel0[g] ** 2)))) for r, g in zip(res.residuals, groups))
    return replace(res, start=params, K_start=K0, cost_start=0.5 * cost[0],
                   rms_rel_start=float(np.sqrt(np.mean(rel0 ** 2))), residuals=residuals,
                   errors_before=sweep_errors(K0, measured), nfev=res.nfev + pre.nfev + 2,
                   estimates=tuple(replace(e, start=get_value(params, e.name)) for e in res.estimates),
                   method=f"continuation: the settled fit ({pre.nfev} evaluations, rms {100 * pre.rms_rel:.3g} %), "
                          f"then {res.method}",
                   warnings=res.warnings)


@dataclass(frozen=True)
class FitPass:
    """One least-squares pass of `_fit`: the fitted values (by name) and the parameters at them, the
    model's K* there, the Jacobian J of the scaled residuals in the scaled variables u with its
    column norms, the correlation, per name the standard error, relative error, sensitivity and
    whether it sits on a bound, the solver's converged / status / message, the residual noise, and
    settled (a Gauss-Newton step would lower the cost by < 0.1 %). A pass that used Broyden's
    Jacobian gets its errors from a finite-difference one by `finalize()`. Held orbits add the
    adaptive sweep at the fitted values: K_adaptive, points_ok, cost_adaptive."""

    values: dict
    params: LPParams
    K: np.ndarray
    J: np.ndarray
    corr: np.ndarray
    names: tuple
    stderr: dict
    rel: dict
    sens: dict
    at_bound: dict
    colnorm: np.ndarray
    converged: bool
    status: int
    message: str
    noise: float
    settled: bool
    finalize: Callable[[], "FitPass"] = field(repr=False, compare=False, default=None)
    K_adaptive: np.ndarray | None = None
    points_ok: np.ndarray | None = None
    cost_adaptive: float | None = None


def _fit(params, active, current, *, held_values, evaluate, Km, max_nfev, diff_step, tol, least_squares,
         xtol=None, robust=False, broyden=False, excluded=None, exploratory=False):
    """One least-squares fit over the `active` variables, the rest of `params` fixed."""
    base = with_values(params, held_values) if held_values else params
    lo = np.array([v.ubounds()[0] for v in active])
    hi = np.array([v.ubounds()[1] for v in active])
    u0 = np.clip(np.array([v.u(current[v.name]) for v in active]), lo, hi)
    # trf's steps shrink with the distance to a bound: a start on its bound (a zero resistance) never
    # leaves it, so such a start is moved 1 % of the range inside
    for k, v in enumerate(active):
        if not v.log and math.isfinite(hi[k]):
            u0[k] = min(max(u0[k], lo[k] + 0.01 * (hi[k] - lo[k])), hi[k] - 0.01 * (hi[k] - lo[k]))
    cache: dict[bytes, np.ndarray] = {}

    def params_at(u):
        return with_values(base, {v.name: v.p(float(x)) for v, x in zip(active, u)})

    last = [None]  # the point of the model's last full evaluation (its state is held there)

    def fun(u, near=False):
        key = np.asarray(u, float).tobytes()
        if key not in cache:
            try:
                P = params_at(u)
                validate_params(P)
                r = _residuals(evaluate(P, near), Km)
                if excluded is not None:
                    r[excluded()] = 0.0
            except InputError:
                return np.full(2 * Km.size, np.inf)
            if near:
                return r
            cache[key], last[0] = r, key
        return cache[key]

    prior: list = []  # (u, f, J) where the Jacobian was last taken, for Broyden's update

    def jac(u, fresh=False):
        u = np.asarray(u, float)
        if prior and broyden and not fresh:
            # Broyden's rank-one update from the step to here (one model evaluation per
            # iteration instead of n + 1); finite differences start each pass and give the final J
            u1, f1, J1 = prior[0]
            f0, du = fun(u), u - u1
            if not du.any():
                return J1
            if np.all(np.isfinite(f0)):
                J = J1 + np.outer(f0 - f1 - J1 @ du, du) / (du @ du)
                prior[:] = [(u, f0, J)]
                return J
        if last[0] != u.tobytes():  # the columns step from the model's state at u
            cache.pop(u.tobytes(), None)
        f0 = fun(u)
        J = np.empty((f0.size, u.size))
        for k in range(u.size):
            h = diff_step * max(1.0, abs(u[k]))
            if u[k] + h > hi[k]:
                h = -h
            uk = u.copy()
            uk[k] += h
            J[:, k] = (fun(uk, near=True) - f0) / h
        J[~np.isfinite(J)] = 0.0  # a point that failed at one column's step: no information
        prior[:] = [(u, f0, J)]
        return J

    xtol = tol if xtol is None else xtol
    if robust:  # only to reach the right basin (a short pass): loose tolerances
        loss = dict(loss="soft_l1", f_scale=ROBUST_SCALE)
        tol, xtol = max(tol, 1e-3), max(xtol, 1e-3)
    else:
        loss = {}
    sol = least_squares(fun, u0, jac=jac, bounds=(lo, hi), method="trf", x_scale=np.ones(u0.size),
                        max_nfev=max_nfev, xtol=xtol, ftol=tol, gtol=tol, **loss)
    u = sol.x
    P = params_at(u)
    r = fun(u)

    def summary(J, settled):
        m, n = J.shape
        s2 = fitstats.residual_variance(r, n)
        cov = fitstats.covariance(J, s2)
        sd_u = fitstats.standard_errors(cov)
        corr = fitstats.correlation(cov)
        colnorm = np.linalg.norm(J, axis=0)
        values = {v.name: v.p(float(x)) for v, x in zip(active, u)}
        stderr, rel, sens, at_bound = {}, {}, {}, {}
        for k, v in enumerate(active):
            dp = values[v.name] if v.log else v.scale  # dp/du
            stderr[v.name] = float(abs(dp) * sd_u[k])
            rel[v.name] = float(sd_u[k]) if v.log else (stderr[v.name] / abs(values[v.name]) if values[v.name] else math.inf)
            sens[v.name] = float(colnorm[k] / math.sqrt(m))
            at_bound[v.name] = bool(np.isclose(u[k], lo[k], rtol=0, atol=1e-6) or np.isclose(u[k], hi[k], rtol=0, atol=1e-6))
        K = np.asarray(Km + (r[:Km.size] + 1j * r[Km.size:]) * np.abs(Km))
        return FitPass(values=values, params=P, K=K, J=J, corr=corr, names=tuple(v.name for v in active),
                       stderr=stderr, rel=rel, sens=sens, at_bound=at_bound, colnorm=colnorm,
                       converged=sol.status > 0 or settled, status=sol.status,
                       message=("converged in effect (a Gauss-Newton step would lower the cost by < 0.1 %)"
                                if settled and sol.status <= 0 else sol.message),
                       noise=math.sqrt(s2), settled=settled,
                       # the errors from a finite-difference Jacobian (the summary of a pass reported in the end)
                       finalize=lambda: summary(jac(u, fresh=True), settled))

    if not (robust or exploratory):
        return summary(jac(u, fresh=True), False)
    # a pass that is only a step towards re-taken decisions: Broyden's Jacobian, good enough for
    # the checks made on it; converged in effect when a Gauss-Newton step would lower the cost by
    # less than 1e-3 of itself (parameters moving by a few hundredths of their errors)
    J = jac(u)
    settled = False
    if not robust and np.all(np.isfinite(J)):
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        settled = 0.5 * float(np.sum((J @ step) ** 2)) < 1e-3 * 0.5 * float(r @ r)
    return summary(J, settled)


def _diagnose(active, fit: FitPass, N) -> dict[str, tuple[str, str]]:
    """{name: (kind, reason)} of the parameters the data cannot determine (kind zero|stderr|corr)."""
    colnorm = fit.colnorm
    top = colnorm.max() if colnorm.size else 0.0
    out: dict[str, tuple[str, str]] = {}
    names = [v.name for v in active]
    Jn = fit.J / np.where(colnorm > 0, colnorm, 1.0)
    weak = np.linalg.svd(Jn, full_matrices=False)[2][-1]  # the least determined direction
    for k, v in enumerate(active):
        n = v.name
        pct = 100 * 0.1 * fit.sens[n]  # rms relative change of K* for a 10 % change (log scaling)
        if top == 0 or colnorm[k] <= SENSITIVITY_FLOOR * top:
            out[n] = ("zero", f"the curve does not depend on it: a 10 % change moves K* by {pct:.2g} % rms")
            continue
        if fit.at_bound[n]:
            continue
        rel = fit.rel[n]
        if not rel <= MAX_REL_STDERR:
            alone = fit.noise / colnorm[k]  # its stderr if it were the only free parameter (in u)
            partners = [names[j] for j in np.flatnonzero(np.abs(weak) > 0.1) if j != k]
            if alone < 0.25 * rel and partners:
                why = (f"its effect on K* ({pct:.2g} % rms per 10 % change) is nearly matched by "
                       f"{', '.join(partners)}: only a combination is determined")
            else:
                why = f"a 10 % change moves K* by only {pct:.2g} % rms against {100 * fit.noise:.2g} % noise"
            out[n] = ("stderr", f"relative standard error {100 * rel:.3g} % > {100 * MAX_REL_STDERR:.0f} %: {why}")
    corr = fit.corr
    for i in range(len(names)):
        for j in range(len(names)):
            if i != j and names[i] not in out and np.isfinite(corr[i, j]) and abs(corr[i, j]) > MAX_CORRELATION:
                out[names[i]] = ("corr", f"|correlation| with {names[j]} is {abs(corr[i, j]):.4f} > "
                                         f"{MAX_CORRELATION}: only their combination is determined")
    return out
