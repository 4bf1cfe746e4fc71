"""Cavitation in the upper chamber: where the LP model's incompressible fluid stops being one.

The LP model's pressures are deviations from the static level (`core.sweep`). The upper chamber's
absolute pressure is

    p1(t) = ATMOSPHERE + p_static + P1(t),   p_static = Ap F0 / (Ks (C1 + C2) + Ap^2)

where F0 is the static preload the mount carries (compression positive). At rest both chambers
share p_static (no flow through the track), the fluid displaced by the rubber's static deflection
x0 fills the two compliances, Ap x0 = (C1 + C2) p_static, and the force balance is
F0 = Ks x0 + Ap p_static; a compliant bellows (C2 >> C1) keeps p_static small. When p1 falls
below the fluid's vapour pressure the fluid boils (cavitates): the chamber then holds vapour, the
model's P1 (which goes on falling, even below vacuum) is not what the mount does, and the mount
is softer and noisier than predicted. The check is a warning, not a refusal.
"""

from __future__ import annotations

import numpy as np

ATMOSPHERE = 101_325.0  # [Pa] standard atmosphere, the pressure the mount is filled and sealed at
# [Pa] 50 % (by mass) ethylene glycol in water at 20 C, by Raoult's law: water mole fraction
# 0.775 x 2.34 kPa (water's vapour pressure at 20 C)
WATER_GLYCOL_VAPOUR_PRESSURE = 1.8e3


def static_pressure(preload: float, Ks: float, Ap: float, C1: float, C2: float) -> float:
    """The chambers' gauge pressure at rest under the static preload F0 [N] (module docstring)."""
    return Ap * preload / (Ks * (C1 + C2) + Ap * Ap)


def absolute_minimum(P1_min, p_static: float = 0.0):
    """The upper chamber's lowest absolute pressure [Pa] from the model's P1 minimum (gauge)."""
    return ATMOSPHERE + p_static + np.asarray(P1_min, float)


def cavitates(P1_min, p_static: float = 0.0, vapour_pressure: float = WATER_GLYCOL_VAPOUR_PRESSURE):
    """True where the upper chamber's absolute pressure falls below the vapour pressure (nan: False)."""
    return absolute_minimum(P1_min, p_static) < vapour_pressure
