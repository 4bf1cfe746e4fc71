"""Model against a measured dynamic-stiffness sweep: the model at the measured points, and errors.

A measured sweep is a set of points (frequency [Hz], amplitude [m], complex stiffness K* [N/m]),
given either as K_dyn and loss angle (K* = Kd exp(j phi)) or as storage and loss stiffness
(K* = K' + j K''). Errors follow the paper's comparison of model and test: relative error of Kd,
(Kd_model - Kd_measured) / Kd_measured, and absolute error of the loss angle [deg], per amplitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError


@dataclass(frozen=True)
class MeasuredSweep:
    frequency: np.ndarray  # [Hz]
    amplitude: np.ndarray  # [m], peak
    K: np.ndarray  # complex [N/m]
    source: str = "<measured>"

    @property
    def K_dyn(self) -> np.ndarray:
        return np.abs(self.K)

    @property
    def loss_angle(self) -> np.ndarray:
        return np.degrees(np.angle(self.K))


@dataclass(frozen=True)
class AmplitudeErrors:
    amplitude: float  # [m]
    n: int
    kd_rel_mean: float  # mean |relative error of Kd| [1]
    kd_rel_max: float
    phase_abs_mean: float  # mean |error of the loss angle| [deg]
    phase_abs_max: float


def measured_sweep(frequency, amplitude, *, K_dyn=None, loss_angle=None, K_storage=None, K_loss=None,
                   source: str = "<measured>") -> MeasuredSweep:
    """Build a MeasuredSweep from either (K_dyn, loss_angle [deg]) or (K_storage, K_loss)."""
    frequency = np.asarray(frequency, dtype=float)
    amplitude = np.asarray(amplitude, dtype=float)
    if K_dyn is not None and loss_angle is not None:
        K = np.asarray(K_dyn, float) * np.exp(1j * np.radians(np.asarray(loss_angle, float)))
    elif K_storage is not None and K_loss is not None:
        K = np.asarray(K_storage, float) + 1j * np.asarray(K_loss, float)
    else:
        raise InputError("needs K_dyn with loss_angle, or K_storage with K_loss", where=source,
                         hint="columns like 'K_dyn [N/mm]' and 'loss_angle [deg]'")
    if np.any(frequency <= 0) or np.any(amplitude <= 0):
        raise InputError("frequencies and amplitudes must be positive", where=source)
    return MeasuredSweep(frequency, amplitude, K, source)


def combine(sweeps) -> MeasuredSweep:
    """Several measured sweeps as one (rows concatenated; source names joined by ', ')."""
    if not sweeps:
        raise InputError("no measured sweep given", where="--measured")
    if len(sweeps) == 1:
        return sweeps[0]
    return MeasuredSweep(np.concatenate([m.frequency for m in sweeps]), np.concatenate([m.amplitude for m in sweeps]),
                         np.concatenate([m.K for m in sweeps]), ", ".join(m.source for m in sweeps))


def amplitude_groups(amplitude: np.ndarray) -> list[np.ndarray]:
    """Row indices per distinct amplitude (equal to 1e-9 relative), in order of first appearance."""
    keys = np.round(np.log(amplitude) / 1e-9).astype(np.int64)
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return [np.flatnonzero(inverse == g) for g in np.argsort(first)]


@dataclass(frozen=True)
class NoiseFloor:
    """The measurement noise of a sweep, as the rms of |K_meas / K_true - 1| one point would show
    [-] (nan when it cannot be estimated), and how it was estimated."""

    value: float
    method: str


def noise_floor(measured: MeasuredSweep, stated: float | None = None) -> NoiseFloor:
    """Noise floor of a measured sweep, independent of any model.

    stated (a relative rms, e.g. 0.01) is taken as it is. Else, where points are repeated (same
    frequency and amplitude), the pooled scatter of log K* about each repeat group's mean
    (dof-corrected). Else a difference-based estimate (Rice 1984): along each amplitude's sorted
    frequencies, the second differences d_i = u_{i-1} - 2 u_i + u_{i+1} of u = ln K* =
    ln Kd + j loss angle remove a smooth curve and leave 6 sigma^2 of independent noise per
    component; the median of |d|^2 (robust to the resonances' curvature) over 6 ln 2 (median
    over mean of a chi-square with 2 dof, times 2) estimates the noise variance of |r|. Needs 3
    or more points per amplitude; a noise of 1 % on Kd and 0.3 deg gives 1.13 %.
    An estimate of zero (exact copies of rows as repeats, or data without scatter) says nothing
    about the noise: it is reported as no estimate (nan), never as a floor of 0.
    """
    if stated is not None:
        return NoiseFloor(float(stated), "stated (--noise)")
    f = np.asarray(measured.frequency, float)
    a = np.asarray(measured.amplitude, float)
    u = np.log(np.asarray(measured.K, complex))
    keys = np.round(np.column_stack([np.log(f), np.log(a)]), 9)
    _, group, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    group = group.ravel()
    if np.any(counts > 1):
        mean = np.array([u[group == g].mean() for g in range(counts.size)])
        ss = float(np.sum(np.abs(u - mean[group]) ** 2))
        dof = int(np.sum(counts - 1))
        if ss == 0:
            return NoiseFloor(float("nan"), "no estimate (the repeated points are exact copies; give --noise)")
        return NoiseFloor(float(np.sqrt(ss / dof)), f"scatter of {dof + np.sum(counts > 1)} repeated points")
    q = []
    for rows in amplitude_groups(a):
        if rows.size >= 3:
            v = u[rows][np.argsort(f[rows], kind="stable")]
            q.append(np.abs(v[:-2] - 2 * v[1:-1] + v[2:]) ** 2)
    if not q:
        return NoiseFloor(float("nan"), "no estimate (fewer than 3 points per amplitude; give --noise)")
    q = np.concatenate(q)
    if np.median(q) == 0:
        return NoiseFloor(float("nan"), "no estimate (the data have no scatter between neighbouring frequencies; "
                          "give --noise)")
    return NoiseFloor(float(np.sqrt(np.median(q) / (6 * np.log(2)))),
                      f"second differences along frequency ({q.size} of them)")


@dataclass(frozen=True)
class ModelPoints:
    """The model at the measured points: K* [N/m], converged, steps per period (per point)."""

    K: np.ndarray
    converged: np.ndarray
    steps: np.ndarray


def model_at(params, measured: MeasuredSweep, experiment) -> ModelPoints:
    """The model's complex stiffness at each measured point in an experiment
    (`core.experiments`: Settled, Stepped or Linear), run as its `point_groups` say: one run per
    amplitude (a stepped test: of each amplitude's frequencies, or of all amplitudes in turn
    when the points share one frequency)."""
    f = np.asarray(measured.frequency, float)
    n = f.size
    K, conv, steps = np.empty(n, complex), np.ones(n, bool), np.zeros(n, np.int64)
    for rows, fr, X in experiment.point_groups(f, measured.amplitude):
        r = experiment.run(params, fr, X)
        K[rows] = r.K_storage + 1j * r.K_loss
        conv[rows] = r.converged
        if r.steps is not None:
            steps[rows] = r.steps
    return ModelPoints(K, conv, steps)


def sweep_errors(K_model: np.ndarray, measured: MeasuredSweep) -> tuple[AmplitudeErrors, ...]:
    out = []
    for rows in amplitude_groups(measured.amplitude):
        kd_rel = np.abs(np.abs(K_model[rows]) / np.abs(measured.K[rows]) - 1.0)
        dphi = np.abs(np.degrees(np.angle(K_model[rows] / measured.K[rows])))
        out.append(AmplitudeErrors(float(measured.amplitude[rows[0]]), len(rows), float(kd_rel.mean()),
                                   float(kd_rel.max()), float(dphi.mean()), float(dphi.max())))
    return tuple(out)
