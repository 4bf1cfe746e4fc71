"""Newton shooting of periodic orbits on their grids, K* from the kernels' Fourier sums, Floquet
multipliers, and the per-point solve with re-gridding and step refinement (`solve_points`)."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from hem_cli.core.orbits import parallel
from hem_cli.core.orbits.grids import adapted_grids, coarsen, refine, widen
from hem_cli.core.orbits.model import NHARM, STAGE_TOL, OrbitModel
from hem_cli.core.orbits.records import Rows

_SPEC_FROM = 1e-3  # Newton computes K* on marches from a state whose residual is below this


def newton(mod: OrbitModel, idx, Y0, TG, NS, mode, tol, maxit=30, r0=None):
    """Newton shooting on the points idx over their grids, with a backtracking line search.

    mode "half": G = y(T/2) + y0 (centred symmetric orbit), Jacobian S + I;
    "full": G = y(T) - y0, Jacobian S - I. Converged: max_i |G_i| / scale_i < tol. The step is
    the least-squares (pseudo-inverse) one in scaled variables, since a plate held in its cage is
    a neutral direction (multiplier 1, S - I singular) that a plain solve amplifies; the plate's
    part capped at 0.25 gap; a step that does not reduce the residual is halved, up to four
    times. The harmonics are computed only on marches from a residual below _SPEC_FROM (else
    once more at the end). Compiled (`parallel.newton`): each point is iterated to the end by
    one thread, so the points do not wait for each other at every iteration.
    r0: the residual of Y0 where it is known (a state converged on these grids), else inf.
    Returns y0, S, residual, converged, (K*, distortion, mean xd) of the last accepted iterate
    (`kstar`; y0 is the next trial state where the iterations ran out).
    """
    r0 = np.full(idx.size, np.inf) if r0 is None else np.asarray(r0, float)
    Y, S, res, Fk, conv = parallel.newton(mod.kpar(idx), mod.X[idx], mod.w[idx], mod.Kr[idx], mod.Br[idx],
                                    np.ascontiguousarray(Y0, dtype=float), mod.sc[idx],
                                    np.ascontiguousarray(TG), np.ascontiguousarray(NS, dtype=np.int64),
                                    1.0 if mode == "half" else -1.0, mod.ns, tol, maxit,
                                    np.ascontiguousarray(r0), _SPEC_FROM, NHARM, STAGE_TOL)
    return Y, S, res, conv, kstar(Fk, mode == "half")


def floquet(S, half, ns):
    """Largest |Floquet multiplier|: monodromy S^2 for the half-period map of a centred orbit;
    ns: the first ns states, or the indices of the states (`OrbitModel.live`)."""
    M = S[:, :ns, :ns] if np.isscalar(ns) else S[:, np.asarray(ns)[:, None], np.asarray(ns)]
    if half:
        M = M @ M
    out = np.full(S.shape[0], np.inf)
    fin = np.all(np.isfinite(M), axis=(1, 2))
    if fin.any():
        out[fin] = np.abs(np.linalg.eigvals(M[fin])).max(axis=1)
    return out


def kstar(Fk, half):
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


@dataclass
class Solved(Rows):
    """Orbits of a set of points, one row per point, as the shooting steps fill them in:
    y0 (n, ny) the state at t = 0 (`OrbitModel.ny`), S (n, ny, ny) the shooting map's sensitivity, res the scaled
    periodicity residual, conv (converged, and K* converged in the step count), K (complex K*),
    dist (distortion), xdm (mean xd), mu (largest |Floquet multiplier|), TG (n, L), NS (n,) the
    grids of the shot span, kerr (relative change of K* between the last two grids) and notes
    (why a point failed, "" where it did not)."""

    y0: np.ndarray
    S: np.ndarray
    res: np.ndarray
    conv: np.ndarray
    K: np.ndarray
    dist: np.ndarray
    xdm: np.ndarray
    mu: np.ndarray
    TG: np.ndarray
    NS: np.ndarray
    kerr: np.ndarray
    notes: np.ndarray

    @classmethod
    def unsolved(cls, Y0, TG, NS) -> "Solved":
        """Points not solved (yet): unconverged, kerr 0 (so that nothing restarts them), for a
        caller to fill in with `merge`."""
        n = NS.size
        ny = np.shape(Y0)[1]
        return cls(y0=np.array(Y0, float), S=np.zeros((n, ny, ny)), res=np.full(n, np.inf),
                   conv=np.zeros(n, bool), K=np.full(n, np.nan + 0j), dist=np.full(n, np.nan),
                   xdm=np.full(n, np.nan), mu=np.full(n, np.nan), TG=TG.copy(), NS=NS.copy(),
                   kerr=np.zeros(n), notes=np.array([""] * n, dtype=object))

    def store(self, sel, TG, **values) -> None:
        """Put grids TG and per-point values of the points sel in (in place)."""
        self.TG = widen(self.TG, TG.shape[1])
        self.TG[sel] = 0.0
        self.TG[sel, :TG.shape[1]] = TG
        for key, v in values.items():
            getattr(self, key)[sel] = v

    def merge(self, other: "Solved", sel) -> None:
        """Put the orbits `other` of the points sel in (in place)."""
        self.store(sel, other.TG, **{f.name: getattr(other, f.name) for f in fields(self) if f.name != "TG"})


def solve_points(mod: OrbitModel, idx, Y0, TG, NS, mode, tol, ktol, nmax, adapt=2, r0=None,
                  first=None, maxit=30, reguess=True):
    """Periodic orbit on adapted grids, checked against half the steps, refined (steps doubled)
    until K* changes by < ktol.

    mode "half" (centred orbit, half-period grids) or "full". Returns the `Solved` orbits.
    r0: as in `newton`, for the first solve. first: that solve's result where the caller has
    it already (the `newton` tuple from Y0 on these grids). maxit: Newton iterations of the
    solves before the refinement; reguess: a point whose Newton fails on a re-gridded orbit is
    tried once more from the linearised solution.
    """
    n = idx.size
    full = mode == "full"
    Y0, S, res, conv, spec = first if first is not None else newton(mod, idx, Y0, TG, NS, mode,
                                                                     tol, maxit=maxit, r0=r0)
    for _ in range(adapt):
        # re-grid where the orbit is sharp, and where Newton failed (mostly an unresolved
        # contact); a converged smooth orbit keeps its grid and solution
        TGa, sharp = adapted_grids(mod, idx, Y0, TG, NS)
        j = np.flatnonzero(sharp | ~conv)
        if j.size == 0:
            break
        TG = TG.copy()
        TG[j] = TGa[j]
        y, s, r, c, sp = newton(mod, idx[j], Y0[j], TG[j], NS[j], mode, tol, maxit=maxit)
        retry = np.flatnonzero(~c & ~conv[j]) if reguess else np.zeros(0, np.int64)
        if retry.size:  # from the linear guess again
            q = j[retry]
            y2, s2, r2, c2, sp2 = newton(mod, idx[q], mod.guess[idx[q]], TG[q], NS[q], mode, tol)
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
        TGc, NSc = coarsen(TG[act], NS[act], NS[act] // 2)
        _, _, _, cc, (Kc, _, _) = newton(mod, idx[act], Y0[act], TGc, NSc, mode, tol, maxit=12)
        e = np.abs(K[act] - Kc) / np.abs(K[act])
        kerr[act] = np.where(cc & (e <= ktol), e, np.inf)
    act = np.flatnonzero(conv & ~(kerr <= ktol))
    while act.size:
        TG2, NS2 = refine(TG[act], NS[act])
        y, s, r, c, (K2, d2, x2) = newton(mod, idx[act], Y0[act], TG2, NS2, mode, tol, maxit=12)
        e = np.abs(K2 - K[act]) / np.abs(K2)
        kerr[act] = np.where(c, e, np.inf)
        Y0[act], S[act], res[act], conv[act] = y, s, r, c
        K[act], dist[act], xdm[act] = K2, d2, x2
        TG = widen(TG, TG2.shape[1])
        TG[act] = 0.0
        TG[act, :TG2.shape[1]] = TG2
        NS[act] = NS2
        per = NS2 * (1 if full else 2)
        more = c & (e > ktol) & (2 * per <= nmax)
        act = act[more]
    mu = floquet(S, not full, mod.live)
    notes[~conv] = "Newton shooting did not converge"
    acc = conv & (kerr <= ktol)
    notes[conv & ~acc] = [f"K* not converged in step count (change {e:.2g} at {m} steps/period)"
                          for e, m in zip(kerr[conv & ~acc], (NS * (1 if full else 2))[conv & ~acc])]
    return Solved(y0=Y0, S=S, res=res, conv=acc, K=K, dist=dist, xdm=xdm, mu=mu, TG=TG, NS=NS,
                  kerr=kerr, notes=notes)
