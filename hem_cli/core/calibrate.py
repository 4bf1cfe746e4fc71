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

The phases of one calibration (`_calibrate`): the problem checked (`_problem`), the start
evaluated, the passes searched (`_search`: a least-squares pass, its review on held grids, the
parameters the data do not determine held), the result assembled. The models behind one interface
are in `core.calibration_models`, the free parameters and their scaling in `core.free_parameters`.

Uncertainty: s^2 = 2 cost / (2N - n) (N points, n free parameters), covariance of u
s^2 (J^T J)^-1 (by SVD; directions with singular value below 1e-10 of the largest have infinite
variance), mapped back by the delta method: stderr(p) = p stderr(u) (log), s stderr(u) (linear).

Parameters the data cannot determine, decided at the solution from the Jacobian: a column of J
that is near zero (||J_k|| <= 1e-6 max_j ||J_j||: the curve does not depend on it), or the
identifiability rule of `core.fitstats` (relative standard error above 50 %, or |correlation| >
0.99 with another free parameter: only the combination is determined). Such a parameter is not
returned with an error bar: it is put back to its start value and held there, the rest is
refitted, and the check repeats (a correlated pair loses the member with the larger relative
error). Its estimate says `determined = False` and why.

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
from hem_cli.core.calibration_models import CalibrationModel, GivenModel, SteppedModel, SweepModel
from hem_cli.core.compare import AmplitudeErrors, MeasuredSweep, amplitude_groups, combine, noise_floor, sweep_errors
from hem_cli.core.fitstats import MAX_CORRELATION, MAX_REL_STDERR, Estimate
from hem_cli.core.free_parameters import (FREE_KEYS, FreeVariable, default_bounds, free_name, free_variables, get_value,
                                          with_values)
from hem_cli.core.limits import F_MAX_HZ, F_MIN_HZ
from hem_cli.core.lp_model import LPParams, validate_params
from hem_cli.errors import InputError

__all__ = [
    "FREE_KEYS",
    "F_MIN_HZ",
    "F_MAX_HZ",
    "Estimate",
    "AmplitudeResiduals",
    "CalibrationResult",
    "CalibrationModel",
    "SweepModel",
    "SteppedModel",
    "GivenModel",
    "combine",
    "free_name",
    "get_value",
    "with_values",
    "default_bounds",
    "calibrate",
]

SENSITIVITY_FLOOR = 1e-6
MAX_REPLANS = 4
ROBUST_SCALE = 0.03  # soft-L1 scale of the first nonlinear pass: 3 % relative
# least_squares' step tolerance on held grids: 1e-4 in ln p, far below any standard error; the held
# model is smooth only to its shooting tolerance, so a tighter one ends in a run of rejected steps
HELD_XTOL = 1e-4
SHORT_PASS = 5  # function evaluations of a pass whose held decisions may still change
FAR_ABOVE_NOISE = 2.0  # a fit whose rms residual exceeds this times the noise floor: a local minimum or model error
HELD_FTOL = 1e-6  # and relative cost change: 1e-6 of a cost that is at the noise level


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
    order given (`fitstats.Estimate`: determined False when the data cannot fix it, then value ==
    start, held, stderr nan and `reason` says why). correlation : matrix over `correlation_names` (the determined parameters of the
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
    estimates: tuple[Estimate, ...]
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
    def undetermined(self) -> tuple[Estimate, ...]:
        return tuple(e for e in self.estimates if not e.determined)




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




def _residuals(K: np.ndarray, Km: np.ndarray) -> np.ndarray:
    r = (K - Km) / np.abs(Km)
    return np.concatenate([r.real, r.imag])


def calibrate(params: LPParams, measured: MeasuredSweep, free: Sequence[str], *,
              bounds: Mapping[str, tuple[float, float]] | None = None, linear: bool = False,
              model: CalibrationModel | Callable[[LPParams], np.ndarray] | None = None, max_nfev: int | None = None,
              diff_step: float | None = None, tol: float = 1e-8, source: str | None = None,
              noise: float | None = None) -> CalibrationResult:
    """Fit the freed parameters of `params` to `measured` (see module docstring for the method).

    params : LPParams, the start (every value not freed stays as it is).
    measured : MeasuredSweep, frequency [Hz] in [0.1, 1000], amplitude [m] (peak), K* [N/m].
    free : short names (FREE_KEYS) or set keys of the parameters to fit.
    bounds : {name: (lo, hi)} in SI, intersected with the physical bounds (default_bounds).
    linear : with the default model, calibrate the linearised model (closed form) instead of
        the nonlinear sweep.
    model : a CalibrationModel (`core.calibration_models`), or a callable params -> complex K*
        [N/m] at the measured points (default SweepModel).
    max_nfev : cap on least_squares' function evaluations per fit (default 100 n_free).
    diff_step : forward-difference step in the scaled variables u (default the model's: 1e-3 with
        the nonlinear sweep on held grids, 1e-5 otherwise).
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
    if model is not None and not isinstance(model, CalibrationModel):
        model = GivenModel(measured, model)
    if model is not None and model.settled_first:
        return _by_continuation(params, measured, free, model, bounds=bounds, max_nfev=max_nfev,
                                diff_step=diff_step, tol=tol, source=source, noise=noise)
    return _calibrate(params, measured, free, bounds=bounds, linear=linear, model=model, max_nfev=max_nfev,
                      diff_step=diff_step, tol=tol, source=source, noise=noise)


# ------------------------------------------------------------------ the phases of one calibration


@dataclass
class _Problem:
    """A checked calibration problem: the start, the data, the variables, the model and the
    options; `nfev` counts the model's evaluations."""

    params: LPParams
    measured: MeasuredSweep
    variables: list[FreeVariable]
    model: CalibrationModel
    Km: np.ndarray
    diff_step: float
    tol: float
    max_nfev: int | None
    noise: float | None
    nfev: int = 0

    @property
    def N(self) -> int:
        return self.Km.size

    @property
    def hold(self) -> bool:
        return self.model.holds

    def evaluate(self, P: LPParams, near: bool = False, first: bool = False) -> np.ndarray:
        self.nfev += 1
        K = np.asarray(self.model.start(P) if first else self.model(P, near=near and self.hold), complex)
        if K.shape != self.Km.shape:
            raise InputError(f"the model returned {K.shape} values for {self.Km.shape} points")
        return K


def _problem(params, measured, free, *, bounds, linear, model, max_nfev, diff_step, tol, source, noise) -> _Problem:
    """The checked problem; InputError for bad options, parameters or data."""
    source = source or measured.source
    if noise is not None and not (math.isfinite(noise) and 0 < noise < 1):
        raise InputError(f"noise floor {noise:g} must be a relative rms in (0, 1)", where="--noise")
    validate_params(params, source="start parameters")
    _check_measured(measured, source)
    if model is None:
        model = SweepModel(measured, linear=linear)
    variables = free_variables(params, free, dict(bounds or {}), linear)
    Km = np.asarray(measured.K, complex)
    N = Km.size
    if 2 * N <= len(variables):
        raise InputError(f"{N} measured points (2 N = {2 * N} residuals) cannot fix {len(variables)} parameters",
                         where=source)
    return _Problem(params, measured, variables, model, Km, model.diff_step if diff_step is None else diff_step,
                    tol, max_nfev, noise)


@dataclass
class _Search:
    """The state of the passes: parameters held (name -> reason) with their stderr and sensitivity
    when held, the current values, the best pass so far (lowest cost of the adaptive sweep), the
    re-takes of held decisions used, whether the next pass is robust or short, and the warnings."""

    current: dict
    held: dict = field(default_factory=dict)
    held_stats: dict = field(default_factory=dict)
    best: FitPass | None = None
    replans: int = 0
    robust: bool = False
    short: bool = False
    warnings: list = field(default_factory=list)


def _start_cost(pb: _Problem) -> tuple[np.ndarray, float]:
    """K* at the start and its cost (the points a held model could not solve left out)."""
    K_start = pb.evaluate(pb.params, first=True)
    r_start = _residuals(K_start, pb.Km)
    if pb.hold:
        r_start[np.tile(~pb.model.usable, 2)] = 0.0
    if not np.all(np.isfinite(r_start)):
        raise InputError("the model is not finite at the start parameters", where="start parameters")
    return K_start, 0.5 * float(r_start @ r_start)


def _one_pass(pb: _Problem, s: _Search, active, least_squares) -> FitPass:
    """One least-squares fit over the active variables (the held ones at their start values)."""
    cap = pb.max_nfev or 100 * len(active)
    hold, tol, model = pb.hold, pb.tol, pb.model
    return _fit(pb.params, active, s.current, held_values={n: get_value(pb.params, n) for n in s.held},
                evaluate=pb.evaluate, Km=pb.Km, max_nfev=min(cap, SHORT_PASS) if s.short else cap,
                diff_step=pb.diff_step, tol=max(tol, HELD_FTOL) if hold else tol,
                xtol=max(tol, HELD_XTOL) if hold else tol, least_squares=least_squares, robust=s.robust,
                broyden=hold, excluded=(lambda: np.tile(~model.usable, 2)) if hold else None,
                exploratory=s.short)


def _finalized(f: FitPass) -> FitPass:
    """A pass's summary with the errors from a finite-difference Jacobian."""
    return replace(f.finalize(), K_adaptive=f.K_adaptive, points_ok=f.points_ok, cost_adaptive=f.cost_adaptive)


def _review_held(pb: _Problem, s: _Search, fit: FitPass) -> FitPass | None:
    """A pass on held grids reviewed: the adaptive sweep at its values, and the grids re-taken
    there. None: fit again on the new decisions; else the pass whose parameters are judged."""
    pb.nfev += 1
    K_adapt = pb.model.hold(fit.params)
    r_adapt = _residuals(K_adapt, pb.Km)
    fit = replace(fit, K_adaptive=K_adapt, points_ok=pb.model.converged.copy(),
                  cost_adaptive=0.5 * float(r_adapt @ r_adapt))
    gap = math.sqrt(np.mean(np.abs((K_adapt - fit.K) / pb.Km) ** 2))
    if s.robust:
        s.robust = False
        return None
    if s.best is not None and fit.cost_adaptive >= s.best.cost_adaptive:
        # re-taken decisions made it no better (points at a drift boundary flip between
        # branches). Once more from here while re-takes remain: the next pass, on the
        # decisions taken here, can still undo the flips (measured: a pass that landed
        # 2 % from the truth at a cost above the previous one's, then 1 % rms). Else the
        # best pass stands, and the search is over
        if s.replans < MAX_REPLANS:
            s.replans += 1
            return None
        flips = int(np.sum(np.abs(K_adapt / s.best.K_adaptive - 1) > 0.05))
        fit = replace(_finalized(s.best), converged=True, status=1,
                      message="re-taking the held orbit decisions no longer lowers the cost; the best "
                              "pass is kept")
        s.current.update(fit.values)
        s.warnings.append(f"the fitted parameters sit where {flips} measured points change between the "
                          f"centred and the drifted orbit; of the passes, the one with the lowest cost "
                          f"of the adaptive sweep is reported")
        return fit
    s.best = fit
    if gap > 0.25 * fit.noise and s.replans < MAX_REPLANS:
        # held decisions (centred or drifted orbit, grids) taken far from here: fit again
        # on the new ones before judging which parameters the data determine
        s.replans += 1
        return None
    if s.short and not fit.settled:  # the decisions have settled: fit to convergence on them
        s.short = False
        return None
    if s.short:  # and the short pass had converged in effect: its errors, by differences
        return _finalized(fit)
    return fit


def _hold_flagged(pb: _Problem, s: _Search, fit: FitPass, flagged: dict[str, tuple[str, str]]) -> None:
    """Put the flagged parameters back to their start values and hold them: every one the curve
    does not depend on, else one at a time (of a correlated pair only the worse member goes)."""
    zero = [n for n, (kind, _) in flagged.items() if kind == "zero"]
    drop = zero or [max(flagged, key=lambda n: (flagged[n][0] != "corr", fit.rel[n]))]
    s.best = None
    for n in drop:
        s.held[n] = flagged[n][1]
        s.held_stats[n] = (fit.stderr[n], fit.sens[n])
        s.current[n] = next(v.start for v in pb.variables if v.name == n)


def _search(pb: _Problem, s: _Search) -> FitPass | None:
    """The passes, each holding at least one more parameter (or re-taking the held grids), until
    the data determine every active parameter; None when every parameter ends up held."""
    from scipy.optimize import least_squares

    while True:
        active = [v for v in pb.variables if v.name not in s.held]
        if not active:
            return None
        fit = _one_pass(pb, s, active, least_squares)
        s.current.update(fit.values)
        if pb.hold:
            fit = _review_held(pb, s, fit)
            if fit is None:
                continue
        flagged = _diagnose(active, fit, pb.N)
        if not flagged:
            return fit
        _hold_flagged(pb, s, fit, flagged)


def _estimates(pb: _Problem, s: _Search, fit: FitPass | None) -> tuple[Estimate, ...]:
    """One estimate per freed parameter, in the order given; their warnings go to s.warnings."""
    out = []
    for v in pb.variables:
        common = dict(name=v.name, key=FREE_KEYS[v.name], start=v.start, lower=v.lo, upper=v.hi,
                      scaling="log" if v.log else "linear")
        if v.name in s.held:
            out.append(Estimate(value=v.start, stderr=float("nan"), identifiable=False, note=s.held[v.name],
                                sensitivity=s.held_stats[v.name][1], **common))
            s.warnings.append(f"{v.name} cannot be determined from the data ({s.held[v.name]}); kept at its start "
                              f"value {v.start:.6g}")
            continue
        val = s.current[v.name]
        out.append(Estimate(value=val, stderr=fit.stderr[v.name], sensitivity=fit.sens[v.name],
                            at_bound=fit.at_bound[v.name], **common))
        if fit.at_bound[v.name]:
            s.warnings.append(f"{v.name} = {val:.6g} sits on its bound; its standard error is not meaningful")
    return tuple(out)


def _method(pb: _Problem) -> str:
    return (f"weighted nonlinear least squares (scipy least_squares, trf) on the complex stiffness of "
            f"{pb.model.describe()}: stacked Re/Im of (K_model - K_meas)/|K_meas|, {pb.N} points; log-scaled "
            f"parameters within physical bounds; covariance s^2 (J^T J)^-1 mapped back by the delta method; "
            f"undetermined parameters (|J col| < {SENSITIVITY_FLOOR:g} max, rel. stderr > {MAX_REL_STDERR:.0%}, "
            f"|corr| > {MAX_CORRELATION}) held at their start values")


def _result(pb: _Problem, s: _Search, fit: FitPass | None, K_start: np.ndarray, cost_start: float) -> CalibrationResult:
    """The result of the final pass (or of the start, every parameter held)."""
    measured, Km = pb.measured, pb.Km
    if fit is None:  # every parameter held: the start is the answer
        final = with_values(pb.params, {v.name: v.start for v in pb.variables})
        K_final = K_start
        conv, status, message = True, 1, "no parameter could be determined; all held at their start values"
        names: tuple[str, ...] = ()
        corr = np.zeros((0, 0))
    else:
        final = fit.params
        K_final = fit.K if fit.K_adaptive is None else fit.K_adaptive
        conv, status, message = fit.converged, fit.status, fit.message
        names = tuple(fit.names)
        corr = fit.corr
        if not conv:
            s.warnings.append(f"least squares stopped without converging after {pb.nfev} model evaluations: {message}")
    estimates = _estimates(pb, s, fit)
    r = _residuals(K_final, Km)
    cost = 0.5 * float(r @ r)
    floor = noise_floor(measured, pb.noise)
    dof = max(2 * pb.N - len(names), 1)
    rel = np.abs((K_final - Km) / Km)
    rel0 = np.abs((K_start - Km) / Km)
    per_amp = tuple(AmplitudeResiduals(float(measured.amplitude[g[0]]), len(g), float(np.sqrt(np.mean(rel0[g] ** 2))),
                                       float(np.sqrt(np.mean(rel[g] ** 2))), float(rel[g].max()))
                    for g in amplitude_groups(np.asarray(measured.amplitude, float)))
    pb.model.finish(final, None if fit is None else fit.points_ok)
    s.warnings.extend(pb.model.failures())
    return CalibrationResult(
        params=final, start=pb.params, estimates=estimates, correlation=corr, correlation_names=names,
        K_start=K_start, K_final=K_final, residuals=per_amp, errors_before=sweep_errors(K_start, measured),
        errors_after=sweep_errors(K_final, measured), cost_start=cost_start, cost=cost,
        rms_rel_start=float(np.sqrt(np.mean(rel0 ** 2))), rms_rel=float(np.sqrt(np.mean(rel ** 2))),
        noise=math.sqrt(2 * cost / dof), n_points=pb.N, nfev=pb.nfev, converged=bool(conv), status=int(status),
        message=str(message), method=_method(pb), warnings=tuple(s.warnings), noise_floor=floor.value,
        noise_floor_method=floor.method)


def _calibrate(params: LPParams, measured: MeasuredSweep, free: Sequence[str], *,
               bounds: Mapping[str, tuple[float, float]] | None = None, linear: bool = False,
               model: CalibrationModel | None = None, max_nfev: int | None = None,
               diff_step: float | None = None, tol: float = 1e-8, source: str | None = None,
               noise: float | None = None) -> CalibrationResult:
    """calibrate() on one model (no continuation): the problem checked, the start evaluated, the
    passes searched, the result assembled."""
    pb = _problem(params, measured, free, bounds=bounds, linear=linear, model=model, max_nfev=max_nfev,
                  diff_step=diff_step, tol=tol, source=source, noise=noise)
    K_start, cost_start = _start_cost(pb)
    s = _Search(current={v.name: v.start for v in pb.variables}, robust=pb.hold, short=pb.hold)
    fit = _search(pb, s)
    return _result(pb, s, fit, K_start, cost_start)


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
        if fitstats.stderr_too_large(rel):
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
            if i != j and names[i] not in out and fitstats.too_correlated(corr[i, j]):
                out[names[i]] = ("corr", f"|correlation| with {names[j]} is {abs(corr[i, j]):.4f} > "
                                         f"{MAX_CORRELATION}: only their combination is determined")
    return out
