"""The mass's periodic steady state per frequency (`core.engine.forced_sweep` describes the
method): Newton shooting on the compiled march of `orbits.forced`, grid doubling, Floquet
multipliers, and the marched test where the centred orbit is unstable or not found."""

from __future__ import annotations

import numpy as np

from hem_cli.core.lp_model import linear_phasors, rubber_stiffness
from hem_cli.core.orbits import kernels as _k
from hem_cli.core.orbits.forced import NZ, march
from hem_cli.core.orbits.model import NHARM, STAGE_TOL
from hem_cli.core.orbits.options import OrbitOptions
from hem_cli.core.orbits.states import OFF_CENTRE_OFFSET, State, plain_states

# the forced sweep's defaults: uniform grids from 256 steps per period, marched tests of up to 300 cycles
FORCED_OPTIONS = OrbitOptions(steps_per_period=256, test_cycles=300)
THRESHOLD = OrbitOptions().threshold  # the sweep's stability threshold: an offset grows tenfold over 1000 cycles
MEASURED = 20  # cycles a marched test is read over, after SETTLE
SETTLE = 30
NEAR = 0.1  # an orbit whose scaled periodicity residual is below NEAR * ktol is read (Newton stalls
# there on the cycle map of a stop the uniform grid does not resolve, which is not smooth)
_NO = np.zeros((0, NZ))
_NOF = np.zeros(0)


class _Point:
    """One frequency's fixed data: packed parameters, rubber, scales, the linear guess."""

    def __init__(self, params, engine, f: float):
        p = params
        d = p.decoupler
        self.f = f
        self.w = 2 * np.pi * f
        self.T = 1.0 / f
        Kw = complex(rubber_stiffness(p, self.w))
        self.Kr, self.Br = Kw.real, Kw.imag / self.w
        if d is None:
            dec = [1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0]
        else:
            law = {"resistance": _k.RESISTANCE, "spring": _k.SPRING, "stop": _k.STOP}[d.contact]
            dec = [d.Id, d.Rd1, d.Rd2, d.Ad, d.gap, d.E, d.gamma, law, 1.0]
        self.par = _k.pack(p.Kr, p.Ap, p.C1, p.C2, p.Ii, p.Ri1, p.Ri2, *dec)
        self.m, self.F0 = engine.mass, engine.force
        self.gap = None if d is None else d.gap
        from hem_cli.core.lp_model import closed_form_stiffness

        K = complex(closed_form_stiffness(p, [f], force_linear=True)[0])
        X = self.F0 / (K - self.m * self.w ** 2)
        ph = [X, 1j * self.w * X] + [z * X for z in linear_phasors(p, np.array([self.w]))]
        if d is None:
            ph += [0j, 0j]
        ph = np.array([complex(np.ravel(z)[0]) for z in ph])
        self.guess = ph.imag.copy()
        sc = np.abs(ph)
        sc[sc == 0] = 1.0
        if d is not None:
            sc[5] = min(sc[5], d.gap)
            sc[4] = max(sc[4], 1e-3 * sc[3])
            self.guess[5] = np.clip(self.guess[5], -0.9 * d.gap, 0.9 * d.gap)
        self.sc = sc

    def run(self, z0, t0, n_steps, h, sens=True, rec=_NO, frec=_NOF):
        return march(self.par, self.m, self.F0, self.Kr, self.Br, self.w, np.ascontiguousarray(z0, float),
                     float(t0), float(h), int(n_steps), self.sc, sens, STAGE_TOL, rec, frec)


def _shoot(pt: _Point, z0, N: int, rtol: float, maxit: int = 40, half: bool = True):
    """Newton with N steps per period on G(z0) = Phi_{T/2}(z0) + z0 (half: the centred orbit),
    else on Phi_T(z0) - z0: (z0, S of the span, residual, ok)."""
    z = np.array(z0, float)
    h = pt.T / N
    sc = pt.sc
    n, sg = (N // 2, 1.0) if half else (N, -1.0)
    ok, zT, S = pt.run(z, 0.0, n, h)
    if not ok:
        return z, None, np.inf, False
    G = (zT + sg * z) / sc
    r = np.max(np.abs(G))
    for _ in range(maxit):
        if r < rtol:
            return z, S, r, True
        A = (S + sg * np.eye(NZ)) * sc[None, :] / sc[:, None]
        if not np.all(np.isfinite(A)):
            break
        d = -(np.linalg.pinv(A, 1e-10) @ G) * sc
        if pt.gap is not None and abs(d[5]) > 0.25 * pt.gap:
            d *= 0.25 * pt.gap / abs(d[5])
        lam = 1.0
        for _ in range(8):
            zn = z + lam * d
            okn, zTn, Sn = pt.run(zn, 0.0, n, h)
            if okn:
                Gn = (zTn + sg * zn) / sc
                rn = np.max(np.abs(Gn))
                if rn < r or rn < rtol:
                    break
            lam *= 0.5
        else:
            break
        z, S, G, r = zn, Sn, Gn, rn
    return z, S, r, bool(r < rtol)


def _reading(pt: _Point, rec, frec, cycles: int, N: int):
    """(T, X, K, x_peak, distortion, offset, contact, P1_min) from the recorded states and forces
    over `cycles` whole periods of N uniform steps (the nodes' mean; periodic trapezoid rule)."""
    n = cycles * N
    t = np.arange(n) * (pt.T / N)
    e = np.exp(-1j * pt.w * t)
    x, F = rec[:n, 0], frec[:n]
    X1 = 2j * np.mean(x * e)
    F1 = 2j * np.mean(F * e)
    k = np.arange(2, NHARM + 1)
    Fk = 2 * np.abs(np.exp(-1j * np.outer(k, pt.w * t)) @ F / n)
    dist = float(np.sqrt(np.sum(Fk ** 2)) / abs(F1)) if abs(F1) > 0 else np.nan
    if pt.gap is None:
        off = contact = np.nan
    else:
        xd = rec[:n, 5]
        off, contact = float(np.mean(xd) / pt.gap), float(np.mean(np.abs(xd) >= pt.gap))
    return (F1 / pt.F0, X1, F1 / X1, float(np.max(np.abs(rec[:n + 1, 0]))), dist, off, contact,
            float(np.min(rec[:n + 1, 2])))


def _record(pt: _Point, z0, N: int, cycles: int):
    rec = np.zeros((cycles * N + 1, NZ))
    frec = np.zeros(cycles * N + 1)
    ok, zT, _ = pt.run(z0, 0.0, cycles * N, pt.T / N, sens=False, rec=rec, frec=frec)
    return ok, zT, rec, frec


def _marched(pt: _Point, z0, N: int, cycles: int, near: float, ktol: float):
    """A marched test of up to `cycles` periods from z0 (the plate 0.01 gap off centre), read
    over MEASURED cycles at a time after SETTLE: cut short once two successive readings of T
    agree within ktol. (reading, state, residual, ok, the end state)."""
    z = np.array(z0, float)
    if pt.gap is not None:
        z[5] += 0.01 * pt.gap
    else:
        z[0] += 1e-3 * pt.sc[0]
    ok, z, _ = pt.run(z, 0.0, SETTLE * N, pt.T / N, sens=False)
    done, previous = SETTLE, None
    while ok:
        ok, zT, rec, frec = _record(pt, z, N, MEASURED)
        if not ok:
            break
        reading = _reading(pt, rec, frec, MEASURED, N)
        done += MEASURED
        z = zT
        settled = previous is not None and abs(reading[0] - previous) < ktol * abs(reading[0])
        if settled or done + MEASURED > cycles:
            break
        previous = reading[0]
    if not ok:
        return None, State.UNKNOWN, np.inf, False, z
    res = float(np.max(np.abs(rec[MEASURED * N] - rec[(MEASURED - 1) * N]) / pt.sc))
    state = State.NON_PERIODIC
    if res < near:
        state = _off_centre(pt, reading)
    elif pt.gap is not None:
        half = MEASURED // 2 * N
        drift = abs(np.mean(rec[half:MEASURED * N, 5]) - np.mean(rec[:half, 5])) / pt.gap
        if drift > 1e-3:
            state = State.DRIFTING
    return reading, state, res, True, z


def _polish(pt: _Point, z, N: int, rtol: float, near: float):
    """The stable periodic orbit near a marched test's end state z, by shooting on the half
    period (centred) and then on the full one: (z0, residual, |mu|max, reading, half) or None."""
    for half in (True, False):
        z0, S, r, ok = _shoot(pt, z, N, rtol, maxit=20, half=half)
        if not r < max(rtol, near):
            continue
        mu = float(np.max(np.abs(np.linalg.eigvals(S)))) ** (2 if half else 1)
        if mu <= THRESHOLD:
            _, _, rec, frec = _record(pt, z0, N, 1)
            return z0, r, mu, _reading(pt, rec, frec, 1, N), half
    return None


def _refine(pt: _Point, z, N: int, max_steps: int, rtol: float, near: float):
    """The centred orbit on the grid of 2N steps per period from the orbit z of N steps, else
    from where 10 cycles on that grid take z, else the same on 4N, 8N: (z, S, residual, steps) or
    None."""
    for M in (2 * N, 4 * N, 8 * N):
        if M > max_steps:
            return None
        z2, S2, r2, _ = _shoot(pt, z, M, rtol)
        if not r2 < near:
            okm, zm, _ = pt.run(z, 0.0, 10 * M, pt.T / M, sens=False)
            if okm:
                z2, S2, r2, _ = _shoot(pt, zm, M, rtol)
        if r2 < near:
            return z2, S2, r2, M
    return None


_READ = ("T", "X", "K", "x_peak", "distortion", "decoupler_offset", "decoupler_contact", "P1_min")  # _reading's


def _centred_orbit(pt: _Point, prev, steps: int, rtol: float, near: float):
    """The centred orbit on `steps` steps per period from the linear guess, else from the lower
    neighbour's orbit prev, else from the state 30 marched cycles reach: (z, S, residual) or None."""
    for z0 in [pt.guess] + ([] if prev is None else [prev]):
        z, S, r, _ = _shoot(pt, z0, steps, rtol)
        if r < near:
            return z, S, r
    okm, zm, _ = pt.run(pt.guess, 0.0, 30 * steps, pt.T / steps, sens=False)
    if okm:
        z, S, r, _ = _shoot(pt, zm, steps, rtol)
        if r < near:
            return z, S, r
    return None


def _refined_orbit(pt: _Point, got, N: int, opt: OrbitOptions, near: float):
    """The centred orbit got = (z, S, r) on N steps, refined (`_refine`) until T changes by less
    than ktol: (z, S, r, reading, steps, change), change inf where no finer grid carried it."""
    z, S, r = got
    _, _, rec, frec = _record(pt, z, N, 1)
    read = _reading(pt, rec, frec, 1, N)
    change = np.inf
    while N * 2 <= opt.max_steps:
        refined = _refine(pt, z, N, opt.max_steps, opt.rtol, near)
        if refined is None:
            break
        z2, S2, r2, N2 = refined
        _, _, rec, frec = _record(pt, z2, N2, 1)
        read2 = _reading(pt, rec, frec, 1, N2)
        change = abs(read2[0] - read[0]) / abs(read2[0])
        z, S, r, read, N = z2, S2, r2, read2, N2
        if change < opt.ktol:
            break
    return z, S, r, read, N, change


def _off_centre(pt: _Point, reading) -> str:
    return State.OFF_CENTRE if pt.gap is not None and abs(reading[5]) > OFF_CENTRE_OFFSET else State.CENTRED


def _solve_point(pt: _Point, prev, opt: OrbitOptions, row: dict, warns: list):
    """One frequency (`core.engine.forced_sweep`): its columns into row; returns the centred
    orbit's state for the next frequency's continuation, or prev where there is none."""
    near = max(opt.rtol, NEAR * opt.ktol)
    N = int(opt.steps_per_period)
    got = _centred_orbit(pt, prev, N, opt.rtol, near)
    note = f"no centred orbit converged at {pt.f:g} Hz; the reading of a marched test is reported"
    start = pt.guess
    if got is not None:
        z, S, r, read, N, change = _refined_orbit(pt, got, N, opt, near)
        row["floquet_max"] = mu = float(np.max(np.abs(np.linalg.eigvals(S))) ** 2)
        if mu <= THRESHOLD and change < np.inf:
            if change >= opt.ktol:
                warns.append(f"not converged at {pt.f:g} Hz: the transmissibility changed by {change:.2g} on the "
                             f"last grid doubling ({N} steps per period)")
            row.update(zip(_READ, read))
            row.update(residual=r, steps=N, state=State.CENTRED, converged=change < opt.ktol, z0=z)
            return z
        start, note = z, None
        if change == np.inf:  # the orbit did not carry over to finer grids: a marched test on one
            N = min(2 * N, opt.max_steps)
            note = (f"no centred orbit converged on the refined grids at {pt.f:g} Hz; the reading of a marched "
                    "test is reported")
    reading, st, r, ok, zm = _marched(pt, start, N, int(opt.test_cycles), near, opt.ktol)
    row.update(state=st, steps=N, residual=r, z0=zm)
    polished = _polish(pt, zm, N, opt.rtol, near) if ok and r < 1e-2 else None
    if polished is not None:  # the stable orbit the test approaches, solved from its end state
        zp, r, row["floquet_max"], reading, half = polished
        row.update(z0=zp, residual=r, state=_off_centre(pt, reading))
    elif note:
        warns.append(note)
    if ok:
        row.update(zip(_READ, reading))
        row["converged"] = True
    else:
        warns.append(f"not converged at {pt.f:g} Hz: the marched test failed")
    return prev


def solve_forced(params, engine, f, x_s: float, p_s: float, options: OrbitOptions = FORCED_OPTIONS):
    """`core.engine.forced_sweep` over the frequencies f (any order; solved in increasing order
    for the continuation), with the solver's options (FORCED_OPTIONS: 256 steps per period,
    marched tests of up to 300 cycles)."""
    from hem_cli.core.engine import ForcedSweep

    n = f.size
    cols = {k: np.full(n, np.nan, complex) for k in ("T", "X", "K")}
    cols.update({k: np.full(n, np.nan) for k in ("x_peak", "distortion", "residual", "decoupler_offset",
                                                  "decoupler_contact", "P1_min", "floquet_max")})
    cols.update(steps=np.zeros(n, np.int64), state=np.full(n, State.UNKNOWN, dtype=object),
                converged=np.zeros(n, bool), z0=np.zeros((n, NZ)))
    warns = []
    prev = None
    for i in np.argsort(f, kind="stable"):
        row = {}
        prev = _solve_point(_Point(params, engine, float(f[i])), prev, options, row, warns)
        for k, v in row.items():
            cols[k][i] = v
    state, conv = cols["state"], cols["converged"]
    cols["state"] = plain_states(state)
    test_cycles = int(options.test_cycles)
    marched = np.flatnonzero(conv & (state != State.CENTRED))
    if marched.size:
        warns.append(f"{marched.size} points {', '.join(sorted(set(cols['state'][marched])))} (the reading of a "
                     f"marched test of up to {test_cycles} cycles is reported): " + ", ".join(f"{f[i]:.4g} Hz" for i in marched[:6]))
    method = (f"periodic steady state of the mass on the mount by Newton shooting on the half period (centred "
              f"orbit), SDIRK2 L-stable on uniform grids of {int(options.steps_per_period)}..{int(options.max_steps)} "
              f"steps/period (doubled until T changes < {options.ktol:g}), rtol {options.rtol:g}; marched tests of "
              f"{test_cycles} cycles where it is unstable")
    return ForcedSweep(frequency=f, mass=engine.mass, force=engine.force, static_deflection=x_s, static_pressure=p_s,
                       method=method, warnings=tuple(warns), **cols)


def record_forced(params, engine, f: float, z0, N: int, cycles: int):
    """(t, z (L, 6), F) over `cycles` periods of N uniform steps from z0."""
    pt = _Point(params, engine, f)
    ok, _, rec, frec = _record(pt, z0, N, cycles)
    if not ok:
        from hem_cli.errors import NotTrustworthy

        raise NotTrustworthy(f"the march of the reported state at {f:g} Hz failed", where="simulate")
    t = np.arange(cycles * N + 1) * (pt.T / N)
    return t, rec, frec
