"""SYNTHETIC dynamic pressure-volume data of the example mount's upper chamber wall (not measurements).

The wall is a Maxwell chain on its volume stiffness (`core.wall`), K_w* = 1/C1 + sum_j k_j jw tau_j /
(1 + jw tau_j), C1 = EXAMPLE_MOUNT["C1"], one branch a decade (tau_j = 1 / (2 pi f_j), f_j = 0.1 Hz
.. 10 kHz) of k_j = 0.1 / C1 each: a rubber-like wall, loss angle about 4 deg over 1-200 Hz and
storage stiffness rising about 10 % a decade. The rig drives the chamber with a sine pressure of
20 kPa amplitude at 12 log-spaced frequencies 1..200 Hz and reads the volume's amplitude and lag:
noise 0.5 % on the volume amplitude, 0.1 deg on the phase (Gaussian, seeded).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hem_cli.core.wall import WallChain, chain_stiffness
from hem_cli.synthetic import EXAMPLE_MOUNT

SEED = 20065
C1 = EXAMPLE_MOUNT["C1"]
TRUTH = WallChain(k=tuple(0.1 / C1 for _ in range(6)), tau=tuple(1 / (2 * np.pi * 10.0 ** e) for e in range(-1, 5)))


def generate_pv_dynamic(seed: int = SEED, *, frequencies=np.geomspace(1.0, 200.0, 12), pressure: float = 20e3,
                        noise: float = 0.005, phase_noise_deg: float = 0.1):
    """(frequency [Hz], pressure amplitude [Pa], volume amplitude [m^3], phase [deg]) of the wall TRUTH."""
    rng = np.random.default_rng(seed)
    f = np.asarray(frequencies, float)
    K = chain_stiffness(C1, TRUTH, 2 * np.pi * f)
    V = pressure / np.abs(K) * (1 + noise * rng.standard_normal(f.size))
    phase = np.degrees(np.angle(K)) + phase_noise_deg * rng.standard_normal(f.size)
    return f, np.full(f.size, pressure), V, phase


def write_examples(directory) -> list[Path]:
    """Write chamber_pv_dynamic.csv (frequency [Hz], pressure [kPa], volume [mm^3], phase [deg])."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    f, P, V, phase = generate_pv_dynamic()
    header = ("# SYNTHETIC dynamic pressure-volume test of the upper chamber, not a measurement: "
              f"hem_cli.synthetic.wall.generate_pv_dynamic(seed={SEED}); sine pressure amplitude, the volume's "
              "amplitude and the phase by which the pressure leads it; true wall: C1 = 1.6e5 mm^5/N with one "
              "Maxwell branch a decade (0.1 Hz..10 kHz) of k = 0.1/C1\n")
    rows = "\n".join(f"{a:.6g},{b / 1e3:.6g},{c * 1e9:.6g},{e:.4f}" for a, b, c, e in zip(f, P, V, phase))
    path = d / "chamber_pv_dynamic.csv"
    path.write_text(header + "frequency [Hz],pressure [kPa],volume [mm^3],phase [deg]\n" + rows + "\n")
    return [path]
