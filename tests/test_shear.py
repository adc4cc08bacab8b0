"""Simple and pure shear of the square sheet (Yu et al. 2002, Figs. 5–11).

References are derived in this file, independently of fabric_dolfinx.cases.shear.measures:
with inextensible yarns the sheet is a pin-jointed trellis, one degree of freedom φ (the turn of
a yarn family), and the edge traction p follows from the energy balance
    p · dWork(φ)/dφ = L² · dW(φ)/dφ,
W the stored energy per reference area (the total form's potential: W = Σ (ℓ_i0/A0)·Ẽ_i·ψ(ε_i), only the
fictitious yarn strains, ε_⊥ = ln(J/λ_α) = ln sin θ; plus the printed resin c·(E_M/3)·E:E) and
Work(φ) = ∫ t̂·u ds the work of the unit traction pattern on the trellis displacement
u = (F(φ) − I)·X, integrated along the edges here. The simple-shear trellis turns the warp
(F = [[cos φ, 0], [sin φ, 1]], θ = 90° − φ); the pure-shear trellis turns both families towards
each other (F = [[cos φ, sin φ], [sin φ, cos φ]], θ = 90° − 2φ).

The default suite uses the paper's 10×10 mesh (passed explicitly: the config's default is the
command line's 5×5) and short load paths; the refinement study is marked slow. Everything runs
on 1 and on 2 ranks (test_two_ranks_equal_one_rank needs 2).
"""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI
from petsc4py import PETSc

from fabric_dolfinx import cases, cli, compat, params as P
from fabric_dolfinx.cases.shear import pure, simple
from fabric_dolfinx.cases.shear.config import ShearConfig
from fabric_dolfinx.cases.shear.run import ShearRun, run as run_scene
from fabric_dolfinx.solvers import SolverFailure

FAB = P.table1_shear()          # Ẽa = 1.5e5 N, Ẽg = 1.3e5 N, Ẽb = 10 N, E_M = 1e3 Pa
L = 0.2                          # sheet side [m] (the scenes' default)
SCENES = {"simple": simple.GEOMETRY, "pure": pure.GEOMETRY}
TARGETS = (80.0, 70.0, 60.0)     # trellis yarn angles of the acceptance checks [deg]
#: the settings these tests were written with where ShearConfig's defaults are now the command
#: line's (n = 5, checkpoints 80 and 70): the paper's 10×10 mesh, no checkpoints
OLD = dict(n=10, checkpoints_deg=())


def config(**kw):
    """ShearConfig with OLD under the given changes."""
    return ShearConfig(**{**OLD, **kw})


# ------------------------------------------------------------------- trellis reference (independent)
def trellis_F(kind, phi):
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, 0.0], [s, 1.0]]) if kind == "simple" else np.array([[c, s], [s, c]])


def phi_of_angle(kind, theta_deg):
    return math.radians(90.0 - theta_deg) / (1.0 if kind == "simple" else 2.0)


def yarn_angle_deg(F):
    a, b = F @ [1.0, 0.0], F @ [0.0, 1.0]
    return math.degrees(math.acos(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))))


def energy_density(F, fab=FAB):
    """Stored energy per reference area [J/m²] of a homogeneous F with inextensible yarns."""
    a0 = np.linalg.norm(fab.warp0_m)
    e_perp = math.log(np.linalg.det(F) / np.linalg.norm(F @ [1.0, 0.0]))
    psi = e_perp * math.exp(e_perp) - math.expm1(e_perp)      # 1 + (e − 1)·eᵉ without cancellation
    E = 0.5 * (F.T @ F - np.eye(2))
    return fab.shear_rigidity_N / a0 * psi + fab.thickness_m * fab.resin_modulus_Pa / 3.0 * np.sum(E * E)


def pattern_work(kind, F):
    """∫ t̂·u ds of the unit traction pattern on u = (F − I)X (Gauss–Legendre, exact for linear u)."""
    g, w = np.polynomial.legendre.leggauss(4)
    s, w = 0.5 * L * (g + 1.0), 0.5 * L * w
    G = F - np.eye(2)
    edges = {"right": (lambda s: (L, s), (0.0, 1.0))}
    if kind == "pure":
        edges.update(top=(lambda s: (s, L), (1.0, 0.0)), left=(lambda s: (0.0, s), (0.0, -1.0)),
                     bottom=(lambda s: (s, 0.0), (-1.0, 0.0)))
    total = 0.0
    for point, t in edges.values():
        X = np.array([point(si) for si in s])
        total += np.sum(w * ((X @ G.T) @ np.array(t)))
    return total


def reference_load(kind, theta_deg, fab=FAB, h=1e-5):
    """Edge traction p [N/m] of the trellis at yarn angle θ, by the energy balance (central
    differences in φ)."""
    phi = phi_of_angle(kind, theta_deg)
    dU = L * L * (energy_density(trellis_F(kind, phi + h), fab)
                  - energy_density(trellis_F(kind, phi - h), fab))
    dWork = pattern_work(kind, trellis_F(kind, phi + h)) - pattern_work(kind, trellis_F(kind, phi - h))
    return dU / dWork


def test_reference_closed_forms():
    for kind in ("simple", "pure"):
        for th in TARGETS:
            assert yarn_angle_deg(trellis_F(kind, phi_of_angle(kind, th))) == pytest.approx(th, abs=1e-9)
    k, mu = FAB.shear_rigidity_N / 0.0064, FAB.thickness_m * FAB.resin_modulus_Pa / 3.0
    for th in (85.0, *TARGETS, 45.0):
        r = math.radians(th)
        simple = k * abs(math.log(math.sin(r))) / math.tan(r) + mu * math.cos(r)
        assert reference_load("simple", th) == pytest.approx(simple, rel=1e-6)
        # pure shear, the same balance: Work = 2·L²·sin φ, dθ = −2 dφ  =>  p = −W'(θ) / cos φ
        pure = (k * abs(math.log(math.sin(r))) * math.cos(r) + mu * math.sin(r) * math.cos(r)) \
            / math.cos(math.radians(90.0 - th) / 2.0)
        assert reference_load("pure", th) == pytest.approx(pure, rel=1e-6)
    # yarns only (resin off): 129.76 N/m at 60°; the resin adds c·E_M/3·cos θ
    dry = P.table1_shear(resin_modulus_Pa=0.0)
    assert reference_load("simple", 60.0, dry) == pytest.approx(129.7, abs=0.1)
    assert reference_load("simple", 60.0) - reference_load("simple", 60.0, dry) == pytest.approx(
        FAB.thickness_m * 1e3 / 3.0 * 0.5, rel=1e-5)


# ------------------------------------------------------------------------------ cached runs
_RUNS = {}


def shear_run(kind, comm=MPI.COMM_WORLD, **kw):
    """A solved ShearRun (cached per scene, configuration and communicator); settings: OLD with
    the changes ``kw``."""
    cfg = config(**kw)
    key = (kind, cfg, comm.size if comm is MPI.COMM_WORLD else "self")
    if key not in _RUNS:
        run = ShearRun(SCENES[kind], cfg, comm)
        run.solve()
        _RUNS[key] = run
    return _RUNS[key]


def checkpoint_states(run):
    """Steps that end on the trellis angles of TARGETS."""
    out = {}
    for s in run.steps:
        for th in TARGETS:
            if abs(s["trellis_angle_deg"] - th) < 1e-9:
                out[th] = s
    assert sorted(out) == sorted(TARGETS)
    return out


FORCE = dict(checkpoints_deg=(80.0, 70.0), angle_deg=60.0)


# ------------------------------------------------------------------------------ acceptance
@pytest.mark.parametrize("form", ["total", "incremental"])
@pytest.mark.parametrize("kind", ["simple", "pure"])
def test_load_vs_angle_closed_form(kind, form):
    run = shear_run(kind, form=form, **FORCE)
    for th, s in checkpoint_states(run).items():
        theta = s["centre_yarn_angle_deg"]
        assert abs(theta - th) < 0.5
        ref = reference_load(kind, theta)
        assert s["load_N_per_m"] == pytest.approx(ref, rel=0.01), (th, theta, s["load_N_per_m"], ref)


@pytest.mark.parametrize("cell", ["quadrilateral", "triangle"])
@pytest.mark.parametrize("kind", ["simple", "pure"])
def test_load_vs_angle_closed_form_p2(kind, cell):
    """Q2/P2 displacement (4×4 cells, the material's default quadrature for degree 2): the same
    closed-form trellis load; outputs on the vertices work (P1 interpolation of u)."""
    run = shear_run(kind, degree=2, n=4, cell=cell, **FORCE)
    assert compat.element_degree(run.V) == 2
    for th, s in checkpoint_states(run).items():
        theta = s["centre_yarn_angle_deg"]
        assert abs(theta - th) < 0.5
        assert s["load_N_per_m"] == pytest.approx(reference_load(kind, theta), rel=0.01)
        assert s["max_abs_strain"]["warp"] < 1e-3 and s["max_abs_strain"]["weft"] < 1e-3


@pytest.mark.parametrize("kind", ["simple", "pure"])
def test_yarn_lengths_at_60(kind):
    s = checkpoint_states(shear_run(kind, **FORCE))[60.0]
    for name, e in s["edges"].items():
        assert abs(e["relative_length_change"]) < 1e-3, (name, e)
        assert e["max_deviation_from_straight_rel_side"] < 1e-3, (name, e)   # parallelogram
    assert s["max_abs_strain"]["warp"] < 1e-3 and s["max_abs_strain"]["weft"] < 1e-3
    # a parallelogram: opposite corners moved alike
    c = {k: np.array(v) for k, v in s["corner_displacements_m"].items()}
    assert np.allclose(c["upper_right"] - c["upper_left"], c["lower_right"] - c["lower_left"],
                       atol=1e-3 * L)


@pytest.mark.parametrize("kind", ["simple", "pure"])
def test_orthotropic_contrast_at_same_displacement(kind):
    """Orthotropic reference taken (displacement control) to the Δ of the non-orthogonal 60° state."""
    s60 = checkpoint_states(shear_run(kind, **FORCE))[60.0]
    delta = s60["conjugate_displacement_m"]
    run = shear_run(kind, law="orthotropic", control="displacement", displacement_m=delta)
    s = run.steps[-1]
    assert s["conjugate_displacement_m"] == pytest.approx(delta, rel=1e-9)
    edges = ["left"] if kind == "simple" else ["left", "right", "bottom", "top"]
    for e in edges:
        assert s["edges"][e]["relative_length_change"] > 0.05, (e, s["edges"][e])
        assert abs(s60["edges"][e]["relative_length_change"]) < 1e-3
    # the orthotropic axes stay orthogonal while the lines along them shear
    assert s["yarn_angle_deg"]["min"] == pytest.approx(90.0, abs=1e-6)
    assert s["yarn_angle_deg"]["max"] == pytest.approx(90.0, abs=1e-6)
    assert s["material_line_angle_deg"]["max"] < 70.0
    # and its tiny shear stiffness: far less load than the fabric needs
    assert s["load_N_per_m"] < 0.1 * s60["load_N_per_m"]


def test_orthotropic_force_control_fails_clearly(outdir):
    """Under the fabric's 60° load the orthotropic sheet cannot converge: SolverFailure naming the
    scene, law, control and last converged load; results.json and the XDMF keep the last good state.
    The run goes to the orthotropic limit load (~16 N/m, the sheet sheared by Δ ≈ 2L) and stops."""
    cfg = _cli_config(law="orthotropic", compare=False, steps=4, max_cutbacks=2, max_it=15)
    out = Path(outdir) / "ortho_force"
    assert cli.run_scene(simple.SCENE, cfg, out, quiet=True) == cli.EXIT_SOLVER_FAILURE == 3
    MPI.COMM_WORLD.barrier()
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed"
    fail = res["failure"]
    msg = fail["message"]
    for part in ("simple-shear", "orthotropic", "force control", "no convergence",
                 "Last converged state", "N/m", "orthotropic.xdmf"):
        assert part in msg, part
    assert fail["last_good_t"] < 1.0 and fail["reason"].startswith("DIVERGED")
    assert msg in res["error"]
    steps = res["runs"][0]["steps"]
    assert steps[-1]["step"] == fail["last_good_step"] and steps[-1]["t"] == fail["last_good_t"]
    assert 0.0 < steps[-1]["load_N_per_m"] < reference_load("simple", 60.0)
    # the orthotropic limit load, far below the fabric's 130 N/m
    assert 10.0 < steps[-1]["load_N_per_m"] < 20.0
    assert steps[-1]["conjugate_displacement_m"] > L
    assert (out / "orthotropic.xdmf").stat().st_size > 0


def test_incremental_form_converges_to_total():
    """Log increments reproduce the total form at any step; linear increments converge to it
    at first order (errors of the centre yarn angle at 60°, fixed steps 10, 20, 40)."""
    ref = checkpoint_states(shear_run("simple", **FORCE))[60.0]["centre_yarn_angle_deg"]
    log_inc = checkpoint_states(shear_run("simple", form="incremental", **FORCE))[60.0]
    assert abs(log_inc["centre_yarn_angle_deg"] - ref) < 1e-6
    errs = []
    for n in (10, 20, 40):
        run = shear_run("simple", form="incremental", increment="linear", steps=n, fixed_steps=True)
        assert len(run.steps) == n + 1
        errs.append(abs(run.steps[-1]["centre_yarn_angle_deg"] - ref))
    print("linear-increment errors of the centre yarn angle [deg] at 10/20/40 steps:", errs)
    assert errs[0] > errs[1] > errs[2]
    assert 1.5 < errs[1] / errs[2] < 3.0              # first order


@pytest.mark.parametrize("kind", ["simple", "pure"])
def test_displacement_control_matches_force_control(kind):
    f = shear_run(kind, **FORCE)
    s = f.steps[-1]
    d = shear_run(kind, control="displacement", displacement_m=s["conjugate_displacement_m"])
    e = d.steps[-1]
    assert e["load_N_per_m"] == pytest.approx(s["load_N_per_m"], rel=1e-6)
    assert e["centre_yarn_angle_deg"] == pytest.approx(s["centre_yarn_angle_deg"], abs=1e-6)
    Xf, Uf = f.nodal()
    Xd, Ud = d.nodal()
    assert np.allclose(Xf, Xd, rtol=0.0, atol=1e-12)
    assert np.abs(Uf - Ud).max() < 1e-6 * np.abs(Uf).max()


def _quadratic_pairs(seq, floor):
    """Pairs (ρ_k, ρ_k+1) of a sequence relative to its first value, in the asymptotic range."""
    rho = np.asarray(seq) / seq[0]
    return [(rho[k], rho[k + 1]) for k in range(len(rho) - 1)
            if rho[k] < 1e-2 and seq[k + 1] > floor]


@pytest.mark.parametrize("control", ["displacement", "force"])
def test_newton_quadratic(control):
    """One more load step past 60° with a tight tolerance. Displacement control: the residual
    norms themselves. Force control: the residual norm mixes the stiff yarns and the soft trellis
    mode (stiffness ratio ~1e8) and is not monotone; the Newton decrement F·K⁻¹F [J] (affine
    invariant) shows the quadratic rate."""
    run = ShearRun(simple.GEOMETRY, config(control=control, angle_deg=60.0, steps=10),
                   MPI.COMM_WORLD)
    run.solve()
    snes = run.problem.snes
    dec = []
    inner = run._bordered_step if control == "displacement" else (lambda x, y: False)

    def precheck(x, y):
        changed = inner(x, y)
        dec.append(snes.getFunction()[0].dot(y))
        return changed
    snes.setLineSearchPreCheck(precheck)
    snes.setTolerances(atol=1e-8)                     # the floor is ~2e-9 N
    run.set_load(1.05)
    res = run.problem.solve()
    assert res.converged, res.reason
    if control == "displacement":
        r = res.residual_norms[1:]                    # from the predictor's residual on
        pairs = _quadratic_pairs(r, floor=1e-7)
    else:
        pairs = _quadratic_pairs(np.abs(dec), floor=1e-20)[-1:]
    assert pairs, (res.residual_norms, dec)
    print(control, "residual norms [N]:", ["%.2e" % r for r in res.residual_norms],
          "decrements [J]:", ["%.2e" % d for d in dec],
          "log ratios:", ["%.2f" % (math.log(b) / math.log(a)) for a, b in pairs])
    for a, b in pairs:
        assert math.log(b) / math.log(a) > 1.8, (res.residual_norms, dec)


def test_soft_start_remedy_changes_nothing():
    """Table 1 (E_M = 1e3 Pa, 0.41 N/m of shear stiffness at 90°): the angle-even ramp needs no
    cutback; a ramp linear in the load needs cutbacks at the first step (Newton's first iterate
    overshoots into inverted elements). Both end in the same state: < 0.01° apart."""
    remedy = shear_run("simple", **FORCE)
    linear = shear_run("simple", ramp="linear", max_cutbacks=12)
    assert sum(s["cutbacks"] for s in remedy.steps) == 0
    assert linear.steps[1]["cutbacks"] >= 1
    a = checkpoint_states(remedy)[60.0]["centre_yarn_angle_deg"]
    b = linear.steps[-1]["centre_yarn_angle_deg"]
    assert abs(a - b) < 0.01
    assert linear.steps[-1]["load_N_per_m"] == pytest.approx(
        checkpoint_states(remedy)[60.0]["load_N_per_m"], rel=1e-12)


def test_dry_fabric_regularisation_changes_less_than_001_deg():
    """Dry fabric (E_M = 0): the tangent at 90° is singular and force control cannot start; the
    law's G_reg = 0.05 N/m makes it start. At the load p* of the unregularised equilibrium (reached
    by displacement control, which needs no stiffness at the start) the regularised yarn angle
    differs by < 0.01° at 80°, 70° and 60°."""
    dry = dict(resin_modulus_Pa=0.0)
    with pytest.raises(SolverFailure):
        ShearRun(simple.GEOMETRY, config(max_cutbacks=4, **dry), MPI.COMM_WORLD).solve()
    exact = shear_run("simple", control="displacement", checkpoints_deg=(80.0, 70.0), steps=5, **dry)
    for th, s in checkpoint_states(exact).items():
        reg = shear_run("simple", shear_regularisation_N_per_m=0.05, load_N_per_m=s["load_N_per_m"],
                        steps=4, **dry)
        diff = reg.steps[-1]["centre_yarn_angle_deg"] - s["centre_yarn_angle_deg"]
        print(f"G_reg = 0.05 N/m at {th}°: yarn angle changed by {diff:.2e} deg")
        assert abs(diff) < 0.01


def test_pure_shear_rotation_constraint_is_workless():
    """The upper-right node held on the diagonal carries (almost) no force: < 1e-5 of p·L."""
    run = shear_run("pure", **FORCE)
    for s in run.steps[1:]:
        assert abs(s["constraint_reaction_N"]) < 1e-5 * s["load_N_per_m"] * L
    c = run.steps[-1]["corner_displacements_m"]
    assert c["upper_right"][0] == pytest.approx(c["upper_right"][1], abs=1e-12)
    assert np.allclose(c["lower_left"], 0.0)


@pytest.mark.parametrize("kind", ["simple", "pure"])
def test_two_ranks_equal_one_rank(comm, kind):
    """The scene on COMM_WORLD (2 ranks) against the same scene on COMM_SELF on each rank."""
    if comm.size == 1:
        pytest.skip("compares a parallel run with serial ones: run under mpirun -n 2")
    kw = dict(rtol_abs=1e-12, **FORCE)
    par = shear_run(kind, comm, **kw)
    ser = shear_run(kind, MPI.COMM_SELF, **kw)
    Xp, Up = par.nodal()
    Xs, Us = ser.nodal()
    assert np.allclose(Xp, Xs, rtol=0.0, atol=1e-12)
    rel = np.abs(Up - Us).max() / np.abs(Us).max()
    print(f"{kind}: max |u(2 ranks) - u(1 rank)| / max |u| = {rel:.2e}")
    assert rel <= 1e-8
    assert par.steps[-1]["load_N_per_m"] == pytest.approx(ser.steps[-1]["load_N_per_m"], rel=1e-12)


@pytest.mark.parametrize("cell", ["quadrilateral", "triangle"])
@pytest.mark.parametrize("kind", ["simple", "pure"])
def test_surface_embedding_equals_plane(kind, cell):
    """The sheet as a surface in 3D (gdim 3, u_z held): the closed-form trellis load at the
    checkpoints, and the same nodal displacements as the 2D mesh (5×5 cells, 1 and 2 ranks)."""
    kw = dict(n=5, cell=cell, rtol_abs=1e-12, **FORCE)
    surf = shear_run(kind, embed="surface", **kw)
    plane = shear_run(kind, **kw)
    assert surf.mesh.geometry.dim == 3 and surf.V.num_sub_spaces == 3
    for th, s in checkpoint_states(surf).items():
        theta = s["centre_yarn_angle_deg"]
        assert abs(theta - th) < 0.5
        assert s["load_N_per_m"] == pytest.approx(reference_load(kind, theta), rel=0.01)
    Xs, Us = surf.nodal()
    Xp, Up = plane.nodal()
    assert np.allclose(Xs, Xp, rtol=0.0, atol=1e-12)
    assert np.abs(Us - Up).max() <= 1e-9 * np.abs(Up).max()
    assert np.abs(surf.u.x.array.reshape(-1, 3)[:, 2]).max(initial=0.0) == 0.0
    assert [s["iterations"] for s in surf.steps] == [s["iterations"] for s in plane.steps]


# ------------------------------------------------------------------------- CLI and input checks
def _cli_config(**kw):
    """The config of ``fabric-dolfinx run simple-shear|pure-shear`` (no options) with changes."""
    from fabric_dolfinx.cli import scene_parser
    a = scene_parser(simple.SCENE).parse_args([])
    return ShearConfig.from_args(a).replace(**kw)


@pytest.mark.parametrize("kind", ["simple", "pure"])
def test_scene_outputs(outdir, kind):
    geo = SCENES[kind]
    out = Path(outdir) / kind
    res = run_scene(geo, _cli_config(n=4, steps=3, angle_deg=75.0, checkpoints_deg=[80.0]), out,
                    lambda msg: None)
    assert [r["label"] for r in res["runs"]] == ["non-orthogonal", "orthotropic"]
    step = res["runs"][0]["steps"][-1]
    for key in ("load_N_per_m", "corner_displacements_m", "edges", "max_abs_strain",
                "yarn_angle_deg", "iterations", "centre_yarn_angle_deg"):
        assert key in step
    assert set(step["edges"]) == {"left", "right", "bottom", "top"}
    assert set(step["max_abs_strain"]) >= {"warp", "weft"}
    assert set(step["yarn_angle_deg"]) == {"min", "mean", "max"}
    assert len(step["corner_displacements_m"]) == 4
    assert res["runs"][1]["config"]["control"] == "displacement"
    assert res["runs"][1]["steps"][-1]["conjugate_displacement_m"] == pytest.approx(
        step["conjugate_displacement_m"], rel=1e-9)
    MPI.COMM_WORLD.barrier()
    for f in res["files"]:
        if f != "results.json":              # the CLI writes results.json from the returned dict
            assert (out / f).stat().st_size > 0, f
    assert sum(f.endswith(".png") for f in res["files"]) == 4
    json.dumps(res)                          # JSON-ready
    if kind == "pure":                       # outputs in the paper frame: UR on the diagonal
        ur = step["corner_displacements_m"]["upper_right"]
        assert ur[0] == pytest.approx(ur[1], abs=1e-12) and ur[0] > 0.0


@pytest.mark.skipif(not PETSc.Sys.hasExternalPackage("mumps"), reason="PETSc without MUMPS")
@pytest.mark.parametrize("kind", ["simple", "pure"])
def test_ldlt_default_gives_the_lu_answer(kind):
    """The scenes' default linear solver is MUMPS LDLᵀ (the total form's tangent is symmetric),
    with null-pivot detection; LU (linear_solver="lu") gives the same path and states, and the
    incremental form (not symmetric) and the orthotropic law fall back to LU."""
    ldlt, lu = shear_run(kind, **FORCE), shear_run(kind, linear_solver="lu", **FORCE)
    assert ldlt.problem.linear_solver == "preonly/cholesky (mumps)"
    assert lu.problem.linear_solver == "preonly/lu (mumps)"
    assert ldlt.problem.snes.getKSP().getPC().getFactorMatrix().getMumpsIcntl(24) == 1
    assert [s["iterations"] for s in ldlt.steps] == [s["iterations"] for s in lu.steps]
    # the two factorisations round differently; Newton's tolerance (|R| < 1e-10·force scale)
    # fixes the states to ~1e-9° near the soft orthogonal start
    d_angle = max(abs(a["centre_yarn_angle_deg"] - b["centre_yarn_angle_deg"])
                  for a, b in zip(ldlt.steps, lu.steps))
    d_disp = max(abs(a["conjugate_displacement_m"] - b["conjugate_displacement_m"])
                 for a, b in zip(ldlt.steps, lu.steps)) / L
    print(f"{kind} shear, LDLᵀ vs LU: centre angle {d_angle:.2e} deg, conjugate displacement "
          f"{d_disp:.2e} L")
    assert d_angle < 1e-7 and d_disp < 1e-9
    inc = shear_run(kind, form="incremental", **FORCE)
    assert inc.problem.linear_solver == "preonly/lu (mumps)"
    ortho = ShearRun(SCENES[kind], config(law="orthotropic", **FORCE), MPI.COMM_WORLD)
    assert ortho.problem.linear_solver == "preonly/lu (mumps)"      # not solved: set-up only
    with pytest.raises(ValueError, match="linear_solver"):
        ShearConfig(linear_solver="cholesky").validate()


def test_scene_outputs_p2(outdir):
    """simple shear, Q2 on 4×4 quadrilaterals: XDMF and plots from the P1 interpolation of u."""
    out = Path(outdir) / "simple-p2"
    res = run_scene(SCENES["simple"], _cli_config(n=4, steps=3, angle_deg=75.0,
                                                  checkpoints_deg=[80.0], degree=2),
                    out, lambda msg: None)
    assert res["runs"][0]["element"].startswith("P2/Q2")
    MPI.COMM_WORLD.barrier()
    for f in res["files"]:
        if f != "results.json":
            assert (out / f).stat().st_size > 0, f


def test_scene_outputs_surface(outdir):
    """pure shear as a surface in 3D: results say so, files are written, the orthotropic
    comparison stays on the 2D mesh."""
    out = Path(outdir) / "pure-surface"
    res = run_scene(SCENES["pure"], _cli_config(n=4, steps=3, angle_deg=75.0,
                                                checkpoints_deg=[80.0], embed="surface"),
                    out, lambda msg: None)
    main, ortho = res["runs"]
    assert main["gdim"] == 3 and main["config"]["embed"] == "surface"
    assert "surface in 3D" in main["element"]
    assert ortho["gdim"] == 2 and ortho["config"]["embed"] == "plane"
    ur = main["steps"][-1]["corner_displacements_m"]["upper_right"]
    assert len(ur) == 2 and ur[0] == pytest.approx(ur[1], abs=1e-12) and ur[0] > 0.0
    MPI.COMM_WORLD.barrier()
    for f in res["files"]:
        if f != "results.json":
            assert (out / f).stat().st_size > 0, f


def test_registered_in_cli():
    reg = cases.registry()
    assert reg["simple-shear"] is simple.SCENE and reg["pure-shear"] is pure.SCENE


@pytest.mark.parametrize("kw, name", [
    (dict(law="elastic"), "law"), (dict(form="hyper"), "form"), (dict(control="arc"), "control"),
    (dict(angle_deg=95.0), "angle_deg"), (dict(angle_deg=10.0), "angle_deg"),
    (dict(n=0), "n"), (dict(side_m=-1.0), "side_m"), (dict(steps=0), "steps"),
    (dict(load_N_per_m=-3.0), "load_N_per_m"), (dict(load_N_per_m=1e9), "load_N_per_m"),
    (dict(displacement_m=0.05), "displacement_m"),
    (dict(control="displacement", displacement_m=0.5), "displacement_m"),
    (dict(checkpoints_deg=(50.0,)), "checkpoints_deg"), (dict(thickness_m=0.0), "thickness_m"),
    (dict(resin_modulus_Pa=-1.0), "resin_modulus_Pa"), (dict(ramp="cubic"), "ramp"),
    (dict(law="orthotropic", form="incremental"), "form"),
    (dict(embed="volume"), "embed"), (dict(law="orthotropic", embed="surface"), "embed"),
    (dict(control="displacement", snes_options=(("snes_linesearch_type", "bt"),)),
     "snes_linesearch_type")])
def test_bad_input(comm, kw, name):
    with pytest.raises(ValueError, match=name):
        ShearRun(simple.GEOMETRY, config(**kw), comm)


# ---------------------------------------------------------------------------------- studies
@pytest.mark.slow
@pytest.mark.parametrize("kind", ["simple", "pure"])
def test_peak_yarn_strain_refinement(kind):
    """Peak |yarn strain| at 60° on 10, 20, 40 elements per side (reported; concentrated corner
    reactions make it grow in simple shear); the edges keep their length on every mesh."""
    peaks = []
    for n in (10, 20, 40):
        s = checkpoint_states(shear_run(kind, n=n, **FORCE))[60.0]
        peaks.append(max(s["max_abs_strain"]["warp"], s["max_abs_strain"]["weft"]))
        assert s["load_N_per_m"] == pytest.approx(reference_load(kind, s["centre_yarn_angle_deg"]),
                                                  rel=0.01)
        for e in s["edges"].values():
            assert abs(e["relative_length_change"]) < 1e-3
    print(f"{kind}: peak |yarn strain| at n = 10, 20, 40: {peaks}")
    assert all(p < 1e-2 for p in peaks)
    if kind == "simple":
        assert peaks[0] < peaks[1] < peaks[2]
