"""The law against closed forms, the paper's Eq. 25 table, and its own potential.

Every reference value is computed here, independently of fabric_dolfinx.law.
"""
import math

import numpy as np
import pytest
import ufl
import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI

from fabric_dolfinx import compat, law, params, material_point as mp
from fabric_dolfinx.material import FabricMaterial
from lawtools import square_mesh, homogeneous_u, eval_at_first_point, dense, rotation

DRY = params.table1_shear(resin_modulus_Pa=0.0)       # Table 1, no resin: yarn terms only


# --------------------------------------------------------------------------- closed forms
@pytest.mark.parametrize("form", ["total", "incremental", "single-frame"])
@pytest.mark.parametrize("lam", [1.002, 1.05])
def test_uniaxial_strain_along_warp_and_weft(form, lam):
    p = DRY
    a0, b0 = 0.0064, 0.0064
    c = p.thickness_m
    r = mp.drive(p, np.array([np.diag([lam, 1.0]), np.diag([1.0, lam])]) if form == "total"
                 else np.array([np.diag([lam, 1.0])]), form=form)
    # warp stretched: T_a = Ẽa·ln λ over a cell λ·a0 × b0; the spacing of warp yarns is unchanged.
    e = math.log(lam) if form != "single-frame" else lam - 1.0   # one linear increment
    sxx = p.warp_rigidity_N * e * (lam * a0) / (c * lam * a0 * b0)
    assert r.cauchy[0, 0, 0] == pytest.approx(sxx, rel=1e-12)
    assert abs(r.cauchy[0, 1, 1]) < 1e-9 * sxx and abs(r.cauchy[0, 0, 1]) < 1e-9 * sxx
    assert r.warp[0] == pytest.approx([lam * a0, 0.0], rel=1e-14)
    if form == "total":
        # weft stretched: T_g = Ẽg·ln λ; ε_⊥ = ln λ too (the warp spacing grows): Ẽb adds.
        syy = (p.weft_rigidity_N + p.shear_rigidity_N) * math.log(lam) * lam * b0 / (c * a0 * lam * b0)
        assert r.cauchy[1, 1, 1] == pytest.approx(syy, rel=1e-12)
        assert r.strain[1] == pytest.approx([0.0, math.log(lam), math.log(lam)], abs=1e-14)


def trellis_path(theta_deg, n):
    th = np.radians(np.linspace(90.0, theta_deg, n + 1)[1:])
    return np.array([np.diag([math.sqrt(2) * math.cos(t / 2), math.sqrt(2) * math.sin(t / 2)]) for t in th])


def bias_params(p):
    s = 0.0064 / math.sqrt(2)
    return p.replace(warp0_m=(s, s), weft0_m=(s, -s))


@pytest.mark.parametrize("form", ["total", "incremental"])
@pytest.mark.parametrize("resin", [0.0, 1.0e3])
def test_trellis_has_no_yarn_strain_and_only_Eb_and_resin_stress(form, resin):
    p = bias_params(params.table1_shear(resin_modulus_Pa=resin))
    theta = 60.0
    r = mp.drive(p, trellis_path(theta, 30), form=form)
    assert np.abs(r.strain[-1, :2]).max() < 1e-13
    assert r.angle[-1] == pytest.approx(theta, abs=1e-10)
    th = math.radians(theta)
    s, c = 0.0064, p.thickness_m
    # Fictitious yarn: T = Ẽb ln sin θ, length s·sin θ, cell s² sin θ, along n ⟂ warp.
    a = np.array([math.cos(th / 2), math.sin(th / 2)])
    n = np.array([-a[1], a[0]])
    sig = p.shear_rigidity_N * math.log(math.sin(th)) / (c * s) * np.outer(n, n)
    if resin:
        # printed resin: S = 2c(E_M/3)·E (Green–Lagrange), σ = F S Fᵀ/(c J)
        F = trellis_path(theta, 1)[0]
        E = 0.5 * (F.T @ F - np.eye(2))
        sig = sig + F @ (2 * resin / 3 * E) @ F.T / np.linalg.det(F)
    assert np.allclose(r.cauchy[-1], sig, rtol=0, atol=1e-9 * np.abs(sig).max())


def test_orthotropic_trellis_shows_spurious_axis_strain():
    q = params.orthotropic_simple_shear(axis_angle_deg=45.0)
    for theta in (80.0, 60.0):
        r = mp.drive(None, trellis_path(theta, 40), form="orthotropic", orthotropic=q)
        expect = 0.5 * math.log(math.sin(math.radians(theta)))
        assert r.strain[-1, 0] == pytest.approx(expect, rel=1e-4)
        assert r.strain[-1, 1] == pytest.approx(expect, rel=1e-4)
        assert r.angle[-1] == pytest.approx(90.0, abs=1e-9)     # R keeps the axes orthogonal


@pytest.mark.parametrize("form", ["total", "incremental"])
def test_superposed_rigid_rotation_rotates_the_stress(form):
    rng = np.random.default_rng(3)
    p = DRY.replace(warp0_m=(0.006, 0.001), weft0_m=(0.002, 0.0065), resin_modulus_Pa=2e5)
    n = 6
    G = rng.normal(scale=0.04, size=(2, 2))
    path = np.array([np.eye(2) + G * (k + 1) / n for k in range(n)])
    phi = np.linspace(0, 0.7, n + 1)[1:]
    rot = np.array([rotation(f) @ F for f, F in zip(phi, path)])
    r0 = mp.drive(p, path, form=form)
    r1 = mp.drive(p, rot, form=form)
    Q = rotation(phi[-1])
    scale = np.abs(r0.cauchy[-1]).max()
    assert np.abs(r1.cauchy[-1] - Q @ r0.cauchy[-1] @ Q.T).max() < 1e-9 * scale
    assert np.allclose(r1.warp[-1], Q @ r0.warp[-1], rtol=1e-12)


# ----------------------------------------------------------------------- Eq. 25, the table
def eq25_table(alpha, a, b, Ea, Eg, Eb, c):
    """Eq. 25 of the paper in the ã-frame, on (εxx, εyy, 2εxy), with 1/h = a/(α·b)."""
    G = Eg / (a * a + b * b) ** 1.5
    inv_h = a / (alpha * b)
    return np.array([
        [Ea / (b * c) + G * (a / c) * a * a * inv_h, G * (a / c) * b * b * inv_h, G * (a / c) * a * b * inv_h],
        [G * (b / c) * a * a / alpha, Eb / (alpha * c) + G * (b / c) * b * b / alpha, G * (b / c) * a * b / alpha],
        [G * (b / c) * a * a * inv_h, G * (b / c) * b * b * inv_h, G * (b / c) * a * b * inv_h]])


def voigt_to_tensor(Cv):
    idx = {(0, 0): 0, (1, 1): 1, (0, 1): 2, (1, 0): 2}
    C = np.zeros((2, 2, 2, 2))
    for (i, j), I in idx.items():
        for (k, l), K in idx.items():
            C[i, j, k, l] = Cv[I, K]
    return C


@pytest.mark.parametrize("form", ["total", "incremental", "single-frame"])
@pytest.mark.parametrize("seed", [0, 1])
def test_tangent_at_identity_equals_eq25_table(form, seed):
    rng = np.random.default_rng(seed)
    a0 = rng.uniform(0.003, 0.008) * np.array([1.0, 0.0]) @ rotation(rng.uniform(0, np.pi)).T
    b0 = rotation(rng.uniform(0.4, 2.6)) @ a0 * rng.uniform(0.6, 1.4)
    p = DRY.replace(warp0_m=tuple(a0), weft0_m=tuple(b0), shear_yarn=rng.uniform(5, 5e3))
    mesh = square_mesh(n=1)
    u = homogeneous_u(mesh, np.eye(2))
    mat = FabricMaterial(mesh, p, u, form=form)
    V = u.function_space
    v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
    K = dense(dolfinx.fem.petsc.assemble_matrix(dolfinx.fem.form(mat.tangent(mat.internal_work(v), du))))
    # The table in the ã-frame: α = |ã0|, b̃0 = (a, b) with b > 0.
    ahat = a0 / np.linalg.norm(a0)
    nhat = np.array([-ahat[1], ahat[0]])
    if b0 @ nhat < 0:
        nhat = -nhat
    Cf = voigt_to_tensor(eq25_table(np.linalg.norm(a0), b0 @ ahat, b0 @ nhat, p.warp_rigidity_N,
                                    p.weft_rigidity_N, p.shear_rigidity_N, p.thickness_m))
    Q = np.column_stack([ahat, nhat])
    C = np.einsum("pi,qj,rk,sl,ijkl->pqrs", Q, Q, Q, Q, Cf)
    Ct = ufl.as_tensor(C.tolist())
    i, j, k, l = ufl.indices(4)
    Kref_form = p.thickness_m * Ct[i, j, k, l] * ufl.grad(du)[k, l] * ufl.grad(v)[i, j] * ufl.dx
    Kref = dense(dolfinx.fem.petsc.assemble_matrix(dolfinx.fem.form(Kref_form)))
    assert np.abs(K - Kref).max() <= 1e-10 * np.abs(Kref).max()


@pytest.mark.parametrize("seed", range(4))
def test_total_stress_is_derivative_of_energy(seed):
    rng = np.random.default_rng(10 + seed)
    p = params.table1_bias(warp0_m=(0.0064, 0.0005), weft0_m=(-0.001, 0.006),
                           resin_modulus_Pa=5e4, resin_form=["printed", "incompressible"][seed % 2],
                           shear_regularisation_N_per_m=0.5)
    F = np.eye(2) + rng.normal(scale=0.15, size=(2, 2))
    mesh = square_mesh(n=1)
    u = homogeneous_u(mesh, F)
    mat = FabricMaterial(mesh, p, u)
    Fv = ufl.variable(mat.F)
    W = law.total_energy(Fv, mat.warp0, mat.weft0, p)
    J = ufl.det(Fv)
    sig_W = ufl.diff(W, Fv) * Fv.T / (p.thickness_m * J)
    pts = mat.qmap.points
    s1 = eval_at_first_point(mesh, mat.cauchy, pts)
    s2 = eval_at_first_point(mesh, sig_W, pts)
    assert np.abs(s1 - s2).max() <= 1e-8 * np.abs(s2).max()


# ------------------------------------------------------------ incremental → total, refined
def _mixed_path(n):
    F_end = np.array([[1.04, 0.35], [0.05, 0.97]])
    return np.array([np.eye(2) + (F_end - np.eye(2)) * (k + 1) / n for k in range(n)])


def test_incremental_converges_to_total():
    p = DRY.replace(warp0_m=(0.0064, 0.0), weft0_m=(0.001, 0.0064), resin_modulus_Pa=0.0)
    ref = mp.drive(p, _mixed_path(1), form="total").cauchy[-1]
    scale = np.abs(ref).max()
    errs = {}
    for n in (8, 16, 32):
        lin = mp.drive(p, _mixed_path(n), form="incremental", increment="linear").cauchy[-1]
        errs[n] = np.abs(lin - ref).max() / scale
    order = math.log2(errs[16] / errs[32])
    print(f"linear increments: rel. errors {errs}, observed order {order:.2f}")
    assert errs[16] <= 0.6 * errs[8] and errs[32] <= 0.6 * errs[16]
    log_inc = mp.drive(p, _mixed_path(8), form="incremental", increment="log").cauchy[-1]
    assert np.abs(log_inc - ref).max() <= 1e-10 * scale
    sf = {n: np.abs(mp.drive(p, _mixed_path(n), form="single-frame").cauchy[-1] - ref).max() / scale
          for n in (8, 32)}
    print(f"single-frame variant: rel. errors {sf} (does not vanish with refinement)")
    assert sf[32] > 5 * errs[32] and sf[32] > 0.5 * sf[8]


# ----------------------------------------------------------------------- jamming law
def test_jamming_force_is_continuous_and_tangent_switches():
    jl = params.JammingLaw(15.0, 2e4, 56.4)
    ej = jl.jamming_strain
    mesh = square_mesh()
    pts = np.array([[0.3, 0.3]])
    for de, T_expect, E_expect in ((-1e-12, 15.0 * ej, 2e4), (1e-12, 15.0 * ej, 15.0),
                                    (-0.1, 15.0 * ej - 2e4 * 0.1, 2e4), (0.1, 0.1 * 15.0, 15.0)):
        e = ej + de if abs(de) < 1e-3 else (ej + de if de < 0 else de)
        eps = dolfinx.fem.Constant(mesh, e)
        T = eval_at_first_point(mesh, law.shear_yarn_force(eps, jl), pts)[0]
        E = eval_at_first_point(mesh, law.shear_yarn_rigidity(eps, jl), pts)[0]
        assert T == pytest.approx(T_expect, abs=1e-6)
        assert E == pytest.approx(E_expect)
    # smooth variant: continuous tangent between the two stages
    js = params.JammingLaw(15.0, 2e4, 56.4, transition_deg=2.0)
    E_mid = eval_at_first_point(mesh, law.shear_yarn_rigidity(dolfinx.fem.Constant(mesh, ej), js), pts)[0]
    assert E_mid == pytest.approx(0.5 * (15.0 + 2e4))


def test_jamming_potential_derivative_is_force():
    jl = params.JammingLaw(15.0, 2e4, 50.0)
    mesh = square_mesh()
    pts = np.array([[0.3, 0.3]])
    for e in (-0.5, jl.jamming_strain - 0.01, -0.05, 0.07):
        ev = ufl.variable(dolfinx.fem.Constant(mesh, e))
        dPhi = eval_at_first_point(mesh, ufl.diff(law.shear_yarn_potential(ev, jl), ev), pts)[0]
        T = eval_at_first_point(mesh, law.shear_yarn_force(ev, jl), pts)[0]
        assert dPhi == pytest.approx(T * math.exp(e), rel=1e-10)


# ----------------------------------------------------------------------- bad input
@pytest.mark.parametrize("field,value,word", [
    ("warp_rigidity_N", 0.0, "warp_rigidity_N"), ("weft_rigidity_N", -1.0, "weft_rigidity_N"),
    ("warp_rigidity_N", float("nan"), "warp_rigidity_N"), ("thickness_m", 0.0, "thickness_m"),
    ("thickness_m", float("nan"), "thickness_m"), ("shear_yarn", -3.0, "shear_yarn"),
    ("resin_modulus_Pa", -1.0, "resin_modulus_Pa"), ("warp0_m", (0.0, 0.0), "warp0_m"),
    ("weft0_m", (0.0128, 0.0), "parallel"), ("warp0_m", (1.0, 2.0, 3.0, 4.0), "warp0_m"),
    ("resin_form", "foo", "resin_form")])
def test_bad_parameters_raise_naming_the_parameter(field, value, word):
    with pytest.raises(ValueError, match=word):
        DRY.replace(**{field: value})


@pytest.mark.parametrize("angle", [0.0, 90.0, -5.0, 120.0, float("nan")])
def test_bad_jamming_angle(angle):
    with pytest.raises(ValueError, match=r"jamming_angle_deg.*\(0, 90\)"):
        params.JammingLaw(15.0, 2e4, angle)


def test_bad_fields_raise_before_assembly():
    mesh = square_mesh(comm=MPI.COMM_WORLD, n=2)
    u = homogeneous_u(mesh, np.eye(2))
    x = ufl.SpatialCoordinate(mesh)
    with pytest.raises(ValueError, match="parallel"):
        FabricMaterial(mesh, DRY, u, warp0=ufl.as_vector([0.006, 0.0 * x[0]]),
                       weft0=ufl.as_vector([0.003 + 0.0 * x[1], 0.0]))
    with pytest.raises(ValueError, match="form"):
        FabricMaterial(mesh, DRY, u, form="explicit")
    with pytest.raises(ValueError, match="F_path"):
        mp.drive(DRY, np.eye(2))
    with pytest.raises(ValueError, match="det F"):
        mp.drive(DRY, np.array([np.diag([1.0, -1.0])]))


def test_surface_mesh_yarns_must_be_tangent():
    cells = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    x = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 1], [0, 1, 1]], dtype=float)  # tilted square
    mesh = compat.create_mesh(MPI.COMM_SELF, cells, x, "triangle", 3)
    V = compat.functionspace(mesh, "Lagrange", 1, (3,))
    u = dolfinx.fem.Function(V)
    with pytest.raises(ValueError, match="tangent"):
        FabricMaterial(mesh, params.table2_drape(), u)       # weft (0, s, 0) is not tangent
    s = 0.00625 / math.sqrt(2)
    mat = FabricMaterial(mesh, params.table2_drape(weft0_m=(0.0, s, s)), u)
    assert mat.surface
