"""The orbit solver: the periodic steady state of the nonlinear LP model, vectorised over
(frequency, amplitude) points. `core.sweep` turns its orbits into Kd and loss angle.

Modules: `kernels` (compiled time stepping and Newton shooting, one point per thread), `parallel`
(the kernels' entry points, the points shared out over threads), `model`
(the points in the kernels' packed form; the linearised first guess), `grids`, `shooting`
(Newton on the grids, K*, Floquet multipliers, `solve_points`), `centred` (the symmetric orbits:
seeds, continuation, stability), `drifted` (off-centre orbits), `marched` (the marched test),
`resolved` (centred orbits on grids that resolve a stop's impacts), `solve` (`periodic_orbit`: the
reported orbit per point), `plan` (held orbits for calibration),
`extremes` (lowest pressure, time at the stop), `options` (`OrbitOptions`: the solver's tolerances
and step counts), `states` (the `State` a point reports, and the thresholds between them),
`records` (the per-point records the solver carries, and its result `Orbits`).

Method (the points of a sweep handled together as arrays, one row per point; the marching and
the Newton shooting compiled in `kernels`, each point's march or Newton run by one of the
threads):

* State y = (P1, Qi, Qd, xd) [Pa, m^3/s, m^3/s, m] (just (P1, Qi) without a decoupler), then a
  chamber wall chain's branch pressures sigma_j (the layout: `kernels.layout`); P2 is
  eliminated with the conserved invariant C1 P1 + C2 P2 - Ap x = 0 (C1 (P1 - sum sigma_j) with a
  wall chain), i.e. the mean gauge pressure level is set to zero. (The periodic problem leaves that level free: keeping P2 would make the
  shooting Jacobian singular.)
* Time marching: a fixed-step, L-stable, stiffly accurate 2-stage SDIRK scheme of order 2
  (Alexander 1977, gamma = 1 - 1/sqrt 2) with full Newton on each stage. L-stability matters: the
  contact (gamma ~ 10, E ~ 1e10) has time constants of microseconds, which an A-stable but not
  L-stable scheme (trapezoidal rule) turns into undamped ringing. The same step Jacobians carry the
  sensitivity d y(t) / d y(0), so each march also yields the monodromy matrix. A step whose stage
  Newton fails (a contact the grid does not resolve) is taken as 2..64 equal substeps.
* Grids per point: uniform at first (steps_per_period), re-gridded where the orbit is sharp so
  that SDIRK2's local error is equidistributed (`grids.adapted_grids`); a grid is kept when K* on the grid of
  every other node differs by less than ktol, else the steps are doubled until K* changes by
  less than ktol (either way the error of the kept K* is about a third of that change).
* Centred orbit: the model is odd-symmetric (x -> -x maps solutions to solutions), so the centred
  periodic solution obeys y(t + T/2) = -y(t); it is found by Newton shooting on the half period,
  G(y0) = Phi_{T/2}(y0) + y0 = 0, Jacobian S_{T/2} + I. This equation fixes xd's level (mean zero)
  even when nothing else does (E = 0). Starts (`centred.centred_orbits`): every 4th frequency of an amplitude
  from the linearised solution; the other points, and those whose Newton does not converge from
  there (a plate slamming into its cage, far from linear), by continuation in frequency: from a
  converged sweep neighbour's orbit, on its grid scaled to the period. A point none of these
  converges starts again from the state 10 marched cycles reach from the linearised solution
  (`marched.settle`), on uniform grids of up to 2048 steps per period.
* Stability: the full-period monodromy of the centred orbit is M = S_{T/2}^2 (by the symmetry);
  its eigenvalues are the Floquet multipliers mu. An under-resolved contact gives spurious huge
  multipliers, so a multiplier above the threshold is only believed once it has settled under
  step doubling (|mu(2N) - mu(N)| < min(|mu(2N) - thr| / 2, 0.05 mu(2N))), see `centred.confirm_stability`.
* The state a long test settles to (what `sweep` reports). A test runs `test_cycles` (default
  1000) cycles from an arbitrary small asymmetry. The centred orbit is reported when its largest
  |mu| <= thr = 10^(1/test_cycles), i.e. a small offset grows less than tenfold over the test.
  Otherwise the plate drifts. With the resistance law (whose cage holds a plate beyond its gap:
  a neutral set of held positions, which a march reaches only by creeping without end) the
  reported orbit is a Floquet-stable (max |mu| <= thr) orbit with mean offset > 0.02 gap, found
  by a drift search (`drifted.drifted_orbits`): full-period Newton shooting on all four states,
  Phi_T(y0) - y0 = 0. Along a sweep the drifted branch is continued in frequency: started from
  the orbit found at the neighbouring lower frequency of the same amplitude when that one also
  drifts; otherwise (the lowest drifting frequency of a run, or when continuation fails) the first
  stable orbit met moving outward from the centre, started from y_c + s gap e_xd for
  s = 0.1, 0.3, 0.6, 0.9, 1.2 in turn (smallest s wins), then continued downward from the upper
  neighbour's orbit where that found nothing (the marched test below answers the rest); then
  re-solved on adapted, doubled grids and required to stay stable. Where the centred orbit
  loses stability through a complex pair of multipliers (a modulated motion, no periodic orbit
  near it), the drift search is skipped. With the stop and spring laws the marched test below
  finds the state the drift reaches.
* Where no stable periodic orbit is found (or no centred orbit converged at all), the test is
  marched as a rig runs it (`marched.marched_test`): from the centred state with the plate 0.01 gap off
  centre, by SDIRK2 with local error control (`parallel.march_adaptive`: short steps at the
  plate's impacts, long ones between), 50 cycles at a time. Where its first 50 cycles end
  near the centre, the centred orbit is solved from there on uniform grids that resolve a
  stop's impacts (`resolved.resolved_centred`, 20 steps per period of the plate on its stop)
  and reported where it is stable: on coarser grids a stop's orbits can look unstable or
  chaotic. Otherwise the test goes on, cut short once its reading settles; K* is read over the last 50
  cycles and the point's state is "drifting" (the plate's mean position still moving) or
  "non-periodic" (the motion does not repeat). Where the march reaches a periodic state, that
  orbit is solved by full-period shooting from there (`marched.polish`). By symmetry both sides give
  the same K*; the positive side is reported. A plate pushed beyond its gap by a resistance
  contact is held there (a multiplier of exactly 1: any held position is periodic); Newton then
  takes least-squares steps and the offset reported is where the shooting lands (from the
  neighbour's orbit along a sweep, so it varies slowly with frequency).
* K* = F1 / X1 from the first Fourier coefficients over the whole steady period (trapezoidal rule
  on the grid; a step in which |xd| crosses the gap, where F switches form and jumps, is split at
  the crossing so that the quadrature stays second order and K* on a fixed grid is a smooth
  function of the parameters, which calibration needs); Kd = |K*|, loss angle = atan2(Im, Re)
  [deg]; distortion = sqrt(sum_{k=2}^{K} |F_k|^2) / |F_1| with K up to 20 harmonics (or fewer when
  the grid has fewer).
"""

from hem_cli.core.orbits.extremes import orbit_extremes
from hem_cli.core.orbits.grids import period_grids
from hem_cli.core.orbits.marched import IRREGULAR
from hem_cli.core.orbits.model import NHARM, OrbitModel
from hem_cli.core.orbits.options import OrbitOptions
from hem_cli.core.orbits.plan import OrbitPlan, plan_orbits, resolve_orbits
from hem_cli.core.orbits.shooting import kstar
from hem_cli.core.orbits.solve import Orbits, periodic_orbit
from hem_cli.core.orbits.states import STATES, State

__all__ = ["IRREGULAR", "NHARM", "OrbitModel", "OrbitOptions", "OrbitPlan", "Orbits", "STATES", "State", "kstar",
           "orbit_extremes", "period_grids", "periodic_orbit", "plan_orbits", "resolve_orbits"]
