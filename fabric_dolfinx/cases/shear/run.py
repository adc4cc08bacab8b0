"""A shear run: the sheet, the law and the SNES problem, the load path, the diagnostics.

A scene (simple.py, pure.py) describes its geometry with a :class:`ShearGeometry` (supports,
unit edge tractions, the trellis kinematics); :class:`ShearRun` builds the sheet, the law and
the SNES problem, drives the load and records the diagnostics of every converged step;
:func:`run` is a scene's command-line run (the main run, the orthotropic comparison, files).

Load path. The load parameter t ∈ [0, 1] runs the trellis yarn angle θ(t) = 90° − t·(90° − θ_end)
linearly, so every step shears the sheet by about the same angle:

- force control (the paper's): edge traction p(t) = p_end · p_T(θ(t)) / p_T(θ_end), p_T the trellis
  closed form of :func:`~fabric_dolfinx.cases.shear.measures.trellis_load`. Near θ = 90° the load
  therefore grows like (90° − θ)³: the tangent of the orthogonal fabric is soft (Table 1: resin
  only, c·E_M/3 ≈ 0.41 N/m; dry: singular), and a load ramp linear in t makes Newton's first
  iterate overshoot into inverted elements (see docs/shear.md). This ramp is the remedy of the
  soft start; it changes the path only.
- displacement control: the same traction pattern, its magnitude p an unknown; imposed is the
  work-conjugate displacement Δ = ∫ t̂·u ds / (κ·L) [m] (t̂ the unit traction pattern), with
  Δ(t) = L·sin φ(t) of the trellis. Solved as a bordered Newton inside SNES: a line-search pre-check
  adds δp·K⁻¹f to each Newton step so that the constraint holds exactly (quadratic convergence kept).
  It passes through the same equilibria as force control (same equations, other parameter) and
  lets a law that cannot carry the load (the orthotropic reference) be taken to a given shear.

SNES's divergence test (|F| > 1e4·|F0|) is switched off: the first Newton iterate from the
orthogonal state stretches the stiff yarns at second order (Ẽa/Ẽb ≈ 1e4) and the residual grows
by more than 1e4 before Newton converges.
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import ufl
import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI
from petsc4py import PETSc

from ... import compat, energies, interrupts, meshes, params as P
from ...bcs import hold_out_of_plane
from ...material import FabricMaterial, OrthotropicMaterial
from ...solvers import SNESProblem, SolverFailure, solve_with_stops, symmetric_solve
from .config import ANGLE_RANGE_DEG, ShearConfig
from .measures import Observables, rotation, trellis_angle_of_load, trellis_load
from .plots import plot_all


@dataclasses.dataclass(frozen=True)
class ShearGeometry:
    """What distinguishes the two shear scenes.

    tractions: edge name -> unit traction direction (paper frame) of the load pattern.
    kappa: Δ = ∫ t̂·u ds / (κ·L); m: trellis yarn angle θ = 90° − m·φ, φ the shear angle.
    rotation_deg: the computational frame is the paper frame turned by this angle (pure shear
    solves with the diagonal along x, so that a Dirichlet condition can hold a node on it).
    supports: callable(run) -> list of dirichletbc (run: the ShearRun, frame, mesh, V, ...).
    orthotropic: callable(thickness_m) -> OrthotropicParams (the paper's values).
    """
    name: str
    tractions: dict
    kappa: float
    m: int
    rotation_deg: float
    supports: object
    orthotropic: object
    description: str


# ------------------------------------------------------------------------------------- a run
class ShearRun:
    """One law, one control, one load path on the square sheet; collective on ``comm``.

    After :meth:`solve`: ``steps`` (one diagnostics dict per converged step, step 0 = undeformed),
    ``history`` (solver records), ``plot_data`` (rank 0: deformed cells and fields, paper frame).
    ``out``: folder for ``<label>.xdmf`` (None: no files). The diagnostics are those of
    :class:`~fabric_dolfinx.cases.shear.measures.Observables` (``obs``).
    """

    def __init__(self, geometry: ShearGeometry, cfg: ShearConfig, comm=MPI.COMM_WORLD, out=None,
                 log=None, label=None):
        self.geo, self.cfg = geometry, cfg.validate()
        self.comm = comm
        self.out = None if out is None else Path(out)
        self.log = log
        self.label = label or cfg.law
        L = self.L = float(cfg.side_m)
        self.Q = rotation(geometry.rotation_deg)          # paper -> computational frame
        t_start = time.perf_counter()
        # load path (checked before any work)
        fab_ref = cfg.fabric()
        m, kap = geometry.m, geometry.kappa
        if cfg.control == "force" and cfg.load_N_per_m is not None:
            self.theta_end = trellis_angle_of_load(fab_ref, cfg.load_N_per_m, m, kap)
            self.p_end = float(cfg.load_N_per_m)
        elif cfg.control == "displacement" and cfg.displacement_m is not None:
            phi = math.degrees(math.asin(cfg.displacement_m / L))
            self.theta_end = 90.0 - m * phi
            if not ANGLE_RANGE_DEG[0] <= self.theta_end:
                raise ValueError(f"displacement_m must give a trellis angle >= {ANGLE_RANGE_DEG[0]} "
                                 f"deg, got {cfg.displacement_m!r} m ({self.theta_end:.3g} deg)")
            self.p_end = None
        else:
            self.theta_end = float(cfg.angle_deg)
            self.p_end = float(trellis_load(fab_ref, self.theta_end, m, kap))
        bad = [th for th in cfg.checkpoints_deg if not self.theta_end < th < 90.0]
        if bad:
            raise ValueError(f"checkpoints_deg must lie in ({self.theta_end:.6g}, 90) deg (the "
                             f"trellis angles of the load path), got {bad}")
        self._fab_ref = fab_ref
        self.delta_end = (cfg.displacement_m if cfg.displacement_m is not None
                          else L * math.sin(math.radians((90.0 - self.theta_end) / m)))

        surface = cfg.embed == "surface"
        sm = self.sheet = meshes.square_sheet(
            comm, side_m=L, n=cfg.n, cell=cfg.cell, gdim=3 if surface else None,
            ghost_mode=energies.ghost_mode(cfg.yarn_bending_Nm))
        mesh = self.mesh = sm.mesh
        gd = self.gdim = mesh.geometry.dim
        if geometry.rotation_deg:
            x = mesh.geometry.x
            x[:, :2] = x[:, :2] @ self.Q.T
        V = self.V = compat.functionspace(mesh, "Lagrange", cfg.degree, (gd,))
        u = self.u = dolfinx.fem.Function(V, name="displacement_m")
        v = ufl.TestFunction(V)

        if cfg.law == "non-orthogonal":
            fab = self.params = cfg.fabric()
            self.mat = FabricMaterial(mesh, fab, u, warp0=self.Q @ np.array(fab.warp0_m),
                                      weft0=self.Q @ np.array(fab.weft0_m), form=cfg.form,
                                      increment=cfg.increment,
                                      quadrature_degree=cfg.quadrature_degree,
                                      yarn_bending_Nm=cfg.yarn_bending_Nm)
            force_scale = fab.warp_rigidity_N
        else:
            q = self.params = geometry.orthotropic(cfg.thickness_m)        # paper frame
            q_solve = dataclasses.replace(q, axis_angle_deg=q.axis_angle_deg + geometry.rotation_deg)
            self.mat = OrthotropicMaterial(mesh, q_solve, u, quadrature_degree=cfg.quadrature_degree)
            force_scale = q.E11_Pa * q.thickness_m * P.table1_shear().warp0_m[0]
        self.obs = Observables(self)
        self.strain_names = self.obs.strain_names

        ds = ufl.Measure("ds", domain=mesh, subdomain_data=sm.facet_tags)
        pattern = sum(ufl.dot(ufl.as_vector((self.Q @ np.asarray(d, float)).tolist()
                                            + [0.0] * (gd - 2)), v)
                      * ds(sm.tags[e]) for e, d in geometry.tractions.items())
        self.p = dolfinx.fem.Constant(mesh, compat.scalar_type()(0.0))
        self.residual = self.mat.internal_work(v) - self.p * pattern
        self._constraint_dofs = None            # dofs of a rigid-rotation constraint, if any
        self.bcs = geometry.supports(self)
        if surface:
            self.bcs.append(hold_out_of_plane(V))

        opts = {"snes_divergence_tolerance": compat.snes_divergence_test_off()}
        if cfg.control == "displacement":
            opts["snes_force_iteration"] = True
        opts.update(dict(cfg.snes_options))
        self.problem = SNESProblem(self.residual, u, self.bcs, self.mat.tangent(self.residual),
                                   force_scale_N=force_scale, petsc_options=opts,
                                   rtol_abs=cfg.rtol_abs, max_it=cfg.max_it,
                                   symmetric=symmetric_solve(cfg.linear_solver, self.mat))
        # the load pattern as a vector (Dirichlet rows zero): Δ = f·u / (κL)
        self.f = dolfinx.fem.petsc.assemble_vector(compat.form(pattern))
        self.f.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        compat.set_bc(self.f, self.bcs, None, 0.0)
        self._uvec = compat.petsc_vec(u)
        self.delta_target = 0.0
        self._p_committed = 0.0
        if cfg.control == "displacement":
            self._b = self.f.duplicate()
            self.problem.snes.setLineSearchPreCheck(self._bordered_step)
        self._residual_form = (None if self._constraint_dofs is None
                               else compat.form(self.residual))    # for the constraint reaction

        self.steps, self.history, self.failure = [], [], None
        self.plot_data = None
        self.setup_time_s = time.perf_counter() - t_start

    # ------------------------------------------------------------------------- load path
    def theta_of(self, t):
        return 90.0 - t * (90.0 - self.theta_end)

    def set_load(self, t):
        th = self.theta_of(t)
        m, kap = self.geo.m, self.geo.kappa
        if self.cfg.ramp == "linear":
            if self.cfg.control == "force":
                self.p.value = self.p_end * t
            else:
                self.delta_target = self.delta_end * t
            return
        if self.cfg.control == "force":
            if t <= 0.0:
                self.p.value = 0.0
            else:
                self.p.value = self.p_end * float(trellis_load(self._fab_ref, th, m, kap)
                                                  / trellis_load(self._fab_ref, self.theta_end, m, kap))
        else:
            phi, phi_end = math.radians((90.0 - th) / m), math.radians((90.0 - self.theta_end) / m)
            self.delta_target = self.delta_end * math.sin(phi) / math.sin(phi_end)

    def _bordered_step(self, x, y):
        """SNES pre-check: y (x_new = x − y) becomes the bordered Newton step that keeps
        f·x_new = κ·L·Δ, and p takes the matching increment."""
        ksp = self.problem.snes.getKSP()
        ksp.solve(self.f, self._b)
        fb = self.f.dot(self._b)
        dp = (self.geo.kappa * self.L * self.delta_target - self.f.dot(x) + self.f.dot(y)) / fb
        y.axpy(-dp, self._b)
        self.p.value = float(self.p.value) + dp
        return True

    def conjugate_displacement(self):
        """Δ = ∫ t̂·u ds / (κ·L) [m] (the trellis has Δ = L·sin φ)."""
        return self.f.dot(self._uvec) / (self.geo.kappa * self.L)

    # ------------------------------------------------------------------------ diagnostics
    def nodal(self, boundary_only=False):
        """(X, u) of all nodes in the paper frame [m], gathered to every rank, sorted by X."""
        return self.obs.nodal(boundary_only)

    def observe(self) -> dict:
        """Diagnostics of the current state (collective; the same dict on every rank)."""
        return self.obs.observe()

    def constraint_reaction(self) -> float:
        """Force [N] the extra rigid-rotation constraint carries (residual at its dof)."""
        return self.obs.constraint_reaction()

    # ----------------------------------------------------------------------------- output
    def _open_xdmf(self):
        if self.out is None:
            self._xdmf = None
            return
        self.xdmf_path = self.out / f"{self.label}.xdmf"
        xg = self.mesh.geometry.x
        keep = xg[:, :2].copy()
        xg[:, :2] = keep @ self.Q                  # write the mesh in the paper frame
        self._xdmf = compat.xdmf_file(self.comm, self.xdmf_path)
        self._xdmf.write_mesh(self.mesh)
        xg[:, :2] = keep

    def _write(self, t):
        self.obs.project()
        if self._xdmf is not None:
            self._xdmf.write_function(self.obs.u_out, t)
            for f in self.obs.out_fields.values():
                self._xdmf.write_function(f, t)

    # ----------------------------------------------------------------------------- solve
    def solve(self):
        """Run the load path; returns ``steps``. On SolverFailure the last good state stays in
        u (and in the XDMF file), ``failure`` describes it, and the exception is re-raised.

        The path stops exactly at the checkpoints' load levels; after each stop the next
        segment starts with the larger of the last two steps (at least 1e-3·dt0, at most dt_max:
        the last step may have been clipped to the stop), the step kept with fixed_steps."""
        cfg = self.cfg
        self._open_xdmf()
        rec0 = {"step": 0, "t": 0.0, "trellis_angle_deg": 90.0, "iterations": 0, "cutbacks": 0,
                **self.observe()}
        self.steps = [rec0]
        self._write(0.0)
        dt0 = 1.0 / cfg.steps
        grow = 1.0 if cfg.fixed_steps else 1.5
        dt_max = dt0 if cfg.fixed_steps else min(1.0, 4.0 * dt0)
        t_marks = sorted({(90.0 - th) / (90.0 - self.theta_end) for th in cfg.checkpoints_deg} | {1.0})
        t_start = time.perf_counter()

        def on_commit(t):
            self.mat.commit()
            self._p_committed = float(self.p.value)

        def on_revert():
            self.p.value = self._p_committed

        def monitor(rec):
            r = {"step": len(self.steps), "t": rec["t"], "trellis_angle_deg": self.theta_of(rec["t"]),
                 "iterations": rec["iterations"], "cutbacks": rec["cutbacks"],
                 "residual_norms_N": rec["residual_norms"], "reason": rec["reason"],
                 **self.observe()}
            self.steps.append(r)
            self.history.append(rec)
            self._write(rec["t"])

        def next_dt(hist, dt):
            return min(dt_max, max(max(h["dt"] for h in hist[-2:]), 1e-3 * dt0))

        log = None if self.log is None else (lambda msg: self.log(f"[{self.label}] {msg}"))
        try:
            solve_with_stops(self.problem, self.set_load, t_marks, dt0,
                             next_dt=None if cfg.fixed_steps else next_dt,
                             dt_min=1e-4 * dt0, dt_max=dt_max, grow=grow,
                             max_cutbacks=cfg.max_cutbacks, on_commit=on_commit,
                             on_revert=on_revert, monitor=monitor, log=log, quiet=log is None)
        except SolverFailure as exc:
            good = self.steps[-1]
            where = getattr(self, "xdmf_path", None)
            msg = (f"{self.geo.name} ({self.label}, {cfg.control} control): {exc}. Last converged "
                   f"state: step {good['step']}, edge traction p = {good['load_N_per_m']:.6g} N/m, "
                   f"conjugate displacement Δ = {good['conjugate_displacement_m']:.6g} m, centre "
                   f"yarn angle {good['centre_yarn_angle_deg']:.4f} deg"
                   + (f" (last time step of {where})" if where else ""))
            self.failure = {"message": msg, "reason": exc.reason, "last_good_t": exc.last_good_t,
                            "last_good_step": good["step"],
                            "last_good_trellis_angle_deg": self.theta_of(exc.last_good_t),
                            "failed_t": exc.t, "failed_dt": exc.dt,
                            "last_good_state_file": str(where) if where else None}
            raise SolverFailure(msg, step=exc.step, t=exc.t, dt=exc.dt, reason=exc.reason,
                                last_good_t=exc.last_good_t, history=self.history) from exc
        finally:
            self.solve_time_s = time.perf_counter() - t_start
            self.plot_data = self.obs.plot_data()
            if self._xdmf is not None:
                self._xdmf.close()
        return self.steps

    def summary(self) -> dict:
        """JSON-ready record of the run."""
        par = self.params.as_dict()
        return {"label": self.label, "config": self.cfg.as_dict(), "params": par,
                "element": f"P{self.cfg.degree}/Q{self.cfg.degree} vector Lagrange on {self.cfg.cell}s"
                           + (" (surface in 3D)" if self.cfg.embed == "surface" else ""),
                "gdim": self.gdim,
                "quadrature_degree": self.mat.qmap.degree,
                "quadrature_points_per_cell": self.mat.qmap.num_points,
                "linear_solver": self.problem.linear_solver,
                "trellis_angle_end_deg": self.theta_end, "load_end_N_per_m": self.p_end,
                "conjugate_displacement_end_m": self.delta_end,
                "steps": self.steps, "failure": self.failure,
                "newton_iterations_total": sum(s["iterations"] for s in self.steps),
                "cutbacks_total": sum(s["cutbacks"] for s in self.steps),
                "setup_time_s": self.setup_time_s,
                "solve_time_s": getattr(self, "solve_time_s", None)}


# ---------------------------------------------------------------------------- scene's run
def effective_config(cfg: ShearConfig) -> ShearConfig:
    """The config a scene runs: checkpoints at or below angle_deg dropped (beyond the end of the
    path; so the default (80, 70) works with any angle_deg)."""
    keep = tuple(c for c in cfg.checkpoints_deg if c > cfg.angle_deg)
    return cfg if keep == cfg.checkpoints_deg else cfg.replace(checkpoints_deg=keep)


def run(geometry: ShearGeometry, cfg: ShearConfig, out, log) -> dict:
    """A shear scene's run: the main run (+ the orthotropic comparison with ``cfg.compare``),
    XDMF and PNG files in ``out``, the results (the command line writes them to results.json).
    On SolverFailure or an interrupt of the main run the results so far go with the exception
    (``exc.results``; the last good state is in the XDMF file)."""
    cfg = effective_config(cfg)
    out = Path(out)
    t0 = time.perf_counter()
    runs, result = [], {"scene": geometry.name, "description": geometry.description}
    main = ShearRun(geometry, cfg, MPI.COMM_WORLD, out=out, log=log)
    runs.append(main)
    try:
        main.solve()
    except (SolverFailure, interrupts.Interrupted) as exc:
        # the converged steps and the last good state (in the XDMF file) for results.json
        result.update(runs=[main.summary()], failure=main.failure)
        exc.results = result
        raise
    if cfg.compare and cfg.law == "non-orthogonal":
        log(f"{geometry.name}: orthotropic reference, displacement-controlled to "
            f"Δ = {main.steps[-1]['conjugate_displacement_m']:.6g} m")
        ocfg = cfg.replace(law="orthotropic", form="total", control="displacement", embed="plane",
                           load_N_per_m=None,
                           displacement_m=main.steps[-1]["conjugate_displacement_m"],
                           checkpoints_deg=(), snes_options=(), yarn_bending_Nm=0.0)
        ortho = ShearRun(geometry, ocfg, MPI.COMM_WORLD, out=out, log=log)
        runs.append(ortho)
        try:
            ortho.solve()
        except SolverFailure as exc:
            log(f"{geometry.name}: orthotropic comparison failed: {exc}")
    files = ["results.json"] + [f"{r.label}.xdmf" for r in runs]
    if MPI.COMM_WORLD.rank == 0:
        files += plot_all(geometry, runs, out)
    files = MPI.COMM_WORLD.bcast(files, root=0)
    result.update(runs=[r.summary() for r in runs], files=files,
                  wall_time_s=time.perf_counter() - t0)
    return result
