"""An engine on the mount: a mass m on the LP model, driven by a force (DESIGN 4.2, `--mass`).

Conventions (SI): x is the mass's displacement [m] about its static position, positive in
compression (down); the exciting force F0 sin(w t) [N] acts on the mass, positive down; F is the
force the mount transmits to its base (DESIGN 4.2's F, positive in compression). About the static
state,

    m d^2x/dt^2 = F0 sin(w t) - F(x, dx/dt, P1, Qd, xd),

with the fluid's equations of `core.lp_model` driven by the mass's x. The mass's x, dx/dt are two
states of the same nonlinear model (`core.orbits.forced`).

The preload: gravity m g sets the static operating point. At rest the fluid does not flow, both
chambers hold the same pressure p_s, and the rubber's static stiffness Ks carries what the
fluid does not: Ks x_s + Ap p_s = m g with (C1 + C2) p_s = Ap x_s, so
    x_s = m g (C1 + C2) / (Ks (C1 + C2) + Ap^2),   p_s = Ap m g / (Ks (C1 + C2) + Ap^2)
(`core.cavitation.static_pressure`; p_s is the static pressure the cavitation check adds to the
model's gauge P1). The LP model's pressures are deviations from that state and its rubber is
linear in x, so the dynamics about the preloaded state are the equations above; the transmitted
force is m g + F(t), and its dynamic part F is what the transmissibility takes.

Transmissibility T = F_1 / F0 and the mass's motion X_1, from the first harmonics over whole
cycles of the periodic steady state (phasors: a signal Im(A e^{jwt}), A = 2j mean(s e^{-jwt})).
The linear model has the closed form (`closed_form_forced`) with the mount's K*(w):
    X_1 = F0 / (K* - m w^2),   T = K* / (K* - m w^2).
Also reported: the mount's K* = F_1 / X_1 under this motion (equal to the displacement-driven
sweep's K* at amplitude |X_1| for a linear mount; for a nonlinear one the mass's motion has
harmonics, so only near it).

The rubber's force is, as in `core.orbits`, K'(w) x + (K''(w)/w) dx/dt per point (exact for a
viscous rubber; for a chain or a hysteretic rubber exact in the first harmonic of x, the mass's
small higher harmonics get the viscous equivalent). Not carried: the cavitation model and the
chamber wall's chain (InputError).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from hem_cli.core.lp_model import LPParams, check_frequency, closed_form_stiffness, linear_phasors, validate_params
from hem_cli.errors import InputError

if TYPE_CHECKING:  # the orbit solver is imported where a nonlinear sweep runs
    from hem_cli.core.orbits.options import OrbitOptions

G_STANDARD = 9.80665  # [m/s^2]
MAX_MASS = 1e4  # [kg] an engine or a cab; a heavier load is no engine mount's
MAX_FORCE = 1e5  # [N]

__all__ = ["Engine", "ForcedSweep", "ForcedHistory", "G_STANDARD", "closed_form_forced", "forced_sweep",
           "forced_simulate", "static_state"]


@dataclass(frozen=True)
class Engine:
    """The load on the mount. mass [kg] > 0; force [N] > 0, the peak of the exciting force
    F0 sin(w t) on the mass; Ks [N/m] the rubber's static stiffness (rubber.Ks; it sets the
    static deflection under m g); g [m/s^2]."""

    mass: float
    force: float
    Ks: float
    g: float = G_STANDARD

    def check(self) -> None:
        for name, v, hi in (("mass", self.mass, MAX_MASS), ("force", self.force, MAX_FORCE),
                            ("Ks", self.Ks, np.inf), ("g", self.g, np.inf)):
            if not (np.isfinite(v) and 0 < v <= hi):
                raise InputError(f"{name} = {v:g} must be positive" + ("" if hi == np.inf else f" and at most {hi:g}"),
                                 where="engine")


def static_state(params: LPParams, engine: Engine) -> tuple[float, float]:
    """(x_s [m], p_s [Pa]): the static deflection and the chambers' pressure under m g (module
    docstring)."""
    from hem_cli.core.cavitation import static_pressure

    W = engine.mass * engine.g
    C = params.C1 + params.C2
    p_s = static_pressure(W, engine.Ks, params.Ap, params.C1, params.C2)
    return W * C / (engine.Ks * C + params.Ap ** 2), p_s


def _check(params: LPParams, engine: Engine, frequency_hz) -> np.ndarray:
    validate_params(params)
    if not isinstance(engine, Engine):
        raise InputError(f"expected Engine, got {type(engine).__name__}")
    engine.check()
    if params.cavitation is not None:
        raise InputError("a mass on the mount with chamber.cavitation: model is not modelled",
                         hint="chamber.cavitation: flag keeps the check of the pressure")
    if params.wall is not None:
        raise InputError("a mass on the mount with the chamber wall's chain (chamber.C1_chain) is not modelled",
                         hint="drop chamber.C1_chain for the static C1")
    return check_frequency(frequency_hz)


def closed_form_forced(params: LPParams, engine: Engine, frequency_hz, *, force_linear: bool = False):
    """(X_1 [m] complex, T [-] complex, K* [N/m]) of the linear mount under the mass: X_1 = F0 /
    (K* - m w^2), T = K* / (K* - m w^2), with `closed_form_stiffness`'s K*(w) (force_linear as
    there)."""
    f = _check(params, engine, frequency_hz)
    K = closed_form_stiffness(params, f, force_linear=force_linear)
    D = K - engine.mass * (2 * np.pi * f) ** 2
    return engine.force / D, K / D, K


@dataclass(frozen=True)
class ForcedSweep:
    """The mass's forced response over frequency (flat arrays, one per frequency).

    frequency [Hz]; mass [kg], force [N] (F0), static_deflection [m] (x_s under m g),
    static_pressure [Pa] (p_s);
    T : transmissibility F_1 / F0, complex [-]; X : the mass's first harmonic X_1 [m], complex
        (phase against the force); K : the mount's K* = F_1 / X_1 [N/m] under this motion;
    x_peak : max |x(t)| over the cycle [m]; distortion : sqrt(sum_{k>=2} |F_k|^2) / |F_1| of the
        transmitted force (up to 20 harmonics); residual : scaled periodicity residual [-];
    decoupler_offset : mean xd / gap [-] (nan without a decoupler); decoupler_contact : fraction
        of the period the plate is at or beyond its gap (nan without one); P1_min : the lowest
        gauge P1 over the cycle [Pa]; floquet_max : the largest |Floquet multiplier| of the
        centred orbit; steps : steps per period of the reported orbit's grid;
    state : "centred" (the stable symmetric orbit), else the reading of a marched test,
        "off-centre" (it repeats), "drifting" (the plate's mean still moving) or "non-periodic";
        "unknown" where even that failed; converged : False where not computed to tolerance.
    """

    frequency: np.ndarray
    mass: float
    force: float
    static_deflection: float
    static_pressure: float
    T: np.ndarray
    X: np.ndarray
    K: np.ndarray
    x_peak: np.ndarray
    distortion: np.ndarray
    residual: np.ndarray
    decoupler_offset: np.ndarray
    decoupler_contact: np.ndarray
    P1_min: np.ndarray
    floquet_max: np.ndarray
    steps: np.ndarray
    state: np.ndarray
    converged: np.ndarray
    method: str
    warnings: tuple[str, ...] = ()
    z0: np.ndarray | None = None  # (n, 6) the reported state at t = 0: x, dx/dt, P1, Qi, Qd, xd (SI)


@dataclass(frozen=True)
class ForcedHistory:
    """Time histories of the reported steady state at one frequency: t [s], x [m] (the mass, about
    its static position), F [N] (transmitted, dynamic part), Fe [N] (the exciting force), P1, P2
    [Pa], Qi, Qd [m^3/s], xd [m]; and the point's row of the sweep (`point`, a ForcedSweep)."""

    t: np.ndarray
    x: np.ndarray
    F: np.ndarray
    Fe: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Qi: np.ndarray
    Qd: np.ndarray
    xd: np.ndarray
    point: ForcedSweep


def forced_sweep(params: LPParams, engine: Engine, frequency_hz, *, linear: bool = False,
                 options: OrbitOptions | None = None, **option_values) -> ForcedSweep:
    """The mass's periodic steady state over frequency (`core.orbits.forced`, module docstring):
    linear=True the linearised model's closed form (Ri2, Rd2 and the contact dropped).

    Per frequency (in increasing order; each started from the linearised solution, else from its
    lower neighbour's orbit, else from 30 marched cycles): Newton shooting on the half period
    for the centred orbit z(t + T/2) = -z(t) (the model is odd in its states and the force), on
    uniform grids of steps_per_period steps, refined (2, 4 or 8 times the steps, from the coarse
    orbit or from 10 cycles marched from it) until T changes by less than ktol (relative, up to
    max_steps). Newton aims at the scaled periodicity residual rtol; an orbit is read where its
    residual is below 0.1 ktol (on the cycle map of a stop that the uniform grid does not
    resolve, which is not smooth, Newton stalls at 1e-6..1e-4), and the residual column says
    which. Where the largest Floquet multiplier exceeds 10^(1/1000) or no shooting converges, a
    marched test from the orbit (the plate 0.01 gap off centre) is read over 20 cycles at a time
    after 30, up to test_cycles cycles, cut short once two successive readings of T agree within
    ktol; its end state is polished by shooting where it nearly repeats.
    converged False: the reading did not settle under grid refinement, or the test failed.
    options : the solver's `OrbitOptions` (default `orbits.forced_solve.FORCED_OPTIONS`: 256 steps
    per period, up to 8192, tests of up to 300 cycles), or its fields as keywords (replacing the
    options'), checked there.
    """
    f = _check(params, engine, frequency_hz)
    x_s, p_s = static_state(params, engine)
    n = f.size
    nan = np.full(n, np.nan)
    if linear:
        X, T, K = closed_form_forced(params, engine, f, force_linear=True)
        ph = linear_phasors(params, 2 * np.pi * f)
        plate = nan if params.decoupler is None else np.zeros(n)
        return ForcedSweep(f, engine.mass, engine.force, x_s, p_s, T, X, K, np.abs(X), np.zeros(n), np.zeros(n),
                           plate, plate, -np.abs(ph[0] * X), np.ones(n), np.zeros(n, np.int64),
                           np.full(n, "centred", dtype=object), np.ones(n, bool),
                           method="closed form of the linearised model (Ri2, Rd2, contact dropped) with the mass")
    from hem_cli.core.orbits.forced_solve import FORCED_OPTIONS, solve_forced

    return solve_forced(params, engine, f, x_s, p_s, replace(options or FORCED_OPTIONS, **option_values))


def forced_simulate(params: LPParams, engine: Engine, frequency_hz: float, cycles: int = 3,
                    options: OrbitOptions | None = None, **option_values) -> ForcedHistory:
    """Time histories over `cycles` periods of the state `forced_sweep` reports at one frequency,
    sampled on its grid (uniform, `ForcedSweep.steps` per period); options as `forced_sweep`'s."""
    f = _check(params, engine, frequency_hz)
    if f.size != 1:
        raise InputError("simulate: one frequency")
    if int(cycles) != cycles or cycles < 1:
        raise InputError(f"cycles = {cycles} must be a positive integer")
    from hem_cli.core.orbits.forced_solve import FORCED_OPTIONS, record_forced, solve_forced

    opt = replace(options or FORCED_OPTIONS, **option_values)
    x_s, p_s = static_state(params, engine)
    point = solve_forced(params, engine, f, x_s, p_s, opt)
    t, z, F = record_forced(params, engine, float(f[0]), point.z0[0], int(point.steps[0]), int(cycles))
    from hem_cli.core.lp_model import lower_pressure

    Fe = engine.force * np.sin(2 * np.pi * f[0] * t)
    return ForcedHistory(t, z[:, 0], F, Fe, z[:, 2], lower_pressure(params, z[:, 0], z[:, 2]), z[:, 3], z[:, 4],
                         z[:, 5], point)

