"""Meridian section of an axisymmetric rubber spring: geometry YAML -> `SpringGeometry`.

Conventions:
- Coordinates (r, z) [m] in the meridian plane: r >= 0 radial, z axial (up). The mount axis is r = 0.
- The outline is a closed polygon of the rubber, points listed once (the last edge closes back to
  the first point); it is stored counter-clockwise in (r, z), so the rubber lies left of each edge.
- Edge i runs from point i to point i+1 and carries one tag:
    insert   bonded to the rigid inner metal part, which the FE moves axially
    housing  bonded to the rigid outer metal part, fixed
    cavity   wetted by the upper-chamber fluid (follower pressure, volume change)
    free     traction-free rubber surface
- The cavity edges form one chain from the insert (or the axis) to the housing (or the axis); the
  insert's own face between the axis and the chain's insert end is taken as wetted (the rigid
  insert closes the chamber), the housing likewise.

YAML forms (every length with its unit, "25 mm" or {value: 25, unit: mm}; a bare number other
than 0 is refused: units are never guessed, and a drawing's 25 is not 25 m):

    schema: hem.spring/1
    name: example
    conical:                       # a four-sided conical shear spring
      insert_radius: 20 mm         # r of the insert's bonded cylinder
      insert_height: 30 mm         # bonded height on the insert
      housing_radius: 50 mm        # r of the housing's bonded bore
      housing_height: 30 mm        # bonded height on the housing
      rise: 20 mm                  # axial offset of the insert's bond above the housing's
    mesh: {size: 2.5 mm}           # optional: coarse element size (default: shortest side / 8)

    polygon:                       # or a general outline
      points: [[20 mm, 20 mm], [50 mm, 0 mm], ...]     # (r, z)
      tags: [cavity, housing, free, insert]            # one per edge (at most MAX_POINTS points)

For the conical spring: A = (Ri, rise), B = (Ro, 0), C = (Ro, Hh), D = (Ri, rise + Hi); edges
A-B cavity (the underside), B-C housing, C-D free (the top), D-A insert. Its mean wall thickness
(normal to the cone) is reported as `wall_thickness`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError

TAGS = ("insert", "housing", "cavity", "free")


def parse_length(value, where: str) -> float:
    """A length [m] from '25 mm', {value: 25, unit: mm} or 0; a bare number is refused."""
    from hem_cli.units import parse_quantity

    if isinstance(value, dict):
        if "value" not in value or "unit" not in value or set(value) - {"value", "unit"}:
            raise InputError("a length as a mapping is {value: ..., unit: ...}", where=where,
                             hint="or write it as text, e.g. '25 mm'")
        value = f"{value['value']} {value['unit']}"
    return parse_quantity(value, "m", where=where)


def segments_cross(p1, p2, q1, q2) -> bool:
    """Proper or touching intersection of segments p1-p2 and q1-q2 (2-D)."""

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def on_seg(a, b, c, tol):
        return (min(a[0], b[0]) - tol <= c[0] <= max(a[0], b[0]) + tol
                and min(a[1], b[1]) - tol <= c[1] <= max(a[1], b[1]) + tol)

    scale = max(abs(v) for p in (p1, p2, q1, q2) for v in p) or 1.0
    tol = 1e-12 * scale * scale
    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    if ((d1 > tol and d2 < -tol) or (d1 < -tol and d2 > tol)) and (
        (d3 > tol and d4 < -tol) or (d3 < -tol and d4 > tol)
    ):
        return True
    t = 1e-12 * scale
    return any(
        abs(d) <= tol and on_seg(a, b, c, t)
        for d, a, b, c in ((d1, q1, q2, p1), (d2, q1, q2, p2), (d3, p1, p2, q1), (d4, p1, p2, q2))
    )


@dataclass(frozen=True)
class SpringGeometry:
    """The rubber's meridian outline with tagged edges (see the module docstring).

    points : ((r, z), ...) [m], counter-clockwise after construction; tags : one per edge, edge i
    from point i to point i+1 (cyclic). size : [m] coarse element size. name : label for messages.
    wall_thickness : [m] for a conical spring, else None.
    """

    points: tuple[tuple[float, float], ...]
    tags: tuple[str, ...]
    size: float
    name: str = "spring"
    wall_thickness: float | None = None

    def __post_init__(self):
        where = self.name
        pts, tags = _closed_outline([tuple(float(v) for v in p) for p in self.points],
                                    tuple(str(t) for t in self.tags), where)
        _check_tags(pts, tags, where)
        _check_edges(pts, where)
        pts, tags = _counter_clockwise(pts, tags, where)
        _check_bonded(tags, where)
        if not (self.size > 0 and math.isfinite(self.size)):
            raise InputError(f"element size must be positive, got {self.size}", where=where)
        object.__setattr__(self, "points", tuple(pts))
        object.__setattr__(self, "tags", tags)

    @property
    def array(self) -> np.ndarray:
        """Points as an (n, 2) array [m]."""
        return np.asarray(self.points, dtype=float)

    def edges(self, tag: str) -> list[tuple[np.ndarray, np.ndarray]]:
        """The (start, end) points of every edge with this tag."""
        p = self.array
        n = len(p)
        return [(p[i], p[(i + 1) % n]) for i, t in enumerate(self.tags) if t == tag]

    def require_cavity(self) -> None:
        """Raise InputError unless the cavity edges form one chain between insert/housing/axis."""
        if "cavity" not in self.tags:
            raise InputError("no edge is tagged 'cavity'", where=self.name,
                             hint="tag the edges wetted by the upper-chamber fluid 'cavity'")
        n = len(self.tags)
        cav = [t == "cavity" for t in self.tags]
        starts = [i for i in range(n) if cav[i] and not cav[i - 1]]
        if len(starts) != 1:
            raise InputError(f"the cavity edges form {len(starts)} separate chains; need one", where=self.name)
        i0 = starts[0]
        i1 = i0
        while cav[(i1 + 1) % n]:
            i1 = (i1 + 1) % n
        p = self.array
        tol = 1e-9 * float(np.abs(p).max())
        for end, nb in ((p[i0], self.tags[i0 - 1]), (p[(i1 + 1) % n], self.tags[(i1 + 1) % n])):
            if nb not in ("insert", "housing") and abs(end[0]) > tol:
                raise InputError(
                    f"the cavity chain ends at r = {end[0] * 1e3:.4g} mm, z = {end[1] * 1e3:.4g} mm "
                    "on a free edge: the chamber is open",
                    where=self.name, hint="the cavity edges must run from the insert or the axis to the housing",
                )

    def cavity_insert_radius(self) -> float:
        """Radius [m] of the cavity chain's end on the insert (0 if it ends on the axis)."""
        n = len(self.tags)
        p = self.array
        for i in range(n):
            if self.tags[i] == "cavity" and self.tags[i - 1] == "insert":
                return float(p[i][0])
            if self.tags[i] == "cavity" and self.tags[(i + 1) % n] == "insert":
                return float(p[(i + 1) % n][0])
        return 0.0


def _closed_outline(pts: list, tags: tuple, where: str) -> tuple[list, tuple]:
    """The outline's points (at least 3, each a finite (r, z)) with a repeated closing point
    dropped, and its tags (one surplus tag dropped with it)."""
    if len(pts) < 3:
        raise InputError(f"the outline has {len(pts)} points; need at least 3", where=where)
    if any(len(p) != 2 for p in pts):
        raise InputError("every outline point needs two coordinates (r, z)", where=where)
    if not all(math.isfinite(v) for p in pts for v in p):
        raise InputError("the outline has a non-finite coordinate", where=where)
    if math.dist(pts[0], pts[-1]) == 0.0:
        pts = pts[:-1]  # closing point repeated
        tags = tags[: len(pts)] if len(tags) > len(pts) else tags
    return pts, tags


def _check_tags(pts: list, tags: tuple, where: str) -> None:
    """One known tag per edge, and no point left of the axis."""
    if len(tags) != len(pts):
        raise InputError(
            f"the outline has {len(pts)} edges but {len(tags)} tags; give one tag per edge "
            "(edge i runs from point i to point i+1, the last closes the outline)",
            where=where,
        )
    bad = [t for t in tags if t not in TAGS]
    if bad:
        raise InputError(f"unknown edge tag '{bad[0]}'", where=where, hint=f"tags are {', '.join(TAGS)}")
    if min(p[0] for p in pts) < -1e-12 * max(abs(p[0]) for p in pts):
        raise InputError("the outline crosses the axis: radius r must be >= 0", where=where)


def _check_edges(pts: list, where: str) -> None:
    """No edge of zero length, and no two edges that are not neighbours cross."""
    n = len(pts)
    for i in range(n):
        if math.dist(pts[i], pts[(i + 1) % n]) == 0.0:
            raise InputError(f"outline edge {i} has zero length (points {i} and {(i + 1) % n} coincide)", where=where)
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # neighbours share a point
            if segments_cross(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n]):
                raise InputError(f"the outline intersects itself: edges {i} and {j} cross", where=where)


def _counter_clockwise(pts: list, tags: tuple, where: str) -> tuple[list, tuple]:
    """The outline counter-clockwise in (r, z) (its signed area positive), each tag kept on its edge."""
    n = len(pts)
    area2 = sum(pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1] for i in range(n))
    if area2 == 0.0:
        raise InputError("the outline encloses no area", where=where)
    if area2 < 0:  # make it counter-clockwise; edge i (p_i -> p_i+1) becomes reversed
        pts = pts[::-1]
        tags = tuple(tags[(n - 2 - k) % n] for k in range(n))
    return pts, tags


def _check_bonded(tags: tuple, where: str) -> None:
    """The rubber is bonded to both metal parts."""
    for needed in ("insert", "housing"):
        if needed not in tags:
            raise InputError(f"no edge is tagged '{needed}'", where=where,
                             hint="tag the rubber's bonded edges 'insert' and 'housing'")


def conical_spring(insert_radius: float, insert_height: float, housing_radius: float,
                   housing_height: float, rise: float, *, size: float | None = None,
                   name: str = "conical spring") -> SpringGeometry:
    """The four-sided conical spring of the module docstring (all lengths [m])."""
    for key, v in (("insert_radius", insert_radius), ("insert_height", insert_height),
                   ("housing_radius", housing_radius), ("housing_height", housing_height)):
        if not v > 0:
            raise InputError(f"{key} must be positive, got {v}", where=name)
    if not housing_radius > insert_radius:
        raise InputError("housing_radius must exceed insert_radius", where=name)
    ri, hi, ro, ho = insert_radius, insert_height, housing_radius, housing_height
    pts = ((ri, rise), (ro, 0.0), (ro, ho), (ri, rise + hi))
    sides = [math.dist(pts[i], pts[(i + 1) % 4]) for i in range(4)]
    theta = math.atan2(rise, ro - ri)
    wall = 0.5 * (hi + ho) * math.cos(theta)
    if size is None:
        size = min(sides) / 8.0
    return SpringGeometry(points=pts, tags=("cavity", "housing", "free", "insert"), size=size,
                          name=name, wall_thickness=wall)


_CONICAL_KEYS = ("insert_radius", "insert_height", "housing_radius", "housing_height", "rise")


SCHEMA = "hem.spring/1"
MAX_POINTS = 1000  # of a polygon outline: a meridian section needs tens


def geometry_from_dict(doc: dict, *, source: str = "<geometry>", lines: dict | None = None) -> SpringGeometry:
    """Build a SpringGeometry from a parsed geometry YAML document (see the module docstring).

    lines : dotted key -> line in the file (`yamlio.read_yaml`), for `file:line: key` in errors.
    """
    lines = lines or {}

    def at(key: str) -> str:
        return f"{source}:{lines[key]}: {key}" if key in lines else f"{source}: {key}"

    _check_document(doc, source, lines)
    name = str(doc.get("name", source))
    size = _mesh_size(doc, source, at)
    if ("conical" in doc) == ("polygon" in doc):
        raise InputError("give exactly one of 'conical' and 'polygon'", where=source)
    if "conical" in doc:
        return conical_spring(**_conical_lengths(doc["conical"], source, at), size=size, name=name)
    pts, tags = _polygon_outline(doc["polygon"], source, at)
    if size is None:
        arr = np.asarray(pts)
        lengths = np.linalg.norm(np.roll(arr, -1, axis=0) - arr, axis=1)
        size = float(np.min(lengths)) / 2.0 if len(arr) else 1.0
    return SpringGeometry(points=tuple(pts), tags=tuple(tags), size=size, name=name)


DOCUMENT_KEYS = {"schema", "name", "conical", "polygon", "mesh"}


def _check_document(doc, source: str, lines: dict) -> None:
    """A mapping of known keys, with this schema if it names one."""
    from hem_cli.yamlio import check_schema

    if not isinstance(doc, dict):
        raise InputError("a spring geometry must be a mapping", where=source)
    for key in doc:
        if key not in DOCUMENT_KEYS:
            raise InputError(f"unknown key '{key}'", where=source, hint=f"keys are {', '.join(sorted(DOCUMENT_KEYS))}")
    if "schema" in doc:
        check_schema(doc["schema"], SCHEMA, key="schema", where=f"{source}:{lines['schema']}" if "schema" in lines else source)


def _mesh_size(doc: dict, source: str, at) -> float | None:
    """mesh.size [m], or None when the document gives none."""
    if "mesh" not in doc:
        return None
    mesh = doc["mesh"] or {}
    if not isinstance(mesh, dict) or set(mesh) - {"size"}:
        raise InputError("'mesh' takes only 'size'", where=f"{source}: mesh")
    return parse_length(mesh["size"], at("mesh.size")) if "size" in mesh else None


def _conical_lengths(c, source: str, at) -> dict[str, float]:
    """The five lengths [m] of a conical: block, by conical_spring's keyword."""
    if not isinstance(c, dict):
        raise InputError("'conical' must be a mapping", where=f"{source}: conical")
    for key in c:
        if key not in _CONICAL_KEYS:
            raise InputError(f"unknown key '{key}'", where=f"{source}: conical",
                             hint=f"keys are {', '.join(_CONICAL_KEYS)}")
    missing = [k for k in _CONICAL_KEYS if k not in c]
    if missing:
        raise InputError(f"missing '{missing[0]}'", where=f"{source}: conical")
    return {k: parse_length(c[k], at(f"conical.{k}")) for k in _CONICAL_KEYS}


def _polygon_outline(poly, source: str, at) -> tuple[list[tuple[float, float]], list[str]]:
    """The points [m] and edge tags of a polygon: block, as written (SpringGeometry checks the outline)."""
    if not isinstance(poly, dict) or "points" not in poly or "tags" not in poly:
        raise InputError("'polygon' needs 'points' and 'tags'", where=f"{source}: polygon")
    for key in ("points", "tags"):
        if not isinstance(poly[key], list):
            raise InputError(f"'{key}' must be a list", where=at(f"polygon.{key}"))
    if len(poly["points"]) > MAX_POINTS:  # the outline checks are quadratic in the points
        raise InputError(f"the outline has {len(poly['points'])} points; at most {MAX_POINTS}", where=at("polygon.points"))
    pts = []
    for i, p in enumerate(poly["points"]):
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            raise InputError(f"point {i} must be [r, z]", where=at("polygon.points"))
        pts.append((parse_length(p[0], f"{at('polygon.points')}[{i}]"), parse_length(p[1], f"{at('polygon.points')}[{i}]")))
    tags = [str(t) for t in poly["tags"]]
    if len(pts) >= 2 and math.dist(pts[0], pts[-1]) > 0 and len(tags) == len(pts) - 1:
        raise InputError(
            f"the outline is open: {len(pts)} points but {len(tags)} edge tags, and the last point "
            "differs from the first",
            where=f"{source}: polygon", hint="close the outline: one tag per edge, the last edge back to point 0",
        )
    if len(pts) < 3:
        raise InputError(f"the outline has {len(pts)} points; need at least 3", where=at("polygon.points"))
    return pts, tags


def load_geometry(path, *, require_cavity: bool = True) -> SpringGeometry:
    """Read a geometry YAML file (see the module docstring) through `yamlio` (UTF-8, no duplicate
    keys or aliases, a mapping); errors name the file and, where known, the line."""
    from hem_cli.yamlio import read_mapping, read_text

    source = str(path)
    doc, lines = read_mapping(read_text(path, "spring geometry"), source, "spring geometry",
                              f"with schema: {SCHEMA} and conical: or polygon:")
    geom = geometry_from_dict(doc, source=source, lines=lines)
    if require_cavity:
        geom.require_cavity()
    return geom
