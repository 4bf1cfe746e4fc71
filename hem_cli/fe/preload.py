"""Ks, C1 and Ap of the rubber spring over its preload (extra [fe], felupe).

A mount's spring works about its static deflection: Ks, C1 and Ap of the LP model are those of the
preloaded shape. For each preload F (compression > 0; 0 is the unloaded spring):
- x0 = `model.static_deflection` (the FE stiffness curve at p = 0 reaches F there; x0 = 0 for F = 0);
- Ks = dF/dx at F, the tangent of that curve (`core.stiffness.static_stiffness(at_force=F)`; for
  F = 0 the tangent at x = 0 of a run to `stroke`);
- C1 and Ap from `model.fe_chamber` started at x0: C1 = dV/dp, the line over the P-V run
  (`core.chamber.chamber_compliance`), Ap = mean V_r/x over the piston run from x0
  (`core.chamber.piston_area`), as `hem fe stiffness --preload` and `hem fe chamber --preload` give.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PreloadTable:
    """preload [N], deflection [m] (x0), Ks [N/m], C1 [m^5/N], Ap [m^2], arrays over the preloads."""

    preload: np.ndarray
    deflection: np.ndarray
    Ks: np.ndarray
    C1: np.ndarray
    Ap: np.ndarray


def spring_at_preload(geometry, mu, alpha, preload: float, *, mesh="medium", steps: int = 8, pressure: float = 50e3,
                      pressure_steps: int = 5, stroke: float = 4e-3, **fe) -> tuple[float, float, float, float]:
    """(x0 [m], Ks [N/m], C1 [m^5/N], Ap [m^2]) at one preload [N] (module docstring); fe : bulk,
    max_cutbacks, order as for `model.fe_stiffness`."""
    from hem_cli.core.chamber import chamber_compliance, piston_area
    from hem_cli.core.stiffness import static_stiffness
    from hem_cli.fe.model import fe_chamber, fe_stiffness, static_deflection

    if preload:
        x0, run = static_deflection(geometry, mu, alpha, preload, mesh=mesh, steps=steps, **fe)
        ks = static_stiffness(run.displacement, run.force, at_force=preload).Ks
    else:
        x0, run = 0.0, fe_stiffness(geometry, mu, alpha, stroke, mesh=mesh, steps=steps, **fe)
        ks = static_stiffness(run.displacement, run.force, at=0.0).Ks
    pv, piston = fe_chamber(geometry, mu, alpha, pressure=pressure, stroke=stroke, mesh=mesh, steps=pressure_steps,
                            piston_steps=steps, preload_displacement=x0, **fe)
    c1 = chamber_compliance(pv.pressure, pv.volume).C
    ap = piston_area(piston.displacement, piston.displaced_volume, min_displacement=0.0).Ap
    return float(x0), float(ks), float(c1), float(ap)


def preload_table(geometry, mu, alpha, preloads, **kwargs) -> PreloadTable:
    """`spring_at_preload` at each of `preloads` [N]."""
    rows = np.array([spring_at_preload(geometry, mu, alpha, float(f), **kwargs) for f in preloads])
    return PreloadTable(preload=np.asarray(preloads, dtype=float), deflection=rows[:, 0], Ks=rows[:, 1],
                        C1=rows[:, 2], Ap=rows[:, 3])


__all__ = ["PreloadTable", "spring_at_preload", "preload_table"]
