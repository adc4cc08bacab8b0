"""The hemisphere drape: the model (sheet, moulds, explicit solver), its run and its results."""
from __future__ import annotations

import time

import numpy as np
import ufl
import dolfinx
from mpi4py import MPI

from ... import compat, energies, fishnet, interrupts, meshes, post
from ...bcs import facet_dofs
from ...material import FabricMaterial
from ...solvers.explicit import ExplicitDynamics, ExplicitInstability
from .config import DrapeConfig
from .measures import (diagonal_node_gaps, dome_gaps, drape_measures, fishnet_well_posed,
                       liftoff_polar_angle_deg, well_posed)
from .moulds import moulds
from .plots import plots


class Drape:
    """Builds the model; ``run()`` integrates; ``results()`` post-processes (collective)."""

    def __init__(self, cfg: DrapeConfig, comm=MPI.COMM_WORLD, log=None):
        self.cfg, self.comm = cfg, comm
        self.log = log or (lambda m: None)
        self.fab = fab = cfg.fabric()
        self.c = c = fab.thickness_m
        sm = meshes.specimen_mesh("drape_blank", comm, n=cfg.n, side_m=cfg.blank_side_m,
                                  height_m=cfg.dome_radius_m + 0.5 * c)
        self.sm, self.mesh = sm, sm.mesh
        self.V = V = compat.functionspace(self.mesh, "Lagrange", 1, (3,))
        self.u = u = dolfinx.fem.Function(V, name="displacement_m")
        self.form, self.increment = cfg.form, cfg.increment
        self.rim_radius, self.min_dt_ratio = cfg.rim_radius, cfg.min_dt_ratio
        self.hold_damping, self.yarn_bending = cfg.hold_damping, cfg.yarn_bending
        incremental = self.form == "incremental"
        # the sheet: the law's surface form with the shell's bending (the symmetry edges keep
        # half a hinge), the yarns' in-plane bending and the compression option
        ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=sm.facet_tags,
                         metadata={"quadrature_degree": 1})
        symmetry = [(ds(sm.tags["sym_x"]), (1.0, 0, 0)), (ds(sm.tags["sym_y"]), (0, 1.0, 0))]
        self.mat = mat = FabricMaterial(self.mesh, fab, u, form=self.form, increment=self.increment,
                                        bending_Nm=cfg.bending, bending_symmetry=symmetry,
                                        yarn_bending_Nm=cfg.yarn_bending,
                                        yarn_bending_form="geodesic",
                                        compression=cfg.compression, softening=cfg.softening)
        # stored yarn vectors and forces (incremental) have no potential: U is the internal
        # force's work (ExplicitDynamics energy="work")
        self.internal_form = mat.internal_work(ufl.TestFunction(V))
        energy = "work" if incremental else mat.energy_form()
        self.lower, self.upper, self.holder, contacts = moulds(cfg, c, comm)
        fixed = [(facet_dofs(V, sm.facet_tags, sm.tags["sym_x"]), 0),
                 (facet_dofs(V, sm.facet_tags, sm.tags["sym_y"]), 1)]
        self.ex = ExplicitDynamics(
            u, self.internal_form, energy,
            areal_density_kg_per_m2=cfg.areal_density_kg_per_m2,
            state=mat if incremental else None,
            cell_stiffness=mat.membrane_stiffness(), tools=contacts,
            penalty_factor=cfg.penalty_factor, slip_velocity_m_per_s=0.01 * cfg.speed,
            damping_per_s=cfg.damping, mass_scaling=cfg.mass_scaling, fixed=fixed,
            gravity_m_per_s2=(0.0, 0.0, -9.81 if cfg.gravity else 0.0),
            dt_factor=cfg.dt_factor, reference_speed_m_per_s=cfg.speed,
            min_dt_ratio=cfg.min_dt_ratio, contact_margin_m=cfg.contact_margin,
            bending_rigidity_Nm=mat.facet_bending_Nm,
            bending_frequency_factor=energies.HINGE_FREQUENCY_FACTOR)
        self.t_end = self.upper.motion.duration_s + cfg.hold
        need = self.t_end / self.ex.dt
        if need > cfg.max_steps:
            raise ValueError(f"max_steps: the stroke and the hold ({self.t_end:.4g} s) need about "
                             f"{need:.3g} steps at the stable step {self.ex.dt:.3g} s, more than "
                             f"max_steps = {cfg.max_steps}; shorten hold, raise speed or "
                             "mass_scaling, or raise max_steps")
        self.angle_q = mat.qmap.function((), "yarn_angle_deg")
        self.angle_c = mat.qmap.compile(mat.yarn_angle_deg())

    def run(self, out=None):
        """The stroke (at the drape's damping), then the hold (at the hold's); XDMF frames in
        ``out``. On ExplicitInstability the last state is written (drape.xdmf, unstable_state.npz)."""
        ex, cfg = self.ex, self.cfg
        self.dt0, self.dt_est0 = ex.dt, ex.dt_estimate
        n_steps = self.t_end / ex.dt
        rec_every = max(1, int(n_steps / 200))
        frames = []
        xf = None
        if out is not None and cfg.frames > 0:
            xf = compat.xdmf_file(self.comm, out / "drape.xdmf")
            xf.write_mesh(self.mesh)
            self.dg0 = post.Projector(self.mesh, "DG0", dx=self.mat.dx)
            self.angle_dg0 = dolfinx.fem.Function(self.dg0.V, name="yarn_angle_deg")
            frame_every = max(1, int(n_steps / cfg.frames))
        t0 = time.perf_counter()

        def on_record(r):
            if r.step % (rec_every * 20) == 0:
                self.log(f"step {r.step:7d} t = {r.t * 1e3:7.2f} ms  dt = {r.dt:.3g} s  U = {r.internal:.4g} J  "
                         f"K = {r.kinetic:.3g} J  W_tool = {r.tool_work:.4g} J  F_upper,z = "
                         f"{r.tool_force['upper'][2]:.4g} N")
            if xf is not None and (r.step // rec_every) % max(1, frame_every // rec_every) == 0:
                self.dg0(self.mat.yarn_angle_deg(), out=self.angle_dg0)
                xf.write_function(self.u, r.t)
                xf.write_function(self.angle_dg0, r.t)
                frames.append(r.t)
        try:
            if self.hold_damping != ex.damping:
                # the stroke with the drape's damping, then the hold with its own
                ex.run(self.upper.motion.duration_s, record_every=rec_every, on_record=on_record)
                ex.damping = self.hold_damping
            self.history = ex.run(self.t_end, record_every=rec_every, on_record=on_record)
        except (ExplicitInstability, interrupts.Interrupted) as exc:
            # keep the last state for inspection (collective: every rank raises at the same step)
            if xf is not None:
                xf.write_function(self.u, ex.t)
                xf.close()
            if out is not None:
                data = self.gather_cells()
                if self.comm.rank == 0:
                    name = ("unstable_state.npz" if isinstance(exc, ExplicitInstability)
                            else "last_state.npz")
                    np.savez(out / name, reference=data[0], current=data[1], angle_deg=data[2])
            exc.results = {"config": {**cfg.as_dict(), "params": self.fab.as_dict()},
                           "steps": ex.step_count, "t_s": ex.t,
                           "history": [r.as_dict() for r in ex.history]}
            raise
        self.wall = time.perf_counter() - t0
        if xf is not None:
            self.dg0(self.mat.yarn_angle_deg(), out=self.angle_dg0)
            xf.write_function(self.u, ex.t)
            xf.write_function(self.angle_dg0, ex.t)
            xf.close()
        self.frames = frames
        return self.history

    def bare_assembly_time(self, repeats=50) -> float:
        """Mean time [s] of one bare assemble_vector of the internal-force form (no scatter)."""
        f = dolfinx.fem.Function(self.V)
        form = self.ex.form
        compat.assemble_vector_into(f.x.array, form)
        self.comm.Barrier()
        t0 = time.perf_counter()
        for _ in range(repeats):
            compat.assemble_vector_into(f.x.array, form)
        return self.comm.allreduce(time.perf_counter() - t0, op=MPI.MAX) / repeats

    # ---------------------------------------------------------------------- post-processing
    def gather_cells(self):
        """On rank 0: reference and current vertex coordinates (nc, 3, 3) and angles (nc,)."""
        q = self.mat.qmap
        q.evaluate(self.angle_c, self.angle_q)
        ang = q.values(self.angle_q).reshape(-1)
        ref, cur = post.cell_vertices(self.u)
        return post.gather_rows(self.comm, (ref, cur, ang))

    def results(self):
        cfg, ex = self.cfg, self.ex
        R = cfg.dome_radius_m
        end = self.history[-1]
        data = self.gather_cells()
        out = None
        if self.comm.rank == 0:
            ref, cur, ang = data
            out = drape_measures(ref, cur, ang, R, self.c)
            out["diagonal_nodes"] = diagonal_node_gaps(ref, cur, R, self.c, cfg.cavity_radius, cfg.gap)
            out["dome_gaps"] = dome_gaps(ref, cur, R, self.c)
            out["liftoff_polar_angle_deg"] = liftoff_polar_angle_deg(R, self.c, cfg.cavity_radius,
                                                                     cfg.gap)
            out["well_posed"] = well_posed(ref, cur, out["diagonal"], out["diagonal_nodes"], R,
                                           self.c)
            out["cells"] = {"reference": ref, "current": cur, "angle_deg": ang}
        out = self.comm.bcast(out, root=0)
        out["penetration_max_mm"] = {k: max(0.0, -g) * 1e3 for k, g in end.min_gap.items()}
        W = end.tool_work
        out["energy_end_J"] = end.as_dict()
        out["energy_balance_rel_tool_work"] = abs(end.balance) / W if W > 0 else float("nan")
        out["dt_s"] = {"initial": self.dt0, "initial_estimate": self.dt_est0, "final": ex.dt,
                       "final_estimate": ex.dt_estimate}
        out["steps"] = ex.step_count
        # at rest? K/U at the end (a quasi-static result wants it small)
        out["kinetic_over_internal_end"] = end.kinetic / end.internal if end.internal > 0 else float("nan")
        out["wall_time_s"] = self.wall
        out["time_per_step_ms"] = 1e3 * self.wall / max(1, ex.step_count)
        out["assembly_per_step_ms"] = 1e3 * ex.timing["assemble_s"] / max(1, ex.step_count)
        return out


def fishnet_results(cfg: DrapeConfig, fe_spacing_m: float):
    """The fishnet drape of the whole blank and its numbers; the same net at the FE mesh's
    spacing, sampled as the FE result is (like for like)."""
    net = fishnet.fishnet_drape(side_m=cfg.blank_side_m, spacing_m=cfg.kinematic_spacing,
                                dome_radius_m=cfg.dome_radius_m)
    res = {"spacing_m": net.spacing_m, "wall_time_s": net.wall_time_s,
           "equator_diagonal_angle_deg": net.equator_diagonal_angle_deg(),
           "apex_angle_deg": net.apex_angle_deg(),
           "min_cell_angle_deg": float(np.nanmin(net.cell_angle_deg)),
           "equator_sampled_like_fe_deg": fishnet.fishnet_drape(
               side_m=cfg.blank_side_m, spacing_m=fe_spacing_m,
               dome_radius_m=cfg.dome_radius_m).equator_diagonal_cell_angle_deg(),
           "fe_spacing_m": fe_spacing_m, "well_posed": fishnet_well_posed(net)}
    return net, res


def run(cfg: DrapeConfig, out, log) -> dict:
    comm = MPI.COMM_WORLD
    t_start = time.perf_counter()
    h_fe = 0.5 * cfg.blank_side_m / cfg.n
    net, kin_res = fishnet_results(cfg, h_fe)
    log(f"fishnet: equator angle {kin_res['equator_diagonal_angle_deg']:.2f} deg (dome-side limit) in "
        f"{net.wall_time_s:.3f} s; sampled at the FE spacing {h_fe * 1e3:.3g} mm as the FE is: "
        f"{kin_res['equator_sampled_like_fe_deg']:.2f} deg")
    drape = Drape(cfg, comm, log)
    log(f"explicit: dt = {drape.ex.dt:.3g} s (estimate {drape.ex.dt_estimate:.3g} s), "
        f"t_end = {drape.t_end:.4g} s, ~{int(drape.t_end / drape.ex.dt)} steps")
    history = drape.run(out)
    res = drape.results()
    bare = drape.bare_assembly_time()
    if comm.rank == 0:
        plots(out, res, net, history, cfg, drape.c)
        c = res["cells"]
        np.savez(out / "final_cells.npz", reference=c["reference"], current=c["current"],
                 angle_deg=c["angle_deg"])
    cells = res.pop("cells")
    res["bare_assembly_ms"] = 1e3 * bare
    res["step_over_bare_assembly"] = res["time_per_step_ms"] / res["bare_assembly_ms"]
    wp, kw = res["well_posed"], kin_res["well_posed"]
    log("diagonal yarn angle at polar " + ", ".join(
        f"{s:g}°: FE {a:.2f}° / fishnet {b:.2f}°" for s, a, b in zip(
            wp["polar_stations_deg"], wp["diagonal_angle_at_stations_deg"],
            kw["diagonal_angle_at_stations_deg"])))
    log(f"dome-side equator: FE {wp['dome_side_equator_deg']:.2f}°, fishnet "
        f"{kw['dome_side_equator_deg']:.2f}°; lift-off at polar {wp['liftoff_polar_angle_deg']:.1f}° "
        f"(taut-sheet closed form {res['liftoff_polar_angle_deg']:.1f}°); corner draw-in FE "
        f"{1e3 * wp['corner_draw_in_m']:.1f} mm, fishnet {1e3 * kw['corner_draw_in_m']:.1f} mm")
    log(f"FE: equator {res['equator_diagonal_angle_deg']:.2f} deg, apex {res['apex_angle_deg']:.2f} deg, "
        f"flange min {res['min_angle_flange_deg']:.2f} deg; {res['steps']} steps in {res['wall_time_s']:.1f} s "
        f"({res['time_per_step_ms']:.3f} ms/step, bare assembly {1e3 * bare:.3f} ms)")
    if res["kinetic_over_internal_end"] > 0.1:
        log(f"note: the sheet is not at rest at the end (kinetic / internal energy = "
            f"{res['kinetic_over_internal_end']:.3g}): the angles are those of a moving sheet; a "
            f"longer hold with hold_damping relaxes it, see docs/drape.md")
    return {"config": {**cfg.as_dict(), "num_cells": 2 * cfg.n ** 2, "params": drape.fab.as_dict()},
            "fe": res, "kinematic": kin_res,
            "history": [r.as_dict() for r in history],
            "num_cells_total": len(cells["angle_deg"]) if cells is not None else None,
            "wall_time_total_s": time.perf_counter() - t_start,
            "files": ["results.json", "yarn_angle_plan.png", "edge_profile.png", "diagonal_angle.png",
                      "energy_force.png", "final_cells.npz"] + (["drape.xdmf"] if cfg.frames > 0 else [])}
