"""Drawings of the fluid path: inertia track (`hem.track/1`) and decoupler (`hem.decoupler/1`).

Every length carries its unit ("10 mm" or {value: 10, unit: mm}; a bare number other than 0 is
refused, as for the spring, `geometry`); unknown keys are errors naming the file, line and key.

    schema: hem.track/1
    name: example track
    section: {shape: rectangle, width: 10 mm, height: 6 mm}   # or {shape: circle, diameter: 8.74 mm}
                                                              # or {shape: polygon, points: [[0 mm, 0 mm], ...]}
    length: 110 mm                 # or spiral: {mean_radius: 25 mm, angle: 252 deg} (length = radius x angle)
    bends: 2                       # 90-degree mitred bends, or a list: [{angle: 90 deg, radius: 8 mm}, ...]
    entry: sharp                   # sharp | rounded | re-entrant: the edge where the track leaves the upper chamber
    exit: sharp                    # sharp | rounded: where it opens into the lower chamber
    loss_coefficients: {entry: 0.5, exit: 1.0, bend: 0.3}     # optional: override the cited defaults

    schema: hem.decoupler/1
    name: example decoupler
    plate: {diameter: 50 mm, thickness: 2.5 mm, density: 1150 kg/m^3}   # or mass: 5.6 g; or area: instead of diameter
    cage: {holes: 19, hole_diameter: 5 mm, grid_thickness: 2 mm, grids: 2}
    rim_clearance: 0.3 mm          # radial clearance between the plate's rim and the cage wall
    gap: 0.5 mm                    # half the plate's free travel: decoupler.gap of the set
    loss_coefficients: {entry: 0.5, exit: 1.0}                # optional, per hole and grid

Loss coefficients K (pressure loss K rho v^2 / 2 at the mean velocity v of the duct), defaults
from Idelchik, Handbook of Hydraulic Resistance (3rd ed., 1994) as tabulated in White, Fluid
Mechanics (7th ed., 2011, Table 6.5 and Fig. 6.21): entry sharp 0.5, rounded (r/D >= 0.15) 0.04,
re-entrant 1.0 (White: 0.8-1.0, the upper value); exit into a large chamber 1.0 whatever its edge
(the jet's kinetic energy is lost, Borda-Carnot); bend 90 deg mitred 1.1, smooth (r/Dh >= 1) 0.3,
scaled by angle / 90 deg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hem_cli.errors import InputError
from hem_cli.fe.geometry import _length

TRACK_SCHEMA = "hem.track/1"
DECOUPLER_SCHEMA = "hem.decoupler/1"
ENTRY_K = {"sharp": 0.5, "rounded": 0.04, "re-entrant": 1.0}
EXIT_K = {"sharp": 1.0, "rounded": 1.0}
BEND_MITRED_K = 1.1
BEND_SMOOTH_K = 0.3
HOLE_ENTRY_K = ENTRY_K["sharp"]
HOLE_EXIT_K = EXIT_K["sharp"]
MAX_BENDS = 100
MAX_HOLES = 10_000


@dataclass(frozen=True)
class Bend:
    """angle [rad]; radius [m] of the centreline (0: mitred); K its loss coefficient."""

    angle: float
    radius: float
    K: float


@dataclass(frozen=True)
class TrackDrawing:
    """The inertia track: `section` (a `section_mesh` shape), length [m], bends, the loss
    coefficients of its entry and exit, and where the length came from (`length_from`)."""

    name: str
    section: object
    length: float
    bends: tuple[Bend, ...]
    entry: str
    exit: str
    K_entry: float
    K_exit: float
    length_from: str

    @property
    def K_bends(self) -> float:
        return sum(b.K for b in self.bends)

    @property
    def K_total(self) -> float:
        return self.K_entry + self.K_exit + self.K_bends


@dataclass(frozen=True)
class DecouplerDrawing:
    """The decoupler: plate (mass [kg], area [m^2], diameter [m], thickness [m]); cage (holes,
    hole_diameter [m], grid_thickness [m], grids); rim_clearance [m]; gap [m] (half free travel);
    K_entry, K_exit of each hole and grid."""

    name: str
    plate_mass: float
    plate_area: float
    plate_diameter: float
    plate_thickness: float
    holes: int
    hole_diameter: float
    grid_thickness: float
    grids: int
    rim_clearance: float
    gap: float
    K_entry: float
    K_exit: float
    mass_from: str

    @property
    def hole_area(self) -> float:
        """Open area of one grid [m^2]."""
        return self.holes * math.pi * self.hole_diameter**2 / 4


class _Doc:
    """Key checks and file:line locations for one drawing."""

    def __init__(self, source: str, lines: dict):
        self.source, self.lines = source, lines

    def at(self, key: str) -> str:
        return f"{self.source}:{self.lines[key]}: {key}" if key in self.lines else f"{self.source}: {key}"

    def mapping(self, value, key: str, known: tuple, required: tuple = ()) -> dict:
        if not isinstance(value, dict):
            raise InputError(f"'{key}' must be a mapping", where=self.at(key))
        for k in value:
            if k not in known:
                from hem_cli.suggest import did_you_mean

                hint = did_you_mean(str(k), known) or f"keys are {', '.join(known)}"
                raise InputError(f"unknown key '{k}'", where=self.at(f"{key}.{k}" if key else str(k)), hint=hint)
        for k in required:
            if k not in value:
                raise InputError(f"missing '{k}'", where=self.at(key) if key else self.source)
        return value

    def length(self, value, key: str, *, positive: bool = True) -> float:
        x = _length(value, self.at(key))
        if positive and not x > 0:
            raise InputError(f"must be positive, got {x * 1e3:.6g} mm", where=self.at(key))
        if not positive and x < 0:
            raise InputError(f"must not be negative, got {x * 1e3:.6g} mm", where=self.at(key))
        return x

    def quantity(self, value, key: str, unit: str, example: str) -> float:
        from hem_cli.units import parse_quantity

        if isinstance(value, dict):
            if set(value) != {"value", "unit"}:
                raise InputError("a quantity as a mapping is {value: ..., unit: ...}", where=self.at(key))
            value = f"{value['value']} {value['unit']}"
        x = parse_quantity(value, unit, where=self.at(key))
        if not x > 0:
            raise InputError(f"must be positive, e.g. {example}", where=self.at(key))
        return x

    def coefficient(self, value, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
            raise InputError(f"a loss coefficient is a number >= 0, got {value!r}", where=self.at(key))
        return float(value)

    def count(self, value, key: str, hi: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not 0 < value <= hi:
            raise InputError(f"must be a whole number 1..{hi}, got {value!r}", where=self.at(key))
        return value

    def choice(self, value, key: str, options: dict) -> str:
        if value not in options:
            raise InputError(f"'{value}' is not one of {', '.join(options)}", where=self.at(key))
        return value

    def schema(self, doc: dict, expected: str) -> None:
        from hem_cli.yamlio import check_schema

        if "schema" not in doc:
            raise InputError(f"missing 'schema: {expected}'", where=self.source)
        check_schema(doc["schema"], expected, key="schema", where=self.at("schema"))


def _section(d: _Doc, value):
    from hem_cli.fe.section_mesh import Circle, Polygon, Rectangle

    if not isinstance(value, dict) or "shape" not in value:
        raise InputError("'section' is {shape: circle | rectangle | polygon, ...}", where=d.at("section"))
    shape = value["shape"]
    keys = {"circle": ("diameter",), "rectangle": ("width", "height"), "polygon": ("points",)}
    if shape not in keys:
        raise InputError(f"unknown shape '{shape}'", where=d.at("section.shape"), hint="circle, rectangle or polygon")
    d.mapping(value, "section", ("shape", *keys[shape]), ("shape", *keys[shape]))
    if shape == "circle":
        return Circle(d.length(value["diameter"], "section.diameter"))
    if shape == "rectangle":
        return Rectangle(d.length(value["width"], "section.width"), d.length(value["height"], "section.height"))
    pts = value["points"]
    if not isinstance(pts, list):
        raise InputError("'points' is a list of [x, y]", where=d.at("section.points"))
    parsed = []
    for i, p in enumerate(pts):
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            raise InputError(f"point {i} must be [x, y]", where=d.at("section.points"))
        parsed.append(tuple(_length(v, f"{d.at('section.points')}[{i}]") for v in p))
    if len(parsed) >= 2 and parsed[0] != parsed[-1]:
        raise InputError(f"the polygon is not closed: its last point {_mm(parsed[-1])} differs from its first "
                         f"{_mm(parsed[0])}", where=d.at("section.points"),
                         hint="repeat the first point at the end to close the outline")
    try:
        return Polygon(tuple(parsed[:-1]))
    except InputError as exc:
        raise InputError(exc.what, where=d.at("section.points"), hint=exc.hint) from None


def _mm(p) -> str:
    return "[" + ", ".join(f"{v * 1e3:.6g} mm" for v in p) + "]"


def _bends(d: _Doc, value, hydraulic_diameter: float, override) -> tuple[Bend, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        if not 0 <= value <= MAX_BENDS:
            raise InputError(f"must be 0..{MAX_BENDS}, got {value}", where=d.at("bends"))
        k = BEND_MITRED_K if override is None else override
        return tuple(Bend(math.pi / 2, 0.0, k) for _ in range(value))
    if not isinstance(value, list):
        raise InputError("'bends' is a count of 90-degree mitred bends or a list of {angle, radius}",
                         where=d.at("bends"))
    if len(value) > MAX_BENDS:
        raise InputError(f"at most {MAX_BENDS} bends", where=d.at("bends"))
    from hem_cli.units import parse_quantity

    out = []
    for i, b in enumerate(value, start=1):
        key = f"bends[{i}]"
        d.mapping(b, key, ("angle", "radius"), ("angle",))
        angle = parse_quantity(b["angle"], "rad", where=d.at(f"{key}.angle"))
        if not 0 < angle <= math.pi:
            raise InputError("a bend's angle is in (0, 180] deg", where=d.at(f"{key}.angle"))
        radius = d.length(b["radius"], f"{key}.radius", positive=False) if "radius" in b else 0.0
        if override is not None:
            k = round(override * angle / (math.pi / 2), 12)
        else:
            k = round((BEND_SMOOTH_K if radius >= hydraulic_diameter else BEND_MITRED_K) * angle / (math.pi / 2), 12)
        out.append(Bend(angle, radius, k))
    return tuple(out)


def track_from_dict(doc: dict, *, source: str = "<track>", lines: dict | None = None) -> TrackDrawing:
    """A TrackDrawing from a parsed `hem.track/1` document (see the module docstring)."""
    d = _Doc(source, lines or {})
    d.mapping(doc, "", ("schema", "name", "section", "length", "spiral", "bends", "entry", "exit",
                        "loss_coefficients"), ("section",))
    d.schema(doc, TRACK_SCHEMA)
    section = _section(d, doc["section"])
    if ("length" in doc) == ("spiral" in doc):
        raise InputError("give exactly one of 'length' and 'spiral'", where=source)
    if "length" in doc:
        length, length_from = d.length(doc["length"], "length"), "length"
    else:
        sp = d.mapping(doc["spiral"], "spiral", ("mean_radius", "angle"), ("mean_radius", "angle"))
        from hem_cli.units import parse_quantity

        radius = d.length(sp["mean_radius"], "spiral.mean_radius")
        angle = parse_quantity(sp["angle"], "rad", where=d.at("spiral.angle"))
        if not angle > 0:
            raise InputError("must be positive", where=d.at("spiral.angle"))
        length = radius * angle
        length_from = f"spiral: mean radius {radius * 1e3:.6g} mm x {math.degrees(angle):.6g} deg"
    losses = d.mapping(doc.get("loss_coefficients", {}) or {}, "loss_coefficients", ("entry", "exit", "bend"))
    losses = {k: d.coefficient(v, f"loss_coefficients.{k}") for k, v in losses.items()}
    entry = d.choice(doc.get("entry", "sharp"), "entry", ENTRY_K)
    exit_ = d.choice(doc.get("exit", "sharp"), "exit", EXIT_K)
    bends = _bends(d, doc.get("bends", 0), section.hydraulic_diameter, losses.get("bend"))
    if length <= 2 * section.hydraulic_diameter:
        raise InputError(f"the track is {length * 1e3:.4g} mm long, not more than twice its hydraulic diameter "
                         f"{section.hydraulic_diameter * 1e3:.4g} mm: not a duct with developed flow",
                         where=d.at(length_from.split(":")[0]))
    return TrackDrawing(name=str(doc.get("name", source)), section=section, length=length, bends=bends,
                        entry=entry, exit=exit_, K_entry=losses.get("entry", ENTRY_K[entry]),
                        K_exit=losses.get("exit", EXIT_K[exit_]), length_from=length_from)


def decoupler_from_dict(doc: dict, *, source: str = "<decoupler>", lines: dict | None = None) -> DecouplerDrawing:
    """A DecouplerDrawing from a parsed `hem.decoupler/1` document (see the module docstring)."""
    d = _Doc(source, lines or {})
    d.mapping(doc, "", ("schema", "name", "plate", "cage", "rim_clearance", "gap", "loss_coefficients"),
              ("plate", "cage", "rim_clearance", "gap"))
    d.schema(doc, DECOUPLER_SCHEMA)
    plate = d.mapping(doc["plate"], "plate", ("diameter", "area", "thickness", "mass", "density"), ("thickness",))
    if ("diameter" in plate) == ("area" in plate):
        raise InputError("give exactly one of 'diameter' and 'area'", where=d.at("plate"))
    if "diameter" in plate:
        diameter = d.length(plate["diameter"], "plate.diameter")
        area = math.pi * diameter**2 / 4
    else:
        from hem_cli.units import parse_quantity

        area = parse_quantity(plate["area"], "m^2", where=d.at("plate.area"))
        if not area > 0:
            raise InputError("must be positive", where=d.at("plate.area"))
        diameter = math.sqrt(4 * area / math.pi)
    thickness = d.length(plate["thickness"], "plate.thickness")
    if ("mass" in plate) == ("density" in plate):
        raise InputError("give exactly one of 'mass' and 'density'", where=d.at("plate"))
    if "mass" in plate:
        mass, mass_from = d.quantity(plate["mass"], "plate.mass", "kg", "5.6 g"), "mass"
    else:
        rho = d.quantity(plate["density"], "plate.density", "kg/m^3", "1150 kg/m^3")
        mass, mass_from = rho * area * thickness, f"density {rho:.6g} kg/m^3 x area x thickness"
    cage = d.mapping(doc["cage"], "cage", ("holes", "hole_diameter", "grid_thickness", "grids"),
                     ("holes", "hole_diameter", "grid_thickness"))
    holes = d.count(cage["holes"], "cage.holes", MAX_HOLES)
    hole_d = d.length(cage["hole_diameter"], "cage.hole_diameter")
    grid_t = d.length(cage["grid_thickness"], "cage.grid_thickness")
    grids = d.count(cage.get("grids", 2), "cage.grids", 2)
    if holes * hole_d**2 / 4 * math.pi >= area:
        raise InputError(f"the {holes} holes of {hole_d * 1e3:.4g} mm open {holes * math.pi * hole_d**2 / 4 * 1e6:.4g} mm^2, "
                         f"not less than the plate's {area * 1e6:.4g} mm^2", where=d.at("cage"))
    clearance = d.length(doc["rim_clearance"], "rim_clearance")
    if clearance >= diameter / 4:
        raise InputError("the rim clearance is not small against the plate", where=d.at("rim_clearance"))
    gap = d.length(doc["gap"], "gap")
    losses = d.mapping(doc.get("loss_coefficients", {}) or {}, "loss_coefficients", ("entry", "exit"))
    losses = {k: d.coefficient(v, f"loss_coefficients.{k}") for k, v in losses.items()}
    return DecouplerDrawing(name=str(doc.get("name", source)), plate_mass=mass, plate_area=area, plate_diameter=diameter,
                            plate_thickness=thickness, holes=holes, hole_diameter=hole_d, grid_thickness=grid_t,
                            grids=grids, rim_clearance=clearance, gap=gap,
                            K_entry=losses.get("entry", HOLE_ENTRY_K), K_exit=losses.get("exit", HOLE_EXIT_K),
                            mass_from=mass_from)


def _load(path, what: str, schema: str, build):
    from hem_cli.yamlio import read_mapping, read_text

    source = str(path)
    doc, lines = read_mapping(read_text(path, what), source, what, f"with schema: {schema}")
    return build(doc, source=source, lines=lines)


def load_track(path) -> TrackDrawing:
    """Read a `hem.track/1` file through `yamlio` (errors name the file, line and key)."""
    return _load(path, "track drawing", TRACK_SCHEMA, track_from_dict)


def load_decoupler(path) -> DecouplerDrawing:
    """Read a `hem.decoupler/1` file through `yamlio`."""
    return _load(path, "decoupler drawing", DECOUPLER_SCHEMA, decoupler_from_dict)


__all__ = ["TrackDrawing", "DecouplerDrawing", "Bend", "track_from_dict", "decoupler_from_dict", "load_track",
           "load_decoupler", "ENTRY_K", "EXIT_K"]
