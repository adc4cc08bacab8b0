"""Homogeneous uniaxial stretch of a square sheet along the warp (the end-to-end check scene).

Left edge held in x, lower-left corner held in y, right edge displaced to a stretch ratio λ.
With yarns along x and y and the printed resin law (no Poisson coupling) the exact state is
F = diag(λ, 1): the edge force is L·(Ẽa·ln λ/|b̃0| + c·(E_M/3)·λ·(λ² − 1)) [N].
"""
from __future__ import annotations

import math
import time

import numpy as np
import ufl
import dolfinx

from .. import compat, meshing, params as P, post
from ..material import FabricMaterial
from ..solvers import SNESProblem, solve_load_path
from .common import (ReactionForce, add_linear_solver_argument, facet_dofs, fix_component,
                     hold_out_of_plane, point_dofs, symmetric_solve)

NAME = "uniaxial-stretch"
SUMMARY = "square sheet stretched along the warp; FE edge force vs the closed form"


def add_arguments(p):
    p.add_argument("--stretch", type=float, default=1.02, help="final stretch ratio λ (> 1), default 1.02")
    p.add_argument("--side-m", type=float, default=0.2, help="side length [m], default 0.2")
    p.add_argument("--n", type=int, default=4,
                   help="elements per side, default 4 (the cheapest meeting the goal in the study)")
    p.add_argument("--cell", choices=["quadrilateral", "triangle"], default="quadrilateral")
    p.add_argument("--form", choices=["total", "incremental", "single-frame"], default="total")
    p.add_argument("--steps", type=int, default=4, help="initial number of load steps, default 4")
    p.add_argument("--solver", choices=["implicit", "explicit"], default="implicit",
                   help="implicit: Newton (SNES) on the displacement-controlled path (default); "
                        "explicit: central differences with damping under the closed-form edge "
                        "force (dynamic relaxation; needs --cell triangle, embeds the sheet in 3D)")
    add_linear_solver_argument(p)
    p.add_argument("--embed", choices=["plane", "surface"], default="plane",
                   help="plane: 2D mesh (gdim 2, the default); surface: the same sheet as a surface "
                        "mesh in 3D (gdim 3, the law's surface form, u_z held at 0)")


def closed_form_force(p: P.FabricParams, stretch, side_m):
    """Edge force [N] of the homogeneous state F = diag(λ, 1), yarns along x and y."""
    mu = p.resin_modulus_Pa / 3.0
    return side_m * (p.warp_rigidity_N * math.log(stretch) / abs(p.weft0_m[1])
                     + p.thickness_m * mu * stretch * (stretch ** 2 - 1.0))


def run(args, out, log):
    if not (1.0 < args.stretch <= 1.5):
        raise ValueError(f"--stretch must be in (1, 1.5], got {args.stretch}")
    if args.steps < 1:
        raise ValueError(f"--steps must be >= 1, got {args.steps}")
    if args.solver == "explicit":
        if args.cell != "triangle":
            raise ValueError("--solver explicit needs --cell triangle (P1 triangles: lumped mass, "
                             "one quadrature point per cell)")
        return _run_explicit(args, out, log)
    t_start = time.perf_counter()
    surface = args.embed == "surface"
    sm = meshing.square_sheet(side_m=args.side_m, n=args.n, cell=args.cell, gdim=3 if surface else None)
    mesh, ft, tags = sm.mesh, sm.facet_tags, sm.tags
    L = args.side_m
    fab = P.table1_shear()
    gdim = mesh.geometry.dim
    V = compat.functionspace(mesh, "Lagrange", 1, (gdim,))
    u = dolfinx.fem.Function(V, name="displacement_m")
    mat = FabricMaterial(mesh, fab, u, form=args.form)
    v = ufl.TestFunction(V)
    R = mat.internal_work(v)

    bc_left, _ = fix_component(V, facet_dofs(V, ft, tags["left"], 0), 0)
    bc_right, pull = fix_component(V, facet_dofs(V, ft, tags["right"], 0), 0)
    bc_corner, _ = fix_component(V, point_dofs(V, (0.0, 0.0), 1), 1)
    bcs = [bc_left, bc_right, bc_corner]
    if surface:
        bcs.append(hold_out_of_plane(V))
    problem = SNESProblem(R, u, bcs, mat.tangent(R), force_scale_N=fab.warp_rigidity_N,
                          symmetric=symmetric_solve(args.linear_solver, mat))
    force = ReactionForce(mat, V, ft, tags["right"], 0)
    steps = []

    def set_load(t):
        pull.value = t * (args.stretch - 1.0) * L

    def monitor(rec):
        lam = 1.0 + rec["t"] * (args.stretch - 1.0)
        steps.append({"step": rec["step"], "stretch": lam, "edge_force_N": force(),
                      "closed_form_N": closed_form_force(fab, lam, L),
                      "iterations": rec["iterations"], "wall_time_s": rec["wall_time_s"]})

    history = solve_load_path(problem, set_load, 1.0, 1.0 / args.steps,
                              on_commit=lambda t: mat.commit(), monitor=monitor, log=log)

    # ---- fields for ParaView
    dg0 = post.Projector(mesh, "DG0", dx=mat.dx)
    angle = dg0(mat.yarn_angle_deg(), name="yarn_angle_deg")
    dg0v = post.Projector(mesh, "DG0", (3,), dx=mat.dx)
    strains = dg0v(mat.yarn_strains(), name="yarn_strains")
    with compat.xdmf_file(mesh.comm, out / "fields.xdmf") as xf:
        xf.write_mesh(mesh)
        xf.write_function(u)
        xf.write_function(angle)
        xf.write_function(strains)

    final = steps[-1]
    rel_err = abs(final["edge_force_N"] - final["closed_form_N"]) / final["closed_form_N"]
    if mesh.comm.rank == 0:
        plt = post.plt()
        fig, ax = plt.subplots(figsize=(5, 3.5))
        lam = np.linspace(1.0, args.stretch, 50)
        ax.plot(lam, [closed_form_force(fab, x, L) for x in lam], "k-", label="closed form")
        ax.plot([s["stretch"] for s in steps], [s["edge_force_N"] for s in steps], "o", label="FE")
        ax.set_xlabel("stretch ratio λ [-]")
        ax.set_ylabel("edge force [N]")
        ax.legend()
        ax.set_title("uniaxial stretch along the warp")
        fig.tight_layout()
        fig.savefig(out / "force_stretch.png", dpi=120)
        plt.close(fig)
    return {"config": {"stretch": args.stretch, "side_m": L, "n": args.n, "cell": args.cell,
                       "form": args.form, "quadrature_degree": mat.qmap.degree,
                       "embed": args.embed, "gdim": gdim,
                       "element": "P1/Q1 vector Lagrange", "params": fab.as_dict(),
                       "linear_solver": problem.linear_solver},
            "steps": steps,
            "final": {"edge_force_N": final["edge_force_N"], "closed_form_N": final["closed_form_N"],
                      "relative_error": rel_err},
            "newton_iterations_total": sum(h["iterations"] for h in history),
            "wall_time_s": time.perf_counter() - t_start,
            "files": ["results.json", "force_stretch.png", "fields.xdmf"]}


def _run_explicit(args, out, log):
    """Dynamic relaxation: the sheet (a surface in 3D, u_z held) under the closed-form edge force
    F(λ) on the right edge, ramped (C¹) over 5 periods T1 = 4L/c of the lowest mode and held
    for 15 more, with mass-proportional damping c = 2π/T1; the measured stretch λ_FE = 1 + ū_x/L
    gives the error |F − F(λ_FE)|/F. Areal density 0.8 kg/m² (only the time scale depends on it)."""
    from ..solvers.explicit import ExplicitDynamics
    from .. import sheet
    t_start = time.perf_counter()
    L = args.side_m
    sm = meshing.square_sheet(side_m=L, n=args.n, cell="triangle", gdim=3)
    mesh, ft, tags = sm.mesh, sm.facet_tags, sm.tags
    fab = P.table1_shear()
    V = compat.functionspace(mesh, "Lagrange", 1, (3,))
    u = dolfinx.fem.Function(V, name="displacement_m")
    mat = FabricMaterial(mesh, fab, u, form=args.form)
    v = ufl.TestFunction(V)
    F_target = closed_form_force(fab, args.stretch, L)
    load = dolfinx.fem.Constant(mesh, compat.scalar_type()(0.0))       # edge traction [N/m]
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=ft)
    f_int = mat.internal_work(v) - load * v[0] * ds(tags["right"])
    all_z = np.arange(V.dofmap.index_map.size_local + V.dofmap.index_map.num_ghosts)
    corner = point_dofs(V, (0.0, 0.0), 1) // 3                  # sub-space dofs -> nodes
    fixed = [(facet_dofs(V, ft, tags["left"]), 0), (corner, 1), (all_z, 2)]
    rho = sheet.TABLE2_AREAL_DENSITY
    c_wave = math.sqrt(fab.warp_rigidity_N / abs(fab.weft0_m[1]) / rho)
    T1 = 4.0 * L / c_wave
    v_ref = 10.0 * L * (args.stretch - 1.0) / (5.0 * T1)
    # the stored-state forms are committed by the solver once per step
    ex = ExplicitDynamics(u, f_int, areal_density_kg_per_m2=rho,
                          state=None if args.form == "total" else mat,
                          cell_stiffness=sheet.membrane_stiffness(mat), damping_per_s=2 * math.pi / T1,
                          gravity_m_per_s2=(0.0, 0.0, 0.0), fixed=fixed, reference_speed_m_per_s=v_ref)
    chunks = 400
    for k in range(1, chunks + 1):
        t = 20.0 * T1 * k / chunks
        s_ = min(t / (5.0 * T1), 1.0)
        load.value = F_target / L * (3 * s_ ** 2 - 2 * s_ ** 3)
        ex.run(t)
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
    return {"config": {"stretch": args.stretch, "side_m": L, "n": args.n, "cell": "triangle",
                       "form": args.form, "solver": "explicit", "embed": "surface", "gdim": 3,
                       "areal_density_kg_per_m2": rho, "period_s": T1, "damping_per_s": 2 * math.pi / T1,
                       "element": "P1 vector Lagrange", "params": fab.as_dict()},
            "final": {"edge_force_N": F_target, "closed_form_N": closed_form_force(fab, lam, L),
                      "stretch": lam, "relative_error": err, "kinetic_energy_J": K},
            "steps_total": ex.step_count, "dt_s": ex.dt,
            "wall_time_s": time.perf_counter() - t_start, "files": ["results.json", "fields.xdmf"]}


# ------------------------------------------------------------------- speed/accuracy study
STUDY = {
    "goal": 1e-8,
    "error": "relative error of the edge force against the closed form",
    "quick": [{"n": 4, "form": "total"}, {"n": 4, "form": "single-frame", "steps": 2}],
    "full": [{"n": n, "cell": c, "form": f, "steps": s}
             for n in (4, 10, 40) for c in ("quadrilateral", "triangle")
             for f in ("total", "incremental", "single-frame") for s in (1, 4, 16)]
            + [{"n": n, "embed": "surface"} for n in (4, 10, 40)]           # 2D vs surface in 3D
            + [{"n": n, "cell": "triangle", "solver": "explicit"} for n in (4, 10, 40)],  # vs explicit
    #: the scene is in-plane: 2D is all it needs (the surface form is shown for its cost)
    "never_default": [{"embed": "surface"}],
}


def metrics(res: dict):
    """(error, status) of one run for the study."""
    return res["final"]["relative_error"], "ok"
