"""The rubber spring's geometry as design quantities of a study: entries of a `hem.spring/1` file
(hem_cli.fe.geometry) run through the FE of `hem fe` (extra [fe], felupe).

A study names the base geometry file (`geometry: {spring: FILE}`) and varies its length entries:
`spring.conical.rise`, `spring.conical.insert_radius`, ... (any of the conical spring's five), or
`spring.polygon.points.I.J` (coordinate J, 0 = r and 1 = z, of outline point I). For each variant
the geometry's mapping is rebuilt with the varied entries and read by the same parser and checks
as `hem fe` (`geometry_from_dict`, `require_cavity`), then:
- rubber.Ks : `fe_stiffness` (insert moved 0..STROKE, p = 0), the least-squares line over the
  whole curve (`static_stiffness`, as `hem fe stiffness` without --range/--at);
- rubber.Kr : `rubber_dynamics(Ks, factor=...)`, factor the set's rubber.dynamic_factor
  (`hem fe stiffness --factor`; 1.4 where the set has none, the command's default);
- chamber.C1 : `fe_chamber`'s P-V run (insert held, 0..PRESSURE), the line dV/dp over all steps
  (`chamber_compliance`); chamber.Ap : its piston run, `piston_area` over every loaded step (as
  `hem fe chamber` with its defaults --min-displacement 0mm).
The FE runs on the study mesh MESH = "coarse": the geometry file's own `mesh.size`, level 0 (the
`--mesh coarse` of `hem fe`; `hem fe` defaults to medium, half that size), nine-node quads
(`--order 2`), with the commands' default loads and steps. About 2 s a variant on one core.

Calibration: each FE quantity is scaled by a factor, identified / FE at the base geometry
(computed once per study, when it is read), where the base set has an identified value (else
1): the base design reproduces the base set exactly, and a variant moves Ks, Kr, C1 and Ap by
the ratio FE(variant) / FE(base). So the coarse mesh's discretisation error (a few per cent,
`hem fe ... --convergence`) largely cancels, as do the FE's idealisations (bulk modulus, bonded
edges), leaving the geometry's effect. chamber.C2 (the lower chamber's bellows) and the rubber's
damping (rubber.Br or rubber.loss_factor) are not the spring's and stay at the base set's values.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

from hem_cli.errors import InputError

PREFIX = "spring."
KEYS = ("rubber.Ks", "rubber.Kr", "chamber.C1", "chamber.Ap")  # the parameter keys a spring variant sets
MESH = "coarse"
ORDER = 2
STROKE = 4e-3  # m, `hem fe stiffness|chamber --stroke` default
PRESSURE = 50e3  # Pa, `hem fe chamber --pressure` default
STEPS = {"stiffness": 8, "pressure": 5, "piston": 8}  # the commands' --steps / --pressure-steps defaults
DEFAULT_DYNAMIC_FACTOR = 1.4  # `hem fe stiffness --factor` default


def spring_estimates(geometry, mu, alpha, dynamic_factor: float, *, mesh=MESH, order: int = ORDER) -> dict[str, float]:
    """{rubber.Ks, rubber.Kr, chamber.C1, chamber.Ap} [SI] of a SpringGeometry by FE, evaluated as
    `hem fe stiffness` and `hem fe chamber` do with their defaults (module docstring). mu [Pa],
    alpha [1] : Ogden constants (DESIGN convention)."""
    from hem_cli.core.chamber import chamber_compliance, piston_area
    from hem_cli.core.stiffness import rubber_dynamics, static_stiffness
    from hem_cli.fe.model import fe_chamber, fe_stiffness

    run = fe_stiffness(geometry, mu, alpha, STROKE, mesh=mesh, steps=STEPS["stiffness"], order=order)
    ks = static_stiffness(run.displacement, run.force, source=f"{geometry.name} (FE)")
    kr = rubber_dynamics(ks.Ks, factor=dynamic_factor).Kr
    pv, piston = fe_chamber(geometry, mu, alpha, pressure=PRESSURE, stroke=STROKE, mesh=mesh,
                            steps=STEPS["pressure"], piston_steps=STEPS["piston"], order=order)
    c1 = chamber_compliance(pv.pressure, pv.volume, source=f"{geometry.name} (FE P-V)")
    ap = piston_area(piston.displacement, piston.displaced_volume, min_displacement=0.0,
                     source=f"{geometry.name} (FE piston)")
    return {"rubber.Ks": float(ks.Ks), "rubber.Kr": float(kr), "chamber.C1": float(c1.C), "chamber.Ap": float(ap.Ap)}


def entries(doc: dict) -> dict[str, object]:
    """Variable name (`spring.conical.rise`, `spring.polygon.points.3.0`) -> the raw length entry
    of a spring geometry mapping, for every length a study may vary."""
    out: dict[str, object] = {}
    conical = doc.get("conical")
    if isinstance(conical, dict):
        out.update({f"{PREFIX}conical.{k}": v for k, v in conical.items()})
    polygon = doc.get("polygon")
    if isinstance(polygon, dict) and isinstance(polygon.get("points"), list):
        for i, p in enumerate(polygon["points"]):
            if isinstance(p, (list, tuple)):
                out.update({f"{PREFIX}polygon.points.{i}.{j}": v for j, v in enumerate(p)})
    return out


def with_entries(doc: dict, values: dict) -> dict:
    """A copy of the geometry mapping with entries (variable name -> length [m]) replaced."""
    new = copy.deepcopy(doc)
    for name, value in values.items():
        path = name[len(PREFIX):].split(".")
        text = f"{float(value)!r} m"
        if path[0] == "conical":  # spring.conical.KEY
            new["conical"][path[1]] = text
        else:  # spring.polygon.points.I.J
            i, j = int(path[2]), int(path[3])
            point = list(new["polygon"]["points"][i])
            point[j] = text
            new["polygon"]["points"][i] = point
    return new


@dataclass(frozen=True)
class Spring:
    """The base spring design of a study and its calibration (module docstring).

    doc : the geometry file's mapping (`source` its path); base : variable name -> SI length of
    the base design, for the entries the study varies; mu, alpha : the set's Ogden constants;
    dynamic_factor : Kr / Ks; identified : key -> the base set's value (KEYS it has);
    fe_base : key -> the FE value at the base geometry; factors : identified / fe_base.
    """

    source: str
    doc: dict
    base: dict
    mu: tuple
    alpha: tuple
    dynamic_factor: float
    identified: dict
    fe_base: dict = field(repr=False)  # repr (the study's fingerprint) names the inputs, not FE floats

    @property
    def factors(self) -> dict[str, float]:
        return {k: self.identified[k] / self.fe_base[k] if k in self.identified else 1.0 for k in KEYS}

    def geometry(self, values: dict):
        """The SpringGeometry of a variant (variable name -> length [m]; the rest at the base),
        read by `hem fe`'s parser and checks."""
        from hem_cli.fe.geometry import geometry_from_dict

        geom = geometry_from_dict(with_entries(self.doc, values), source=self.source)
        geom.require_cavity()
        return geom

    def parameters(self, values: dict) -> dict[str, float]:
        """Parameter key -> SI value of a variant: identified x FE(variant) / FE(base), i.e. the
        calibration factor x the FE value (the FE value itself where the set has none). The base
        design returns the identified values without an FE run."""
        values = {k: float(v) for k, v in values.items()}
        if all(values[k] == self.base[k] for k in values):
            fe = self.fe_base
        else:
            fe = spring_estimates(self.geometry(values), self.mu, self.alpha, self.dynamic_factor)
        return {k: self.identified[k] * (fe[k] / self.fe_base[k]) if k in self.identified else fe[k] for k in KEYS}


def calibrated_spring(source: str, names, base_set, *, where: str = "") -> Spring:
    """The Spring of the geometry file `source` for the variables `names` (`spring.` entries),
    with its base FE run once and its factors against `base_set` (a ParameterSet)."""
    from hem_cli.fe import require_felupe
    from hem_cli.fe.geometry import geometry_from_dict
    from hem_cli.params import PRODUCERS
    from hem_cli.units import parse_quantity
    from hem_cli.yamlio import read_mapping, read_text

    require_felupe()
    doc, lines = read_mapping(read_text(source, "spring geometry"), source, "spring geometry",
                              "with schema: hem.spring/1 and conical: or polygon:")
    geom = geometry_from_dict(doc, source=source, lines=lines)  # every check of `hem fe`
    geom.require_cavity()
    raw = entries(doc)
    base = {}
    for name in names:
        if name not in raw:
            raise InputError(f"variables.{name}: not a length entry of the spring geometry {source}", where=where,
                             hint="one of: " + ", ".join(raw))
        base[name] = parse_quantity(raw[name] if not isinstance(raw[name], dict) else
                                    f"{raw[name].get('value')} {raw[name].get('unit')}", "m", where=f"{source}: {name}")
    if not base_set.has("rubber.ogden.mu") and not base_set.has("rubber.ogden.alpha"):
        raise InputError("missing (the spring's FE needs the rubber's Ogden constants)", where="rubber.ogden",
                         hint=PRODUCERS["rubber.ogden"])
    mu, alpha = base_set.require("rubber.ogden.mu"), base_set.require("rubber.ogden.alpha")
    factor = float(base_set.value("rubber.dynamic_factor")) if base_set.has("rubber.dynamic_factor") else DEFAULT_DYNAMIC_FACTOR
    fe = spring_estimates(geom, mu, alpha, factor)
    bad = [k for k, v in fe.items() if not (math.isfinite(v) and v > 0)]
    if bad:
        raise InputError(f"the FE of the base geometry gives {bad[0]} = {fe[bad[0]]:g}", where=source)
    identified = {k: float(base_set.value(k)) for k in KEYS if base_set.has(k)}
    return Spring(source, doc, base, tuple(float(m) for m in mu), tuple(float(a) for a in alpha), factor, identified, fe)
