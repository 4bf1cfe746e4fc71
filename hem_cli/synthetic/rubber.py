"""A SYNTHETIC dynamic test of the example mount's rubber spring alone (not a measurement), for
`hem stiffness --dynamic`.

The truth is the example rubber's Maxwell chain (`synthetic.measured.true_chain`: a constant 4 deg
loss angle, |K*| = Kr = 406.42 N/mm at 10 Hz), at 20 log-spaced frequencies 1-200 Hz and three
amplitudes (0.1, 0.5, 1 mm; the chain does not depend on amplitude), with seeded noise: 1 %
(relative, Gaussian) on Kd and 0.1 deg on the loss angle.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SEED = 20070
FREQUENCIES = np.geomspace(1.0, 200.0, 20)  # [Hz]
AMPLITUDES = (1e-4, 5e-4, 1e-3)  # [m] peak


def generate_dynamic(seed: int = SEED, kd_noise: float = 0.01, phase_noise_deg: float = 0.1) -> np.ndarray:
    """(frequency [Hz], amplitude [m], K_dyn [N/m], loss_angle [deg]) rows, noisy, amplitude-major."""
    from hem_cli.synthetic.measured import true_chain

    rng = np.random.default_rng(seed)
    K = true_chain().K(2 * np.pi * FREQUENCIES)
    rows = []
    for amp in AMPLITUDES:
        kd = np.abs(K) * (1.0 + kd_noise * rng.standard_normal(K.size))
        phi = np.degrees(np.angle(K)) + phase_noise_deg * rng.standard_normal(K.size)
        rows.append(np.column_stack([FREQUENCIES, np.full(K.size, amp), kd, phi]))
    return np.vstack(rows)


def write_examples(directory) -> list[Path]:
    """Write `rubber_dynamic.csv` into `directory`; return the paths."""
    path = Path(directory) / "rubber_dynamic.csv"
    lines = [f"# SYNTHETIC dynamic test of the rubber spring alone: hem_cli.synthetic.rubber.generate_dynamic(seed={SEED}), "
             "true rubber the Maxwell chain of 4 deg with |K*| = 406.42 N/mm at 10 Hz (synthetic.measured.true_chain), "
             "noise 1% on Kd and 0.1 deg on the loss angle",
             "frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]"]
    lines += [f"{f:.6g},{a * 1e3:g},{kd / 1e3:.6g},{phi:.4f}" for f, a, kd, phi in generate_dynamic()]
    path.write_text("\n".join(lines) + "\n")
    return [path]
