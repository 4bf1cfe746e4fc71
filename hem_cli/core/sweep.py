"""Periodic steady state of the nonlinear LP model, vectorised over (frequency, amplitude) points.

Method (all points marched together as numpy arrays, one row per point):

* State y = (P1, Qi, Qd, xd) [Pa, m^3/s, m^3/s, m] (just (P1, Qi) without a decoupler); P2 is
  eliminated with the conserved invariant C1 P1 + C2 P2 - Ap x = 0, i.e. the mean gauge pressure
  level is set to zero. (The periodic problem leaves that level free: keeping P2 would make the
  shooting Jacobian singular.)
* Time marching: a fixed-step, L-stable, stiffly accurate 2-stage SDIRK scheme of order 2
  (Alexander 1977, gamma = 1 - 1/sqrt 2) with full Newton on each stage. L-stability matters: the
  contact (gamma ~ 10, E ~ 1e10) has time constants of microseconds, which an A-stable but not
  L-stable scheme (trapezoidal rule) turns into undamped ringing. The same step Jacobians carry the
  sensitivity d y(t) / d y(0), so each march also yields the monodromy matrix.
* Centred orbit: the model is odd-symmetric (x -> -x maps solutions to solutions), so the centred
  periodic solution obeys y(t + T/2) = -y(t); it is found by Newton shooting on the half period,
  G(y0) = Phi_{T/2}(y0) + y0 = 0, Jacobian S_{T/2} + I. This equation fixes xd's level (mean zero)
  even when nothing else does (E = 0).
* Stability: the full-period monodromy of the centred orbit is M = S_{T/2}^2 (by the symmetry);
  its eigenvalues are the Floquet multipliers. Multipliers above 1 + 1e-6 in modulus: the centred
  orbit is unstable (the plate drifts to one side over many cycles).
* Stable orbit when the centred one is unstable: the drift is a slow motion of xd's mean along the
  near-neutral direction. With the plate's initial position xd0 held fixed, the fast states
  (P1, Qi, Qd) are made periodic by Newton; the remaining drift per cycle D(xd0) = xd(T) - xd0 is a
  1-D function whose sign change (from the centred orbit outwards along the unstable direction) is
  bracketed on a grid of offsets and then located by full-period Newton on all four states,
  Phi_T(y0) - y0 = 0. The result is checked to be a stable orbit (all multipliers < 1) that is not
  the centred one. By the symmetry, the two sides give the same K*; the positive-offset side is
  reported.
* K* = F1 / X1 from the first Fourier coefficients over the whole steady period (rectangle rule
  on the equispaced periodic samples = trapezoidal rule); Kd = |K*|, loss angle = atan2(Im, Re)
  [deg]; distortion = sqrt(sum_{k=2}^{K} |F_k|^2) / |F_1| with K up to 20 harmonics (or fewer when
  the grid has fewer).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hem_cli.core.lp_model import (
    LPParams,
    _check_frequency,
    closed_form_stiffness,
    validate_params,
)
from hem_cli.errors import InputError

__all__ = ["SweepResult", "History", "sweep", "simulate", "periodic_orbit"]

_G = 1.0 - np.sqrt(0.5)  # SDIRK2 gamma


@dataclass(frozen=True)
class SweepResult:
    """Dynamic stiffness over a (frequency x amplitude) grid; flat arrays, amplitude-major order.

    frequency : [Hz]   amplitude : [m], peak of x = X sin(wt)
    K_storage, K_loss : Re K*, Im K* [N/m]   K_dyn : |K*| [N/m]   loss_angle : atan2 [deg]
    distortion : sqrt(sum_{k>=2} |F_k|^2) / |F_1| [-] (harmonics up to 20)
    residual : scaled periodicity residual of the reported orbit [-]
    decoupler_offset : mean(xd) / gap of the reported orbit [-] (nan without a decoupler)
    centred_unstable : True where the centred (symmetric) orbit has a Floquet multiplier > 1
    converged : False where the periodic orbit was not found to tolerance (see warnings)
    method : description   warnings : tuple of messages, one per problem point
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
    method: str
    warnings: tuple[str, ...] = ()
    floquet_max: np.ndarray | None = None  # largest |multiplier| of the reported orbit


@dataclass(frozen=True)
class History:
    """Time histories over the steady cycles of one periodic orbit (x = X sin(wt)).

    t [s], x [m], F [N], P1, P2 [Pa], Qi, Qd [m^3/s], xd [m] (Qd, xd zero without decoupler);
    frequency [Hz], amplitude [m]; plus the orbit's K* (complex, N/m), residual, offset, converged.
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
    warnings: tuple[str, ...] = field(default=())


class _Points:
    """Vectorised model over n points: the state is a tuple of (n,) arrays; see module docstring."""

    def __init__(self, params: LPParams, freq: np.ndarray, amp: np.ndarray, N: int):
        p = params
        self.p = p
        self.d = p.decoupler
        self.ns = 2 if self.d is None else 4
        self.f = freq
        self.X = amp
        self.w = 2 * np.pi * freq
        self.T = 1.0 / freq
        self.N = N
        self.h = self.T / N
        self.Br = p.Br if p.loss_factor is None else p.loss_factor * p.Kr / self.w
        self.a = 1.0 + p.C1 / p.C2
        if self.d is not None:
            d = self.d
            self.spring = d.contact == "spring"
            self.gam = float(d.gamma)
            self.has_contact = d.E > 0
        # linearised phasors (per unit X) give the initial guess and the component scales
        K, ph = _linear_phasors(p, self.w)
        self.phasor = [ph[i] * amp for i in range(self.ns)]
        scale = [np.abs(z) for z in self.phasor]
        if self.d is not None:
            scale[3] = np.minimum(scale[3], self.d.gap)
            scale[2] = np.maximum(scale[2], 1e-3 * scale[1])
        self.scale = np.array(scale)

    def take(self, idx):
        """Sub-problem on the points idx (same N)."""
        sub = object.__new__(_Points)
        sub.__dict__.update(self.__dict__)
        for k in ("f", "X", "w", "T", "h"):
            sub.__dict__[k] = self.__dict__[k][idx]
        if np.ndim(self.Br):
            sub.Br = self.Br[idx]
        sub.phasor = [z[idx] for z in self.phasor]
        sub.scale = self.scale[:, idx]
        return sub

    # --- right-hand side and its Jacobian ------------------------------------------------------
    def rhs_jac(self, t, Y, jac=True):
        p = self.p
        x = self.X * np.sin(self.w * t)
        xdot = self.X * self.w * np.cos(self.w * t)
        P1, Qi = Y[0], Y[1]
        dP = self.a * P1 - p.Ap * x / p.C2
        aQi = np.abs(Qi)
        if self.d is None:
            f = (
                (p.Ap * xdot - Qi) / p.C1,
                (dP - (p.Ri1 + p.Ri2 * aQi) * Qi) / p.Ii,
            )
            J = ((p.Ri1 + 2 * p.Ri2 * aQi) / p.Ii,) if jac else None
            return f, J
        d = self.d
        Qd, xd = Y[2], Y[3]
        aQd = np.abs(Qd)
        if self.has_contact:
            u = np.abs(xd) / d.gap
            ug1 = u ** (self.gam - 1.0)
            if self.spring:
                Pc = d.E * ug1 * (xd / d.gap)
                Rinf = 0.0
                dc = d.E * self.gam * ug1 / d.gap  # dPc/dxd
            else:
                Rinf = d.E * ug1 * u
                Pc = 0.0
                dc = d.E * self.gam * ug1 * np.sign(xd) / d.gap * Qd  # d(Rinf Qd)/dxd
        else:
            Rinf = Pc = dc = 0.0
        f = (
            (p.Ap * xdot - Qi - Qd) / p.C1,
            (dP - (p.Ri1 + p.Ri2 * aQi) * Qi) / p.Ii,
            (dP - (d.Rd1 + d.Rd2 * aQd + Rinf) * Qd - Pc) / d.Id,
            Qd / d.Ad,
        )
        if not jac:
            return f, None
        J = (
            (p.Ri1 + 2 * p.Ri2 * aQi) / p.Ii,
            (d.Rd1 + 2 * d.Rd2 * aQd + Rinf) / d.Id,
            dc / d.Id + 0.0 * xd,
        )
        return f, J

    def solve(self, c, J, r):
        """Solve (I - c Jac) d = r exactly (the Jacobian's sparsity eliminated by hand)."""
        p = self.p
        ca = c * self.a
        if self.d is None:
            g2 = J[0]
            D2 = 1.0 + c * g2
            d0 = (r[0] - (c / p.C1) * r[1] / D2) / (1.0 + (c / p.C1) * (ca / p.Ii) / D2)
            d1 = (r[1] + (ca / p.Ii) * d0) / D2
            return (d0, d1)
        d = self.d
        g2, g3, g4 = J
        D2 = 1.0 + c * g2
        D3 = 1.0 + c * g3 + c * c * g4 / d.Ad
        r2p = r[2] - c * g4 * r[3]
        cC = c / p.C1
        d0 = (r[0] - cC * (r[1] / D2 + r2p / D3)) / (
            1.0 + cC * (ca / p.Ii / D2 + ca / d.Id / D3)
        )
        d1 = (r[1] + (ca / p.Ii) * d0) / D2
        d2 = (r2p + (ca / d.Id) * d0) / D3
        d3 = r[3] + (c / d.Ad) * d2
        return (d0, d1, d2, d3)

    def stage(self, t, B, c, Y, tol=1e-11, maxit=20):
        """Newton solve of Y = B + c f(t, Y); returns Y, f(Y), Jacobian at Y, ok-mask."""
        sc = self.scale
        for _ in range(maxit):
            f, J = self.rhs_jac(t, Y)
            r = tuple(B[i] + c * f[i] - Y[i] for i in range(self.ns))
            dY = self.solve(c, J, r)
            Y = tuple(Y[i] + dY[i] for i in range(self.ns))
            f = tuple(f[i] + (dY[i] - r[i]) / c for i in range(self.ns))  # linearised f(Y)
            err = max(np.max(np.abs(dY[i]) / sc[i]) for i in range(self.ns))
            if not err > tol:  # also stops on nan
                break
        ok = np.ones(Y[0].shape, bool)
        for i in range(self.ns):
            ok &= np.abs(dY[i]) <= 1e3 * tol * sc[i]
        return Y, f, J, ok

    def march(self, y0, t0, nsteps, sens=True, record=False):
        """SDIRK2 march of nsteps steps of h from t0 (arrays). Returns y, S (ns, ns, n), rec, ok."""
        ns = self.ns
        h = self.h
        c = _G * h
        y = tuple(y0[i] for i in range(ns))
        n = y[0].shape[0]
        S = np.broadcast_to(np.eye(ns)[:, :, None], (ns, ns, n)).copy() if sens else None
        rec = np.empty((nsteps + 1, ns, n)) if record else None
        if record:
            rec[0] = y
        fy, _ = self.rhs_jac(t0, y, jac=False)
        ok = np.ones(n, bool)
        k = (1.0 - _G) / _G
        for step in range(nsteps):
            t = t0 + step * h
            Y1g = tuple(y[i] + c * fy[i] for i in range(ns))
            Y1, f1, J1, ok1 = self.stage(t + c, y, c, Y1g)
            B2 = tuple(y[i] + k * (Y1[i] - y[i]) for i in range(ns))
            Y2g = tuple(y[i] + (Y1[i] - y[i]) / _G for i in range(ns))
            Y2, f2, J2, ok2 = self.stage(t + h, B2, c, Y2g)
            ok &= ok1 & ok2
            if sens:
                S1 = np.array(self.solve(c, J1, S))
                S = np.array(self.solve(c, J2, S + k * (S1 - S)))
            y, fy = Y2, f2
            if record:
                rec[step + 1] = y
        return y, S, rec, ok


def _linear_phasors(p: LPParams, w):
    """Linearised model (Ri2, Rd2, contact dropped, plate free): K* and state phasors per unit X.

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
    return None, ph


def _bsolve(A, b):
    """Batched solve: A (ns, ns, n), b (ns, n) -> (ns, n)."""
    A = np.moveaxis(A, 2, 0)
    return np.linalg.solve(A, np.moveaxis(b, 1, 0)[..., None])[..., 0].T


def _centred(pts: _Points, y0, tol=1e-9, maxit=25):
    """Half-period Newton shooting for the symmetric orbit y(t + T/2) = -y(t).

    Returns y0 (ns, n), J = S_{T/2} (ns, ns, n), residual (n,), converged (n,), iterations.
    Points are dropped from the iteration as they converge.
    """
    ns, n = pts.ns, pts.X.shape[0]
    y0 = np.array(y0, dtype=float)
    J = np.zeros((ns, ns, n))
    res = np.full(n, np.inf)
    conv = np.zeros(n, bool)
    active = np.arange(n)
    I = np.eye(ns)[:, :, None]
    sc = pts.scale
    it = 0
    for it in range(1, maxit + 1):
        sub = pts.take(active)
        yT, S, _, ok = sub.march(y0[:, active], 0.0 * sub.X, pts.N // 2)
        G = np.array(yT) + y0[:, active]
        r = np.max(np.abs(G) / sc[:, active], axis=0)
        r[~ok] = np.inf
        res[active] = r
        J[:, :, active] = S
        done = r < tol
        conv[active[done]] = True
        step = _bsolve(S + I, -G)
        # damp: limit the plate step to half a gap (the contact law is steep)
        if pts.d is not None:
            lim = 0.5 * pts.d.gap
            fac = np.minimum(1.0, lim / np.maximum(np.abs(step[3]), 1e-300))
            step = step * fac
        keep = ~done & np.all(np.isfinite(step), axis=0)
        y0[:, active[keep]] += step[:, keep]
        active = active[keep]
        if active.size == 0:
            break
    return y0, J, res, conv, it


def _full(pts: _Points, y0, tol=1e-9, maxit=25, fix_xd=False):
    """Full-period Newton shooting Phi_T(y0) = y0.

    fix_xd: the plate's initial position y0[3] is held and only (P1, Qi, Qd) are made periodic;
    then `drift` = xd(T) - xd(0) [m] is returned too (else the xd residual).
    Returns y0, M (monodromy), residual, converged, drift.
    """
    ns, n = pts.ns, pts.X.shape[0]
    m = ns - 1 if fix_xd else ns
    y0 = np.array(y0, dtype=float)
    Mon = np.zeros((ns, ns, n))
    res = np.full(n, np.inf)
    drift = np.full(n, np.nan)
    conv = np.zeros(n, bool)
    active = np.arange(n)
    I = np.eye(m)[:, :, None]
    sc = pts.scale
    for it in range(1, maxit + 1):
        sub = pts.take(active)
        yT, S, _, ok = sub.march(y0[:, active], 0.0 * sub.X, pts.N)
        G = np.array(yT) - y0[:, active]
        r = np.max(np.abs(G[:m]) / sc[:m, active], axis=0)
        r[~ok] = np.inf
        res[active] = r
        Mon[:, :, active] = S
        drift[active] = G[ns - 1]
        done = r < tol
        conv[active[done]] = True
        step = _bsolve(S[:m, :m] - I, -G[:m])
        if pts.d is not None and not fix_xd:
            lim = 0.25 * pts.d.gap
            fac = np.minimum(1.0, lim / np.maximum(np.abs(step[3]), 1e-300))
            step = step * fac
        keep = ~done & np.all(np.isfinite(step), axis=0)
        y0[:m, active[keep]] += step[:, keep]
        active = active[keep]
        if active.size == 0:
            break
    return y0, Mon, res, conv, drift


_UNSTABLE = 1.0 + 1e-6  # Floquet multiplier modulus above which an orbit counts as unstable


def _drifted(pts: _Points, yc, tol):
    """Drifted stable orbit: bracket and locate on a coarse grid (N/4 steps), polish on pts."""
    N = pts.N
    Nc = max(64, (N // 4) // 2 * 2)
    if Nc >= N:
        return _drifted_at(pts, yc, tol)
    coarse = object.__new__(_Points)
    coarse.__dict__.update(pts.__dict__)
    coarse.N, coarse.h = Nc, pts.T / Nc
    ycc, _, _, _, _ = _centred(coarse, yc, tol=tol)
    y1, M1, r1, c1, note = _drifted_at(coarse, ycc, 1e-7)
    ns, n = pts.ns, pts.X.shape[0]
    yout = np.array(yc, float)
    Mon = np.zeros((ns, ns, n))
    res = np.full(n, np.inf)
    conv = np.zeros(n, bool)
    idx = np.flatnonzero(c1)
    if idx.size:
        sub = pts.take(idx)
        y, M, r, c, _ = _full(sub, y1[:, idx], tol=tol, maxit=12)
        moved = np.abs(y[3] - y1[3, idx]) / pts.d.gap
        good = c & (moved < 0.1)
        gi = idx[good]
        yout[:, gi], Mon[:, :, gi], res[gi], conv[gi] = y[:, good], M[:, :, good], r[good], True
    rest = np.flatnonzero(~conv)
    if rest.size:  # fall back to the bracket search on the fine grid
        y2, M2, r2, c2, n2 = _drifted_at(pts.take(rest), yc[:, rest], tol)
        yout[:, rest], Mon[:, :, rest], res[rest], conv[rest] = y2, M2, r2, c2
        note[rest] = n2
    return yout, Mon, res, conv, note


def _drifted_at(pts: _Points, yc, tol):
    """Stable off-centre orbit reached by the drift from the centred orbit yc (ns, n).

    Scans the drift per cycle D(m) = xd(T) - xd(0) with the plate started at yc_xd + m gap
    (fast states periodic), m = 0.1, 0.2, ..., 2.5, until D changes sign (first stable zero
    outwards: where a long run coming from the centre stops), refines the bracket by two
    regula-falsi steps and polishes by full-period Newton on all states.
    Returns y0, monodromy, residual, converged, note (per point, '' when fine).
    """
    ns, n = pts.ns, pts.X.shape[0]
    gap = pts.d.gap
    grid = np.round(np.arange(1, 26) * 0.1, 10)
    lo = np.zeros(n)
    Dlo = np.zeros(n)
    hi = np.full(n, np.nan)
    Dhi = np.full(n, np.nan)
    ylo = np.array(yc, float)
    yhi = np.array(yc, float)
    note = np.array([""] * n, dtype=object)
    active = np.arange(n)
    for m in grid:
        if active.size == 0:
            break
        sub = pts.take(active)
        y = ylo[:, active].copy()
        y[3] = yc[3, active] + m * gap
        y, _, res, conv, D = _full(sub, y, tol=1e-7, maxit=25, fix_xd=True)
        neg = conv & (D < 0)
        pos = conv & (D >= 0)
        i_neg, i_pos = active[neg], active[pos]
        hi[i_neg], Dhi[i_neg], yhi[:, i_neg] = m, D[neg], y[:, neg]
        lo[i_pos], Dlo[i_pos], ylo[:, i_pos] = m, D[pos], y[:, pos]
        bad = ~conv
        note[active[bad]] = f"fast states not periodic with the plate at +{m:g} gap"
        active = active[pos]
    note[active] = "no drift reversal found up to 2.5 gap"
    ok = np.isfinite(hi)
    idx = np.flatnonzero(ok)
    yout = np.array(yc, float)
    Mon = np.zeros((ns, ns, n))
    res = np.full(n, np.inf)
    conv = np.zeros(n, bool)
    if idx.size == 0:
        return yout, Mon, res, conv, note
    sub = pts.take(idx)
    a, b, Da, Db = lo[idx], hi[idx], Dlo[idx], Dhi[idx]
    ya, yb = ylo[:, idx], yhi[:, idx]
    c = np.zeros(idx.size, bool)
    M = np.zeros((ns, ns, idx.size))
    r = np.full(idx.size, np.inf)
    y = ya.copy()
    for _ in range(30):  # regula falsi (Illinois) on D(m) until the drift per cycle vanishes
        m = (a * Db - b * Da) / (Db - Da)
        w = (m - a) / (b - a)
        y = ya + w * (yb - ya)
        y[3] = yc[3, idx] + m * gap
        y, M, r, cf, D = _full(sub, y, tol=tol, maxit=25, fix_xd=True)
        r = np.maximum(r, np.abs(D) / sub.scale[3])
        c = cf & (r < tol)
        if np.all(c | ~cf):
            break
        right = cf & (D < 0)
        left = cf & ~right
        b = np.where(right, m, b); Db = np.where(right, D, np.where(left, Db / 2, Db))
        yb = np.where(right, y, yb)
        a = np.where(left, m, a); Da = np.where(left, D, np.where(right, Da / 2, Da))
        ya = np.where(left, y, ya)
    good = c
    note[idx[~c]] = "drift bracket refinement did not converge"
    yout[:, idx] = y
    Mon[:, :, idx] = M
    res[idx] = r
    conv[idx] = good
    return yout, Mon, res, conv, note


def _spectrum(pts: _Points, y0, nharm=20):
    """March one period from y0 recording; returns K*, distortion, mean xd, records, ok."""
    N = pts.N
    yT, _, rec, ok = pts.march(y0, 0.0 * pts.X, N, sens=False, record=True)
    t = np.arange(N)[:, None] * pts.h
    F, x, P1, P2 = _force_rec(pts, t, rec[:-1])
    Fk = np.fft.rfft(F, axis=0) / N
    Xk = np.fft.rfft(x, axis=0) / N
    K = Fk[1] / Xk[1]
    K = np.conj(K) if False else K
    kmax = min(nharm, Fk.shape[0] - 1)
    dist = np.sqrt(np.sum(np.abs(Fk[2:kmax + 1]) ** 2, axis=0)) / np.abs(Fk[1])
    xdm = rec[:-1, 3].mean(axis=0) if pts.d is not None else np.full(pts.X.shape, np.nan)
    return K, dist, xdm, rec, ok


def _force_rec(pts: _Points, t, rec):
    """F, x, P1, P2 over recorded states rec (steps, ns, n) at times t (steps, n)."""
    p = pts.p
    x = pts.X * np.sin(pts.w * t)
    xdot = pts.X * pts.w * np.cos(pts.w * t)
    P1 = rec[:, 0]
    P2 = (p.Ap * x - p.C1 * P1) / p.C2
    F = p.Kr * x + pts.Br * xdot + p.Ap * P1
    d = pts.d
    if d is not None:
        Qd, xd = rec[:, 2], rec[:, 3]
        Ffree = (p.Kr * x + pts.Br * xdot + (p.Ap - d.Ad) * (P1 - P2) + p.Ap * P2
                 + d.Ad * (d.Rd1 + d.Rd2 * np.abs(Qd)) * Qd)
        F = np.where(np.abs(xd) < d.gap, Ffree, F)
    return F, x, P1, P2


def periodic_orbit(params: LPParams, freq, amp, *, steps_per_period=512, rtol=1e-9):
    """Reported periodic orbit at each (freq[i], amp[i]) point (arrays of equal length).

    Returns dict with y0 (ns, n) initial state at t = 0, K (complex), distortion, residual,
    offset, centred_unstable, converged, floquet_max, notes, and the _Points object.
    """
    N = int(steps_per_period)
    if N < 16 or N % 2:
        raise InputError(f"steps_per_period = {N} must be an even integer >= 16")
    pts = _Points(params, freq, amp, N)
    n = freq.shape[0]
    y0 = np.array([z.imag for z in pts.phasor])
    if pts.d is not None:
        y0[3] = np.clip(y0[3], -0.9 * pts.d.gap, 0.9 * pts.d.gap)
    yc, J, res, conv, _ = _centred(pts, y0, tol=rtol)
    Mc = np.einsum("ijn,jkn->nik", J, J)
    mu = np.abs(np.linalg.eigvals(Mc)).max(axis=1)
    unstable = conv & (mu > _UNSTABLE)
    notes = np.array([""] * n, dtype=object)
    notes[~conv] = "centred orbit: half-period Newton shooting did not converge"
    y = yc.copy()
    floq = mu.copy()
    if pts.d is not None and np.any(unstable):
        idx = np.flatnonzero(unstable)
        yd, Md, rd, cd, nd = _drifted(pts.take(idx), yc[:, idx], rtol)
        mud = np.abs(np.linalg.eigvals(np.moveaxis(Md, 2, 0))).max(axis=1)
        good = cd & (mud <= _UNSTABLE)
        y[:, idx[good]] = yd[:, good]
        res[idx[good]] = rd[good]
        floq[idx[good]] = mud[good]
        for j in np.flatnonzero(~good):
            why = nd[j] or f"drifted orbit has Floquet multiplier {mud[j]:.6g}"
            notes[idx[j]] = f"centred orbit unstable (multiplier {mu[idx[j]]:.6g}); {why}"
        conv[idx[~good]] = False
    K, dist, xdm, rec, ok = _spectrum(pts, y)
    conv &= ok
    offset = xdm / pts.d.gap if pts.d is not None else xdm
    return dict(y0=y, K=K, distortion=dist, residual=res, offset=offset,
                centred_unstable=unstable, converged=conv, floquet_max=floq, notes=notes,
                points=pts, record=rec)


def _check_amplitude(amplitudes_m) -> np.ndarray:
    a = np.atleast_1d(np.asarray(amplitudes_m, dtype=float))
    if a.ndim != 1 or a.size == 0:
        raise InputError("amplitude: need a non-empty 1-D array of amplitudes [m] (peak)")
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        bad = a[~(np.isfinite(a) & (a > 0))][0]
        raise InputError(f"amplitude {bad:g} m must be positive and finite (peak of x)")
    return a


def sweep(params: LPParams, frequencies_hz, amplitudes_m, *, linear: bool = False,
          rtol: float = 1e-9, steps_per_period: int = 512) -> SweepResult:
    """Dynamic stiffness of the LP model over frequencies x amplitudes (x = X sin(wt), X peak).

    linear=False: the nonlinear periodic steady state (see module docstring), the state a long
    test settles to: the centred orbit if it is Floquet-stable, else the drifted stable one.
    linear=True: the linearised model (Ri2, Rd2 and the contact dropped, plate free) by its
    closed form (`closed_form_stiffness(force_linear=True)`).
    rtol : periodicity tolerance, max over states of |y(T) - y(0)| / scale (scale = the state's
    linearised amplitude, the plate's capped at gap). steps_per_period : SDIRK2 steps per period
    (512 gives < 0.1 % in Kd on the example mount; see tests and benchmark).
    Results are flat arrays in amplitude-major order.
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
        return SweepResult(F, A, K.real, K.imag, np.abs(K), np.degrees(np.angle(K)),
                           np.zeros(F.size), np.zeros(F.size),
                           nanv if params.decoupler is None else np.zeros(F.size),
                           np.zeros(F.size, bool), np.ones(F.size, bool),
                           method="closed form of the linearised model (Ri2, Rd2, contact dropped)")
    o = periodic_orbit(params, F, A, steps_per_period=steps_per_period, rtol=rtol)
    K = o["K"]
    warns = []
    for i in np.flatnonzero(~o["converged"]):
        warns.append(f"not converged at {F[i]:g} Hz, {A[i] * 1e3:g} mm: {o['notes'][i] or 'periodicity residual ' + format(o['residual'][i], '.3g')}")
    method = (f"periodic steady state by Newton shooting (centred: half period; drifted: "
              f"bracketed drift zero + full period), SDIRK2 L-stable, {steps_per_period} steps/period, "
              f"rtol {rtol:g}")
    return SweepResult(F, A, K.real, K.imag, np.abs(K), np.degrees(np.arctan2(K.imag, K.real)),
                       o["distortion"], o["residual"], o["offset"], o["centred_unstable"],
                       o["converged"], method=method, warnings=tuple(warns),
                       floquet_max=o["floquet_max"])


def simulate(params: LPParams, frequency_hz: float, amplitude_m: float, cycles: int = 3,
             points_per_cycle: int = 512) -> History:
    """Time histories of the periodic steady state (the one `sweep` reports) over `cycles` periods."""
    validate_params(params)
    f = _check_frequency(frequency_hz)
    a = _check_amplitude(amplitude_m)
    if f.size != 1 or a.size != 1:
        raise InputError("simulate: one frequency and one amplitude")
    if int(cycles) != cycles or cycles < 1:
        raise InputError(f"cycles = {cycles} must be a positive integer")
    o = periodic_orbit(params, f, a, steps_per_period=points_per_cycle)
    pts = o["points"]
    N = pts.N * int(cycles)
    _, _, rec, _ = pts.march(o["y0"], 0.0 * pts.X, N, sens=False, record=True)
    t = np.arange(N + 1)[:, None] * pts.h
    Fv, x, P1, P2 = _force_rec(pts, t, rec)
    z = np.zeros(N + 1)
    Qd = rec[:, 2, 0] if pts.d is not None else z
    xd = rec[:, 3, 0] if pts.d is not None else z
    warns = tuple(f"not converged: {o['notes'][0]}" for _ in [0] if not o["converged"][0])
    return History(t[:, 0], x[:, 0], Fv[:, 0], P1[:, 0], P2[:, 0], rec[:, 1, 0], Qd, xd,
                   float(f[0]), float(a[0]), K=complex(o["K"][0]), residual=float(o["residual"][0]),
                   decoupler_offset=float(o["offset"][0]),
                   centred_unstable=bool(o["centred_unstable"][0]),
                   converged=bool(o["converged"][0]), warnings=warns)
