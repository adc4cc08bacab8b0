"""Meshed tools: distance queries against closed forms, orientation and mesh checks, the file
readers on files written here, and a meshed mould in the contact of a rigid tool."""
import math

import gmsh
import numpy as np
import pytest

from fabric_dolfinx import compat, tool_files, tools as T
from fabric_dolfinx.trisurface import TriangulatedShape, closest_on_triangles

R = 0.097


def gmsh_surface(build, facet_m):
    """(points, triangles) of the surfaces gmsh's OCC kernel builds with ``build(occ)``."""
    compat.gmsh_initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        build(gmsh.model.occ)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", facet_m)
        gmsh.option.setNumber("Mesh.MeshSizeMin", 0.5 * facet_m)
        gmsh.model.mesh.generate(2)
        P, tris = tool_files.gmsh_triangles(gmsh)
        return tool_files.merge_points(P, np.concatenate(tris))
    finally:
        gmsh.finalize()


@pytest.fixture(scope="module")
def sphere():
    P, Tr = gmsh_surface(lambda occ: occ.addSphere(0, 0, 0, R), 0.006)
    return P, Tr, TriangulatedShape(P, Tr, solid="inside", exact_band_m=2e-3)


def unit_vectors(m, seed=0):
    u = np.random.default_rng(seed).normal(size=(m, 3))
    return u / np.linalg.norm(u, axis=1)[:, None]


def chord_error(P, Tr):
    """The largest gap between the facets and the sphere: R − the in-radius of the facet's
    plane (R cos of the angle to its circumcircle), computed from the facets' corners."""
    A, B, C = P[Tr[:, 0]], P[Tr[:, 1]], P[Tr[:, 2]]
    n = np.cross(B - A, C - A)
    n /= np.linalg.norm(n, axis=1)[:, None]
    return float(np.max(R - np.abs(np.einsum("ij,ij->i", A, n))))


def test_closest_point_on_a_triangle_by_region():
    a, b, c = np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    p = np.array([[0.2, 0.2, 0.5], [-1, -1, 0.1], [2, -0.1, 0], [0.5, -1, 0], [1, 1, 0],
                  [-1, 0.5, 0.3], [-0.5, 2.5, 0]])
    want = np.array([[0.2, 0.2, 0], [0, 0, 0], [1, 0, 0], [0.5, 0, 0], [0.5, 0.5, 0],
                     [0, 0.5, 0], [0, 1, 0]])
    m = len(p)
    q, feat = closest_on_triangles(p, np.tile(a, (m, 1)), np.tile(b, (m, 1)), np.tile(c, (m, 1)))
    assert np.allclose(q, want, atol=1e-15)
    assert feat.tolist() == [0, 1, 2, 4, 5, 6, 3]


def test_sphere_distance_within_the_chord_error(sphere):
    P, Tr, S = sphere
    chord = chord_error(P, Tr)
    u = unit_vectors(20000)
    r = R + np.random.default_rng(1).uniform(-1.5e-3, 1.5e-3, len(u))
    d, n = S.distance(u * r[:, None])
    # exact within the band: the mesh lies between R − chord and R
    assert np.all(d <= r - R + chord + 1e-12) and np.all(d >= r - R - 1e-12)
    assert np.all(np.einsum("ij,ij->i", n, u) > 1 - 2 * chord / 1e-3 - 1e-3)
    q = S.closest_point(u * r[:, None])
    assert np.all(np.abs(np.linalg.norm(q, axis=1) - R) <= chord + 1e-12)
    # the sign is exact wherever the point is clear of the chord gap
    clear = np.abs(r - R) > chord
    assert np.all(np.sign(d[clear]) == np.sign(r - R)[clear])


def test_far_points_get_a_lower_bound_with_the_exact_sign(sphere):
    P, Tr, S = sphere
    chord = chord_error(P, Tr)
    u = unit_vectors(5000, seed=2)
    for radius in (0.2 * R, 0.6 * R, R + 0.01, R + 0.05, 3 * R):
        d = S.sdf(u * radius)
        true = radius - R
        assert np.all(np.sign(d) == np.sign(true))
        assert np.all(np.abs(d) <= abs(true) + chord + 1e-12)      # a lower bound of |d|
        assert np.all(np.abs(d) >= S.exact_band_m - 1e-15)


def test_large_facets_are_never_missed():
    """A 1 m square of two triangles: a point anywhere above it sees its plane (a search by
    nearest facet centroid would not: the centroids are 0.33 m from the middle)."""
    P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    S = TriangulatedShape(P, np.array([[0, 1, 2], [0, 2, 3]]), solid="below", exact_band_m=2e-3)
    xy = np.random.default_rng(3).uniform(0.001, 0.999, (5000, 2))
    z = np.random.default_rng(4).uniform(-1.5e-3, 1.5e-3, 5000)
    d, n = S.distance(np.column_stack([xy, z]))
    assert np.allclose(d, z, atol=1e-15, rtol=0)
    assert np.allclose(n[:, 2], 1.0) and np.allclose(n[:, :2], 0.0)
    # far above and below (a cell clear of the open edges): lower bounds, sign from the ray
    xy = np.clip(xy, 0.01, 0.99)
    d = S.sdf(np.column_stack([xy, np.where(z > 0, 0.3, -0.3)]))
    assert np.all(np.sign(d) == np.where(z > 0, 1, -1)) and np.all(np.abs(d) <= 0.3)


def test_orientation_fixed_and_reported(sphere):
    P, Tr, _ = sphere
    bad = Tr.copy()
    bad[::7] = bad[::7, [0, 2, 1]]                  # every seventh facet turned over
    S = TriangulatedShape(P, bad, solid="inside", exact_band_m=2e-3)
    assert any("flipped to orient" in n for n in S.notes)
    inward = TriangulatedShape(P, Tr[:, [0, 2, 1]], solid="inside", exact_band_m=2e-3)
    assert any("all facets flipped" in n for n in inward.notes)
    u = unit_vectors(2000, seed=5)
    for shape in (S, inward):
        assert np.all(shape.sdf(u * (R + 5e-4)) > 0) and np.all(shape.sdf(u * (R - 1e-3)) < 0)


def test_bad_meshes_are_refused():
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0.0]])
    with pytest.raises(ValueError, match="degenerate facet"):
        TriangulatedShape(P, np.array([[0, 1, 3]]), solid="below")
    with pytest.raises(ValueError, match="triangle indices must be in"):
        TriangulatedShape(P, np.array([[0, 1, 9]]), solid="below")
    with pytest.raises(ValueError, match="solid must be"):
        TriangulatedShape(P, np.array([[0, 1, 2]]), solid="left")
    with pytest.raises(ValueError, match="closed surface"):
        TriangulatedShape(P, np.array([[0, 1, 2]]), solid="inside")
    fan = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0]])
    with pytest.raises(ValueError, match="more than two facets"):
        TriangulatedShape(fan, np.array([[0, 1, 2], [0, 3, 1], [0, 1, 4]]), solid="below")


def test_open_where_the_blank_lands_and_units():
    """A plate with a hole under the blank, and a plate in millimetres under a blank in metres."""
    def holed(occ):
        occ.cut([(2, occ.addRectangle(-0.3, -0.3, 0, 0.6, 0.6))], [(2, occ.addDisk(0.05, 0.05, 0, 0.01, 0.01))])
    S = TriangulatedShape(*gmsh_surface(holed, 0.02), solid="below")
    with pytest.raises(ValueError, match="open where the blank lands"):
        S.check_covers((0.0, 0.0), (0.16, 0.16))
    S.check_covers((0.1, 0.1), (0.25, 0.25))        # clear of the hole: accepted
    P, Tr = gmsh_surface(lambda occ: occ.addRectangle(-300, -300, 0, 600, 600), 50.0)
    with pytest.raises(ValueError, match="units off by 1000"):
        TriangulatedShape(P, Tr, solid="below", exact_band_m=1.0).check_covers((0, 0), (0.16, 0.16))


def test_readers_on_files_written_here(tmp_path, sphere):
    P, Tr, _ = sphere
    # ASCII STL in millimetres, every facet's corners written apart
    with open(tmp_path / "dome.stl", "w") as f:
        f.write("solid dome\n")
        for a, b, c in P[Tr] * 1e3:
            f.write("facet normal 0 0 0\n outer loop\n")
            for v in (a, b, c):
                f.write(f"  vertex {v[0]:.12e} {v[1]:.12e} {v[2]:.12e}\n")
            f.write(" endloop\nendfacet\n")
        f.write("endsolid dome\n")
    # Abaqus .inp: rigid surface elements, quads and triangles
    with open(tmp_path / "plate.inp", "w") as f:
        f.write("*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.\n4, 0., 1., 0.\n5, 2., 0., 0.\n")
        f.write("*ELEMENT, TYPE=S4R, ELSET=A\n")
        f.write("1, 1, 2, 3, 4\n*ELEMENT, TYPE=S3, ELSET=B\n2, 2, 5, 3\n")
    if tool_files.load_meshio() is None:
        pytest.skip("meshio (python3-meshio) is not installed or does not import")
    Ps, Ts = tool_files.read_surface(tmp_path / "dome.stl", unit_m=1e-3)
    assert len(Ts) == len(Tr) and len(Ps) == len(P)
    assert np.allclose(np.sort(np.linalg.norm(Ps, axis=1)), np.sort(np.linalg.norm(P, axis=1)), atol=1e-12)
    Pi, Ti = tool_files.read_surface(tmp_path / "plate.inp")
    assert len(Ti) == 3 and len(Pi) == 5
    area = 0.5 * np.linalg.norm(np.cross(Pi[Ti[:, 1]] - Pi[Ti[:, 0]], Pi[Ti[:, 2]] - Pi[Ti[:, 0]]), axis=1).sum()
    assert area == pytest.approx(1.5, abs=1e-14)
    # gmsh .msh and a STEP file (OpenCASCADE), both written by gmsh here
    compat.gmsh_initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.addBox(0, 0, 0, 0.2, 0.1, 0.05)
        gmsh.model.occ.synchronize()
        gmsh.write(str(tmp_path / "box.step"))
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.02)
        gmsh.model.mesh.generate(2)
        gmsh.write(str(tmp_path / "box.msh"))
    finally:
        gmsh.finalize()
    for name, kw in (("box.msh", {}), ("box.step", {"facet_m": 0.02})):
        Pb, Tb = tool_files.read_surface(tmp_path / name, **kw)
        assert np.allclose(Pb.min(axis=0), 0, atol=1e-9) and np.allclose(Pb.max(axis=0), (0.2, 0.1, 0.05))
        box = TriangulatedShape(Pb, Tb, solid="inside", exact_band_m=0.005)
        assert box.sdf(np.array([[0.1, 0.05, 0.051]]))[0] == pytest.approx(0.001, abs=1e-12)
        assert box.sdf(np.array([[0.1, 0.05, 0.025]]))[0] < 0
    with pytest.raises(ValueError, match="facet_m"):
        tool_files.read_surface(tmp_path / "box.step")
    with pytest.raises(ValueError, match="must end in one of"):
        tool_files.read_surface(tmp_path / "box.txt")
    with pytest.raises(ValueError, match="does not exist"):
        tool_files.read_surface(tmp_path / "none.stl")


def test_meshed_dome_contact_matches_the_analytic_one():
    """Penalty and friction forces of a meshed dome on its base equal the analytic dome's to the
    facet chord error (the same RigidTool, only the shape differs)."""
    def dome(occ):
        c = occ.addPoint(0, 0, 0)
        a, b, e = occ.addPoint(0, 0, R), occ.addPoint(R, 0, 0), occ.addPoint(0.3, 0, 0)
        curves = [(1, occ.addCircleArc(a, c, b)), (1, occ.addLine(b, e))]
        occ.revolve(curves, 0, 0, 0, 0, 0, 1, 2 * math.pi)
    P, Tr = gmsh_surface(dome, 0.004)
    meshed = T.RigidTool("m", TriangulatedShape(P, Tr, solid="below", exact_band_m=1e-3), friction=0.2)
    exact = T.RigidTool("a", T.dome_on_base(R), friction=0.2)
    u = unit_vectors(3000, seed=7)
    u[:, 2] = np.abs(u[:, 2]) + 0.3
    u /= np.linalg.norm(u, axis=1)[:, None]
    x = u * (R + 2e-4)                                  # 0.09 mm into the 0.29 mm offset surface
    v = np.random.default_rng(8).normal(size=x.shape) * 0.1
    cm = meshed.contact(x, v, 0.0, 1e4, 0.29e-3, 0.01)
    ca = exact.contact(x, v, 0.0, 1e4, 0.29e-3, 0.01)
    assert np.array_equal(cm.index, ca.index)
    cz = P[Tr].mean(axis=1)[:, 2]
    chord = chord_error(P, Tr[cz > 1e-3])
    assert np.abs(cm.normal_force - ca.normal_force).max() <= 1e4 * (chord + 0.29e-3 * 0.05)
    assert np.allclose(cm.gap, ca.gap, atol=chord)


@pytest.fixture(scope="module")
def meshed_dome():
    """The dome on its base as a gmsh surface: 2 mm facets on the dome, growing to 8 mm at the
    base's 0.25 m rim (54k facets), the whole circle."""
    P, Tr = tool_files.revolved_surface([("arc", (0.0, R), (R, 0.0)), ("line", (R, 0.0), (0.25, 0.0))],
                                        0.002, span_deg=(0.0, 360.0), outer_facet_m=0.008)
    return TriangulatedShape(P, Tr, solid="below", exact_band_m=1e-3)


def test_fishnet_on_the_meshed_dome_is_the_analytic_one(meshed_dome):
    """The fishnet of the 320 mm blank (6.25 mm bars) on the meshed dome against the closed-form
    net on the analytic dome: the diagonal's nodal yarn angles within 0.1° where the node's
    stencil lies on the dome, and the dome-side equator value within 0.1° (measured 0.076° and
    0.02° at 2 mm facets; 0.015° on the dome at 1 mm facets)."""
    from fabric_dolfinx import fishnet, surface_fishnet
    net = surface_fishnet.surface_fishnet(meshed_dome, (0, 0, R), (1, 0, 0), 0.00625,
                                          blank_m=(0.32, 0.32))
    ref = fishnet.fishnet_drape(0.32, 0.00625, R)
    n = ref.n
    i = np.arange(n, 2 * n + 1)
    s = ref.meridian_arc(ref.nodes[i, i])
    on_dome = s < 0.5 * math.pi * R - 2 * 0.00625
    diff = np.abs(net.node_angle_deg[i, i] - ref.node_angle_deg[i, i])[on_dome]
    assert np.all(np.isfinite(diff)) and diff.max() < 0.1
    meshed = fishnet.FishnetDrape(net.nodes, ref.reference, 0.00625, R, n, 0.0)
    assert abs(meshed.equator_diagonal_angle_deg() - ref.equator_diagonal_angle_deg()) < 0.1


@pytest.mark.skipif(not __import__("fabric_dolfinx.trisurface_kernel").trisurface_kernel.AVAILABLE,
                    reason="numba not installed")
def test_compiled_and_numpy_searches_agree(sphere):
    P, Tr, _ = sphere
    a = TriangulatedShape(P, Tr, solid="inside", exact_band_m=2e-3, kernel="numba")
    b = TriangulatedShape(P, Tr, solid="inside", exact_band_m=2e-3, kernel="numpy")
    u = unit_vectors(20000, seed=9)
    x = u * (R + np.random.default_rng(10).uniform(-3e-3, 3e-3, len(u)))[:, None]
    (da, na), (db, nb) = a.distance(x), b.distance(x)
    assert np.allclose(da, db, atol=1e-15, rtol=0) and np.allclose(na, nb, atol=1e-12)
    # the compiled query's closest points and the contact's normals of a subset, the same
    qa, qb = a.closest_point(x), b.closest_point(x)
    assert np.array_equal(np.isnan(qa), np.isnan(qb)) and np.isfinite(qa).any()
    assert np.allclose(qa[np.isfinite(qa)], qb[np.isfinite(qb)], atol=1e-15, rtol=0)
    idx = np.flatnonzero(np.abs(da) < 1e-3)[::3]
    (sa, ca), (sb, cb) = a.sdf_context(x), b.sdf_context(x)
    assert np.allclose(sa, sb, atol=1e-15, rtol=0)
    assert np.allclose(a.normal_at(ca, idx), b.normal_at(cb, idx), atol=1e-12)
