"""SYNTHETIC force–displacement test loop of the example mount's rubber spring (not a measurement).

Loading branch (noise-free):  F_L(x) = k1 x + k3 x^3, x = 0..X (X = 8 mm, uniform grid),
with mild progressive stiffening: the tangent at X is 1.25 k1, i.e. k3 = 0.25 k1 / (3 X^2).
k1 is chosen so that the least-squares line of the noise-free loading branch over all its grid
points has slope exactly Ks = EXAMPLE_MOUNT["Ks"] (290.3 N/mm): that is what "true Ks" means.
Unloading branch: F_U(x) = F_L(x) - 4 H (x/X)(1 - x/X), x = X..0, so the loop encloses
energy (2/3) H X [J] and the largest force gap is H at x = X/2.
Noise: Gaussian on the force, standard deviation noise * max F_L (default 1%); displacement exact.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hem_cli.synthetic import EXAMPLE_MOUNT

SEED = 20061


@dataclass(frozen=True)
class SpringData:
    displacement: np.ndarray  # [m], loading 0..X then unloading X..0 (turning point once)
    force: np.ndarray  # [N], with noise
    force_true: np.ndarray  # [N], noise-free
    n_loading: int  # samples 0..n_loading-1 are the loading branch (turning point included)
    truth: dict = field(default_factory=dict)


def loading_curve(x, k1: float, k3: float):
    """Noise-free loading force F_L(x) = k1 x + k3 x^3 [N]."""
    return k1 * x + k3 * x**3


def coefficients(Ks: float, x_max: float, n: int) -> tuple[float, float]:
    """(k1, k3) so that the LS line of F_L over the uniform grid 0..x_max (n points) has slope Ks
    and the tangent at x_max is 1.25 k1."""
    x = np.linspace(0.0, x_max, n)
    s3 = np.polyfit(x, x**3, 1)[0]  # LS slope of x^3 on the grid (0.9 x_max^2 for a fine grid)
    c = 0.25 / (3 * x_max**2)  # k3 / k1
    k1 = Ks / (1 + c * s3)
    return float(k1), float(c * k1)


def generate_fd(
    seed: int = SEED,
    *,
    Ks: float = EXAMPLE_MOUNT["Ks"],
    x_max: float = 8e-3,
    n: int = 161,
    hysteresis_fraction: float = 0.06,
    noise: float = 0.01,
    loop: bool = True,
) -> SpringData:
    """A loading (and unloading, if `loop`) test of the rubber spring; see the module docstring.

    hysteresis_fraction : H / max F_L. noise : force noise std relative to max F_L.
    """
    rng = np.random.default_rng(seed)
    k1, k3 = coefficients(Ks, x_max, n)
    xl = np.linspace(0.0, x_max, n)
    fl = loading_curve(xl, k1, k3)
    fmax = float(fl.max())
    H = hysteresis_fraction * fmax
    if loop:
        xu = xl[::-1][1:]
        fu = loading_curve(xu, k1, k3) - 4 * H * (xu / x_max) * (1 - xu / x_max)
        x = np.concatenate([xl, xu])
        f_true = np.concatenate([fl, fu])
    else:
        x, f_true = xl, fl
    f = f_true + rng.normal(0.0, noise * fmax, x.size)
    truth = {
        "Ks": Ks,
        "k1": k1,
        "k3": k3,
        "x_max": x_max,
        "H": H if loop else 0.0,
        "energy": (2.0 / 3.0) * H * x_max if loop else 0.0,
        "work_loading": k1 * x_max**2 / 2 + k3 * x_max**4 / 4,
        "noise_std": noise * fmax,
        "seed": seed,
    }
    return SpringData(x, f, f_true, n, truth)


def tangent_true(x, k1: float, k3: float):
    """Analytic tangent dF_L/dx = k1 + 3 k3 x^2 [N/m]."""
    return k1 + 3 * k3 * np.asarray(x) ** 2


def write_examples(directory) -> list[Path]:
    """Write `spring_fd.csv` (displacement [mm], force [N]) into `directory`; return the paths."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    s = generate_fd()
    t = s.truth
    path = d / "spring_fd.csv"
    header = (
        f"# SYNTHETIC rubber-spring force-displacement loop, not a measurement: "
        f"hem_cli.synthetic.spring.generate_fd(seed={t['seed']}); "
        f"loading F = k1 x + k3 x^3 (k1 = {t['k1'] * 1e-3:.4f} N/mm, k3 = {t['k3'] * 1e-9:.6g} N/mm^3), "
        f"true Ks = {t['Ks'] * 1e-3:g} N/mm = LS slope of the noise-free loading branch over 0..8 mm; "
        f"unloading F - 4H(x/X)(1-x/X), H = {t['H']:.2f} N, loop energy {t['energy']:.4f} J; "
        f"force noise std {t['noise_std']:.2f} N\n"
    )
    rows = "\n".join(f"{xi * 1e3:.4f},{fi:.3f}" for xi, fi in zip(s.displacement, s.force))
    path.write_text(header + "displacement [mm],force [N]\n" + rows + "\n")
    return [path]
