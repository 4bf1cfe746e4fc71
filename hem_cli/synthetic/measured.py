"""A SYNTHETIC "test-rig" dynamic-stiffness sweep of the example mount (for --measured, calibrate).

The nonlinear LP model with the true parameters of EXAMPLE_MOUNT (the rubber a Maxwell chain of
4 deg, decoupler with contact: stop), at the two usual test regimes, 1-50 Hz at 1 mm and 20-200 Hz at 0.1 mm peak,
25 log-spaced points each, with seeded measurement noise: 1 % (relative, Gaussian) on Kd and
0.3 deg on the loss angle. `measured_sweep.csv` is the settled state (`core.sweep`);
`measured_stepped.csv` a stepped-sine test (`core.stepped`, STEPPED: up, 20-cycle dwell, K* over
the last 5), its protocol stated in its header.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hem_cli.synthetic import EXAMPLE_MOUNT

REGIMES = ((1.0, 50.0, 1e-3), (20.0, 200.0, 1e-4))  # (f_lo [Hz], f_hi [Hz], amplitude [m])
POINTS = 25
SEED = 20068
STEPPED_SEED = 20069


def stepped_protocol():
    from hem_cli.core.stepped import Protocol

    return Protocol(direction="up", dwell=20, measure=5)


def true_chain():
    """The example rubber's Maxwell chain: 4 deg, |K*| = Kr at 10 Hz (`core.rubber.fit_loss_angle`)."""
    import math

    from hem_cli.core.rubber import fit_loss_angle

    m = EXAMPLE_MOUNT
    return fit_loss_angle(math.radians(m["loss_angle_rubber_deg"]), m["Kr"], m["chain_frequency"]).chain


def hysteretic_params():
    """The example mount with its rubber hysteretic (loss factor tan 4 deg): its truth before the
    chain, for the tests of that form."""
    from hem_cli.core.lp_model import Decoupler, LPParams

    m = EXAMPLE_MOUNT
    return LPParams(Kr=m["Kr"], Br=0.0, loss_factor=m["loss_factor"], Ap=m["Ap"], C1=m["C1"], C2=m["C2"], Ii=m["Ii"],
                    Ri1=m["Ri1"], Ri2=m["Ri2"],
                    decoupler=Decoupler(Id=m["Id"], Rd1=m["Rd1"], Rd2=m["Rd2"], Ad=m["Ad"], gap=m["gap"], E=m["E"],
                                        gamma=m["gamma"], contact=m["contact"]))


def true_params():
    """The example mount's truth: its rubber the Maxwell chain of 4 deg (`true_chain`)."""
    from dataclasses import replace

    return replace(hysteretic_params(), loss_factor=None, chain=true_chain())


def generate(seed: int = SEED, kd_noise: float = 0.01, phase_noise_deg: float = 0.3, protocol=None, params=None):
    """(frequency [Hz], amplitude [m], K_dyn [N/m], loss_angle [deg]) rows, noisy, amplitude-major:
    the settled sweep, or the stepped test of `protocol` (a core.stepped.Protocol); params
    default true_params()."""
    from hem_cli.core.stepped import stepped_sweep
    from hem_cli.core.sweep import sweep

    rng = np.random.default_rng(seed)
    params = true_params() if params is None else params
    rows = []
    for lo, hi, amp in REGIMES:
        f = np.geomspace(lo, hi, POINTS)
        r = (sweep(params, f, np.array([amp])) if protocol is None
             else stepped_sweep(params, f, np.array([amp]), protocol))
        if not r.converged.all():
            raise RuntimeError(f"the true model did not converge at {f[~r.converged]} Hz, {amp * 1e3:g} mm")
        kd = r.K_dyn * (1.0 + kd_noise * rng.standard_normal(f.size))
        phi = r.loss_angle + phase_noise_deg * rng.standard_normal(f.size)
        rows.append(np.column_stack([f, np.full(f.size, amp), kd, phi]))
    return np.vstack(rows)


def write_examples(directory) -> list[Path]:
    from hem_cli.io.protocol import protocol_line

    out = []
    for name, seed, protocol in (("measured_sweep.csv", SEED, None),
                                 ("measured_stepped.csv", STEPPED_SEED, stepped_protocol())):
        path = Path(directory) / name
        rows = generate(seed, protocol=protocol)
        what = "sweep" if protocol is None else f"test ({protocol.describe()})"
        lines = [f"# SYNTHETIC test-rig {what}: hem_cli.synthetic.measured.generate(seed={seed}), true "
                 "EXAMPLE_MOUNT parameters, noise 1% on Kd and 0.3 deg on the loss angle"]
        lines += [] if protocol is None else [f"# {protocol_line(protocol)}"]
        lines.append("frequency [Hz],amplitude [mm],K_dyn [N/mm],loss_angle [deg]")
        lines += [f"{f:.6g},{a * 1e3:g},{kd / 1e3:.6g},{phi:.4f}" for f, a, kd, phi in rows]
        path.write_text("\n".join(lines) + "\n")
        out.append(path)
    return out
