"""The models a calibration fits: K*(params) [N/m] at the measured points, behind one interface.

`CalibrationModel` is what `core.calibrate` asks of a model: evaluate K* at parameters (`__call__`),
the first evaluation at the start (`start`), the per-point flags of the last call (`converged`,
`usable`), the finite-difference step it needs, what to say of it in the method and of its failed
points in the warnings, and two capabilities:

- `holds` (the nonlinear settled sweep): evaluations on grids and orbit decisions held from the
  last `hold(params)` until `release()` (see `SweepModel`); a calibration on such a model re-takes
  them as the fit moves;
- `settled_first` (the stepped test): the fit runs by continuation, the settled fit first.

The models: `SweepModel` (the settled sweep, or its linearised closed form), `SteppedModel` (the
stepped-sine protocol) and `GivenModel` (any callable params -> K*).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import replace
from typing import Callable

import numpy as np

from hem_cli.core.compare import MeasuredSweep, amplitude_groups, model_at
from hem_cli.core.experiments import Linear, Settled, Stepped
from hem_cli.core.lp_model import LPParams

__all__ = ["CalibrationModel", "SweepModel", "SteppedModel", "GivenModel"]


class CalibrationModel(ABC):
    """K*(params) [N/m] at the measured points (module docstring)."""

    holds = False  # evaluates on held grids between hold() and release()
    settled_first = False  # fitted by continuation from the settled fit
    diff_step = 1e-5  # default forward-difference step in the scaled variables

    def __init__(self, measured: MeasuredSweep):
        self.measured = measured
        self.converged = np.ones(len(measured.frequency), bool)
        self.usable = np.ones(len(measured.frequency), bool)  # solved by the last hold()
        self.calls = 0

    @abstractmethod
    def __call__(self, params: LPParams, near: bool = False) -> np.ndarray:
        """K* at params; near=True: params a finite-difference step from the last call's."""

    @abstractmethod
    def describe(self) -> str:
        """What the model is, for the calibration's method text."""

    def start(self, params: LPParams) -> np.ndarray:
        """K* at the start parameters (the first evaluation)."""
        return self(params)

    def finish(self, final: LPParams, points_ok: np.ndarray | None) -> None:
        """At the end of a calibration: the flags of the final parameters (points_ok, or None when
        no pass ran) set, any held state let go."""

    def failures(self) -> list[str]:
        """Warnings on the points where the last evaluation failed."""
        return []

    def _failed(self, what: str) -> list[str]:
        bad = np.flatnonzero(~self.converged)
        if not bad.size:
            return []
        m = self.measured
        return [f"{what} at {bad.size} measured points of the final model "
                f"(e.g. {m.frequency[bad[0]]:g} Hz, {m.amplitude[bad[0]] * 1e3:g} mm)"]


class SweepModel(CalibrationModel):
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
        super().__init__(measured)
        self.linear = linear
        self.experiment = Linear() if linear else Settled()
        self.groups = amplitude_groups(np.asarray(measured.amplitude, float))
        self._plan: list | None = None

    @property
    def holds(self) -> bool:
        return not self.linear

    @property
    def diff_step(self) -> float:
        return 1e-5 if self.linear else 1e-3

    @property
    def held(self) -> bool:
        return self._plan is not None

    def describe(self) -> str:
        return "the linearised model (closed form)" if self.linear else "the nonlinear periodic-steady-state sweep"

    def start(self, params: LPParams) -> np.ndarray:
        return self(params) if self.linear else self.hold(params)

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

    def finish(self, final: LPParams, points_ok: np.ndarray | None) -> None:
        if self.linear:
            return
        if points_ok is None:
            self.hold(final)  # the flags of the final parameters
        else:
            self.converged = points_ok
        self.release()

    def failures(self) -> list[str]:
        return [] if self.linear else self._failed("the sweep did not converge")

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
        m = self.measured
        K = np.empty(len(m.frequency), complex)
        ok = np.ones(len(m.frequency), bool)
        for rows in self.groups:
            r = self.experiment.run(params, m.frequency[rows], np.array([m.amplitude[rows[0]]]))
            K[rows] = r.K_storage + 1j * r.K_loss
            ok[rows] = r.converged
        self.converged = ok
        return K


class SteppedModel(CalibrationModel):
    """K*(params) [N/m] at the measured points as a stepped-sine test measures them
    (`core.stepped`, one test per amplitude; `compare.model_at`).

    The first call takes the steps per period the test needs (doubled until the measured cycles'
    K* changes by < ktol); later calls march on those steps exactly (no check, no doubling), so
    K*(p) is a finite-time flow of the model: smooth in the parameters, to rounding, which the
    finite-difference Jacobian needs. `converged` holds the per-point flags of the last call.
    """

    settled_first = True

    def __init__(self, measured: MeasuredSweep, protocol):
        super().__init__(measured)
        self.protocol = protocol
        self.steps: int | None = None

    def describe(self) -> str:
        return f"the {self.protocol.describe()} ({self.steps} steps/period)"

    def failures(self) -> list[str]:
        return self._failed("the stepped test failed")

    def __call__(self, params: LPParams, near: bool = False) -> np.ndarray:
        self.calls += 1
        if self.steps is None:
            m = model_at(params, self.measured, Stepped(self.protocol))
            self.steps = int(m.steps.max())
        else:
            from hem_cli.core.stepped import STEPPED_OPTIONS

            held = replace(STEPPED_OPTIONS, steps_per_period=self.steps, max_steps=self.steps)
            m = model_at(params, self.measured, Stepped(self.protocol, held, check=False))
        self.converged = m.converged
        return m.K


class GivenModel(CalibrationModel):
    """A callable params -> complex K* [N/m] at the measured points, as a calibration model."""

    def __init__(self, measured: MeasuredSweep, fn: Callable[[LPParams], np.ndarray]):
        super().__init__(measured)
        self.fn = fn

    def describe(self) -> str:
        return "a given model"

    def __call__(self, params: LPParams, near: bool = False) -> np.ndarray:
        self.calls += 1
        return self.fn(params)
