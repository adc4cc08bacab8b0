"""Facet energies of the sheet: the options beside the paper's law that live on interior facets.

For P1 displacements (and Q1 at the facet midpoint) the yarn directions and the cell normal are
constant per cell, so bending lives in the kinks across facets. Three energies, one facet height:

- :func:`yarn_bending_energy` — the yarns' in-plane bending on a plane (or flat) sheet, the kink
  of each yarn family across a facet: E = Σ_i Σ_F ∫_F (B/h_F)·(1 − t_i⁺·t_i⁻) dS.
- :func:`surface_yarn_bending_energy` — the same on a curved surface, restricted to the kink in
  the sheet's tangent plane (the geodesic kink), so that it adds nothing to the hinge below.
- :func:`hinge_bending_energy` — the sheet's out-of-plane bending, a discrete-shell hinge on the
  current cell normals: E = Σ_F ∫_F (B/h_F)·(1 − n⁺·n⁻) dS.

h_F (:func:`facet_height`) is the mean height of the two cells over the facet. For a small kink
φ, 1 − cos φ ≈ φ²/2: on cells with edges along the yarns, spacing h, a yarn bent to a curvature
κ kinks by φ = κ·h at every facet it crosses and by nothing along it, so E = ½·B·κ² per area,
the elastica, to O(κ²h²). Other meshes are stiffer or softer by a factor of the mesh (the tests
measure it: 3.8 × the elastica for arcs on the "/"-split square grid, whose diagonals kink both
families; the hinge is stiffer for bending about the diagonal). Straight yarns (any homogeneous
deformation, the trellis included) and flat sheets store nothing.

In-plane yarn bending, B [N·m], is the yarn's in-plane EI over its spacing. The law of Yu et al.
gives each yarn family a rigidity along the yarn and nothing against bending it in the fabric
plane; under compression such yarns buckle at the scale of the mesh (the finer, the earlier:
docs/shear.md, "Fine meshes"). B sets a length of its own. Bounds for Table 1's S-2 glass yarn
(5.33 × 0.41 mm, Aα = 2.19 mm², E = 69 GPa, spacing 6.4 mm): free fibres of 10 µm (27 900 of
them) give EI = 9.4e-7 N·m², B = 1.5e-4 N·m; a solid yarn of the same section EI = E·t·w³/12 =
0.36 N·m², B = 56 N·m; a woven yarn lies between (held by twist, size and crossovers), not
measured for these fabrics. 0.1 N·m is what the fine shear meshes need (docs/shear.md).

Hinge bending, B [N·m] per unit width: a dry fabric's (``params.DRY_FABRIC_BENDING_NM``) or the
shell's (``FabricParams.shell_bending_rigidities_Nm``). The current normal of each cell is
n = (F·t1) × (F·t2)/|…| for two fixed reference tangents (the yarn directions), which keeps one
orientation whatever the cell numbering. On a structured right-triangle grid a cylinder of
curvature κ about a yarn axis kinks the edges along that axis by κ·a and no others: E = ½·B·κ²
per area exactly. Symmetry planes: a facet on the plane with unit normal e shares its hinge with
the mirror cell, whose normal is the reflection of n; a half model keeps half of that hinge,
∫ (B/h)·(n·e)² ds with h = 2A/|F|. The in-plane yarn bending keeps half of the kink of each
yarn with its mirror image there in the same way (:func:`surface_yarn_bending_energy`).

The facet integrals couple each cell to its neighbours: they widen the tangent's stencil (about
4× per solve at 40×40 quads) and need, in parallel, a mesh that ghosts cells across shared
facets (``compat.model_to_mesh(..., ghost_mode="shared_facet")``, :func:`ghost_mode`).
"""
from __future__ import annotations

import ufl
from mpi4py import MPI

from . import checks

#: the facet energies' forms: "kink" (plane or flat sheets) or "geodesic" (curved surfaces)
YARN_BENDING_FORMS = ("kink", "geodesic")


def check_rigidity(rigidity_Nm, name: str = "yarn_bending_Nm") -> float:
    """B as a float; ValueError naming ``name`` unless 0 <= B < inf [N·m]."""
    return checks.positive(name, rigidity_Nm, allow_zero=True, unit="N·m")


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
    raise ValueError(f"facet energies need a triangle or quadrilateral mesh, got {cell!r}")


def _dS(mesh):
    """Interior-facet measure, one point per facet (the kinks are constant on a facet)."""
    return ufl.dS(domain=mesh, metadata={"quadrature_degree": 1})


def _deformation_gradient(u):
    return ufl.Identity(len(u)) + ufl.grad(u)


def current_normal(u, t1, t2):
    """Unit normal of the deformed surface, from reference tangents t1, t2 (UFL)."""
    F = _deformation_gradient(u)
    n = ufl.cross(F * t1, F * t2)
    return n / ufl.sqrt(ufl.dot(n, n))


def _unit_tangents(u, directions):
    F = _deformation_gradient(u)
    for d in directions:
        t = F * d
        yield t / ufl.sqrt(ufl.dot(t, t))


def yarn_bending_energy(u, directions, rigidity_Nm):
    """UFL form [J] of the yarns' in-plane bending on a plane or flat sheet (kink energy).

    u : displacement Function [m]; directions : the yarn families' reference directions (UFL
    vectors or Constants of any length, normalised here), e.g. a material's ã0, b̃0;
    rigidity_Nm : B [N·m] >= 0."""
    B = check_rigidity(rigidity_Nm)
    mesh = u.function_space.mesh
    h = facet_height(mesh)
    dS = _dS(mesh)
    E = 0
    for t in _unit_tangents(u, directions):
        E = E + (B / h) * (1.0 - ufl.dot(t("+"), t("-"))) * dS
    return E


def surface_yarn_bending_energy(u, rigidity_Nm, t1=(1.0, 0.0, 0.0), t2=(0.0, 1.0, 0.0),
                                symmetry=()):
    """UFL form [J] of the yarns' in-plane (geodesic) bending on a surface.

    With t = F·d/|F·d| the yarn tangent and b = n × t the in-plane binormal on each side of a
    facet (n the current cell normal), the in-plane kink is sin φ_g = ½·(t⁻·b⁺ − t⁺·b⁻) =
    ½·(n⁺ + n⁻)·(t⁺ × t⁻): antisymmetric, zero for a kink out of the plane (a yarn bent over a
    mould, which :func:`hinge_bending_energy` carries), so no curvature is counted twice:

        E_g = Σ_i Σ_interior facets ∫_F (B / h_F) · ½·sin² φ_g dS.

    For small φ_g it is :func:`yarn_bending_energy` on a flat sheet. t1, t2 : the yarn
    reference directions; symmetry : (ds of a symmetry edge, unit normal e of its plane) pairs.

    A symmetry edge is a facet shared with the mirror cell, where a yarn meets its own mirror
    image t⁻ = 2(t·e)e − t; with the mirrored normal, sin φ_g = 2(t·e)·n·(t × e) (zero for a
    yarn across the plane at a right angle or along it), and a half model keeps half of that
    facet's energy, ∫ (B/h)·¼·sin² φ_g ds with h = 2A/|F|. Without it the yarns crossing the
    plane could turn there for free (a natural edge), which a symmetric full sheet forbids."""
    B = check_rigidity(rigidity_Nm)
    mesh = u.function_space.mesh
    t1, t2 = ufl.as_vector(t1), ufl.as_vector(t2)
    n = current_normal(u, t1, t2)
    h = facet_height(mesh)
    dS = _dS(mesh)
    tangents = list(_unit_tangents(u, (t1, t2)))
    E = 0
    for t in tangents:
        s = 0.5 * ufl.dot(n("+") + n("-"), ufl.cross(t("+"), t("-")))
        E = E + (B / h) * 0.5 * s ** 2 * dS
    A, Fa = ufl.CellVolume(mesh), ufl.FacetArea(mesh)
    for ds, e in symmetry:
        e = ufl.as_vector(e)
        for t in tangents:
            s = 2.0 * ufl.dot(t, e) * ufl.dot(n, ufl.cross(t, e))
            E = E + B / (2.0 * A / Fa) * 0.25 * s ** 2 * ds
    return E


def hinge_bending_energy(u, rigidity_Nm, t1=(1.0, 0.0, 0.0), t2=(0.0, 1.0, 0.0), symmetry=()):
    """UFL form [J] of the sheet's out-of-plane (hinge) bending on a surface mesh.

    rigidity_Nm : B [N·m] >= 0; t1, t2 : reference tangents that orient the normals;
    symmetry : sequence of (ds measure of the symmetry edge, unit normal of the symmetry plane)."""
    B = check_rigidity(rigidity_Nm, "bending_Nm")
    mesh = u.function_space.mesh
    t1, t2 = ufl.as_vector(t1), ufl.as_vector(t2)
    n = current_normal(u, t1, t2)
    h = facet_height(mesh)
    A = ufl.CellVolume(mesh)
    Fa = ufl.FacetArea(mesh)
    E = B / h * (1.0 - ufl.dot(n("+"), n("-"))) * _dS(mesh)
    for ds, e in symmetry:
        e = ufl.as_vector(e)
        E = E + B / (2.0 * A / Fa) * ufl.dot(n, e) ** 2 * ds
    return E


def ghost_mode(rigidity_Nm) -> str:
    """The mesh ghosting a facet energy of rigidity ``rigidity_Nm`` needs (None: the mesh
    module's default)."""
    return "shared_facet" if check_rigidity(rigidity_Nm) > 0.0 else None


def check_ghosting(mesh):
    """ValueError unless a parallel mesh ghosts the cells across shared facets (collective)."""
    comm = mesh.comm
    if comm.size == 1:
        return
    tdim = mesh.topology.dim
    ghosts = mesh.topology.index_map(tdim).num_ghosts
    if comm.allreduce(int(ghosts == 0), op=MPI.MAX):
        raise ValueError("facet energies (yarn_bending_Nm or bending_Nm > 0) on several ranks "
                         "need a mesh with shared-facet ghosting (interior-facet integrals); "
                         "build it with ghost_mode='shared_facet' (compat.model_to_mesh, "
                         "meshes.specimen_mesh)")


#: C_B of the facet energies' frequency bound ω_b² ≤ C_B·B/(ρ·h⁴) for an explicit stable step
#: (h the smallest cell altitude, ρ the areal density): the largest eigenvalue of M⁻¹K_b of the
#: hinge on a flat structured grid is 16.1–16.2·B/(ρ·h⁴) (measured, n = 6 and 12); 18 keeps a
#: margin (tested). The in-plane yarn bending has 8.05·B/(ρ·h⁴) (measured, tested), so the sum
#: of both rigidities with this factor bounds them together. It matters on fine meshes: at the
#: drape's default mesh and the shell's B = 0.4 N·m it is 0.5 % of the membrane's ω², at 0.6 mm
#: cells a third.
HINGE_FREQUENCY_FACTOR = 18.0
