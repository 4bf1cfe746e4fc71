"""Dynamic stiffness and time histories of the LP model: the entry points over the orbit solver.

`sweep` reports, per (frequency, amplitude) point, the state a long test settles to, solved by
`core.orbits` (its docstring describes the method): K* = F1 / X1 from the first Fourier
coefficients over the whole steady period, Kd = |K*|, loss angle = atan2(Im, Re) [deg],
distortion = sqrt(sum_{k=2}^{K} |F_k|^2) / |F_1| (K up to 20 harmonics). `simulate` records the
time histories of the same orbit.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from hem_cli.core.lp_model import (LPParams, check_frequency, check_positive, closed_form_stiffness, linear_phasors,
                                   lower_pressure, validate_params)
from hem_cli.core.orbits import parallel
from hem_cli.core.orbits.kernels import Y_WALL
from hem_cli.core.orbits import OrbitOptions, orbit_extremes, periodic_orbit
from hem_cli.core.orbits.grids import full_grid
from hem_cli.core.orbits.model import STAGE_TOL
from hem_cli.core.orbits.states import PERIODIC_STATES, STATES, State, plain_states
from hem_cli.errors import InputError

__all__ = ["STATES", "State", "OrbitOptions", "SweepResult", "History", "sweep", "sweep_stacked", "simulate"]


@dataclass(frozen=True)
class SweepResult:
    """Dynamic stiffness over a (frequency x amplitude) grid; flat arrays, amplitude-major order.

    frequency : [Hz]   amplitude : [m], peak of x = X sin(wt)
    K_storage, K_loss : Re K*, Im K* [N/m]   K_dyn : |K*| [N/m]   loss_angle : atan2 [deg]
    distortion : sqrt(sum_{k>=2} |F_k|^2) / |F_1| [-] (harmonics up to 20)
    residual : scaled periodicity residual of the reported orbit [-] (for the reading of a
        marched test, the scaled change of the states over its measured cycles)
    decoupler_offset : mean(xd) / gap of the reported orbit [-] (nan without a decoupler)
    centred_unstable : True where the centred (symmetric) orbit has a Floquet multiplier > 1
    converged : False where the numbers are not computed to tolerance (see warnings)
    state : the state reported per point (STATES): "centred" or "off-centre" (a stable periodic
        orbit), else the state a test of test_cycles cycles reaches, "drifting" (the plate's mean
        position still moving) or "non-periodic" (a motion that does not repeat); "unknown" where
        a marched test failed (converged False)
    method : description   warnings : tuple of messages, one per problem point
    P1_min : the lowest upper-chamber pressure over a period of the reported orbit [Pa], gauge
        relative to the static level (the model's pressures are deviations from it); for a
        marched test's reading, over its first measured cycle. `core.cavitation` turns it into
        an absolute pressure.
    decoupler_contact : fraction of the period the plate is at or beyond its gap [-] (0: it never
        reaches its stop; nan without a decoupler), to about 0.01 on the orbit's grid; the
        decoupler closes as it rises from 0, and Kd rises steeply with amplitude there
    """

    frequency: np.ndarray
    amplitude: np.ndarray
    K_storage: np.ndarray
    K_loss: np.ndarray
    K_dyn: np.ndarray
    loss_angle: np.ndarray
    distortion: np.ndarray
    residual: np.ndarray
    decoupler_offset: np.ndarray
    centred_unstable: np.ndarray
    converged: np.ndarray
    state: np.ndarray
    method: str
    warnings: tuple[str, ...] = ()
    floquet_max: np.ndarray | None = None  # largest |multiplier| of the reported orbit
    steps: np.ndarray | None = None  # steps per period of the reported orbit's grid
    k_change: np.ndarray | None = None  # |K*(N) - K*(N/2)| / |K*(N)|, the last two grids
    P1_min: np.ndarray | None = None
    decoupler_contact: np.ndarray | None = None

    def to_frame(self):
        """The points as a pandas DataFrame, one row a point (amplitude-major), in SI: the columns
        of the sweep CSV with SI units in their names (amplitude [m], K_dyn [N/m], P1_min [Pa]:
        gauge, as the model's pressures)."""
        import pandas as pd

        n = len(self.frequency)
        nan = np.full(n, np.nan)
        return pd.DataFrame({
            "frequency [Hz]": self.frequency, "amplitude [m]": self.amplitude,
            "K_storage [N/m]": self.K_storage, "K_loss [N/m]": self.K_loss, "K_dyn [N/m]": self.K_dyn,
            "loss_angle [deg]": self.loss_angle, "distortion [-]": self.distortion, "residual [-]": self.residual,
            "decoupler_offset [-]": self.decoupler_offset, "centred_unstable": self.centred_unstable,
            "state": self.state, "converged": self.converged,
            "decoupler_contact [-]": nan if self.decoupler_contact is None else self.decoupler_contact,
            "P1_min [Pa]": nan if self.P1_min is None else self.P1_min,
        })


@dataclass(frozen=True)
class History:
    """Time histories over the steady cycles of one periodic orbit (x = X sin(wt)).

    t [s], x [m], F [N], P1, P2 [Pa], Qi, Qd [m^3/s], xd [m] (Qd, xd zero without decoupler);
    frequency [Hz], amplitude [m]; plus the orbit's K* (complex, N/m), residual, offset, converged
    and state (as in SweepResult; for a marched test's reading, the cycles from the start of its
    measured chunk).
    """

    t: np.ndarray
    x: np.ndarray
    F: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Qi: np.ndarray
    Qd: np.ndarray
    xd: np.ndarray
    frequency: float
    amplitude: float
    K: complex = 0j
    residual: float = 0.0
    decoupler_offset: float = float("nan")
    centred_unstable: bool = False
    converged: bool = True
    state: str = State.CENTRED.value
    warnings: tuple[str, ...] = field(default=())


def _check_amplitude(amplitudes_m) -> np.ndarray:
    return check_positive(amplitudes_m, "amplitude", "m (peak of x)")


def sweep(params: LPParams, frequencies_hz, amplitudes_m, *, linear: bool = False,
          options: OrbitOptions | None = None, **option_values) -> SweepResult:
    """Dynamic stiffness of the LP model over frequencies x amplitudes (x = X sin(wt), X peak).

    linear=False: the nonlinear periodic steady state a long test settles to (module docstring):
    the centred orbit if it is Floquet-stable, else the stable orbit the drift reaches, else
    the reading of a marched test.
    linear=True: the linearised model (Ri2, Rd2 and the contact dropped, plate free) by its
    closed form (`closed_form_stiffness(force_linear=True)`).
    options : the solver's `OrbitOptions` (rtol : periodicity tolerance, max over states of
    |y(T) - y(0)| / scale, scale = the state's linearised amplitude, the plate's capped at gap;
    steps_per_period : initial SDIRK2 steps per period, doubled per point until K* changes by less
    than ktol, relative, up to max_steps; test_cycles), or its fields as keywords
    (sweep(p, f, a, rtol=1e-8)); both: the keywords replace the options' fields.
    Results are flat arrays in amplitude-major order; points that fail are reported with
    converged False and a warning naming them (their numbers are the last iterate's, or nan).
    """
    validate_params(params)
    f = check_frequency(frequencies_hz)
    a = _check_amplitude(amplitudes_m)
    opt = replace(options or OrbitOptions(), **option_values)
    F = np.tile(f, a.size)
    A = np.repeat(a, f.size)
    nanv = np.full(F.size, np.nan)
    if linear:
        K = closed_form_stiffness(params, F, force_linear=True)
        plate = nanv if params.decoupler is None else np.zeros(F.size)
        return SweepResult(F, A, K.real, K.imag, np.abs(K), np.degrees(np.angle(K)),
                           np.zeros(F.size), np.zeros(F.size), plate,
                           np.zeros(F.size, bool), np.ones(F.size, bool),
                           plain_states(np.full(F.size, State.CENTRED)),
                           method="closed form of the linearised model (Ri2, Rd2, contact dropped)",
                           P1_min=-np.abs(linear_phasors(params, 2 * np.pi * F)[0] * A),
                           decoupler_contact=plate)
    o = periodic_orbit(params, F, A, opt)
    extremes = orbit_extremes(o.model, o.y0, o.TG, o.NS, o.half)
    return _result(params, F, A, o, extremes, slice(None), opt)


def sweep_stacked(items, *, options: OrbitOptions | None = None, **option_values) -> list[SweepResult]:
    """`sweep` of several parameter sets at once: items, a sequence of (params, frequencies_hz,
    amplitudes_m), one SweepResult each, equal to `sweep(params, frequencies_hz, amplitudes_m)`
    (nonlinear; options as there). Their points are solved as one (`orbits.stacked_orbits`: the
    kernels' calls shared, each set's decisions its own), so the sets must share their structure
    (decoupler or none, contact law) and carry no cavitation model (ValueError otherwise; `sweep`
    them one by one)."""
    from hem_cli.core.orbits.solve import stacked_orbits

    opt = replace(options or OrbitOptions(), **option_values)
    points = []
    for params, frequencies_hz, amplitudes_m in items:
        validate_params(params)
        f = check_frequency(frequencies_hz)
        a = _check_amplitude(amplitudes_m)
        points.append((params, np.tile(f, a.size), np.repeat(a, f.size)))
    o, rows = stacked_orbits(points, opt)
    extremes = orbit_extremes(o.model, o.y0, o.TG, o.NS, o.half)
    return [_result(p, F, A, o, extremes, r, opt) for (p, F, A), r in zip(points, rows)]


def _result(params, F, A, o, extremes, rows, opt: OrbitOptions) -> SweepResult:
    """The SweepResult of the points F, A: the rows `rows` of the orbits o (and of their
    `orbit_extremes`)."""
    K = o.K[rows]
    conv, state, residual, notes = o.converged[rows], o.state[rows], o.residual[rows], o.notes[rows]
    warns = []
    for i in np.flatnonzero(~conv):
        why = notes[i] or f"periodicity residual {residual[i]:.3g}"
        warns.append(f"not converged at {F[i]:g} Hz, {A[i] * 1e3:g} mm: {why}")
    marched = conv & ~o.periodic[rows] & (params.decoupler is not None)
    for what, j in (("drifting", marched & (state == State.DRIFTING)),
                    ("non-periodic", marched & (state == State.NON_PERIODIC)),
                    ("approaching a periodic state that no shooting converged to",
                     marched & np.isin(state, PERIODIC_STATES))):
        j = np.flatnonzero(j)
        if j.size:
            warns.append(f"{j.size} points {what} (the reading of a {opt.test_cycles:g}-cycle test is "
                         "reported): " + ", ".join(f"{F[i]:.4g} Hz at {A[i] * 1e3:g} mm" for i in j[:6])
                         + (f" and {j.size - 6} more" if j.size > 6 else ""))
    method = (f"periodic steady state by Newton shooting (centred: half period; drifted, "
              f"resistance law: multi-start full period; else marched tests), SDIRK2 L-stable "
              f"on error-adapted grids, {opt.steps_per_period}..{opt.max_steps} steps/period (doubled until K* "
              f"changes < {opt.ktol:g}), rtol {opt.rtol:g}")
    P1_min, contact = (e[rows] for e in extremes)
    return SweepResult(F, A, K.real, K.imag, np.abs(K), np.degrees(np.arctan2(K.imag, K.real)),
                       o.distortion[rows], residual, o.offset[rows], o.centred_unstable[rows],
                       conv, state, method=method, warnings=tuple(warns),
                       floquet_max=o.floquet_max[rows], steps=o.steps[rows], k_change=o.kerr[rows],
                       P1_min=P1_min, decoupler_contact=contact)


def simulate(params: LPParams, frequency_hz: float, amplitude_m: float, cycles: int = 3,
             points_per_cycle: int = 512) -> History:
    """Time histories of the periodic steady state `sweep` reports, over `cycles` periods.

    The samples are the integrator's grid points: `points_per_cycle` is the initial step count
    (refined as in `sweep`), and the grid is adapted to the orbit, so t is not evenly spaced
    where the plate meets its cage.
    """
    validate_params(params)
    f = check_frequency(frequency_hz)
    a = _check_amplitude(amplitude_m)
    if f.size != 1 or a.size != 1:
        raise InputError("simulate: one frequency and one amplitude")
    if int(cycles) != cycles or cycles < 1:
        raise InputError(f"cycles = {cycles} must be a positive integer")
    o = periodic_orbit(params, f, a, OrbitOptions(steps_per_period=points_per_cycle))
    mod = o.model
    TG, NS = o.TG, o.NS
    if o.half[0]:
        TG, NS = full_grid(TG, NS, mod.T)
    m = int(NS[0])
    T = mod.T[0]
    t1 = TG[0, :m + 1]
    t = np.concatenate([t1[:-1] + k * T for k in range(int(cycles))] + [[cycles * T]])
    TGc = np.ascontiguousarray(t[None, :])
    REC, Fv, its = parallel.record(mod.par, mod.X, mod.w, mod.Kr, mod.Br, np.ascontiguousarray(o.y0),
                             mod.sc, TGc, np.array([t.size - 1], dtype=np.int64), STAGE_TOL)
    rec, Fv = REC[0], Fv[0]
    p = params
    x = a[0] * np.sin(mod.w[0] * t)
    P1 = rec[:, 0]
    P2 = lower_pressure(p, x, P1, rec[:, Y_WALL:].sum(axis=1))  # the wall chain's branch pressures
    conv = bool(o.converged[0]) and its[0] >= 0
    warns = () if conv else (f"not converged at {f[0]:g} Hz, {a[0] * 1e3:g} mm: "
                             f"{o.notes[0] or 'periodicity residual %.3g' % o.residual[0]}",)
    return History(t, x, Fv, P1, P2, rec[:, 1], rec[:, 2], rec[:, 3],
                   float(f[0]), float(a[0]), K=complex(o.K[0]), residual=float(o.residual[0]),
                   decoupler_offset=float(o.offset[0]),
                   centred_unstable=bool(o.centred_unstable[0]),
                   converged=conv, state=str(o.state[0]), warnings=warns)
