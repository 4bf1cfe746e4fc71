"""Closed-form impedances of fully developed oscillating duct flow: the references of `section`.

Every function returns Z'(w) = G/Q [N*s/m^6 = Pa/m per m^3/s], the impedance per unit length of
a straight duct whose flow obeys, on the cross-section with u = 0 on the wall,

    -mu lap(u) + i w rho u = G,        Q = integral of u over the section,

(time factor exp(i w t); G is the pressure drop per unit length). R' = Re Z', I' = Im Z' / w, so
a duct of length L has R = R' L [N*s/m^5] and I = I' L [kg/m^4]. w = 0 gives steady Poiseuille
flow. nu = mu / rho. The Womersley number of a circle of radius a is a sqrt(w / nu).

- `circle`: Womersley (1955): with Lambda = i^(3/2) Wo,
  Z' = i w rho / (pi a^2 (1 - 2 J1(Lambda) / (Lambda J0(Lambda)))); w = 0: 8 mu / (pi a^4).
- `rectangle`: the double sine series over odd m, n of u, with the sum over n done in closed form
  (each x-mode solved exactly in y), which converges as m^-4:
  Q/G = sum_m odd 8 w_/(m^2 pi^2 mu k_m^2) (h - (2/k_m) tanh(k_m h/2)), k_m^2 = (m pi/w_)^2 + i w/nu.
  `rectangle_double_series` sums the plain double series (slow, m^-2 n^-2): the check of the
  single series.
- `annulus`: u = G/(i w rho) (1 + A Z0(k r) + B W0(k r)) between radii a < b, k = i^(3/2) sqrt(w/nu),
  Z, W a pair of Bessel functions (see `annulus`); w = 0: the annular Poiseuille flow Q = pi G/(8 mu) (b^4 - a^4 - (b^2 - a^2)^2 / ln(b/a)).
- `slot`: parallel plates a distance c apart, per unit width wd:
  Z' = i w rho / (wd c (1 - tanh(s)/s)), s = kappa c/2, kappa = sqrt(i w / nu); w = 0: 12 mu/(wd c^3).
"""

from __future__ import annotations

import numpy as np


def _omega(omega):
    return np.asarray(omega, dtype=float)


def circle(radius: float, omega, density: float, viscosity: float) -> np.ndarray:
    """Womersley's Z'(w) of a circular duct of radius [m]; omega [rad/s] scalar or array."""
    from scipy.special import gammaln, jv, jve

    w = _omega(omega)
    a = float(radius)
    nu = viscosity / density
    out = np.empty(w.shape, dtype=complex)
    steady = w == 0
    out[steady] = 8 * viscosity / (np.pi * a**4)
    ww = w[~steady]
    lam = np.exp(0.75j * np.pi) * a * np.sqrt(ww / nu)
    # 1 - 2 J1/(Lambda J0) = (J0 - 2 J1/Lambda)/J0; the numerator by its series where it cancels
    k = np.arange(1, 40)[:, None]
    half = (lam / 2)[None, :] ** 2
    terms = (-half) ** k * (k / (k + 1)) * np.exp(-2 * gammaln(k + 1))
    small = np.abs(lam) < 2
    lam_big = np.where(small, 2, lam)
    ratio = jve(1, lam_big) / jve(0, lam_big)  # J1/J0, scaled functions: no overflow at large Wo
    shape = np.where(small, terms.sum(axis=0) / jv(0, np.where(small, lam, 0)), 1 - 2 * ratio / lam_big)
    out[~steady] = 1j * ww * density / (np.pi * a**2 * shape)
    return out if out.ndim else complex(out)


def _rectangle_flow(width: float, height: float, w: float, density: float, viscosity: float, terms: int) -> complex:
    nu = viscosity / density
    m = np.arange(1, 2 * terms, 2, dtype=float)
    k = np.sqrt((m * np.pi / width) ** 2 + 1j * w / nu)
    # h - (2/k) tanh(k h/2), written to keep digits when k h is small
    kh = k * height
    tail = np.where(np.abs(kh) < 1e-3, height * kh**2 / 12, height - 2 / k * np.tanh(kh / 2))
    return complex(np.sum(8 * width / (m**2 * np.pi**2 * viscosity * k**2) * tail))


def rectangle(width: float, height: float, omega, density: float, viscosity: float, *, terms: int = 20000) -> np.ndarray:
    """Z'(w) of a width x height rectangle [m] by the single series (relative truncation error
    about (terms)^-3 of the leading term; 20000 odd terms: below 1e-12)."""
    w = _omega(omega)
    out = np.array([1 / _rectangle_flow(width, height, float(x), density, viscosity, terms) for x in w.ravel()])
    out = out.reshape(w.shape)
    return out if out.ndim else complex(out)


def rectangle_double_series(width: float, height: float, omega: float, density: float, viscosity: float,
                            *, terms: int = 400) -> complex:
    """Z'(w) of the rectangle by the plain double series over odd m, n (terms each)."""
    m = np.arange(1, 2 * terms, 2, dtype=float)[:, None]
    n = np.arange(1, 2 * terms, 2, dtype=float)[None, :]
    lam = viscosity * np.pi**2 * ((m / width) ** 2 + (n / height) ** 2) + 1j * float(omega) * density
    q = np.sum(64 * width * height / (np.pi**4 * m**2 * n**2) / lam)
    return complex(1 / q)


def annulus(inner_radius: float, outer_radius: float, omega, density: float, viscosity: float) -> np.ndarray:
    """Z'(w) of the annulus inner_radius < r < outer_radius [m].

    Where the Stokes layer is thin against the gap (|k| (b - a) > 1) the solution is written in
    Hankel functions scaled by their exponential growth (scipy), each factor decaying away from
    its own wall, so nothing overflows; below, the Bessel terms cancel to the steady flow and
    are summed with mpmath at 40 digits in J0 and Y0."""
    w = _omega(omega)
    a, b = float(inner_radius), float(outer_radius)
    nu = viscosity / density
    out = np.empty(w.ravel().shape, dtype=complex)
    for i, x in enumerate(w.ravel()):
        if x == 0:
            q = np.pi / (8 * viscosity) * (b**4 - a**4 - (b**2 - a**2) ** 2 / np.log(b / a))
            out[i] = 1 / q
        elif np.sqrt(x / nu) * (b - a) > 1:
            out[i] = _annulus_hankel(a, b, float(x), density, nu)
        else:
            out[i] = _annulus_mp(a, b, float(x), density, nu)
    out = out.reshape(w.shape)
    return out if out.ndim else complex(out)


def _annulus_hankel(a: float, b: float, x: float, density: float, nu: float) -> complex:
    from scipy.special import hankel1e, hankel2e

    k = np.exp(0.75j * np.pi) * np.sqrt(x / nu)  # Im k > 0: H1(k r) decays with r, H2 grows

    def h1(v, r):  # H1_v(k r) / exp(i k a): hankel1e = H1 exp(-i z)
        return hankel1e(v, k * r) * np.exp(1j * k * (r - a))

    def h2(v, r):  # H2_v(k r) / exp(-i k b): hankel2e = H2 exp(i z)
        return hankel2e(v, k * r) * np.exp(-1j * k * (r - b))

    A, B = np.linalg.solve(np.array([[h1(0, a), h2(0, a)], [h1(0, b), h2(0, b)]]), [-1.0, -1.0])
    # u = G/(i w rho) (1 + A H1_0 + B H2_0); integral of r Z0(k r) dr = r Z1(k r) / k
    integral = np.pi * (b**2 - a**2) + 2 * np.pi / k * (A * (b * h1(1, b) - a * h1(1, a))
                                                        + B * (b * h2(1, b) - a * h2(1, a)))
    return complex(1j * x * density / integral)


def _annulus_mp(a: float, b: float, x: float, density: float, nu: float) -> complex:
    import mpmath

    with mpmath.workdps(40):
        ma, mb = mpmath.mpf(a), mpmath.mpf(b)
        k = mpmath.exp(0.75j * mpmath.pi) * mpmath.sqrt(mpmath.mpf(x) / nu)
        ja, ya = mpmath.besselj(0, k * ma), mpmath.bessely(0, k * ma)
        jb, yb = mpmath.besselj(0, k * mb), mpmath.bessely(0, k * mb)
        det = ja * yb - ya * jb  # A ja + B ya = -1, A jb + B yb = -1 by Cramer's rule
        A, B = (ya - yb) / det, (jb - ja) / det
        integral = mpmath.pi * (mb**2 - ma**2) + 2 * mpmath.pi / k * (
            A * (mb * mpmath.besselj(1, k * mb) - ma * mpmath.besselj(1, k * ma))
            + B * (mb * mpmath.bessely(1, k * mb) - ma * mpmath.bessely(1, k * ma)))
        return complex(1j * x * density / integral)


def slot(gap: float, width: float, omega, density: float, viscosity: float) -> np.ndarray:
    """Z'(w) of flow between parallel plates `gap` apart over `width` [m] (no side walls)."""
    w = _omega(omega)
    out = np.empty(w.shape, dtype=complex)
    steady = w == 0
    out[steady] = 12 * viscosity / (width * gap**3)
    ww = w[~steady]
    s = np.sqrt(1j * ww * density / viscosity) * gap / 2
    small = np.abs(s) < 0.1  # 1 - tanh(s)/s = s^2/3 - 2 s^4/15 + 17 s^6/315 - ..., cancels for small s
    shape = np.where(small, s**2 / 3 - 2 * s**4 / 15 + 17 * s**6 / 315 - 62 * s**8 / 2835,
                     1 - np.tanh(s) / np.where(small, 1, s))
    out[~steady] = 1j * ww * density / (width * gap * shape)
    return out if out.ndim else complex(out)


def womersley_number(radius: float, omega: float, density: float, viscosity: float) -> float:
    """Wo = a sqrt(w rho / mu)."""
    return float(radius * np.sqrt(omega * density / viscosity))


__all__ = ["circle", "rectangle", "rectangle_double_series", "annulus", "slot", "womersley_number"]
