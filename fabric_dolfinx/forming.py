"""A fabric sheet formed between rigid tools by explicit dynamics: what every forming case shares.

:class:`FormingOptions` are the settings of the sheet, the solver and the stroke (a case's config
inherits them and adds its tools and blank); :class:`ExplicitForming` puts the law on the sheet
(the surface form with the shell's bending and the yarns' in-plane bending), builds the explicit
solver with the case's tool contacts, runs the stroke and the hold (XDMF frames, the last state
kept on an instability or an interrupt) and gathers the deformed cells and the energy figures.
Units: SI.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
import ufl
import dolfinx
from mpi4py import MPI

from . import checks, compat, energies, interrupts, law, material, params as P, post, tools as T
from .material import FabricMaterial
from .options import Options, option
from .solvers.explicit import FRICTION_LAWS, ExplicitDynamics, ExplicitInstability, ToolContact

#: the law's forms an explicit drape can use (the single-frame port is for the quasi-static study)
FORMS = tuple(f for f in material.FORMS if f != "single-frame")
#: hold after closing [s] and its damping [1/s]: a dynamic relaxation that brings the sheet to
#: rest (K/U ~ 3e-4; the hemisphere's equator angle changes by < 0.1° from 40 to 50 ms at 100/s;
#: 400/s over-damps the soft shear modes and creeps, 20/s leaves the sheet moving: docs/drape.md)
HOLD_S = 0.04
HOLD_DAMPING_PER_S = 100.0
#: the stable step's membrane bounds (ExplicitDynamics: cell_stiffness or cell_frequency_sq)
STABLE_STEP_BOUNDS = ("altitude", "yarns")
#: optional shear locking (jamming_angle): Ẽb after the jamming angle [N] (the paper's bias
#: case, Table 1) and the width of a smooth switch [deg] (0: a sharp one, which has a potential)
JAMMED_SHEAR_RIGIDITY_N = 2.0e4
JAMMING_TRANSITION_DEG = 0.0
#: meshed tools: the explicit solver's candidates lie within this gap [m] of the contact
#: surface, and the tools' exact band reaches just beyond it (their gaps farther out are lower
#: bounds). 0.2 mm: a node's nearest facet is sought among ~5 candidates on 1.5 mm facets
#: (0.7 mm: ~20, a 1.6× dearer drape step; the forces are the same)
MESHED_CANDIDATE_MARGIN_M = 0.0002


def meshed_exact_band_m(thickness_m) -> float:
    """The exact band [m] of meshed tools for a fabric of ``thickness_m``: the contact surface
    (half the thickness off the tool) and the candidates' margin beyond it."""
    return 0.5 * thickness_m + MESHED_CANDIDATE_MARGIN_M / 0.9


def meshed_contact_margin_m(margin_m=None) -> float:
    """The explicit solver's candidate margin with meshed tools [m]: inside their exact band."""
    return min(MESHED_CANDIDATE_MARGIN_M, margin_m if margin_m is not None else np.inf)


def bending_rigidity_Nm(value) -> float:
    """A bending value: 'shell' (what a shell of Table 2's material carries, Ẽa·c²/(12·s)),
    'dry' (a dry E-glass plain weave's, params.DRY_FABRIC_BENDING_NM) or a number >= 0 [N·m]."""
    if isinstance(value, str):
        word = value.strip().lower()
        if word == "shell":
            return P.table2_drape().shell_bending_rigidity_Nm
        if word == "dry":
            return P.DRY_FABRIC_BENDING_NM
        try:
            value = float(value)
        except ValueError:
            raise ValueError(f"bending must be 'shell', 'dry' or a rigidity >= 0 [N·m], "
                             f"got {value!r}") from None
    return checks.positive("bending ('shell', 'dry' or a rigidity)", value, allow_zero=True,
                           unit="N·m")


@dataclasses.dataclass(frozen=True)
class FormingOptions(Options):
    """The sheet's, the explicit solver's and the stroke's settings (a forming case's config
    inherits them)."""
    speed: float = option(1.0, "tool speed", unit="m/s", lo=0.0, hi=100.0, lo_open=True)
    ramp: float = option(0.01, "speed ramp time (C¹ smoothstep at both ends of the stroke)",
                         unit="s", lo=0.0, hi=1.0, lo_open=True)
    hold: float = option(HOLD_S, "hold after closing", unit="s", lo=0.0, hi=10.0, lo_open=True)
    mass_scaling: float = option(25.0, "mass scaling factor", lo=1.0, hi=1e4)
    damping: float = option(20.0, "mass-proportional damping during the stroke", unit="1/s",
                            lo=0.0, hi=1e5)
    hold_damping: float = option(HOLD_DAMPING_PER_S, "damping during the hold (dynamic "
                                 "relaxation towards rest)", unit="1/s", lo=0.0, hi=1e5)
    bending: float = option("shell", "out-of-plane bending rigidity: 'shell' (what a shell of "
                            "the law's material carries, as the paper's S3R shells: Ẽa·c²/(12·s) = "
                            "0.404 N·m), 'dry' (a dry E-glass plain weave's cantilever value, "
                            "2e-4 N·m) or a number; 0 = membrane only", unit="N·m",
                            parse=bending_rigidity_Nm)
    yarn_bending: float = option(0.0, "in-plane (geodesic) bending rigidity of the yarns "
                                 "(energies.surface_yarn_bending_energy; 0: the paper's law)",
                                 unit="N·m", lo=0.0, hi=1e3)
    compression: str = option("full", "yarn compression: full (published law), none, softened",
                              choices=law.COMPRESSION)
    softening: float = option(0.1, "compression factor for 'softened'", lo=0.0, hi=1.0)
    form: str = option("total", "law form: total (hyperelastic) or incremental (yarn vectors and "
                       "forces stored at the quadrature points, updated every step)", choices=FORMS)
    increment: str = option("log", "strain increment of the incremental form (log exact, linear "
                            "first order)", choices=law.INCREMENTS)
    areal_density_kg_per_m2: float = option(P.TABLE2_AREAL_DENSITY_KG_PER_M2, "areal density of "
                                            "the fabric (the paper gives none; ours)",
                                            unit="kg/m²", lo=0.0, hi=1e3, lo_open=True)
    penalty_factor: float = option(0.25, "contact penalty k = factor·m·ω²", lo=0.0, hi=1e3,
                                   lo_open=True)
    dt_factor: float = option(0.9, "Δt / stable estimate", lo=0.0, hi=4.0, lo_open=True)
    friction_cap: float = option(1.0, "friction on a node is capped at this times (m/Δt)·|v_t| "
                                 "(1: the force that stops its sliding within a step; below 2 "
                                 "for stability); where the cap binds the drape depends on the "
                                 "step: docs/drape.md", lo=0.0, hi=2.0, lo_open=True, hi_open=True)
    friction_law: str = option("capped", "the tools' friction: 'capped' (regularised Coulomb, "
                               "each node's force capped at friction_cap·(m/Δt)·|v_t|) or "
                               "'elastic' (elastic stick: a tangential spring per node as stiff "
                               "as the contact penalty, returned to the Coulomb cone; no cap, "
                               "no regularisation speed): docs/drape.md",
                               choices=FRICTION_LAWS)
    stable_step: str = option("altitude", "the stable step's membrane bound: 'altitude' "
                              "(4·k/(ρ·h²) on each cell's current smallest altitude) or 'yarns' "
                              "(FabricMaterial.membrane_frequency_bound: along the yarns of the "
                              "reference cell; fewer steps once cells shear, and a larger "
                              "step that moves the drape's answer: docs/drape.md)",
                              choices=STABLE_STEP_BOUNDS)
    min_dt_ratio: float = option(0.1, "stop when the stable Δt falls below this fraction of its "
                                 "initial value (cells folding up); 0 = never", lo=0.0, hi=1.0,
                                 hi_open=True)
    contact_margin: float = option(None, "contact candidates: between full checks only nodes "
                                   "within this gap of a mould are checked (the forces are those "
                                   "of a full check); default half the smallest cell altitude, "
                                   "0 = every node every step", unit="m", lo=0.0, hi=1.0,
                                   optional=True)
    jamming_angle: float = option(None, "shear locking: Ẽb jumps from Table 2's 10 N to 2e4 N "
                                  "(the paper's bias-case value) where the yarn angle closes "
                                  "below this (default none: Table 2)", unit="deg", lo=0.0,
                                  hi=90.0, lo_open=True, hi_open=True, optional=True)
    gravity: bool = option(True, "gravity (9.81 m/s² down)")
    holder_mass_factor: float = option(0.0, "blank holder: 0 = massless, its height solved "
                                       "every step for the exact force; else a rigid ring of "
                                       "this many times the (mass-scaled) sheet over its "
                                       "footprint, moving with the upper face like a press "
                                       "cushion, its force ramped up with the tool's speed "
                                       "(>= 1 keeps the stable step's estimate)", lo=0.0, hi=1e4)
    frames: int = option(10, "XDMF frames over the run (0: none)", integer=True, lo=0, hi=10_000)
    max_steps: int = option(10_000_000, "the most explicit steps a run may take: a run whose "
                            "stroke and hold need more at the initial stable step is refused "
                            "before it starts", integer=True, lo=1, hi=10**9)

    def check(self):
        if 0.0 < self.holder_mass_factor < 1.0:
            raise ValueError(f"holder_mass_factor must be 0 (massless) or in [1, 1e4] (a "
                             f"lighter ring outruns the stable step), got {self.holder_mass_factor}")
        if self.form == "incremental" and self.compression != "full":
            raise ValueError(f"form incremental needs compression full (the stored yarn forces "
                             f"follow the published law), got compression {self.compression!r}")

    def fabric(self) -> P.FabricParams:
        """Table 2 (the paper's drape fabric), with the optional shear locking."""
        fab = P.table2_drape()
        if self.jamming_angle is not None:
            fab = fab.replace(shear_yarn=P.JammingLaw(fab.shear_rigidity_N, JAMMED_SHEAR_RIGIDITY_N,
                                                      self.jamming_angle, JAMMING_TRANSITION_DEG))
        return fab


@dataclasses.dataclass
class Press:
    """A punch (fixed), a die closing onto it and an optional force-controlled blank holder, as
    RigidTools with their contacts at half the fabric's thickness; ``stroke_s``: the die's
    travel time [s]; ``blank_z_m``: the blank's height at the start (on the punch's top) [m]."""
    punch: T.RigidTool
    die: T.RigidTool
    holder: T.BlankHolder
    contacts: list
    stroke_s: float
    blank_z_m: float


def plan_footprint(points, triangles, resolution_m=5e-4, grow=1):
    """footprint(xy (m, 2)) -> bool: whether points lie in the plan projection of a surface's
    facets, looked up in a raster of ``resolution_m`` [m] pixels made once (matplotlib's
    TriFinder at the pixels' centres), grown by ``grow`` pixels: the edge errs outward, by at
    most ``grow`` + 1 pixels, so a node on it counts as inside (a holder's footprint must reach
    every node the die's face touches: a node the die pushes with nothing under it is kicked
    off the flange)."""
    from matplotlib.tri import Triangulation
    P = np.asarray(points, dtype=float)
    Tr = np.asarray(triangles)
    A, B, C = P[Tr[:, 0], :2], P[Tr[:, 1], :2], P[Tr[:, 2], :2]
    cross = (B[:, 0] - A[:, 0]) * (C[:, 1] - A[:, 1]) - (C[:, 0] - A[:, 0]) * (B[:, 1] - A[:, 1])
    size = float(np.ptp(P[:, :2], axis=0).max())
    keep = np.abs(cross) > 1e-12 * size * size             # facets not edge-on from above
    flat = np.where((cross > 0)[keep, None], Tr[keep], Tr[keep][:, [0, 2, 1]])
    finder = Triangulation(P[:, 0], P[:, 1], flat).get_trifinder()
    h = checks.number("resolution_m", resolution_m, 1e-6, size, unit="m")
    pad = (int(grow) + 1) * h                                # room to grow, and round-off
    lo = P[:, :2].min(axis=0) - pad
    n = np.ceil((P[:, :2].max(axis=0) + pad - lo) / h).astype(int) + 1
    if n.prod() > 5e7:
        raise ValueError(f"resolution_m: {h} m gives {n.prod():.3g} pixels over the footprint; "
                         "give a coarser one")
    gx, gy = np.meshgrid(lo[0] + (np.arange(n[0]) + 0.5) * h, lo[1] + (np.arange(n[1]) + 0.5) * h,
                         indexing="ij")
    raster = (finder(gx.ravel(), gy.ravel()) >= 0).reshape(n)
    if grow:
        from scipy.ndimage import binary_dilation
        raster = binary_dilation(raster, structure=np.ones((3, 3), dtype=bool),
                                 iterations=int(grow))

    def inside(xy):
        ij = np.floor((np.asarray(xy, dtype=float) - lo) / h).astype(np.int64)
        ok = np.all((ij >= 0) & (ij < n), axis=1)
        out = np.zeros(len(ij), dtype=bool)
        out[ok] = raster[ij[ok, 0], ij[ok, 1]]
        return out
    return inside


def press(punch_shape, die_shape, thickness_m, *, speed_m_per_s, ramp_s, punch_friction,
          die_friction, holder_footprint=None, holder_force_N=0.0, holder_friction=0.0,
          clearance_m=0.001, holder_floor_z_m=None, comm=None):
    """The :class:`Press` of a punch and a die given in their closed position (meshed or
    analytic shapes, solid below / above): the blank starts flat on the punch's top, the die
    starts ``clearance_m`` above it (on it, with a holder) and closes at ``speed_m_per_s`` with
    C¹ ramps of ``ramp_s``; the holder (over ``holder_footprint``, a plan predicate, where the
    die's flat lowest face is above it) presses the blank up against that face with
    ``holder_force_N``, never sinking below ``holder_floor_z_m`` [m] (its face when closed, flush
    with a base under the blank's flange; None: no stop)."""
    c = thickness_m
    top = _extreme_z(punch_shape, "max")
    face = _extreme_z(die_shape, "min")
    z0 = top + 0.5 * c
    holder = holder_footprint is not None and holder_force_N > 0
    lift = z0 + 0.5 * c + (0.0 if holder else clearance_m) - face
    if lift <= 0:
        raise ValueError(f"the die's lowest point ({face:.6g} m) is above the blank on the "
                         f"punch's top ({z0:.6g} m) when closed: the die never reaches the blank; "
                         "give the tools in their closed position")
    punch = T.RigidTool("punch", punch_shape, friction=punch_friction)
    die = T.RigidTool("die", die_shape, friction=die_friction,
                      motion=T.SmoothStroke(lift, speed_m_per_s, ramp_s),
                      initial_offset=(0.0, 0.0, lift))
    contacts = [ToolContact(punch, 0.5 * c), ToolContact(die, 0.5 * c)]
    ring = None
    if holder:
        # the holder presses only where the die's lowest face is over it (flat, at its level)
        P, Tr = die_shape.points, die_shape.triangles
        low = np.all(np.abs(P[Tr, 2] - face) <= 1e-6 * die_shape.extent_m, axis=1)
        if not low.any():
            raise ValueError("the die has no flat lowest face for the holder to press against")
        flange = plan_footprint(P, Tr[low])

        def footprint(xy):
            return holder_footprint(xy) & flange(xy)
        ring = T.BlankHolder("holder", lambda t: face + die.translation(t)[2], die.velocity,
                             None, holder_force_N, friction=holder_friction, comm=comm,
                             floor_z=holder_floor_z_m, footprint=footprint)
        contacts.append(ToolContact(ring, 0.5 * c))
    return Press(punch, die, ring, contacts, die.motion.duration_s, z0)


def _extreme_z(shape, which):
    """The highest ("max") or lowest ("min") z [m] of a meshed shape's points."""
    pts = getattr(shape, "points", None)
    if pts is None:
        raise ValueError("press: the punch and the die must be meshed shapes (with points)")
    return float(pts[:, 2].max() if which == "max" else pts[:, 2].min())


class ExplicitForming:
    """The sheet ``sm`` (a SpecimenMesh) of fabric ``fab`` between the ``contacts``
    (ToolContact list) with the dofs ``fixed(V)`` -> [(dofs, component)] held, driven by the settings
    ``cfg`` (FormingOptions) over ``stroke_s`` [s] and then the hold. ``bending_symmetry``: the
    symmetry edges that keep half a hinge ([(ds, normal)]). Collective."""

    def __init__(self, sm, fab, cfg, contacts, fixed, stroke_s, comm=MPI.COMM_WORLD,
                 bending_symmetry=(), contact_margin_m=None, log=None):
        self.cfg, self.comm, self.fab = cfg, comm, fab
        self.log = log or (lambda m: None)
        self.c = fab.thickness_m
        self.sm, self.mesh = sm, sm.mesh
        self.V = V = compat.functionspace(self.mesh, "Lagrange", 1, (3,))
        self.u = u = dolfinx.fem.Function(V, name="displacement_m")
        self.form, self.increment = cfg.form, cfg.increment
        self.min_dt_ratio = cfg.min_dt_ratio
        self.hold_damping, self.yarn_bending = cfg.hold_damping, cfg.yarn_bending
        incremental = self.form == "incremental"
        # the sheet: the law's surface form with the shell's bending (the symmetry edges keep
        # half a hinge), the yarns' in-plane bending and the compression option
        self.mat = mat = FabricMaterial(self.mesh, fab, u, form=self.form, increment=self.increment,
                                        bending_Nm=cfg.bending, bending_symmetry=list(bending_symmetry),
                                        yarn_bending_Nm=cfg.yarn_bending,
                                        yarn_bending_form="geodesic",
                                        compression=cfg.compression, softening=cfg.softening)
        # stored yarn vectors and forces (incremental) have no potential: U is the internal
        # force's work (ExplicitDynamics energy="work")
        self.internal_form = mat.internal_work(ufl.TestFunction(V))
        energy = "work" if incremental else mat.energy_form()
        self.ex = ExplicitDynamics(
            u, self.internal_form, energy,
            areal_density_kg_per_m2=cfg.areal_density_kg_per_m2,
            state=mat if incremental else None,
            cell_stiffness=mat.membrane_stiffness() if cfg.stable_step == "altitude" else None,
            cell_frequency_sq=mat.membrane_frequency_bound() if cfg.stable_step == "yarns" else None,
            tools=contacts,
            penalty_factor=cfg.penalty_factor, slip_velocity_m_per_s=0.01 * cfg.speed,
            friction_cap=cfg.friction_cap, friction_law=cfg.friction_law,
            damping_per_s=cfg.damping, mass_scaling=cfg.mass_scaling, fixed=fixed(V),
            gravity_m_per_s2=(0.0, 0.0, -9.81 if cfg.gravity else 0.0),
            dt_factor=cfg.dt_factor, reference_speed_m_per_s=cfg.speed,
            min_dt_ratio=cfg.min_dt_ratio, contact_margin_m=contact_margin_m,
            bending_rigidity_Nm=mat.facet_bending_Nm,
            bending_frequency_factor=energies.HINGE_FREQUENCY_FACTOR)
        self._weigh_holders(contacts, cfg)
        self.stroke_s = stroke_s
        self.t_end = stroke_s + cfg.hold
        need = self.t_end / self.ex.dt
        if need > cfg.max_steps:
            raise ValueError(f"max_steps: the stroke and the hold ({self.t_end:.4g} s) need about "
                             f"{need:.3g} steps at the stable step {self.ex.dt:.3g} s, more than "
                             f"max_steps = {cfg.max_steps}; shorten hold, raise speed or "
                             "mass_scaling, or raise max_steps")
        self.angle_q = mat.qmap.function((), "yarn_angle_deg")
        self.angle_c = mat.qmap.compile(mat.yarn_angle_deg())

    def _weigh_holders(self, contacts, cfg):
        """Blank holders become rigid bodies of holder_mass_factor × the sheet's mass over
        their footprint (the whole sheet's if none is over it), their force ramped up over the
        tools' speed ramp."""
        if cfg.holder_mass_factor <= 0:
            return
        ex = self.ex
        for tc in contacts:
            h = tc.tool
            if isinstance(h, T.BlankHolder) and h.mass is None:
                over = h.in_footprint(ex.positions()[:, :2])
                m = self.comm.allreduce(float(ex.m[over].sum()), op=MPI.SUM)
                h.set_mass(cfg.holder_mass_factor * (m if m > 0 else ex.total_mass),
                           force_ramp_s=cfg.ramp)

    def progress(self, r):
        """The log line of a record (every 20th record)."""
        forces = ", ".join(f"F_{k},z = {f[2]:.4g} N" for k, f in r.tool_force.items())
        self.log(f"step {r.step:7d} t = {r.t * 1e3:7.2f} ms  dt = {r.dt:.3g} s  U = {r.internal:.4g} J  "
                 f"K = {r.kinetic:.3g} J  W_tool = {r.tool_work:.4g} J  {forces}")

    def run(self, out=None):
        """The stroke (at the stroke's damping), then the hold (at the hold's); XDMF frames in
        ``out``. On ExplicitInstability or an interrupt the last state is written (drape.xdmf,
        unstable_state.npz / last_state.npz)."""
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
                self.progress(r)
            if xf is not None and (r.step // rec_every) % max(1, frame_every // rec_every) == 0:
                self.dg0(self.mat.yarn_angle_deg(), out=self.angle_dg0)
                xf.write_function(self.u, r.t)
                xf.write_function(self.angle_dg0, r.t)
                frames.append(r.t)
        try:
            if self.hold_damping != ex.damping:
                # the stroke with the stroke's damping, then the hold with its own
                ex.run(self.stroke_s, record_every=rec_every, on_record=on_record)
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

    def gather_cells(self):
        """On rank 0: reference and current vertex coordinates (nc, 3, 3) and angles (nc,)."""
        q = self.mat.qmap
        q.evaluate(self.angle_c, self.angle_q)
        ang = q.values(self.angle_q).reshape(-1)
        ref, cur = post.cell_vertices(self.u)
        return post.gather_rows(self.comm, (ref, cur, ang))

    def solver_results(self) -> dict:
        """The run's figures every forming case reports (on every rank): penetration, energy
        balance, time steps, rest at the end, wall time."""
        ex = self.ex
        end = self.history[-1]
        out = {"penetration_max_mm": {k: max(0.0, -g) * 1e3 for k, g in end.min_gap.items()}}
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


# ------------------------------------------------------------------ a blank in a press
#: symmetry of a press model: none, or a quarter (planes x = 0 and y = 0)
SYMMETRIES = ("none", "quarter")


def _optional_path(value):
    """A file path (str) or None."""
    if value is None or (isinstance(value, str) and value.strip().lower() in ("", "none")):
        return None
    if not isinstance(value, (str, bytes)) and not hasattr(value, "__fspath__"):
        raise ValueError(f"expected a file path, got {value!r}")
    return str(value)


def path_option(help):
    """An optional file-path field."""
    return option(None, help, parse=_optional_path)


@dataclasses.dataclass(frozen=True)
class PressOptions(FormingOptions):
    """A blank from an outline (meshes.outline_blank) between a punch, a die and an optional
    holder: the settings every press case shares."""
    blank_outline: str = option("rectangle", "blank outline", choices=("rectangle", "circle",
                                                                      "polygon", "file"))
    blank_width_m: float = option(0.32, "rectangle blank's side along x", unit="m", lo=1e-3, hi=10.0)
    blank_length_m: float = option(0.32, "rectangle blank's side along y", unit="m", lo=1e-3, hi=10.0)
    blank_radius_m: float = option(0.16, "circular blank's radius", unit="m", lo=1e-3, hi=10.0)
    blank_centre_m: tuple = option((0.0, 0.0), "centre (x y) of a rectangle or circle blank",
                                   unit="m", lo=-10.0, hi=10.0, numbers=True)
    blank_vertices_m: tuple = option((), "polygon blank's vertices x0 y0 x1 y1 ...", unit="m",
                                     lo=-10.0, hi=10.0, numbers=True)
    blank_file: str = path_option("blank outline as a gmsh geometry (.geo, .step, .brep; one "
                                  "planar surface; meshed free)")
    spacing_m: float = option(0.0064, "blank mesh size (the lattice's square side)", unit="m",
                              lo=2e-4, hi=0.5)
    warp_angle_deg: float = option(0.0, "warp direction from the x axis", unit="deg", lo=-180.0,
                                   hi=180.0)
    blank_mesh: str = option("aligned", "blank mesh: aligned (a lattice along the yarns, "
                             "clipped to the outline without slivers) or free (gmsh triangles; "
                             "they lock in shear)", choices=("aligned", "free"))
    symmetry: str = option("none", "symmetry: none, or quarter (the planes x = 0 and y = 0 hold "
                           "the blank's normal displacement; give the quarter's outline)",
                           choices=SYMMETRIES)
    punch_friction: float = option(0.2, "Coulomb friction punch/fabric", lo=0.0, hi=10.0)
    die_friction: float = option(0.2, "Coulomb friction die/fabric", lo=0.0, hi=10.0)
    holder_force: float = option(0.0, "blank-holder force on the model (0: no holder)",
                                 unit="N", lo=0.0, hi=1e6)
    holder_friction: float = option(0.2, "Coulomb friction holder/fabric", lo=0.0, hi=10.0)
    clearance_m: float = option(0.001, "the die's start above the blank (without a holder)",
                                unit="m", lo=0.0, hi=1.0)

    def blank_params(self, height_m):
        """The outline_blank parameters of this blank at ``height_m`` [m]."""
        p = {"outline": self.blank_outline, "spacing_m": self.spacing_m,
             "warp_angle_deg": self.warp_angle_deg, "mesh": self.blank_mesh, "height_m": height_m}
        if self.blank_outline == "rectangle":
            p.update(width_m=self.blank_width_m, length_m=self.blank_length_m,
                     centre_m=tuple(self.blank_centre_m))
        elif self.blank_outline == "circle":
            p.update(radius_m=self.blank_radius_m, centre_m=tuple(self.blank_centre_m))
        elif self.blank_outline == "polygon":
            v = self.blank_vertices_m
            if len(v) < 6 or len(v) % 2:
                raise ValueError(f"blank_vertices_m must be 3 or more (x, y) pairs [m], got "
                                 f"{len(v)} numbers")
            p.update(vertices_m=np.reshape(v, (-1, 2)).tolist())
        else:
            if self.blank_file is None:
                raise ValueError("blank_file must be given with blank_outline 'file'")
            p.update(geometry_file=self.blank_file)
        return p

    def check(self):
        super().check()
        if self.blank_outline == "polygon":
            self.blank_params(0.0)
        if self.blank_outline == "file" and self.blank_file is None:
            raise ValueError("blank_file must be given with blank_outline 'file'")

    def blank_box(self):
        """The flat blank's plan box (lower (2,), upper (2,)) [m]."""
        if self.blank_outline == "rectangle":
            c, h = np.asarray(self.blank_centre_m), 0.5 * np.array([self.blank_width_m, self.blank_length_m])
            return c - h, c + h
        if self.blank_outline == "circle":
            c = np.asarray(self.blank_centre_m)
            return c - self.blank_radius_m, c + self.blank_radius_m
        if self.blank_outline == "polygon":
            v = np.reshape(self.blank_vertices_m, (-1, 2))
            return v.min(axis=0), v.max(axis=0)
        return None


def _boundary_facets(mesh, marker):
    fdim = mesh.topology.dim - 1
    mesh.topology.create_connectivity(fdim, mesh.topology.dim)
    return dolfinx.mesh.locate_entities_boundary(mesh, fdim, marker)


class PressForming(ExplicitForming):
    """A blank of ``cfg`` (PressOptions) formed between ``punch_shape`` and ``die_shape`` (in
    their closed position; meshed shapes), with a holder over ``holder_footprint`` (a plan
    predicate) when ``cfg.holder_force`` > 0. Collective."""

    def __init__(self, cfg, fab, punch_shape, die_shape, holder_footprint=None,
                 comm=MPI.COMM_WORLD, contact_margin_m=None, holder_floor_z_m=None, log=None):
        from . import meshes
        log = log or (lambda m: None)
        c = fab.thickness_m
        self.press = pr = press(punch_shape, die_shape, c, speed_m_per_s=cfg.speed,
                                ramp_s=cfg.ramp, punch_friction=cfg.punch_friction,
                                die_friction=cfg.die_friction, holder_footprint=holder_footprint,
                                holder_force_N=cfg.holder_force,
                                holder_friction=cfg.holder_friction, clearance_m=cfg.clearance_m,
                                holder_floor_z_m=holder_floor_z_m, comm=comm)
        box = cfg.blank_box()
        if box is not None:
            for shape in (punch_shape, die_shape):
                if hasattr(shape, "check_covers"):
                    shape.check_covers(*box)
        for shape in (punch_shape, die_shape):
            for note in getattr(shape, "notes", ()):
                log(f"{getattr(shape, 'name', 'tool')}: {note}")
        sm = meshes.specimen_mesh("outline_blank", comm, **cfg.blank_params(pr.blank_z_m))
        self.punch, self.die, self.holder = pr.punch, pr.die, pr.holder
        symmetry, planes = [], []
        if cfg.symmetry == "quarter":
            tol = 1e-9 * max(cfg.spacing_m, 1.0)
            planes = [(0, lambda x: np.abs(x[0]) < tol), (1, lambda x: np.abs(x[1]) < tol)]
            facets = [_boundary_facets(sm.mesh, m) for _, m in planes]
            idx = np.concatenate(facets).astype(np.int32)
            val = np.concatenate([np.full(len(f), k + 1, dtype=np.int32) for k, f in enumerate(facets)])
            order = np.argsort(idx, kind="stable")
            tags = dolfinx.mesh.meshtags(sm.mesh, sm.mesh.topology.dim - 1, idx[order], val[order])
            ds = ufl.Measure("ds", domain=sm.mesh, subdomain_data=tags,
                             metadata={"quadrature_degree": 1})
            symmetry = [(ds(1), (1.0, 0, 0)), (ds(2), (0, 1.0, 0))]

        def fixed(V):
            X = V.tabulate_dof_coordinates()
            return [(np.flatnonzero(m(X.T)).astype(np.int32), k) for k, m in planes]
        super().__init__(sm, fab, cfg, pr.contacts, fixed, pr.stroke_s, comm,
                         bending_symmetry=symmetry, contact_margin_m=contact_margin_m, log=log)

    def part_results(self, out, lines, edge_points_m, edge_names, title, reference=None):
        """The run's figures with the formed part's (collective): the shear angle along
        ``lines`` ({name: plan polyline [m]}, sampled every half cell), the draw-in at the flat
        blank's ``edge_points_m`` named ``edge_names``, the largest shear; on rank 0 the charts
        and final_cells.npz in ``out``. reference(ref, cur, ang) -> (extra results, reference
        lines for the chart) adds what a case compares with (rank 0)."""
        from . import formed_part
        res = self.solver_results()
        data = self.gather_cells()
        if self.comm.rank == 0:
            ref, cur, ang = data
            h = self.cfg.spacing_m
            res["lines"] = formed_part.shear_along_lines(cur, ang, lines, 0.5 * h, reach_m=h)
            res["draw_in_m"] = dict(zip(edge_names, formed_part.draw_in(ref, cur, edge_points_m).tolist()))
            res["shear_max_deg"] = float(np.max(formed_part.shear_angle_deg(ang)))
            extra, ref_lines = reference(ref, cur, ang) if reference is not None else ({}, None)
            res.update(extra)
            formed_part.plot_part(out, {"current": cur, "angle_deg": ang}, res["lines"],
                                  self.history, title, reference_lines=ref_lines)
            np.savez(out / "final_cells.npz", reference=ref, current=cur, angle_deg=ang)
        return self.comm.bcast(res, root=0)
