"""Cavitation in the upper chamber: the flag (where the LP model's incompressible fluid stops being
one) and the model (`chamber.cavitation: model`: a gas-vapour bubble that keeps the pressure above
the vapour pressure).

The LP model's pressures are deviations from the static level (`core.sweep`). The upper chamber's
absolute pressure is

    p1(t) = ATMOSPHERE + p_static + P1(t),   p_static = Ap F0 / (Ks (C1 + C2) + Ap^2)

where F0 is the static preload the mount carries (compression positive). At rest both chambers
share p_static (no flow through the track), the fluid displaced by the rubber's static deflection
x0 fills the two compliances, Ap x0 = (C1 + C2) p_static, and the force balance is
F0 = Ks x0 + Ap p_static; a compliant bellows (C2 >> C1) keeps p_static small.

Flag (`chamber.cavitation: flag`, the default): where p1 falls below the fluid's vapour pressure
p_v the fluid boils; the model's P1 goes on falling (even below vacuum), which is not what the
mount does. The check is a warning, not a refusal.

Model (`chamber.cavitation: model`): the upper chamber holds a bubble of free (entrained,
undissolved) gas together with the fluid's vapour at saturation, the entrained-gas chamber of
hydraulic system simulation (e.g. MathWorks Simscape, Constant Volume Hydraulic Chamber: liquid
with a relative gas content at atmospheric pressure, polytropic gas) with the vapour's partial
pressure added. The gas is isothermal (n = 1: a bubble of a fraction of a cm^3 exchanges heat
with the fluid within a period) and keeps its mass (no dissolution or release of dissolved gas:
their time constants, seconds, are longer than a period); the vapour is at saturation at every
instant (evaporation and condensation are fast). The gas's partial pressure is p1 - p_v, so

    V_g(p1) = V_a (p_atm - p_v) / (p1 - p_v),         V_a the gas volume at atmospheric pressure,

which grows without bound as p1 approaches p_v: the pressure cannot fall below the vapour
pressure, and the chamber fills with vapour and gas instead (the cavity). The gas adds the
compliance C_g = -dV_g/dp1 to the wall's C1 and changes the liquid balance of the upper chamber:

    (C1 + C_g(P1)) dP1/dt = Ap dx/dt - Qi - Qd,
    C1 P1 - dV(P1) + C2 P2 - Ap x = 0,       dV(P1) = V_g(P1) - V_g(0) the gas released from rest,

the invariant that eliminates P2 (the fluid's mass from rest). For Newton iterates (and only for
them: the bubble keeps the solution above p_v) the law is extended smoothly below p_v: with
s = p1 - p_v, V_g = G / s_eff(s), G = V_a (p_atm - p_v) [Pa m^3], and
s_eff = (s + sqrt(s^2 + 4 eps^2)) / 2, which is s to within eps^2 / s above p_v and positive
everywhere; eps = CAVITY_SMOOTH (p_atm + p_static - p_v). Then, with r = sqrt(s^2 + 4 eps^2),
C_g = G / (s_eff r) and dC_g/dP1 = -2 G / r^3 (`gas_release`).

Defaults: V_a = DEFAULT_GAS_VOLUME = 0.1 cm^3 (0.1-0.2 % of an upper chamber of 50-100 cm^3, a
vacuum-filled mount; `chamber.gas_volume`), p_v the fluid's vapour pressure (`fluid.vapour_pressure`,
default water-glycol's). At rest the gas adds C_g(0) ~ V_a / (p_atm - p_v) = 1.0e-12 m^5/N, 0.6 %
of the example mount's C1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ATMOSPHERE = 101_325.0  # [Pa] standard atmosphere, the pressure the mount is filled and sealed at
# [Pa] 50 % (by mass) ethylene glycol in water at 20 C, by Raoult's law: water mole fraction
# 0.775 x 2.34 kPa (water's vapour pressure at 20 C)
WATER_GLYCOL_VAPOUR_PRESSURE = 1.8e3
CAVITATION_MODES = ("flag", "model")
DEFAULT_GAS_VOLUME = 1e-7  # [m^3] free gas in the upper chamber at atmospheric pressure (0.1 cm^3)
CAVITY_SMOOTH = 1e-4  # eps / (p_atm + p_static - p_v): the smoothing of the law below p_v


def static_pressure(preload: float, Ks: float, Ap: float, C1: float, C2: float) -> float:
    """The chambers' gauge pressure at rest under the static preload F0 [N] (module docstring)."""
    return Ap * preload / (Ks * (C1 + C2) + Ap * Ap)


def absolute_minimum(P1_min, p_static: float = 0.0):
    """The upper chamber's lowest absolute pressure [Pa] from the model's P1 minimum (gauge)."""
    return ATMOSPHERE + p_static + np.asarray(P1_min, float)


CAVITY_GROWTH = 10.0  # the model's bubble this many times its volume at rest: the chamber holds a cavity


def cavity_pressure(vapour_pressure: float, p_static: float = 0.0) -> float:
    """The absolute pressure [Pa] below which the cavitation model's bubble is more than
    CAVITY_GROWTH times its volume at rest (p1 - p_v < (p_atm + p_static - p_v) / CAVITY_GROWTH):
    where a set with `chamber.cavitation: model` is flagged (its pressure never falls below p_v)."""
    return vapour_pressure + (ATMOSPHERE + p_static - vapour_pressure) / CAVITY_GROWTH


def cavitates(P1_min, p_static: float = 0.0, vapour_pressure: float = WATER_GLYCOL_VAPOUR_PRESSURE,
              modelled: bool = False):
    """True where the upper chamber cavitates (nan: False): its absolute pressure falls below the
    vapour pressure, or with the cavitation model (modelled) below `cavity_pressure`."""
    limit = cavity_pressure(vapour_pressure, p_static) if modelled else vapour_pressure
    return absolute_minimum(P1_min, p_static) < limit


@dataclass(frozen=True)
class Cavitation:
    """The gas-vapour bubble of the upper chamber (module docstring), SI.

    gas_volume : float [m^3]  free gas volume V_a at atmospheric pressure (> 0)
    vapour_pressure : float [Pa]  the fluid's vapour pressure p_v (>= 0, below p_atm + p_static)
    static_pressure : float [Pa]  the chambers' gauge pressure at rest (`static_pressure`)
    """

    gas_volume: float = DEFAULT_GAS_VOLUME
    vapour_pressure: float = WATER_GLYCOL_VAPOUR_PRESSURE
    static_pressure: float = 0.0

    @property
    def G(self) -> float:
        """V_a (p_atm - p_v) [Pa m^3]: the gas's partial pressure times its volume."""
        return self.gas_volume * (ATMOSPHERE - self.vapour_pressure)

    @property
    def s0(self) -> float:
        """p_atm + p_static - p_v [Pa]: the absolute pressure at rest over the vapour pressure."""
        return ATMOSPHERE + self.static_pressure - self.vapour_pressure

    @property
    def eps(self) -> float:
        """The smoothing pressure of the law below p_v [Pa]."""
        return CAVITY_SMOOTH * self.s0

    def rest_compliance(self) -> float:
        """C_g at rest (P1 = 0) [m^5/N]: the gas's share of the linearised chamber compliance."""
        return float(gas_release(self, 0.0)[1])


def _s_eff(s, eps):
    """(s_eff, r) of the module docstring, without cancellation for s < 0."""
    r = np.sqrt(s * s + 4.0 * eps * eps)
    return np.where(s >= 0, 0.5 * (s + r), 2.0 * eps * eps / (r - s)), r


def gas_release(cav: Cavitation, P1):
    """(dV, C_g, dC_g/dP1) at gauge pressure P1 [Pa], elementwise: dV = V_g(P1) - V_g(0) [m^3]
    the gas released from rest, C_g = -dV_g/dP1 [m^5/N] its compliance and that compliance's
    derivative [m^5/(N Pa)] (module docstring)."""
    P1 = np.asarray(P1, float)
    se, r = _s_eff(cav.s0 + P1, cav.eps)
    se0, _ = _s_eff(np.asarray(cav.s0), cav.eps)
    G = cav.G
    return G / se - G / se0, G / (se * r), -2.0 * G / r ** 3
