"""Linear state-space models of the mount at one amplitude, fitted to its complex stiffness.

The model maps the mount's motion to its force. K*(s) of the LP model grows like a spring plus a
damper at high frequency (Kr + s Br + ...: improper), so it is realised with two inputs, the
displacement x [m] and the velocity dx/dt [m/s], and one output, the force F [N]::

    dz/dt = A z + B [x, dx/dt]^T,    F = C z + D [x, dx/dt]^T,    B = [b, 0],  D = [d0, d1]
    K(s) = F(s)/X(s) = d0 + d1 s + c (sI - A)^-1 b = d0 + d1 s + sum_k r_k / (s - p_k)

with real A (a 2 x 2 block [[Re p, Im p], [-Im p, Re p]] per complex pair, the pole itself per
real pole), so the states z [N] have no physical meaning. A vehicle model that has only x feeds
dx/dt from its own differentiator (or from the body's velocity state).

Fit: vector fitting (Gustavsen & Semlyen, IEEE Trans. Power Delivery 14, 1999), implemented here on
numpy least squares: start poles in complex pairs spread logarithmically over the band, then
pole relocation by the zeros of the weighting function sigma(s) (10 iterations; poles that come
out unstable are reflected into the left half-plane), then the residues, d0 and d1 by linear
least squares at the final poles. Each equation is weighted by 1/|K*|, so the fit minimises the
relative error. Real arithmetic throughout (conjugate pairs stay exact conjugates). scipy's AAA
(`scipy.interpolate.AAA`) was tried first: it interpolates, needs no order guess, but its poles
came out unstable at every order on these data and it has no proportional (d1 s) term.

A rubber that is a Maxwell chain (`core.rubber`) is taken exactly, not fitted: its branches
k_j j w tau_j / (1 + j w tau_j) = k_j - (k_j / tau_j) / (s + 1/tau_j) are real poles -1/tau_j with
residues -k_j / tau_j and k_j added to d0, each a passive spring-damper in series; the vector fit
is of the rest (K* less the chain's branches: K_inf and the fluid, strictly proper plus a constant,
so without the d1 s term, whose negative values a free fit takes make the model active far above
the band), weighted by 1/|K*| of the whole, and the rule, stability and passivity are checked on
the whole model. A chamber wall chain (`core.wall`) is not additive in this way: its branches sit
in the fluid's impedance (1/C1 -> K_w*(s)), where they move the fluid's poles instead of adding
their own (the -1/tau_j cancel), so the wall is in the fitted part.

Order: the smallest number of states, from 1 up to MAX_ORDER, whose fit meets the error rule
(ERROR_RULE: |K_fit/K* - 1| <= 1 % and |angle(K_fit) - angle(K*)| <= 0.5 deg at every band point,
checked on the fitting points and on the points between them), is stable (every eigenvalue of A
in the open left half-plane) and passive. Passive: the mount dissipates, so the real part of its
velocity impedance K(jw)/(jw) is >= 0, i.e. Im K(jw) >= 0 at every w > 0; checked on a grid of
PASSIVITY_POINTS log-spaced frequencies from band/1000 to 1000 band, and d1 >= 0 (w -> infinity).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError, NotTrustworthy

__all__ = ["StateSpaceFit", "fit_state_space", "state_space_model", "largest_jump", "ERROR_RULE", "MAX_ORDER"]

ERROR_RULE = (0.01, 0.5)  # |K_fit / K - 1| and |angle difference| [deg], at every band point
MAX_ORDER = 24
ITERATIONS = 10
LAWSON = 30  # reweightings of the final residue fit
PASSIVITY_POINTS = 4000


@dataclass(frozen=True)
class StateSpaceFit:
    """A fitted linear model: dz/dt = A z + B u, F = C z + D u, u = (x [m], dx/dt [m/s]).

    A (n, n), B (n, 2), C (1, n), D (1, 2): SI, time in s. poles : (n,) complex [rad/s].
    amplitude : the excitation peak [m] the data were computed at (nan when fitted to given data).
    frequency, K : the data fitted [Hz], [N/m];  K_fit : the model there.
    kd_error : max |K_fit/K - 1|, phase_error : max |angle difference| [deg], each over the fitting
    and the check points;  min_loss_stiffness : min over the passivity grid of Im K(jw) / |K(jw)|
    [-] (>= 0: passive);  stable, passive : the checks;  method : how it was made.
    meets_rule : the error rule, stability and passivity all hold (else this is the best fit found:
    the one with the smallest excess over the rule among the stable and passive ones, if any);
    notes : why a rule was missed (a jump of K* between neighbouring frequencies, ...).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    poles: np.ndarray
    amplitude: float
    frequency: np.ndarray
    K: np.ndarray
    K_fit: np.ndarray
    kd_error: float
    phase_error: float
    min_loss_stiffness: float
    stable: bool
    passive: bool
    method: str
    meets_rule: bool = True
    notes: tuple[str, ...] = ()

    @property
    def order(self) -> int:
        return int(self.A.shape[0])

    def stiffness(self, frequency_hz) -> np.ndarray:
        """K(j 2 pi f) [N/m] of the model: D [1, jw] + C (jw I - A)^-1 B [1, jw]."""
        return _response(self.A, self.B, self.C, self.D, 2j * np.pi * np.asarray(frequency_hz, float))

    def to_control(self):
        """The model as a python-control `StateSpace` (inputs x, xdot; output F). Needs the
        `export` extra (`pip install 'hem-cli[export]'`)."""
        try:
            import control
        except ModuleNotFoundError:
            raise InputError("python-control is not installed", where="to_control",
                             hint="pip install 'hem-cli[export]'") from None
        return control.ss(self.A, self.B, self.C, self.D, inputs=["x", "xdot"], outputs=["F"],
                          states=[f"z{i + 1}" for i in range(self.order)])

    def to_document(self) -> dict:
        """Plain-Python description (JSON, .mat): matrices, units, the fit and its checks."""
        return {
            "A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(), "D": self.D.tolist(),
            "inputs": [{"name": "x", "unit": "m"}, {"name": "xdot", "unit": "m/s"}],
            "outputs": [{"name": "F", "unit": "N"}], "state_unit": "N", "time_unit": "s",
            "amplitude": {"value": float(self.amplitude), "unit": "m"},
            "order": self.order,
            "poles": {"real": self.poles.real.tolist(), "imag": self.poles.imag.tolist(), "unit": "rad/s"},
            "band": {"value": [float(self.frequency.min()), float(self.frequency.max())], "unit": "Hz"},
            "error_rule": {"kd_relative": ERROR_RULE[0], "phase_deg": ERROR_RULE[1]},
            "kd_error": float(self.kd_error), "phase_error_deg": float(self.phase_error),
            "stable": bool(self.stable), "passive": bool(self.passive), "meets_rule": bool(self.meets_rule),
            "notes": list(self.notes),
            "min_loss_stiffness_ratio": float(self.min_loss_stiffness),
            "data": {"frequency": self.frequency.tolist(), "K_real": self.K.real.tolist(),
                     "K_imag": self.K.imag.tolist(), "unit": "N/m"},
            "method": self.method,
        }


def _response(A, B, C, D, s):
    """D [1, s] + C (sI - A)^-1 B [1, s] at the complex frequencies s, by the eigenvectors of A
    (block-diagonal here: its eigenvectors are well conditioned)."""
    s = np.asarray(s, complex)
    out = D[0, 0] + D[0, 1] * s
    if A.shape[0]:
        lam, V = np.linalg.eig(A)
        cv = C[0] @ V
        vb = np.linalg.solve(V, B[:, 0].astype(complex))
        out = out + ((cv * vb)[None, :] / (s[:, None] - lam[None, :])).sum(axis=1)
    return out


def _basis(s, poles):
    """Real-coefficient basis: 1/(s-p) for a real pole; 1/(s-p) + 1/(s-p*), j/(s-p) - j/(s-p*)
    for a pair (p the member with Im p > 0)."""
    cols = []
    for p in poles:
        if p.imag == 0:
            cols.append(1.0 / (s - p.real))
        else:
            a, b = 1.0 / (s - p), 1.0 / (s - np.conj(p))
            cols += [a + b, 1j * a - 1j * b]
    return np.array(cols).T.reshape(s.size, -1)


def _block(poles):
    """A in real block form and b (the input column) for `poles` (pairs as their Im > 0 member)."""
    blocks, bs = [], []
    for p in poles:
        if p.imag == 0:
            blocks.append(np.array([[p.real]]))
            bs.append([1.0])
        else:
            blocks.append(np.array([[p.real, p.imag], [-p.imag, p.real]]))
            bs.append([2.0, 0.0])
    n = sum(b.shape[0] for b in blocks)
    A = np.zeros((n, n))
    i = 0
    for blk in blocks:
        k = blk.shape[0]
        A[i:i + k, i:i + k] = blk
        i += k
    return A, np.concatenate(bs) if bs else np.zeros(0)


def _start_poles(order, w_lo, w_hi):
    pairs, real = divmod(order, 2)
    beta = np.geomspace(w_lo, w_hi, pairs) if pairs else np.zeros(0)
    poles = [complex(-b / 100.0, b) for b in beta]
    if real:
        poles.append(complex(-np.sqrt(w_lo * w_hi), 0.0))
    return poles


def _stack(M, rhs, weight):
    Mw, rw = M * weight[:, None], rhs * weight
    return np.vstack([Mw.real, Mw.imag]), np.concatenate([rw.real, rw.imag])


def _clean(eigs):
    """Eigenvalues of a real matrix as poles: reflected into the left half-plane, each pair once."""
    eigs = np.where(eigs.real > 0, -eigs.conj(), eigs)
    out = [complex(e.real, 0.0) for e in eigs if abs(e.imag) <= 1e-12 * max(abs(e), 1.0)]
    out += [complex(e) for e in eigs if e.imag > 1e-12 * max(abs(e), 1.0)]
    return out


def _columns(s, Phi, proportional):
    """The fit's linear columns: the residue basis, 1 (d0) and, if proportional, s (d1)."""
    return np.hstack([Phi, np.ones((s.size, 1))] + ([s[:, None]] if proportional else []))


def _residues(s, K, poles, weight, lawson, extra=None, proportional=True):
    """Real coefficients (residue basis, d0, d1) at fixed poles: least squares weighted by
    `weight`, then `lawson` Lawson reweightings (each point's weight times its error), which move
    the least-squares fit towards the minimax one the error rule asks for. proportional False:
    d1 = 0 (no damper term)."""
    Phi = _basis(s, poles)
    M = _columns(s, Phi, proportional)
    extra = np.full(s.size, 1.0 / s.size) if extra is None else extra
    for _ in range(lawson + 1):
        Ms, rs = _stack(M, K, weight * np.sqrt(extra))
        x = np.linalg.lstsq(Ms, rs, rcond=None)[0]
        err = np.abs(M @ x / K - 1.0)
        extra = extra * err
        extra = extra / extra.sum() if extra.sum() > 0 else np.full(s.size, 1.0 / s.size)
    return (x if proportional else np.append(x, 0.0)), extra


def _vector_fit(s, K, order, weight, proportional=True):
    """Poles and real coefficients of the order-`order` fit in the scaled variable s: pole
    relocation (each with the Lawson weights of the fit before), then the residues."""
    w = np.abs(s.imag)
    poles = _start_poles(order, w.min(), w.max())
    extra = np.full(s.size, 1.0 / s.size)
    for _ in range(ITERATIONS):
        Phi = _basis(s, poles)
        lin = _columns(s, Phi, proportional)
        M = np.hstack([lin, -K[:, None] * Phi])
        Ms, rs = _stack(M, K, weight * np.sqrt(extra))
        x = np.linalg.lstsq(Ms, rs, rcond=None)[0]
        A, b = _block(poles)
        poles = _clean(np.linalg.eigvals(A - np.outer(b, x[lin.shape[1]:])))
        _, extra = _residues(s, K, poles, weight, 0, extra, proportional)
    x, _ = _residues(s, K, poles, weight, LAWSON, extra, proportional)
    return poles, x


def _realise(poles, coef, w0):
    """(A, B, C, D) in SI from the fit in the scaled variable s/w0."""
    A, b = _block(poles)
    n = A.shape[0]
    c = coef[:n]
    d0, d1 = coef[n], coef[n + 1]
    # sum r/(s' - p') with s' = s/w0, p' = p/w0 equals sum (w0 r)/(s - p); d1 s' = (d1/w0) s
    A = A * w0
    B = np.zeros((n, 2))
    B[:, 0] = b * w0
    return A, B, c[None, :].copy(), np.array([[d0, d1 / w0]])


def _errors(K_fit, K):
    kd = np.abs(K_fit / K - 1.0)
    ph = np.abs(np.degrees(np.angle(K_fit / K)))
    return float(kd.max()), float(ph.max())


def _passivity(A, B, C, D, f):
    """min Im K(jw) / |K(jw)| over a wide log grid, and D's d1 >= 0."""
    grid = np.geomspace(f.min() / 1000.0, f.max() * 1000.0, PASSIVITY_POINTS)
    Kg = _response(A, B, C, D, 2j * np.pi * grid)
    ratio = float(np.min(Kg.imag / np.abs(Kg)))
    return ratio, ratio >= 0.0 and D[0, 1] >= 0.0


def _with_chain(A, B, C, D, chain):
    """(A, B, C, D) with the chain's branches appended: states z_j, dz_j/dt = -z_j / tau_j + x,
    F += -(k_j / tau_j) z_j, d0 += sum k_j (module docstring)."""
    if chain is None:
        return A, B, C, D
    tau, k = np.asarray(chain.tau), np.asarray(chain.k)
    n, m = A.shape[0], tau.size
    A2 = np.zeros((n + m, n + m))
    A2[:n, :n] = A
    A2[n:, n:] = np.diag(-1.0 / tau)
    B2 = np.zeros((n + m, 2))
    B2[:n] = B
    B2[n:, 0] = 1.0
    C2 = np.hstack([C, (-k / tau)[None, :]])
    D2 = D.copy()
    D2[0, 0] += k.sum()
    return A2, B2, C2, D2


def fit_state_space(frequency_hz, K, *, check_frequency_hz=None, K_check=None, amplitude: float = float("nan"),
                    max_order: int = MAX_ORDER, method_note: str = "", chain=None) -> StateSpaceFit:
    """The lowest-order stable, passive model that meets ERROR_RULE (module docstring), or the
    best one found with meets_rule False and its notes.

    frequency_hz : (n,) [Hz] > 0, K : (n,) complex [N/m], the data fitted; check_frequency_hz,
    K_check : further points the rule is checked on (not fitted). chain : a core.rubber.MaxwellChain
    that K contains, taken exactly (module docstring); the order counts its states.
    """
    f = np.asarray(frequency_hz, float)
    K = np.asarray(K, complex)
    if f.ndim != 1 or f.size < 4 or f.shape != K.shape or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise InputError("need at least 4 positive frequencies and as many complex stiffnesses")
    if not np.all(np.isfinite(K)) or np.any(K == 0):
        raise InputError("the complex stiffness must be finite and non-zero at every frequency")
    fc = np.asarray(check_frequency_hz if check_frequency_hz is not None else [], float)
    Kc = np.asarray(K_check if K_check is not None else [], complex)
    w0 = 2 * np.pi * f.max()
    s = 2j * np.pi * f / w0
    weight = 1.0 / np.abs(K)
    branches = 0.0 if chain is None else chain.K(2 * np.pi * f) - chain.K_inf  # taken exactly
    best, best_score = None, np.inf
    for order in range(1, min(max_order, 2 * f.size // 3) + 1):
        poles, coef = _vector_fit(s, K - branches, order, weight, proportional=chain is None)
        A, B, C, D = _with_chain(*_realise(poles, coef, w0), chain)
        K_fit = _response(A, B, C, D, 2j * np.pi * f)
        kd, ph = _errors(K_fit, K)
        if fc.size:
            kdc, phc = _errors(_response(A, B, C, D, 2j * np.pi * fc), Kc)
            kd, ph = max(kd, kdc), max(ph, phc)
        stable = bool(np.all(np.linalg.eigvals(A).real < 0)) if A.size else True
        ratio, passive = _passivity(A, B, C, D, f)
        ok = kd <= ERROR_RULE[0] and ph <= ERROR_RULE[1] and stable and passive
        score = max(kd / ERROR_RULE[0], ph / ERROR_RULE[1]) + (0 if stable and passive else 1e6)
        if ok or score < best_score:
            best_score = score
            exact = "" if chain is None else (f", the rubber chain's {len(chain.tau)} branches taken exactly "
                                              "(poles -1/tau_j)")
            all_poles = np.array(poles) * w0
            if chain is not None:
                all_poles = np.concatenate([all_poles, -1.0 / np.asarray(chain.tau) + 0j])
            best = StateSpaceFit(A, B, C, D, all_poles, amplitude, f, K, K_fit, kd, ph, ratio, stable,
                                 passive, method=(f"vector fitting (Gustavsen & Semlyen 1999) on numpy least squares, "
                                                  f"{ITERATIONS} pole relocations, weights 1/|K*| with {LAWSON} Lawson "
                                                  f"reweightings{exact}; order {A.shape[0]}" + method_note),
                                 meets_rule=ok)
        if ok:
            return best
    notes = [f"no order up to {order} meets |dK/K| <= {ERROR_RULE[0]:.0%} and {ERROR_RULE[1]} deg while stable "
             f"and passive; the best: order {best.order}, Kd {100 * best.kd_error:.2f} %, {best.phase_error:.2f} deg"]
    jump = largest_jump(np.concatenate([f, fc]), np.concatenate([K, Kc]))
    if jump is not None:
        notes.append(f"K* jumps by {100 * jump[2]:.0f} % between {jump[0]:.4g} and {jump[1]:.4g} Hz (the plate changes "
                     "regime; a linear model cannot follow a jump): fit the bands on either side")
    return dataclasses.replace(best, notes=tuple(notes))


def largest_jump(frequency_hz, K, *, factor: float = 5.0, floor: float = 0.02):
    """(f1, f2, |dK|/|K|) of the largest change of K* between neighbouring frequencies when it is
    more than `factor` times the median change and more than `floor`; else None."""
    order = np.argsort(frequency_hz)
    f, K = np.asarray(frequency_hz)[order], np.asarray(K)[order]
    change = np.abs(np.diff(K)) / np.abs(K[:-1])
    if change.size < 3:
        return None
    i = int(np.argmax(change))
    if change[i] > floor and change[i] > factor * np.median(change):
        return float(f[i]), float(f[i + 1]), float(change[i])
    return None


def state_space_model(params, amplitude_m: float, *, band_hz=(1.0, 200.0), points: int = 80) -> StateSpaceFit:
    """The LP model's K* at amplitude_m [m] (peak) on `points` log-spaced frequencies over band_hz
    (`hem_cli.core.sweep.sweep`, the settled periodic state), fitted by `fit_state_space`; the
    rule is also checked on a second sweep at the geometric midpoints between them. A rubber chain
    is taken exactly (module docstring); where that model misses the rule, the whole K* is fitted
    too, and the better of the two is returned."""
    from hem_cli.core.lp_model import rubber_form
    from hem_cli.core.rubber import MaxwellChain
    from hem_cli.core.sweep import sweep

    lo, hi = (float(v) for v in band_hz)
    if not (0 < lo < hi):
        raise InputError(f"band {lo:g}..{hi:g} Hz: need 0 < lo < hi")
    if int(points) < 8:
        raise InputError(f"points = {points}: at least 8")
    grid = np.geomspace(lo, hi, 2 * int(points) - 1)  # the fitting points and their geometric midpoints
    r = sweep(params, grid, [float(amplitude_m)])
    if not np.all(r.converged):
        bad = r.frequency[~np.asarray(r.converged, bool)]
        raise NotTrustworthy(f"the sweep did not converge at {', '.join(f'{v:.4g} Hz' for v in bad[:6])}",
                             where="state-space fit", hint="hem sweep shows those points")
    K = r.K_storage + 1j * r.K_loss
    f, fm = grid[::2], grid[1::2]
    note = f"; data: hem sweep at {amplitude_m * 1e3:g} mm, {f.size} points {lo:g}-{hi:g} Hz, checked at {fm.size} between"
    states = set(map(str, r.state))
    if states - {"centred", "off-centre"}:
        note += f"; states in the band: {', '.join(sorted(states))}"
    form = rubber_form(params)
    chain = form if isinstance(form, MaxwellChain) else None
    fit = fit_state_space(f, K[::2], check_frequency_hz=fm, K_check=K[1::2], amplitude=float(amplitude_m),
                          method_note=note, chain=chain)
    if chain is None or fit.meets_rule:
        return fit
    whole = fit_state_space(f, K[::2], check_frequency_hz=fm, K_check=K[1::2], amplitude=float(amplitude_m),
                            method_note=note)
    return whole if whole.meets_rule or _excess(whole) < _excess(fit) else fit


def _excess(fit: StateSpaceFit) -> float:
    """How far a fit is from the rule (1: on it), unstable or active ones last."""
    return max(fit.kd_error / ERROR_RULE[0], fit.phase_error / ERROR_RULE[1]) + (0 if fit.stable and fit.passive else 1e6)
