"""The uniaxial stretch: implicit (SNES, displacement control) or explicit (dynamic relaxation)."""
from __future__ import annotations

import math
import time

import numpy as np
import ufl
import dolfinx

from ... import compat, interrupts, meshes, params as P, post
from ...bcs import ReactionForce, facet_dofs, fix_component, hold_out_of_plane, point_dofs
from ...material import FabricMaterial
from ...solvers import SNESProblem, SolverFailure, solve_load_path, symmetric_solve
from .config import StretchConfig
from .measures import closed_form_force
from .plots import plot_force


def run(cfg: StretchConfig, out, log) -> dict:
    """Left edge held in x, lower-left corner in y, right edge displaced to the stretch λ."""
    if cfg.solver == "explicit":
        return _run_explicit(cfg, out, log)
    t_start = time.perf_counter()
    surface = cfg.embed == "surface"
    sm = meshes.square_sheet(side_m=cfg.side_m, n=cfg.n, cell=cfg.cell, gdim=3 if surface else None)
    mesh, ft, tags = sm.mesh, sm.facet_tags, sm.tags
    L = cfg.side_m
    fab = P.table1_shear()
    gdim = mesh.geometry.dim
    V = compat.functionspace(mesh, "Lagrange", 1, (gdim,))
    u = dolfinx.fem.Function(V, name="displacement_m")
    mat = FabricMaterial(mesh, fab, u, form=cfg.form)
    v = ufl.TestFunction(V)
    R = mat.internal_work(v)

    bc_left, _ = fix_component(V, facet_dofs(V, ft, tags["left"], 0), 0)
    bc_right, pull = fix_component(V, facet_dofs(V, ft, tags["right"], 0), 0)
    bc_corner, _ = fix_component(V, point_dofs(V, (0.0, 0.0), 1), 1)
    bcs = [bc_left, bc_right, bc_corner]
    if surface:
        bcs.append(hold_out_of_plane(V))
    problem = SNESProblem(R, u, bcs, mat.tangent(R), force_scale_N=fab.warp_rigidity_N,
                          symmetric=symmetric_solve(cfg.linear_solver, mat))
    force = ReactionForce(mat, V, ft, tags["right"], 0)
    steps = []

    def set_load(t):
        pull.value = t * (cfg.stretch - 1.0) * L

    def monitor(rec):
        lam = 1.0 + rec["t"] * (cfg.stretch - 1.0)
        steps.append({"step": rec["step"], "stretch": lam, "edge_force_N": force(),
                      "closed_form_N": closed_form_force(fab, lam, L),
                      "iterations": rec["iterations"], "wall_time_s": rec["wall_time_s"]})

    config = {**cfg.as_dict(), "quadrature_degree": mat.qmap.degree, "gdim": gdim,
              "element": "P1/Q1 vector Lagrange", "params": fab.as_dict(),
              "linear_solver_used": problem.linear_solver}
    try:
        history = solve_load_path(problem, set_load, 1.0, 1.0 / cfg.steps,
                                  on_commit=lambda t: mat.commit(), monitor=monitor, log=log)
    except (SolverFailure, interrupts.Interrupted) as exc:
        _write_fields(mat, out)                    # u: the last converged state
        exc.results = {"config": config, "steps": steps}
        raise
    _write_fields(mat, out)

    final = steps[-1]
    rel_err = abs(final["edge_force_N"] - final["closed_form_N"]) / final["closed_form_N"]
    if mesh.comm.rank == 0:
        plot_force(steps, fab, cfg, out / "force_stretch.png")
    return {"config": config,
            "steps": steps,
            "final": {"edge_force_N": final["edge_force_N"], "closed_form_N": final["closed_form_N"],
                      "relative_error": rel_err},
            "newton_iterations_total": sum(h["iterations"] for h in history),
            "wall_time_s": time.perf_counter() - t_start,
            "files": ["results.json", "force_stretch.png", "fields.xdmf"]}


def _write_fields(mat, out):
    """u, the yarn angle and strains (DG0) of the current state to out/fields.xdmf (ParaView)."""
    mesh = mat.mesh
    dg0 = post.Projector(mesh, "DG0", dx=mat.dx)
    angle = dg0(mat.yarn_angle_deg(), name="yarn_angle_deg")
    dg0v = post.Projector(mesh, "DG0", (3,), dx=mat.dx)
    strains = dg0v(mat.yarn_strains(), name="yarn_strains")
    with compat.xdmf_file(mesh.comm, out / "fields.xdmf") as xf:
        xf.write_mesh(mesh)
        xf.write_function(mat.u)
        xf.write_function(angle)
        xf.write_function(strains)


def _run_explicit(cfg: StretchConfig, out, log) -> dict:
    """Dynamic relaxation: the sheet (a surface in 3D, u_z held) under the closed-form edge force
    F(λ) on the right edge, ramped (C¹) over 5 periods T1 = 4L/c of the lowest mode and held
    for 15 more, with mass-proportional damping c = 2π/T1; the measured stretch λ_FE = 1 + ū_x/L
    gives the error |F − F(λ_FE)|/F. Areal density: Table 2's (only the time scale depends on it)."""
    from ...solvers.explicit import ExplicitDynamics, ExplicitInstability
    t_start = time.perf_counter()
    L = cfg.side_m
    sm = meshes.square_sheet(side_m=L, n=cfg.n, cell="triangle", gdim=3)
    mesh, ft, tags = sm.mesh, sm.facet_tags, sm.tags
    fab = P.table1_shear()
    V = compat.functionspace(mesh, "Lagrange", 1, (3,))
    u = dolfinx.fem.Function(V, name="displacement_m")
    mat = FabricMaterial(mesh, fab, u, form=cfg.form)
    v = ufl.TestFunction(V)
    F_target = closed_form_force(fab, cfg.stretch, L)
    load = dolfinx.fem.Constant(mesh, compat.scalar_type()(0.0))       # edge traction [N/m]
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=ft)
    f_int = mat.internal_work(v) - load * v[0] * ds(tags["right"])
    all_z = np.arange(V.dofmap.index_map.size_local + V.dofmap.index_map.num_ghosts)
    corner = point_dofs(V, (0.0, 0.0), 1) // 3                  # sub-space dofs -> nodes
    fixed = [(facet_dofs(V, ft, tags["left"]), 0), (corner, 1), (all_z, 2)]
    rho = P.TABLE2_AREAL_DENSITY_KG_PER_M2
    c_wave = math.sqrt(fab.warp_rigidity_N / abs(fab.weft0_m[1]) / rho)
    T1 = 4.0 * L / c_wave
    v_ref = 10.0 * L * (cfg.stretch - 1.0) / (5.0 * T1)
    # the stored-state forms are committed by the solver once per step
    ex = ExplicitDynamics(u, f_int, areal_density_kg_per_m2=rho,
                          state=None if cfg.form == "total" else mat,
                          cell_stiffness=mat.membrane_stiffness(), damping_per_s=2 * math.pi / T1,
                          gravity_m_per_s2=(0.0, 0.0, 0.0), fixed=fixed, reference_speed_m_per_s=v_ref)
    chunks = 400
    try:
        for k in range(1, chunks + 1):
            t = 20.0 * T1 * k / chunks
            s_ = min(t / (5.0 * T1), 1.0)
            load.value = F_target / L * (3 * s_ ** 2 - 2 * s_ ** 3)
            ex.run(t)
    except (ExplicitInstability, interrupts.Interrupted) as exc:
        with compat.xdmf_file(mesh.comm, out / "fields.xdmf") as xf:    # the state reached
            xf.write_mesh(mesh)
            xf.write_function(u, ex.t)
        exc.results = {"config": cfg.as_dict(), "steps_total": ex.step_count, "t_s": ex.t}
        raise
    right = facet_dofs(V, ft, tags["right"], 0)                  # x dofs of the right edge
    n_own = V.dofmap.index_map.size_local
    ux = u.x.array[right[right < 3 * n_own]]                      # owned ones
    tot = mesh.comm.allreduce(np.array([ux.sum(), ux.size], dtype=float))
    lam = 1.0 + tot[0] / tot[1] / L
    err = abs(F_target - closed_form_force(fab, lam, L)) / F_target
    K = ex.history[-1].kinetic if ex.history else float("nan")
    with compat.xdmf_file(mesh.comm, out / "fields.xdmf") as xf:   # for ParaView
        xf.write_mesh(mesh)
        xf.write_function(u)
    if log is not None:
        log(f"explicit: {ex.step_count} steps, dt = {ex.dt:.3g} s, stretch {lam:.10f}, error {err:.3g}")
    return {"config": {**cfg.as_dict(), "embed": "surface", "gdim": 3,
                       "areal_density_kg_per_m2": rho, "period_s": T1, "damping_per_s": 2 * math.pi / T1,
                       "element": "P1 vector Lagrange", "params": fab.as_dict()},
            "final": {"edge_force_N": F_target, "closed_form_N": closed_form_force(fab, lam, L),
                      "stretch": lam, "relative_error": err, "kinetic_energy_J": K},
            "steps_total": ex.step_count, "dt_s": ex.dt,
            "wall_time_s": time.perf_counter() - t_start, "files": ["results.json", "fields.xdmf"]}
