"""The frequency band of the LP model: every frequency hem takes, on the command line or in a
measured sweep, lies in [F_MIN_HZ, F_MAX_HZ] = [0.1 Hz, 1 kHz]. Below 0.1 Hz a test is
quasi-static (the fluid does nothing an LP model could be calibrated on, and one period of the
sweep takes over 10 s of model time); above 1 kHz the rubber and the fluid have standing waves
(the chambers are no longer lumped) that the LP model does not have."""

from __future__ import annotations

__all__ = ["F_MIN_HZ", "F_MAX_HZ"]

F_MIN_HZ = 0.1
F_MAX_HZ = 1000.0
