"""The numerical options of the orbit solver, in one checked record."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError

__all__ = ["OrbitOptions"]


@dataclass(frozen=True)
class OrbitOptions:
    """How the settled periodic state is solved (`core.orbits`), checked once, on construction.

    rtol : periodicity tolerance, max over states of |y(T) - y(0)| / scale (scale = the state's
        linearised amplitude, the plate's capped at gap), in (0, 0.01).
    ktol : relative change of K* under step doubling below which a grid is kept, in (0, 0.1).
    steps_per_period : initial SDIRK2 steps per period, a multiple of 4, >= 16.
    max_steps : the most steps per period a grid is refined to, >= steps_per_period.
    test_cycles : cycles of the long test whose settled state is reported: an orbit is stable
        when a small offset grows less than tenfold over them (threshold 10^(1/test_cycles)).
    """

    rtol: float = 1e-9
    ktol: float = 1e-3
    steps_per_period: int = 512
    max_steps: int = 8192
    test_cycles: float = 1000.0

    def __post_init__(self):
        if not (np.isfinite(self.rtol) and 0 < self.rtol < 1e-2):
            raise InputError(f"rtol = {self.rtol:g} must be in (0, 0.01)")
        if int(self.max_steps) < int(self.steps_per_period):
            raise InputError(f"max_steps = {self.max_steps} must be >= steps_per_period = {self.steps_per_period}")
        N = int(self.steps_per_period)
        if N < 16 or N % 4:
            raise InputError(f"steps_per_period = {N} must be a multiple of 4, >= 16")
        if not (np.isfinite(self.ktol) and 0 < self.ktol < 0.1):
            raise InputError(f"ktol = {self.ktol:g} must be in (0, 0.1)")

    @property
    def threshold(self) -> float:
        """The largest |Floquet multiplier| of a stable orbit: 10^(1/test_cycles)."""
        return 10.0 ** (1.0 / self.test_cycles)
