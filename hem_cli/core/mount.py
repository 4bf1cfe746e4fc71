"""A mount as an experiment runs it: the LP model's parameters with its operating conditions.

`Mount(params, static_pressure, vapour_pressure)`: params the `lp_model.LPParams`;
static_pressure [Pa] the upper chamber's static gauge pressure under the mount's preload
(`cavitation.static_pressure`; 0 without a preload), vapour_pressure [Pa] the fluid's (default
water-glycol's). The model's pressures are deviations from the static level, so the conditions
do not enter the dynamics; they turn the lowest pressure of a sweep into an absolute one and say
where the fluid cavitates (`cavitation`). `params.mount_of` reads one from a parameter set.
"""

from __future__ import annotations

from dataclasses import dataclass

from hem_cli.core.cavitation import WATER_GLYCOL_VAPOUR_PRESSURE
from hem_cli.core.lp_model import LPParams

__all__ = ["Mount", "lp_of"]


@dataclass(frozen=True)
class Mount:
    """The LP parameters and the operating conditions of a mount (module docstring)."""

    params: LPParams
    static_pressure: float = 0.0
    vapour_pressure: float = WATER_GLYCOL_VAPOUR_PRESSURE

    @property
    def cavitation_modelled(self) -> bool:
        """The set carries the upper chamber's gas-vapour bubble (chamber.cavitation: model)."""
        return self.params.cavitation is not None


def lp_of(mount: Mount | LPParams) -> LPParams:
    """The LP parameters of a Mount (or the LPParams given)."""
    return mount.params if isinstance(mount, Mount) else mount
