"""The rubber spring's complex stiffness K*(w) [N/m]: its damping forms and the fits of its chain.

Forms (frozen dataclasses, each with `K(omega)`, omega [rad/s], closed form; phasors x = X e^{jwt}):

- `Viscous` (the paper's): K* = Kr + j w Br. Causal, one damper.
- `Hysteretic`: K* = Kr (1 + j eta), the same loss angle atan(eta) at every frequency. It has no
  time-domain form (its impulse response is not causal: Kramers-Kronig), so it exists only in the
  frequency domain; a periodic steady state realises it point by point as Br = eta Kr / w.
- `MaxwellChain` (generalized Maxwell, Prony series): K* = K_inf + sum_j k_j j w tau_j / (1 + j w tau_j),
  k_j >= 0, tau_j > 0. In time F = K_inf x + sum_j k_j (x - u_j), tau_j du_j/dt = x - u_j: one state
  a branch, causal and passive (each branch is a spring k_j in series with a damper k_j tau_j).
- `FractionalZener`: K* = K0 + K1 (j w tau)^alpha / (1 + (j w tau)^alpha), 0 < alpha < 1 (alpha = 1:
  one Maxwell branch k = K1 on the spring K0). Storage rises from K0 (w -> 0) to K0 + K1 (w -> inf),
  the loss peaks near w tau = 1 and spreads over decades as alpha falls. Carried in time by its
  own fitted chain (`fit_fractional`, within 0.5 % over 1-200 Hz).

Fits of a chain, by nonnegative least squares (scipy.optimize.nnls) of K_inf and the k_j on fixed
log-spaced tau_j (`default_taus`: branches at frequencies 1 / (2 pi tau_j) from 0.01 Hz to 10 kHz,
ten of them, 2/3 of a decade apart), relative residuals (each complex row divided by |K*|):

- `fit_loss_angle`: a constant loss angle phi with |K*| = Kr at a reference frequency f_ref. The
  target is the causal constant-loss-angle stiffness K*(w) = Kr (w / w_ref)^(2 phi / pi) e^{j phi}
  (its storage and loss obey Kramers-Kronig: a constant loss angle makes the storage rise as
  w^(2 phi / pi), 26.5 % from 1 to 200 Hz at 4 deg), fitted over 0.01 Hz - 10 kHz, then scaled so
  that |K*(w_ref)| = Kr and its loss angle there is phi exactly (`MaxwellChain.with_loss_angle`). Measured: the loss angle within 0.05 deg of 4 deg over 1-200 Hz (one
  branch a decade leaves a ripple of 0.22 deg at 4 deg, 0.33 deg at 6 deg).
- `fit_dynamic`: measured (f, K*) of the rubber spring alone (several amplitudes: all rows
  together), on the branches of `default_taus` within the data's band widened by half a decade
  each side; standard errors from the residuals and the active set's Jacobian.
- `fit_fractional`: a `FractionalZener` form (on denser branches: see there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hem_cli.errors import InputError

__all__ = ["Viscous", "Hysteretic", "MaxwellChain", "FractionalZener", "ChainFit", "default_taus",
           "fit_loss_angle", "fit_dynamic", "fit_fractional", "fit_chain", "chain_transient", "FIT_BAND"]

FIT_BAND = (0.01, 1.0e4)  # [Hz] the band the chain's branches cover (wider than any sweep)
N_BRANCHES = 10  # branches over FIT_BAND, log-spaced
_FRACTIONAL_BRANCHES = 19  # three a decade over FIT_BAND
_FIT_POINTS = 40  # fit frequencies a decade


def _omega(omega) -> np.ndarray:
    return np.asarray(omega, dtype=float)


@dataclass(frozen=True)
class Viscous:
    """K* = Kr + j w Br. Kr [N/m], Br [N s/m]."""

    Kr: float
    Br: float

    def K(self, omega):
        return self.Kr + 1j * _omega(omega) * self.Br


@dataclass(frozen=True)
class Hysteretic:
    """K* = Kr (1 + j eta) at every frequency (frequency domain only). Kr [N/m], eta [-]."""

    Kr: float
    eta: float

    def K(self, omega):
        return self.Kr * (1.0 + 1j * self.eta) + 0.0 * _omega(omega)


@dataclass(frozen=True)
class MaxwellChain:
    """Generalized Maxwell chain: K*(w) = K_inf + sum_j k_j j w tau_j / (1 + j w tau_j).

    K_inf : [N/m] >= 0, the equilibrium (w -> 0) stiffness. k : [N/m] each >= 0, the branch
    stiffnesses; tau : [s] each > 0, their relaxation times (same length). f_ref : [Hz] the
    reference frequency at which the set's rubber.Kr = |K*| (for `with_loss_angle` and reports).
    In time: F = K_inf x + sum_j k_j (x - u_j), tau_j du_j/dt = x - u_j.
    """

    K_inf: float
    k: tuple[float, ...]
    tau: tuple[float, ...]
    f_ref: float = 10.0

    def __post_init__(self):
        k, tau = tuple(float(v) for v in self.k), tuple(float(v) for v in self.tau)
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "tau", tau)
        object.__setattr__(self, "K_inf", float(self.K_inf))
        object.__setattr__(self, "f_ref", float(self.f_ref))
        if len(k) != len(tau):
            raise InputError(f"rubber.chain: {len(k)} stiffnesses k but {len(tau)} times tau")
        if not (math.isfinite(self.K_inf) and self.K_inf >= 0):
            raise InputError(f"rubber.chain.K_inf = {self.K_inf:g} N/m must be finite and >= 0")
        if not all(math.isfinite(v) and v >= 0 for v in k):
            raise InputError("rubber.chain.k: every branch stiffness must be finite and >= 0")
        if not all(math.isfinite(v) and v > 0 for v in tau):
            raise InputError("rubber.chain.tau: every relaxation time must be finite and > 0")
        if not (math.isfinite(self.f_ref) and self.f_ref > 0):
            raise InputError(f"rubber.chain.frequency = {self.f_ref:g} Hz must be positive")
        if not self.K_inf + sum(k) > 0:
            raise InputError("rubber.chain: K_inf and every k are zero (no stiffness)")

    @property
    def K_zero(self) -> float:
        """The static (w -> 0) stiffness K_inf [N/m]."""
        return self.K_inf

    @property
    def K_glassy(self) -> float:
        """The instantaneous (w -> inf) stiffness K_inf + sum k_j [N/m]."""
        return self.K_inf + sum(self.k)

    def K(self, omega):
        w = _omega(omega)
        out = self.K_inf + 0j * w
        for kj, tj in zip(self.k, self.tau):
            z = 1j * w * tj
            out = out + kj * z / (1.0 + z)
        return out

    @property
    def K_ref(self) -> complex:
        """K* at the reference frequency f_ref [N/m]."""
        return complex(self.K(2 * math.pi * self.f_ref))

    def scaled(self, s: float) -> "MaxwellChain":
        """The chain with K_inf and every k_j times s (the same loss angles)."""
        return replace(self, K_inf=self.K_inf * s, k=tuple(v * s for v in self.k))

    def normalised(self, Kr: float) -> "MaxwellChain":
        """The chain scaled so that |K*(f_ref)| = Kr."""
        return self.scaled(Kr / abs(self.K_ref))

    @property
    def loss_angle(self) -> float:
        """The loss angle at f_ref [rad]."""
        return math.atan2(self.K_ref.imag, self.K_ref.real)

    def with_loss_angle(self, phi: float) -> "MaxwellChain":
        """The chain with its branches scaled by one factor b and K_inf changed so that its loss
        angle at f_ref is phi [rad] and |K*(f_ref)| stays: with D = sum k_j g_j(w_ref) (the
        branches' part), b = |K| sin(phi) / Im D and K_inf = |K| cos(phi) - b Re D. The shape of the
        loss over frequency stays; InputError where K_inf would turn negative (phi too large for
        the branches' shape)."""
        Kabs = abs(self.K_ref)
        D = self.K_ref - self.K_inf
        if not D.imag > 0:
            raise InputError("the rubber chain has no branch to carry a loss angle", where="rubber.chain.k")
        b = Kabs * math.sin(phi) / D.imag
        K_inf = Kabs * math.cos(phi) - b * D.real
        if not (K_inf >= 0 and b >= 0):
            raise InputError(f"a loss angle of {math.degrees(phi):.3g} deg at {self.f_ref:g} Hz needs a negative "
                             "K_inf with this chain's branches", where="rubber.chain",
                             hint="fit the chain to that angle: hem stiffness ... --loss-angle")
        return replace(self, K_inf=K_inf, k=tuple(v * b for v in self.k))


def chain_transient(chain: MaxwellChain, u0, X, w, t_a, t_b, nharm: int):
    """A step of x = X sin(w t) from t = 0 for points i (X, w, t_a, t_b arrays (n,)), the chain's
    branch states u0 (n, nb) at its start: the means over [t_a, t_b] of F_tr e^{-j m w t}, m = 0..nharm
    ((n, nharm + 1) complex), of the part of the chain's force that is not its periodic steady
    state, and the states at t_b. Exact: u_j = u_ss,j + c_j e^{-t/tau_j}, c_j = u0_j - u_ss,j(0), so
    F_tr = -sum_j k_j c_j e^{-t/tau_j}, whose mean with e^{-jmwt} is
    (e^{-a t_a} - e^{-a t_b}) / (a (t_b - t_a)), a = 1/tau_j + j m w."""
    tau, k = np.asarray(chain.tau), np.asarray(chain.k)
    X, w = np.asarray(X, float)[:, None], np.asarray(w, float)[:, None]
    t_a, t_b = np.asarray(t_a, float)[:, None], np.asarray(t_b, float)[:, None]
    zs = X / (1.0 + 1j * w * tau[None, :])  # u_ss(t) = Im(zs e^{jwt})
    c = np.asarray(u0, float) - zs.imag
    means = np.empty((X.shape[0], nharm + 1), complex)
    for m in range(nharm + 1):
        a = 1.0 / tau[None, :] + 1j * m * w
        means[:, m] = -((k * c) * (np.exp(-a * t_a) - np.exp(-a * t_b)) / (a * (t_b - t_a))).sum(axis=1)
    u_end = (zs * np.exp(1j * w * t_b)).imag + c * np.exp(-t_b / tau[None, :])
    return means, u_end


@dataclass(frozen=True)
class FractionalZener:
    """Fractional Zener: K*(w) = K0 + K1 (j w tau)^alpha / (1 + (j w tau)^alpha).

    K0 [N/m] > 0 the static stiffness, K1 [N/m] >= 0 the rise to the instantaneous stiffness K0 + K1,
    tau [s] > 0, 0 < alpha < 1 (alpha = 1 is one Maxwell branch). (j w tau)^alpha =
    (w tau)^alpha e^{j alpha pi / 2}.
    """

    K0: float
    K1: float
    tau: float
    alpha: float

    def __post_init__(self):
        for name, v, ok in (("K0", self.K0, self.K0 > 0), ("K1", self.K1, self.K1 >= 0), ("tau", self.tau, self.tau > 0),
                            ("alpha", self.alpha, 0 < self.alpha < 1)):
            if not (math.isfinite(v) and ok):
                rule = "in (0, 1)" if name == "alpha" else (">= 0" if name == "K1" else "> 0")
                raise InputError(f"rubber.fractional.{name} = {v:g} must be {rule}")

    def K(self, omega):
        z = (1j * _omega(omega) * self.tau) ** self.alpha
        return self.K0 + self.K1 * z / (1.0 + z)


# ------------------------------------------------------------------------------- fits


def default_taus(band=FIT_BAND, n: int = N_BRANCHES) -> np.ndarray:
    """Relaxation times [s] of n branches at frequencies log-spaced over band [Hz], tau = 1 / (2 pi f)."""
    return 1.0 / (2 * math.pi * np.logspace(math.log10(band[0]), math.log10(band[1]), n))


def _basis(w: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Columns 1, j w tau_j / (1 + j w tau_j): K* = G @ (K_inf, k)."""
    z = 1j * w[:, None] * tau[None, :]
    return np.column_stack([np.ones(w.size, complex), z / (1.0 + z)])


@dataclass(frozen=True)
class ChainFit:
    """A chain fitted by nonnegative least squares: the chain, the standard errors of K_inf and
    the k_j [N/m] (0 where a value sits on its bound k = 0: not estimated), rms_rel the rms
    relative complex residual |K_fit - K| / |K| over the fitted points, max_rel the largest,
    n the complex points, active the number of nonzero coefficients, covariance the covariance of
    (K_inf, k_1..) [N^2/m^2] (zero rows and columns where a value is on its bound; None where
    there are no degrees of freedom)."""

    chain: MaxwellChain
    K_inf_stderr: float
    k_stderr: tuple[float, ...]
    rms_rel: float
    max_rel: float
    n: int
    active: int
    covariance: np.ndarray | None = None

    def stiffness_stderr(self, frequency_hz: float) -> float:
        """The standard error of |K*| at frequency_hz [N/m], propagated from the covariance."""
        if self.covariance is None:
            return float("nan")
        c = self.chain
        G = _basis(np.array([2 * math.pi * float(frequency_hz)]), np.asarray(c.tau))[0]
        K = complex(c.K(2 * math.pi * float(frequency_hz)))
        g = (np.conj(K) * G).real / abs(K)
        return float(np.sqrt(max(g @ self.covariance @ g, 0.0)))


def fit_chain(frequency_hz, K, *, tau=None, f_ref: float = 10.0, weights=None) -> ChainFit:
    """K_inf >= 0 and k_j >= 0 on fixed tau (default `default_taus`) fitted to complex stiffnesses K
    [N/m] at frequency_hz [Hz] by nonnegative least squares of the relative complex residual
    (K_fit - K) / |K| (times weights). Standard errors: s^2 = RSS / (2n - active) with the
    covariance s^2 (J_A^T J_A)^-1 of the active (nonzero) coefficients."""
    from scipy.optimize import nnls

    f = np.asarray(frequency_hz, float).ravel()
    Kt = np.asarray(K, complex).ravel()
    tau = default_taus() if tau is None else np.asarray(tau, float)
    if f.size != Kt.size or f.size == 0:
        raise InputError("a chain fit needs as many stiffnesses as frequencies")
    if not (np.all(np.isfinite(f)) and np.all(f > 0) and np.all(np.isfinite(Kt)) and np.all(np.abs(Kt) > 0)):
        raise InputError("a chain fit needs positive finite frequencies and finite nonzero stiffnesses")
    wt = np.ones(f.size) if weights is None else np.asarray(weights, float)
    G = _basis(2 * math.pi * f, tau) * (wt / np.abs(Kt))[:, None]
    b = Kt * wt / np.abs(Kt)
    A = np.vstack([G.real, G.imag])
    y = np.concatenate([b.real, b.imag])
    scale = np.abs(A).max(axis=0)
    scale[scale == 0] = 1.0
    c, _ = nnls(A / scale, y, maxiter=50 * A.shape[1])
    c = c / scale
    r = A @ c - y
    act = c > 0
    m = int(act.sum())
    se = np.zeros(c.size)
    dof = y.size - m
    cov = None
    if m and dof > 0:
        s2 = float(r @ r) / dof
        J = A[:, act]
        cov = np.zeros((c.size, c.size))
        try:
            cov[np.ix_(act, act)] = s2 * np.linalg.inv(J.T @ J)
        except np.linalg.LinAlgError:
            cov[np.ix_(act, act)] = np.inf
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    rel = np.abs((_basis(2 * math.pi * f, tau) @ c - Kt) / Kt)
    chain = MaxwellChain(float(c[0]), tuple(c[1:]), tuple(tau), f_ref=f_ref)
    return ChainFit(chain, float(se[0]), tuple(se[1:]), float(np.sqrt(np.mean(rel ** 2))), float(rel.max()),
                    int(f.size), m, cov)


def _band_points(band) -> np.ndarray:
    lo, hi = math.log10(band[0]), math.log10(band[1])
    return np.logspace(lo, hi, int(round((hi - lo) * _FIT_POINTS)) + 1)


def constant_loss_angle(phi: float, Kr: float, f_ref: float, frequency_hz) -> np.ndarray:
    """The causal constant-loss-angle stiffness Kr (f / f_ref)^(2 phi / pi) e^{j phi} [N/m]."""
    f = np.asarray(frequency_hz, float)
    return Kr * (f / f_ref) ** (2 * phi / math.pi) * np.exp(1j * phi)


def fit_loss_angle(phi: float, Kr: float, f_ref: float = 10.0, *, tau=None) -> ChainFit:
    """The chain of a constant loss angle phi [rad] in (0, pi/2) with K*(f_ref) = Kr e^{j phi} [N/m]
    (module docstring); f_ref [Hz] within FIT_BAND."""
    if not (math.isfinite(phi) and 0 < phi < math.pi / 2):
        raise InputError(f"loss angle must be in (0, 90) deg, got {math.degrees(phi):g} deg")
    if not (math.isfinite(Kr) and Kr > 0):
        raise InputError(f"Kr must be positive, got {Kr:g} N/m")
    if not (FIT_BAND[0] <= f_ref <= FIT_BAND[1]):
        raise InputError(f"the reference frequency {f_ref:g} Hz is outside the chain's band "
                         f"{FIT_BAND[0]:g}..{FIT_BAND[1]:g} Hz")
    f = _band_points(FIT_BAND)
    fit = fit_chain(f, constant_loss_angle(phi, Kr, f_ref, f), tau=tau, f_ref=f_ref)
    s = Kr / abs(fit.chain.K_ref)
    chain = fit.chain.scaled(s).with_loss_angle(phi)  # exactly phi and Kr at f_ref
    return replace(fit, chain=chain, K_inf_stderr=fit.K_inf_stderr * s, k_stderr=tuple(v * s for v in fit.k_stderr))


def fit_fractional(form: FractionalZener, f_ref: float = 10.0, *, tau=None) -> ChainFit:
    """The chain that carries a fractional Zener form in time, fitted over FIT_BAND on three
    branches a decade plus one at the form's own tau (alpha near 1 makes the form's transition as
    sharp as one branch): within 0.08 % of the form over 1-200 Hz for alpha 0.05..0.99 and tau
    anywhere in the band (measured, K1 / K0 = 5 / 3)."""
    if tau is None:
        tau = np.sort(np.append(default_taus(n=_FRACTIONAL_BRANCHES), form.tau))
    f = _band_points(FIT_BAND)
    return fit_chain(f, form.K(2 * math.pi * f), tau=tau, f_ref=f_ref)


def fit_dynamic(frequency_hz, K, *, f_ref: float = 10.0) -> ChainFit:
    """A chain fitted to measured complex stiffnesses K [N/m] of the rubber spring alone at
    frequency_hz [Hz] (rows of several amplitudes together), on the branches of `default_taus` whose
    frequencies lie within the data's band widened by half a decade each side (at least one)."""
    f = np.asarray(frequency_hz, float)
    if f.size < 3:
        raise InputError(f"a dynamic test needs at least 3 points, got {f.size}")
    fb = 1.0 / (2 * math.pi * default_taus())
    keep = (fb >= f.min() / math.sqrt(10)) & (fb <= f.max() * math.sqrt(10))
    if not keep.any():
        keep[np.argmin(np.abs(np.log(fb / math.sqrt(f.min() * f.max()))))] = True
    return fit_chain(f, K, tau=default_taus()[keep], f_ref=f_ref)
