"""Design quantities of a study from the fluid path's drawings: entries of a `hem.track/1` and a
`hem.decoupler/1` drawing (hem_cli.fe.drawings) through the section solvers of `hem fe track` and
`hem fe decoupler` (hem_cli.fe.track, .decoupler; extra [fe], scikit-fem).

A study names its base drawings (`geometry: {inertia_track: TRACK.yaml, decoupler: DECOUPLER.yaml}`,
a file, the drawing's mapping inline, or `{drawing: ..., band:, at:, stroke:, mesh:}`) and varies
their entries (ENTRIES): `inertia_track.length`, `inertia_track.spiral.angle`,
`inertia_track.section.width`, `inertia_track.bends`, `decoupler.cage.hole_diameter`,
`decoupler.plate.mass`, `decoupler.gap`, ... For each variant the drawing's mapping is rebuilt
with the varied entries (a count rounded to a whole number; `bends: n` repeats the drawing's
first bend n times, a mitred 90-degree one where it lists none) and read by the parser and checks
of `hem fe`, then fitted as the command fits it, on the study's mesh (MESH, `hem fe --mesh coarse`):
- inertia_track.Ii, Ri1, Ri2: `fit_track` over one band for every variant (`band:` or `at:`; by
  default the base drawing's [f_t/2, 2 f_t] with the base set's chambers, the band `hem fe track`
  chooses for it; `band: variant` fits each variant over its own, as `hem fe track` without
  --band, at one solve of the band per variant), with the turbulence check of Ri2 at `stroke`
  (1 mm) for the variant's C1, C2, Ap;
- decoupler.Id, Rd1, Rd2, Ad, gap: `fit_decoupler` over its band (20-200 Hz by default).
The coarse mesh's discretisation error on the example drawings: Ri1 1.2e-4 and the duct's
inertance 1e-5 against the rectangle's series solution, the decoupler's Rd1 9e-4 and Id 5e-5 against
the fine mesh (the manual, Design studies; `mesh:` picks another level).
So a variant's values are `hem fe track DRAWING --band LO:HI --mesh coarse` (`hem fe decoupler
--mesh coarse`) of its drawing with its set, to the last digit. The section solves are memoised
(`fe.section_cache`): Z' per unit length depends only on the section, the fluid and the band, so a
variant of the length, spiral, bends, plate, hole count or grid thickness costs no solve; a new
section (diameter, width, height; hole diameter; plate diameter or rim clearance) one per band
frequency.

Calibration, by where the base set's value of each key came from (its provenance record):
- identified (`hem identify`, `hem calibrate`): the variant's FE value times the factor
  identified / FE at the base drawing, so the base design reproduces the identified set and a
  variant moves the parameter by the FE's ratio to the base;
- from the drawing (`hem fe track`, `hem fe decoupler`), given without a record, or absent: the
  FE value itself, no factor; a base set value more than MISMATCH off the study's FE of the base
  drawing is warned about (another drawing, band or mesh).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

from hem_cli.errors import InputError

MESH = "coarse"
DEFAULT_STROKE = 1e-3  # m, `hem fe track --stroke`
MISMATCH = 0.01
PARTS = ("inertia_track", "decoupler")
# drawing entry -> (SI unit, what it is); a study's variables are PART.ENTRY
ENTRIES: dict[str, dict[str, tuple[str, str]]] = {
    "inertia_track": {
        "length": ("m", "length of the track"),
        "spiral.mean_radius": ("m", "mean radius of the spiral track"),
        "spiral.angle": ("rad", "angle the spiral track turns through"),
        "section.diameter": ("m", "diameter of the circular section"),
        "section.width": ("m", "width of the rectangular section"),
        "section.height": ("m", "height of the rectangular section"),
        "bends": ("1", "number of bends (a whole number), each as the drawing's first"),
    },
    "decoupler": {
        "plate.mass": ("kg", "mass of the plate"),
        "plate.diameter": ("m", "diameter of the plate"),
        "plate.thickness": ("m", "thickness of the plate"),
        "plate.density": ("kg/m^3", "density of the plate's material"),
        "cage.holes": ("1", "holes in each grid (a whole number)"),
        "cage.hole_diameter": ("m", "diameter of the grids' holes"),
        "cage.grid_thickness": ("m", "thickness of each grid"),
        "rim_clearance": ("m", "radial clearance of the plate's rim"),
        "gap": ("m", "half the plate's free travel"),
    },
}
QUANTITIES: dict[str, tuple[str, str]] = {f"{p}.{k}": v for p, e in ENTRIES.items() for k, v in e.items()}
COUNTS = ("bends", "cage.holes")
OPTION_KEYS = {"inertia_track": ("drawing", "band", "at", "stroke", "mesh"),
               "decoupler": ("drawing", "band", "at", "mesh")}
TRACK_KEYS = ("inertia_track.Ii", "inertia_track.Ri1", "inertia_track.Ri2")
DECOUPLER_KEYS = ("decoupler.Id", "decoupler.Rd1", "decoupler.Rd2", "decoupler.Ad", "decoupler.gap")
KEYS = {"inertia_track": TRACK_KEYS, "decoupler": DECOUPLER_KEYS}
IDENTIFYING = ("hem identify", "hem calibrate")
DRAWING_COMMANDS = {"inertia_track": "hem fe track", "decoupler": "hem fe decoupler"}


def with_entries(part: str, doc: dict, values: dict) -> dict:
    """A copy of a drawing's mapping with entries (entry path -> SI value) replaced."""
    new = copy.deepcopy(doc)
    for path, x in values.items():
        if path in COUNTS:
            n = int(round(float(x)))
            if path == "bends":
                old = new.get("bends")
                new["bends"] = [copy.deepcopy(old[0]) for _ in range(n)] if isinstance(old, list) and old else n
            else:
                new["cage"]["holes"] = n
            continue
        text = f"{float(x)!r} {ENTRIES[part][path][0]}"
        if path == "plate.mass":
            new["plate"].pop("density", None)
        elif path == "plate.density":
            new["plate"].pop("mass", None)
        keys = path.split(".")
        body = new
        for k in keys[:-1]:
            body = body[k]
        body[keys[-1]] = text
    return new


def base_entry(part: str, doc: dict, drawing, path: str, where: str) -> float:
    """The SI value of a drawing entry in the base drawing (a count from the parsed drawing; the
    plate's mass also where the drawing gives its density)."""
    from hem_cli.units import parse_quantity

    if path == "bends":
        return float(len(drawing.bends))
    if path == "cage.holes":
        return float(drawing.holes)
    if path == "plate.mass":
        return float(drawing.plate_mass)
    body = doc
    for k in path.split("."):
        if not isinstance(body, dict) or k not in body:
            has = [e for e in ENTRIES[part] if e in COUNTS or e == "plate.mass" or _has(doc, e)]
            raise InputError(f"the base drawing has no {path}", where=where,
                             hint=f"its entries a study may vary: {', '.join(f'{part}.{e}' for e in has)}")
        body = body[k]
    raw = body
    if isinstance(raw, dict):
        raw = f"{raw.get('value')} {raw.get('unit')}"
    return float(parse_quantity(raw, ENTRIES[part][path][0], where=where))


def _has(doc: dict, path: str) -> bool:
    body = doc
    for k in path.split("."):
        if not isinstance(body, dict) or k not in body:
            return False
        body = body[k]
    return True


@dataclass(frozen=True)
class Design:
    """One drawing of a study (`part` inertia_track or decoupler): its mapping (`source` where it
    is), the base values of the entries the study varies (entry path -> SI), and how it is fitted:
    band (lo, hi) [Hz] (lo == hi: at one frequency) and where it came from, stroke [m] of the
    track's turbulence check, mesh level; own_band: each track variant fitted over its own
    [f_t/2, 2 f_t] with its C1, C2 (`hem fe track` without --band; `band` is then the base's)."""

    part: str
    source: str
    doc: dict
    base: dict
    band: tuple[float, float] = field(repr=False)  # the study's fingerprint names `asked`, not FE floats
    band_from: str = field(repr=False)
    stroke: float = DEFAULT_STROKE
    mesh: str = MESH
    own_band: bool = False
    asked: tuple = ()  # the band options as the study gives them

    def drawing(self, values: dict):
        """The drawing of a variant (entry path -> SI; the rest at the base), read by `hem fe`'s parser."""
        from hem_cli.fe.drawings import decoupler_from_dict, track_from_dict

        build = track_from_dict if self.part == "inertia_track" else decoupler_from_dict
        return build(with_entries(self.part, self.doc, values), source=self.source)

    def fit(self, drawing, density: float, viscosity: float, chambers: dict, solve) -> dict[str, float]:
        """Parameter key -> SI value of `drawing` by `hem fe track|decoupler` (module docstring);
        chambers: C1, C2, Ap [SI] of the variant (None where the set has none: laminar assumed)."""
        lo, hi = self.band
        opts = {"at": lo} if lo == hi else {"band": (lo, hi)}
        if self.own_band:
            opts = {"C1": chambers["C1"], "C2": chambers["C2"]}
        if self.part == "inertia_track":
            from hem_cli.fe.track import Drive, fit_track

            drive = None if None in chambers.values() else Drive(chambers["C1"], chambers["C2"], chambers["Ap"],
                                                                 self.stroke)
            fit = fit_track(drawing, density, viscosity, drive=drive, level=self.mesh, solve=solve, **opts)
            return {"inertia_track.Ii": fit.Ii, "inertia_track.Ri1": fit.Ri1, "inertia_track.Ri2": fit.Ri2}
        from hem_cli.fe.decoupler import fit_decoupler

        fit = fit_decoupler(drawing, density, viscosity, level=self.mesh, solve=solve, **opts)
        return {"decoupler.Id": fit.Id, "decoupler.Rd1": fit.Rd1, "decoupler.Rd2": fit.Rd2, "decoupler.Ad": fit.Ad,
                "decoupler.gap": fit.gap}


def key_basis(base_set, key: str, part: str) -> tuple[str, str]:
    """(basis, command) of the base set's value of `key`: "identified" (a `hem identify` or
    `hem calibrate` record), "drawing" (`hem fe track|decoupler`), "given" (no record, or another
    command) or "absent"."""
    entry = base_set.entries.get(key)
    if entry is None:
        return "absent", ""
    record = base_set.provenance.get(entry.provenance) if entry.provenance else None
    command = str(record.get("command", "")) if isinstance(record, dict) else ""
    if command.startswith(IDENTIFYING):
        return "identified", command
    if command.startswith(DRAWING_COMMANDS[part]):
        return "drawing", command
    return "given", command


@dataclass(frozen=True)
class Geometry:
    """The drawings a study varies and how their FE values map to the variants' parameters.

    designs : part -> Design; density, viscosity : the base set's fluid; chambers : the base
    set's chamber.C1, C2, Ap (None where absent); basis : key -> (basis, command) (`key_basis`);
    set_values : key -> the base set's value (the keys it has); identified : those of them that
    were identified; fe_base : key -> the FE value at the base drawings; cache : the memoised
    section solve (fe.section_cache); warnings : base set values the drawings replace.
    """

    designs: dict
    density: float
    viscosity: float
    chambers: dict
    basis: dict
    set_values: dict
    identified: dict
    fe_base: dict = field(repr=False, compare=False)  # repr (the study's fingerprint) names inputs, not FE floats
    cache: object = field(default=None, repr=False, compare=False)
    warnings: tuple = field(default=(), repr=False, compare=False)

    @property
    def base(self) -> dict[str, float]:
        """Variable name -> SI value of the base design."""
        return {f"{part}.{path}": v for part, d in self.designs.items() for path, v in d.base.items()}

    @property
    def factors(self) -> dict[str, float]:
        """Key -> calibration factor: identified / FE at the base drawing; 1 for the other keys."""
        return {k: self.identified[k] / self.fe_base[k] if k in self.identified else 1.0 for k in self.fe_base}

    def parameters(self, values: dict, chambers: dict | None = None) -> dict[str, float]:
        """Parameter key -> SI value for a variant: its drawing entries (`values`, variable name ->
        SI; the rest at the base) through the FE, times the factors. chambers : the variant's C1,
        C2, Ap (default the base set's), for the track's turbulence check."""
        chambers = {**self.chambers, **{k: v for k, v in (chambers or {}).items() if v is not None}}
        factors = self.factors
        out: dict[str, float] = {}
        for part, design in self.designs.items():
            mine = {name[len(part) + 1:]: float(v) for name, v in values.items() if name.startswith(part + ".")}
            fe = design.fit(design.drawing({**design.base, **mine}), self.density, self.viscosity, chambers, self.cache)
            out.update({k: v * factors[k] for k, v in fe.items()})
        return out

    def report_lines(self) -> list[str]:
        """What report.md says of the drawings: each key's basis, base value, FE value and factor."""
        out = []
        for part, d in self.designs.items():
            cmd = DRAWING_COMMANDS[part]
            band = f"at {d.band[0]:.4g} Hz" if d.band[0] == d.band[1] else f"over {d.band[0]:.4g}-{d.band[1]:.4g} Hz"
            out.append(f"The {part.replace('_', ' ')} drawing `{d.source}` maps to parameters by `{cmd}` on a {d.mesh} "
                       "section mesh (its discretisation error: the manual, Design studies), "
                       + (f"fitted over each variant's own [f_t/2, 2 f_t] with its C1, C2 (the base drawing's: "
                          f"{d.band[0]:.4g}-{d.band[1]:.4g} Hz)" if d.own_band else
                          f"fitted {band} ({d.band_from}) for every variant")
                       + (f", turbulence checked at a {d.stroke * 1e3:.4g} mm stroke" if part == "inertia_track" else "")
                       + ":")
            out.append("")
            out.append("| parameter | base set | from | FE of the base drawing | factor |")
            out.append("|---|---|---|---|---|")
            for k in KEYS[part]:
                basis, command = self.basis[k]
                have = self.set_values.get(k)
                what = {"identified": f"identified (`{_command_name(command)}`)",
                        "drawing": f"the drawing (`{_command_name(command)}`): no factor",
                        "given": "given without an identification record: no factor",
                        "absent": "absent: no factor"}[basis]
                value = have if have is not None else None
                shown = f"{value:.5g}" if value is not None else "-"
                out.append(f"| `{k}` [{_unit(k)}] | {shown} | {what} | {self.fe_base[k]:.5g} | {self.factors[k]:.4g} |")
            out.append("")
        out += [f"- {w}" for w in self.warnings]
        return out + ([""] if self.warnings else [])


def _unit(key: str) -> str:
    from hem_cli.params import QUANTITY_KEYS

    return QUANTITY_KEYS[key]


def _command_name(command: str) -> str:
    """'hem identify inertia-track data/x.csv --fix ...' -> 'hem identify inertia-track'."""
    import re

    words = []
    for w in command.split():
        if not re.fullmatch(r"[a-z][a-z-]*", w):
            break
        words.append(w)
    return " ".join(words)


def _fluid(base_set, where: str) -> tuple[float, float]:
    for key in ("fluid.density", "fluid.viscosity"):
        if not base_set.has(key):
            raise InputError(f"the drawings' FE needs {key} in the base set", where=where,
                             hint="set fluid: {density: 1070 kg/m^3, viscosity: 5 mPa*s} in the base set")
    return float(base_set.require("fluid.density")), float(base_set.require("fluid.viscosity"))


def _default_band(d: Design, density: float, viscosity: float, chambers: dict, cache, where: str) -> Design:
    from dataclasses import replace

    if d.part == "decoupler":
        from hem_cli.fe.decoupler import DEFAULT_BAND

        return replace(d, band=DEFAULT_BAND, band_from="hem fe decoupler's default band")
    from hem_cli.fe.track import default_band

    if chambers["C1"] is None or chambers["C2"] is None:  # (own_band: each variant's chambers, checked here too)
        raise InputError("the track's fit band is around its resonance with the base set's chamber.C1 and C2, and "
                         "the set has none", where=where, hint="give geometry: {inertia_track: {drawing: ..., band: "
                         "5:20Hz}}, or a base set with the chambers")
    (lo, hi), f_t = default_band(d.drawing(d.base), density, viscosity, chambers["C1"], chambers["C2"], level=d.mesh,
                                 solve=cache)
    return replace(d, band=(lo, hi), band_from=f"[f_t/2, 2 f_t] around the base drawing's resonance f_t = {f_t:.4g} Hz "
                   "with the base set's C1, C2")


def drawing_geometry(designs: dict, base_set, *, where: str = "") -> Geometry:
    """The Geometry of `designs` (part -> Design, with its band already resolved) against
    `base_set`: the base drawings' FE (cached) and the bases of their keys."""
    from hem_cli.fe.section_cache import SectionCache

    density, viscosity = _fluid(base_set, where)
    chambers = {k: (float(base_set.value(f"chamber.{k}")) if base_set.has(f"chamber.{k}") else None)
                for k in ("C1", "C2", "Ap")}
    cache = SectionCache()
    fe_base: dict[str, float] = {}
    basis, set_values, identified, warnings = {}, {}, {}, []
    for part, d in list(designs.items()):
        if d.band is None:  # the band `hem fe track|decoupler` chooses for the base drawing
            d = designs[part] = _default_band(d, density, viscosity, chambers, cache, where)
        try:
            fe = d.fit(d.drawing(d.base), density, viscosity, chambers, cache)
        except InputError as exc:
            raise InputError(f"the base drawing: {exc.what}", where=f"{d.source}" + (f": {exc.where}" if exc.where else ""),
                             hint=exc.hint) from None
        fe_base.update(fe)
        for k in KEYS[part]:
            basis[k] = key_basis(base_set, k, part)
            kind = basis[k][0]
            if kind == "absent":
                continue
            have = set_values[k] = float(base_set.value(k))
            if kind == "identified":
                if not (fe[k] > 0 and math.isfinite(fe[k])):
                    raise InputError(f"the FE of the base drawing gives {k} = {fe[k]:g}: no factor to the identified "
                                     f"{have:g}", where=d.source)
                identified[k] = have
            elif abs(have - fe[k]) > MISMATCH * abs(fe[k]):
                warnings.append(f"{k}: the base set's {have:.4g} {_unit(k)} ({'from ' + _command_name(basis[k][1]) if kind == 'drawing' else 'given, no identification record'}) "
                                f"differs from the study's FE of the base drawing {d.source}, {fe[k]:.4g} {_unit(k)}, by "
                                f"{100 * (have / fe[k] - 1):+.3g} %: every variant, the base design too, takes the drawing's value")
    if "inertia_track" in designs and None in chambers.values():
        warnings.append("the base set has no chamber.C1, C2 and Ap: the track's peak velocity is unknown, its flow is "
                        "taken as laminar (Ri2 without turbulent wall friction)")
    return Geometry(designs=dict(designs), density=density, viscosity=viscosity, chambers=chambers, basis=basis,
                    set_values=set_values, identified=identified, fe_base=fe_base, cache=cache, warnings=tuple(warnings))


__all__ = ["Geometry", "Design", "drawing_geometry", "key_basis", "with_entries", "base_entry", "QUANTITIES",
           "ENTRIES", "TRACK_KEYS", "DECOUPLER_KEYS", "KEYS", "MESH"]
