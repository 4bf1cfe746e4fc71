"""Cross-checks of an identified fluid branch from its geometry: the inertia track's Ii and Ri1
from its length and cross-section (Eq. 11 and Poiseuille flow), the decoupler plate's Id from its
mass and area (the plate alone: the fluid moving with it makes the identified Id larger).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError

__all__ = ["TrackGeometryEstimate", "DecouplerMassEstimate", "track_geometry_estimate", "decoupler_mass_estimate"]


@dataclass(frozen=True)
class TrackGeometryEstimate:
    """Ii = rho L / A [kg/m^4] (Eq. 11); Ri1 = 8 mu L / (pi r^4) [N*s/m^5], A = pi r^2 (Poiseuille)."""

    Ii: float
    Ri1: float
    radius: float


@dataclass(frozen=True)
class DecouplerMassEstimate:
    """Id = m / Ad^2 [kg/m^4]: the plate alone (the fluid moving with it makes the identified Id larger)."""

    Id: float


def track_geometry_estimate(length: float, area: float, density: float, viscosity: float) -> TrackGeometryEstimate:
    """Cross-check of the inertia track from geometry.

    length [m], area [m^2] (cross-section), density [kg/m^3], viscosity [Pa*s].
    Ii = density length / area; Ri1 = 8 viscosity length / (pi r^4) with r = sqrt(area / pi).
    """
    for name, v in (("length", length), ("area", area), ("density", density), ("viscosity", viscosity)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a positive number, got {v:g}")
    r = math.sqrt(area / math.pi)
    return TrackGeometryEstimate(density * length / area, 8.0 * viscosity * length / (math.pi * r**4), r)


def decoupler_mass_estimate(mass: float, area: float) -> DecouplerMassEstimate:
    """Id = mass / area^2; mass [kg] of the plate, area [m^2] Ad."""
    for name, v in (("mass", mass), ("area", area)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a positive number, got {v:g}")
    return DecouplerMassEstimate(mass / area**2)
