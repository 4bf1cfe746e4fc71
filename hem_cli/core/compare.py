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


def amplitude_groups(amplitude: np.ndarray) -> list[np.ndarray]:
    """Row indices per distinct amplitude (equal to 1e-9 relative), in order of first appearance."""
    keys = np.round(np.log(amplitude) / 1e-9).astype(np.int64)
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return [np.flatnonzero(inverse == g) for g in np.argsort(first)]


def model_at(params, measured: MeasuredSweep, *, linear: bool = False, protocol=None):
    """The model's complex stiffness at each measured point, and the sweep results per amplitude:
    the settled sweep, or with a `core.stepped.Protocol` the stepped test of each amplitude's
    frequencies (of all amplitudes in turn, when the points share one frequency)."""
    from hem_cli.core.stepped import stepped_sweep
    from hem_cli.core.sweep import sweep

    K = np.empty(len(measured.frequency), dtype=complex)
    results = []
    f = np.asarray(measured.frequency, float)
    if protocol is not None and np.unique(f).size == 1 and len(f) > 1:
        result = stepped_sweep(params, f[:1], measured.amplitude, protocol)
        return result.K_storage + 1j * result.K_loss, [result]
    for rows in amplitude_groups(measured.amplitude):
        X = np.array([measured.amplitude[rows[0]]])
        result = (sweep(params, f[rows], X, linear=linear) if protocol is None
                  else stepped_sweep(params, f[rows], X, protocol))
        K[rows] = result.K_storage + 1j * result.K_loss
        results.append(result)
    return K, results


def sweep_errors(K_model: np.ndarray, measured: MeasuredSweep) -> tuple[AmplitudeErrors, ...]:
    out = []
    for rows in amplitude_groups(measured.amplitude):
        kd_rel = np.abs(np.abs(K_model[rows]) / np.abs(measured.K[rows]) - 1.0)
        dphi = np.abs(np.degrees(np.angle(K_model[rows] / measured.K[rows])))
        out.append(AmplitudeErrors(float(measured.amplitude[rows[0]]), len(rows), float(kd_rel.mean()),
                                   float(kd_rel.max()), float(dphi.mean()), float(dphi.max())))
    return tuple(out)
