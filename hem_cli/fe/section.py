"""Oscillating flow on a duct's cross-section by finite elements: mesh + frequency + fluid -> Z'.

Fully developed laminar flow in a straight duct, time factor exp(i w t), axial velocity u(y, z):

    -mu lap(u) + i w rho u = G   on the section,   u = 0 on the wall,   Q = integral of u dA,

G [Pa/m] the pressure drop per unit length. The duct's impedance per unit length is Z'(w) = G/Q
[N*s/m^6]; a duct of length L has the resistance R(w) = Re Z' L [N*s/m^5] and the inertance
I(w) = Im Z' L / w [kg/m^4]. Limits: steady (Poiseuille) flow at w -> 0, where Z' = R'_0 is real
(8 mu / (pi a^4) for a circle of radius a); plug flow with a wall Stokes layer at high Womersley
numbers, where Im Z' / w -> rho / A and R' grows as sqrt(w). The references are in `closed_forms`.

Galerkin with quadratic Lagrange triangles (P2; isoparametric where the mesh's walls are curved,
`section_mesh`): with K, M the stiffness and mass matrices and b = integral of the shape
functions, (mu K + i w rho M) u = G b on the free nodes and Q = b . u (times the mesh's `copies`
where it is a symmetric part of the section; its cuts keep the natural condition du/dn = 0). Q is the solution's own
load functional, so it converges at twice the rate of u in the energy norm: O(h^4) for smooth
solutions (measured: see the manual's hem fe pages). One assembly serves every frequency; each
frequency is one sparse complex LU (SuperLU).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SectionImpedance:
    """Z'(w) of one section. frequency [Hz]; Z [N*s/m^6] complex per unit length; R, I per unit
    length as properties: R' [N*s/m^6], I' [kg/m^5]. dofs : free unknowns of the solve."""

    frequency: np.ndarray
    Z: np.ndarray
    area: float
    dofs: int
    elements: int

    @property
    def R(self) -> np.ndarray:
        return self.Z.real

    @property
    def I(self) -> np.ndarray:
        return self.Z.imag / (2 * np.pi * self.frequency)


def section_impedance(mesh, frequency, density: float, viscosity: float) -> SectionImpedance:
    """Z'(w) of the section `mesh` (a `SectionMesh` or a skfem triangle mesh) at each frequency
    [Hz] (> 0; 0 gives the steady resistance) for a fluid of density [kg/m^3] and viscosity [Pa*s]."""
    from scipy.sparse.linalg import splu
    from skfem import Basis, BilinearForm, ElementTriP2, LinearForm, asm
    from skfem.helpers import dot, grad

    m = getattr(mesh, "mesh", mesh)
    walls, copies = getattr(mesh, "walls", None), getattr(mesh, "copies", 1.0)
    basis = Basis(m, ElementTriP2())

    @BilinearForm
    def stiffness(u, v, w):
        return dot(grad(u), grad(v))

    @BilinearForm
    def mass(u, v, w):
        return u * v

    @LinearForm
    def load(v, w):
        return v

    K, M, b = asm(stiffness, basis), asm(mass, basis), asm(load, basis)
    free = basis.complement_dofs(basis.get_dofs(walls) if walls is not None else basis.get_dofs())
    K, M, b = K[free][:, free].tocsc(), M[free][:, free].tocsc(), b[free]
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    Z = np.empty(f.shape, dtype=complex)
    for i, fi in enumerate(f):
        A = viscosity * K + (2j * np.pi * fi * density) * M
        # complex symmetric: a symmetric ordering and diagonal pivots (SuperLU's symmetric mode)
        # fill in about half of COLAMD's and factor several times faster
        lu = splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        u = lu.solve(b.astype(complex))
        Z[i] = 1.0 / (copies * (b @ u))
    area = float(copies * asm(load, basis).sum())
    return SectionImpedance(frequency=f, Z=Z, area=area, dofs=int(free.size), elements=int(m.t.shape[1]))


def solve_section(shape, frequency, density: float, viscosity: float, level: str = "medium"):
    """(SectionImpedance, SectionMesh) of a section shape (`section_mesh`) at frequencies [Hz] (> 0),
    on the mesh of `level` graded to the Stokes layer of the highest frequency: the solve of `hem fe
    track` and `hem fe decoupler` (their `solve=` argument; `section_cache.SectionCache` memoises it)."""
    from hem_cli.fe.section_mesh import section_mesh

    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    mesh = section_mesh(shape, layer=stokes_layer(float(f.max()), density, viscosity), level=level)
    return section_impedance(mesh, f, density, viscosity), mesh


def stokes_layer(frequency: float, density: float, viscosity: float) -> float:
    """delta = sqrt(2 nu / w) [m], the thickness of the oscillating wall layer at `frequency` [Hz]."""
    return float(np.sqrt(2 * viscosity / (density * 2 * np.pi * frequency)))


__all__ = ["SectionImpedance", "section_impedance", "solve_section", "stokes_layer"]
