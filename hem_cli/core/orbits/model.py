"""The points of an orbit solve in the packed form the kernels take, with the linearised model's
states as the first guess of every shooting."""

from __future__ import annotations

import numpy as np

from hem_cli.core.lp_model import LPParams, linear_phasors, rubber_stiffness
from hem_cli.core.orbits import kernels as _k
from hem_cli.core.wall import chain_stiffness
from hem_cli.core.orbits import parallel

NHARM = 20
STAGE_TOL = 1e-12
ADAPTIVE_STAGE_TOL = 1e-3  # the error-controlled march's stage Newton tolerance / its error tolerance


class OrbitModel:
    """The points (f_i, X_i) of one parameter set, in the packed form the kernels take; or the
    points of several sets with the same structure, stacked (`stack`: a study's batch of
    variants, solved as one).

    Per point: f, X, w, T, Kr, Br, guess, sc; gap (the decoupler's gap [m], nan without one);
    stop_period (2 pi sqrt(Id Ad gap / E) [s], the plate's period on a stop; nan for the other
    laws); line, the sweep line the point belongs to (same parameter set and sweep, same
    amplitude: the continuation in frequency runs along a line). par: the packed parameters,
    (NPAR + 2 NW,) for one set, one row a point for stacked sets (`kpar`). p, d: the (first) set's
    parameters and decoupler (the structure, contact law, that all the stacked sets share).
    ny : the length of the state (`kernels.n_states`: the layout in `kernels.layout`), ns the
    shot states (the first ns), live the indices of those that evolve (`kernels.live_states`).
    """

    def __init__(self, params: LPParams, freq: np.ndarray, amp: np.ndarray):
        p = params
        d = p.decoupler
        self.p, self.d = p, d
        self.f = np.ascontiguousarray(freq, dtype=float)
        self.X = np.ascontiguousarray(amp, dtype=float)
        self.w = 2 * np.pi * self.f
        self.T = 1.0 / self.f
        # the rubber per point, its periodic steady state: K'(w) x + (K''(w) / w) dx/dt (viscous:
        # Kr, Br; a loss factor eta: Br = eta Kr / w; a chain: exact, see lp_model)
        Kw = rubber_stiffness(p, self.w) * np.ones(self.f.shape)
        self.Kr = np.ascontiguousarray(Kw.real, dtype=float)
        self.Br = np.ascontiguousarray(Kw.imag / self.w, dtype=float)
        if d is None:
            dec = [1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0]
        else:
            law = {"resistance": _k.RESISTANCE, "spring": _k.SPRING, "stop": _k.STOP}[d.contact]
            dec = [d.Id, d.Rd1, d.Rd2, d.Ad, d.gap, d.E, d.gamma, law, 1.0]
        self.par = _k.pack(p.Kr, p.Ap, p.C1, p.C2, p.Ii, p.Ri1, p.Ri2, *dec, cavitation=p.cavitation, wall=p.wall)
        self.ny, self.ns, self.live = _k.n_states(self.par), _k.shot_states(self.par), _k.live_states(self.par)
        ph = linear_phasors(p, self.w)
        n = self.f.size
        self.guess = np.zeros((n, self.ny))
        sc = np.ones((n, self.ny))
        for i, z in enumerate(ph):
            self.guess[:, i] = (z * self.X).imag
            sc[:, i] = np.abs(z * self.X)
        k, itau = _k.wall_branches(p.wall)
        if k.size:  # the branch pressures' phasors, sigma_j = k_j jw tau_j / (1 + jw tau_j) V_w, V_w = P1 / K_w*;
            # their scale P1's: they add to P1, and a branch far from its own frequency is tiny (measured
            # on its own amplitude its tolerances would fall below P1's rounding)
            Vw = ph[0] * self.X / chain_stiffness(p.C1, p.wall, self.w)
            for j in range(k.size):
                z = 1j * self.w / itau[j]
                self.guess[:, _k.Y_WALL + j] = (k[j] * z / (1.0 + z) * Vw).imag
                sc[:, _k.Y_WALL + j] = sc[:, 0]
        if d is not None:
            sc[:, 3] = np.minimum(sc[:, 3], d.gap)
            sc[:, 2] = np.maximum(sc[:, 2], 1e-3 * sc[:, 1])
            self.guess[:, 3] = np.clip(self.guess[:, 3], -0.9 * d.gap, 0.9 * d.gap)
        self.sc = np.ascontiguousarray(sc)
        self.gap = np.full(n, np.nan if d is None else d.gap)
        stop = d is not None and d.contact == "stop" and d.E > 0
        self.stop_period = np.full(n, 2 * np.pi * np.sqrt(d.Id * d.Ad * d.gap / d.E) if stop else np.nan)
        self.line = np.unique(self.X, return_inverse=True)[1].astype(np.int64).reshape(-1)

    @classmethod
    def stack(cls, models) -> "OrbitModel":
        """One model of the points of `models` (their order kept), each model's sweep lines its
        own. The models must share their structure: decoupler or none, its contact law, no
        cavitation model (ValueError otherwise)."""
        models = list(models)
        first = models[0]
        key = (first.ns, first.ny, None if first.d is None else first.d.contact)
        for m in models:
            if (m.ns, m.ny, None if m.d is None else m.d.contact) != key or m.p.cavitation is not None:
                raise ValueError("OrbitModel.stack: the models differ in structure (decoupler, contact law, "
                                 "wall branches) or carry a cavitation model")
        out = cls.__new__(cls)
        out.p, out.d, out.ns, out.ny, out.live = first.p, first.d, first.ns, first.ny, first.live
        for name in ("f", "X", "w", "T", "Kr", "Br", "guess", "sc", "gap", "stop_period"):
            setattr(out, name, np.ascontiguousarray(np.concatenate([getattr(m, name) for m in models])))
        out.par = np.ascontiguousarray(np.concatenate([np.broadcast_to(m.par, (m.f.size, m.par.shape[-1]))
                                                       for m in models]))
        offsets = np.cumsum([0] + [int(m.line.max()) + 1 if m.line.size else 0 for m in models])
        out.line = np.concatenate([m.line + o for m, o in zip(models, offsets)]).astype(np.int64)
        return out

    def kpar(self, idx):
        """The packed parameters of the points idx, as the kernels take them."""
        return self.par if self.par.ndim == 1 else self.par[idx]

    def run(self, idx, Y0, TG, NS, sens=True, spec=False, nharm=NHARM, reps=None):
        """March the points idx over their grids (TG, NS rows for idx; reps times in a row, see
        `parallel.march`): yT, S, Fk, ok."""
        yT, S, Fk, its = parallel.march(self.kpar(idx), self.X[idx], self.w[idx], self.Kr[idx], self.Br[idx],
                                  np.ascontiguousarray(Y0), self.sc[idx],
                                  np.ascontiguousarray(TG), np.ascontiguousarray(NS, dtype=np.int64),
                                  sens, spec, nharm, STAGE_TOL, reps)
        ok = (its >= 0) & np.all(np.isfinite(yT), axis=1)
        return yT, S, Fk, ok

    def run_adaptive(self, idx, Y0, cycles, rtol, h0, nharm=NHARM):
        """March the points idx `cycles` periods from Y0 with local error control (see
        `parallel.march_adaptive`; h0 the first step of each cycle, per point): yT, Fk, steps,
        ok."""
        yT, Fk, steps = parallel.march_adaptive(self.kpar(idx), self.X[idx], self.w[idx], self.Kr[idx],
                                          self.Br[idx], self.T[idx],
                                          np.ascontiguousarray(Y0, dtype=float),
                                          self.sc[idx], cycles, rtol, h0, nharm, ADAPTIVE_STAGE_TOL)
        ok = (steps >= 0) & np.all(np.isfinite(yT), axis=1)
        return yT, Fk, steps, ok

    def adaptive_grids(self, idx, Y0, rtol, h0, cap):
        """The grids of one period that the error-controlled march from Y0 takes (see
        `run_adaptive`), of at most cap steps: TG (n, L), NS (n,), ok."""
        yT, _, steps, TG, NS = parallel.march_adaptive(self.kpar(idx), self.X[idx], self.w[idx], self.Kr[idx],
                                                 self.Br[idx], self.T[idx],
                                                 np.ascontiguousarray(Y0, dtype=float),
                                                 self.sc[idx], np.ones(idx.size, np.int64), rtol,
                                                 h0, 1, ADAPTIVE_STAGE_TOL, grid=int(cap))
        ok = (steps >= 0) & np.all(np.isfinite(yT), axis=1)
        L = int(NS[ok].max()) + 1 if ok.any() else 2
        return np.ascontiguousarray(TG[:, :L]), np.where(ok, NS, 1), ok
