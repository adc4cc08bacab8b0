"""The fabric sheet for dynamics: membrane (the law's surface form) + bending + options.

Bending: a discrete-shell hinge energy written as an interior-facet integral in UFL,

    E_b = Σ_interior facets ∫_F (B / h_F) · (1 − n⁺·n⁻) dS,     h_F = 2·avg(A)/|F|,

with n the current unit normal of each (flat P1) cell, n = (F·t1) × (F·t2)/|…| for two fixed
reference tangents t1, t2 (the blank's yarn directions; this keeps a consistent orientation
whatever the cell numbering). For small dihedral angles θ, 1 − n⁺·n⁻ ≈ θ²/2: on a structured
right-triangle grid of spacing a, a cylinder of curvature κ about a yarn axis gives θ = κ·a on the
edges along that axis and 0 elsewhere, so E_b = ½·B·κ² per area exactly (B [N·m] the bending
rigidity per unit width). Other bending directions are stiffer on this mesh (diagonal hinges);
the test measures it. Symmetry planes: a facet on the plane x = 0 (normal e) shares a hinge with
the mirror cell, whose normal is the reflection of n; the quarter model keeps half of that hinge:
∫ (B / h) · (n·e)² ds with h = 2A/|F|.

Two bending rigidities for the Table 2 E-glass plain weave:
- dry fabric, B = 2e-4 N·m (0.2 N·mm), of the order of cantilever (Peirce) measurements on dry
  E-glass plain weaves of 0.5–0.8 kg/m² (1e-4–1e-3 N·m): the fibres slide past each other;
- the shell's, :func:`shell_bending_rigidities_Nm`: what a shell whose material is the law
  carries, as the paper's S3R shells do (the stress of Eq. 25 integrated through the
  thickness): B = Ẽa·c²/(12·s) = 0.404 N·m for Table 2, 2000 × the dry value.
In-plane (geodesic) yarn bending, an option (:func:`in_plane_yarn_bending_energy`): the
yarn_bending module's kink energy restricted to the tangent plane, so that it adds nothing to the
hinge above; it sets a length against mesh-scale in-plane buckling of compressed yarns.
Areal density: 0.8 kg/m² (a 0.58 mm E-glass plain weave; not given by the paper).

Compression: yarns can carry full compression (the law as published), none, or a softened one
(factor s): T_i = Ẽ_i·ε_i for ε_i ≥ 0, s·Ẽ_i·ε_i below (total form; energy (ℓ_i0/A0)·Ẽ_i·ψ(ε_i)·s).
"""
from __future__ import annotations

import numpy as np
import ufl

from . import law

#: bending rigidity per unit width [N·m] and areal density [kg/m²] documented for Table 2
TABLE2_BENDING_RIGIDITY_NM = 2.0e-4
TABLE2_AREAL_DENSITY = 0.8
COMPRESSION = ("full", "none", "softened")


def shell_bending_rigidities_Nm(params) -> tuple:
    """Bending rigidities [N·m] about the warp and the weft of a shell made of the law's material.

    Along a yarn the law's stress is σ = Ẽa·ε/(s·c) (Eq. 25's leading term; s the spacing of the
    other family, c the thickness), so a curvature κ, ε = κ·z through the thickness, gives the
    moment ∫ σ·z dz = Ẽa·c²/(12·s)·κ per unit width: B_warp = Ẽa·c²/(12·|b̃0|),
    B_weft = Ẽg·c²/(12·|ã0|). This is the bending a shell element with the law as its material
    (the paper's S3R shells, through-thickness integration) carries; a dry fabric is far softer
    (``TABLE2_BENDING_RIGIDITY_NM``)."""
    c = params.thickness_m
    a = float(np.linalg.norm(params.warp0_m))
    b = float(np.linalg.norm(params.weft0_m))
    return (params.warp_rigidity_N * c ** 2 / (12.0 * b),
            params.weft_rigidity_N * c ** 2 / (12.0 * a))


def current_normal(u, t1, t2):
    """Unit normal of the deformed surface, from reference tangents t1, t2 (UFL)."""
    F = ufl.Identity(len(u)) + ufl.grad(u)
    n = ufl.cross(F * t1, F * t2)
    return n / ufl.sqrt(ufl.dot(n, n))


def _facet_terms(u, rigidity_Nm, t1, t2, name):
    """(B, mesh, t1, t2, n, h_F, dS) of a facet energy: B checked (ValueError naming ``name``
    unless 0 ≤ B < ∞), the reference tangents as UFL vectors, the current cell normal, the mean
    height h_F = 2·avg(A)/|F| of the two cells over a facet and the dS measure (one point per
    facet)."""
    B = float(rigidity_Nm)
    if not (B >= 0.0 and np.isfinite(B)):
        raise ValueError(f"{name} must be >= 0 N·m and finite, got {rigidity_Nm!r}")
    mesh = u.function_space.mesh
    t1, t2 = ufl.as_vector(t1), ufl.as_vector(t2)
    dS = ufl.dS(domain=mesh, metadata={"quadrature_degree": 1})
    h = 2.0 * ufl.avg(ufl.CellVolume(mesh)) / ufl.avg(ufl.FacetArea(mesh))
    return B, mesh, t1, t2, current_normal(u, t1, t2), h, dS


def bending_energy(u, rigidity_Nm, t1=(1.0, 0.0, 0.0), t2=(0.0, 1.0, 0.0), symmetry=()):
    """UFL form of the hinge bending energy [J] (see module docstring).

    rigidity_Nm : B [N·m] ≥ 0. symmetry : sequence of (ds measure restricted to the symmetry
    edge, unit normal of the symmetry plane as a tuple)."""
    B, mesh, t1, t2, n, h, dS = _facet_terms(u, rigidity_Nm, t1, t2, "rigidity_Nm")
    A = ufl.CellVolume(mesh)
    Fa = ufl.FacetArea(mesh)
    E = B / h * (1.0 - ufl.dot(n("+"), n("-"))) * dS
    for ds, e in symmetry:
        e = ufl.as_vector(e)
        E = E + B / (2.0 * A / Fa) * ufl.dot(n, e) ** 2 * ds
    return E


def in_plane_yarn_bending_energy(u, rigidity_Nm, t1=(1.0, 0.0, 0.0), t2=(0.0, 1.0, 0.0)):
    """UFL form of the yarns' in-plane (geodesic) bending energy [J] on a surface (option).

    The yarn_bending module's hinge on the kinks of each yarn family, restricted to the kink in
    the sheet's tangent plane: with t = F·d/|F·d| the yarn tangent and b = n × t the in-plane
    binormal on each side of a facet (n the current cell normal, :func:`current_normal`), the
    in-plane kink is sin φ_g = ½·(t⁻·b⁺ − t⁺·b⁻) = ½·(n⁺ + n⁻)·(t⁺ × t⁻) (evaluated in this
    form, one cross product a family). It is antisymmetric and vanishes for a kink
    out of the plane (a yarn bent over a mould, which the out-of-plane hinge of
    :func:`bending_energy` carries), so the two energies do not count the same curvature twice:

        E_g = Σ_i Σ_interior facets ∫_F (B / h_F) · ½·sin² φ_g dS,     h_F = 2·avg(A)/|F|.

    For small φ_g it is yarn_bending.energy's (B/h)·(1 − cos φ) on a flat sheet. It sets a
    length against the mesh-scale in-plane buckling of compressed yarns (docs/shear.md, "Fine
    meshes"); straight yarns store nothing, and a yarn that follows a curved surface stores only
    its geodesic curvature. No term on the symmetry edges: a yarn may kink there (natural
    boundary). rigidity_Nm : B [N·m] ≥ 0, the yarn's in-plane EI over its spacing (bounds for
    Table 1's yarns in fabric_dolfinx.yarn_bending); t1, t2 : the yarn reference directions."""
    B, mesh, t1, t2, n, h, dS = _facet_terms(u, rigidity_Nm, t1, t2, "yarn_bending_Nm")
    F = ufl.Identity(len(u)) + ufl.grad(u)
    E = 0
    for d in (t1, t2):
        t = F * d
        t = t / ufl.sqrt(ufl.dot(t, t))
        s = 0.5 * ufl.dot(n("+") + n("-"), ufl.cross(t("+"), t("-")))
        E = E + (B / h) * 0.5 * s ** 2 * dS
    return E


def yarn_forces(kin, params, compression="full", softening=0.0):
    """(T_α, T_γ, T_⊥) [N] of the total form with the compression option for warp and weft."""
    if compression not in COMPRESSION:
        raise ValueError(f"compression must be one of {COMPRESSION}, got {compression!r}")
    T = list(law.yarn_forces(kin, params))
    if compression == "full":
        return tuple(T)
    s = 0.0 if compression == "none" else float(softening)
    if not (0.0 <= s <= 1.0):
        raise ValueError(f"softening must be in [0, 1], got {softening!r}")
    for i in (0, 1):
        T[i] = ufl.conditional(ufl.ge(kin.eps[i], 0.0), T[i], s * T[i])
    return tuple(T)


def yarn_energy(kin, params, compression="full", softening=0.0):
    """Stored energy per reference area [J/m²] matching :func:`yarn_forces`."""
    if compression == "full":
        return law.yarn_energy(kin, params)
    s = 0.0 if compression == "none" else float(softening)
    l0 = kin.lengths0
    out = l0[2] * law.shear_yarn_potential(kin.eps[2], params.shear_yarn)
    for i, E in ((0, params.warp_rigidity_N), (1, params.weft_rigidity_N)):
        psi = law._psi(kin.eps[i])
        out = out + l0[i] * E * ufl.conditional(ufl.ge(kin.eps[i], 0.0), psi, s * psi)
    return out / kin.A0


def membrane_stiffness(material):
    """Callable -> (n_owned_cells,) current membrane stiffness [N/m] of a FabricMaterial on P1
    (one quadrature point per cell): max over the yarn families of (ℓ_i0/A0)·(Ẽ_i + |T_i|), with
    the material's own yarn forces T_i (total or incremental form)."""
    kin, p = material.kin, material.params
    T = material.forces if material.forces is not None else law.yarn_forces(kin, p)
    E = law.yarn_rigidities(kin.eps, p)
    l0 = kin.lengths0
    k = [(l0[i] / kin.A0) * (E[i] + abs(T[i])) for i in range(3)]
    expr = ufl.max_value(ufl.max_value(k[0], k[1]), k[2])
    q = material.qmap
    if q.num_points != 1:
        raise ValueError("membrane_stiffness expects one quadrature point per cell (P1 triangles)")
    compiled = q.compile(expr)
    f = q.function((), "membrane_stiffness")

    def evaluate():
        q.evaluate(compiled, f)
        return q.values(f)
    return evaluate
