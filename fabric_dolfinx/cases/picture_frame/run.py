"""The picture-frame test: the frame's trellis imposed on the clamped edges, the fabric inside
solved (SNES), the frame force from the internal virtual work, steps even in the shear angle."""
from __future__ import annotations

import math
import time

import numpy as np
import ufl
import dolfinx
from mpi4py import MPI

from ... import compat, interrupts, meshes
from ...material import FabricMaterial
from ...solvers import SNESProblem, SolverFailure, solve_load_path, symmetric_solve
from .config import FrameConfig
from .measures import (closed_form_shear_force, diagonal_growth_m, diagonal_rate, frame_force_N,
                       trellis_F, trellis_dF)
from .plots import plot_force


def run(cfg: FrameConfig, out, log) -> dict:
    t0 = time.perf_counter()
    comm = MPI.COMM_WORLD
    fab = cfg.fabric()
    L = cfg.side_m
    sm = meshes.square_sheet(comm, side_m=L, n=cfg.n, cell=cfg.cell)
    mesh = sm.mesh
    V = compat.functionspace(mesh, "Lagrange", 1, (2,))
    u = dolfinx.fem.Function(V, name="displacement_m")
    a0 = (float(np.linalg.norm(fab.warp0_m)), 0.0)             # warp along the arm on x
    b0 = (0.0, float(np.linalg.norm(fab.weft0_m)))             # weft along the arm on y
    mat = FabricMaterial(mesh, fab, u, warp0=a0, weft0=b0, form=cfg.form)
    R = mat.internal_work(ufl.TestFunction(V))
    # the clamped edges follow the frame: u = (F(γ) − I)·X on the whole boundary
    g = dolfinx.fem.Function(V)
    fdim = mesh.topology.dim - 1
    mesh.topology.create_connectivity(fdim, mesh.topology.dim)
    facets = dolfinx.mesh.exterior_facet_indices(mesh.topology)
    bc = dolfinx.fem.dirichletbc(g, dolfinx.fem.locate_dofs_topological(V, fdim, facets))
    problem = SNESProblem(R, u, [bc], mat.tangent(R), force_scale_N=fab.warp_rigidity_N,
                          symmetric=symmetric_solve(cfg.linear_solver, mat))
    dFdg = dolfinx.fem.Constant(mesh, np.zeros((2, 2), dtype=compat.scalar_type()))
    power = compat.form(ufl.inner(mat.piola, dFdg) * mat.dx)     # ∫ P : dF/dγ dA [N·m/rad]
    gamma_end = math.radians(cfg.shear_angle_deg)

    def homogeneous(gamma):
        G = trellis_F(gamma) - np.eye(2)
        return lambda x: G @ x[:2]

    def set_load(t):
        gamma = t * gamma_end
        g.interpolate(homogeneous(gamma))
        u.interpolate(homogeneous(gamma))                  # the predictor: the frame's trellis

    steps = []

    def monitor(rec):
        gamma = rec["t"] * gamma_end
        dFdg.value[:] = trellis_dF(gamma)
        work = comm.allreduce(dolfinx.fem.assemble_scalar(power), op=MPI.SUM)
        force = work / float(diagonal_rate(gamma, L))
        steps.append({"step": rec["step"], "shear_angle_deg": math.degrees(gamma),
                      "diagonal_growth_m": float(diagonal_growth_m(gamma, L)),
                      "frame_force_N": force,
                      "shear_force_N_per_m": force / (2.0 * L * math.cos(0.25 * math.pi - 0.5 * gamma)),
                      "iterations": rec["iterations"]})
        log(f"γ = {math.degrees(gamma):6.2f}°: frame force {force:.5g} N")

    config = {**cfg.as_dict(), "params": fab.as_dict(), "num_cells": comm.allreduce(
        compat.num_owned_cells(mesh), op=MPI.SUM), "linear_solver_used": problem.linear_solver}
    xf = compat.xdmf_file(comm, out / "fields.xdmf")
    xf.write_mesh(mesh)
    try:
        solve_load_path(problem, set_load, 1.0, 1.0 / cfg.steps, dt_max=1.0 / cfg.steps,
                        on_commit=lambda t: mat.commit(), monitor=monitor, log=None, quiet=True)
    except (SolverFailure, interrupts.Interrupted) as exc:
        exc.results = {"config": config, "steps": steps}
        raise
    finally:
        xf.write_function(u, steps[-1]["shear_angle_deg"] if steps else 0.0)
        xf.close()
    gam = np.radians(np.linspace(0.0, cfg.shear_angle_deg, 200))
    fsh = closed_form_shear_force(fab, gam)
    closed = None if fsh is None else {
        "shear_angle_deg": np.degrees(gam), "shear_force_N_per_m": fsh,
        "frame_force_N": frame_force_N(gam, fsh, L)}
    err = None
    if fsh is not None:
        ref = closed_form_shear_force(fab, np.radians([s["shear_angle_deg"] for s in steps]))
        fe = np.array([s["shear_force_N_per_m"] for s in steps])
        err = float(np.max(np.abs(fe - ref)) / max(float(np.max(np.abs(ref))), 1e-300))
    if comm.rank == 0:
        plot_force(steps, closed, out / "frame_force.png",
                   f"picture frame, L = {1e3 * L:g} mm, {fab.name}")
    return {"config": config, "steps": steps,
            "closed_form_max_relative_error": err,
            "note": "the frame imposes a homogeneous trellis: F = 2·F_sh·L·cos(45° − γ/2)",
            "wall_time_s": time.perf_counter() - t0}
