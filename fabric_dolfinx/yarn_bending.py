"""In-plane yarn bending: a hinge energy on interior facets (an option; the paper's law has none).

The law of Yu et al. gives each yarn family a rigidity along the yarn and nothing against
bending it in the fabric plane. Under compression such yarns buckle at the scale of the mesh
(the finer the mesh, the earlier: docs/shear.md, "Fine meshes"). A bending rigidity B sets a
length of its own, and with it the scale of the yarns' waviness. For P1/Q1 displacements the
yarn direction t_i = F·d_i/|F·d_i| (d_i the unit reference direction of family i) is
constant per cell (at the facet's midpoint on Q1 cells), so the bending lives in its kinks
across facets:

    E_b = Σ_i Σ_interior facets ∫_F (B / h_F) · (1 − t_i⁺·t_i⁻) dS        [J]

with h_F the mean height of the two cells over the facet (cell area / facet length on
quadrilaterals, 2 × that on triangles). For a small kink φ, 1 − cos φ ≈ φ²/2. On
quadrilaterals with edges along the yarns, with spacing h, a yarn family bent to a curvature κ
kinks by φ = κ·h at every facet it crosses, and by nothing at the facets along it. So E_b is
½·B·κ² per area, the elastica's energy, to O(κ²h²). On triangles, and on meshes not aligned
with the yarns, the same B is stiffer or softer by a factor of the mesh (the tests measure it:
3.8 times the elastica for arcs on the "/"-split square grid, whose diagonals kink both families).
Straight yarns (any homogeneous deformation, the trellis included) store no bending energy.
The same form serves a flat surface mesh in 3D (tested: the shear scene gives the plane answer).

B [N·m] is the in-plane bending rigidity per unit width, i.e. the yarn's EI over the yarn
spacing. Bounds for Table 1's S-2 glass yarn (5.33 × 0.41 mm, Aα = 2.19 mm², E = 69 GPa,
spacing 6.4 mm): free fibres of 10 µm (27 900 of them) give EI = 9.4e-7 N·m², B = 1.5e-4 N·m;
a solid yarn of the same section gives EI = E·t·w³/12 = 0.36 N·m², B = 56 N·m. The fibres of
a woven yarn are held by twist, size and the crossovers, so B lies between the two; it is not
measured for these fabrics. B = 0.1 N·m is what the fine shear meshes need (docs/shear.md).

The facet integral couples each cell to its neighbours. It widens the tangent's stencil and
costs assembly and factorisation time (about 4× per solve at 40×40 quads). In parallel it
needs a mesh with shared-facet ghosting (`compat.model_to_mesh(..., ghost_mode=
"shared_facet")`).
"""
from __future__ import annotations

import numpy as np
import ufl
from mpi4py import MPI


def check_rigidity(rigidity_Nm) -> float:
    """B as a float; ValueError naming the parameter unless 0 <= B < inf."""
    try:
        B = float(rigidity_Nm)
    except (TypeError, ValueError):
        raise ValueError(f"yarn_bending_Nm must be a number >= 0 N·m, got {rigidity_Nm!r}") from None
    if not (B >= 0.0 and np.isfinite(B)):
        raise ValueError(f"yarn_bending_Nm must be >= 0 N·m and finite, got {rigidity_Nm!r}")
    return B


def facet_height(mesh):
    """Mean height h_F [m] of the two cells over an interior facet (UFL, on dS).

    Quadrilaterals: |det J| / (facet Jacobian), exact for parallelogram cells (FFCx does not
    give CellVolume or FacetArea on quadrilaterals); triangles: 2·area / facet length."""
    cell = mesh.ufl_cell().cellname()
    if cell == "quadrilateral":
        detJ = abs(ufl.JacobianDeterminant(mesh))
        lF = ufl.geometry.FacetJacobianDeterminant(mesh)
        return ufl.avg(detJ) / ufl.avg(lF)
    if cell == "triangle":
        return 2.0 * ufl.avg(ufl.CellVolume(mesh)) / ufl.avg(ufl.FacetArea(mesh))
    raise ValueError(f"yarn bending needs a triangle or quadrilateral mesh, got {cell!r}")


def energy(u, directions, rigidity_Nm):
    """UFL form of E_b [J] for the yarn families with reference directions ``directions``.

    u : displacement Function [m]; directions : UFL vectors or Constants (any length, normalised
    here), e.g. the material's ã0, b̃0; rigidity_Nm : B [N·m] >= 0."""
    B = check_rigidity(rigidity_Nm)
    mesh = u.function_space.mesh
    F = ufl.Identity(mesh.geometry.dim) + ufl.grad(u)
    h = facet_height(mesh)
    dS = ufl.dS(domain=mesh, metadata={"quadrature_degree": 1})
    E = 0
    for d in directions:
        t = F * d
        t = t / ufl.sqrt(ufl.dot(t, t))
        E = E + (B / h) * (1.0 - ufl.dot(t("+"), t("-"))) * dS
    return E


def ghost_mode(rigidity_Nm) -> str:
    """The mesh ghosting a material with bending rigidity ``rigidity_Nm`` needs (or None: the
    mesh module's default)."""
    return "shared_facet" if check_rigidity(rigidity_Nm) > 0.0 else None


def check_ghosting(mesh):
    """ValueError unless a parallel mesh ghosts the cells across shared facets (collective)."""
    comm = mesh.comm
    if comm.size == 1:
        return
    tdim = mesh.topology.dim
    ghosts = mesh.topology.index_map(tdim).num_ghosts
    if comm.allreduce(int(ghosts == 0), op=MPI.MAX):
        raise ValueError("yarn_bending_Nm > 0 on several ranks needs a mesh with shared-facet "
                         "ghosting (interior-facet integrals); build it with "
                         "ghost_mode='shared_facet' (compat.model_to_mesh, meshing.specimen_mesh)")
