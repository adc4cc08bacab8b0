"""In-plane yarn bending (fabric_dolfinx.energies): the kink energy against closed forms.

References written here:
- A yarn family bent into concentric arcs: the map (x, y) -> (R + y)·(sin(x/R), cos(x/R)) − R·e_y
  turns every horizontal line into an arc of the same centre. On an aligned grid of squares of
  side h, the chord of each cell's row turns by exactly h/R from one column to the next, at any
  radius, so the Q1 interpolant of this map kinks the warp by φ = h/R at each of the n(n − 1)
  interior vertical facets and not at all elsewhere (the weft lines stay straight, and the
  tangential derivative is continuous across each horizontal facet). E = n(n − 1)·B·(1 − cos φ)
  with h_F = h and |F| = h; its limit is the elastica's ½·B·κ²·L².
- On P1 triangles the same formula is summed in numpy from the cells' own deformation gradients
  (an independent implementation of the definition, with h_F = 2·area / facet length).
- Homogeneous deformations and rigid motions keep the yarns straight: E = 0.
"""
import math

import numpy as np
import pytest
import ufl
import dolfinx
from mpi4py import MPI

from fabric_dolfinx import compat, energies, meshes, params as P
from fabric_dolfinx.material import FabricMaterial
from fabric_dolfinx.cases.shear import simple
from fabric_dolfinx.cases.shear.config import ShearConfig
from fabric_dolfinx.cases.shear.run import ShearRun

L = 0.2            # sheet side [m]
B = 0.1            # bending rigidity [N·m]
E1, E2 = ufl.as_vector((1.0, 0.0)), ufl.as_vector((0.0, 1.0))


def sheet(comm, n, cell="quadrilateral"):
    return meshes.square_sheet(comm, side_m=L, n=n, cell=cell, ghost_mode="shared_facet").mesh


def displacement(mesh, fn):
    V = compat.functionspace(mesh, "Lagrange", 1, (2,))
    u = dolfinx.fem.Function(V)
    u.interpolate(lambda x: fn(x[0], x[1]) - x[:2])
    return u


def arc_map(R):
    return lambda x, y: np.vstack([(R + y) * np.sin(x / R), (R + y) * np.cos(x / R) - R])


def assemble(mesh, E):
    return mesh.comm.allreduce(dolfinx.fem.assemble_scalar(compat.form(E)), op=MPI.SUM)


@pytest.mark.parametrize("n", [10, 40])
def test_arcs_on_aligned_quads_closed_form(comm, n):
    R = 0.5                                   # curvature κ = 2 /m of the warp lines
    mesh = sheet(comm, n)
    u = displacement(mesh, arc_map(R))
    E = assemble(mesh, energies.yarn_bending_energy(u, (E1, E2), B))
    h = L / n
    exact = n * (n - 1) * B * (1.0 - math.cos(h / R))
    assert E == pytest.approx(exact, rel=1e-10)
    elastica = 0.5 * B * (1.0 / R) ** 2 * L * L
    assert abs(E / elastica - 1.0) <= 1.0 / n + (h / R) ** 2       # (n − 1)/n and O(κ²h²)


def test_straight_yarns_store_nothing(comm):
    mesh = sheet(comm, 8)
    G = np.array([[0.9, 0.35], [0.2, 1.1]])           # homogeneous, trellis-like and stretched
    c, s = math.cos(0.7), math.sin(0.7)
    Q = np.array([[c, -s], [s, c]])
    for M in (G, Q):
        u = displacement(mesh, lambda x, y, M=M: M @ np.vstack([x, y]) + 0.01)
        assert abs(assemble(mesh, energies.yarn_bending_energy(u, (E1, E2), B))) <= 1e-14


def test_triangles_match_a_numpy_sum(comm):
    if comm.size > 1:
        pytest.skip("the numpy reference walks the whole mesh: serial")
    n, R = 12, 0.5
    mesh = sheet(comm, n, cell="triangle")
    phi = arc_map(R)
    u = displacement(mesh, phi)
    E = assemble(mesh, energies.yarn_bending_energy(u, (E1, E2), B))
    # independent: cells, their F and areas; facets shared by two cells
    x = mesh.geometry.x[:, :2]
    cells = compat.mesh_geometry_dofmap(mesh)
    X = x[cells]                                                     # (nc, 3, 2)
    Y = phi(X[..., 0].ravel(), X[..., 1].ravel()).T.reshape(X.shape)
    DX = np.stack([X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]], axis=2)    # columns: edges
    DY = np.stack([Y[:, 1] - Y[:, 0], Y[:, 2] - Y[:, 0]], axis=2)
    F = DY @ np.linalg.inv(DX)
    area = 0.5 * np.abs(np.linalg.det(DX))
    edges = {}
    for c, tri in enumerate(np.round(X / (L / n)).astype(int)):
        for i, j in ((0, 1), (1, 2), (2, 0)):
            key = tuple(sorted((tuple(tri[i]), tuple(tri[j]))))
            edges.setdefault(key, []).append(c)
    ref = 0.0
    for (p, q), cs in edges.items():
        if len(cs) != 2:
            continue
        length = (L / n) * math.dist(p, q)
        hF = 2.0 * 0.5 * (area[cs[0]] + area[cs[1]]) / length
        for d in (np.array([1.0, 0.0]), np.array([0.0, 1.0])):
            t = F[cs] @ d
            t /= np.linalg.norm(t, axis=1)[:, None]
            ref += B / hF * (1.0 - t[0] @ t[1]) * length
    assert E == pytest.approx(ref, rel=1e-10)
    # on this "/" split the diagonals kink both families: stiffer than the elastica by a mesh
    # factor (3.8 here; the module docstring says so)
    elastica = 0.5 * B / R ** 2 * L * L
    print(f"triangles n={n}: E / elastica = {E / elastica:.3f}")
    assert 3.0 < E / elastica < 4.5


def test_bad_rigidity_is_refused_before_any_work(comm):
    mesh = sheet(comm, 2)
    u = displacement(mesh, lambda x, y: np.vstack([x, y]))
    for bad in (-1.0, float("nan"), float("inf"), "stiff"):
        with pytest.raises(ValueError, match="yarn_bending_Nm"):
            FabricMaterial(mesh, P.table1_shear(), u, yarn_bending_Nm=bad)
    with pytest.raises(ValueError, match="uniform initial yarn vectors"):
        FabricMaterial(mesh, P.table1_shear(), u, warp0=ufl.as_vector((0.0064, 0.0)),
                       yarn_bending_Nm=B)
    with pytest.raises(ValueError, match="yarn_bending_Nm"):
        ShearConfig(yarn_bending_Nm=-0.1).validate()
    with pytest.raises(ValueError, match="yarn_bending_Nm"):
        ShearConfig(law="orthotropic", yarn_bending_Nm=0.1).validate()


def test_parallel_mesh_without_shared_facets_is_refused(comm):
    if comm.size == 1:
        pytest.skip("needs 2 ranks")
    mesh = dolfinx.mesh.create_unit_square(comm, 4, 4, dolfinx.mesh.CellType.quadrilateral,
                                           ghost_mode=dolfinx.mesh.GhostMode.none)
    V = compat.functionspace(mesh, "Lagrange", 1, (2,))
    with pytest.raises(ValueError, match="shared-facet ghosting"):
        FabricMaterial(mesh, P.table1_shear(), dolfinx.fem.Function(V), yarn_bending_Nm=B)


def test_material_adds_the_bending_work(comm):
    """internal_work = ∫P:∇v + δE_b: the residual's bending part equals ufl.derivative of E_b."""
    mesh = sheet(comm, 6)
    u = displacement(mesh, arc_map(0.5))
    v = ufl.TestFunction(u.function_space)
    plain = FabricMaterial(mesh, P.table1_shear(), u)
    bent = FabricMaterial(mesh, P.table1_shear(), u, yarn_bending_Nm=B)
    diff = dolfinx.fem.petsc.assemble_vector(compat.form(bent.internal_work(v) - plain.internal_work(v)))
    bending = sum(bent.facet_energies)                  # the in-plane yarn bending only
    ref = dolfinx.fem.petsc.assemble_vector(compat.form(ufl.derivative(bending, u, v)))
    for b in (diff, ref):
        b.assemble()
    assert ref.norm() > 0.0
    assert (diff - ref).norm() <= 1e-12 * ref.norm()
    assert bent.tangent_is_symmetric == plain.tangent_is_symmetric


def _run(comm, **kw):
    cfg = ShearConfig(n=12, angle_deg=60.0, checkpoints_deg=(70.0,), steps=5,
                      yarn_bending_Nm=B, **kw)
    run = ShearRun(simple.GEOMETRY, cfg, comm)
    run.solve()
    return run


def test_scene_with_bending_keeps_the_trellis_centre(comm):
    """Simple shear, 12×12 quads, force control to 60°, B = 0.1 N·m: the homogeneous trellis
    stores no bending energy, so the centre stays on the trellis angle (the scene's own
    tolerance, 0.5°) and the edge layers only get smoother."""
    run = _run(comm)
    last = run.steps[-1]
    assert last["trellis_angle_deg"] == pytest.approx(60.0)
    assert abs(last["centre_yarn_angle_deg"] - 60.0) < 0.5


def test_scene_with_bending_surface_equals_plane(comm):
    """The same run as a flat surface mesh in 3D (the law's surface form, u_z held at 0)."""
    plane, surface = _run(comm), _run(comm, embed="surface")
    assert surface.steps[-1]["centre_yarn_angle_deg"] == pytest.approx(
        plane.steps[-1]["centre_yarn_angle_deg"], abs=1e-9)
    assert len(surface.steps) == len(plane.steps)


def test_scene_with_bending_two_ranks_equal_one(comm):
    if comm.size == 1:
        pytest.skip("compares a parallel run with serial ones: run under mpirun -n 2")
    par, ser = _run(comm, rtol_abs=1e-12), _run(MPI.COMM_SELF, rtol_abs=1e-12)
    assert par.steps[-1]["centre_yarn_angle_deg"] == pytest.approx(
        ser.steps[-1]["centre_yarn_angle_deg"], abs=1e-6)
    Xp, Up = par.nodal()
    Xs, Us = ser.nodal()
    assert np.allclose(Xp, Xs, rtol=0.0, atol=1e-12)
    assert np.abs(Up - Us).max() <= 1e-8 * np.abs(Us).max()


@pytest.mark.slow
def test_fine_mesh_passes_with_bending(comm):
    """80×80 quads, force control towards 45°: without bending the run stalls at 49.6°
    (docs/shear.md); with B = 0.1 N·m it reaches 45° and the centre is within 0.2° of it."""
    cfg = ShearConfig(n=80, angle_deg=45.0, checkpoints_deg=(80.0, 70.0, 60.0, 50.0),
                      yarn_bending_Nm=B)
    run = ShearRun(simple.GEOMETRY, cfg, comm)
    run.solve()
    assert run.steps[-1]["trellis_angle_deg"] == pytest.approx(45.0)
    assert abs(run.steps[-1]["centre_yarn_angle_deg"] - 45.0) < 0.2
