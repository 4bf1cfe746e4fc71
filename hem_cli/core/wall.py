"""The upper chamber's wall as a viscoelastic spring: a generalized Maxwell chain on the chamber's
volume stiffness, the bulge damping of the wall (Geisberger et al. 2002).

Convention (SI, phasors x = X e^{jwt}): the wall's volume stiffness is P1 / V_w [N/m^5], V_w the
wall's volume expansion, and

    K_w*(w) = K_inf + sum_j k_j j w tau_j / (1 + j w tau_j),     K_inf = 1 / C1,

with C1 the static compliance (`hem chamber --pv`, a slow pressure-volume test) and each k_j >= 0:
the chamber's compliance C1*(w) = 1 / K_w*(w) is C1 at rest and stiffer and lossy at frequency
(the same form as a rubber chain, Kramers-Kronig consistent: causal by construction). A set
without a chain keeps the static C1.

In time the branches are states (the wall's branch pressures sigma_j [Pa]):

    dV_w/dt = Ap dx/dt - Qi - Qd,
    P1 = K_inf V_w + sum_j sigma_j,          d sigma_j/dt = k_j dV_w/dt - sigma_j / tau_j,
so  dP1/dt = (K_inf + sum_j k_j)(Ap dx/dt - Qi - Qd) - sum_j sigma_j / tau_j,

and the invariant that eliminates P2 is C2 P2 = Ap x - V_w = Ap x - C1 (P1 - sum_j sigma_j).

`fit_wall_chain` fits the k_j by nonnegative least squares on fixed log-spaced tau_j to the
complex stiffness P/V measured at several frequencies (`chain_stiffness` the forward model).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError

TAU_PER_DECADE = 1  # branches a decade of the fitted band
BAND_MARGIN = 1.0  # decades the branches' band reaches beyond the data on each side


@dataclass(frozen=True)
class WallChain:
    """The wall's Maxwell branches: k [N/m^5] (each >= 0) and tau [s] (each > 0), equal lengths."""

    k: tuple[float, ...]
    tau: tuple[float, ...]

    def __post_init__(self):
        object.__setattr__(self, "k", tuple(float(v) for v in self.k))
        object.__setattr__(self, "tau", tuple(float(v) for v in self.tau))

    def check(self, where: str | None = None) -> None:
        """InputError unless k and tau have equal, non-zero lengths, k >= 0 and tau > 0, all finite."""
        k, tau = np.asarray(self.k), np.asarray(self.tau)
        if k.size == 0 or k.size != tau.size:
            raise InputError(f"chamber.C1_chain: {k.size} k and {tau.size} tau; need as many of each, at least one",
                             where=where)
        if not (np.all(np.isfinite(k)) and np.all(k >= 0)):
            raise InputError("chamber.C1_chain.k: every k_j must be finite and >= 0", where=where)
        if not (np.all(np.isfinite(tau)) and np.all(tau > 0)):
            raise InputError("chamber.C1_chain.tau: every tau_j must be finite and > 0", where=where)


def chain_stiffness(C1: float, chain: WallChain | None, w) -> np.ndarray:
    """K_w*(w) [N/m^5] at angular frequencies w [rad/s] (module docstring); 1/C1 without a chain."""
    w = np.asarray(w, float)
    K = np.full(w.shape, 1.0 / C1, dtype=complex)
    if chain is not None:
        for k, tau in zip(chain.k, chain.tau):
            z = 1j * w * tau
            K = K + k * z / (1.0 + z)
    return K


def chain_compliance(C1: float, chain: WallChain | None, w) -> np.ndarray:
    """C1*(w) = 1 / K_w*(w) [m^5/N]."""
    return 1.0 / chain_stiffness(C1, chain, w)


def scaled_chain(C1: float, K_inf: float, k, tau) -> WallChain:
    """The wall chain of a wall made of a rubber whose own chain is (K_inf, k_j, tau_j) (any unit,
    e.g. a spring's N/m): the wall's stiffness 1/C1 scales with the rubber's modulus, so its
    branches are k_j / K_inf / C1 at the same tau_j (the rubber's relaxation spectrum)."""
    if not (K_inf > 0 and np.isfinite(K_inf)):
        raise InputError(f"the rubber chain's K_inf = {K_inf:g} must be positive")
    return WallChain(tuple(np.asarray(k, float) / K_inf / C1), tuple(np.asarray(tau, float)))


@dataclass(frozen=True)
class WallFit:
    """A wall chain fitted to the complex stiffness P/V at several frequencies.

    C1 : [m^5/N] the static compliance (given, or 1/K_inf fitted); C1_stderr (nan when given);
    chain : the branches; k_stderr [N/m^5] per branch (0 for a branch at its bound k = 0);
    rms_rel : rms of |K_fit - K| / |K|; n : data points; max_rel : the largest |K_fit - K| / |K|;
    band : (lo, hi) [Hz] of the data; warnings.
    """

    C1: float
    C1_stderr: float
    chain: WallChain
    k_stderr: tuple[float, ...]
    rms_rel: float
    max_rel: float
    n: int
    band: tuple[float, float]
    warnings: tuple[str, ...] = ()


def default_taus(f_lo: float, f_hi: float) -> np.ndarray:
    """Log-spaced tau [s], TAU_PER_DECADE a decade, over the band of 1 / (2 pi f) for f from f_lo
    to f_hi [Hz] widened by BAND_MARGIN decades each side."""
    lo = np.log10(1.0 / (2 * np.pi * f_hi)) - BAND_MARGIN
    hi = np.log10(1.0 / (2 * np.pi * f_lo)) + BAND_MARGIN
    m = max(2, int(np.ceil((hi - lo) * TAU_PER_DECADE)) + 1)
    return np.logspace(lo, hi, m)


def fit_wall_chain(frequency_hz, K, *, C1: float | None = None, tau=None, source: str | None = None) -> WallFit:
    """Fit k_j >= 0 (and K_inf = 1/C1 unless C1 is given) to the complex stiffness K [N/m^5] at
    frequency_hz [Hz] by nonnegative least squares (scipy.optimize.nnls) on fixed tau_j (default
    `default_taus` of the data's band), each point's real and imaginary equations divided by |K_i|
    (a relative fit). Standard errors from the residual variance and the Jacobian of the free
    (non-zero) unknowns."""
    from scipy.optimize import nnls

    f = np.asarray(frequency_hz, float).ravel()
    K = np.asarray(K, complex).ravel()
    if f.size != K.size or f.size < 2:
        raise InputError(f"need at least 2 frequencies with a stiffness each (got {f.size})", where=source)
    if not (np.all(np.isfinite(f)) and np.all(f > 0) and np.all(np.isfinite(K)) and np.all(np.abs(K) > 0)):
        raise InputError("frequencies must be positive and stiffnesses finite and non-zero", where=source)
    if np.any(K.real <= 0):
        raise InputError("a storage stiffness P/V cos(phase) <= 0: the wall swells under pressure, so "
                         "P/V is positive", where=source, hint="check the phase's sign and the volume's convention")
    tau = default_taus(f.min(), f.max()) if tau is None else np.asarray(tau, float)
    w = 2 * np.pi * f
    z = 1j * w[:, None] * tau[None, :]
    B = z / (1.0 + z)  # (n, m) per unit k_j
    if C1 is None:
        B = np.hstack([np.ones((f.size, 1)), B])
        rhs = K
    else:
        rhs = K - 1.0 / C1
    wgt = 1.0 / np.abs(K)
    A = np.vstack([(B * wgt[:, None]).real, (B * wgt[:, None]).imag])
    b = np.concatenate([(rhs * wgt).real, (rhs * wgt).imag])
    scale = np.abs(A).max(axis=0)
    scale[scale == 0] = 1.0
    x, _ = nnls(A / scale, b, maxiter=50 * A.shape[1])
    x = x / scale
    res = A @ x - b
    dof = max(1, b.size - int(np.count_nonzero(x)))
    s2 = float(res @ res) / dof
    se = np.zeros(x.size)
    act = x > 0
    if act.any():
        J = A[:, act]
        cov = s2 * np.linalg.pinv(J.T @ J)
        se[act] = np.sqrt(np.clip(np.diag(cov), 0, None))
    if C1 is None:
        K_inf, k, se_K, se_k = x[0], x[1:], se[0], se[1:]
        if not K_inf > 0:
            raise InputError("the fitted static stiffness K_inf is 0: the data do not reach low enough "
                             "frequencies to set it", where=source, hint="give --pv (the static C1) too")
        C1, C1_se = 1.0 / K_inf, se_K / K_inf ** 2
    else:
        k, se_k, C1_se = x, se, float("nan")
    chain = WallChain(tuple(k), tuple(tau))
    Kf = chain_stiffness(C1, chain, w)
    rel = np.abs(Kf - K) / np.abs(K)
    warnings = []
    if rel.max() > 0.05:
        warnings.append(f"the chain misses the data by up to {rel.max():.1%} (at {f[np.argmax(rel)]:.4g} Hz): a wall "
                        "whose loss does not fit a chain that stiffens with frequency")
    return WallFit(C1=float(C1), C1_stderr=float(C1_se), chain=chain, k_stderr=tuple(float(v) for v in se_k),
                   rms_rel=float(np.sqrt(np.mean(rel ** 2))), max_rel=float(rel.max()), n=int(f.size),
                   band=(float(f.min()), float(f.max())), warnings=tuple(warnings))
