"""The complex stiffness over a frequency x amplitude grid, laid out for a multibody bushing.

A bushing that interpolates frequency- and amplitude-dependent stiffness and damping reads, per
(amplitude, frequency) node: the storage stiffness K' = Re K*, the loss stiffness K'' = Im K*, or
equivalently the dynamic stiffness Kd = |K*| and the loss angle atan2(K'', K'), and the equivalent
viscous damping c = K'' / w (w = 2 pi f). K* = F1/X1 at x = X sin(wt), X the peak, from
`hem_cli.core.sweep.sweep` (the settled periodic state, DESIGN 4.2), so every node carries its
`state` and `converged` flags too. Grids are amplitude-major: value[i][j] at amplitude[i],
frequency[j].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.core.lp_model import LPParams
from hem_cli.core.sweep import SweepResult, sweep

__all__ = ["StiffnessTable", "stiffness_table", "TABLE_SCHEMA"]

TABLE_SCHEMA = "hem.stiffness-table/1"


@dataclass(frozen=True)
class StiffnessTable:
    """A sweep on a full frequency x amplitude grid.

    frequency : (nf,) [Hz]   amplitude : (na,) [m], peaks
    result : the SweepResult of the grid, flat in amplitude-major order (as `sweep` returns it)
    """

    frequency: np.ndarray
    amplitude: np.ndarray
    result: SweepResult

    def grid(self, name: str) -> np.ndarray:
        """A SweepResult field (or "damping", K'' / w [N s/m]) as an (na, nf) array."""
        r = self.result
        if name == "damping":
            values = r.K_loss / (2 * np.pi * r.frequency)
        else:
            values = np.asarray(getattr(r, name))
        return values.reshape(self.amplitude.size, self.frequency.size)

    def to_frame(self):
        """One row per node, SI columns (frequency [Hz], amplitude [m], stiffnesses [N/m],
        loss_angle [deg], damping [N s/m], state, converged)."""
        import pandas as pd

        r = self.result
        return pd.DataFrame({"frequency": r.frequency, "amplitude": r.amplitude, "K_storage": r.K_storage,
                             "K_loss": r.K_loss, "K_dyn": r.K_dyn, "loss_angle": r.loss_angle,
                             "damping": r.K_loss / (2 * np.pi * r.frequency), "state": r.state,
                             "converged": r.converged})

    def to_document(self, *, sweep_commands=(), provenance=None) -> dict:
        """The JSON document (schema hem.stiffness-table/1): axes and grids in SI, each with its
        unit; plain Python types only."""
        def grid(name):
            g = self.grid(name)
            return [[float(v) for v in row] for row in g]

        quantities = {
            "K_storage": {"unit": "N/m", "description": "storage stiffness Re K*", "values": grid("K_storage")},
            "K_loss": {"unit": "N/m", "description": "loss stiffness Im K*", "values": grid("K_loss")},
            "K_dyn": {"unit": "N/m", "description": "dynamic stiffness |K*|", "values": grid("K_dyn")},
            "loss_angle": {"unit": "deg", "description": "atan2(Im K*, Re K*)", "values": grid("loss_angle")},
            "damping": {"unit": "N*s/m", "description": "equivalent viscous damping Im K* / (2 pi f)",
                        "values": grid("damping")},
            "state": {"unit": None, "description": "the state each node reports (hem sweep)",
                      "values": [[str(v) for v in row] for row in self.grid("state")]},
            "converged": {"unit": None, "description": "false where the number is not computed to tolerance",
                          "values": [[bool(v) for v in row] for row in self.grid("converged")]},
        }
        return {
            "schema": TABLE_SCHEMA,
            "layout": "values[i][j] at amplitude[i] and frequency[j]",
            "convention": "x = X sin(2 pi f t), X the peak; K* = F1/X1, the first Fourier coefficients over "
                          "whole cycles of the settled periodic state; F positive in compression",
            "frequency": {"unit": "Hz", "values": [float(v) for v in self.frequency]},
            "amplitude": {"unit": "m", "values": [float(v) for v in self.amplitude]},
            "quantities": quantities,
            "method": self.result.method,
            "sweep_commands": list(sweep_commands),
            "provenance": provenance or {},
        }


def stiffness_table(params: LPParams, frequencies_hz, amplitudes_m, **sweep_options) -> StiffnessTable:
    """K* of the LP model on the grid frequencies_hz [Hz] x amplitudes_m [m] (peaks), by
    `sweep(params, frequencies_hz, amplitudes_m, **sweep_options)`."""
    result = sweep(params, frequencies_hz, amplitudes_m, **sweep_options)
    f = np.atleast_1d(np.asarray(frequencies_hz, float))
    a = np.atleast_1d(np.asarray(amplitudes_m, float))
    return StiffnessTable(f, a, result)
