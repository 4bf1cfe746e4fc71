"""Design quantities of a study (an inertia track's length, cross-section and bends; a decoupler
plate's mass and area) and the LP parameters they map to.

Inertia track (fluid density rho [kg/m^3], viscosity mu [Pa*s], length L [m], cross-section area
A [m^2], circular: hydraulic diameter D = sqrt(4 A / pi)):
- Ii  = rho L / A                                  fluid inertance of the column [kg/m^4]
- Ri1 = 8 pi mu L / A^2  (= 128 mu L / (pi D^4))   laminar (Hagen-Poiseuille) [N*s/m^5]
- Ri2 = rho / (2 A^2) (K_in + K_out + n K_bend)     minor losses, dp = K rho v^2 / 2 [N*s^2/m^8]
        + rho / (2 A^2) f L / D                     with flow "turbulent": the wall friction too
Limits (README, Design studies): the laminar term holds for Re = rho v D / mu below about 2300
and a developed profile (L > 0.05 Re D); Ii leaves out the end corrections (about 0.85 D of
added length per open end) and the oscillating boundary layer (Womersley number
D/2 sqrt(omega rho / mu) above ~3 flattens the profile). So where the base set has identified
values, each formula is scaled by a calibration factor, identified / formula at the base
geometry: the base design reproduces the identified set exactly, and a variant moves each
parameter by the ratio of the formulas.

Decoupler plate (mass m [kg], area Ad [m^2]): the plate moves with the fluid it displaces,
Qd = Ad dxd/dt, so its inertia m d^2xd/dt^2 = Ad dp reads dp = (m / Ad^2) dQd/dt:
- Id = m / Ad^2 [kg/m^4] (the fluid carried with the plate is left to the calibration factor),
- Ad = the plate area itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hem_cli.errors import InputError

# design quantity -> (SI unit, what it is); a study's variables and geometry: block use these names
QUANTITIES: dict[str, tuple[str, str]] = {
    "inertia_track.length": ("m", "length of the inertia track"),
    "inertia_track.area": ("m^2", "cross-section area of the inertia track (circular)"),
    "inertia_track.bends": ("1", "number of bends along the inertia track"),
    "decoupler.plate_mass": ("kg", "mass of the decoupler plate"),
    "decoupler.plate_area": ("m^2", "area of the decoupler plate (= decoupler.Ad)"),
}
# minor-loss coefficients, dp = K rho v^2 / 2: sharp-edged entry 0.5, exit into a chamber 1.0,
# a smooth 90-degree bend 0.3 (White, Fluid Mechanics, 7th ed., sect. 6.9); a study may set them
LOSS_DEFAULTS = {"entry_loss": 0.5, "exit_loss": 1.0, "bend_loss": 0.3}
FLOWS = ("laminar", "turbulent")
TRACK_KEYS = ("inertia_track.Ii", "inertia_track.Ri1", "inertia_track.Ri2")
DECOUPLER_KEYS = ("decoupler.Id", "decoupler.Ad")


@dataclass(frozen=True)
class TrackModel:
    """How an inertia track's geometry maps to Ii, Ri1, Ri2 (module docstring). friction_factor:
    the Darcy factor f of the wall friction, for flow "turbulent" (else unused)."""

    flow: str = "laminar"
    entry_loss: float = LOSS_DEFAULTS["entry_loss"]
    exit_loss: float = LOSS_DEFAULTS["exit_loss"]
    bend_loss: float = LOSS_DEFAULTS["bend_loss"]
    friction_factor: float | None = None


def track_parameters(length: float, area: float, bends: float, density: float, viscosity: float,
                     model: TrackModel = TrackModel()) -> dict[str, float]:
    """{Ii, Ri1, Ri2} [SI] of a circular inertia track (formulas in the module docstring)."""
    if not (length > 0 and area > 0 and bends >= 0 and density > 0 and viscosity > 0):
        raise InputError(f"track geometry must be positive (length {length:g} m, area {area:g} m^2, bends {bends:g}, "
                         f"density {density:g} kg/m^3, viscosity {viscosity:g} Pa*s)")
    diameter = math.sqrt(4.0 * area / math.pi)
    loss = model.entry_loss + model.exit_loss + bends * model.bend_loss
    if model.flow == "turbulent":
        loss += model.friction_factor * length / diameter
    return {"inertia_track.Ii": density * length / area,
            "inertia_track.Ri1": 8.0 * math.pi * viscosity * length / area**2,
            "inertia_track.Ri2": density * loss / (2.0 * area**2)}


def decoupler_parameters(plate_mass: float, plate_area: float) -> dict[str, float]:
    """{Id, Ad} [SI] of a decoupler plate of mass [kg] and area [m^2]: Id = m / Ad^2."""
    if not (plate_mass > 0 and plate_area > 0):
        raise InputError(f"plate mass and area must be positive ({plate_mass:g} kg, {plate_area:g} m^2)")
    return {"decoupler.Id": plate_mass / plate_area**2, "decoupler.Ad": plate_area}


@dataclass(frozen=True)
class Geometry:
    """The base design of a study's design quantities, and the calibration factors that make the
    base design reproduce the base set (identified / formula; 1 where the set has no value).

    base : design quantity -> SI value (QUANTITIES), for the parts the study names
    density, viscosity : the fluid's [kg/m^3], [Pa*s]
    factors : parameter key -> calibration factor
    """

    base: dict
    density: float
    viscosity: float
    track: TrackModel
    factors: dict

    def parameters(self, values: dict) -> dict[str, float]:
        """Parameter key -> SI value for a variant: its design quantities (`values`, the rest at
        the base design) through the formulas, times the calibration factors."""
        return {k: v * self.factors.get(k, 1.0) for k, v in self._formulas({**self.base, **values}).items()}

    def _formulas(self, q: dict) -> dict[str, float]:
        out: dict[str, float] = {}
        if "inertia_track.length" in q:
            out.update(track_parameters(q["inertia_track.length"], q["inertia_track.area"],
                                        q["inertia_track.bends"], self.density, self.viscosity, self.track))
        if "decoupler.plate_mass" in q:
            out.update(decoupler_parameters(q["decoupler.plate_mass"], q["decoupler.plate_area"]))
        return out


def calibrated(base: dict, density: float, viscosity: float, track: TrackModel, identified: dict) -> Geometry:
    """The Geometry whose factors make `base` reproduce `identified` (parameter key -> SI value of
    the base set; keys it lacks get factor 1). Ad is the plate area itself: its factor is 1, and a
    base set whose decoupler.Ad differs from the plate area is refused."""
    raw = Geometry(dict(base), density, viscosity, track, {})._formulas(base)
    factors = {}
    for key, value in raw.items():
        have = identified.get(key)
        if key == "decoupler.Ad":
            if have is not None and not math.isclose(have, value, rel_tol=1e-9):
                raise InputError(f"decoupler.plate_area {value:g} m^2 differs from the base set's decoupler.Ad "
                                 f"{have:g} m^2", where="geometry.decoupler.plate_area",
                                 hint="they are the same area: give the set's value")
            continue
        factors[key] = 1.0 if have is None else have / value
    return Geometry(dict(base), density, viscosity, track, factors)
