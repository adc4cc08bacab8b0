"""Machinery shared by the in-plane shear scenes (simple shear, pure shear; Yu et al. 2002, Figs. 5–11).

A scene module describes its geometry with a :class:`ShearGeometry` (supports, unit edge
tractions, the trellis kinematics); :class:`ShearRun` builds the sheet, the law and the SNES
problem, drives the load and records the diagnostics of every converged step.

Load path. The load parameter t ∈ [0, 1] runs the trellis yarn angle θ(t) = 90° − t·(90° − θ_end)
linearly, so every step shears the sheet by about the same angle:

- force control (the paper's): edge traction p(t) = p_end · p_T(θ(t)) / p_T(θ_end), p_T the trellis
  closed form of :func:`trellis_load`. Near θ = 90° the load therefore grows like (90° − θ)³: the
  tangent of the orthogonal fabric is soft (Table 1: resin only, c·E_M/3 ≈ 0.41 N/m; dry: singular),
  and a load ramp linear in t makes Newton's first iterate overshoot into inverted elements
  (see docs/shear.md). This ramp is the remedy of the soft start; it changes the path only.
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
from typing import Optional

import numpy as np
import ufl
import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI
from petsc4py import PETSc

from .. import compat, law, meshing, params as P, post, yarn_bending
from ..material import FORMS, FabricMaterial, OrthotropicMaterial
from ..solvers import LINEAR_SOLVERS, SNESProblem, SolverFailure, solve_load_path
from .common import add_linear_solver_argument, hold_out_of_plane, symmetric_solve

LAWS = ("non-orthogonal", "orthotropic")
CONTROLS = ("force", "displacement")
RAMPS = ("angle", "linear")
EMBEDS = ("plane", "surface")
ANGLE_RANGE_DEG = (20.0, 90.0)


def rotation(deg: float) -> np.ndarray:
    """2×2 rotation matrix by ``deg`` degrees (counter-clockwise)."""
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


# ------------------------------------------------------------------------------ closed form
def trellis_energy_slope(fab: P.FabricParams, theta_deg):
    """dW/dθ [J/m² per rad] of a pin-jointed trellis (inextensible yarns, ε_⊥ = ln sin θ) at yarn
    angle θ: fictitious yarn + resin + regularisation. Constant Ẽb (a jamming or user law enters
    with its small-strain rigidity: enough for a load ramp)."""
    th = np.radians(np.asarray(theta_deg, dtype=float))
    s, c = np.sin(th), np.cos(th)
    a0 = float(np.linalg.norm(fab.warp0_m))
    dW = fab.shear_rigidity_N / a0 * np.log(s) * c
    mu = fab.thickness_m * fab.resin_modulus_Pa / 3.0
    if fab.resin_form == "printed":           # c·(E_M/3)·E:E with E:E = cos²θ/2
        dW = dW - mu * s * c
    else:                                      # ½·c·μ·(tr C − 2 + J⁻² − 1), tr C = 2, J = sin θ
        dW = dW - mu * c / s ** 3
    dW = dW - fab.shear_regularisation_N_per_m * s * c
    return dW


def trellis_load(fab: P.FabricParams, theta_deg, m: int, kappa: float):
    """Edge traction p [N/m] in equilibrium with a trellis at yarn angle θ (energy balance).

    Shear angle φ = (90° − θ)/m, conjugate displacement Δ = L·sin φ, external power κ·L²·p·Δ̇/L:
    p = −m·W'(θ) / (κ·cos φ). Simple shear: m = κ = 1; pure shear: m = κ = 2."""
    th = np.asarray(theta_deg, dtype=float)
    phi = np.radians((90.0 - th) / m)
    return -m * trellis_energy_slope(fab, th) / (kappa * np.cos(phi))


def trellis_angle_of_load(fab, load, m, kappa, lo=ANGLE_RANGE_DEG[0]):
    """Inverse of :func:`trellis_load` by bisection (p grows monotonically as θ falls)."""
    a, b = lo, 90.0
    if not trellis_load(fab, a, m, kappa) >= load:
        raise ValueError(f"load_N_per_m must be in (0, {float(trellis_load(fab, a, m, kappa)):.4g}] "
                         f"N/m (trellis angle >= {lo} deg), got {load!r}")
    for _ in range(200):
        c = 0.5 * (a + b)
        if trellis_load(fab, c, m, kappa) > load:
            a = c
        else:
            b = c
    return 0.5 * (a + b)


# ------------------------------------------------------------------------------ configuration
@dataclasses.dataclass(frozen=True)
class ShearConfig:
    """Settings of one shear run (SI units). See :meth:`validate` for the allowed ranges.

    law: "non-orthogonal" (Yu et al.) or "orthotropic" (the paper's reference, axes turned by R).
    form, increment: of the non-orthogonal law (FabricMaterial).
    control: "force" (the paper's) or "displacement" (conjugate displacement Δ imposed).
    angle_deg: trellis yarn angle that defines the end of the load path (default 60°).
    load_N_per_m / displacement_m: override the final load (force control) / Δ (displacement).
    checkpoints_deg: trellis angles in (θ_end, 90) where a load step must end.
    side_m, n, cell: the square sheet (meshes/square_sheet.py); side 0.2 m is our choice.
    embed: "plane" (a 2D mesh, gdim 2: the default — the scene is in-plane) or "surface" (the same
        sheet as a surface mesh in 3D, gdim 3, the law's surface form, u_z held at 0: for the
        study's 2D vs surface-in-3D comparison; non-orthogonal law only).
    thickness_m: composite thickness c (params.TABLE1_THICKNESS_M, our documented choice).
    resin_modulus_Pa: E_M (Table 1: 1e3 Pa); shear_regularisation_N_per_m: G_reg of the law.
    steps: initial number of load steps (dt0 = 1/steps); fixed_steps: never grow the step.
    ramp: "angle" (default; load/displacement steps even in the trellis angle — the remedy of the
        soft orthogonal start) or "linear" (load or Δ proportional to t: for measuring the remedy).
    linear_solver: "ldlt" (default: MUMPS LDLᵀ where the tangent is symmetric — the total form —
        LU otherwise) or "lu".
    yarn_bending_Nm: in-plane yarn bending rigidity B [N·m] >= 0 (fabric_dolfinx.yarn_bending;
        0, the default: none, the law as published). Fine meshes need it under compression.
    """
    law: str = "non-orthogonal"
    form: str = "total"
    increment: str = "log"
    control: str = "force"
    angle_deg: float = 60.0
    load_N_per_m: Optional[float] = None
    displacement_m: Optional[float] = None
    checkpoints_deg: tuple = ()
    side_m: float = 0.2
    n: int = 10
    cell: str = "quadrilateral"
    embed: str = "plane"
    thickness_m: float = P.TABLE1_THICKNESS_M
    resin_modulus_Pa: float = 1.0e3
    shear_regularisation_N_per_m: float = 0.0
    steps: int = 10
    fixed_steps: bool = False
    ramp: str = "angle"
    max_cutbacks: int = 8
    quadrature_degree: Optional[int] = None
    degree: int = 1
    rtol_abs: float = 1e-10
    max_it: int = 50
    snes_options: tuple = ()
    linear_solver: str = "ldlt"
    yarn_bending_Nm: float = 0.0

    def replace(self, **changes) -> "ShearConfig":
        return dataclasses.replace(self, **changes)

    def validate(self) -> "ShearConfig":
        """ValueError naming the parameter and its allowed range; returns self."""
        def choice(name, v, allowed):
            if v not in allowed:
                raise ValueError(f"{name} must be one of {tuple(allowed)}, got {v!r}")

        def integer(name, v, lo):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise ValueError(f"{name} must be an integer in [{lo}, inf), got {v!r}")

        def number(name, v, lo, hi, lo_open=True, hi_open=True):
            ok = isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) \
                and math.isfinite(v) and (v > lo if lo_open else v >= lo) \
                and (v < hi if hi_open else v <= hi)
            if not ok:
                raise ValueError(f"{name} must be in {'(' if lo_open else '['}{lo}, {hi}"
                                 f"{')' if hi_open else ']'}, got {v!r}")
        choice("law", self.law, LAWS)
        choice("form", self.form, FORMS)
        choice("increment", self.increment, law.INCREMENTS)
        choice("control", self.control, CONTROLS)
        choice("ramp", self.ramp, RAMPS)
        choice("embed", self.embed, EMBEDS)
        choice("linear_solver", self.linear_solver, LINEAR_SOLVERS)
        if self.embed == "surface" and self.law != "non-orthogonal":
            raise ValueError("embed='surface' is for law='non-orthogonal' (the orthotropic "
                             "reference is a 2D material); use embed='plane'")
        number("angle_deg", self.angle_deg, *ANGLE_RANGE_DEG)
        meshing.load_module("square_sheet").validate(side_m=self.side_m, n=self.n, cell=self.cell)
        number("thickness_m", self.thickness_m, 0.0, math.inf)
        number("resin_modulus_Pa", self.resin_modulus_Pa, 0.0, math.inf, lo_open=False)
        number("shear_regularisation_N_per_m", self.shear_regularisation_N_per_m, 0.0, math.inf,
               lo_open=False)
        number("yarn_bending_Nm", self.yarn_bending_Nm, 0.0, math.inf, lo_open=False)
        if self.yarn_bending_Nm > 0.0 and self.law != "non-orthogonal":
            raise ValueError("yarn_bending_Nm is for law='non-orthogonal'; leave it 0 with "
                             f"law={self.law!r}")
        if self.load_N_per_m is not None:
            number("load_N_per_m", self.load_N_per_m, 0.0, math.inf)
            if self.control != "force":
                raise ValueError("load_N_per_m is for control='force'; use displacement_m")
        if self.displacement_m is not None:
            number("displacement_m", self.displacement_m, 0.0, self.side_m)
            if self.control != "displacement":
                raise ValueError("displacement_m is for control='displacement'; use load_N_per_m")
        for th in self.checkpoints_deg:
            number("checkpoints_deg (each)", th, self.angle_deg, 90.0)
        integer("steps", self.steps, 1)
        integer("max_cutbacks", self.max_cutbacks, 0)
        integer("max_it", self.max_it, 1)
        if self.quadrature_degree is not None:
            integer("quadrature_degree", self.quadrature_degree, 1)
        choice("degree", self.degree, (1, 2))
        number("rtol_abs", self.rtol_abs, 0.0, 1.0)
        opts = dict(self.snes_options)
        ls = str(opts.get("snes_linesearch_type", "basic"))
        if self.control == "displacement" and ls != "basic":
            raise ValueError("snes_linesearch_type must be 'basic' with control='displacement' "
                             f"(the bordered step assumes a full Newton step), got {ls!r}")
        if self.law == "orthotropic" and self.form != "total":
            raise ValueError("form applies to the non-orthogonal law only; leave it 'total' "
                             "with law='orthotropic'")
        return self

    def fabric(self) -> P.FabricParams:
        """Table 1 (Ẽb = 10 N) with this run's thickness, resin and regularisation."""
        return P.table1_shear(thickness_m=self.thickness_m, resin_modulus_Pa=self.resin_modulus_Pa,
                              shear_regularisation_N_per_m=self.shear_regularisation_N_per_m)

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["checkpoints_deg"] = list(self.checkpoints_deg)
        d["snes_options"] = {str(k): v for k, v in self.snes_options}
        return d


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
    ``out``: folder for ``<label>.xdmf`` (None: no files).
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
        sm = self.sheet = meshing.square_sheet(
            comm, side_m=L, n=cfg.n, cell=cfg.cell, gdim=3 if surface else None,
            ghost_mode=yarn_bending.ghost_mode(cfg.yarn_bending_Nm))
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
        self._fields()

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

    # ---------------------------------------------------------------------------- fields
    def _fields(self):
        """UFL observables of the law: two material directions, strains along them, angle."""
        mat, mesh = self.mat, self.mesh
        if isinstance(mat, FabricMaterial):
            d1, d2 = mat.warp(), mat.weft()
            strains = mat.yarn_strains()               # ε_α, ε_γ, ε_⊥
            self.strain_names = ("warp", "weft", "perp")
            angle = mat.yarn_angle_deg()
            line_angle = angle
        else:
            # the yarns of an orthotropic model are the material lines along the initial axes:
            # their log strains and angle are what compare with the non-orthogonal yarns
            d1, d2 = mat.axis_vectors()
            Q0 = self.Q @ rotation(self.params.axis_angle_deg)            # initial axes, solve frame
            e1, e2 = (ufl.as_vector(Q0[:, i].tolist()) for i in range(2))
            kin = law.Kinematics(mat.F, e1, e2)
            strains = ufl.as_vector([kin.eps[0], kin.eps[1]])
            self.strain_names = ("line1", "line2")
            line_angle = kin.yarn_angle_deg()
            cos = ufl.dot(d1, d2) / (law.norm(d1) * law.norm(d2))
            angle = ufl.acos(ufl.max_value(ufl.min_value(cos, 1.0), -1.0)) * (180.0 / math.pi)
        self.ufl_fields = {"dir1": d1, "dir2": d2, "strains": strains, "angle": angle,
                           "line_angle": line_angle}
        q = mat.qmap
        quads = [("angle", angle), ("strains", strains), ("line_angle", line_angle)]
        if not isinstance(mat, FabricMaterial):
            quads.append(("axis_strain", ufl.as_vector([mat.axis_strain[0], mat.axis_strain[1]])))
        self._q = {k: (q.compile(e), q.function(tuple(e.ufl_shape), k)) for k, e in quads}
        self._angle_int = compat.form(angle * mat.dx)
        self._area = self.comm.allreduce(dolfinx.fem.assemble_scalar(
            compat.form(1.0 * ufl.dx(domain=mesh))), op=MPI.SUM)
        # cells around the centre of the sheet (paper frame): within 0.75 h in x and y
        ncell = compat.num_owned_cells(mesh)
        mid = dolfinx.mesh.compute_midpoints(mesh, 2, np.arange(ncell, dtype=np.int32))[:, :2] @ self.Q
        h = self.L / self.cfg.n
        self._centre_cells = np.all(np.abs(mid - 0.5 * self.L) < 0.75 * h, axis=1)
        # projections for XDMF and plots
        self.dg0s = post.Projector(mesh, "DG0", dx=mat.dx)
        self.dg0v = post.Projector(mesh, "DG0", (self.gdim,), dx=mat.dx)
        self.dg0n = post.Projector(mesh, "DG0", (len(self.strain_names),), dx=mat.dx)
        self._proj = {"dir1": (self.dg0v, d1 / law.norm(d1)), "dir2": (self.dg0v, d2 / law.norm(d2)),
                      "strains": (self.dg0n, strains), "angle": (self.dg0s, angle)}
        names = {"dir1": "direction1" if not isinstance(mat, FabricMaterial) else "warp_direction",
                 "dir2": "direction2" if not isinstance(mat, FabricMaterial) else "weft_direction",
                 "strains": "strains_along_directions", "angle": "angle_deg"}
        if isinstance(mat, FabricMaterial):
            names["angle"] = "yarn_angle_deg"
            names["strains"] = "yarn_strains"
        self._pf = {k: dolfinx.fem.Function(pr.V, name=names[k]) for k, (pr, _) in self._proj.items()}
        self._out_fields = {k: dolfinx.fem.Function(pr.V, name=names[k])
                            for k, (pr, _) in self._proj.items()}
        # output and plots on the vertices (P1): u itself for P1, its interpolation for P2
        self.V1 = (self.V if self.cfg.degree == 1
                   else compat.functionspace(mesh, "Lagrange", 1, (self.gdim,)))
        self._u1 = self.u if self.cfg.degree == 1 else dolfinx.fem.Function(self.V1)
        self._u_out = dolfinx.fem.Function(self.V1, name="displacement_m")

    def _quad(self, key):
        compiled, f = self._q[key]
        self.mat.qmap.evaluate(compiled, f)
        return self.mat.qmap.values(f)

    def _to_paper(self, vec_values):
        """Rows of computational-frame vectors (2 or 3 components; z is not turned) -> paper frame."""
        out = np.array(vec_values, dtype=float)
        out[:, :2] = out[:, :2] @ self.Q
        return out

    def nodal(self, boundary_only=False):
        """(X, u) of all nodes in the paper frame [m], gathered to every rank, sorted by X."""
        n = self.V.dofmap.index_map.size_local
        X = self.V.tabulate_dof_coordinates()[:n, :2] @ self.Q
        U = self.u.x.array.reshape(-1, self.gdim)[:n, :2] @ self.Q
        if boundary_only:
            tol = 1e-8 * self.L
            keep = np.any((np.abs(X) < tol) | (np.abs(X - self.L) < tol), axis=1)
            X, U = X[keep], U[keep]
        Xs = np.concatenate(self.comm.allgather(X))
        Us = np.concatenate(self.comm.allgather(U))
        key = np.round(Xs / self.L, 9)                 # gmsh leaves ~1e-18 m of noise
        order = np.lexsort((key[:, 1], key[:, 0]))
        return Xs[order], Us[order]

    def observe(self) -> dict:
        """Diagnostics of the current state (collective; the same dict on every rank)."""
        comm, L = self.comm, self.L
        ang = self._quad("angle").reshape(compat.num_owned_cells(self.mesh), -1)
        eps = self._quad("strains")
        lang = self._quad("line_angle")
        inf = float("inf")
        amin = comm.allreduce(float(ang.min(initial=inf)), op=MPI.MIN)
        amax = comm.allreduce(float(ang.max(initial=-inf)), op=MPI.MAX)
        amean = comm.allreduce(dolfinx.fem.assemble_scalar(self._angle_int), op=MPI.SUM) / self._area
        csum = comm.allreduce(float(ang[self._centre_cells].sum()), op=MPI.SUM)
        ccount = comm.allreduce(int(ang[self._centre_cells].size), op=MPI.SUM)
        emax = {nm: comm.allreduce(float(np.abs(eps[:, i]).max(initial=0.0)), op=MPI.MAX)
                for i, nm in enumerate(self.strain_names)}
        X, U = self.nodal(boundary_only=True)
        x = X + U
        tol = 1e-8 * L
        edges = {}
        for name, k, val in (("left", 0, 0.0), ("right", 0, L), ("bottom", 1, 0.0), ("top", 1, L)):
            sel = np.abs(X[:, k] - val) < tol
            order = np.argsort(X[sel, 1 - k])
            pts = x[sel][order]
            length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
            chord = pts[-1] - pts[0]
            nrm = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
            dev = float(np.abs((pts - pts[0]) @ nrm).max())
            edges[name] = {"relative_length_change": length / L - 1.0,
                           "max_deviation_from_straight_rel_side": dev / L}
        corners = {}
        for name, c in (("lower_left", (0, 0)), ("lower_right", (L, 0)),
                        ("upper_right", (L, L)), ("upper_left", (0, L))):
            i = int(np.argmin(np.linalg.norm(X - np.array(c), axis=1)))
            corners[name] = U[i].tolist()
        rec = {"load_N_per_m": float(self.p.value),
               "conjugate_displacement_m": float(self.conjugate_displacement()),
               "centre_yarn_angle_deg": csum / max(ccount, 1),
               "yarn_angle_deg": {"min": amin, "mean": amean, "max": amax},
               "max_abs_strain": emax,
               "edges": edges, "corner_displacements_m": corners}
        if not isinstance(self.mat, FabricMaterial):
            # yarn_angle_deg above is the angle of the axes (90° by construction); the lines
            # along the initial axes shear: their angle is material_line_angle_deg
            rec["material_line_angle_deg"] = {
                "min": comm.allreduce(float(lang.min(initial=inf)), op=MPI.MIN),
                "max": comm.allreduce(float(lang.max(initial=-inf)), op=MPI.MAX)}
            ax = self._quad("axis_strain")
            rec["max_abs_axis_strain"] = [comm.allreduce(float(np.abs(ax[:, i]).max(initial=0.0)),
                                                         op=MPI.MAX) for i in range(2)]
        if self._constraint_dofs is not None:
            rec["constraint_reaction_N"] = self.constraint_reaction()
        return rec

    def constraint_reaction(self) -> float:
        """Force [N] the extra rigid-rotation constraint carries (residual at its dof)."""
        b = dolfinx.fem.petsc.assemble_vector(self._residual_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        nown = self.V.dofmap.index_map.size_local * self.V.dofmap.index_map_bs
        dofs = self._constraint_dofs[self._constraint_dofs < nown]
        with b.localForm() as bl:
            r = float(np.sum(bl.array_r[dofs]))
        b.destroy()
        return self.comm.allreduce(r, op=MPI.SUM)

    # ----------------------------------------------------------------------------- output
    def _project(self):
        for k, (pr, expr) in self._proj.items():
            pr(expr, out=self._pf[k])
            src, dst = self._pf[k].x.array, self._out_fields[k].x.array
            if k in ("dir1", "dir2"):
                dst[:] = self._to_paper(src.reshape(-1, self.gdim)).ravel()
            else:
                dst[:] = src
        if self._u1 is not self.u:
            self._u1.interpolate(self.u)
        self._u_out.x.array[:] = self._to_paper(self._u1.x.array.reshape(-1, self.gdim)).ravel()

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
        self._project()
        if self._xdmf is not None:
            self._xdmf.write_function(self._u_out, t)
            for f in self._out_fields.values():
                self._xdmf.write_function(f, t)

    def _gather_plot_data(self):
        """Deformed cell polygons, centroids and DG0 fields of the owned cells -> rank 0."""
        self._project()
        ncell = compat.num_owned_cells(self.mesh)
        V1 = self.V1
        dofs = compat.cell_dofs(V1)[:ncell]
        if dofs.shape[1] == 4:
            dofs = dofs[:, [0, 1, 3, 2]]                    # tensor-product order -> polygon
        n_all = V1.dofmap.index_map.size_local + V1.dofmap.index_map.num_ghosts
        X = V1.tabulate_dof_coordinates()[:n_all, :2] @ self.Q
        U = self._u1.x.array.reshape(-1, self.gdim)[:n_all, :2] @ self.Q
        poly_ref, poly = X[dofs], (X + U)[dofs]
        cd = compat.cell_dofs(self.dg0s.V)[:ncell, 0]
        data = {"ref": poly_ref, "def": poly,
                "dir1": self._out_fields["dir1"].x.array.reshape(-1, self.gdim)[cd, :2],
                "dir2": self._out_fields["dir2"].x.array.reshape(-1, self.gdim)[cd, :2],
                "strains": self._out_fields["strains"].x.array.reshape(-1, len(self.strain_names))[cd],
                "angle": self._out_fields["angle"].x.array[cd]}
        parts = self.comm.gather(data, root=0)
        if self.comm.rank != 0:
            return None
        out = {k: np.concatenate([p[k] for p in parts]) for k in data}
        out.update(label=self.label, law=self.cfg.law, strain_names=self.strain_names, L=self.L)
        return out

    # ----------------------------------------------------------------------------- solve
    def solve(self):
        """Run the load path; returns ``steps``. On SolverFailure the last good state stays in
        u (and in the XDMF file), ``failure`` describes it, and the exception is re-raised."""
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

        t, dt = 0.0, dt0
        log = None if self.log is None else (lambda msg: self.log(f"[{self.label}] {msg}"))
        try:
            for mark in t_marks:
                hist = solve_load_path(self.problem, self.set_load, mark, dt, t0=t,
                                       dt_min=1e-4 * dt0, dt_max=dt_max, grow=grow,
                                       max_cutbacks=cfg.max_cutbacks, on_commit=on_commit,
                                       on_revert=on_revert, monitor=monitor, log=log,
                                       quiet=log is None)
                t = mark
                if hist and not cfg.fixed_steps:      # the last step may have been clipped
                    dt = min(dt_max, max(max(h["dt"] for h in hist[-2:]), 1e-3 * dt0))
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
            self.plot_data = self._gather_plot_data()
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


# ------------------------------------------------------------------------------ CLI glue
def add_common_arguments(p):
    p.add_argument("--law", choices=LAWS, default="non-orthogonal",
                   help="the law of the main run (default non-orthogonal)")
    p.add_argument("--compare", dest="compare", action="store_true", default=True,
                   help="also run the orthotropic reference, displacement-controlled to the main "
                        "run's final conjugate displacement (default on)")
    p.add_argument("--no-compare", dest="compare", action="store_false")
    p.add_argument("--form", choices=FORMS, default="total", help="non-orthogonal form")
    p.add_argument("--increment", choices=law.INCREMENTS, default="log",
                   help="strain increment of the incremental form (log exact, linear first order)")
    p.add_argument("--control", choices=CONTROLS, default="force")
    p.add_argument("--angle-deg", type=float, default=60.0,
                   help="trellis yarn angle at the end of the load path (default 60)")
    p.add_argument("--load-N-per-m", type=float, default=None,
                   help="final edge traction [N/m] (force control; default: trellis load at --angle-deg)")
    p.add_argument("--displacement-m", type=float, default=None,
                   help="final conjugate displacement [m] (displacement control)")
    p.add_argument("--checkpoints-deg", type=float, nargs="*", default=[80.0, 70.0],
                   help="trellis angles where a step must end (default 80 70)")
    p.add_argument("--side-m", type=float, default=0.2, help="sheet side [m] (our choice 0.2)")
    p.add_argument("--n", type=int, default=5,
                   help="elements per side, default 5 (the cheapest meeting the goal in the study: "
                        "the homogeneous trellis needs no more; the paper used 10)")
    p.add_argument("--cell", choices=["quadrilateral", "triangle"], default="quadrilateral")
    p.add_argument("--degree", type=int, default=1, help="Lagrange degree of u, 1 or 2 (default 1)")
    p.add_argument("--embed", choices=EMBEDS, default="plane",
                   help="plane: 2D mesh (gdim 2, the default: the scene is in-plane); surface: the "
                        "same sheet as a surface mesh in 3D (gdim 3, the law's surface form, u_z "
                        "held at 0; the orthotropic comparison stays 2D)")
    p.add_argument("--thickness-m", type=float, default=P.TABLE1_THICKNESS_M,
                   help="composite thickness c [m] (default params.TABLE1_THICKNESS_M)")
    p.add_argument("--resin-modulus-Pa", type=float, default=1.0e3, help="E_M [Pa] (Table 1: 1e3)")
    p.add_argument("--shear-regularisation-N-per-m", type=float, default=0.0,
                   help="G_reg [N/m] of the law (needed only for a dry fabric, E_M = 0)")
    p.add_argument("--steps", type=int, default=10, help="initial number of load steps")
    p.add_argument("--fixed-steps", action="store_true", help="keep the step size (no growth)")
    p.add_argument("--ramp", choices=RAMPS, default="angle",
                   help="angle: steps even in the trellis angle (default, the remedy of the soft "
                        "start); linear: load proportional to the load parameter")
    p.add_argument("--max-cutbacks", type=int, default=8,
                   help="consecutive cutbacks before giving up (default 8)")
    p.add_argument("--max-it", type=int, default=50, help="Newton iterations per attempt (default 50)")
    p.add_argument("--quadrature-degree", type=int, default=None,
                   help="default: 2x2 Gauss on quads, 1 point on triangles")
    p.add_argument("--yarn-bending-Nm", type=float, default=0.0,
                   help="in-plane yarn bending rigidity B [N·m] (default 0: none, the law as "
                        "published; 0.1 lets fine meshes pass where compressed yarns buckle, "
                        "see docs/shear.md; costs ~4x per solve)")
    add_linear_solver_argument(p)
    p.add_argument("--snes-option", nargs=2, action="append", default=[], metavar=("KEY", "VALUE"),
                   help="PETSc SNES option without prefix, e.g. --snes-option snes_monitor ''")


def config_from_args(args) -> ShearConfig:
    return ShearConfig(law=args.law, form=args.form, increment=args.increment,
                       control=args.control, angle_deg=args.angle_deg,
                       load_N_per_m=args.load_N_per_m, displacement_m=args.displacement_m,
                       checkpoints_deg=tuple(c for c in args.checkpoints_deg if c > args.angle_deg),
                       side_m=args.side_m, n=args.n, cell=args.cell, embed=args.embed,
                       thickness_m=args.thickness_m,
                       resin_modulus_Pa=args.resin_modulus_Pa,
                       shear_regularisation_N_per_m=args.shear_regularisation_N_per_m,
                       steps=args.steps, fixed_steps=args.fixed_steps, ramp=args.ramp,
                       max_cutbacks=args.max_cutbacks, max_it=args.max_it,
                       quadrature_degree=args.quadrature_degree, degree=args.degree,
                       linear_solver=args.linear_solver, yarn_bending_Nm=args.yarn_bending_Nm,
                       snes_options=tuple((k, None if v == "" else v) for k, v in args.snes_option))


def run_scene(geometry: ShearGeometry, args, out, log) -> dict:
    """The CLI ``run`` of a shear scene: main run (+ orthotropic comparison), files, results."""
    cfg = config_from_args(args).validate()
    out = Path(out)
    t0 = time.perf_counter()
    runs, result = [], {"scene": geometry.name, "description": geometry.description}
    main = ShearRun(geometry, cfg, MPI.COMM_WORLD, out=out, log=log)
    runs.append(main)
    try:
        main.solve()
    except SolverFailure:
        result.update(runs=[main.summary()], failure=main.failure)
        post.write_json(out / "results.json", {**result, **post.metadata(main.comm)}, main.comm)
        log(f"{geometry.name}: {main.failure['message']}; last good state in "
            f"{main.failure['last_good_state_file']} and {out / 'results.json'}")
        raise
    if args.compare and cfg.law == "non-orthogonal":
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


# ----------------------------------------------------------------------------------- plots
def _outline(ax, L):
    ax.plot([0, L, L, 0, 0], [0, 0, L, L, 0], "k--", lw=1.0, label="undeformed")


def _mesh(ax, polys, **kw):
    from matplotlib.collections import PolyCollection
    ax.add_collection(PolyCollection(polys, **kw))


def _frame(ax, data, title):
    pts = np.concatenate([data["def"].reshape(-1, 2), data["ref"].reshape(-1, 2)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=9)


def _title(run):
    s = run.steps[-1]
    lawtxt = run.cfg.law if run.cfg.law == "orthotropic" else f"non-orthogonal ({run.cfg.form})"
    return (f"{lawtxt}, {run.cfg.control} control\np = {s['load_N_per_m']:.4g} N/m, "
            f"Δ = {s['conjugate_displacement_m'] * 1e3:.4g} mm")


def plot_all(geometry, runs, out) -> list:
    """Fig. 6, Figs. 9b/10b and Fig. 11 analogues, and the load–angle curve (rank 0)."""
    plt = post.plt()
    data = [r.plot_data for r in runs if r.plot_data is not None]
    tag = geometry.name.replace("-", "_")
    files = []
    # Fig. 6: deformed shapes side by side on the undeformed outline
    fig, axs = plt.subplots(1, len(data), figsize=(4.6 * len(data), 4.4), squeeze=False)
    for ax, d, r in zip(axs[0], data, runs):
        _mesh(ax, d["def"], facecolors="#cfe3f5", edgecolors="#1f4e79", linewidths=0.6)
        _outline(ax, d["L"])
        _frame(ax, d, _title(r))
        ax.legend(loc="lower right", fontsize=7)
    fig.suptitle(f"{geometry.name}: deformed shapes (Fig. 6 analogue)", fontsize=10)
    fig.tight_layout()
    files.append(f"{tag}_shapes.png")
    fig.savefig(Path(out) / files[-1], dpi=110)
    plt.close(fig)
    # Figs. 9b/10b: deformed mesh with the two material directions as arrows
    fig, axs = plt.subplots(1, len(data), figsize=(4.6 * len(data), 4.6), squeeze=False)
    for ax, d, r in zip(axs[0], data, runs):
        _mesh(ax, d["def"], facecolors="none", edgecolors="0.6", linewidths=0.5)
        c = d["def"].mean(axis=1)
        h = d["L"] / r.cfg.n * 0.8
        names = ("warp", "weft") if d["law"] != "orthotropic" else ("axis 1", "axis 2")
        ax.quiver(c[:, 0], c[:, 1], d["dir1"][:, 0] * h, d["dir1"][:, 1] * h, color="tab:red",
                  angles="xy", scale_units="xy", scale=1, width=0.006, label=names[0])
        ax.quiver(c[:, 0], c[:, 1], d["dir2"][:, 0] * h, d["dir2"][:, 1] * h, color="tab:blue",
                  angles="xy", scale_units="xy", scale=1, width=0.006, label=names[1])
        _frame(ax, d, _title(r) + f"\nangle between directions {d['angle'].min():.1f}–"
                                  f"{d['angle'].max():.1f}°")
        ax.legend(loc="lower right", fontsize=7)
    fig.suptitle(f"{geometry.name}: material directions (Figs. 9b/10b analogue)", fontsize=10)
    fig.tight_layout()
    files.append(f"{tag}_directions.png")
    fig.savefig(Path(out) / files[-1], dpi=110)
    plt.close(fig)
    # Fig. 11: strains along both directions as colour maps
    from matplotlib.collections import PolyCollection
    fig, axs = plt.subplots(len(data), 2, figsize=(9.2, 4.2 * len(data)), squeeze=False)
    vmax = max(max(float(np.abs(d["strains"][:, :2]).max()) for d in data), 1e-12)
    for row, (d, r) in enumerate(zip(data, runs)):
        for col in range(2):
            ax = axs[row][col]
            vals = d["strains"][:, col]
            pc = PolyCollection(d["def"], array=vals, cmap="coolwarm", edgecolors="0.4",
                                linewidths=0.3)
            pc.set_clim(-vmax, vmax)                  # one scale for all panels
            ax.add_collection(pc)
            fig.colorbar(pc, ax=ax, shrink=0.8, label="strain [-]")
            nm = ("warp", "weft")[col] if d["law"] != "orthotropic" else f"line along axis {col + 1}"
            kind = "log yarn strain" if d["law"] != "orthotropic" else "log strain"
            _frame(ax, d, f"{r.label}: {kind}, {nm}\ncell values in "
                          f"[{vals.min():.3g}, {vals.max():.3g}]")
    fig.suptitle(f"{geometry.name}: strains along the yarns (Fig. 11 analogue; one colour scale)",
                 fontsize=10)
    fig.tight_layout()
    files.append(f"{tag}_strains.png")
    fig.savefig(Path(out) / files[-1], dpi=110)
    plt.close(fig)
    # load vs centre yarn angle, FE and trellis closed form
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    th = np.linspace(min(r.theta_end for r in runs) - 2.0, 90.0, 200)
    fab = runs[0]._fab_ref
    ax.plot(th, trellis_load(fab, th, geometry.m, geometry.kappa), "k-", label="trellis closed form")
    for r in runs:
        if r.cfg.law != "non-orthogonal":
            continue
        ax.plot([s["centre_yarn_angle_deg"] for s in r.steps], [s["load_N_per_m"] for s in r.steps],
                "o", label=f"FE, {r.label}")
    ax.invert_xaxis()
    ax.set_xlabel("centre yarn angle [deg]")
    ax.set_ylabel("edge traction p [N/m]")
    ax.set_title(f"{geometry.name}: load vs yarn angle", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    files.append(f"{tag}_load_angle.png")
    fig.savefig(Path(out) / files[-1], dpi=110)
    plt.close(fig)
    return files


# ------------------------------------------------------------------- speed/accuracy study
#: error = |FE centre yarn angle − closed-form trellis angle of the applied load| [deg]
STUDY = {
    "goal": 0.5,
    "error": "|centre yarn angle − closed-form trellis angle at the final load| [deg]",
    "quick": [{"no_compare": True, "steps": 10},
              {"no_compare": True, "law": "orthotropic", "max_cutbacks": 3}],
    "full": ([{"no_compare": True, "n": n, "cell": c, "form": f, "steps": s}
              for n in (5, 10, 20, 40) for c in ("quadrilateral", "triangle")
              for f in ("total", "incremental", "single-frame") for s in (5, 10, 40)]
             + [{"no_compare": True, "quadrature_degree": 1},
                {"no_compare": True, "form": "incremental", "increment": "linear", "steps": 10},
                {"no_compare": True, "law": "orthotropic", "max_cutbacks": 3},
                {"no_compare": True, "control": "displacement"}]
             + [{"no_compare": True, "n": n, "cell": c, "degree": 2}          # P2 / Q2
                for n in (5, 10) for c in ("quadrilateral", "triangle")]
             + [{"no_compare": True, "n": n, "cell": c, "embed": "surface"}   # 2D vs surface in 3D
                for n in (5, 10, 20) for c in ("quadrilateral", "triangle")]),
    #: the scenes are in-plane: 2D is all they need (the surface form is shown for its cost)
    "never_default": [{"embed": "surface"}],
}


def study_metrics(res: dict):
    """(error [deg], status) of one shear run for the study."""
    run = res["runs"][0]
    if res.get("failure") or not run["steps"]:
        return None, "diverged"
    last = run["steps"][-1]
    if last.get("centre_yarn_angle_deg") is None:
        return None, "error"
    return abs(last["centre_yarn_angle_deg"] - last["trellis_angle_deg"]), "ok"
