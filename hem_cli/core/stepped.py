"""The stepped-sine test of an elastomer rig, marched on the LP model (a virtual rig).

The protocol (`Protocol`), exactly:

* A test starts from rest: pressures and flows zero, the plate at `start_offset` x gap.
* It steps through its points in order (`direction` "up": increasing, "down": decreasing). At
  each step x = X sin(2 pi f t) with t from 0 at the step (so x = 0 at every step's start), for
  `cycles(f)` = max(dwell, ceil(dwell_time f)) cycles; every state carries over from the end of
  the previous step.
* A Maxwell-chain rubber (`core.rubber`) starts from rest too (every branch state u_j = 0) and
  carries its states from step to step; they are solved exactly (tau_j du_j/dt = x - u_j is linear,
  driven by the step's sine: `core.rubber.chain_transient`), the force's part that is not the
  chain's periodic steady state added to the measured means in closed form (the fluid's states
  never feel the rubber).
* A chamber wall chain (`core.wall`) starts from rest too (every branch pressure sigma_j = 0):
  its branches are states of the marched model (they feel the flows), carried from step to step
  with the fluid's.
* A sweep over frequency is one test per amplitude (each from rest). A sweep over amplitude at one
  frequency is one test that steps through the amplitudes.
* K* = F1 / X1, the first Fourier coefficients of F and x over the last `measure` cycles of the
  dwell (trapezoidal rule on the integration grid, as `sweep` reads an orbit); Kd = |K*|, loss
  angle = atan2(Im, Re); distortion from the harmonics up to 20.

Each point reports, besides K*:
* residual : max over the states of |y(end) - y(start of the measured cycles)| / scale (scale as
  in `sweep`): 0 for a periodic motion, so it says how far the measured cycles are from periodic;
* P1_min, decoupler_contact : over the first measured cycle (see `SweepResult`).
* decoupler_offset : mean xd / gap over the measured cycles (the plate at the end of the dwell);
* state : "non-periodic" where P1, Qi or Qd change by more than 1e-3 (scaled) over the measured
  cycles (a transient not yet decayed, or a plate rattling irregularly), "drifting" where only
  the plate still moves by more than that (its mean position creeping), else "off-centre"
  (offset > OFF_CENTRE_OFFSET = 0.02) or "centred";
* k_change : |K*(N) - K*(N/2)| / |K*(N)|, the relative change of K* from the whole test marched
  again on half the steps, carrying its own states (as `sweep`'s k_change: the last two grids);
  with it the scaled change of the state at the dwell's end (the plate's offset, the pressures
  and flows the next step inherits: where the plate creeps, its drift over the dwell carries the
  time-stepping error from step to step). The tests are marched on uniform grids of
  `steps_per_period` steps per period (SDIRK2, as `sweep`), checked against half of them, and
  doubled for a whole test while any of its points changes by more than ktol (K* or end state)
  from the grid before, up to max_steps; the finest pass is reported, converged where both
  changes are <= 10 ktol and its marches succeeded. (Second order: a change d from half the
  steps puts the error at about d / 3, so the check is about four times as strict as one against
  twice the steps, at a quarter of that one's cost.)

A stepped result is what a rig measures with that protocol; `sweep`'s (the settled protocol) is
the limit of a long dwell. They differ where the plate creeps (the dwell ends before the drift
does) and where two stable states coexist (the stepped test stays on the branch it came from, so
up and down sweeps differ: hysteresis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hem_cli.core.lp_model import LPParams, check_frequency, check_positive, rubber_form, validate_params
from hem_cli.core.orbits import IRREGULAR, OrbitModel, OrbitOptions, kstar, orbit_extremes, period_grids
from hem_cli.core.orbits.states import State, off_centre
from hem_cli.core.rubber import MaxwellChain, chain_transient
from hem_cli.core.sweep import SweepResult
from hem_cli.errors import InputError

__all__ = ["Protocol", "stepped_sweep", "MAX_STEPS_TOTAL", "STEPPED_OPTIONS"]

DIRECTIONS = ("up", "down")
MAX_STEPS_TOTAL = 2e9  # integration steps of a whole stepped sweep, checked before it runs
# the stepped test's defaults: uniform grids of 2048 steps per period (rtol and test_cycles, the
# settled state's, are not used)
STEPPED_OPTIONS = OrbitOptions(steps_per_period=2048)


@dataclass(frozen=True)
class Protocol:
    """A stepped-sine test (module docstring): dwell >= measure >= 1 cycles, dwell_time [s] >= 0,
    start_offset a fraction of the gap in [-1, 1]."""

    direction: str = "up"
    dwell: int = 20
    dwell_time: float = 0.0
    measure: int = 5
    start_offset: float = 0.0

    def __post_init__(self):
        if self.direction not in DIRECTIONS:
            raise InputError(f"direction '{self.direction}' is not one of {', '.join(DIRECTIONS)}",
                             where="--direction")
        for name in ("dwell", "measure"):
            v = getattr(self, name)
            if isinstance(v, bool) or not float(v).is_integer() or v < 1:
                raise InputError(f"{v} is not a whole number of cycles >= 1", where=f"--{name}")
        if self.measure > self.dwell:
            raise InputError(f"measure {self.measure} cycles is longer than the dwell of {self.dwell}",
                             where="--measure", hint="the measured cycles are the last of the dwell")
        if not (math.isfinite(self.dwell_time) and self.dwell_time >= 0):
            raise InputError(f"{self.dwell_time:g} s must be a finite time >= 0", where="--dwell-time")
        if not (math.isfinite(self.start_offset) and -1 <= self.start_offset <= 1):
            raise InputError(f"{self.start_offset:g} is not a fraction of the gap in [-1, 1]",
                             where="--start-offset")

    def cycles(self, frequency_hz) -> np.ndarray:
        """Cycles of the dwell at each frequency: the longer of dwell and dwell_time."""
        f = np.asarray(frequency_hz, float)
        return np.maximum(int(self.dwell), np.ceil(self.dwell_time * f - 1e-9)).astype(np.int64)

    def describe(self) -> str:
        time = f" or {self.dwell_time:g} s, the longer," if self.dwell_time > 0 else ""
        return (f"stepped sine {self.direction}, dwell {int(self.dwell)} cycles{time} per step, "
                f"K* over the last {int(self.measure)}, from rest with the plate at "
                f"{self.start_offset:g} gap")


def _tests(nf: int, na: int, F: np.ndarray, A: np.ndarray, direction: str) -> np.ndarray:
    """Point indices (amplitude-major) of each test, in stepping order: (tests, steps)."""
    if nf == 1 and na > 1:
        tests = np.arange(na)[None, :]
        key = A
    else:
        tests = np.arange(na)[:, None] * nf + np.arange(nf)[None, :]
        key = F
    order = np.argsort(key[tests], axis=1, kind="stable")
    if direction == "down":
        order = order[:, ::-1]
    return np.take_along_axis(tests, order, axis=1)


def _march(mod: OrbitModel, idx, y, M, cycles, spec, nharm=20):
    """March the points idx from y for cycles[i] periods on uniform grids of M[i] steps."""
    TG, NS = period_grids(mod.T[idx], M)
    return mod.run(idx, y, TG, NS, sens=False, spec=spec, nharm=nharm, reps=cycles)


def _add_transient(Fk, means):
    """Add the chain's transient means (m = 0..) to the kernel's grid means Fk (see `kstar`)."""
    m = min(means.shape[1], Fk.shape[2] - 1)
    Fk[:, 0, 0] += means[:, 0].real  # Fk[:, 1, 0] is the mean xd
    Fk[:, 0, 1:m] += means[:, 1:m].real
    Fk[:, 1, 1:m] += means[:, 1:m].imag


def _dwell(mod: OrbitModel, idx, y0, M, pre, meas: int, nharm=20):
    """One step's dwell at the points idx from the states y0 on M[i] steps per period: pre[i]
    cycles, then `meas` measured ones. Returns (the states at the start of the measured cycles,
    at their end, the spectra of the measured cycles, ok)."""
    y1, ok = np.array(y0, float), np.ones(idx.size, bool)
    m = pre > 0
    if m.any():
        y1[m], _, _, ok[m] = _march(mod, idx[m], y1[m], M[m], pre[m], False)
    yT, _, Fk, okT = _march(mod, idx, y1, M, np.full(idx.size, meas), True, nharm=nharm)
    return y1, yT, Fk, ok & okT


def _run_tests(mod: OrbitModel, tests, M, protocol: Protocol, gap: float, chain: MaxwellChain | None = None):
    """One pass of the protocol over the tests (rows of `tests`, M steps per period each); the
    chain's branch states, from rest, carried from step to step (module docstring)."""
    nt, nsteps = tests.shape
    n = mod.f.size
    out = dict(K=np.full(n, np.nan + 0j), dist=np.full(n, np.nan), res=np.full(n, np.nan),
               xdm=np.full(n, np.nan), ch=np.full(n, np.nan), ok=np.zeros(n, bool), y1=np.zeros((n, mod.ny)),
               yend=np.zeros((n, mod.ny)))
    y = np.zeros((nt, mod.ny))
    u = np.zeros((nt, len(chain.tau) if chain is not None else 0))
    if mod.d is not None:
        y[:, 3] = protocol.start_offset * gap
    alive = np.ones(nt, bool)
    meas = int(protocol.measure)
    for k in range(nsteps):
        rows = np.flatnonzero(alive)
        if rows.size == 0:
            break
        idx = tests[rows, k]
        pre = protocol.cycles(mod.f[idx]) - meas
        y1, yT, Fk, good = _dwell(mod, idx, y[rows], M[rows], pre, meas)
        if chain is not None:
            T = mod.T[idx]
            means, u[rows] = chain_transient(chain, u[rows], mod.X[idx], mod.w[idx], pre * T, (pre + meas) * T,
                                             Fk.shape[2] - 2)
            _add_transient(Fk, means)
        K, dist, xdm = kstar(Fk, False)
        change = np.abs(yT - y1) / mod.sc[idx]
        out["K"][idx], out["dist"][idx], out["xdm"][idx] = K, dist, xdm
        out["res"][idx] = change[:, :mod.ns].max(axis=1)
        out["ch"][idx] = change[:, :3].max(axis=1) if mod.d is not None else out["res"][idx]
        out["ok"][idx] = good
        out["y1"][idx], out["yend"][idx] = y1, yT
        y[rows] = yT
        alive[rows[~good]] = False  # a failed march ends its test (its later points: not run)
    return out


def _changes(mod: OrbitModel, o, o2, pts):
    """Changes from pass o to pass o2 (twice o's steps) at the points pts: K* (relative to o2's)
    and the state each step hands on at the end of its dwell: max of the plate's position change
    / gap and the upper-chamber pressure's change as a force, Ap |dP1| / (|K*| X); nan where a
    march of either pass failed."""
    with np.errstate(invalid="ignore", divide="ignore"):
        K, K2 = o["K"][pts], o2["K"][pts]
        kerr = np.abs(K2 - K) / np.abs(K2)
        dy = np.abs(o2["yend"][pts] - o["yend"][pts])
        serr = mod.p.Ap * dy[:, 0] / (np.abs(K2) * mod.X[pts])
        if mod.d is not None:
            serr = np.maximum(serr, dy[:, 3] / mod.d.gap)
    bad = ~(o["ok"][pts] & o2["ok"][pts])
    kerr[bad], serr[bad] = np.nan, np.nan
    return kerr, serr


def _worse(tests, todo, kerr, serr, ktol: float, M, cap: int):
    """The tests of todo that a point fails (K* or the state handed on changed by more than ktol,
    or a march failed) and that may be doubled (2 M <= cap)."""
    worse = np.array([np.any(~(kerr[t] <= ktol) | ~(serr[t] <= ktol)) for t in tests[todo]], bool)
    return todo[worse & (2 * M[todo] <= cap)]


def stepped_sweep(params: LPParams, frequencies_hz, amplitudes_m, protocol: Protocol = Protocol(), *,
                  options: OrbitOptions | None = None, check: bool = True, **option_values) -> SweepResult:
    """Kd and loss angle of the LP model as a stepped-sine rig test measures them (module
    docstring). Results in the order of `sweep` (flat arrays, amplitude-major), whatever the
    direction; the stepping order is the sorted frequencies (or amplitudes, for one frequency).
    options : `OrbitOptions` (default STEPPED_OPTIONS): steps_per_period, max_steps and ktol as in
    the module docstring; or its fields as keywords (replacing the options').
    check=False: no march on half the steps (k_change 0, no step doubling): the tests on
    steps_per_period steps exactly, a smooth function of the parameters (for calibration)."""
    validate_params(params)
    f = check_frequency(frequencies_hz)
    a = check_positive(amplitudes_m, "amplitude", "m (peak of x)")
    opt = replace(options or STEPPED_OPTIONS, **option_values)
    N, cap, ktol = int(opt.steps_per_period), int(opt.max_steps), opt.ktol
    F, A = np.tile(f, a.size), np.repeat(a, f.size)
    steps = float(np.sum(protocol.cycles(F)) + protocol.measure * F.size) * cap
    if steps > MAX_STEPS_TOTAL:
        raise InputError(f"the test would march up to {steps:.3g} steps (cap {MAX_STEPS_TOTAL:.0g})",
                         where="--dwell", hint="fewer points or a shorter dwell")
    mod = OrbitModel(params, F, A)
    gap = mod.d.gap if mod.d is not None else 1.0
    tests = _tests(f.size, a.size, F, A, protocol.direction)
    M = np.full(tests.shape[0], N, np.int64)
    form = rubber_form(params)
    chain = form if isinstance(form, MaxwellChain) else None
    o = _run_tests(mod, tests, M, protocol, gap, chain)
    kerr, serr = np.zeros(F.size), np.zeros(F.size)
    todo = np.arange(tests.shape[0]) if check else np.zeros(0, np.int64)
    if todo.size:  # each test again on half the steps, carrying its own states
        pts = tests.ravel()
        kerr[pts], serr[pts] = _changes(mod, _run_tests(mod, tests, M // 2, protocol, gap, chain), o, pts)
    while (todo := _worse(tests, todo, kerr, serr, ktol, M, cap)).size:  # doubled, the finer pass reported
        o2 = _run_tests(mod, tests[todo], 2 * M[todo], protocol, gap, chain)
        pts = tests[todo].ravel()
        kerr[pts], serr[pts] = _changes(mod, o, o2, pts)
        for key in o:
            o[key][pts] = o2[key][pts]
        M[todo] *= 2
    point_steps = np.empty(F.size, np.int64)
    point_steps[tests.ravel()] = np.repeat(M, tests.shape[1])
    K, ok = o["K"], o["ok"]
    conv = ok & (kerr <= 10 * ktol) & (serr <= 10 * ktol)
    has_plate = mod.d is not None
    offset = o["xdm"] / gap if has_plate else np.full(F.size, np.nan)
    state = np.where(o["ch"] > IRREGULAR, State.NON_PERIODIC,
                     np.where(o["res"] > IRREGULAR, State.DRIFTING, off_centre(offset)))
    if not has_plate:
        state = np.full(F.size, State.CENTRED)
    state = np.where(ok, state, State.UNKNOWN).astype(object)
    warns = []
    for i in np.flatnonzero(~conv):
        why = ("a march failed (its steps did not converge), so the test stopped here" if not ok[i]
               else f"the march on half the steps failed ({point_steps[i]} per period)" if np.isnan(kerr[i])
               else f"K* changed by {kerr[i]:.2g} and the state handed on by {serr[i]:.2g} from half "
                    f"the steps ({point_steps[i]} per period)")
        warns.append(f"not converged at {F[i]:g} Hz, {A[i] * 1e3:g} mm: {why}")
    method = (f"{protocol.describe()}; SDIRK2 L-stable on uniform grids of {N}..{cap} steps/period "
              f"(doubled per test until K* of the measured cycles and each step's end state change < {ktol:g} "
              f"from half the steps)")
    P1_min, contact = orbit_extremes(mod, o["y1"], *period_grids(mod.T, point_steps), np.zeros(F.size, bool))
    bad = ~ok
    P1_min[bad], contact[bad] = np.nan, np.nan
    return SweepResult(F, A, K.real, K.imag, np.abs(K), np.degrees(np.arctan2(K.imag, K.real)),
                       o["dist"], o["res"], offset, np.zeros(F.size, bool), conv, state,
                       method=method, warnings=tuple(warns), steps=point_steps, k_change=kerr,
                       P1_min=P1_min, decoupler_contact=contact)
