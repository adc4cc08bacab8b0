"""The bias extension: specimen, material, clamps, the load path to the elongation, the outputs."""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import ufl
import dolfinx
from mpi4py import MPI

from ... import compat, energies, interrupts, meshes
from ...bcs import ReactionForce, facet_dofs, fix_component, hold_out_of_plane
from ...curves import read_curve
from ...material import FabricMaterial
from ...params import JammingLaw
from ...solvers import SNESProblem, SolverFailure, solve_with_stops, symmetric_solve
from .config import BiasConfig
from .measures import (BiasMeasures, compare_with_data, force_curve, kinematic_elongation,
                       kinematic_limit, validity, zone_statistics, zones_by_angle,
                       zones_by_position)
from .plots import plot_curves, plot_field, plot_force_displacement


def next_step(hist, dt) -> float:
    """First step of the next segment: the step the stepper used before it clipped the last one
    to land on the stop (grown by 1.5 if that step was easy, <= 4 iterations), not grown if the
    last step was hard."""
    prev, last = hist[max(len(hist) - 2, 0)], hist[-1]
    dt = prev["dt"] * (1.5 if prev["iterations"] <= 4 else 1.0)
    if last["iterations"] > 4:
        dt = min(dt, prev["dt"])
    return dt


class BiasExtension:
    """Mesh, material, boundary conditions, solver and measurements of one bias-extension run.

    ``solve()`` drives the load path and returns one row of measurements per converged step
    (see :meth:`measure`); ``cell_data()``/``zone_statistics()`` give the fields and zones.
    """

    def __init__(self, config: BiasConfig = None, comm=MPI.COMM_WORLD, fabric=None):
        self.cfg = cfg = (config or BiasConfig()).validate()
        self.comm = comm
        # ``fabric``: FabricParams replacing the config's (a law fitted in-process)
        self.fab = cfg.fabric() if fabric is None else fabric
        W, H = cfg.width_m, cfg.length_m
        self.D = H - W
        # meshes.specimen_mesh("bias_specimen", ...) = meshes.bias_specimen(...): the package
        # attribute of that name is the submodule once it has been imported
        self.sm = sm = meshes.specimen_mesh("bias_specimen", comm, width_m=W, length_m=H,
                                            mesh_kind=cfg.mesh_kind, h_m=cfg.h_m,
                                            quarter=cfg.quarter,
                                            gdim=3 if cfg.embed == "surface" else None,
                                            ghost_mode=energies.ghost_mode(cfg.yarn_bending_Nm),
                                            **({} if cfg.mesh_angle_deg is None
                                               else {"yarn_angle_deg": cfg.mesh_angle_deg}))
        mesh, ft, tags = sm.mesh, sm.facet_tags, sm.tags
        self.mesh = mesh
        gd = self.gdim = mesh.geometry.dim
        self.V = V = compat.functionspace(mesh, "Lagrange", cfg.degree, (gd,))
        self.u = u = dolfinx.fem.Function(V, name="displacement_m")
        s = float(np.hypot(*self.fab.warp0_m))          # yarn spacing, 6.4 mm
        r = 1.0 / math.sqrt(2.0)
        self.warp0 = (s * r, s * r)                       # warp at +45° to the pull (up-right)
        self.weft0 = (-s * r, s * r)                      # weft at −45° (up-left)
        self.mat = mat = FabricMaterial(mesh, self.fab, u, warp0=self.warp0, weft0=self.weft0,
                                        form=cfg.form, quadrature_degree=cfg.quadrature_degree,
                                        yarn_bending_Nm=cfg.yarn_bending_Nm)
        R = mat.internal_work(ufl.TestFunction(V))
        # Full model: bottom clamp fixed, top clamp u = (0, d). Quarter [0, W/2] x [0, H/2]:
        # u_x = 0 on x = 0, u_y = 0 on y = 0, top clamp u = (0, d/2) — an approximation: the
        # mirrors swap warp and weft (Table 1 is unbalanced and Ẽb acts across the warp only).
        top = tags["top_clamp"]
        bcs = [fix_component(V, facet_dofs(V, ft, top, 0), 0)[0]]
        bc_pull, self._pull = fix_component(V, facet_dofs(V, ft, top, 1), 1)
        bcs.append(bc_pull)
        if cfg.quarter:
            bcs.append(fix_component(V, facet_dofs(V, ft, tags["sym_x"], 0), 0)[0])
            bcs.append(fix_component(V, facet_dofs(V, ft, tags["sym_y"], 1), 1)[0])
            self._pull_factor = 0.5
        else:
            for c in (0, 1):
                bcs.append(fix_component(V, facet_dofs(V, ft, tags["bottom_clamp"], c), c)[0])
            self._pull_factor = 1.0
        if gd == 3:
            bcs.append(hold_out_of_plane(V))
        self.problem = SNESProblem(R, u, bcs, mat.tangent(R),
                                   force_scale_N=self.fab.warp_rigidity_N,
                                   rtol_abs=cfg.newton_atol_N / self.fab.warp_rigidity_N,
                                   rtol=cfg.newton_rtol, max_it=cfg.max_it,
                                   petsc_options=dict(cfg.petsc_options) or None,
                                   symmetric=symmetric_solve(cfg.linear_solver, mat))
        self._force = ReactionForce(mat, V, ft, top, 1)
        self.measures = BiasMeasures(
            cfg, mat, u, sm.info.get("mesh_edge_m", cfg.h_m), self.clamp_force_N,
            jamming_strain=(self.fab.shear_yarn.jamming_strain if cfg.jamming and isinstance(
                self.fab.shear_yarn, JammingLaw) else None))
        self.rows: list = []
        self.history: list = []
        self.num_cells = comm.allreduce(compat.num_owned_cells(mesh), op=MPI.SUM)
        self.num_dofs = V.dofmap.index_map.size_global * V.dofmap.index_map_bs

    # --------------------------------------------------------------------------- measurements
    def clamp_force_N(self) -> float:
        """Pull on the top clamp of the whole specimen [N] (twice the quarter model's)."""
        return self._force() / self._pull_factor

    def centre_angle_deg(self) -> float:
        """Mean yarn angle over the reference disc r < centre_radius_m at the centre [deg]."""
        return self.measures.centre_angle_deg()

    def point_values(self) -> np.ndarray:
        """(ε_α, ε_γ, ε_⊥, θ [deg]) at the owned quadrature points, shape (n, 4)."""
        return self.measures.point_values()

    def measure(self, elongation) -> dict:
        """Centre angle and strains, clamp force, yarn strains, zone I angle now."""
        return self.measures.measure(elongation)

    def zones_by_position(self, centroids) -> np.ndarray:
        """1, 2, 3 (zones I, II, III of the pin-jointed net) from reference centroids."""
        return zones_by_position(centroids, self.D)

    zones_by_angle = staticmethod(zones_by_angle)

    def update_fields(self):
        """DG0 cell averages of yarn angle, strains and the zones by angle (XDMF and plots)."""
        self.measures.update_fields()

    def cell_data(self):
        """(reference centroids, areas, DG0 yarn angle, deformed vertex polygons (n, k, 2)) of
        all cells, gathered on rank 0 (None elsewhere). Call update_fields() first."""
        return self.measures.cell_data()

    def zone_statistics(self, data, centre_angle_deg) -> dict:
        """Zones I, II, III by reference position and by angle (rank 0, not collective)."""
        cfg = self.cfg
        return zone_statistics(data, centre_angle_deg, cfg.width_m, cfg.length_m, cfg.quarter)

    def hourglass_ratio(self) -> dict:
        """Q1 meshes: hourglass amplitude over the edge differences of u (None otherwise)."""
        return self.measures.hourglass_ratio()

    # -------------------------------------------------------------------------------- solving
    def solve(self, log=None, on_stop=None):
        """Load path to cfg.elongation, landing on every stop; one row per converged step.

        on_stop(elongation) runs after each stop is reached. Raises SolverFailure (solvers)
        if the stepper gives up; the rows so far stay in self.rows."""
        cfg = self.cfg
        u, mat, H = self.u, self.mat, cfg.length_m
        past = [(0.0, u.x.array.copy())]           # converged (t, u), newest last (<= 3)
        force, smooth = [0.0], [True]

        def set_load(t):
            self._pull.value = self._pull_factor * t * H
            # Newton: |R| < max(newton_atol_N, newton_force_rtol * last clamp force) [N]
            self.problem.snes.setTolerances(atol=max(cfg.newton_atol_N,
                                                     cfg.newton_force_rtol * force[0]))
            # predictor: Lagrange extrapolation through the last converged states, of order
            # cfg.predictor while the path is smooth, linear once points have jammed (the
            # switch of Ẽb puts kinks into the path, where a quadratic overshoots)
            order = cfg.predictor if smooth[0] else min(cfg.predictor, 1)
            if order and len(past) > 1 and t > past[-1][0]:
                pts = past[-(min(order, len(past) - 1) + 1):]
                ts = [p[0] for p in pts]
                u.x.array[:] = 0.0
                for i, (ti, ui) in enumerate(pts):
                    li = np.prod([(t - tj) / (ti - tj) for j, tj in enumerate(ts) if j != i])
                    u.x.array[:] += li * ui

        def commit(t):
            mat.commit()
            past.append((t, u.x.array.copy()))
            del past[:-3]

        def monitor(rec):
            self.history.append(rec)
            row = self.measure(rec["t"])
            force[0] = abs(row["clamp_force_N"]) * self._pull_factor
            smooth[0] = smooth[0] and row["jammed_fraction"] == 0.0
            row.update(step=len(self.rows) + 1, iterations=rec["iterations"],
                       cutbacks=rec["cutbacks"], dt=rec["dt"], wall_time_s=rec["wall_time_s"])
            self.rows.append(row)

        e = cfg.elongation
        stops = [float(s) for s in cfg.load_stops if s < e] + [e]
        solve_with_stops(self.problem, set_load, stops, cfg.dt0, next_dt=next_step,
                         on_stop=on_stop, dt_max=cfg.dt_max, on_commit=commit, monitor=monitor,
                         log=log, quiet=log is None)
        return self.rows

    def row_at(self, elongation, tol=1e-9) -> dict:
        """The recorded row at a stop."""
        for r in self.rows:
            if abs(r["elongation"] - elongation) < tol:
                return r
        raise KeyError(f"no converged step at elongation {elongation}")

    def config_dict(self) -> dict:
        """The configuration for results.json: mesh kind and size, element, integration, form."""
        cfg = self.cfg
        cell = self.mesh.topology.cell_type.name
        q = self.mat.qmap
        return {**cfg.as_dict(), "cell": cell, "num_cells": self.num_cells,
                "num_dofs": self.num_dofs,
                "element": f"P{cfg.degree} vector Lagrange on {cell}s"
                           + (" (surface in 3D)" if self.gdim == 3 else ""),
                "gdim": self.gdim,
                "integration": f"quadrature degree {q.degree}, {q.num_points} point(s) per cell",
                "mesh_info": {k: v for k, v in self.sm.info.items() if k != "params"},
                "warp0_m": list(self.warp0), "weft0_m": list(self.weft0),
                "boundary_conditions": ("quarter: u_x = 0 on x = 0, u_y = 0 on y = 0, top clamp "
                                        "u = (0, d/2)" if cfg.quarter else
                                        "bottom clamp u = 0, top clamp u = (0, d), sides free"),
                "centre_angle_definition": (f"mean yarn angle over the reference disc r < "
                                            f"{cfg.centre_radius_m} m at the centre"),
                "params": self.fab.as_dict(), "mpi_ranks": self.comm.size,
                "linear_solver": self.problem.linear_solver}


def run(cfg: BiasConfig, out, log=None, comm=MPI.COMM_WORLD) -> dict:
    """Run one configuration; write fields.xdmf and the two PNGs into ``out``; return results."""
    t_start = time.perf_counter()
    out = Path(out)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    say = log or (lambda s: None)
    measured = read_curve(cfg.data) if cfg.data is not None else None
    case = BiasExtension(cfg, comm)
    say(f"{case.num_cells} cells, {case.num_dofs} dofs, {case.config_dict()['integration']}")
    ms = case.measures
    xf = compat.xdmf_file(comm, out / "fields.xdmf")
    xf.write_mesh(case.mesh)

    written = []                             # the elongations of the XDMF's frames

    def write_frame(e):
        case.update_fields()
        for f in (ms.u_out, ms.angle_dg0, ms.strain_dg0, ms.zones_dg0):
            xf.write_function(f, e)
        written.append(e)

    def on_stop(e):
        write_frame(e)
        r = case.rows[-1]
        k = r["kinematic_angle_deg"]
        kin = "past the kinematic limit" if k is None else f"pin-jointed {k:.3f}°"
        say(f"d/H = {100 * e:4.1f} %: centre angle {r['centre_angle_deg']:.3f}° ({kin}), "
            f"clamp force {r['clamp_force_N']:.4g} N, "
            f"max yarn strain {r['max_yarn_strain']:.3g}, zone I {r['zone1_mean_angle_deg']:.2f}°")

    t_solve = time.perf_counter()
    try:
        # one line per load step (d/H as the load t), so that long runs show their progress
        rows = case.solve(log=(lambda m: say(f"  {m}")) if log else None, on_stop=on_stop)
    except (SolverFailure, interrupts.Interrupted) as exc:
        # the last converged state (the solver put it back) as the XDMF's last frame, and the
        # rows so far for results.json
        if case.rows and case.rows[-1]["elongation"] not in written:
            write_frame(case.rows[-1]["elongation"])
        exc.results = {"config": case.config_dict(), "steps": case.rows,
                       "last_good_elongation": case.rows[-1]["elongation"] if case.rows else 0.0}
        raise
    finally:
        xf.close()
    solve_time = time.perf_counter() - t_solve
    centre = case.centre_angle_deg()
    data = case.cell_data()
    stats = None
    e = rows[-1]["elongation"]
    title = (f"bias extension, {cfg.mesh_kind}{' quarter' if cfg.quarter else ''} mesh, "
             f"h = {1000 * cfg.h_m:.1f} mm, "
             f"{'jamming' if cfg.jamming else 'no jamming'}, d/H = {100 * e:.0f} %")
    if comm.rank == 0:
        stats = case.zone_statistics(data, centre)
        plot_curves(rows, cfg, out / "centre_angle_force_strain.png", title)
        zones = (case.zones_by_position(data[0]), case.zones_by_angle(data[2], centre))
        plot_field(data, zones, stats, out / "yarn_angle_zones.png", title)
    stats = comm.bcast(stats, root=0)
    curve = force_curve(rows, cfg.length_m)
    valid = validity(rows, cfg)
    for w in valid["warnings"]:
        say(f"WARNING: {w}")
    comparison = None
    if measured is not None:
        comparison = compare_with_data(curve, *measured, source=cfg.data)
        say(f"against {cfg.data}: RMS relative difference {comparison['rms_relative']:.4f} over "
            f"{comparison['range_mm'][0]:.1f}–{comparison['range_mm'][1]:.1f} mm")
    if comm.rank == 0:
        plot_force_displacement(curve, out / "force_displacement.png", title, measured,
                                valid, cfg.length_m)
    its = [r["iterations"] for r in rows]
    at = {f"{100 * s:g}%": case.row_at(s) for s in cfg.load_stops}
    return {"config": case.config_dict(), "steps": rows, "at_stops": at, "zones_final": stats,
            "force_displacement": curve, "validity": valid, "measured_comparison": comparison,
            "hourglass_ratio": case.hourglass_ratio(),
            "kinematic_limit_elongation": kinematic_limit(cfg.length_m, cfg.width_m),
            "kinematic_jamming_elongation": kinematic_elongation(
                cfg.jamming_angle_deg, cfg.length_m, cfg.width_m),
            "no_slip_note": ("the model has no inter-yarn slip: past jamming and past the "
                             "kinematic limit the elongation is taken by yarn strain"),
            "newton_iterations_total": int(sum(its)), "num_steps": len(rows),
            "newton_iterations_per_step": float(np.mean(its)),
            "cutbacks_total": int(sum(r["cutbacks"] for r in rows)),
            "solve_wall_time_s": solve_time, "wall_time_s": time.perf_counter() - t_start,
            "files": ["results.json", "centre_angle_force_strain.png", "yarn_angle_zones.png",
                      "force_displacement.png", "fields.xdmf", "fields.h5"]}
