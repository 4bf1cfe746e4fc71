"""Quadrilateral meshes of a `SpringGeometry` (numpy/scipy only; felupe is not needed here).

- A four-sided outline gets a structured (transfinite) mesh; n1 x n2 cells with n_i from the
  longer of each pair of opposite sides over the element size.
- Any other outline: boundary points at spacing <= h, a triangular lattice inside, a Delaunay
  triangulation kept inside the outline, each triangle split into three quads (centroid and edge
  midpoints), then a few sweeps of Laplacian smoothing of the interior points.
- `level` k splits every quad into four, k times: meshes of one geometry at levels 0, 1, 2 are
  nested, element size h / 2^k, as Richardson extrapolation wants. The outline is straight-sided,
  so refinement does not change the geometry.

Cells are counter-clockwise in (r, z). Each mesh point is tagged with the outline edges it lies on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError
from hem_cli.fe.geometry import SpringGeometry

LEVELS = {"coarse": 0, "medium": 1, "fine": 2}


@dataclass(frozen=True)
class QuadMesh:
    """points : (n, 2) [m] in (r, z); cells : (m, 4) counter-clockwise in (r, z).

    on_edge : (n, n_edges) bool, point i lies on outline edge j. size : [m] nominal element
    size h / 2^level. base_size : [m] h; level : refinement level.
    """

    points: np.ndarray
    cells: np.ndarray
    on_edge: np.ndarray
    size: float
    base_size: float
    level: int

    def mask(self, geometry: SpringGeometry, tag: str) -> np.ndarray:
        """Points on any outline edge with this tag."""
        cols = [j for j, t in enumerate(geometry.tags) if t == tag]
        if not cols:
            return np.zeros(len(self.points), dtype=bool)
        return self.on_edge[:, cols].any(axis=1)

    def boundary_faces(self) -> np.ndarray:
        """(k, 2) point pairs of the boundary faces, ordered with the rubber on the left."""
        f = np.concatenate([self.cells[:, [0, 1]], self.cells[:, [1, 2]], self.cells[:, [2, 3]], self.cells[:, [3, 0]]])
        key = np.sort(f, axis=1)
        _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        return f[counts[inv.ravel()] == 1]

    def tagged_faces(self, geometry: SpringGeometry, tag: str) -> np.ndarray:
        """Boundary faces lying on an outline edge with this tag (rubber on the left)."""
        faces = self.boundary_faces()
        cols = [j for j, t in enumerate(geometry.tags) if t == tag]
        if not cols:
            return faces[:0]
        both = self.on_edge[faces[:, 0]][:, cols] & self.on_edge[faces[:, 1]][:, cols]
        return faces[both.any(axis=1)]


def _signed_area(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    x = points[cells]
    return 0.5 * np.sum(x[..., 0] * np.roll(x[..., 1], -1, axis=1) - np.roll(x[..., 0], -1, axis=1) * x[..., 1], axis=1)


def _structured(p: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    a, b, c, d = p
    n1 = max(2, int(np.ceil(max(np.linalg.norm(b - a), np.linalg.norm(c - d)) / h)))
    n2 = max(2, int(np.ceil(max(np.linalg.norm(c - b), np.linalg.norm(d - a)) / h)))
    s, t = np.meshgrid(np.linspace(0, 1, n1 + 1), np.linspace(0, 1, n2 + 1), indexing="ij")
    s, t = s[..., None], t[..., None]
    pts = (1 - s) * (1 - t) * a + s * (1 - t) * b + s * t * c + (1 - s) * t * d
    idx = np.arange((n1 + 1) * (n2 + 1)).reshape(n1 + 1, n2 + 1)
    cells = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1).reshape(-1, 4)
    return pts.reshape(-1, 2), cells


def _inside(poly: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test for points q (m, 2)."""
    x, y = q[:, 0:1], q[:, 1:2]
    x1, y1 = poly[:, 0], poly[:, 1]
    x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
    cond = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    return (np.sum(cond & (x < xc), axis=1) % 2) == 1


def _dist_to_outline(poly: np.ndarray, q: np.ndarray) -> np.ndarray:
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("mkj,kj->mk", q[:, None, :] - a[None], ab) / np.sum(ab * ab, axis=1), 0, 1)
    closest = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(q[:, None, :] - closest, axis=2), axis=1)


def _unstructured(poly: np.ndarray, h: float, name: str) -> tuple[np.ndarray, np.ndarray]:
    from scipy.spatial import Delaunay

    bnd = []
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / h)))
        bnd.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
    bnd = np.concatenate(bnd)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    dy = h * np.sqrt(3) / 2
    rows = []
    for k, y in enumerate(np.arange(lo[1], hi[1] + dy, dy)):
        xs = np.arange(lo[0] + (h / 2 if k % 2 else 0.0), hi[0] + h, h)
        rows.append(np.column_stack([xs, np.full_like(xs, y)]))
    lattice = np.concatenate(rows)
    lattice = lattice[_inside(poly, lattice)]
    lattice = lattice[_dist_to_outline(poly, lattice) > 0.6 * h]
    pts = np.concatenate([bnd, lattice])
    tri = Delaunay(pts).simplices
    tri = tri[_inside(poly, pts[tri].mean(axis=1))]
    # every boundary segment must be a triangle edge (the Delaunay mesh conforms to the outline)
    nb = len(bnd)
    seg = {tuple(sorted((i, (i + 1) % nb))) for i in range(nb)}
    edges = {tuple(sorted(e)) for t in tri for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    if not seg <= edges:
        raise InputError(f"the outline could not be meshed at element size {h * 1e3:.3g} mm "
                         "(a boundary edge was lost)", where=name,
                         hint="give a smaller mesh size or fewer sharp concave corners")
    area = _signed_area(pts, tri)
    tri[area < 0] = tri[area < 0][:, ::-1]
    # split each triangle into three quads: centroid, edge midpoints
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    uniq, inv = np.unique(np.sort(e, axis=1), axis=0, return_inverse=True)
    inv = inv.ravel()
    nt = len(tri)
    mid = pts[uniq].mean(axis=1)
    cen = pts[tri].mean(axis=1)
    n0, ne = len(pts), len(uniq)
    allpts = np.concatenate([pts, mid, cen])
    m01, m12, m20 = inv[:nt] + n0, inv[nt:2 * nt] + n0, inv[2 * nt:] + n0
    c = np.arange(nt) + n0 + ne
    cells = np.concatenate([
        np.column_stack([tri[:, 0], m01, c, m20]),
        np.column_stack([tri[:, 1], m12, c, m01]),
        np.column_stack([tri[:, 2], m20, c, m12]),
    ])
    # Laplacian smoothing of interior points (boundary points stay)
    fe = np.concatenate([cells[:, [0, 1]], cells[:, [1, 2]], cells[:, [2, 3]], cells[:, [3, 0]]])
    key = np.sort(fe, axis=1)
    _, finv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    boundary = np.zeros(len(allpts), dtype=bool)
    boundary[fe[counts[finv.ravel()] == 1].ravel()] = True
    i, j = fe[:, 0], fe[:, 1]
    deg = np.bincount(np.concatenate([i, j]), minlength=len(allpts)).astype(float)
    for _ in range(8):
        s = np.zeros_like(allpts)
        np.add.at(s, i, allpts[j])
        np.add.at(s, j, allpts[i])
        new = s / deg[:, None]
        trial = np.where(boundary[:, None], allpts, new)
        if np.all(_signed_area(trial, cells) > 0):
            allpts = trial
    return allpts, cells


def _split(points: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    e = np.concatenate([cells[:, [0, 1]], cells[:, [1, 2]], cells[:, [2, 3]], cells[:, [3, 0]]])
    uniq, inv = np.unique(np.sort(e, axis=1), axis=0, return_inverse=True)
    inv = inv.ravel()
    m = len(cells)
    n0 = len(points)
    mids = points[uniq].mean(axis=1)
    cen = points[cells].mean(axis=1)
    pts = np.concatenate([points, mids, cen])
    a, b, c, d = (inv[k * m:(k + 1) * m] + n0 for k in range(4))
    o = np.arange(m) + n0 + len(uniq)
    q = cells
    new = np.concatenate([
        np.column_stack([q[:, 0], a, o, d]),
        np.column_stack([a, q[:, 1], b, o]),
        np.column_stack([o, b, q[:, 2], c]),
        np.column_stack([d, o, c, q[:, 3]]),
    ])
    return pts, new


def tag_points(geometry: SpringGeometry, points: np.ndarray) -> np.ndarray:
    poly = geometry.array
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("mkj,kj->mk", points[:, None, :] - a[None], ab) / np.sum(ab * ab, axis=1), 0, 1)
    d = np.linalg.norm(points[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=2)
    return d <= 1e-9 * float(np.abs(poly).max())


def resolve_mesh(geometry: SpringGeometry, mesh) -> tuple[float, int]:
    """`mesh` ("coarse" | "medium" | "fine" | element size [m] | (size, level)) -> (h, level).

    coarse/medium/fine are the geometry's size split 0/1/2 times; a number is an element size
    meshed directly (level 0).
    """
    if isinstance(mesh, str):
        if mesh not in LEVELS:
            raise InputError(f"unknown mesh '{mesh}'", where=geometry.name,
                             hint="use coarse, medium, fine or an element size")
        return geometry.size, LEVELS[mesh]
    if isinstance(mesh, tuple):
        h, level = float(mesh[0]), int(mesh[1])
    else:
        h, level = float(mesh), 0
    if not (h > 0 and np.isfinite(h)) or level < 0:
        raise InputError(f"element size must be positive, got {h}", where=geometry.name)
    return h, level


def build_mesh(geometry: SpringGeometry, mesh="medium") -> QuadMesh:
    """Quad mesh of the outline at the requested size (see `resolve_mesh`)."""
    h, level = resolve_mesh(geometry, mesh)
    poly = geometry.array
    extent = float(np.max(poly.max(axis=0) - poly.min(axis=0)))
    if extent / h > 400:
        raise InputError(f"element size {h * 1e3:.3g} mm is too small for a {extent * 1e3:.3g} mm outline",
                         where=geometry.name)
    if len(poly) == 4:
        pts, cells = _structured(poly, h)
    else:
        pts, cells = _unstructured(poly, h, geometry.name)
    for _ in range(level):
        pts, cells = _split(pts, cells)
    area = _signed_area(pts, cells)
    if np.any(area <= 0):
        raise InputError("the mesh has inverted cells (the outline is too distorted for a mapped mesh)",
                         where=geometry.name, hint="describe it as a polygon with more points")
    return QuadMesh(points=pts, cells=cells, on_edge=tag_points(geometry, pts), size=h / 2**level,
                    base_size=h, level=level)
