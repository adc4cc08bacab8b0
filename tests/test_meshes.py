"""Specimen meshes (the modules of fabric_dolfinx.meshes): counts, areas, tagged edge
lengths, element edge directions, parameter checks. Counts and integrals are summed over ranks."""
import math

import numpy as np
import pytest
import ufl
import dolfinx
import dolfinx.fem
import dolfinx.mesh
from mpi4py import MPI

from fabric_dolfinx import compat, meshes

W, H = 0.2032, 0.4064          # the paper's bias specimen [m]


def total(comm, value):
    return comm.allreduce(value, op=MPI.SUM)


def num_cells(sm):
    return total(sm.mesh.comm, compat.num_owned_cells(sm.mesh))


def area(sm):
    form = compat.form(1.0 * ufl.dx(domain=sm.mesh))
    return total(sm.mesh.comm, dolfinx.fem.assemble_scalar(form))


def edge_length(sm, name):
    ds = ufl.Measure("ds", domain=sm.mesh, subdomain_data=sm.facet_tags)
    form = compat.form(1.0 * ds(sm.tags[name]))
    return total(sm.mesh.comm, dolfinx.fem.assemble_scalar(form))


def cell_edges(sm):
    """Edge vectors (ncells, nedges, 2) of the owned cells, from the geometry nodes."""
    x = sm.mesh.geometry.x[:, :2]
    dm = compat.mesh_geometry_dofmap(sm.mesh)[:compat.num_owned_cells(sm.mesh)]
    pts = x[dm]
    if dm.shape[1] == 3:        # triangle
        pairs = [(0, 1), (1, 2), (2, 0)]
    else:                       # quadrilateral, dolfinx tensor-product node order
        pairs = [(0, 1), (0, 2), (1, 3), (2, 3)]
    return np.stack([pts[:, j] - pts[:, i] for i, j in pairs], axis=1)


def along(vecs, d, tol=1e-9):
    """True where the vectors are parallel to the unit vector d."""
    n = np.linalg.norm(vecs, axis=-1)
    cross = vecs[..., 0] * d[1] - vecs[..., 1] * d[0]
    return np.abs(cross) <= tol * n


# ---------------------------------------------------------------------------------- square sheet
def test_square_sheet_default(comm):
    sm = meshes.square_sheet(comm)
    side = 0.2
    assert sm.mesh.topology.cell_type == dolfinx.mesh.CellType.quadrilateral
    assert sm.mesh.geometry.dim == 2
    assert num_cells(sm) == 100 == sm.info["num_cells"]
    assert area(sm) == pytest.approx(side ** 2, rel=1e-12)
    for name in ("left", "right", "bottom", "top"):
        assert edge_length(sm, name) == pytest.approx(side, rel=1e-12)
    assert sm.tags == {"sheet": 1, "left": 1, "right": 2, "bottom": 3, "top": 4}
    assert sm.info["corners"]["lower_left"] == (0.0, 0.0)
    assert sm.info["corners"]["upper_right"] == (side, side)
    x = sm.mesh.geometry.x
    lo = [comm.allreduce(float(v), op=MPI.MIN) for v in x[:, :2].min(axis=0)]
    hi = [comm.allreduce(float(v), op=MPI.MAX) for v in x[:, :2].max(axis=0)]
    assert np.allclose(lo, 0.0) and np.allclose(hi, side)
    e = cell_edges(sm)             # structured: every edge along x or y, length side / n
    assert np.all(along(e, (1.0, 0.0)) | along(e, (0.0, 1.0)))
    assert np.allclose(np.linalg.norm(e, axis=-1), side / 10)


@pytest.mark.parametrize("diagonal", ["right", "left", "alternate"])
def test_square_sheet_triangles(comm, diagonal):
    n, side = 4, 0.5
    sm = meshes.square_sheet(comm, side_m=side, n=n, cell="triangle", diagonal=diagonal)
    assert sm.mesh.topology.cell_type == dolfinx.mesh.CellType.triangle
    assert num_cells(sm) == 2 * n * n
    assert area(sm) == pytest.approx(side ** 2, rel=1e-12)
    assert edge_length(sm, "top") == pytest.approx(side, rel=1e-12)
    e = cell_edges(sm)
    axis = along(e, (1.0, 0.0)) | along(e, (0.0, 1.0))
    assert np.all(axis.sum(axis=1) == 2)                  # each triangle: half a grid square
    diag = e[~axis].reshape(-1, 2)                        # one diagonal per triangle
    slope = np.sign(diag[:, 0] * diag[:, 1])              # +1: "/", -1: "\"
    if diagonal == "right":
        assert np.all(slope > 0)
    elif diagonal == "left":
        assert np.all(slope < 0)
    else:                                                  # lower-left square "/", alternating
        x = sm.mesh.geometry.x[:, :2]
        dm = compat.mesh_geometry_dofmap(sm.mesh)[:compat.num_owned_cells(sm.mesh)]
        ij = np.floor(x[dm].mean(axis=1) / (side / n)).astype(int)
        expect = np.where((ij[:, 0] + ij[:, 1]) % 2 == 0, 1.0, -1.0)
        assert np.array_equal(slope, expect)


def test_square_sheet_as_a_surface_in_3d(comm):
    sm = meshes.square_sheet(comm, side_m=0.2, n=4, gdim=3)
    x = sm.mesh.geometry.x
    assert sm.mesh.geometry.dim == 3 and sm.mesh.topology.dim == 2
    assert np.all(x[:, 2] == 0.0) and np.isclose(comm.allreduce(x[:, 0].max(), op=MPI.MAX), 0.2)
    with pytest.raises(ValueError, match="gdim must be 2 or 3"):
        meshes.square_sheet(comm, gdim=4)


# ---------------------------------------------------------------------------------- bias specimen
@pytest.mark.parametrize("quarter", [False, True])
def test_bias_aligned_45(comm, quarter):
    sm = meshes.bias_specimen(comm, quarter=quarter)
    M, N = sm.info["lattice_MN"]
    assert (M, N) == (22, 44)                  # h = 6.4 mm: 22 lattice steps over W/2
    assert sm.info["mesh_yarn_angle_deg"] == pytest.approx(45.0, abs=1e-12)
    assert num_cells(sm) == (M * N if quarter else 4 * M * N) == sm.info["num_cells"]
    w, h = (W / 2, H / 2) if quarter else (W, H)
    assert area(sm) == pytest.approx(w * h, rel=1e-12)
    names = ("top_clamp", "right", "sym_x", "sym_y") if quarter else \
        ("bottom_clamp", "top_clamp", "left", "right")
    expect = {"bottom_clamp": w, "top_clamp": w, "left": h, "right": h, "sym_x": h, "sym_y": w}
    for name in FACETS:
        want = expect[name] if name in names else 0.0
        assert edge_length(sm, name) == pytest.approx(want, rel=1e-12, abs=1e-15), name
    # every triangle has one edge along each yarn family d± = (±1, 1)/√2, of length ~h_m
    e = cell_edges(sm)
    s = 1.0 / math.sqrt(2.0)
    plus, minus = along(e, (s, s)), along(e, (-s, s))
    assert np.all(plus.sum(axis=1) == 1) and np.all(minus.sum(axis=1) == 1)
    yarn = np.linalg.norm(e[plus | minus], axis=-1)
    assert np.allclose(yarn, sm.info["mesh_edge_m"], rtol=1e-10)
    assert sm.info["mesh_edge_m"] == pytest.approx(0.0064, rel=0.05)
    third = e[~(plus | minus)]                  # the third edge: along x, or along y on the sides
    assert np.all(along(third, (1.0, 0.0)) | along(third, (0.0, 1.0)))


FACETS = ("bottom_clamp", "top_clamp", "left", "right", "sym_x", "sym_y")


def test_bias_aligned_other_angle(comm):
    sm = meshes.bias_specimen(comm, yarn_angle_deg=30.0, h_m=0.01, quarter=True)
    ang = math.radians(sm.info["mesh_yarn_angle_deg"])
    assert abs(sm.info["mesh_yarn_angle_deg"] - 30.0) <= 0.05
    e = cell_edges(sm)
    plus = along(e, (math.sin(ang), math.cos(ang)))
    minus = along(e, (-math.sin(ang), math.cos(ang)))
    assert np.all(plus.sum(axis=1) == 1) and np.all(minus.sum(axis=1) == 1)
    assert area(sm) == pytest.approx(W * H / 4, rel=1e-12)


@pytest.mark.parametrize("kind, quarter", [("axis-quad", False), ("axis-tri", True),
                                           ("unstructured", False), ("unstructured", True)])
def test_bias_other_kinds(comm, kind, quarter):
    h = 0.02
    sm = meshes.bias_specimen(comm, mesh_kind=kind, h_m=h, quarter=quarter)
    w, l = (W / 2, H / 2) if quarter else (W, H)
    assert area(sm) == pytest.approx(w * l, rel=1e-12)
    assert edge_length(sm, "top_clamp") == pytest.approx(w, rel=1e-12)
    assert edge_length(sm, "right") == pytest.approx(l, rel=1e-12)
    if quarter:
        assert edge_length(sm, "sym_x") == pytest.approx(l, rel=1e-12)
        assert edge_length(sm, "sym_y") == pytest.approx(w, rel=1e-12)
        assert edge_length(sm, "left") == 0.0
    else:
        assert edge_length(sm, "bottom_clamp") == pytest.approx(w, rel=1e-12)
        assert edge_length(sm, "left") == pytest.approx(l, rel=1e-12)
    nc = num_cells(sm)
    assert nc == sm.info["num_cells"]
    nx, ny = round(w / h), round(l / h)
    if kind == "axis-quad":
        assert sm.mesh.topology.cell_type == dolfinx.mesh.CellType.quadrilateral
        assert nc == nx * ny
    elif kind == "axis-tri":
        assert nc == 2 * nx * ny
    else:                                          # about area / (sqrt(3)/4 h^2) triangles
        assert 0.7 < nc / (w * l / (math.sqrt(3) / 4 * h * h)) < 2.0
    if kind != "unstructured":
        e = cell_edges(sm)
        axis = along(e, (1.0, 0.0)) | along(e, (0.0, 1.0))
        assert np.all(axis.sum(axis=1) == (4 if kind == "axis-quad" else 2))


# ------------------------------------------------------------------------------- bad parameters
@pytest.mark.parametrize("name, params, word", [
    ("square_sheet", {"side_m": 0.0}, "side_m"),
    ("square_sheet", {"side_m": "big"}, "side_m"),
    ("square_sheet", {"n": 0}, "n must"),
    ("square_sheet", {"n": 2.5}, "n must"),
    ("square_sheet", {"cell": "hexahedron"}, "cell"),
    ("square_sheet", {"diagonal": "crossed"}, "diagonal"),
    ("square_sheet", {"width_m": 1.0}, "unknown"),
    ("bias_specimen", {"width_m": -1.0}, "width_m"),
    ("bias_specimen", {"length_m": float("nan")}, "length_m"),
    ("bias_specimen", {"yarn_angle_deg": 90.0}, "yarn_angle_deg"),
    ("bias_specimen", {"mesh_kind": "quad"}, "mesh_kind"),
    ("bias_specimen", {"h_m": 0.5}, "h_m"),
    ("bias_specimen", {"h_m": 1e-6}, "h_m"),
    ("bias_specimen", {"quarter": "yes"}, "quarter"),
    ("bias_specimen", {"yarn_angle_deg": 31.7, "h_m": 0.05}, "aligned"),
    ("nonexistent", {}, "specimen"),
])
def test_bad_parameters(comm, monkeypatch, name, params, word):
    import gmsh
    started = []
    monkeypatch.setattr(gmsh, "initialize", lambda *a, **k: started.append(1))
    with pytest.raises(ValueError, match=word):
        meshes.specimen_mesh(name, comm, **params)
    assert not started                              # rejected before gmsh starts


def test_available():
    assert {"square_sheet", "bias_specimen"} <= set(meshes.available())


def test_build_error_reaches_all_ranks(comm, monkeypatch):
    """An exception in build() on rank 0 is raised on every rank (no rank left waiting)."""
    real = meshes.load_module("square_sheet")

    class Broken:
        DEFAULTS, TAGS, GDIM = real.DEFAULTS, real.TAGS, real.GDIM
        validate = staticmethod(real.validate)

        @staticmethod
        def build(model, **params):
            raise KeyError("boom")

    monkeypatch.setattr(meshes, "load_module", lambda name: Broken)
    with pytest.raises(RuntimeError, match="boom"):
        meshes.specimen_mesh("square_sheet", comm)
    monkeypatch.undo()
    sm = meshes.square_sheet(comm, n=2)        # gmsh was finalised: a new mesh builds fine
    assert num_cells(sm) == 4


def test_partition_is_repeatable(comm):
    """Two builds of one mesh on 2 ranks give each rank the same cells (PT-Scotch with one
    thread, set by importing fabric_dolfinx; several threads partition differently each time)."""
    if comm.size == 1:
        pytest.skip("partitions exist on 2 or more ranks")
    import os
    assert os.environ.get("SCOTCH_PTHREAD_NUMBER") is not None

    def owned_midpoints():
        sm = meshes.specimen_mesh("drape_blank", comm, n=12)
        mesh = sm.mesh
        n = compat.num_owned_cells(mesh)
        mid = dolfinx.mesh.compute_midpoints(mesh, 2, np.arange(n, dtype=np.int32))
        return np.unique(np.round(mid, 9), axis=0)

    runs = [owned_midpoints() for _ in range(4)]
    for r in runs[1:]:
        assert r.shape == runs[0].shape and np.array_equal(r, runs[0])
