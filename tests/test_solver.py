"""Quasi-static SNES solver and load stepper on a compressible neo-Hookean square (plane strain).

Reference: the homogeneous uniaxial stretch F = diag(a, b) with free lateral sides. The traction-free
condition P22 = mu (b - 1/b) + lam ln(ab) / b = 0 gives b(a), solved here by a scalar Newton; the
P1 solution must reproduce u = ((a - 1) x, (b - 1) y) exactly, and the pull P11 L per unit
thickness with P11 = mu (a - 1/a) + lam ln(ab) / a.
"""
import math

import numpy as np
import pytest
import ufl
import dolfinx
import dolfinx.fem
import dolfinx.mesh
from mpi4py import MPI
from petsc4py import PETSc

from fabric_dolfinx import compat
from fabric_dolfinx.solvers import SNESProblem, SolverFailure, reason_text, solve_load_path

L = 0.2                 # side [m]
MU = 1.0e5              # shear modulus x thickness [N/m]
LAM = 2.0e5             # Lame lambda x thickness [N/m]
FORCE = MU * L          # characteristic force [N]
# Newton stops at |F| < 1e-10 FORCE (or 1e-10 |F0|): nodal errors of order 1e-10 FORCE / MU = 1e-10 L
TOL_U = 1e-9 * L        # [m]


def lateral_stretch(a):
    """b with mu (b^2 - 1) + lam ln(a b) = 0 (P22 = 0 times b), by scalar Newton."""
    b = 1.0
    for _ in range(50):
        f = MU * (b * b - 1.0) + LAM * math.log(a * b)
        df = 2.0 * MU * b + LAM / b
        db = -f / df
        b += db
        if abs(db) < 1e-15:
            break
    return b


def pull_force(a):
    """P11 * L [N]: the force on the right edge per unit thickness."""
    b = lateral_stretch(a)
    return (MU * (a - 1.0 / a) + LAM * math.log(a * b) / a) * L


class Square:
    """The test problem: left u_x = 0, bottom u_y = 0, right u_x = (a - 1) L, top free."""

    def __init__(self, comm, n=4, **kw):
        self.mesh = dolfinx.mesh.create_rectangle(
            comm, [np.array([0.0, 0.0]), np.array([L, L])], [n, n],
            dolfinx.mesh.CellType.triangle)
        V = compat.functionspace(self.mesh, "Lagrange", 1, (2,))
        self.u = dolfinx.fem.Function(V)
        fdim = 1
        left = dolfinx.mesh.locate_entities_boundary(self.mesh, fdim, lambda x: np.isclose(x[0], 0))
        right = dolfinx.mesh.locate_entities_boundary(self.mesh, fdim, lambda x: np.isclose(x[0], L))
        bottom = dolfinx.mesh.locate_entities_boundary(self.mesh, fdim,
                                                       lambda x: np.isclose(x[1], 0))
        self.ux_right = dolfinx.fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        zero = dolfinx.fem.Constant(self.mesh, PETSc.ScalarType(0.0))
        dofs = lambda sub, facets: dolfinx.fem.locate_dofs_topological(V.sub(sub), fdim, facets)
        bcs = [dolfinx.fem.dirichletbc(zero, dofs(0, left), V.sub(0)),
               dolfinx.fem.dirichletbc(zero, dofs(1, bottom), V.sub(1)),
               dolfinx.fem.dirichletbc(self.ux_right, dofs(0, right), V.sub(0))]
        d = len(self.u)
        Fdef = ufl.Identity(d) + ufl.grad(self.u)
        J = ufl.det(Fdef)
        self.P = MU * (Fdef - ufl.inv(Fdef).T) + LAM * ufl.ln(J) * ufl.inv(Fdef).T
        v = ufl.TestFunction(V)
        self.calls = []
        kw.setdefault("force_scale_N", FORCE)
        self.problem = SNESProblem(ufl.inner(self.P, ufl.grad(v)) * ufl.dx, self.u, bcs,
                                   pre_assemble=lambda u: self.calls.append(u.x.array.copy()),
                                   **kw)
        self._pull = compat.form(self.P[0, 0] * ufl.dx)

    def set_stretch(self, a):
        self.ux_right.value = (a - 1.0) * L

    def error(self, a):
        """Max nodal |u - u_exact| [m] over all ranks."""
        b = lateral_stretch(a)
        x = self.u.function_space.tabulate_dof_coordinates()
        exact = np.stack([(a - 1.0) * x[:, 0], (b - 1.0) * x[:, 1]], axis=1).ravel()
        err = np.abs(self.u.x.array - exact).max(initial=0.0)
        return self.mesh.comm.allreduce(err, op=MPI.MAX)

    def force(self):
        """Integral of P11 over the square / L = the pull on the right edge [N]."""
        return self.mesh.comm.allreduce(dolfinx.fem.assemble_scalar(self._pull), op=MPI.SUM) / L


def test_closed_form_one_step(comm):
    sq = Square(comm)
    a = 1.3
    sq.set_stretch(a)
    res = sq.problem.solve()
    assert res.converged, res.reason
    assert res.reason.startswith("CONVERGED")
    assert sq.error(a) < TOL_U
    assert sq.force() == pytest.approx(pull_force(a), rel=1e-10)
    # pre_assemble ran before every residual, with u holding the iterate
    assert len(sq.calls) >= sq.problem.snes.getFunctionEvaluations() >= res.iterations + 1
    assert np.allclose(sq.calls[-1], sq.u.x.array, rtol=0, atol=0)


def test_quadratic_convergence(comm):
    sq = Square(comm, rtol=1e-14, rtol_abs=1e-14)
    sq.set_stretch(1.5)
    res = sq.problem.solve()
    assert res.converged, res.reason
    r = np.array(res.residual_norms)
    assert len(r) == res.iterations + 1 >= 4
    rho = r / r[0]
    # asymptotic range: relative residual below 1e-2 and above the round-off floor
    pairs = [(rho[k], rho[k + 1]) for k in range(len(rho) - 1)
             if rho[k] < 1e-2 and r[k + 1] > 1e-9 * FORCE]
    assert pairs, rho
    for rk, rk1 in pairs:
        assert math.log(rk1) / math.log(rk) > 1.8, (rho, rk, rk1)
    assert sq.error(1.5) < TOL_U


def test_load_path_grows_and_matches_closed_form(comm):
    sq = Square(comm)
    commits, lines, records = [], [], []
    hist = solve_load_path(sq.problem, lambda t: sq.set_stretch(1.0 + 0.4 * t), 1.0, 0.1,
                           on_commit=commits.append, monitor=records.append, log=lines.append)
    assert hist[-1]["t"] == 1.0
    assert commits == [h["t"] for h in hist] and records == hist
    assert [h["step"] for h in hist] == list(range(1, len(hist) + 1))
    assert sum(h["dt"] for h in hist) == pytest.approx(1.0, rel=1e-14)
    easy = [k for k in range(len(hist) - 1) if hist[k]["iterations"] <= 4]
    assert easy, "no easy step"
    for k in easy:
        if hist[k + 1]["t"] < 1.0:       # the last step may be clipped to t_end
            assert hist[k + 1]["dt"] == pytest.approx(1.5 * hist[k]["dt"])
    assert all(h["reason"].startswith("CONVERGED") and h["cutbacks"] == 0 for h in hist)
    assert all(len(h["residual_norms"]) == h["iterations"] + 1 for h in hist)
    assert sq.error(1.4) < TOL_U
    assert sq.force() == pytest.approx(pull_force(1.4), rel=1e-10)
    assert len(lines) == (len(hist) if comm.rank == 0 else 0)
    if comm.rank == 0:
        assert lines[-1].startswith(f"step {len(hist):4d}") and "t=1" in lines[-1]


def test_cutback_then_success(comm):
    """max_it=4 cannot take the whole stretch 1 -> 1.6 in one step: cut back, then converge."""
    sq = Square(comm, max_it=4)
    committed, reverted = [], []
    hist = solve_load_path(
        sq.problem, lambda t: sq.set_stretch(1.0 + 0.6 * t), 1.0, 1.0, max_cutbacks=6,
        on_commit=lambda t: committed.append(sq.u.x.array.copy()),
        on_revert=lambda: reverted.append(sq.u.x.array.copy()), quiet=True)
    assert hist[0]["cutbacks"] >= 1 and hist[0]["dt"] < 1.0
    assert len(reverted) == sum(h["cutbacks"] for h in hist)
    assert np.array_equal(reverted[0], np.zeros_like(reverted[0]))   # back to the start state
    assert hist[-1]["t"] == 1.0
    assert sq.error(1.6) < TOL_U
    assert np.array_equal(committed[-1], sq.u.x.array)


def test_failure_restores_last_converged_state(comm):
    """Past t = 0.5 the load inverts the elements (ln J = NaN): every attempt fails."""
    sq = Square(comm)
    loads, commits, reverted = [], [], []

    def set_load(t):
        loads.append(t)
        sq.set_stretch(1.0 + 0.4 * t if t <= 0.5 + 1e-12 else -0.5)

    with pytest.raises(SolverFailure) as info:
        solve_load_path(sq.problem, set_load, 1.0, 0.25, grow=1.0, max_cutbacks=3,
                        on_commit=commits.append,
                        on_revert=lambda: reverted.append(sq.u.x.array.copy()), quiet=True)
    exc = info.value
    assert commits == [0.25, 0.5]
    assert exc.last_good_t == 0.5 and exc.step == 3 and len(exc.history) == 2
    assert exc.reason.startswith("DIVERGED")
    msg = str(exc)
    assert "load step 3" in msg and "last converged load t=0.5" in msg and exc.reason in msg
    assert "3 consecutive cutbacks" in msg
    assert exc.dt == pytest.approx(0.25 * 0.5 ** 3)
    assert len(reverted) == 4                           # 1 try + 3 cutbacks
    assert loads[-1] == 0.5                             # load restored with the state
    assert sq.error(1.2) < TOL_U                    # u is the state converged at t = 0.5
    for r in reverted:
        assert np.array_equal(r, sq.u.x.array)


def test_stall_towards_a_wall_fails_cleanly(comm):
    """A load that inverts the elements beyond t* = 0.3: every step short of t* converges, every
    step past it fails, so the stepper creeps towards t* (Zeno) and its consecutive-cutback count
    keeps resetting. Without the stall test this never ends; with it the run stops after
    stall_cutbacks cutbacks within stall_fraction of the span, in a state converged below t*."""
    t_wall = 0.3

    def walled(sq, loads):
        def set_load(t):
            loads.append(t)
            sq.set_stretch(1.0 + 0.4 * t if t < t_wall else -0.5)
        return set_load

    sq, loads = Square(comm), []
    with pytest.raises(SolverFailure) as info:
        solve_load_path(sq.problem, walled(sq, loads), 1.0, 0.2, max_cutbacks=6, stall_cutbacks=8,
                        stall_fraction=0.01, quiet=True)
    exc = info.value
    msg = str(exc)
    assert "a stall: 8 cutbacks" in msg and "stall_cutbacks=8" in msg, msg
    assert t_wall - 0.01 <= exc.last_good_t < t_wall           # crept to within 1 % of the span
    assert exc.history[-1]["t"] == exc.last_good_t
    assert loads[-1] == exc.last_good_t                         # load restored with the state
    assert sq.error(1.0 + 0.4 * exc.last_good_t) < TOL_U
    assert len(loads) < 40                                      # attempts in all (measured 22)
    # switched off, the same creep runs into dt_min instead (here 1e-6: many more attempts)
    sq2, n2 = Square(comm), []
    with pytest.raises(SolverFailure, match="dt_min"):
        solve_load_path(sq2.problem, walled(sq2, n2), 1.0, 0.2, max_cutbacks=6,
                        stall_cutbacks=None, dt_min=1e-6, quiet=True)
    assert len(n2) > len(loads)


def test_petsc_options_and_prefix(comm):
    a = Square(comm, petsc_options={"snes_linesearch_type": "bt", "-snes_max_it": 7})
    b = Square(comm)
    c = Square(comm, petsc_options={"snes_type": "newtontr"})
    assert len({a.problem.prefix, b.problem.prefix, c.problem.prefix}) == 3
    assert c.problem.snes.getType() == "newtontr" and b.problem.snes.getType() == "newtonls"
    if hasattr(a.problem.snes, "getLineSearch"):        # petsc4py >= 3.19
        assert a.problem.snes.getLineSearch().getType() == "bt"
        assert b.problem.snes.getLineSearch().getType() == "basic"
    assert a.problem.snes.getTolerances()[3] == 7
    assert b.problem.snes.getTolerances()[1] == pytest.approx(1e-10 * FORCE)
    ksp = b.problem.snes.getKSP()
    assert ksp.getType() == "preonly" and ksp.getPC().getType() == "lu"
    if PETSc.Sys.hasExternalPackage("mumps"):
        assert ksp.getPC().getFactorSolverType() == "mumps"
    # options were consumed, not left in the global database
    assert not PETSc.Options().hasName(a.problem.prefix + "snes_linesearch_type")
    a.set_stretch(1.2)
    assert a.problem.solve().converged and a.error(1.2) < TOL_U
    assert reason_text(-5) == "DIVERGED_MAX_IT" and reason_text(2) == "CONVERGED_FNORM_ABS"


@pytest.mark.skipif(not PETSc.Sys.hasExternalPackage("mumps"), reason="PETSc without MUMPS")
def test_mumps_options_reach_the_factorisation(comm):
    """mat_mumps_* options are read when the first factorisation is set up (after the problem
    is built): they must still be there then (ICNTL(7) = 5: METIS ordering; 7 is the default)."""
    sq = Square(comm, petsc_options={"mat_mumps_icntl_7": 5})
    plain = Square(comm)
    for s in (sq, plain):
        s.set_stretch(1.2)
        assert s.problem.solve().converged and s.error(1.2) < TOL_U
    pc = lambda s: s.problem.snes.getKSP().getPC()
    assert pc(sq).getFactorMatrix().getMumpsIcntl(7) == 5
    assert pc(plain).getFactorMatrix().getMumpsIcntl(7) == 7


def test_subdomain_solver_options_reach_the_subdomains(comm):
    """Additive Schwarz's sub_* options are read when the preconditioner is first set up (at the
    first solve): they must still be there then (sub_pc_type lu instead of the default ilu)."""
    opts = {"ksp_type": "gmres", "pc_type": "asm", "ksp_rtol": 1e-12}
    sq = Square(comm, petsc_options={**opts, "sub_pc_type": "lu"})
    plain = Square(comm, petsc_options=opts)
    for s in (sq, plain):
        s.set_stretch(1.2)
        assert s.problem.solve().converged and s.error(1.2) < TOL_U
    sub_pc = lambda s: s.problem.snes.getKSP().getPC().getASMSubKSP()[0].getPC().getType()
    assert sub_pc(sq) == "lu"
    assert sub_pc(plain) == "ilu"


@pytest.mark.skipif(not PETSc.Sys.hasExternalPackage("mumps"), reason="PETSc without MUMPS")
def test_symmetric_problem_uses_ldlt_and_gives_the_lu_answer(comm):
    """symmetric=True (the neo-Hookean tangent is symmetric): LDLᵀ with MUMPS, the same solution
    and Newton iterations as LU."""
    ldlt, lu = Square(comm, symmetric=True), Square(comm)
    assert ldlt.problem.linear_solver == "preonly/cholesky (mumps)"
    assert lu.problem.linear_solver == "preonly/lu (mumps)"
    for s in (ldlt, lu):
        s.set_stretch(1.3)
    ra, rb = ldlt.problem.solve(), lu.problem.solve()
    assert ra.converged and ldlt.error(1.3) < TOL_U
    assert ra.iterations == rb.iterations
    factor = ldlt.problem.snes.getKSP().getPC().getFactorMatrix()
    assert factor.getMumpsIcntl(24) == 1                # null-pivot detection on with LDLᵀ
    assert ldlt.force() == pytest.approx(lu.force(), rel=1e-10)
    with pytest.raises(ValueError, match="symmetric"):
        Square(comm, symmetric="yes")


def test_snes_monitor_option(comm, capfd):
    sq = Square(comm, petsc_options={"snes_monitor": None})
    sq.set_stretch(1.1)
    res = sq.problem.solve()
    out = capfd.readouterr().out
    assert res.converged
    if comm.rank == 0:                  # PETSc prints on the first rank of the communicator
        assert out.count("SNES Function norm") == res.iterations + 1


@pytest.mark.parametrize("kw, name", [({"force_scale_N": 0.0}, "force_scale_N"),
                                      ({"rtol": -1.0}, "rtol"), ({"max_it": 0}, "max_it"),
                                      ({"rtol_abs": float("nan")}, "rtol_abs")])
def test_problem_bad_parameters(comm, kw, name):
    with pytest.raises(ValueError, match=name):
        Square(comm, n=1, **kw)


@pytest.mark.parametrize("kw, name", [({"t_end": 0.0}, "t_end"), ({"dt0": -1.0}, "dt0"),
                                      ({"cut": 1.0}, "cut"), ({"grow": 0.5}, "grow"),
                                      ({"max_cutbacks": -1}, "max_cutbacks"),
                                      ({"stall_cutbacks": 2.5}, "stall_cutbacks"),
                                      ({"stall_fraction": 0.0}, "stall_fraction")])
def test_load_path_bad_parameters(comm, kw, name):
    sq = Square(comm, n=1)
    args = {"t_end": 1.0, "dt0": 0.5, **kw}
    with pytest.raises(ValueError, match=name):
        solve_load_path(sq.problem, sq.set_stretch, args.pop("t_end"), args.pop("dt0"), **args)
