"""Duct cross-sections and their triangle meshes for `section` (scikit-fem, extra [fe]).

Shapes (lengths [m], frozen dataclasses): `Circle(diameter)`, `Rectangle(width, height)`,
`Polygon(points)` (a simple closed polygon, points listed once) and `Annulus(inner_diameter,
outer_diameter)` (the decoupler's rim leak). Each knows its area, wetted perimeter and hydraulic
diameter 4 A / P.

Meshes resolve the Stokes layer: the oscillating flow's velocity profile is flat in the core and
turns to zero at the wall over delta = sqrt(2 nu / w) (the Womersley number a / delta times
sqrt 2), so `section_mesh(shape, layer=delta)` grades the elements from a wall thickness
t_w = delta / wall_divisions up, by the ratio GROWTH per row, to the core size h_c = hydraulic
diameter / core_divisions (the thinner of t_w and h_c wins: at low Womersley numbers the core
size rules). LEVELS names (wall_divisions, core_divisions): coarse (2, 4), medium (4, 8), fine
(8, 16); each level halves both sizes.
- Circle: rings of nodes at graded radii (nodes per ring: the circumference over max(row
  thickness, h_c / 2), at least MIN_RING, alternate rings staggered by half a spacing), each pair
  of rings zipped into triangles, a fan at the centre; quadratic (isoparametric) triangles whose
  wall edge midpoints lie on the circle, so the wall is exact to O(h^4).
- Annulus: the flow is axisymmetric, so a thin sector (SECTOR, a graded grid in (r, theta),
  isoparametric walls) with symmetry lines at its radial cuts stands for the whole.
- Rectangle: a tensor grid graded toward each wall, each cell split into two triangles.
- Polygon: boundary nodes at the core size, a lattice inside, Delaunay kept inside (segments the
  Delaunay misses are split until all are edges), then triangles refined (red-green-blue, the
  straight walls unchanged) until each is no longer than t_w + (GROWTH - 1) d at its distance d
  from the wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError

LEVELS = {"coarse": (2.0, 4.0), "medium": (4.0, 8.0), "fine": (8.0, 16.0)}
GROWTH = 1.3  # thickness ratio of successive rows away from the wall
MIN_RING = 24  # nodes on the smallest ring
POLYGON_SIZE = 2.0  # polygon triangles are isotropic: their edges may be this many wall rows long
MAX_POLYGON_POINTS = 200
MAX_ELEMENTS = 400_000  # of one section mesh (P2: about 4 unknowns an element; ~1 GB in the solve)


@dataclass(frozen=True)
class Circle:
    diameter: float

    @property
    def area(self) -> float:
        return math.pi * self.diameter**2 / 4

    @property
    def perimeter(self) -> float:
        return math.pi * self.diameter

    @property
    def hydraulic_diameter(self) -> float:
        return self.diameter

    def describe(self) -> str:
        return f"circle, diameter {self.diameter * 1e3:.4g} mm"


@dataclass(frozen=True)
class Rectangle:
    width: float
    height: float

    @property
    def area(self) -> float:
        return self.width * self.height

    @property
    def perimeter(self) -> float:
        return 2 * (self.width + self.height)

    @property
    def hydraulic_diameter(self) -> float:
        return 4 * self.area / self.perimeter

    def describe(self) -> str:
        return f"rectangle, {self.width * 1e3:.4g} x {self.height * 1e3:.4g} mm"


@dataclass(frozen=True)
class Annulus:
    inner_diameter: float
    outer_diameter: float

    @property
    def area(self) -> float:
        return math.pi * (self.outer_diameter**2 - self.inner_diameter**2) / 4

    @property
    def perimeter(self) -> float:
        return math.pi * (self.outer_diameter + self.inner_diameter)

    @property
    def hydraulic_diameter(self) -> float:
        return self.outer_diameter - self.inner_diameter

    def describe(self) -> str:
        return f"annulus, diameters {self.inner_diameter * 1e3:.6g} / {self.outer_diameter * 1e3:.6g} mm"


@dataclass(frozen=True)
class Polygon:
    """points : ((x, y), ...) [m], a simple polygon listed once (counter-clockwise after construction)."""

    points: tuple[tuple[float, float], ...]

    def __post_init__(self):
        pts = [tuple(float(v) for v in p) for p in self.points]
        if len(pts) >= 2 and pts[0] == pts[-1]:
            pts = pts[:-1]
        check_simple_polygon(pts, where="section.points")
        if _signed_area(np.asarray(pts)) < 0:
            pts = pts[::-1]
        object.__setattr__(self, "points", tuple(pts))

    @property
    def array(self) -> np.ndarray:
        return np.asarray(self.points, dtype=float)

    @property
    def area(self) -> float:
        return _signed_area(self.array)

    @property
    def perimeter(self) -> float:
        p = self.array
        return float(np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1).sum())

    @property
    def hydraulic_diameter(self) -> float:
        return 4 * self.area / self.perimeter

    def describe(self) -> str:
        return f"polygon of {len(self.points)} points, {self.area * 1e6:.4g} mm^2"


def _signed_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def check_simple_polygon(pts, *, where: str) -> None:
    """Refuse a polygon with fewer than 3 points, repeated points, crossing edges or no area."""
    from hem_cli.fe.geometry import _segments_cross

    n = len(pts)
    if n < 3:
        raise InputError(f"the polygon has {n} points; need at least 3", where=where)
    if n > MAX_POLYGON_POINTS:
        raise InputError(f"the polygon has {n} points; at most {MAX_POLYGON_POINTS}", where=where)
    if not all(math.isfinite(v) for p in pts for v in p):
        raise InputError("the polygon has a non-finite coordinate", where=where)
    for i in range(n):
        if math.dist(pts[i], pts[(i + 1) % n]) == 0.0:
            raise InputError(f"polygon edge {i} has zero length (points {i} and {(i + 1) % n} coincide)", where=where)
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            if _segments_cross(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n]):
                raise InputError(f"the polygon intersects itself: edges {i} and {j} cross", where=where,
                                 hint="list the points in order around the section, each once")
    if abs(_signed_area(np.asarray(pts))) <= 1e-12 * max(abs(v) for p in pts for v in p) ** 2:
        raise InputError("the polygon encloses no area", where=where)


@dataclass(frozen=True)
class SectionMesh:
    """A triangle mesh of one section. mesh : skfem MeshTri1 or MeshTri2 (curved walls).

    wall_size, core_size : [m] the first row's thickness and the core element size it was built
    for; layer : [m] the Stokes-layer thickness resolved; level : the LEVELS name or None.
    walls : the boundary facets where u = 0 (None: all; the others are symmetry lines); copies :
    how many such meshes make the section (Q of the section = copies x Q of the mesh).
    """

    shape: object
    mesh: object
    layer: float
    wall_size: float
    core_size: float
    level: str | None
    walls: object = None
    copies: float = 1.0

    @property
    def elements(self) -> int:
        return int(self.mesh.t.shape[1])

    @property
    def nodes(self) -> int:
        return int(self.mesh.p.shape[1])


def section_mesh(shape, *, layer: float, level: str = "medium") -> SectionMesh:
    """Mesh `shape`, resolving a Stokes layer of thickness `layer` [m] at mesh `level`."""
    if level not in LEVELS:
        raise InputError(f"unknown mesh level '{level}'", where="--mesh", hint=f"use {', '.join(LEVELS)}")
    wall_div, core_div = LEVELS[level]
    if not (layer > 0 and math.isfinite(layer)):
        raise InputError(f"the Stokes layer must be positive, got {layer}", where="section mesh")
    core = shape.hydraulic_diameter / core_div
    wall = min(layer / wall_div, core)
    if isinstance(shape, Circle):
        mesh = _disk(shape.diameter / 2, wall, core)
    elif isinstance(shape, Annulus):
        mesh, walls, copies = _annulus(shape.inner_diameter / 2, shape.outer_diameter / 2, wall, core)
        return SectionMesh(shape, mesh, layer, wall, core, level, walls=walls, copies=copies)
    elif isinstance(shape, Rectangle):
        mesh = _rectangle(shape.width, shape.height, wall, core)
    elif isinstance(shape, Polygon):
        mesh = _polygon(shape.array, wall, core)
    else:
        raise TypeError(f"not a section shape: {shape!r}")
    return SectionMesh(shape, mesh, layer, wall, core, level)


def _rows(length: float, wall: float, core: float) -> np.ndarray:
    """Node positions 0..length/2 from a wall: first row `wall`, growing by GROWTH up to `core`."""
    half = length / 2
    x = [0.0]
    t = wall
    while x[-1] + t < half:
        x.append(x[-1] + t)
        t = min(t * GROWTH, core)
    # spread the remainder over the last rows so the centre row is not a sliver
    x = np.asarray(x)
    if len(x) > 1 and half - x[-1] < 0.5 * t:
        x = x[:-1]
    x = np.append(x, half)
    return x


def _graded(length: float, wall: float, core: float) -> np.ndarray:
    """Node positions 0..length graded toward both ends."""
    half = _rows(length, wall, core)
    return np.concatenate([half, length - half[-2::-1]])


def _check_size(n: int) -> None:
    if n > MAX_ELEMENTS:
        raise InputError(f"the section mesh would have about {n:,} elements; at most {MAX_ELEMENTS:,}",
                         where="--mesh", hint="a coarser --mesh or a lower top frequency")


def _rectangle(width: float, height: float, wall: float, core: float):
    from skfem import MeshTri

    x, y = _graded(width, wall, core), _graded(height, wall, core)
    _check_size(2 * (len(x) - 1) * (len(y) - 1))
    return MeshTri.init_tensor(x, y)


def _ring_counts(radii, spacing) -> list[int]:
    """Nodes per ring: the circumference over the spacing, at least 6 (MIN_RING off the centre),
    never more on a ring than on the next one outward (the strips below zip any two counts)."""
    counts = [max(6 if r < 0.25 * radii.max() else MIN_RING, int(math.ceil(2 * math.pi * r / s)))
              for r, s in zip(radii, spacing)]
    return counts


def _strip(i0: int, n0: int, th0: np.ndarray, i1: int, n1: int, th1: np.ndarray) -> list:
    """Triangles between two closed rings of nodes i0.. (n0, angles th0) and i1.. (n1, th1),
    both increasing in angle: zip the rings by angle, each triangle advancing on one ring."""
    tris = []
    a = b = 0
    while a < n0 or b < n1:
        next_a = th0[(a + 1) % n0] + (2 * math.pi if a + 1 >= n0 else 0.0)
        next_b = th1[(b + 1) % n1] + (2 * math.pi if b + 1 >= n1 else 0.0)
        if b >= n1 or (a < n0 and next_a <= next_b):
            tris.append((i0 + a % n0, i0 + (a + 1) % n0, i1 + b % n1))
            a += 1
        else:
            tris.append((i0 + a % n0, i1 + (b + 1) % n1, i1 + b % n1))
            b += 1
    return tris


def _rings(radii, counts, *, centre: bool):
    """Points (2, n) and counter-clockwise triangles (3, m) of rings at `radii` (increasing) with
    `counts` nodes (alternate rings staggered by half a spacing); `centre` adds the fan to r = 0."""
    pts, tris, rings = [], [], []
    start = 0
    if centre:
        pts.append((0.0, 0.0))
        start = 1
    for j, (r, n) in enumerate(zip(radii, counts)):
        th = 2 * math.pi * (np.arange(n) + 0.5 * (j % 2)) / n
        pts.extend(zip(r * np.cos(th), r * np.sin(th)))
        rings.append((start, n, th))
        start += n
    if centre:
        i0, n0, _ = rings[0]
        tris.extend((0, i0 + k, i0 + (k + 1) % n0) for k in range(n0))
    for (i0, n0, th0), (i1, n1, th1) in zip(rings[:-1], rings[1:]):
        tris.extend(_strip(i0, n0, th0, i1, n1, th1))
    p, t = np.asarray(pts).T, np.asarray(tris).T
    x, y = p[0, t], p[1, t]
    area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
    t = np.where(area < 0, t[[0, 2, 1]], t)
    return p, t


def _curved(points: np.ndarray, tri: np.ndarray, circles) -> object:
    """MeshTri2 of ring triangles with each wall edge's midpoint moved onto the nearest of
    `circles` (radii about 0): isoparametric walls. (Moving the midpoints of the inner rows'
    edges onto their rings as well measured worse: it bends the thin rows' elements.)"""
    from dataclasses import replace

    from skfem import MeshTri, MeshTri2

    _check_size(tri.shape[1])
    m2 = MeshTri2.from_mesh(MeshTri(points, tri))
    dofs = m2.dofs.get_facet_dofs(m2.boundary_facets()).flatten()
    loc = m2.doflocs.copy()
    r = np.linalg.norm(loc[:, dofs], axis=0)
    c = np.asarray(circles, dtype=float)
    loc[:, dofs] *= c[np.argmin(np.abs(r[None, :] - c[:, None]), axis=0)] / r
    return replace(m2, doflocs=loc)


def _disk(radius: float, wall: float, core: float):
    depth = _rows(2 * radius, wall, core)  # distance from the wall, 0..radius
    thickness = np.diff(depth, prepend=0.0)
    thickness[0] = thickness[1] if len(thickness) > 1 else radius
    spacing = np.maximum(thickness, core / 2)
    radii, spacing = (radius - depth)[::-1][1:], spacing[::-1][1:]  # inner ring first, no r = 0
    counts = _ring_counts(radii, spacing)
    for j in range(len(counts) - 2, -1, -1):
        counts[j] = min(counts[j], counts[j + 1])
    p, t = _rings(radii, counts, centre=True)
    return _curved(p, t, [radius])


SECTOR = 2 * math.pi / 256  # angle of the annulus's meshed sector
SECTOR_CELLS = 2


def _annulus(inner: float, outer: float, wall: float, core: float):
    """A sector of SECTOR of the annulus, a graded (r, theta) grid: the flow is axisymmetric, so
    the sector's radial cuts are symmetry lines (natural condition) and Q = Q_sector 2 pi / SECTOR."""
    from dataclasses import replace

    from skfem import MeshTri, MeshTri2

    radii = inner + _graded(outer - inner, wall, core)
    theta = np.linspace(-SECTOR / 2, SECTOR / 2, SECTOR_CELLS + 1)
    _check_size(2 * (len(radii) - 1) * SECTOR_CELLS)
    polar = MeshTri.init_tensor(radii, theta)
    r, th = polar.p
    m2 = MeshTri2.from_mesh(MeshTri(np.vstack([r * np.cos(th), r * np.sin(th)]), polar.t))
    loc = m2.doflocs.copy()
    facets = m2.boundary_facets()
    dofs = m2.dofs.get_facet_dofs(facets).flatten()
    rr = np.linalg.norm(loc[:, dofs], axis=0)
    on_wall = np.minimum(np.abs(rr - inner), np.abs(rr - outer)) < 0.25 * wall
    target = np.where(np.abs(rr - inner) < np.abs(rr - outer), inner, outer)
    loc[:, dofs[on_wall]] *= target[on_wall] / rr[on_wall]
    mesh = replace(m2, doflocs=loc)
    vr = np.linalg.norm(mesh.p[:, mesh.facets[:, facets]], axis=0)  # (2, n) radii of the facets' vertices
    walls = facets[np.all(np.abs(vr - inner) < 1e-9 * outer, axis=0) | np.all(np.abs(vr - outer) < 1e-9 * outer, axis=0)]
    return mesh, walls, 2 * math.pi / SECTOR


def _inside(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule: which of points (2, n) lie inside poly (m, 2)."""
    x, y = points
    inside = np.zeros(x.shape, dtype=bool)
    px, py = poly[:, 0], poly[:, 1]
    qx, qy = np.roll(px, -1), np.roll(py, -1)
    for x0, y0, x1, y1 in zip(px, py, qx, qy):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xc)
    return inside


def _wall_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance of points (2, n) to the polygon's edges."""
    d = np.full(points.shape[1], np.inf)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        ab = b - a
        t = np.clip(((points.T - a) @ ab) / (ab @ ab), 0, 1)
        d = np.minimum(d, np.linalg.norm(points.T - (a + t[:, None] * ab), axis=1))
    return d


def _polygon(poly: np.ndarray, wall: float, core: float):
    from scipy.spatial import Delaunay
    from skfem import MeshTri

    area = _signed_area(poly)
    spacing = core
    for _ in range(12):
        boundary = []
        for a, b in zip(poly, np.roll(poly, -1, axis=0)):
            n = max(1, int(math.ceil(np.linalg.norm(b - a) / spacing)))
            boundary.extend(a + (b - a) * k / n for k in range(n))
        boundary = np.asarray(boundary).T
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        gx = np.arange(lo[0] + core / 2, hi[0], core)
        gy = np.arange(lo[1] + core * math.sqrt(3) / 4, hi[1], core * math.sqrt(3) / 2)
        X, Y = np.meshgrid(gx, gy)
        X = X + (np.arange(len(gy))[:, None] % 2) * core / 2
        lattice = np.vstack([X.ravel(), Y.ravel()])
        lattice = lattice[:, _inside(lattice, poly)]
        lattice = lattice[:, _wall_distance(lattice, poly) > 0.6 * core]
        pts = np.hstack([boundary, lattice])
        tri = Delaunay(pts.T).simplices.T
        tri = tri[:, _inside(pts[:, tri].mean(axis=1), poly)]
        x, y = pts[0, tri], pts[1, tri]
        covered = 0.5 * np.abs((x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]))
        tri = tri[:, covered > 1e-9 * core**2]  # slivers of collinear wall points (qhull keeps some)
        if abs(covered.sum() - area) <= 1e-9 * area:
            used = np.unique(tri)
            index = np.full(pts.shape[1], -1)
            index[used] = np.arange(used.size)
            pts, tri = pts[:, used], index[tri]
            break
        spacing /= 2  # a boundary segment Delaunay missed: split every segment and retry
    else:
        raise InputError("could not triangulate the polygon", where="section.points",
                         hint="a simpler outline (fewer, less acute corners)")
    m = MeshTri(pts, tri)
    for _ in range(60):
        centroid = m.p[:, m.t].mean(axis=1)
        d = _wall_distance(centroid, poly)
        edges = np.linalg.norm(m.p[:, m.t] - m.p[:, np.roll(m.t, 1, axis=0)], axis=0).max(axis=0)
        marked = np.nonzero(edges > POLYGON_SIZE * (wall + (GROWTH - 1) * d))[0]
        if marked.size == 0:
            break
        _check_size(m.t.shape[1] + 3 * marked.size)
        m = m.refined(marked)
    return m


__all__ = ["Circle", "Rectangle", "Polygon", "Annulus", "SectionMesh", "section_mesh", "LEVELS", "check_simple_polygon"]
