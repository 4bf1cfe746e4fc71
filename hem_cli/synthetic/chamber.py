"""SYNTHETIC chamber data of the example mount (not measurements).

Upper chamber P–V: V(P) = a P - b P^2 on a uniform grid P = 0..100 kPa (101 points), mild softening
(the tangent at 100 kPa is 0.85 a). a is chosen so the least-squares line of the noise-free curve
over all grid points has slope exactly C1 = EXAMPLE_MOUNT["C1"] (1.6e5 mm^5/N): "true C1".
Lower chamber P–V: the same form with 0.97 end tangent, P = 0..2 kPa (81 points), true C2 = EXAMPLE_MOUNT["C2"].
Piston: V_r(x) = Ap x (1 - 0.3 exp(-(x/x1)^2)), x1 = 0.7 mm, x = -6..6 mm (61 points): Ap(x) = V/x is
0.7 Ap at x = 0 and Ap within 3e-4 for |x| >= 2 mm; true Ap = EXAMPLE_MOUNT["Ap"] (8e-3 m^2).
Noise: Gaussian on the volume, standard deviation noise * max |V| (default 1%).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hem_cli.synthetic import EXAMPLE_MOUNT

SEED = 20062


@dataclass(frozen=True)
class Curve:
    x: np.ndarray  # pressure [Pa] or displacement [m]
    volume: np.ndarray  # [m^3], with noise
    volume_true: np.ndarray  # [m^3], noise-free
    truth: dict = field(default_factory=dict)


def _softening(C: float, p_max: float, n: int, end_ratio: float) -> tuple[np.ndarray, float, float]:
    p = np.linspace(0.0, p_max, n)
    c = (1 - end_ratio) / (2 * p_max)  # b / a, so dV/dP(p_max) = end_ratio * a
    s2 = np.polyfit(p, p**2, 1)[0]
    a = C / (1 - c * s2)
    return p, float(a), float(c * a)


def generate_pv(seed: int = SEED, *, C: float = EXAMPLE_MOUNT["C1"], p_max: float = 1e5, n: int = 101,
                end_ratio: float = 0.85, noise: float = 0.01) -> Curve:
    """P–V curve with true LS slope C over the whole grid; see the module docstring."""
    rng = np.random.default_rng(seed)
    p, a, b = _softening(C, p_max, n, end_ratio)
    v_true = a * p - b * p**2
    v = v_true + rng.normal(0.0, noise * np.abs(v_true).max(), p.size)
    return Curve(p, v, v_true, {"C": C, "a": a, "b": b, "p_max": p_max, "seed": seed,
                                "noise_std": noise * float(np.abs(v_true).max())})


def generate_lower_pv(seed: int = SEED + 1, *, noise: float = 0.01) -> Curve:
    """Lower-chamber P–V, true C2 = EXAMPLE_MOUNT["C2"] over 0..2 kPa."""
    return generate_pv(seed, C=EXAMPLE_MOUNT["C2"], p_max=2e3, n=81, end_ratio=0.97, noise=noise)


def piston_volume(x, Ap: float, x1: float = 0.7e-3):
    """Noise-free displaced volume V_r(x) = Ap x (1 - 0.3 exp(-(x/x1)^2)) [m^3]."""
    x = np.asarray(x, dtype=float)
    return Ap * x * (1 - 0.3 * np.exp(-((x / x1) ** 2)))


def generate_piston(seed: int = SEED + 2, *, Ap: float = EXAMPLE_MOUNT["Ap"], x_max: float = 6e-3,
                    n: int = 61, noise: float = 0.01) -> Curve:
    """Piston curve x_r = -x_max..x_max, V_r with Ap(x) = Ap beyond 2 mm; see the module docstring."""
    rng = np.random.default_rng(seed)
    x = np.linspace(-x_max, x_max, n)
    v_true = piston_volume(x, Ap)
    v = v_true + rng.normal(0.0, noise * np.abs(v_true).max(), x.size)
    return Curve(x, v, v_true, {"Ap": Ap, "x1": 0.7e-3, "seed": seed,
                                "noise_std": noise * float(np.abs(v_true).max())})


def _write(path: Path, header: str, columns: str, x_scale: float, x, v) -> Path:
    rows = "\n".join(f"{xi * x_scale:.6g},{vi * 1e9:.6g}" for xi, vi in zip(x, v))
    path.write_text(header + columns + "\n" + rows + "\n")
    return path


def write_examples(directory) -> list[Path]:
    """Write chamber_pv.csv, lower_pv.csv (pressure [kPa], volume [mm^3]) and chamber_piston.csv
    (displacement [mm], volume [mm^3]) into `directory`; return the paths."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    pv, lo, pi = generate_pv(), generate_lower_pv(), generate_piston()
    paths = []
    for name, c, what, cname in ((("chamber_pv.csv", pv, "upper", "C1")), ("lower_pv.csv", lo, "lower", "C2")):
        t = c.truth
        gen = "generate_pv" if what == "upper" else "generate_lower_pv"
        header = (
            f"# SYNTHETIC {what}-chamber pressure-volume curve, not a measurement: "
            f"hem_cli.synthetic.chamber.{gen}(seed={t['seed']}); V = a P - b P^2 "
            f"(a = {t['a'] * 1e15:.6g} mm^5/N, b = {t['b'] * 1e21:.6g} mm^7/N^2), "
            f"true {cname} = {t['C'] * 1e15:g} mm^5/N = LS slope of the noise-free curve over "
            f"0..{t['p_max'] * 1e-3:g} kPa; volume noise std {t['noise_std'] * 1e9:.4g} mm^3\n"
        )
        paths.append(_write(d / name, header, "pressure [kPa],volume [mm^3]", 1e-3, c.x, c.volume))
    t = pi.truth
    header = (
        f"# SYNTHETIC rubber-spring piston curve (zero chamber pressure), not a measurement: "
        f"hem_cli.synthetic.chamber.generate_piston(seed={t['seed']}); V = Ap x (1 - 0.3 exp(-(x/0.7 mm)^2)), "
        f"true Ap = {t['Ap']:g} m^2 (V/x within 0.03% of Ap for |x| >= 2 mm); "
        f"volume noise std {t['noise_std'] * 1e9:.4g} mm^3\n"
    )
    paths.append(_write(d / "chamber_piston.csv", header, "displacement [mm],volume [mm^3]", 1e3, pi.x, pi.volume))
    return paths
