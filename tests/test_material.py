"""FabricMaterial on meshes: surfaces in 3D, committed vs trial state, Newton convergence,
projections for output, and 1 rank = 2 ranks."""
import math

import numpy as np
import pytest
import ufl
import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI

from fabric_dolfinx import compat, params, post
from fabric_dolfinx.material import FabricMaterial
from fabric_dolfinx.solvers import SNESProblem
from lawtools import eval_at_first_point

P0 = params.table1_shear(resin_modulus_Pa=0.0)


def tilted_surface(cell):
    """The unit square tilted about the x axis by 30°, as a surface mesh in 3D (2 cells)."""
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    x = np.array([[0, 0, 0], [1, 0, 0], [1, c, s], [0, c, s]], dtype=float)
    if cell == "triangle":
        cells = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    else:
        cells = np.array([[0, 1, 3, 2]], dtype=np.int64)      # dolfinx quadrilateral ordering
    return compat.create_mesh(MPI.COMM_SELF, cells, x, cell, 3), np.array([0.0, c, s])


@pytest.mark.parametrize("cell", ["triangle", "quadrilateral"])
@pytest.mark.parametrize("form", ["total", "incremental"])
def test_surface_mesh_stretch_equals_plane_result(cell, form):
    mesh, ey = tilted_surface(cell)
    lam = 1.03
    V = compat.functionspace(mesh, "Lagrange", 1, (3,))
    u = dolfinx.fem.Function(V)
    u.interpolate(lambda x: np.vstack([(lam - 1.0) * x[0], 0 * x[0], 0 * x[0]]))
    sp = 0.0064
    p = P0.replace(warp0_m=(sp, 0.0, 0.0), weft0_m=tuple(sp * ey))
    mat = FabricMaterial(mesh, p, u, form=form)
    sig = eval_at_first_point(mesh, mat.cauchy, mat.qmap.points)[:9].reshape(3, 3)
    # in-plane closed form: σ = Ẽa·ln λ/(c·|b̃0|) along the warp (x), nothing else
    expect = np.zeros((3, 3))
    expect[0, 0] = p.warp_rigidity_N * math.log(lam) / (p.thickness_m * sp)
    assert np.abs(sig - expect).max() < 1e-10 * expect[0, 0]
    e = eval_at_first_point(mesh, mat.yarn_strains(), mat.qmap.points)[:3]
    assert e == pytest.approx([math.log(lam), 0.0, 0.0], abs=1e-13)


def _sheet(comm, n=4):
    return dolfinx.mesh.create_rectangle(comm, [np.zeros(2), np.array([0.1, 0.1])], [n, n],
                                         dolfinx.mesh.CellType.quadrilateral)


def test_failed_state_never_corrupts_the_committed_state():
    mesh = _sheet(MPI.COMM_WORLD)
    V = compat.functionspace(mesh, "Lagrange", 1, (2,))
    u = dolfinx.fem.Function(V)
    mat = FabricMaterial(mesh, P0, u, form="incremental")
    u.interpolate(lambda x: np.vstack([0.01 * x[0], 0.002 * x[1]]))
    mat.commit()
    saved = mat.forces_committed.x.array.copy()
    assert np.abs(saved).max() > 0
    u.x.array[:] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        mat.commit()
    assert np.array_equal(mat.forces_committed.x.array, saved)


def _solve_shear_stretch(comm, form, n=4):
    """Left edge clamped, right edge moved by (1 mm, 2 mm): a non-homogeneous state."""
    mesh = _sheet(comm, n)
    V = compat.functionspace(mesh, "Lagrange", 1, (2,))
    u = dolfinx.fem.Function(V)
    p = params.table1_shear(warp0_m=(0.0064, 0.0), weft0_m=(0.001, 0.0064))
    mat = FabricMaterial(mesh, p, u, form=form)
    v = ufl.TestFunction(V)
    R = mat.internal_work(v)
    Vx, _ = V.sub(0).collapse()

    def dofs(f):
        return dolfinx.fem.locate_dofs_geometrical(V, f)
    left = dofs(lambda x: np.isclose(x[0], 0.0))
    right = dofs(lambda x: np.isclose(x[0], 0.1))
    g0 = dolfinx.fem.Function(V)
    g1 = dolfinx.fem.Function(V)
    g1.interpolate(lambda x: np.vstack([np.full(x.shape[1], 1e-3), np.full(x.shape[1], 2e-3)]))
    bcs = [dolfinx.fem.dirichletbc(g0, left), dolfinx.fem.dirichletbc(g1, right)]
    pb = SNESProblem(R, u, bcs, mat.tangent(R), force_scale_N=p.warp_rigidity_N)
    res = pb.solve()
    mat.commit()
    energy = comm.allreduce(dolfinx.fem.assemble_scalar(dolfinx.fem.form(
        ufl.inner(mat.piola, ufl.grad(u)) * mat.dx)), op=MPI.SUM)
    return res, energy


@pytest.mark.parametrize("form", ["total", "incremental", "single-frame"])
def test_newton_converges_quadratically(form):
    res, _ = _solve_shear_stretch(MPI.COMM_WORLD, form)
    r = res.residual_norms
    assert res.converged and len(r) >= 3
    # quadratic: r_{k+1} <= C r_k^2 with one C for the last steps (scaled by r_0)
    rr = np.array(r) / r[0]
    tail = [(rr[k + 1], rr[k]) for k in range(len(rr) - 1) if rr[k + 1] > 1e-13]
    rates = [math.log(a) / math.log(b) for a, b in tail[-2:] if b < 0.1]
    print(form, r, rates)
    assert rates and min(rates) > 1.8


@pytest.mark.parametrize("form", ["total", "incremental"])
def test_one_rank_equals_two_ranks(form):
    _, e_world = _solve_shear_stretch(MPI.COMM_WORLD, form)
    _, e_self = _solve_shear_stretch(MPI.COMM_SELF, form)
    assert e_world == pytest.approx(e_self, rel=1e-10)


def test_projected_fields_of_a_homogeneous_state():
    mesh = _sheet(MPI.COMM_WORLD)
    V = compat.functionspace(mesh, "Lagrange", 1, (2,))
    u = dolfinx.fem.Function(V)
    g = 0.2                                     # simple shear u = (g·y, 0): yarn angle atan(1/g)
    u.interpolate(lambda x: np.vstack([g * x[1], 0 * x[0]]))
    mat = FabricMaterial(mesh, P0, u)
    for kind in ("DG0", "P1"):
        f = post.project_fields(post.material_fields(mat, kind))
        ang = f["yarn_angle_deg"].x.array
        assert np.allclose(ang, math.degrees(math.atan2(1.0, g)), rtol=1e-12)
        e = f["yarn_strains"].x.array.reshape(-1, 3)
        assert np.allclose(e[:, 0], 0.0, atol=1e-14)
        assert np.allclose(e[:, 1], 0.5 * math.log(1 + g * g), rtol=1e-12)
        assert np.allclose(e[:, 2], 0.0, atol=1e-14)     # warp spacing unchanged


@pytest.mark.parametrize("gdim", [2, 3])
def test_total_form_tangent_is_symmetric(gdim):
    """The claim behind SNESProblem(symmetric=...): the assembled total-form tangent at a general
    deformed state (sheared, stretched, non-orthogonal yarns, jamming law, resin, G_reg) equals
    its transpose; the incremental form does not claim it."""
    sp = 0.0064
    if gdim == 2:
        mesh = _sheet(MPI.COMM_WORLD)
        weft0 = (0.002, sp)
    else:
        mesh, ey = tilted_surface("triangle")
        weft0 = tuple(np.array([0.002, 0.0, 0.0]) + sp * ey)
    V = compat.functionspace(mesh, "Lagrange", 1, (gdim,))
    u = dolfinx.fem.Function(V)
    u.interpolate(lambda x: np.vstack([0.02 * x[0] + 0.15 * x[1] ** 2, 0.1 * x[0] * x[1] - 0.01 * x[1]]
                                      + ([0.03 * x[0] * x[1]] if gdim == 3 else [])))
    p = params.table1_shear(shear_regularisation_N_per_m=1.0).replace(
        warp0_m=(sp, 0.0, 0.0)[:gdim], weft0_m=weft0,
        shear_yarn=params.JammingLaw(15.0, 2.0e4, 80.0, 0.0))
    mat = FabricMaterial(mesh, p, u)
    assert mat.tangent_is_symmetric
    assert not FabricMaterial(mesh, p, u, form="incremental").tangent_is_symmetric
    J = mat.tangent(mat.internal_work(ufl.TestFunction(V)))
    A = dolfinx.fem.petsc.assemble_matrix(compat.form(J))
    A.assemble()
    At = A.copy()
    At.transpose()
    At.axpy(-1.0, A)
    assert A.norm() > 0.0
    assert At.norm() <= 1e-12 * A.norm()


def test_the_material_checks_that_its_inputs_belong_together():
    """u, warp0/weft0 and the mesh must belong together; a bad yarn vector or quadrature degree
    is refused with the parameter's name before any form is built."""
    comm = MPI.COMM_WORLD
    mesh = _sheet(comm)
    other = _sheet(comm)
    V = compat.functionspace(mesh, "Lagrange", 1, (2,))
    u = dolfinx.fem.Function(V)
    u_other = dolfinx.fem.Function(compat.functionspace(other, "Lagrange", 1, (2,)))
    p = params.table1_shear()
    cases = [(dict(u=u_other), "u must live on the material's mesh"),
             (dict(warp0=u_other), "warp0 must live on the material's mesh"),
             (dict(warp0=(0.0064,)), "warp0 must have 2 components"),
             (dict(weft0="abc"), "weft0 must be a vector"),
             (dict(warp0=(float("nan"), 0.0)), "warp0 must be finite"),
             (dict(warp0=0.0064), "warp0 must be a vector"),
             (dict(quadrature_degree=10 ** 6), r"quadrature_degree must be an integer in \[0, 20\]"),
             (dict(quadrature_degree=2.0), "quadrature_degree must be an integer"),
             (dict(warp0=dolfinx.fem.Function(compat.quadrature_space(mesh, 4, (2,)))),
              "warp0 is a quadrature Function of degree 4")]
    for kw, msg in cases:
        uu = kw.pop("u", u)
        with pytest.raises(ValueError, match=msg):
            FabricMaterial(mesh, p, uu, **kw)
    with pytest.raises(ValueError, match="warp_rigidity_N"):
        params.table1_shear(warp_rigidity_N=True)


def test_the_point_driver_refuses_states_beyond_the_law():
    from fabric_dolfinx import material_point as mp
    p = params.table1_shear()
    for F, msg in (([[[1.0, 0.0], [0.0, 1e-300]]], "det F"), ([[[1e200, 0.0], [0.0, 1.0]]], r"\|F_ij\|"),
                   ([[["a", 0.0], [0.0, 1.0]]], "F_path")):
        with pytest.raises(ValueError, match=msg):
            mp.drive(p, F)


def test_petsc_options_are_checked_before_a_solver_is_made():
    from fabric_dolfinx.solvers.quasistatic import check_petsc_options
    with pytest.raises(ValueError, match="snes_max_it must be an integer in"):
        check_petsc_options({"snes_max_it": "-5"})
    with pytest.raises(ValueError, match="snes_rtol must be finite"):
        check_petsc_options({"snes_rtol": "nan"})
    assert check_petsc_options((("snes_monitor", None), ("-snes_linesearch_type", "bt"))) == \
        {"snes_monitor": None, "snes_linesearch_type": "bt"}
