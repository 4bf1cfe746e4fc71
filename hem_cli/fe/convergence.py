"""Ks, C1 and Ap of the rubber spring from FE, and a mesh study with Richardson extrapolation.

Scalars (the slopes a rig evaluation would take; the CLI feeds the arrays to hem_cli.core):
- Ks [N/m]  = least-squares slope of force vs displacement of the stiffness run, through its points
- C1 [m^5/N] = least-squares slope of chamber volume vs pressure (insert held)
- Ap [m^2]  = least-squares slope of displaced volume vs displacement (p = 0), the piston route;
  Ap_force [m^2] = slope of the held insert's force vs pressure, the reciprocal route (Betti:
  equal in the linear limit).

Richardson: with values f_0, f_1, f_2 on nested meshes h, h/2, h/4 the observed order is
p = log2((f_0 - f_1) / (f_1 - f_2)) (clipped to [0.5, 4]) and f_inf = f_2 + (f_2 - f_1) / (2^p - 1);
with two levels p is taken as `assumed_order`. The estimated discretisation error of level k is
|f_k - f_inf| / |f_inf|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hem_cli.errors import InputError
from hem_cli.fe.geometry import SpringGeometry
from hem_cli.fe.mesh import resolve_mesh
from hem_cli.fe.model import DEFAULT_BULK, DEFAULT_ORDER, FEResult, SpringModel, check_load, check_steps


@dataclass(frozen=True)
class SpringEstimate:
    """FE estimates of one mesh. Ks [N/m], C1 [m^5/N], Ap [m^2] (piston), Ap_force [m^2]
    (reciprocal route); stiffness, pv, piston : the FEResult runs (stiffness and piston share one
    solve); seconds : wall time of all runs."""

    Ks: float
    C1: float
    Ap: float
    Ap_force: float
    stiffness: FEResult
    pv: FEResult
    piston: FEResult
    seconds: float


def _slope(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.polyfit(x, y, 1)[0])


def fe_spring(geometry: SpringGeometry, mu, alpha, *, pressure: float = 50e3, stroke: float = 4e-3,
              mesh="medium", steps: int = 4, pressure_steps: int = 3, bulk: float = DEFAULT_BULK,
              max_cutbacks: int = 6, order: int = DEFAULT_ORDER) -> SpringEstimate:
    """All three FE tests of one mesh: the stiffness run (also read as the piston test) and the
    pressure run. stroke [m] into the chamber, pressure [Pa]; see fe_stiffness / fe_chamber."""
    import time

    t0 = time.perf_counter()
    pressure = check_load(pressure, "pressure", "kPa", 1e3)
    stroke = check_load(stroke, "stroke", "mm", 1e-3)
    model = SpringModel(geometry, mu, alpha, mesh, bulk, needs_cavity=True, order=order)
    run = model.run("stiffness", stroke, 0.0, check_steps(steps), max_cutbacks)
    model = SpringModel(geometry, mu, alpha, mesh, bulk, needs_cavity=True, order=order)
    pv = model.run("pressure", 0.0, pressure, check_steps(pressure_steps), max_cutbacks)
    piston = FEResult(**{**run.__dict__, "kind": "piston"})
    return SpringEstimate(
        Ks=_slope(run.displacement, run.force),
        C1=_slope(pv.pressure, pv.volume),
        Ap=_slope(run.displacement, run.displaced_volume),
        Ap_force=_slope(pv.pressure, pv.force),
        stiffness=run, pv=pv, piston=piston, seconds=time.perf_counter() - t0,
    )


@dataclass(frozen=True)
class Extrapolated:
    """values : per level (coarse first); value : Richardson f_inf; order : observed (or assumed)
    order p; errors : |f_k - f_inf| / |f_inf| per level [-]; assumed : order not observed."""

    values: tuple[float, ...]
    value: float
    order: float
    errors: tuple[float, ...]
    assumed: bool


def richardson(values, ratio: float = 2.0, assumed_order: float = 2.0) -> Extrapolated:
    """Richardson extrapolation of a sequence on meshes refined by `ratio` each (module docstring)."""
    f = [float(v) for v in values]
    if len(f) < 2:
        raise InputError(f"Richardson extrapolation needs at least 2 mesh levels, got {len(f)}")
    if not all(math.isfinite(v) for v in f):
        raise InputError("Richardson extrapolation got a non-finite value")
    assumed = True
    p = assumed_order
    if len(f) >= 3:
        d1, d2 = f[-3] - f[-2], f[-2] - f[-1]
        if d1 != 0 and d2 != 0 and d1 / d2 > 1.0:
            p = min(4.0, max(0.5, math.log(d1 / d2) / math.log(ratio)))
            assumed = False
    if f[-1] == f[-2]:
        inf = f[-1]
    else:
        inf = f[-1] + (f[-1] - f[-2]) / (ratio**p - 1.0)
    scale = abs(inf) if inf != 0 else 1.0
    return Extrapolated(values=tuple(f), value=inf, order=p,
                        errors=tuple(abs(v - inf) / scale for v in f), assumed=assumed)


ERROR_TOLERANCE = 0.02  # a study's finest level above this estimated discretisation error gives a warning


def extrapolation_warnings(name: str, ex: Extrapolated, tolerance: float = ERROR_TOLERANCE,
                           advice: str = "") -> list[str]:
    """Warnings on the extrapolation of result `name`: an order assumed over 3 or more levels (the
    values do not converge monotonically), or an estimated error of the finest level above
    `tolerance` [-] (with `advice` appended, e.g. "; use a finer --mesh")."""
    out = []
    if len(ex.values) >= 3 and ex.assumed:
        out.append(f"{name} does not converge monotonically over the mesh levels; order 2 assumed")
    if ex.errors[-1] > tolerance:
        out.append(f"{name}: estimated discretisation error {100 * ex.errors[-1]:.2g}% at the finest mesh "
                   f"exceeds {100 * tolerance:.2g}%{advice}")
    return out


def study_meshes(geometry: SpringGeometry, mesh, levels: int) -> list[tuple[float, int]]:
    """The meshes of a study with `levels` nested levels, coarse first, each (base size [m], level).

    The finest has `mesh`'s element size (a name or a size, `mesh.resolve_mesh`). A named mesh at
    level L >= levels - 1 is the last of the geometry's own nested levels L-levels+1..L (so the
    finest IS that mesh); otherwise the study nests levels 0..levels-1 on base = (element size) x
    2^(levels-1).
    """
    h, level = resolve_mesh(geometry, mesh)
    if level >= levels - 1:
        return [(h, k) for k in range(level - levels + 1, level + 1)]
    base = h / 2**level * 2 ** (levels - 1)
    return [(base, k) for k in range(levels)]


@dataclass(frozen=True)
class MeshStudy:
    """Mesh study of Ks, C1, Ap. estimates : SpringEstimate per level; levels : refinement levels;
    element_sizes [m]; Ks, C1, Ap : Extrapolated; warnings : e.g. non-monotone convergence."""

    estimates: tuple[SpringEstimate, ...]
    levels: tuple[int, ...]
    element_sizes: tuple[float, ...]
    Ks: Extrapolated
    C1: Extrapolated
    Ap: Extrapolated
    warnings: tuple[str, ...]


def fe_convergence(geometry: SpringGeometry, mu, alpha, *, levels=(0, 1, 2), base=None,
                   tolerance: float = ERROR_TOLERANCE, **kwargs) -> MeshStudy:
    """Run `fe_spring` on nested meshes (base size h, refined 2^level) and extrapolate.

    base : element size [m] of level 0 (default: the geometry's size, i.e. mesh "coarse").
    tolerance : the estimated error of the finest level above which a warning is given [-].
    kwargs go to fe_spring (pressure, stroke, steps, order, ...).
    """
    levels = tuple(int(k) for k in levels)
    if len(levels) < 2 or any(b - a != 1 for a, b in zip(levels, levels[1:])) or levels[0] < 0:
        raise InputError(f"mesh levels must be 2 or more consecutive integers >= 0, got {levels}")
    h = geometry.size if base is None else resolve_mesh(geometry, base)[0]
    est = tuple(fe_spring(geometry, mu, alpha, mesh=(h, k), **kwargs) for k in levels)
    out = {name: richardson([getattr(e, name) for e in est]) for name in ("Ks", "C1", "Ap")}
    warnings = [w for name, ex in out.items() for w in extrapolation_warnings(name, ex, tolerance)]
    return MeshStudy(estimates=est, levels=levels, element_sizes=tuple(h / 2**k for k in levels),
                     warnings=tuple(warnings), **out)
