"""Axisymmetric nonlinear FE of the rubber spring with felupe: the data a test rig would give.

Model (felupe >= 9):
- Axisymmetric nine-node quads (`RegionBiQuadraticQuad`, `FieldAxisymmetric`; `order=1` gives
  four-node quads, which need about four times the cells for the same C1 accuracy). felupe's axisymmetric axis
  convention: mesh coordinate 0 is the AXIAL one (z) and coordinate 1 the RADIAL one (r); this
  module builds meshes in (r, z) and swaps the columns for felupe.
- Mixed u/p: `SolidBodyNearlyIncompressible`, a three-field (u, p, J) Hu-Washizu formulation with a
  cell-wise constant pressure and volume ratio condensed out (Q2/P0, or Q1/P0 mean dilatation), so the
  nearly incompressible rubber does not lock. Volumetric energy U = K (J - 1)^2 / 2 with bulk
  modulus K (default 2 GPa, about 5000 mu0 for natural rubber: nu = 0.4999).
- Rubber: felupe's Ogden model (isochoric), W = sum 2 mu_i/alpha_i^2 (lb1^a_i + lb2^a_i + lb3^a_i - 3)
  on the distortional stretches lb = J^(-1/3) l, with mu_i = mu_n alpha_n / 2 from the DESIGN
  convention W = sum mu_n/alpha_n (...) (`felupe_ogden_parameters`).
- Bonded edges: the insert's points move together axially (radial displacement 0); the housing's
  points are fixed; points on the axis r = 0 have zero radial displacement.
- Cavity edges carry a follower pressure (`SolidBodyPressure`: normal force per deformed area).
- Load stepping: targets at equal increments of the load factor, never a zero-load solve; a failed
  Newton step is restored and retried with half the increment, up to `max_cutbacks` halvings,
  then `NotTrustworthy` names the step.

Sign conventions of the results (those of hem_cli.core.stiffness / chamber):
- displacement x [m]: axial insert displacement INTO the chamber (downward, -z), compression > 0.
- force F [N]: the rig's axial force on the insert along +x, including the chamber pressure on the
  insert's wetted face (pi r_A^2 p, r_A the cavity chain's end on the insert). F = Ks x + Ap p.
- pressure p [Pa]: gauge pressure in the upper chamber, > 0 inflates it.
- volume [m^3]: increase of the chamber volume from the deformed cavity wall,
  V = -(integral over the cavity faces, rubber on the left) pi r^2 dz (Green's theorem; the rigid
  insert face and the axis add a constant), exact for the faces' polynomial shape. The volume
  displaced by the insert is -volume (> 0 for x > 0).
- housing_force [N]: the rig's axial force on the housing along +z (rubber side only).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError, NotTrustworthy
from hem_cli.fe import require_felupe
from hem_cli.fe.geometry import SpringGeometry
from hem_cli.fe.mesh import QuadMesh, _tag_points as _on_edges, build_mesh

DEFAULT_BULK = 2.0e9  # Pa
DEFAULT_ORDER = 2  # quad9 Q2/P0; order=1 gives quad4 Q1/P0
PRELOAD_STEPS = 4  # load steps from the unloaded spring to its static deflection
PRELOAD_MARGIN = 1.1  # the first stiffness run of `static_deflection` goes to this times preload / k0


@dataclass(frozen=True)
class MeshInfo:
    """element_size : [m] nominal h / 2^level; base_size : [m]; level; nodes; elements."""

    element_size: float
    base_size: float
    level: int
    nodes: int
    elements: int
    element: str = "quad4 Q1/P0 (mean dilatation), axisymmetric"


@dataclass(frozen=True)
class ConvergenceLog:
    """Newton iterations of each accepted load step, cut-backs (halvings) over the run, steps."""

    iterations: tuple[int, ...]
    cutbacks: int
    steps: int
    seconds: float


@dataclass(frozen=True)
class FEResult:
    """One FE load case, as a rig would record it (conventions in the module docstring).

    kind : "stiffness" (insert moved, p = 0) | "pressure" (insert held, p ramped) | "piston"
        (= the stiffness run, read for volume).
    displacement [m], pressure [Pa], force [N], volume [m^3], housing_force [N]: arrays over the
        load steps, the unloaded state first (all zero, not solved).
    mesh : MeshInfo; convergence : ConvergenceLog; bulk_modulus : [Pa].
    points : (n, 2) [m] undeformed mesh points (r, z); cells : (m, 4); final_displacement : (n, 2)
        [m] (u_r, u_z) at the last step, for plots.
    insert_face_radius : [m] r_A (wetted insert face pi r_A^2); cavity_outer_radius : [m].
    preload_displacement [m], preload_force [N] : the preloaded state the run started from (insert
        at x0 carrying F0, p = 0); the arrays are then changes from that state (x - x0, F - F0,
        V - V(x0)), so the same evaluation gives the tangent values at the preload.
    """

    kind: str
    displacement: np.ndarray
    pressure: np.ndarray
    force: np.ndarray
    volume: np.ndarray
    housing_force: np.ndarray
    mesh: MeshInfo
    convergence: ConvergenceLog
    bulk_modulus: float
    points: np.ndarray
    cells: np.ndarray
    final_displacement: np.ndarray
    insert_face_radius: float
    warnings: tuple[str, ...] = ()
    preload_displacement: float = 0.0
    preload_force: float = 0.0

    @property
    def displaced_volume(self) -> np.ndarray:
        """Volume [m^3] displaced by the insert (= -volume; > 0 for x > 0)."""
        return -self.volume


def felupe_ogden_parameters(mu, alpha) -> tuple[list[float], list[float]]:
    """DESIGN Ogden constants -> felupe's: mu_i = mu_n alpha_n / 2, alpha_i = alpha_n.

    DESIGN: W = sum mu_n/alpha_n (l1^a + l2^a + l3^a - 3); felupe: W = sum 2 mu_i/alpha_i^2 (...).
    Equal energies term by term: mu_n/alpha_n = 2 mu_i/alpha_i^2.
    """
    mu, alpha = _check_ogden(mu, alpha)
    return [float(m * a / 2.0) for m, a in zip(mu, alpha)], [float(a) for a in alpha]


def _check_ogden(mu, alpha) -> tuple[np.ndarray, np.ndarray]:
    if mu is None or alpha is None:
        raise InputError("no Ogden constants: rubber.ogden needs mu and alpha",
                         hint="run `hem fit-ogden` first or give rubber.ogden in the parameter set")
    mu = np.atleast_1d(np.asarray(mu, dtype=float))
    alpha = np.atleast_1d(np.asarray(alpha, dtype=float))
    if mu.size == 0 or alpha.size == 0:
        raise InputError("no Ogden constants: rubber.ogden mu and alpha are empty")
    if mu.shape != alpha.shape:
        raise InputError(f"rubber.ogden has {mu.size} mu but {alpha.size} alpha values")
    if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(alpha))) or np.any(alpha == 0):
        raise InputError("rubber.ogden constants must be finite, with alpha != 0")
    mu0 = 0.5 * float(np.sum(mu * alpha))
    if not mu0 > 0:
        raise InputError(f"rubber.ogden gives initial shear modulus mu0 = {mu0:.4g} Pa; it must be positive")
    return mu, alpha


def ogden_umat(mu, alpha):
    """felupe's (isochoric) Ogden material for DESIGN constants mu [Pa], alpha [1]."""
    fem = require_felupe()
    mu_f, alpha_f = felupe_ogden_parameters(mu, alpha)
    if not hasattr(fem, "ogden"):
        raise InputError("felupe's Ogden model needs tensortrax", hint="pip install tensortrax")
    return fem.Hyperelastic(fem.ogden, mu=mu_f, alpha=alpha_f)


class _Model:
    """The felupe model of one mesh, with a load-stepping Newton driver."""

    def __init__(self, geometry: SpringGeometry, mu, alpha, mesh, bulk: float, needs_cavity: bool,
                 order: int = 1):
        fem = require_felupe()
        self.fem = fem
        if needs_cavity:
            geometry.require_cavity()
        if not (bulk > 0 and math.isfinite(bulk)):
            raise InputError(f"bulk modulus must be positive, got {bulk}")
        self.geometry = geometry
        self.bulk = float(bulk)
        self.umat = ogden_umat(mu, alpha)
        qm: QuadMesh = build_mesh(geometry, mesh)
        self.qm = qm
        self.order = int(order)
        zr = qm.points[:, [1, 0]].copy()
        cells = qm.cells[:, [0, 3, 2, 1]].copy()  # (r, z) -> (z, r) mirrors: keep cells counter-clockwise
        if self.order == 2:
            zr, cells, _ = fem.mesh.convert(zr, cells, "quad", order=2, calc_points=True, calc_midfaces=True)
            self.fmesh = fem.Mesh(zr, cells, "quad9")
            region = fem.RegionBiQuadraticQuad(self.fmesh)
            Boundary = fem.RegionBiQuadraticQuadBoundary
        else:
            self.fmesh = fem.Mesh(zr, cells, "quad")
            region = fem.RegionQuad(self.fmesh)
            Boundary = fem.RegionQuadBoundary
        rz = np.asarray(self.fmesh.points)[:, [1, 0]].copy()
        self.rz = rz
        on_edge = _on_edges(geometry, rz)
        self.field = fem.FieldContainer([fem.FieldAxisymmetric(region, dim=2)])
        self.solid = fem.SolidBodyNearlyIncompressible(self.umat, self.field, bulk=self.bulk)
        n = len(rz)

        def mask(tag):
            cols = [j for j, t in enumerate(geometry.tags) if t == tag]
            return on_edge[:, cols].any(axis=1) if cols else np.zeros(n, dtype=bool)

        self.insert = mask("insert")
        if np.any(self.insert & mask("housing")):
            raise InputError("an insert edge touches a housing edge: the rubber would be torn",
                             where=geometry.name)
        self.housing = mask("housing")
        scale = float(np.abs(rz).max())
        axis = (np.abs(rz[:, 0]) <= 1e-9 * scale) & ~self.insert & ~self.housing
        # felupe dof numbering: 2 * point + component, component 0 = axial z, 1 = radial r
        iz = 2 * np.flatnonzero(self.insert)
        self.dof_insert_z = iz
        dof0 = np.concatenate([iz, iz + 1, 2 * np.flatnonzero(self.housing),
                               2 * np.flatnonzero(self.housing) + 1, 2 * np.flatnonzero(axis) + 1])
        self.dof0 = np.sort(dof0)
        self.dof1 = np.setdiff1d(np.arange(2 * n), self.dof0)
        self.moving = np.isin(self.dof0, iz)
        self.dof_housing_z = 2 * np.flatnonzero(self.housing)
        self.cav_faces = None
        self.pressure_item = None
        cav = mask("cavity")
        if cav.any():
            bregion = Boundary(self.fmesh, mask=cav, ensure_3d=True)
            faces = np.asarray(bregion.mesh.cells_faces)
            # keep faces whose points lie on one cavity edge, oriented with the rubber on the left
            cols = [j for j, t in enumerate(geometry.tags) if t == "cavity"]
            same = np.all(on_edge[faces][:, :, cols], axis=1).any(axis=1)
            if not np.all(same):  # pragma: no cover - outline edges have >= 2 faces
                raise InputError("internal: cavity faces could not be selected", where=geometry.name)
            centre = rz[np.asarray(bregion.mesh.cells)].mean(axis=1)
            a, b = rz[faces[:, 0]], rz[faces[:, 1]]
            left = (b[:, 0] - a[:, 0]) * (centre[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (centre[:, 0] - a[:, 0])
            faces = faces.copy()
            faces[left < 0, :2] = faces[left < 0, 1::-1]
            self.cav_faces = faces
            bfield = fem.FieldContainer([fem.FieldAxisymmetric(bregion, dim=2)])
            self.pressure_item = fem.SolidBodyPressure(bfield, pressure=0.0)
        self.items = [self.solid] + ([self.pressure_item] if self.pressure_item is not None else [])
        self.r_a = geometry.cavity_insert_radius() if "cavity" in geometry.tags else 0.0
        self.V0 = self._volume(np.zeros_like(rz))
        self.last_fun = np.zeros(2 * n)

    def info(self) -> MeshInfo:
        q = self.qm
        element = ("quad9 Q2/P0" if self.order == 2 else "quad4 Q1/P0") + " (mean dilatation), axisymmetric"
        return MeshInfo(element_size=q.size, base_size=q.base_size, level=q.level,
                        nodes=len(self.rz), elements=len(q.cells), element=element)

    def displacement_rz(self) -> np.ndarray:
        return self.field[0].values[:, [1, 0]].copy()

    def _volume(self, u_rz: np.ndarray) -> float:
        if self.cav_faces is None or not len(self.cav_faces):
            return 0.0
        x = self.rz + u_rz
        f = self.cav_faces
        if f.shape[1] == 2:
            r1, z1 = x[f[:, 0], 0], x[f[:, 0], 1]
            r2, z2 = x[f[:, 1], 0], x[f[:, 1], 1]
            return float(-np.sum(np.pi * (z2 - z1) * (r1 * r1 + r1 * r2 + r2 * r2) / 3.0))
        # quadratic faces (end, end, middle): -int pi r^2 dz, degree 5 in xi, 3-point Gauss is exact
        xi, w = np.polynomial.legendre.leggauss(3)
        a, b, m = x[f[:, 0]], x[f[:, 1]], x[f[:, 2]]
        total = 0.0
        for q, wq in zip(xi, w):
            na, nb, nm = 0.5 * q * (q - 1), 0.5 * q * (q + 1), 1 - q * q
            dna, dnb, dnm = q - 0.5, q + 0.5, -2 * q
            r = na * a[:, 0] + nb * b[:, 0] + nm * m[:, 0]
            dz = dna * a[:, 1] + dnb * b[:, 1] + dnm * m[:, 1]
            total += wq * np.sum(np.pi * r * r * dz)
        return float(-total)

    def _solve(self, x: float, p: float) -> int:
        """One Newton solve to insert displacement x (into the chamber) and pressure p."""
        fem = self.fem
        ext0 = np.zeros(len(self.dof0))
        ext0[self.moving] = -x  # felupe's axial component is +z
        if self.pressure_item is not None:
            self.pressure_item.update(p)
        res = fem.newtonraphson(items=self.items, x0=self.field, dof1=self.dof1, dof0=self.dof0,
                                ext0=ext0, maxiter=self.maxiter, verbose=0)
        if not res.success or not np.all(np.isfinite(res.fun)):
            raise fem.tools.NewtonConvergenceError("not converged")
        self.field = res.x
        self.last_fun = res.fun
        return int(res.iterations)

    def measure(self, p: float) -> tuple[float, float, float]:
        """(force on insert along x, chamber volume increase, housing force along +z)."""
        f = self.last_fun
        force = -float(np.sum(f[self.dof_insert_z])) + p * math.pi * self.r_a**2
        return force, self._volume(self.displacement_rz()) - self.V0, float(np.sum(f[self.dof_housing_z]))

    def run(self, kind: str, x_max: float, p_max: float, steps: int, max_cutbacks: int,
            maxiter: int = 12, base: float = 0.0) -> FEResult:
        """Ramp (x, p) = (base + lam x_max, lam p_max), lam = 1/steps .. 1, with cut-backs; `base`
        [m] is an insert displacement the model already holds (a previous run to it, `preload`),
        and the results are changes from that state."""
        fem = self.fem
        self.maxiter = maxiter
        t0 = time.perf_counter()
        lam, iters, cutbacks = 0.0, [], 0
        ref = self.measure(0.0) if base else (0.0, 0.0, 0.0)
        out = [(0.0, 0.0, 0.0, 0.0, 0.0)]
        targets = [k / steps for k in range(1, steps + 1)]
        for k, target in enumerate(targets, start=1):
            inc = target - lam
            halvings = 0
            while lam < target - 1e-12:
                trial = min(lam + inc, target)
                ckpt = self.solid.checkpoint()
                field_before = self.field
                try:
                    with warnings.catch_warnings(), np.errstate(all="ignore"):
                        warnings.simplefilter("ignore")  # singular or NaN trials are caught below
                        iters.append(self._solve(base + trial * x_max, trial * p_max))
                    lam = trial
                    if halvings and lam < target - 1e-12:
                        inc = min(2 * inc, target - lam)
                except (fem.tools.NewtonConvergenceError, ValueError, FloatingPointError,
                        np.linalg.LinAlgError, RuntimeError):
                    self.field = field_before
                    self.solid.restore(ckpt)
                    halvings += 1
                    cutbacks += 1
                    inc /= 2
                    if halvings > max_cutbacks:
                        def what(f):
                            return f"x = {f * x_max * 1e3:.4g} mm" if x_max else f"p = {f * p_max / 1e3:.4g} kPa"

                        raise NotTrustworthy(
                            f"Newton failed in load step {k} of {steps} ({kind}, {what(target)}) after "
                            f"{max_cutbacks} cut-backs (last tried {what(trial)}, converged up to "
                            f"{what(lam)})", where=self.geometry.name,
                            hint="a smaller stroke or pressure, a finer mesh, or check the Ogden constants "
                                 "(Drucker-stable in the strain range?)") from None
            force, vol, hf = self.measure(lam * p_max)
            out.append((lam * x_max, lam * p_max, force - ref[0], vol - ref[1], hf - ref[2]))
        a = np.array(out)
        log = ConvergenceLog(iterations=tuple(iters), cutbacks=cutbacks, steps=steps,
                             seconds=time.perf_counter() - t0)
        notes = ()
        if cutbacks:
            notes = (f"{cutbacks} Newton cut-back(s) in the {kind} run",)
        return FEResult(kind=kind, displacement=a[:, 0], pressure=a[:, 1], force=a[:, 2], volume=a[:, 3],
                        housing_force=a[:, 4], mesh=self.info(), convergence=log, bulk_modulus=self.bulk,
                        points=self.rz.copy(), cells=self.qm.cells.copy(),
                        final_displacement=self.displacement_rz(), insert_face_radius=self.r_a,
                        warnings=notes, preload_displacement=float(base), preload_force=float(ref[0]))


def _check_load(value: float, name: str, unit: str, scale: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value == 0.0:
        raise InputError(f"{name} must be finite and non-zero, got {value / scale:g} {unit}")
    return value


def _check_steps(steps: int) -> int:
    if int(steps) != steps or steps < 1:
        raise InputError(f"steps must be a positive integer, got {steps}")
    return int(steps)


def fe_stiffness(geometry: SpringGeometry, mu, alpha, stroke: float = 4e-3, *, mesh="medium",
                 steps: int = 8, bulk: float = DEFAULT_BULK, max_cutbacks: int = 6,
                 order: int = DEFAULT_ORDER) -> FEResult:
    """Static force-displacement test of the rubber spring: insert moved, housing fixed, p = 0.

    stroke : [m] final insert displacement into the chamber (x > 0 compresses the mount; < 0 pulls).
    mu [Pa], alpha [1] : Ogden constants in the DESIGN convention. mesh : "coarse" | "medium" |
    "fine" | element size [m]. Returns displacement [m] and force [N] (Ks = dF/dx), and the volume
    the insert displaces (the piston data).
    """
    stroke = _check_load(stroke, "stroke", "mm", 1e-3)
    model = _Model(geometry, mu, alpha, mesh, bulk, needs_cavity=False, order=order)
    return model.run("stiffness", stroke, 0.0, _check_steps(steps), max_cutbacks)


def fe_chamber(geometry: SpringGeometry, mu, alpha, pressure: float = 50e3, stroke: float = 4e-3, *,
               mesh="medium", steps: int = 5, piston_steps: int = 8, bulk: float = DEFAULT_BULK,
               max_cutbacks: int = 6, order: int = DEFAULT_ORDER, preload_displacement: float = 0.0,
               preload_steps: int = PRELOAD_STEPS) -> tuple[FEResult, FEResult]:
    """Upper-chamber FE tests: (pv, piston).

    pv : insert held, housing fixed, the cavity pressurised 0 .. pressure [Pa]; pressure [Pa] and
        volume [m^3] (C1 = dV/dp), and the force on the held insert (Ap = dF/dp, reciprocity).
    piston : p = 0, insert moved 0 .. stroke [m]; displacement [m] and displaced_volume [m^3]
        (Ap = dV_r/dx).
    preload_displacement : [m] x0, the static deflection under the mount's preload
        (`static_deflection`): both tests start from the insert moved to x0 in `preload_steps`
        steps (p = 0), so C1 and Ap are those of the preloaded shape.
    """
    pressure = _check_load(pressure, "pressure", "kPa", 1e3)
    stroke = _check_load(stroke, "stroke", "mm", 1e-3)
    x0 = float(preload_displacement)
    if not math.isfinite(x0):
        raise InputError(f"preload displacement must be finite, got {x0}")

    def model():
        m = _Model(geometry, mu, alpha, mesh, bulk, needs_cavity=True, order=order)
        if x0:
            m.run("preload", x0, 0.0, _check_steps(preload_steps), max_cutbacks)
        return m

    pv = model().run("pressure", 0.0, pressure, _check_steps(steps), max_cutbacks, base=x0)
    piston = model().run("piston", stroke, 0.0, _check_steps(piston_steps), max_cutbacks, base=x0)
    return pv, piston


def static_deflection(geometry: SpringGeometry, mu, alpha, preload: float, *, mesh="medium", steps: int = 8,
                      bulk: float = DEFAULT_BULK, max_cutbacks: int = 6, order: int = DEFAULT_ORDER,
                      ) -> tuple[float, FEResult]:
    """(x0 [m], the stiffness run): the insert displacement at which the spring carries `preload`
    [N] (compression > 0) at zero chamber pressure, and the stiffness run of `steps` steps that
    passes it, through which Ks is the tangent at F = preload (`static_stiffness(at_force=)`).

    A one-step probe at 1 mm gives the initial stiffness k0; the run goes to PRELOAD_MARGIN
    preload / k0 and, while it falls short of the preload, 1.2 times further (at most 8 times: a
    softening spring needs more than preload / k0); x0 interpolates the curve monotonically (PCHIP
    of x over F)."""
    from scipy.interpolate import PchipInterpolator

    preload = _check_load(preload, "preload", "N", 1.0)
    sign = 1.0 if preload > 0 else -1.0
    probe = fe_stiffness(geometry, mu, alpha, sign * 1e-3, mesh=mesh, steps=1, bulk=bulk,
                         max_cutbacks=max_cutbacks, order=order)
    k0 = probe.force[-1] / probe.displacement[-1]
    if not k0 > 0:
        raise InputError("the spring has no positive initial stiffness", where=geometry.name)
    x_run = PRELOAD_MARGIN * preload / k0
    for _ in range(8):
        run = fe_stiffness(geometry, mu, alpha, x_run, mesh=mesh, steps=steps, bulk=bulk,
                           max_cutbacks=max_cutbacks, order=order)
        if abs(run.force[-1]) >= abs(preload):
            break
        x_run *= 1.2
    else:
        raise NotTrustworthy(f"the spring carries {abs(run.force[-1]):.4g} N at {abs(x_run) * 1e3:.4g} mm, less than "
                             f"the preload {abs(preload):.4g} N", where=geometry.name)
    f, x = sign * run.force, sign * run.displacement
    if np.any(np.diff(f) <= 0):
        raise NotTrustworthy("the force-displacement curve is not monotonic up to the preload", where=geometry.name)
    return sign * float(PchipInterpolator(f, x)(abs(preload))), run
