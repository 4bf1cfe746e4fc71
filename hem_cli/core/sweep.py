"""Periodic steady state of the nonlinear LP model, vectorised over (frequency, amplitude) points.

Method (the points of a sweep handled together as arrays, one row per point; the marching and
the Newton shooting compiled in `_lp_kernels`, each point's march or Newton run by one of the
threads):

* State y = (P1, Qi, Qd, xd) [Pa, m^3/s, m^3/s, m] (just (P1, Qi) without a decoupler); P2 is
  eliminated with the conserved invariant C1 P1 + C2 P2 - Ap x = 0, i.e. the mean gauge pressure
  level is set to zero. (The periodic problem leaves that level free: keeping P2 would make the
  shooting Jacobian singular.)
* Time marching: a fixed-step, L-stable, stiffly accurate 2-stage SDIRK scheme of order 2
  (Alexander 1977, gamma = 1 - 1/sqrt 2) with full Newton on each stage. L-stability matters: the
  contact (gamma ~ 10, E ~ 1e10) has time constants of microseconds, which an A-stable but not
  L-stable scheme (trapezoidal rule) turns into undamped ringing. The same step Jacobians carry the
  sensitivity d y(t) / d y(0), so each march also yields the monodromy matrix. A step whose stage
  Newton fails (a contact the grid does not resolve) is taken as 2..64 equal substeps.
* Grids per point: uniform at first (steps_per_period), re-gridded where the orbit is sharp so
  that SDIRK2's local error is equidistributed (`_adapt`); a grid is kept when K* on the grid of
  every other node differs by less than ktol, else the steps are doubled until K* changes by
  less than ktol (either way the error of the kept K* is about a third of that change).
* Centred orbit: the model is odd-symmetric (x -> -x maps solutions to solutions), so the centred
  periodic solution obeys y(t + T/2) = -y(t); it is found by Newton shooting on the half period,
  G(y0) = Phi_{T/2}(y0) + y0 = 0, Jacobian S_{T/2} + I. This equation fixes xd's level (mean zero)
  even when nothing else does (E = 0). Starts (`_centred`): every 4th frequency of an amplitude
  from the linearised solution; the other points, and those whose Newton does not converge from
  there (a plate slamming into its cage, far from linear), by continuation in frequency: from a
  converged sweep neighbour's orbit, on its grid scaled to the period. A point none of these
  converges starts again from the state 10 marched cycles reach from the linearised solution
  (`_settle`), on uniform grids of up to 2048 steps per period.
* Stability: the full-period monodromy of the centred orbit is M = S_{T/2}^2 (by the symmetry);
  its eigenvalues are the Floquet multipliers mu. An under-resolved contact gives spurious huge
  multipliers, so a multiplier above the threshold is only believed once it has settled under
  step doubling (|mu(2N) - mu(N)| < min(|mu(2N) - thr| / 2, 0.05 mu(2N))), see `_confirm`.
* The state a long test settles to (what `sweep` reports). A test runs `test_cycles` (default
  1000) cycles from an arbitrary small asymmetry. The centred orbit is reported when its largest
  |mu| <= thr = 10^(1/test_cycles), i.e. a small offset grows less than tenfold over the test.
  Otherwise the plate drifts, and the reported orbit is a Floquet-stable (max |mu| <= thr)
  orbit with mean offset > 0.02 gap: full-period Newton shooting on all four states,
  Phi_T(y0) - y0 = 0. Along a sweep the drifted branch is continued in frequency: started from
  the orbit found at the neighbouring lower frequency of the same amplitude when that one also
  drifts; otherwise (the lowest drifting frequency of a run, or when continuation fails) the first
  stable orbit met moving outward from the centre, started from y_c + s gap e_xd for
  s = 0.1, 0.3, 0.6, 0.9, 1.2 in turn (smallest s wins), then continued downward from the upper
  neighbour's orbit where that found nothing (the marched test below answers the rest); then
  re-solved on adapted, doubled grids and required to stay stable. If
  instead the shooting returns to the centred orbit and finds it stable on its uniform grid, the
  instability was a grid artifact and the centred orbit is reported. Where the centred orbit
  loses stability through a complex pair of multipliers (a modulated motion, no periodic orbit
  near it), the drift search is skipped.
* Where no stable periodic orbit is found (or no centred orbit converged at all), the test is
  marched as a rig runs it (`_test_march`): from the centred state with the plate 0.01 gap off
  centre, 50 cycles at a time, cut short once its reading settles; K* is read over the last 50
  cycles and the point's state is "drifting" (the plate's mean position still moving) or
  "non-periodic" (the motion does not repeat). Where the march reaches a periodic state, that
  orbit is solved by full-period shooting from there (`_polish`). By symmetry both sides give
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

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from hem_cli.core.lp_model import (
    LPParams,
    _check_frequency,
    _check_positive,
    closed_form_stiffness,
    validate_params,
)
from hem_cli.core import _lp_kernels as _k
from hem_cli.errors import InputError

STATES = ("centred", "off-centre", "drifting", "non-periodic", "unknown")

__all__ = ["STATES", "SweepResult", "History", "OrbitPlan", "sweep", "simulate", "periodic_orbit", "plan_orbits",
           "resolve_orbits"]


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
    state: str = "centred"
    warnings: tuple[str, ...] = field(default=())


def _linear_phasors(p: LPParams, w):
    """Linearised model (Ri2, Rd2, contact dropped, plate free): the state phasors per unit X.

    Phasor convention: x = Im(X e^{jwt}) = X sin(wt), so a state z(t) = Im(Z e^{jwt}) and
    z(0) = Im(Z).
    """
    s = 1j * w
    Zi = s * p.Ii + p.Ri1
    Y = 1.0 / Zi
    d = p.decoupler
    if d is not None:
        Zd = s * d.Id + d.Rd1
        Y = Y + 1.0 / Zd
    dP = (p.Ap / p.C1) / (1.0 + Y * (1.0 / p.C1 + 1.0 / p.C2) / s)
    P1 = (p.Ap - Y * dP / s) / p.C1
    ph = [P1, dP / Zi]
    if d is not None:
        Qd = dP / Zd
        ph += [Qd, Qd / (s * d.Ad)]
    return ph


_UNSTABLE = 1.0 + 1e-6  # Floquet multiplier modulus above which an orbit counts as unstable
_NHARM = 20
_STAGE_TOL = 1e-12
_SHARP = 3.0  # re-grid an orbit whose peak error density exceeds this times its mean
_SPEC_FROM = 1e-3  # Newton computes K* on marches from a state whose residual is below this


class _Model:
    """The points (f_i, X_i) of one parameter set, in the packed form the kernels take."""

    def __init__(self, params: LPParams, freq: np.ndarray, amp: np.ndarray):
        p = params
        d = p.decoupler
        self.p, self.d = p, d
        self.ns = 2 if d is None else 4
        self.f = np.ascontiguousarray(freq, dtype=float)
        self.X = np.ascontiguousarray(amp, dtype=float)
        self.w = 2 * np.pi * self.f
        self.T = 1.0 / self.f
        Br = p.Br if p.loss_factor is None else p.loss_factor * p.Kr / self.w
        self.Br = np.ascontiguousarray(np.broadcast_to(Br, self.f.shape), dtype=float)
        if d is None:
            dec = [1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0]
        else:
            law = {"resistance": _k.RESISTANCE, "spring": _k.SPRING, "stop": _k.STOP}[d.contact]
            dec = [d.Id, d.Rd1, d.Rd2, d.Ad, d.gap, d.E, d.gamma, law, 1.0]
        self.par = _k.pack(p.Kr, p.Ap, p.C1, p.C2, p.Ii, p.Ri1, p.Ri2, *dec)
        ph = _linear_phasors(p, self.w)
        n = self.f.size
        self.guess = np.zeros((n, 4))
        sc = np.ones((n, 4))
        for i, z in enumerate(ph):
            self.guess[:, i] = (z * self.X).imag
            sc[:, i] = np.abs(z * self.X)
        if d is not None:
            sc[:, 3] = np.minimum(sc[:, 3], d.gap)
            sc[:, 2] = np.maximum(sc[:, 2], 1e-3 * sc[:, 1])
            self.guess[:, 3] = np.clip(self.guess[:, 3], -0.9 * d.gap, 0.9 * d.gap)
        self.sc = np.ascontiguousarray(sc)

    def run(self, idx, Y0, TG, NS, sens=True, spec=False, nharm=_NHARM, reps=None):
        """March the points idx over their grids (TG, NS rows for idx; reps times in a row, see
        `_lp_kernels.march`): yT, S, Fk, ok."""
        yT, S, Fk, its = _k.march(self.par, self.X[idx], self.w[idx], self.Br[idx],
                                  np.ascontiguousarray(Y0), self.sc[idx],
                                  np.ascontiguousarray(TG), np.ascontiguousarray(NS, dtype=np.int64),
                                  sens, spec, nharm, _STAGE_TOL, reps)
        ok = (its >= 0) & np.all(np.isfinite(yT), axis=1)
        return yT, S, Fk, ok


def _uniform(T, M, L=None):
    """Uniform grids of M steps over [0, T_i] per point: TG (n, L), NS (n,)."""
    L = M + 1 if L is None else L
    TG = np.zeros((T.size, L))
    TG[:, :M + 1] = T[:, None] * (np.arange(M + 1) / M)[None, :]
    return TG, np.full(T.size, M, dtype=np.int64)


def _coarsen(TG, NS, floor):
    """Every k-th node, k = 4 or less so that at least `floor` steps remain (k = 1: as is): the
    refinement that follows can settle on fewer steps than before, or on as many."""
    k = np.clip(NS // floor, 1, 4)
    k = 2 ** np.floor(np.log2(k)).astype(np.int64)
    m = NS // k
    out = np.zeros((NS.size, int(m.max()) + 1))
    for i in range(NS.size):
        out[i, :m[i] + 1] = TG[i, :NS[i] + 1:k[i]]
    return out, m


def _refine(TG, NS):
    """Bisect every step: twice the steps on the same density."""
    n = NS.size
    L = 2 * int(NS.max()) + 1
    out = np.zeros((n, L))
    for i in range(n):
        t = TG[i, :NS[i] + 1]
        out[i, 0:2 * NS[i] + 1:2] = t
        out[i, 1:2 * NS[i]:2] = 0.5 * (t[1:] + t[:-1])
    return out, 2 * NS


def _full_grid(TG, NS, T):
    """Half-period grids -> full-period grids (the second half shifted by T/2)."""
    out = np.zeros((NS.size, 2 * int(NS.max()) + 1))
    _k.full_grids(TG, NS, T, out)
    return out, 2 * NS


def _adapt(mod: _Model, idx, Y0, TG, NS):
    """New grids, same step counts, equidistributing the local error of the orbit from Y0.

    SDIRK2's local error per step is ~ h^3 |y'''|, so equal errors per step need the step
    density |y'''|^(1/3): y''' (scaled states, 2-norm) from the third divided differences of the
    marched states, each step taking the largest of the three windows that contain it. The
    density is floored at a quarter of its mean, so at least a fifth of the steps stay spread
    evenly; sharp events (the plate meeting its cage, the pressure jump that follows) get the
    rest. (On the benchmark sweep, against grids equidistributing the scaled arclength: the same
    stability decisions, K* within 2e-4, 30 % fewer steps per period once K* has converged.)
    Returns the grids and, per point, sharp: the peak density exceeds _SHARP times its mean (or
    the march failed); a smooth orbit gains little from re-gridding.
    """
    TG = np.ascontiguousarray(TG)
    REC, _, its = _k.record(mod.par, mod.X[idx], mod.w[idx], mod.Br[idx], np.ascontiguousarray(Y0),
                            mod.sc[idx], TG, NS, _STAGE_TOL)
    out = TG.copy()
    ratio = np.full(idx.size, np.inf)
    _k.error_grids(REC, TG, NS, mod.sc[idx], mod.ns, its >= 0, out, ratio)
    return out, ratio > _SHARP


def _newton(mod: _Model, idx, Y0, TG, NS, mode, tol, maxit=30, r0=None):
    """Newton shooting on the points idx over their grids, with a backtracking line search.

    mode "half": G = y(T/2) + y0 (centred symmetric orbit), Jacobian S + I;
    "full": G = y(T) - y0, Jacobian S - I. Converged: max_i |G_i| / scale_i < tol. The step is
    the least-squares (pseudo-inverse) one in scaled variables, since a plate held in its cage is
    a neutral direction (multiplier 1, S - I singular) that a plain solve amplifies; the plate's
    part capped at 0.25 gap; a step that does not reduce the residual is halved, up to four
    times. The harmonics are computed only on marches from a residual below _SPEC_FROM (else
    once more at the end). Compiled (`_lp_kernels.newton`): each point is iterated to the end by
    one thread, so the points do not wait for each other at every iteration.
    r0: the residual of Y0 where it is known (a state converged on these grids), else inf.
    Returns y0, S, residual, converged, (K*, distortion, mean xd) of the last accepted iterate
    (`_kstar`; y0 is the next trial state where the iterations ran out).
    """
    r0 = np.full(idx.size, np.inf) if r0 is None else np.asarray(r0, float)
    Y, S, res, Fk, conv = _k.newton(mod.par, mod.X[idx], mod.w[idx], mod.Br[idx],
                                    np.ascontiguousarray(Y0, dtype=float), mod.sc[idx],
                                    np.ascontiguousarray(TG), np.ascontiguousarray(NS, dtype=np.int64),
                                    1.0 if mode == "half" else -1.0, mod.ns, tol, maxit,
                                    np.ascontiguousarray(r0), _SPEC_FROM, _NHARM, _STAGE_TOL)
    return Y, S, res, conv, _kstar(Fk, mode == "half")


def _floquet(S, half, ns):
    """Largest |Floquet multiplier|: monodromy S^2 for the half-period map of a centred orbit."""
    M = S[:, :ns, :ns]
    if half:
        M = M @ M
    out = np.full(S.shape[0], np.inf)
    fin = np.all(np.isfinite(M), axis=(1, 2))
    if fin.any():
        out[fin] = np.abs(np.linalg.eigvals(M[fin])).max(axis=1)
    return out


def _kstar(Fk, half):
    """K* = F1/X1, distortion, mean xd from the kernel's grid means Fk over a grid (one period, or
    half of one for a centred orbit: F(t + T/2) = -F(t) makes the half-period mean of
    F e^{-jkwt} equal the full-period one for odd k, and the even harmonics and mean xd zero)."""
    Fc = Fk[:, 0, :-1] + 1j * Fk[:, 1, :-1]
    if half:
        Fc[:, 2::2] = 0.0
    F1 = Fc[:, 1]
    # x = X sin(wt): X1 by the same quadrature as F1, on the same nodes (its error cancels in
    # the ratio), in the kernel's last column
    X1 = Fk[:, 0, -1] + 1j * Fk[:, 1, -1]
    with np.errstate(invalid="ignore", divide="ignore"):
        K = F1 / X1
        dist = np.sqrt(np.sum(np.abs(Fc[:, 2:]) ** 2, axis=1)) / np.abs(F1)
    xdm = np.zeros(Fk.shape[0]) if half else Fk[:, 1, 0].copy()
    # Fk[1, 0] holds mean xd, Fk[0, 0] mean F (Fc[:, 0] is mixed, not used)
    return K, dist, xdm


def _widen(TG, L):
    """TG with at least L columns (zeros appended; TG itself when it has them: no copy)."""
    return TG if TG.shape[1] >= L else np.pad(TG, ((0, 0), (0, L - TG.shape[1])))


def _store(c, sel, TG, **values):
    """Put grids TG and per-point values of the points sel into the result dict c (in place)."""
    c["TG"] = _widen(c["TG"], TG.shape[1])
    c["TG"][sel] = 0.0
    c["TG"][sel, :TG.shape[1]] = TG
    for key, v in values.items():
        c[key][sel] = v


def _merge(c, cb, sel):
    """Put the _solve_points results cb of the points sel into c (in place)."""
    _store(c, sel, cb["TG"], **{k: cb[k] for k in ("y0", "S", "res", "conv", "K", "dist", "xdm",
                                                   "mu", "NS", "kerr", "notes")})


def _unsolved(Y0, TG, NS):
    """A _solve_points dict of points not solved (yet): unconverged, kerr 0 (so that nothing
    restarts them), for a caller to fill in with _merge."""
    n = NS.size
    return dict(y0=np.array(Y0, float), S=np.zeros((n, 4, 4)), res=np.full(n, np.inf),
                conv=np.zeros(n, bool), K=np.full(n, np.nan + 0j), dist=np.full(n, np.nan),
                xdm=np.full(n, np.nan), mu=np.full(n, np.nan), TG=TG.copy(), NS=NS.copy(),
                kerr=np.zeros(n), notes=np.array([""] * n, dtype=object))


def _solve_points(mod: _Model, idx, Y0, TG, NS, mode, tol, ktol, nmax, adapt=2, r0=None,
                  first=None, maxit=30, reguess=True):
    """Periodic orbit on adapted grids, checked against half the steps, refined (steps doubled)
    until K* changes by < ktol.

    mode "half" (centred orbit, half-period grids) or "full". Returns dict of per-point arrays.
    r0: as in `_newton`, for the first solve. first: that solve's result where the caller has
    it already (the `_newton` tuple from Y0 on these grids). maxit: Newton iterations of the
    solves before the refinement; reguess: a point whose Newton fails on a re-gridded orbit is
    tried once more from the linearised solution.
    """
    n = idx.size
    full = mode == "full"
    Y0, S, res, conv, spec = first if first is not None else _newton(mod, idx, Y0, TG, NS, mode,
                                                                     tol, maxit=maxit, r0=r0)
    for _ in range(adapt):
        # re-grid where the orbit is sharp, and where Newton failed (mostly an unresolved
        # contact); a converged smooth orbit keeps its grid and solution
        TGa, sharp = _adapt(mod, idx, Y0, TG, NS)
        j = np.flatnonzero(sharp | ~conv)
        if j.size == 0:
            break
        TG = TG.copy()
        TG[j] = TGa[j]
        y, s, r, c, sp = _newton(mod, idx[j], Y0[j], TG[j], NS[j], mode, tol, maxit=maxit)
        retry = np.flatnonzero(~c & ~conv[j]) if reguess else np.zeros(0, np.int64)
        if retry.size:  # from the linear guess again
            q = j[retry]
            y2, s2, r2, c2, sp2 = _newton(mod, idx[q], mod.guess[idx[q]], TG[q], NS[q], mode, tol)
            y[retry], s[retry], r[retry], c[retry] = y2, s2, r2, c2
            for a, b in zip(sp, sp2):
                a[retry] = b
        Y0[j], S[j], res[j], conv[j] = y, s, r, c
        for a, b in zip(spec, sp):
            a[j] = b
    K, dist, xdm = spec
    kerr = np.full(n, np.inf)
    notes = np.array([""] * n, dtype=object)
    act = np.flatnonzero(conv)
    if act.size:
        # first the grid of every other node: where K* changes by < ktol from there, this grid is
        # kept (its error is then about a third of that change, as after a doubling)
        TGc, NSc = _coarsen(TG[act], NS[act], NS[act] // 2)
        _, _, _, cc, (Kc, _, _) = _newton(mod, idx[act], Y0[act], TGc, NSc, mode, tol, maxit=12)
        e = np.abs(K[act] - Kc) / np.abs(K[act])
        kerr[act] = np.where(cc & (e <= ktol), e, np.inf)
    act = np.flatnonzero(conv & ~(kerr <= ktol))
    while act.size:
        TG2, NS2 = _refine(TG[act], NS[act])
        y, s, r, c, (K2, d2, x2) = _newton(mod, idx[act], Y0[act], TG2, NS2, mode, tol, maxit=12)
        e = np.abs(K2 - K[act]) / np.abs(K2)
        kerr[act] = np.where(c, e, np.inf)
        Y0[act], S[act], res[act], conv[act] = y, s, r, c
        K[act], dist[act], xdm[act] = K2, d2, x2
        TG = _widen(TG, TG2.shape[1])
        TG[act] = 0.0
        TG[act, :TG2.shape[1]] = TG2
        NS[act] = NS2
        per = NS2 * (1 if full else 2)
        more = c & (e > ktol) & (2 * per <= nmax)
        act = act[more]
    mu = _floquet(S, not full, mod.ns)
    notes[~conv] = "Newton shooting did not converge"
    acc = conv & (kerr <= ktol)
    notes[conv & ~acc] = [f"K* not converged in step count (change {e:.2g} at {m} steps/period)"
                          for e, m in zip(kerr[conv & ~acc], (NS * (1 if full else 2))[conv & ~acc])]
    return dict(y0=Y0, S=S, res=res, conv=acc, K=K, dist=dist, xdm=xdm, mu=mu, TG=TG, NS=NS,
                kerr=kerr, notes=notes)


def _confirm(mod: _Model, c, tol, ktol, thr, cap):
    """Decide the centred orbits' stability on resolved grids (c updated in place).

    An under-resolved contact makes the discrete map unstable where the orbit is not (multipliers
    of 1e3..1e4 that fall to ~0.95 on finer grids), and adapted grids can overstate a weak
    instability (1.075 for 1.0045). Every point whose multiplier exceeds thr is re-solved on
    doubled grids until its largest multiplier has settled, |mu(2N) - mu(N)| < |mu(2N) - thr| / 2
    (the verdict cannot flip at the next doubling), or the full period reaches cap steps. The
    finest grid's orbit, K* and multiplier are kept.
    """
    ui = np.flatnonzero(c["conv"] & (c["mu"] > thr))
    prev = c["mu"][ui].copy()
    TGt, NSt = c["TG"][ui], c["NS"][ui]  # trial grids: doubled each round, kept on failure
    while ui.size:
        keep = 4 * NSt <= cap
        ui, prev, TGt, NSt = ui[keep], prev[keep], TGt[keep], NSt[keep]
        if ui.size == 0:
            break
        TG2, NS2 = _refine(TGt, NSt)
        y, S, r, cv, (K2, d2, x2) = _newton(mod, ui, c["y0"][ui], TG2, NS2, "half", tol, maxit=12)
        if not cv.all():  # from the linear guess on a uniform grid of the same step count
            j = np.flatnonzero(~cv)
            TGu = np.zeros((j.size, TG2.shape[1]))
            for q in range(j.size):
                m = NS2[j[q]]
                TGu[q, :m + 1] = 0.5 * mod.T[ui[j[q]]] * np.arange(m + 1) / m
            y2, s2, r2, c2, (k2, e2, z2) = _newton(mod, ui[j], mod.guess[ui[j]], TGu, NS2[j],
                                                    "half", tol)
            y[j], S[j], r[j], cv[j], K2[j], d2[j], x2[j] = y2, s2, r2, c2, k2, e2, z2
            TG2[j] = TGu
        mu2 = _floquet(S, True, mod.ns)
        j = np.flatnonzero(cv)
        g = ui[j]
        _store(c, g, TG2[j], kerr=np.abs(K2[j] - c["K"][g]) / np.abs(K2[j]), y0=y[j], S=S[j],
               res=r[j], K=K2[j], dist=d2[j], xdm=x2[j], mu=mu2[j], NS=NS2[j])
        # and within 5 %: spurious multipliers of an unresolved contact fall slowly (320 -> 237)
        dmu = np.abs(mu2 - prev)
        settled = cv & (dmu < 0.5 * np.abs(mu2 - thr)) & (dmu < 0.05 * mu2)
        # not settled, or the refined grid failed (an unresolved contact): double again
        more = ~settled
        ui, prev, TGt, NSt = ui[more], np.where(cv, mu2, prev)[more], TG2[more], NS2[more]


def _neighbours(mod: _Model):
    """(lower, upper) sweep neighbour of each point: same amplitude, adjacent sorted frequency
    (-1 where none); and rank, the point's place in its amplitude's sorted frequencies."""
    lo = np.full(mod.f.size, -1)
    hi = np.full(mod.f.size, -1)
    rank = np.zeros(mod.f.size, np.int64)
    for X in np.unique(mod.X):
        j = np.flatnonzero(mod.X == X)
        j = j[np.argsort(mod.f[j], kind="stable")]
        lo[j[1:]] = j[:-1]
        hi[j[:-1]] = j[1:]
        rank[j] = np.arange(j.size)
    return lo, hi, rank


_FIRST_MAXIT = 10  # Newton iterations from the linearised solution before continuation
_SEED_STRIDE = 4  # every 4th frequency of a sweep is a seed of the continuation
_NEAR = 1.1  # continued only from a neighbour within 10 % in frequency (farther ones are seeds)


def _centred(mod: _Model, points, TG, NS, tol, ktol, nmax):
    """Centred orbits of the points (bool per point) on the uniform half-period grids TG, NS: a
    _solve_points dict of all points (the others unsolved).

    Seeds (every _SEED_STRIDE-th frequency of an amplitude, and any more than _NEAR times its
    lower neighbour's) get Newton from the linearised solution, _FIRST_MAXIT iterations; those
    it converges are finished by `_solve_points`. The rest, and the seeds it did not converge
    (mostly a plate hitting its cage, whose orbit is far from the linearised one and whose
    contact a uniform grid does not resolve), are continued in frequency, in waves: a point
    whose sweep neighbour (same amplitude, within _NEAR in frequency; the upper one first) has
    converged starts from that orbit's state, on its grid scaled to the period and coarsened
    once (but to no fewer steps than TG has), re-gridded once. (From farther away the orbit
    converges too, but on a grid whose multiplier can be wrong the other way, stable for
    unstable, which `_confirm` does not look at: 0.97 for 1.013 at 2 Hz, 1 mm from 5 Hz.) A
    point continuation does not converge is solved from the linearised solution at once (the
    full `_solve_points`), so that its chain goes on; a run of points with no converged
    neighbour near is seeded that way at its top frequency. (Benchmark sweep: 2.4M steps with
    every point a seed, 1.95M with these; the same decisions, K* within 6e-5.)
    """
    lo, hi, rank = _neighbours(mod)
    todo = np.array(points, bool)
    # seeds: every _SEED_STRIDE-th frequency, and each whose lower neighbour is far off
    seed = todo & ((rank % _SEED_STRIDE == 0) | (mod.f > _NEAR * mod.f[np.maximum(lo, 0)]))
    sel = np.flatnonzero(seed)
    c = _unsolved(mod.guess, TG, NS)
    first = _newton(mod, sel, mod.guess[sel], TG[sel], NS[sel], "half", tol, maxit=_FIRST_MAXIT)
    ok = first[3]
    done = sel[ok]
    if done.size:
        got = tuple(a[ok] for a in first[:4]) + (tuple(a[ok] for a in first[4]),)
        _merge(c, _solve_points(mod, done, got[0], TG[done], NS[done], "half", tol, ktol, nmax,
                                first=got), done)
    todo[done] = False

    def cold(j):  # from the linearised solution again, the full path
        if j.size:
            _merge(c, _solve_points(mod, j, mod.guess[j], TG[j], NS[j], "half", tol, ktol, nmax), j)

    floor = int(NS.min())
    while todo.any():
        have = c["conv"]
        # from a converged neighbour within _NEAR in frequency
        up = (hi >= 0) & have[np.maximum(hi, 0)] & (mod.f[np.maximum(hi, 0)] <= _NEAR * mod.f)
        down = (lo >= 0) & have[np.maximum(lo, 0)] & (mod.f <= _NEAR * mod.f[np.maximum(lo, 0)])
        w = np.flatnonzero(todo & (up | down))
        if w.size == 0:  # no converged neighbour near: the top frequency of each run of the rest
            j = np.flatnonzero(todo)
            j = j[np.flatnonzero((hi[j] < 0) | ~todo[np.maximum(hi[j], 0)]
                                 | (mod.f[np.maximum(hi[j], 0)] > _NEAR * mod.f[j]))]
            cold(j)
            todo[j] = False
            continue
        nb = np.where(up[w], hi[w], lo[w])
        m = c["NS"][nb]
        TGn = c["TG"][nb, :int(m.max()) + 1] * (mod.T[w] / mod.T[nb])[:, None]
        TGw, NSw = _coarsen(TGn, m, np.maximum(floor, m // 2))
        cw = _solve_points(mod, w, c["y0"][nb], TGw, NSw, "half", tol, ktol, nmax, adapt=1)
        _merge(c, cw, w)
        cold(w[~cw["conv"]])
        todo[w] = False
    return c


def _recheck_boundary(mod: _Model, c, tol, thr, cap):
    """Re-decide, on uniform grids, the stability of centred orbits next to unstable ones.

    Multipliers from adapted grids are unreliable where the plate meets its cage (0.33
    or 0.73 where resolved uniform grids give 1.0057, varying smoothly with frequency), which
    put stable points inside a drift region. Each stable sweep neighbour of an unstable point is
    re-solved on uniform half-period grids of 2048, 4096, ... steps (Newton from its orbit) until
    the multiplier has settled as in `_confirm`; the finest orbit replaces the old one. Repeated
    while the verdicts change (c updated in place).
    """
    lo, hi, _ = _neighbours(mod)
    checked = np.zeros(mod.f.size, bool)
    while True:
        uns = c["conv"] & (c["mu"] > thr)
        near = np.zeros(mod.f.size, bool)
        near[lo[uns & (lo >= 0)]] = True
        near[hi[uns & (hi >= 0)]] = True
        ui = np.flatnonzero(near & c["conv"] & ~uns & ~checked)
        if ui.size == 0:
            return
        checked[ui] = True
        prev = np.full(ui.size, np.nan)
        m = np.maximum(2048, c["NS"][ui])
        while ui.size:
            keep = 2 * m <= cap
            ui, prev, m = ui[keep], prev[keep], m[keep]
            if ui.size == 0:
                break
            TG = np.zeros((ui.size, int(m.max()) + 1))
            for q in range(ui.size):
                TG[q, :m[q] + 1] = 0.5 * mod.T[ui[q]] * np.arange(m[q] + 1) / m[q]
            y, S, r, cv, (K2, d2, x2) = _newton(mod, ui, c["y0"][ui], TG, m, "half", tol, maxit=12)
            mu2 = _floquet(S, True, mod.ns)
            dmu = np.abs(mu2 - prev)
            settled = cv & (dmu < 0.5 * np.abs(mu2 - thr)) & (dmu < 0.05 * mu2)
            g, j = ui[settled], np.flatnonzero(settled)
            if g.size:
                _store(c, g, TG[j], kerr=np.abs(K2[j] - c["K"][g]) / np.abs(K2[j]), y0=y[j],
                       S=S[j], res=r[j], K=K2[j], dist=d2[j], xdm=x2[j], mu=mu2[j], NS=m[j])
            more = ~settled
            ui, prev, m = ui[more], np.where(cv, mu2, np.nan)[more], 2 * m[more]


_DRIFT_STEPS = (1024, 2048)


def _drifted(mod: _Model, idx, yc, steps, tol, ktol, nmax, thr, warm=None):
    """Stable off-centre orbit that the drift from the unstable centred orbit yc reaches.

    The shooting runs on uniform full-period grids of the centred orbits' step counts (steps, per
    period) clipped to _DRIFT_STEPS; the winner is then re-solved on adapted, refined grids.
    Continuation in frequency: the unstable points of one amplitude, sorted by frequency, form
    chains of sweep neighbours. A point whose lower neighbour found its orbit starts full-period
    Newton shooting (4 states) from that orbit's y0 (a consistent branch along the sweep, and in
    a neutral set, plate held in its cage, a held position that varies smoothly); it wins if it
    converges to a Floquet-stable orbit (max |mu| <= thr) with mean offset > 0.02 gap. A chain's
    head, or a point whose continuation fails, shoots from y0 = yc + s gap e_xd for s = 0.1, 0.3,
    0.6, 0.9, 1.2 in turn; the first start (smallest s) that wins is taken (a drift outward from
    the centre stops at the first stable orbit it meets). Points still without an orbit then
    start from their upper neighbour's, downward along the run (the points still without an
    orbit go to the marched test). warm (n, 4), rows of nan where none: states of drifted orbits
    of a nearby solution, tried first (a winner there skips the search).
    The winner is re-solved on adapted, doubled grids (_solve_points "full") and must stay stable
    and off centre. Returns (the _solve_points dict for the points idx, notes).
    """
    n = idx.size
    gap = mod.d.gap
    NS = np.clip(steps, *_DRIFT_STEPS).astype(np.int64)
    TG = np.zeros((n, int(NS.max()) + 1))
    for j in range(n):
        TG[j, :NS[j] + 1] = mod.T[idx[j]] * np.arange(NS[j] + 1) / NS[j]
    found = np.zeros(n, bool)
    centred = np.zeros(n, bool)
    mu_c = np.full(n, np.nan)
    ystart = np.array(yc, float)
    why = np.array(["no stable off-centre orbit found by shooting from +0.1..1.2 gap"] * n,
                   dtype=object)

    def attempt(sel, Y, maxit=25):
        y, S, r, cv, (_, _, xdm) = _newton(mod, idx[sel], Y, TG[sel], NS[sel], "full", tol,
                                           maxit=maxit)
        mu = _floquet(S, False, mod.ns)
        ok = np.isfinite(xdm)
        win = cv & ok & (mu <= thr) & (xdm > 0.02 * gap)
        found[sel[win]] = True
        back = cv & ok & (mu <= thr) & (np.abs(xdm) < 1e-3 * gap)
        centred[sel[back]] = True
        mu_c[sel[back]] = mu[back]
        ystart[sel[win]] = y[win]
        return win

    def multistart(sel):
        for s in (0.1, 0.3, 0.6, 0.9, 1.2):
            sel = sel[~found[sel]]
            if sel.size == 0:
                break
            Y = np.array(yc[sel], float)
            Y[:, 3] += s * gap
            attempt(sel, Y)

    # continuation in frequency: chains of unstable points adjacent in the sorted frequencies of
    # one amplitude; a chain's head by multi-start, each next point from its neighbour's orbit
    pred = np.full(n, -1)
    for X in np.unique(mod.X[idx]):
        allf = np.flatnonzero(mod.X == X)
        allf = allf[np.argsort(mod.f[allf], kind="stable")]
        rank = np.empty(mod.f.size, np.int64)
        rank[allf] = np.arange(allf.size)
        mine = np.flatnonzero(mod.X[idx] == X)
        mine = mine[np.argsort(rank[idx[mine]], kind="stable")]
        for q in range(1, mine.size):
            if rank[idx[mine[q]]] == rank[idx[mine[q - 1]]] + 1:
                pred[mine[q]] = mine[q - 1]
    if warm is not None:
        w = np.flatnonzero(np.all(np.isfinite(warm), axis=1))
        if w.size:
            attempt(w, warm[w], maxit=15)
    heads = np.flatnonzero(pred < 0)
    multistart(heads)
    done = np.zeros(n, bool)
    done[heads] = True
    while not done.all():
        nxt = np.flatnonzero(~done & (pred >= 0) & done[np.maximum(pred, 0)])
        todo = nxt[~found[nxt]]
        cont = todo[found[pred[todo]]]
        if cont.size:
            win = attempt(cont, ystart[pred[cont]], maxit=15)
            nxt_fail = np.concatenate([todo[~found[pred[todo]]], cont[~win]])
        else:
            nxt_fail = todo
        if nxt_fail.size:
            multistart(nxt_fail)
        done[nxt] = True
    # then downward: a run whose lowest points found nothing continues from above
    succ = np.full(n, -1)
    succ[pred[pred >= 0]] = np.flatnonzero(pred >= 0)
    tried = found.copy()
    while True:
        cand = np.flatnonzero(~tried & (succ >= 0))
        cand = cand[found[succ[cand]]]
        if cand.size == 0:
            break
        tried[cand] = True
        attempt(cand, ystart[succ[cand]], maxit=15)
    o = _solve_points(mod, idx, ystart, TG, NS, "full", tol, ktol, nmax, adapt=1,
                      r0=np.where(found, 0.0, np.inf))
    off = o["xdm"] / gap
    bad = ~found | ~o["conv"] | (o["mu"] > thr) | (off <= 0.02)
    for j in np.flatnonzero(found & bad):
        why[j] = (o["notes"][j] if not o["conv"][j] else
                  f"drifted orbit at offset {off[j]:.3g} has Floquet multiplier {o['mu'][j]:.6g} "
                  f"on the refined grid")
    o["conv"] = o["conv"] & ~bad
    o["centred"] = centred & ~o["conv"]
    o["mu_c"] = mu_c
    return o, why


def _complex_leading(S, ns):
    """Per point: the largest-modulus eigenvalue of the half-period map S is one of a complex pair."""
    out = np.zeros(S.shape[0], bool)
    M = S[:, :ns, :ns]
    fin = np.all(np.isfinite(M), axis=(1, 2))
    if fin.any():
        lam = np.linalg.eigvals(M[fin])
        lead = lam[np.arange(lam.shape[0]), np.argmax(np.abs(lam), axis=1)]
        out[fin] = np.abs(lead.imag) > 1e-6 * np.abs(lead)
    return out


_TEST_CHUNK = 50  # cycles per march of the marched test; K* is measured over the last chunk
_TEST_CHECK = 10  # cycles marched again on twice the steps, for the grid error
_TEST_STEPS = (1024, 2048)  # uniform steps per period (clip of the centred orbit's count)
_PERIODIC = 1e-6  # scaled change of the states over the measured cycles: periodic below this
_IRREGULAR = 1e-3  # ... of P1, Qi, Qd: a motion that is not periodic above this


def _period_grids(T, M):
    """Uniform grids of M[i] steps over one period T[i] per point: TG (n, L), NS (n,)."""
    NS = np.asarray(M, np.int64)
    k = np.arange(int(NS.max()) + 1)
    return np.where(k[None, :] <= NS[:, None], (T / NS)[:, None] * k[None, :], 0.0), NS


def _test_march(mod: _Model, idx, yc, steps, ktol, test_cycles, cap):
    """The state a test of `test_cycles` cycles reaches where no stable periodic orbit was found.

    The test is marched as a rig runs it: from yc (the unstable centred orbit's state, or the
    linearised solution) with the plate 0.01 gap off centre, on uniform grids of the centred
    orbit's step count per period clipped to _TEST_STEPS (twice the steps for a chunk whose
    march fails), _TEST_CHUNK cycles at a time, and K* is read over the last chunk (the first
    Fourier coefficients of F and x over those cycles: a rig's averaged reading). State, from how
    the states change over that chunk: "non-periodic" where P1, Qi or Qd do not repeat (scaled
    change > _IRREGULAR: a plate rattling irregularly or with a slow modulation); "drifting"
    where they repeat but the plate's mean position still moves; else, or where the change is
    less than half that over the chunk before (converging), the test has reached (or is
    approaching) a periodic state, "off-centre" (mean offset > 0.02 gap) or "centred".
    The test is cut short where its reading can no longer change much: for a drift, where K*
    would move by less than ktol / 2 before the end at the rate of the last chunk; for a
    non-periodic motion, where three successive chunk readings agree within 2 ktol (statistically
    steady: the reading fluctuates about that much from chunk to chunk). The first _TEST_CHECK
    cycles of the last chunk are marched again on twice the steps: kerr is the relative change of
    their reading, and the point is converged when kerr <= 10 ktol. Returns per-point arrays (y0
    at the start of the last chunk, K, dist, res (the scaled change over it), xdm (its mean xd),
    kerr, conv, state, notes, periodic False) and the one-period grids TG, NS of twice the steps.
    """
    n = idx.size
    gap = mod.d.gap
    M = np.clip(steps, _TEST_STEPS[0], max(_TEST_STEPS[0], min(_TEST_STEPS[1], cap // 2)))
    M = M.astype(np.int64)
    y = np.array(yc, float)
    y[:, 3] += 0.01 * gap
    total = max(int(test_cycles), 3 * _TEST_CHUNK)
    ran = np.zeros(n, np.int64)
    ok = np.ones(n, bool)
    Kh = np.full((n, 3), np.nan + 0j)  # the last three chunk readings
    chlast, chprev = np.full(n, np.inf), np.full(n, np.inf)  # P1, Qi, Qd changes over the chunks
    ystart = y.copy()
    yend = y.copy()
    K = np.full(n, np.nan + 0j)
    dist, xdm = np.full(n, np.nan), np.full(n, np.nan)
    act = np.arange(n)
    while act.size:
        k = np.minimum(_TEST_CHUNK, total - ran[act])
        TG, NS = _period_grids(mod.T[idx[act]], M[act])
        yT, _, Fk, good = mod.run(idx[act], y[act], TG, NS, sens=False, spec=True, reps=k)
        # a chunk whose march failed (a contact the grid does not resolve): again, twice the steps
        redo = act[~good]
        M[redo] *= 2
        ok[redo[M[redo] > cap]] = False
        redo = redo[M[redo] <= cap]
        act, k, yT, Fk = act[good], k[good], yT[good], Fk[good]
        Kc, dist[act], xdm[act] = _kstar(Fk, False)
        K[act] = Kc
        ystart[act] = y[act]
        y[act] = yT
        yend[act] = yT
        ran[act] += k
        Kh[act] = np.column_stack([Kh[act, 1:], Kc])
        d1 = np.abs(Kh[act, 2] - Kh[act, 1]) / np.abs(Kh[act, 2])
        d2 = np.abs(Kh[act, 1] - Kh[act, 0]) / np.abs(Kh[act, 2])
        ch = np.abs(yT - ystart[act]) / mod.sc[idx[act]]
        chprev[act], chlast[act] = chlast[act], ch[:, :3].max(axis=1)
        irregular = chlast[act] > _IRREGULAR
        left = (total - ran[act]) / _TEST_CHUNK
        steady = np.where(irregular, (d1 < 2 * ktol) & (d2 < 2 * ktol), d1 * left < 0.5 * ktol)
        act = np.sort(np.concatenate([act[(left > 0) & ~(steady & np.isfinite(d1))], redo]))
    # the last chunk (from ystart to yend): its first _TEST_CHECK cycles again, on twice the
    # steps too
    g0 = ok.copy()
    Kc = []
    for m in (M, 2 * M):
        TG, NS = _period_grids(mod.T[idx], m)
        _, _, Fk, good = mod.run(idx, ystart, TG, NS, sens=False, spec=True, nharm=1,
                                 reps=np.full(n, _TEST_CHECK))
        Kc.append(_kstar(Fk, False)[0])
        g0 &= good
    kerr = np.abs(Kc[1] - Kc[0]) / np.abs(Kc[1])
    conv = ok & g0 & (kerr <= 10 * ktol)
    ch = np.abs(yend - ystart)[:, :mod.ns] / mod.sc[idx, :mod.ns]
    res = ch.max(axis=1)
    # a motion that does not repeat yet but converges (its change over the last chunk less than
    # half that over the one before) is approaching a periodic state
    converging = chlast < 0.5 * chprev
    state = np.where((ch[:, :3].max(axis=1) > _IRREGULAR) & ~converging, "non-periodic",
                     np.where((res > _PERIODIC) & ~converging, "drifting",
                              np.where(np.abs(xdm) > 0.02 * gap, "off-centre", "centred")))
    state = np.where(ok & g0, state, "unknown").astype(object)
    res = np.where(ok & g0, res, np.nan)
    notes = np.array([f"no stable periodic orbit found: the state a {total}-cycle test reaches "
                      f"({s}; {r} cycles marched)" for s, r in zip(state, ran)], dtype=object)
    notes[~conv] = [f"marched test failed (K* changed by {e:.2g} on twice the steps)" if e == e else
                    "marched test failed (its steps did not converge, even on 16 times the steps)"
                    for e in kerr[~conv]]
    TG1, NS1 = _period_grids(mod.T[idx], 2 * M)
    return dict(y0=ystart, K=K, dist=dist, res=res, xdm=xdm, kerr=kerr, conv=conv, state=state,
                notes=notes, TG=TG1, NS=NS1, periodic=np.zeros(n, bool))


def _polish(mod: _Model, idx, o, tol, ktol, thr, nmax):
    """Where a marched test (the `_test_march` dict o of the points idx, updated in place) reached
    a periodic state or drifts slowly towards one: that orbit, solved by full-period shooting
    from the test's last state (adapted, refined grids) and reported when it is stable."""
    j = np.flatnonzero(np.isin(o["state"], ("centred", "off-centre", "drifting")) & o["conv"])
    if j.size == 0:
        return
    p = _solve_points(mod, idx[j], o["y0"][j], o["TG"][j], o["NS"][j], "full", tol, ktol, nmax,
                      adapt=1)
    q = np.flatnonzero(p["conv"] & (p["mu"] <= thr))
    g = j[q]
    o["TG"] = _widen(o["TG"], p["TG"].shape[1])
    o["TG"][g] = 0.0
    o["TG"][g, :p["TG"].shape[1]] = p["TG"][q]
    for key in ("y0", "K", "dist", "res", "xdm", "kerr", "NS"):
        o[key][g] = p[key][q]
    o["notes"][g] = ""
    o["periodic"][g] = True
    o["state"][g] = np.where(np.abs(p["xdm"][q]) > 0.02 * mod.d.gap, "off-centre", "centred")


_RETRY_STEPS = 2048
_RETRY_MAXIT = 12  # Newton from a settled state converges in a few iterations when it does
_SETTLE_CYCLES = 10
_SETTLE_STEPS = 4096


def _settle(mod: _Model, idx, Y0, cycles, M, cap):
    """March `cycles` periods from Y0 on uniform grids of M steps per period; a point whose march
    fails (a contact the grid does not resolve) is marched again on twice the steps, up to cap.
    Returns the end states and ok per point."""
    y = np.array(Y0, float)
    ok = np.zeros(idx.size, bool)
    m = np.full(idx.size, int(M), np.int64)
    todo = np.arange(idx.size)
    while todo.size:
        TG, NS = _period_grids(mod.T[idx[todo]], m[todo])
        yT, _, _, good = mod.run(idx[todo], y[todo], TG, NS, sens=False,
                                 reps=np.full(todo.size, cycles))
        y[todo[good]] = yT[good]
        ok[todo[good]] = True
        todo = todo[~good]
        m[todo] *= 2
        todo = todo[m[todo] <= cap]
    return y, ok


def periodic_orbit(params: LPParams, freq, amp, *, steps_per_period=512, rtol=1e-9, ktol=1e-3,
                   max_steps=8192, test_cycles=1000, start=None):
    """Reported periodic orbit at each (freq[i], amp[i]) point (arrays of equal length).

    Returns a dict of per-point arrays: y0 (n, 4) state (P1, Qi, Qd, xd) at t = 0, K (complex),
    distortion, residual, offset, centred_unstable, converged, floquet_max, kerr (relative change
    of K* between the last two grids), steps (steps per period), notes; the grids TG (n, L),
    NS (n,) of the shot span, half (True: half a period, the centred orbit's; False: one period,
    a drifted orbit's); and the _Model.
    start : an OrbitPlan of the same points at nearby parameters (a calibration's previous
    step), or None: its centred states start the centred shooting (instead of the linearised
    solution) and its drifted states are tried first for the drifted orbits. The decisions are
    taken afresh; the result agrees with a cold start to the tolerances (a plate held in its
    cage may settle at another held position).
    """
    N = int(steps_per_period)
    if N < 16 or N % 4:
        raise InputError(f"steps_per_period = {N} must be a multiple of 4, >= 16")
    if not (np.isfinite(ktol) and 0 < ktol < 0.1):
        raise InputError(f"ktol = {ktol:g} must be in (0, 0.1)")
    mod = _Model(params, np.asarray(freq, float), np.asarray(amp, float))
    n = mod.f.size
    if start is not None and not (np.array_equal(start.frequency, mod.f)
                                  and np.array_equal(start.amplitude, mod.X)):
        raise ValueError("periodic_orbit: start must be an OrbitPlan of the same points")
    TGh, NSh = _uniform(0.5 * mod.T, N // 2)
    c = _centred(mod, np.ones(n, bool) if start is None else ~start.half, TGh, NSh, rtol, ktol,
                 max_steps)
    warm = None
    if start is not None:  # warm start from a nearby solution of the same points (an OrbitPlan)
        warm = np.where(start.half[:, None], np.nan, start.y0)
        h = np.flatnonzero(start.half)
        if h.size:  # its centred orbits: from its state, on its grids coarsened (no re-gridding)
            TGw, NSw = _coarsen(start.TG[h], start.NS[h], N // 2)
            cw = _solve_points(mod, h, start.y0[h], TGw, NSw, "half", rtol, ktol, max_steps, adapt=0)
            _merge(c, cw, h)
    # points that failed: start again from the state _SETTLE_CYCLES marched cycles reach from
    # the linearised solution (a plate slamming into its cage is far from linear), on finer
    # grids, up to _RETRY_STEPS per period (beyond, the marched test answers them)
    bad = np.flatnonzero(~c["conv"] & ~(c["kerr"] < np.inf))
    if bad.size:
        ym, okm = _settle(mod, bad, mod.guess[bad], _SETTLE_CYCLES, _SETTLE_STEPS, 4 * max_steps)
        ystart = np.where(okm[:, None], ym, mod.guess[bad])
    Nr = N
    while bad.size and 2 * Nr <= min(max_steps, _RETRY_STEPS):
        Nr *= 2
        TGb, NSb = _uniform(0.5 * mod.T[bad], Nr // 2)
        _merge(c, _solve_points(mod, bad, ystart, TGb, NSb, "half", rtol, ktol, max_steps,
                                maxit=_RETRY_MAXIT, reguess=False), bad)
        left = ~c["conv"][bad] & ~(c["kerr"][bad] < np.inf)
        bad, ystart = bad[left], ystart[left]
    thr = 10.0 ** (1.0 / test_cycles)
    if mod.d is not None:
        _confirm(mod, c, rtol, ktol, thr, 2 * max_steps)
        _recheck_boundary(mod, c, rtol, thr, 2 * max_steps)
    TG, NS = c["TG"], c["NS"]  # half-period grids; one period where the orbit drifted
    half = np.ones(n, bool)
    # unstable on the time scale of a test: a small offset grows more than tenfold in test_cycles
    unstable = c["conv"] & (c["mu"] > thr)
    y0, K, dist, res, xdm = c["y0"], c["K"], c["dist"], c["res"], c["xdm"]
    conv, mu, kerr, notes = c["conv"].copy(), c["mu"].copy(), c["kerr"], c["notes"]
    notes = np.array([("centred orbit: " + s) if s else "" for s in notes], dtype=object)
    state = np.where(conv, "centred", "").astype(object)
    periodic = conv.copy()  # the reported state is a periodic orbit solved by shooting
    # a complex pair of multipliers leaving the unit circle (Neimark-Sacker: a plate rattling
    # with a slow modulation) has no periodic orbit near it: such points go to the marched test
    torus = unstable & _complex_leading(c["S"], mod.ns)
    if mod.d is not None and (unstable & ~torus).any():
        ui = np.flatnonzero(unstable & ~torus)
        o, why = _drifted(mod, ui, y0[ui], 2 * NS[ui], rtol, ktol, max_steps, thr,
                          None if warm is None else warm[ui])
        conv[ui] = False
        state[ui] = ""
        good = o["conv"]
        for j in np.flatnonzero(~good):
            notes[ui[j]] = f"centred orbit unstable (multiplier {mu[ui[j]]:.6g}); {why[j]}"
        # no stable off-centre orbit, and the full-period shooting on a uniform grid returned to
        # the centred orbit and found it stable: its instability was a grid artifact
        back = ~good & o["centred"]
        unstable[ui[back]] = False
        conv[ui[back]] = True
        mu[ui[back]] = o["mu_c"][back]
        notes[ui[back]] = ""
        g = ui[good]
        y0[g], K[g], dist[g], res[g], xdm[g] = (o["y0"][good], o["K"][good], o["dist"][good],
                                                o["res"][good], o["xdm"][good])
        mu[g], kerr[g], conv[g] = o["mu"][good], o["kerr"][good], True
        state[g], state[ui[back]] = "off-centre", "centred"
        periodic[g] = periodic[ui[back]] = True
        periodic[ui[~good & ~back]] = False
        TG = _widen(TG, o["TG"].shape[1])
        TG[g] = 0.0
        TG[g, :o["TG"].shape[1]] = o["TG"][good]
        NS[g] = o["NS"][good]
        half[g] = False
    # no stable periodic orbit found (or no centred one at all): the state the test reaches, by
    # marching it (from the linearised solution where no centred orbit converged)
    ui = np.flatnonzero(state == "") if mod.d is not None else np.zeros(0, np.int64)
    if ui.size:
        ys = np.where(c["conv"][ui, None] | unstable[ui, None], c["y0"][ui], mod.guess[ui])
        o = _test_march(mod, ui, ys, 2 * c["NS"][ui], ktol, test_cycles, 2 * max_steps)
        _polish(mod, ui, o, rtol, ktol, thr, max_steps)
        y0[ui], K[ui], dist[ui], res[ui], xdm[ui] = o["y0"], o["K"], o["dist"], o["res"], o["xdm"]
        mu[ui], kerr[ui], conv[ui], state[ui], notes[ui] = (np.nan, o["kerr"], o["conv"],
                                                            o["state"], o["notes"])
        periodic[ui] = o["periodic"]
        TG = _widen(TG, o["TG"].shape[1])
        TG[ui] = 0.0
        TG[ui, :o["TG"].shape[1]] = o["TG"]
        NS[ui] = o["NS"]
        half[ui] = False
    state[state == ""] = "centred"  # no decoupler: the only state there is (converged says more)
    offset = xdm / mod.d.gap if mod.d is not None else np.full(n, np.nan)
    return dict(y0=y0, K=K, distortion=dist, residual=res, offset=offset,
                centred_unstable=unstable, converged=conv, floquet_max=mu, kerr=kerr,
                steps=np.where(half, 2 * NS, NS), notes=notes, TG=TG, NS=NS, half=half,
                state=state, periodic=periodic, model=mod)


@dataclass(frozen=True)
class OrbitPlan:
    """The periodic orbits of `periodic_orbit` at some parameters, held for re-solving nearby.

    Per point: frequency [Hz], amplitude [m], half (True: centred orbit, half-period shooting;
    False: drifted orbit, full period), TG (n, L) and NS (n,) the time grid of the shot span
    (half or full period), y0 (n, 4) the orbit's state at t = 0, and P (n, 4, 4) the
    pseudo-inverse of the scaled shooting Jacobian there (see `resolve_orbits`).
    """

    frequency: np.ndarray
    amplitude: np.ndarray
    half: np.ndarray
    TG: np.ndarray
    NS: np.ndarray
    y0: np.ndarray
    P: np.ndarray


def _pinv_scaled(S, sc, sgn):
    """pinv of the scaled shooting Jacobian D^-1 (S + sgn I) D, D = diag(sc), per point."""
    ns = sc.shape[1]
    A = S[:, :ns, :ns] + sgn * np.eye(ns)
    out = np.zeros((S.shape[0], 4, 4))
    fin = np.all(np.isfinite(A), axis=(1, 2))
    if fin.any():
        D = sc[fin]
        out[fin, :ns, :ns] = np.linalg.pinv(A[fin] * D[:, None, :] / D[:, :, None], rcond=1e-10)
    return out


def plan_orbits(params: LPParams, freq, amp, **kw) -> tuple[dict, OrbitPlan]:
    """`periodic_orbit(params, freq, amp, **kw)` and the OrbitPlan of its reported orbits."""
    o = periodic_orbit(params, freq, amp, **kw)
    mod = o["model"]
    half, TG, NS = o["half"].copy(), o["TG"].copy(), o["NS"].copy()
    P = np.zeros((mod.f.size, 4, 4))
    for h in (True, False):
        sel = np.flatnonzero(half == h)
        if sel.size:
            _, S, _, _ = mod.run(sel, o["y0"][sel], TG[sel], NS[sel])
            P[sel] = _pinv_scaled(S, mod.sc[sel, :mod.ns], 1.0 if h else -1.0)
    return o, OrbitPlan(mod.f.copy(), mod.X.copy(), half, TG, NS, o["y0"].copy(), P)


def resolve_orbits(params: LPParams, plan: OrbitPlan, *, rtol: float = 1e-9, maxit: int = 12,
                   near: bool = False) -> tuple[np.ndarray, np.ndarray, OrbitPlan]:
    """K* [N/m] of the held orbits of `plan` at nearby `params`: no decision is re-taken.

    Each point is solved by Newton shooting on its held grid and branch (centred or drifted),
    from the held state, as a chord method: the steps use the held Jacobian P (marches without
    sensitivities, about half the cost), and a point whose residual does not fall at least
    tenfold per step is marched once more with sensitivities to refresh its P. Converged: scaled
    residual < rtol, as in `sweep`. The result is smooth in the parameters to that tolerance.
    Points the chord does not bring to tolerance in `maxit` marches get the damped Newton of
    `sweep` from their held state (2 maxit / 3 iterations at most, one at least: a point that
    needs more is usually one a least-squares trial step took too far, and its step is refused
    anyway); they report the K* of their last iterate.
    near=True (parameters a finite-difference step away): one march from the held state, one
    chord step, and K* from a march at the stepped state, whose error is of second order in the
    parameter step (the plan is returned unchanged); a point whose step is not small (> 0.05
    scaled) or whose march fails is solved as above. Returns (K, converged, the plan at params: solved states and
    refreshed P; unconverged points keep their held state and report the K* of their last
    iterate, nan if that march failed).
    """
    mod = _Model(params, plan.frequency, plan.amplitude)
    n, ns = mod.f.size, mod.ns
    K = np.full(n, np.nan + 0j)
    conv = np.zeros(n, bool)
    y0, P = plan.y0.copy(), plan.P.copy()
    sc = mod.sc[:, :ns]
    sgn = np.where(plan.half, 1.0, -1.0)
    gap = mod.d.gap if mod.d is not None else np.inf
    if near:
        every = np.arange(n)
        y, _, _, ok = mod.run(every, y0, plan.TG, plan.NS, sens=False)
        G = y + sgn[:, None] * y0
        d = sc * np.einsum("nij,nj->ni", P[:, :ns, :ns], -G[:, :ns] / sc)
        small = ok & np.all(np.isfinite(d), axis=1) & (np.max(np.abs(d) / sc, axis=1) < 0.05)
        y1 = y0.copy()
        y1[small, :ns] += d[small]
        _, _, Fk, ok = mod.run(every, y1, plan.TG, plan.NS, sens=False, spec=True)
        small &= ok
        for half in (True, False):
            j = np.flatnonzero(small & (plan.half == half))
            if j.size:
                K[j] = _kstar(Fk[j], half)[0]
        rest = np.flatnonzero(~small)
        if rest.size:
            sub = OrbitPlan(**{f.name: getattr(plan, f.name)[rest] for f in fields(plan)})
            K[rest], small[rest], _ = resolve_orbits(params, sub, rtol=rtol, maxit=maxit)
        return K, small, plan
    # centred and drifted points together (one kernel call per kind of march, shared by threads)
    act = np.arange(n)
    Y = y0.copy()
    rprev = np.full(n, np.inf)
    fresh = np.zeros(n, bool)  # march with sensitivities (refresh P) next time
    for _ in range(maxit):
        if act.size == 0:
            break
        G = np.empty((act.size, 4))
        Fk = np.empty((act.size, 2, _NHARM + 2))
        ok = np.empty(act.size, bool)
        for sens in (False, True):
            j = np.flatnonzero(fresh == sens)
            if j.size:
                g = act[j]
                yT, S, Fk[j], ok[j] = mod.run(g, Y[j], plan.TG[g], plan.NS[g], sens=sens, spec=True)
                G[j] = yT + sgn[g, None] * Y[j]
                if sens:
                    P[g] = _pinv_scaled(S, sc[g], sgn[g, None, None])
        r = np.max(np.abs(G[:, :ns]) / sc[act], axis=1)
        r[~(ok & np.isfinite(r))] = np.inf
        done = r < rtol
        for half in (True, False):
            j = np.flatnonzero(done & (plan.half[act] == half))
            if j.size:
                g = act[j]
                K[g] = _kstar(Fk[j], half)[0]
                conv[g], y0[g] = True, Y[j]
        slow = ~done & ~fresh & ~(r < 0.1 * rprev)  # chord too slow: refresh P at this state
        step = ~done & ~slow & np.isfinite(r)
        d = np.zeros((act.size, 4))
        if step.any():
            D = sc[act[step]]
            d[step, :ns] = D * np.einsum("nij,nj->ni", P[act[step], :ns, :ns], -G[step, :ns] / D)
            if ns == 4:
                d[:, :] *= np.minimum(1.0, 0.25 * gap / np.maximum(np.abs(d[:, 3]), 1e-300))[:, None]
        keep = step | (slow & np.isfinite(r))
        Y = (Y + d)[keep]
        rprev = np.where(slow, np.inf, r)[keep]
        fresh = slow[keep]
        act = act[keep]
    for half in (True, False):
        bad = np.flatnonzero((plan.half == half) & ~conv)
        if bad.size:  # the chord stalled (a large parameter step): damped Newton from the held state
            mode = "half" if half else "full"
            y, S, _, c, (Kb, _, _) = _newton(mod, bad, y0[bad], plan.TG[bad], plan.NS[bad], mode, rtol,
                                             maxit=max(1, (2 * maxit) // 3))
            K[bad], conv[bad] = Kb, c
            y0[bad[c]] = y[c]
            P[bad[c]] = _pinv_scaled(S[c], sc[bad[c]], sgn[bad[c], None, None])
    return K, conv, OrbitPlan(plan.frequency, plan.amplitude, plan.half, plan.TG, plan.NS, y0, P)


def _check_amplitude(amplitudes_m) -> np.ndarray:
    return _check_positive(amplitudes_m, "amplitude", "m (peak of x)")


def sweep(params: LPParams, frequencies_hz, amplitudes_m, *, linear: bool = False,
          rtol: float = 1e-9, steps_per_period: int = 512, ktol: float = 1e-3,
          max_steps: int = 8192, test_cycles: float = 1000.0) -> SweepResult:
    """Dynamic stiffness of the LP model over frequencies x amplitudes (x = X sin(wt), X peak).

    linear=False: the nonlinear periodic steady state a long test settles to (module docstring):
    the centred orbit if it is Floquet-stable, else the drifted stable one.
    linear=True: the linearised model (Ri2, Rd2 and the contact dropped, plate free) by its
    closed form (`closed_form_stiffness(force_linear=True)`).
    rtol : periodicity tolerance, max over states of |y(T) - y(0)| / scale (scale = the state's
    linearised amplitude, the plate's capped at gap). steps_per_period : initial SDIRK2 steps per
    period (doubled per point until K* changes by less than ktol, relative, up to max_steps).
    Results are flat arrays in amplitude-major order; points that fail are reported with
    converged False and a warning naming them (their numbers are the last iterate's, or nan).
    """
    validate_params(params)
    f = _check_frequency(frequencies_hz)
    a = _check_amplitude(amplitudes_m)
    if not (np.isfinite(rtol) and 0 < rtol < 1e-2):
        raise InputError(f"rtol = {rtol:g} must be in (0, 0.01)")
    F = np.tile(f, a.size)
    A = np.repeat(a, f.size)
    nanv = np.full(F.size, np.nan)
    if linear:
        K = closed_form_stiffness(params, F, force_linear=True)
        plate = nanv if params.decoupler is None else np.zeros(F.size)
        return SweepResult(F, A, K.real, K.imag, np.abs(K), np.degrees(np.angle(K)),
                           np.zeros(F.size), np.zeros(F.size), plate,
                           np.zeros(F.size, bool), np.ones(F.size, bool),
                           np.full(F.size, "centred", dtype=object),
                           method="closed form of the linearised model (Ri2, Rd2, contact dropped)",
                           P1_min=-np.abs(_linear_phasors(params, 2 * np.pi * F)[0] * A),
                           decoupler_contact=plate)
    if int(max_steps) < int(steps_per_period):
        raise InputError(f"max_steps = {max_steps} must be >= steps_per_period = {steps_per_period}")
    o = periodic_orbit(params, F, A, steps_per_period=steps_per_period, rtol=rtol, ktol=ktol,
                       max_steps=max_steps, test_cycles=test_cycles)
    K = o["K"]
    warns = []
    for i in np.flatnonzero(~o["converged"]):
        why = o["notes"][i] or f"periodicity residual {o['residual'][i]:.3g}"
        warns.append(f"not converged at {F[i]:g} Hz, {A[i] * 1e3:g} mm: {why}")
    marched = o["converged"] & ~o["periodic"] & (params.decoupler is not None)
    for what, j in (("drifting", marched & (o["state"] == "drifting")),
                    ("non-periodic", marched & (o["state"] == "non-periodic")),
                    ("approaching a periodic state that no shooting converged to",
                     marched & np.isin(o["state"], ("centred", "off-centre")))):
        j = np.flatnonzero(j)
        if j.size:
            warns.append(f"{j.size} points {what} (the reading of a {test_cycles:g}-cycle test is "
                         "reported): " + ", ".join(f"{F[i]:.4g} Hz at {A[i] * 1e3:g} mm" for i in j[:6])
                         + (f" and {j.size - 6} more" if j.size > 6 else ""))
    method = (f"periodic steady state by Newton shooting (centred: half period; drifted: "
              f"multi-start full period), SDIRK2 L-stable on error-adapted grids, "
              f"{steps_per_period}..{max_steps} steps/period (doubled until K* changes < {ktol:g}), "
              f"rtol {rtol:g}")
    P1_min, contact = orbit_extremes(o["model"], o["y0"], o["TG"], o["NS"], o["half"])
    return SweepResult(F, A, K.real, K.imag, np.abs(K), np.degrees(np.arctan2(K.imag, K.real)),
                       o["distortion"], o["residual"], o["offset"], o["centred_unstable"],
                       o["converged"], o["state"], method=method, warnings=tuple(warns),
                       floquet_max=o["floquet_max"], steps=o["steps"], k_change=o["kerr"],
                       P1_min=P1_min, decoupler_contact=contact)


_EXTREMES_BATCH = 64  # points recorded at a time (their states on up to 2 x 8192 nodes each)


def orbit_extremes(mod: _Model, Y0, TG, NS, half) -> tuple[np.ndarray, np.ndarray]:
    """Per point: the lowest P1 over a period [Pa, gauge] and the fraction of the period with
    |xd| >= gap (nan without a decoupler), from one march from Y0 (n, 4) over the grid TG, NS (a
    period, or half of one where half is True), its states recorded. A centred orbit's half period
    stands for the whole: y(t + T/2) = -y(t), so its P1 minimum is min(P1, -P1) over the half.
    The time at the stop is integrated with |xd| - gap linear within each step."""
    n = mod.f.size
    p1_min, contact = np.full(n, np.nan), np.full(n, np.nan)
    for b in range(0, n, _EXTREMES_BATCH):
        i = np.arange(b, min(n, b + _EXTREMES_BATCH))
        ns = np.asarray(NS[i], np.int64)
        tg = np.ascontiguousarray(TG[i, :int(ns.max()) + 1])
        REC, _, its = _k.record(mod.par, mod.X[i], mod.w[i], mod.Br[i], np.ascontiguousarray(Y0[i]),
                                mod.sc[i], tg, ns, _STAGE_TOL)
        on = np.arange(tg.shape[1])[None, :] <= ns[:, None]
        P1 = REC[:, :, 0]
        lo = np.where(on, P1, np.inf).min(axis=1)
        hi = np.where(on, P1, -np.inf).max(axis=1)
        p1_min[i] = np.where(half[i], np.minimum(lo, -hi), lo)
        if mod.d is not None:
            u = np.abs(REC[:, :, 3]) - mod.d.gap  # > 0: beyond the gap
            ua, ub, h = u[:, :-1], u[:, 1:], np.diff(tg, axis=1) * on[:, 1:]
            with np.errstate(invalid="ignore", divide="ignore"):
                part = np.where((ua > 0) == (ub > 0), (ua > 0) * 1.0,
                                np.where(ua > 0, ua, ub) / np.abs(ua - ub))
            contact[i] = np.sum(h * part, axis=1) / (tg[np.arange(i.size), ns] - tg[:, 0])
        bad = its < 0
        p1_min[i[bad]], contact[i[bad]] = np.nan, np.nan
    return p1_min, contact


def simulate(params: LPParams, frequency_hz: float, amplitude_m: float, cycles: int = 3,
             points_per_cycle: int = 512) -> History:
    """Time histories of the periodic steady state `sweep` reports, over `cycles` periods.

    The samples are the integrator's grid points: `points_per_cycle` is the initial step count
    (refined as in `sweep`), and the grid is adapted to the orbit, so t is not evenly spaced
    where the plate meets its cage.
    """
    validate_params(params)
    f = _check_frequency(frequency_hz)
    a = _check_amplitude(amplitude_m)
    if f.size != 1 or a.size != 1:
        raise InputError("simulate: one frequency and one amplitude")
    if int(cycles) != cycles or cycles < 1:
        raise InputError(f"cycles = {cycles} must be a positive integer")
    o = periodic_orbit(params, f, a, steps_per_period=points_per_cycle)
    mod = o["model"]
    TG, NS = o["TG"], o["NS"]
    if o["half"][0]:
        TG, NS = _full_grid(TG, NS, mod.T)
    m = int(NS[0])
    T = mod.T[0]
    t1 = TG[0, :m + 1]
    t = np.concatenate([t1[:-1] + k * T for k in range(int(cycles))] + [[cycles * T]])
    TGc = np.ascontiguousarray(t[None, :])
    REC, Fv, its = _k.record(mod.par, mod.X, mod.w, mod.Br, np.ascontiguousarray(o["y0"]),
                             mod.sc, TGc, np.array([t.size - 1], dtype=np.int64), _STAGE_TOL)
    rec, Fv = REC[0], Fv[0]
    p = params
    x = a[0] * np.sin(mod.w[0] * t)
    P1 = rec[:, 0]
    P2 = (p.Ap * x - p.C1 * P1) / p.C2
    conv = bool(o["converged"][0]) and its[0] >= 0
    warns = () if conv else (f"not converged at {f[0]:g} Hz, {a[0] * 1e3:g} mm: "
                             f"{o['notes'][0] or 'periodicity residual %.3g' % o['residual'][0]}",)
    return History(t, x, Fv, P1, P2, rec[:, 1], rec[:, 2], rec[:, 3],
                   float(f[0]), float(a[0]), K=complex(o["K"][0]), residual=float(o["residual"][0]),
                   decoupler_offset=float(o["offset"][0]),
                   centred_unstable=bool(o["centred_unstable"][0]),
                   converged=conv, state=str(o["state"][0]), warnings=warns)
