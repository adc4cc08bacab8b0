"""Hemisphere draping (the paper's §3, case 4): explicit dynamics of the Table 2 blank between a
dome and a cavity, with the fishnet (kinematic) drape beside it.

Set-up (SI; choices the paper does not state are ours and documented here):
- Lower mould: hemisphere R = 97 mm on a flat base (z = 0), fixed, friction 0.2.
- Upper mould: hemispherical cavity R = 100 mm about the dome's centre (3 mm radial clearance,
  the paper's) in a block whose flat face stands ``gap`` = 0.7 mm above the base when closed (the
  fabric's 0.58 mm + 0.12 mm: our choice; the issue's uniform 3 mm gap lets the flange wrinkle
  freely), friction 0.5; it starts with its face on the blank (1 mm above it without a holder)
  and moves down by a C¹ ramped stroke, then holds.
- Blank holder (our choice: the Surrey rig has a loaded fabric holder, Dong, Lekakou & Bader,
  Composites A 31 (2000) 639, whose load the paper does not give): a rigid ring under the blank
  beyond 110 mm from the axis, pressing it against the upper mould's face with a constant
  300 N on the quarter model (1.2 kN on the blank; ~19 kPa on the clamped area at the start),
  friction 0.2, moving with the face (tools.BlankHolder). Without it nothing pulls the sheet
  onto the dome: it floats in the clearance and wrinkles, and the answer follows the path
  (docs/drape.md). ``--holder-force 0`` removes it.
- Blank: quarter of 320 × 320 mm (symmetry planes x = 0, y = 0), yarns along the edges, Table 2
  (Ẽa = Ẽg = 90 kN, Ẽb = 10 N, E_M = 0, c = 0.58 mm, spacing 6.25 mm), flat on the apex at the start;
  mid-surface contact offset c/2 from each mould. Areal density 0.8 kg/m², bending rigidity
  the shell's, Ẽa·c²/(12·s) = 0.404 N·m: what a shell of the law's material carries, as the
  paper's S3R shells do (``--bending dry``: a dry fabric's 2e-4 N·m, which wrinkles into the
  clearance instead of shearing; see fabric_dolfinx.sheet and docs/drape.md). After closing, a
  40 ms hold at a damping of 100/s brings the sheet to rest (dynamic relaxation; K/U ~ 3e-4).
  ``--yarn-bending B`` adds the yarns' in-plane (geodesic) bending (an option the paper's law
  has not; sheet.in_plane_yarn_bending_energy): with 0.1 N·m the twice-finer mesh (n = 50)
  runs to the end without shear locking (docs/drape.md, session 10).
  The law's total form by default; ``--form incremental``
  stores the yarn vectors and forces at the quadrature points, committed by the solver every
  step (U is then the internal force's work).
- Equator point on the diagonal (defined exactly): the point where the draped diagonal x = y
  crosses the equator circle in plan view (distance R + c/2 from the axis); the acute yarn angle
  there is interpolated linearly between the diagonal edges (each the mean of its two mirror
  cells). Apex: mean of the two cells at the apex. Flange minimum: cells whose current centroid is
  farther than R + c from the axis. Angles reported are acute (≤ 90°).
"""
from __future__ import annotations

import math
import time

import numpy as np
import ufl
import dolfinx
from mpi4py import MPI

from .. import compat, kinematic, meshing, params as P, post, sheet, tools as T
from ..material import FabricMaterial
from ..solvers.explicit import ExplicitDynamics, ExplicitInstability, ToolContact
from .common import facet_dofs

NAME = "hemisphere-drape"
SUMMARY = "Table 2 blank draped on a hemisphere by a cavity mould (explicit) + fishnet drape"

DOME_RADIUS_M = 0.097
CAVITY_RADIUS_M = 0.100
#: blank holder (our choice; see the module docstring): quarter-model force [N], ring inner
#: radius [m], friction coefficient
HOLDER_FORCE_N = 300.0
#: flange gap when closed [m]: the fabric's thickness (0.58 mm) plus 0.12 mm (our choice)
FLANGE_GAP_M = 0.0007
HOLDER_INNER_RADIUS_M = 0.110
HOLDER_FRICTION = 0.2
#: hold after closing [s] and its damping [1/s]: a dynamic relaxation that brings the sheet to
#: rest (K/U ~ 3e-4; the equator angle changes by < 0.1° from 40 to 50 ms at 100/s; 400/s
#: over-damps the soft shear modes and creeps, 20/s leaves the sheet moving: docs/drape.md)
HOLD_S = 0.04
HOLD_DAMPING_PER_S = 100.0
#: optional shear locking (--jamming-angle): Ẽb after the jamming angle [N] (the paper's bias
#: case, Table 1) and the width of a smooth switch [deg] (0: a sharp one, which has a potential)
JAMMED_SHEAR_RIGIDITY_N = 2.0e4
JAMMING_TRANSITION_DEG = 0.0


def bending_rigidity_Nm(value) -> float:
    """``--bending`` value: 'shell', 'dry' or a number [N·m] (see fabric_dolfinx.sheet)."""
    if isinstance(value, str) and value.strip().lower() in ("shell", "dry"):
        if value.strip().lower() == "dry":
            return sheet.TABLE2_BENDING_RIGIDITY_NM
        return float(np.mean(sheet.shell_bending_rigidities_Nm(P.table2_drape())))
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"--bending must be 'shell', 'dry' or a rigidity >= 0 [N·m], got {value!r}")


def _bending_arg(value):
    import argparse
    try:
        return bending_rigidity_Nm(value)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e))


def add_arguments(p):
    p.add_argument("--n", type=int, default=25, help="squares per quarter side (2n² triangles), default 25")
    p.add_argument("--speed", type=float, default=1.0, help="tool speed [m/s], default 1.0")
    p.add_argument("--ramp", type=float, default=0.01, help="speed ramp time [s], default 0.01")
    p.add_argument("--hold", type=float, default=HOLD_S,
                   help=f"hold after closing [s], default {HOLD_S}")
    p.add_argument("--mass-scaling", type=float, default=25.0, help="mass scaling factor >= 1, default 25")
    p.add_argument("--damping", type=float, default=20.0, help="mass-proportional damping [1/s], default 20")
    p.add_argument("--hold-damping", type=float, default=HOLD_DAMPING_PER_S,
                   help="damping during the hold [1/s] (dynamic relaxation towards rest), "
                        f"default {HOLD_DAMPING_PER_S:g}")
    p.add_argument("--bending", type=_bending_arg, default=bending_rigidity_Nm("shell"),
                   help="bending rigidity [N·m], or 'shell' (what a shell of the law's material "
                        "carries, as the paper's S3R shells: Ẽa·c²/(12·s) = 0.404 N·m; the "
                        "default) or 'dry' (a dry E-glass plain weave's cantilever value, "
                        "2e-4 N·m); 0 = membrane only")
    p.add_argument("--yarn-bending", type=float, default=0.0,
                   help="in-plane (geodesic) bending rigidity of the yarns [N·m] >= 0 "
                        "(sheet.in_plane_yarn_bending_energy; sets a length against mesh-scale "
                        "in-plane buckling of compressed yarns); default 0 (the paper's law)")
    p.add_argument("--compression", choices=sheet.COMPRESSION, default="full",
                   help="yarn compression: full (published law), none, softened")
    p.add_argument("--softening", type=float, default=0.1, help="compression factor for 'softened'")
    p.add_argument("--form", choices=("total", "incremental"), default="total",
                   help="law form: total (default, hyperelastic) or incremental (yarn vectors and "
                        "forces stored at the quadrature points, updated every step)")
    p.add_argument("--increment", choices=("log", "linear"), default="log",
                   help="strain increment of the incremental form (log exact, linear first order)")
    p.add_argument("--gap", type=float, default=FLANGE_GAP_M,
                   help=f"flange gap when closed [m] (face above the base), default {FLANGE_GAP_M:g}")
    p.add_argument("--cavity-radius", type=float, default=CAVITY_RADIUS_M,
                   help="upper mould cavity radius [m], default 0.100 (the paper's)")
    p.add_argument("--jamming-angle", type=float, default=None,
                   help="shear locking [deg]: Ẽb jumps from Table 2's 10 N to 2e4 N (the paper's "
                        "bias-case value) where the yarn angle closes below this, in (0, 90); "
                        "default none (Table 2)")
    p.add_argument("--rim-radius", type=float, default=0.0,
                   help="fillet radius [m] of the cavity's rim (where the cavity meets the flat "
                        "face); 0 = sharp, the paper's moulds as given; default 0")
    p.add_argument("--holder-force", type=float, default=HOLDER_FORCE_N,
                   help=f"blank-holder force on the quarter model [N], 0 = no holder; default {HOLDER_FORCE_N:g}")
    p.add_argument("--holder-radius", type=float, default=HOLDER_INNER_RADIUS_M,
                   help=f"inner radius of the holder ring [m], default {HOLDER_INNER_RADIUS_M:g}")
    p.add_argument("--holder-friction", type=float, default=HOLDER_FRICTION,
                   help=f"Coulomb friction holder/fabric, default {HOLDER_FRICTION:g}")
    p.add_argument("--penalty-factor", type=float, default=0.25, help="contact penalty k = factor·m·ω², default 0.25")
    p.add_argument("--dt-factor", type=float, default=0.9, help="Δt / stable estimate, default 0.9")
    p.add_argument("--min-dt-ratio", type=float, default=0.1,
                   help="stop when the stable Δt falls below this fraction of its initial value "
                        "(cells folding up), in [0, 1); 0 = never; default 0.1")
    p.add_argument("--contact-margin", type=float, default=None,
                   help="contact candidates: between full checks only nodes within this gap [m] "
                        "of a mould are checked (the forces are exactly those of a full check); "
                        "default half the smallest cell altitude, 0 = every node every step")
    p.add_argument("--no-gravity", action="store_true", help="switch gravity off")
    p.add_argument("--frames", type=int, default=10, help="XDMF frames over the run, default 10 (0: none)")
    p.add_argument("--kinematic-spacing", type=float, default=0.00625, help="fishnet spacing [m], default 6.25 mm")


def _check(args):
    if not (2 <= args.n <= 200):
        raise ValueError(f"--n must be in [2, 200], got {args.n}")
    for name in ("speed", "ramp", "hold", "gap", "cavity_radius"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {v}")
    if args.cavity_radius <= DOME_RADIUS_M + P.table2_drape().thickness_m * (1 - 1e-9):
        raise ValueError(f"--cavity-radius must exceed the dome radius + thickness = "
                         f"{DOME_RADIUS_M + P.table2_drape().thickness_m} m, got {args.cavity_radius}")
    ja = getattr(args, "jamming_angle", None)
    if ja is not None and not (math.isfinite(ja) and 0.0 < ja < 90.0):
        raise ValueError(f"--jamming-angle must be in (0, 90) deg, got {ja}")
    rim = getattr(args, "rim_radius", 0.0)
    if not (math.isfinite(rim) and 0 <= rim <= 0.02):
        raise ValueError(f"--rim-radius must be in [0, 0.02] m, got {rim}")
    if not (math.isfinite(args.holder_force) and args.holder_force >= 0):
        raise ValueError(f"--holder-force must be >= 0 N, got {args.holder_force}")
    if args.holder_force > 0 and not (args.cavity_radius < args.holder_radius <= 0.3):
        raise ValueError(f"--holder-radius must be in (cavity radius = {args.cavity_radius}, 0.3] m, "
                         f"got {args.holder_radius}")
    if not (math.isfinite(args.holder_friction) and args.holder_friction >= 0):
        raise ValueError(f"--holder-friction must be >= 0, got {args.holder_friction}")
    if args.mass_scaling < 1:
        raise ValueError(f"--mass-scaling must be >= 1, got {args.mass_scaling}")
    args.bending = bending_rigidity_Nm(args.bending)     # 'shell' / 'dry' given in code
    if not (math.isfinite(args.bending) and args.bending >= 0):
        raise ValueError(f"--bending must be 'shell', 'dry' or a rigidity >= 0 [N·m], got {args.bending}")
    yb = getattr(args, "yarn_bending", 0.0)
    if not (math.isfinite(yb) and yb >= 0):
        raise ValueError(f"--yarn-bending must be a rigidity >= 0 [N·m], got {yb}")
    if not (math.isfinite(args.damping) and args.damping >= 0):
        raise ValueError(f"--damping must be >= 0 [1/s], got {args.damping}")
    hd = getattr(args, "hold_damping", None)
    if hd is not None and not (math.isfinite(hd) and hd >= 0):
        raise ValueError(f"--hold-damping must be >= 0 [1/s], got {hd}")
    if not (0 < args.dt_factor <= 4):
        raise ValueError(f"--dt-factor must be in (0, 4], got {args.dt_factor}")
    mdr = getattr(args, "min_dt_ratio", 0.1)
    if not (math.isfinite(mdr) and 0 <= mdr < 1):
        raise ValueError(f"--min-dt-ratio must be in [0, 1), got {mdr}")
    form = getattr(args, "form", "total")
    if form not in ("total", "incremental"):
        raise ValueError(f"--form must be 'total' or 'incremental', got {form!r}")
    if form == "incremental" and args.compression != "full":
        raise ValueError(f"--form incremental needs --compression full (the stored yarn forces "
                         f"follow the published law), got --compression {args.compression}")
    if getattr(args, "increment", "log") not in ("log", "linear"):
        raise ValueError(f"--increment must be 'log' or 'linear', got {args.increment!r}")
    cm = getattr(args, "contact_margin", None)
    if cm is not None and not (math.isfinite(cm) and cm >= 0):
        raise ValueError(f"--contact-margin must be >= 0 [m], got {cm}")


class Drape:
    """Builds the model; ``run()`` integrates; ``results()`` post-processes (collective)."""

    def __init__(self, args, comm=MPI.COMM_WORLD, log=None):
        _check(args)
        self.args, self.comm = args, comm
        self.log = log or (lambda m: None)
        fab = P.table2_drape()
        ja = getattr(args, "jamming_angle", None)
        if ja is not None:
            fab = fab.replace(shear_yarn=P.JammingLaw(fab.shear_rigidity_N, JAMMED_SHEAR_RIGIDITY_N,
                                                      ja, JAMMING_TRANSITION_DEG))
        self.fab = fab
        c = fab.thickness_m
        self.c = c
        R = DOME_RADIUS_M
        z0 = R + 0.5 * c
        sm = meshing.specimen_mesh("drape_blank", comm, n=args.n, height_m=z0)
        self.sm, mesh = sm, sm.mesh
        self.mesh = mesh
        V = compat.functionspace(mesh, "Lagrange", 1, (3,))
        self.V = V
        u = dolfinx.fem.Function(V, name="displacement_m")
        self.u = u
        self.form = getattr(args, "form", "total")
        self.increment = getattr(args, "increment", "log")
        #: cavity rim fillet [m] and the collapsing-step guard (defaults for older arg sets)
        self.rim_radius = getattr(args, "rim_radius", 0.0)
        self.min_dt_ratio = getattr(args, "min_dt_ratio", 0.1)
        hd = getattr(args, "hold_damping", None)
        #: damping of the hold phase [1/s] (the stroke's unless --hold-damping is given)
        self.hold_damping = args.damping if hd is None else hd
        incremental = self.form == "incremental"
        mat = FabricMaterial(mesh, fab, u, form=self.form, increment=self.increment)
        self.mat = mat
        v = ufl.TestFunction(V)
        kin = mat.kin
        if incremental:
            # stored yarn vectors and forces, committed by the solver after every step; no
            # potential: U is the internal force's work (ExplicitDynamics energy="work")
            internal = ufl.inner(mat.piola, ufl.grad(v)) * mat.dx
            energy = None
        else:
            T_ = sheet.yarn_forces(kin, fab, args.compression, args.softening)
            from .. import law
            Pm = law.yarn_piola(kin, T_)
            internal = ufl.inner(Pm, ufl.grad(v)) * mat.dx
            energy = sheet.yarn_energy(kin, fab, args.compression, args.softening) * mat.dx
        if args.bending > 0:
            ds = ufl.Measure("ds", domain=mesh, subdomain_data=sm.facet_tags,
                             metadata={"quadrature_degree": 1})
            Eb = sheet.bending_energy(u, args.bending, symmetry=[(ds(sm.tags["sym_x"]), (1.0, 0, 0)),
                                                                 (ds(sm.tags["sym_y"]), (0, 1.0, 0))])
            internal = internal + ufl.derivative(Eb, u, v)
            if energy is not None:
                energy = energy + Eb
        #: in-plane yarn bending rigidity [N·m] (0: none, the paper's law)
        self.yarn_bending = getattr(args, "yarn_bending", 0.0)
        if self.yarn_bending > 0:
            Eg = sheet.in_plane_yarn_bending_energy(u, self.yarn_bending)
            internal = internal + ufl.derivative(Eg, u, v)
            if energy is not None:
                energy = energy + Eg
        self.internal_form = internal
        gap = args.gap
        holder = args.holder_force > 0
        # face on the blank's top (clamped from the start) with a holder, else 1 mm above it
        lift = z0 + 0.5 * c + (0.0 if holder else 0.001) - gap
        self.lower = T.RigidTool("lower", T.dome_on_base(R), friction=0.2)
        cavity = T.cavity_block(args.cavity_radius, gap, self.rim_radius)
        self.upper = T.RigidTool("upper", cavity, friction=0.5,
                                 motion=T.SmoothStroke(lift, args.speed, min(args.ramp, lift / args.speed)),
                                 initial_offset=(0.0, 0.0, lift))
        contacts = [ToolContact(self.lower, 0.5 * c), ToolContact(self.upper, 0.5 * c)]
        self.holder = None
        if holder:
            up = self.upper
            self.holder = T.BlankHolder("holder", lambda t: gap + up.translation(t)[2], up.velocity,
                                        args.holder_radius, args.holder_force,
                                        friction=args.holder_friction, comm=comm)
            contacts.append(ToolContact(self.holder, 0.5 * c))
        fixed = [(facet_dofs(V, sm.facet_tags, sm.tags["sym_x"]), 0),
                 (facet_dofs(V, sm.facet_tags, sm.tags["sym_y"]), 1)]
        self.ex = ExplicitDynamics(
            u, internal, "work" if incremental else energy,
            areal_density_kg_per_m2=sheet.TABLE2_AREAL_DENSITY, state=mat if incremental else None,
            cell_stiffness=sheet.membrane_stiffness(mat),
            tools=contacts,
            penalty_factor=args.penalty_factor, slip_velocity_m_per_s=0.01 * args.speed,
            damping_per_s=args.damping, mass_scaling=args.mass_scaling, fixed=fixed,
            gravity_m_per_s2=(0.0, 0.0, 0.0 if args.no_gravity else -9.81),
            dt_factor=args.dt_factor, reference_speed_m_per_s=args.speed,
            min_dt_ratio=self.min_dt_ratio,
            contact_margin_m=getattr(args, "contact_margin", None),
            bending_rigidity_Nm=args.bending + self.yarn_bending)
        self.t_end = self.upper.motion.duration_s + args.hold
        self.angle_q = mat.qmap.function((), "yarn_angle_deg")
        self.angle_c = mat.qmap.compile(mat.yarn_angle_deg())

    def run(self, out=None):
        ex, a = self.ex, self.args
        self.dt0, self.dt_est0 = ex.dt, ex.dt_estimate
        n_steps = self.t_end / ex.dt
        rec_every = max(1, int(n_steps / 200))
        frames = []
        xf = None
        if out is not None and a.frames > 0:
            xf = compat.xdmf_file(self.comm, out / "drape.xdmf")
            xf.write_mesh(self.mesh)
            self.dg0 = post.Projector(self.mesh, "DG0", dx=self.mat.dx)
            self.angle_dg0 = dolfinx.fem.Function(self.dg0.V, name="yarn_angle_deg")
            frame_every = max(1, int(n_steps / a.frames))
        t0 = time.perf_counter()

        def on_record(r):
            if not a.quiet and r.step % (rec_every * 20) == 0:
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
        except ExplicitInstability:
            # keep the last state for inspection (collective: every rank raises at the same step)
            if xf is not None:
                xf.write_function(self.u, ex.t)
                xf.close()
            if out is not None:
                data = self.gather_cells()
                if self.comm.rank == 0:
                    np.savez(out / "unstable_state.npz", reference=data[0], current=data[1],
                             angle_deg=data[2])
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
        nc = compat.num_owned_cells(self.mesh)
        cells = compat.cell_dofs(self.V)[:nc]
        X = self.V.tabulate_dof_coordinates()[:, :3]
        U = self.u.x.array.reshape(-1, 3)
        ref = X[cells]
        cur = ref + U[cells]
        g = [self.comm.gather(a_, root=0) for a_ in (ref, cur, ang)]
        if self.comm.rank != 0:
            return None
        return tuple(np.concatenate(x) for x in g)

    def results(self):
        ex = self.ex
        end = self.history[-1]
        data = self.gather_cells()
        out = None
        if self.comm.rank == 0:
            ref, cur, ang = data
            out = drape_measures(ref, cur, ang, DOME_RADIUS_M, self.c)
            out["diagonal_nodes"] = diagonal_node_gaps(ref, cur, DOME_RADIUS_M, self.c,
                                                       self.args.cavity_radius, self.args.gap)
            out["dome_gaps"] = dome_gaps(ref, cur, DOME_RADIUS_M, self.c)
            out["liftoff_polar_angle_deg"] = liftoff_polar_angle_deg(
                DOME_RADIUS_M, self.c, self.args.cavity_radius, self.args.gap)
            out["cells"] = {"reference": ref, "current": cur, "angle_deg": ang}
        out = self.comm.bcast(out, root=0)
        out["penetration_max_mm"] = {k: max(0.0, -g) * 1e3 for k, g in end.min_gap.items()}
        W = end.tool_work
        out["energy_end_J"] = end.as_dict()
        out["energy_balance_rel_tool_work"] = abs(end.balance) / W if W > 0 else float("nan")
        out["dt_s"] = {"initial": self.dt0, "initial_estimate": self.dt_est0, "final": ex.dt,
                       "final_estimate": ex.dt_estimate}
        out["steps"] = ex.step_count
        # at rest? K/U at the end (a quasi-static result wants it small; the default drape
        # ends at K/U ~ 2, most of K in the clamped flange: docs/drape.md)
        out["kinetic_over_internal_end"] = end.kinetic / end.internal if end.internal > 0 else float("nan")
        out["wall_time_s"] = self.wall
        out["time_per_step_ms"] = 1e3 * self.wall / max(1, ex.step_count)
        out["assembly_per_step_ms"] = 1e3 * ex.timing["assemble_s"] / max(1, ex.step_count)
        return out


def drape_measures(ref, cur, ang, R, c):
    """Equator angle on the diagonal, apex angle, flange/dome minima from gathered cells.

    The diagonal: the cell edges whose reference vertices lie on x = y; the angle of an edge is
    the mean of its two mirror cells (acute angle), placed at the edge's current midpoint. The
    equator point on the diagonal is where the draped diagonal crosses the equator circle in plan
    view, i.e. reaches the distance R + c/2 (the mid-surface on the dome's equator) from the axis;
    the angle there is interpolated linearly between the two edges that bracket it. (A plan
    position, not an arc length along the sheet: waves of the sheet in the gap lengthen the arc
    but not the plan distance. The fishnet's equator point is the same point of its net.)"""
    tol = 1e-9
    on_diag = np.abs(ref[:, :, 0] - ref[:, :, 1]) < tol            # (nc, 3)
    edge_cells = np.where(on_diag.sum(axis=1) == 2)[0]
    keys = {}
    for k in edge_cells:                       # two vertices on the diagonal: one edge
        idx = np.where(on_diag[k])[0]
        r0 = ref[k, idx, 0]
        key = round(float(r0.min()), 9)
        lo, hi = idx[np.argmin(r0)], idx[np.argmax(r0)]
        keys.setdefault(key, []).append((k, cur[k, lo], cur[k, hi]))
    s_keys = sorted(keys)
    acute = np.minimum(ang, 180.0 - ang)
    mids_ang, seg = [], []
    for key in s_keys:
        entries = keys[key]
        mids_ang.append(np.mean([acute[k] for k, _, _ in entries]))
        seg.append((entries[0][1], entries[0][2]))
    seg = np.array(seg)                                               # (ne, 2, 3)
    lengths = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    s_nodes = np.concatenate([[0.0], np.cumsum(lengths)])
    s_mid = 0.5 * (s_nodes[1:] + s_nodes[:-1])
    mid = seg.mean(axis=1)
    r_mid = np.hypot(mid[:, 0], mid[:, 1])
    polar = np.degrees(np.arctan2(r_mid, mid[:, 2]))
    mids_ang = np.array(mids_ang)
    r_eq = R + 0.5 * c
    eq = kinematic.at_first_crossing(r_mid, mids_ang, r_eq)
    centroid = cur.mean(axis=1)
    rc = np.hypot(centroid[:, 0], centroid[:, 1])
    at_apex = np.where(np.all(np.abs(ref[:, :, :2]).min(axis=1) < tol, axis=1)
                       & (np.linalg.norm(ref[:, :, :2], axis=2).min(axis=1) < tol))[0]
    flange = rc > R + c
    dome = rc < R
    return {"equator_diagonal_angle_deg": eq, "equator_plan_radius_m": r_eq,
            "apex_angle_deg": float(np.mean(acute[at_apex])),
            "min_angle_flange_deg": float(acute[flange].min()) if flange.any() else float("nan"),
            "min_angle_dome_deg": float(acute[dome].min()) if dome.any() else float("nan"),
            "diagonal": {"arc_m": s_mid, "plan_radius_m": r_mid, "polar_angle_deg": polar,
                         "angle_deg": mids_ang}}


def liftoff_polar_angle_deg(R, c, cavity_radius, flange_gap) -> float:
    """Polar angle [deg] where a taut sheet's mid-surface leaves the dome (closed form).

    The mid-surface lies at R + c/2 on the dome and passes the cavity's rim corner, the point
    P = (√(Rc² − g²), g) in a meridian plane, at c/2 (the sheet wraps under it). In tension the
    meridian between is the straight line tangent to the circle R + c/2 at polar angle θ_t and
    at c/2 from P on the dome's side: n(θ_t)·P = R + c, so θ_t = polar(P) − acos((R + c)/|P|).
    (The 2D meridian picture: a diagonal's meridian is not a geodesic of the bridge, but the
    bridge is a cone about the axis, so every meridian is a straight generator.)"""
    r_p = math.sqrt(cavity_radius ** 2 - flange_gap ** 2)
    P = math.hypot(r_p, flange_gap)
    return math.degrees(math.atan2(r_p, flange_gap) - math.acos((R + c) / P))


def bridge_gap_m(polar_deg, R, c, cavity_radius, flange_gap):
    """Gap [m] between the straight bridge of :func:`liftoff_polar_angle_deg` and the dome's
    mid-surface sphere R + c/2 at polar angle θ: (R + c/2)·(1/cos(θ − θ_t) − 1); 0 above θ_t."""
    th_t = liftoff_polar_angle_deg(R, c, cavity_radius, flange_gap)
    d = np.radians(np.maximum(np.asarray(polar_deg, dtype=float) - th_t, 0.0))
    return (R + 0.5 * c) * (1.0 / np.cos(d) - 1.0)


def diagonal_node_gaps(ref, cur, R, c, cavity_radius, flange_gap):
    """The draped diagonal's nodes (reference x = y) up to the cavity's rim, sorted by polar
    angle: polar angle [deg], gap of the node to the dome's mid-surface sphere |x| − (R + c/2)
    [m], and the closed-form straight bridge's gap at the same polar angle [m]."""
    X = cur.reshape(-1, 3)[np.abs(ref.reshape(-1, 3)[:, 0] - ref.reshape(-1, 3)[:, 1]) < 1e-9]
    X = np.unique(np.round(X, 12), axis=0)
    r = np.hypot(X[:, 0], X[:, 1])
    X = X[r <= math.sqrt(cavity_radius ** 2 - flange_gap ** 2) + c]
    pol = np.degrees(np.arctan2(np.hypot(X[:, 0], X[:, 1]), X[:, 2]))
    o = np.argsort(pol)
    pol, X = pol[o], X[o]
    return {"polar_angle_deg": pol, "gap_to_dome_m": np.linalg.norm(X, axis=1) - (R + 0.5 * c),
            "bridge_gap_m": bridge_gap_m(pol, R, c, cavity_radius, flange_gap)}


#: polar-angle bands [deg] of :func:`dome_gaps`
GAP_BANDS_DEG = (0.0, 40.0, 60.0, 75.0, 85.0)


def dome_gaps(ref, cur, R, c, bands_deg=GAP_BANDS_DEG, lifted_m=0.5e-3):
    """How far the sheet stands off the dome: for the nodes above the dome (plan radius < R),
    the gap |x| − (R + c/2) [m] of each, summarised per polar-angle band [lo, hi) (the last band
    up to 90°): the largest gap and the fraction of the band's nodes lifted by more than
    ``lifted_m`` [m]. Wrinkles and bulges in the clearance between dome and cavity (2.42 mm for
    the paper's moulds) show here; the fishnet lies on the dome everywhere."""
    X = np.unique(np.round(cur.reshape(-1, 3), 12), axis=0)
    r = np.hypot(X[:, 0], X[:, 1])
    X, r = X[r < R], r[r < R]
    gap = np.linalg.norm(X, axis=1) - (R + 0.5 * c)
    pol = np.degrees(np.arctan2(r, X[:, 2]))
    edges = list(bands_deg) + [90.0 + 1e-9]
    out = {"band_lo_deg": [], "band_hi_deg": [], "max_gap_m": [], "lifted_fraction": [],
           "lifted_threshold_m": lifted_m}
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (pol >= lo) & (pol < hi)
        out["band_lo_deg"].append(lo)
        out["band_hi_deg"].append(min(hi, 90.0))
        out["max_gap_m"].append(float(gap[m].max()) if m.any() else float("nan"))
        out["lifted_fraction"].append(float(np.mean(gap[m] > lifted_m)) if m.any() else float("nan"))
    return out


# ------------------------------------------------------------------------------------ plots
def _mirror(P):
    """The four symmetric copies of plan points (..., 2)."""
    out = []
    for sx in (1, -1):
        for sy in (1, -1):
            out.append(P * np.array([sx, sy]))
    return out


def plots(out, res, net, history, args):
    plt = post.plt()
    from matplotlib.collections import PolyCollection
    cur = res["cells"]["current"]
    # acute angle between the yarns: the mirrored quadrants shear the other way (θ ↔ 180° − θ)
    ang = np.minimum(res["cells"]["angle_deg"], 180.0 - res["cells"]["angle_deg"])
    vmin, vmax = 30.0, 90.0
    fig, axs = plt.subplots(1, 2, figsize=(12, 5.6))
    ax = axs[0]
    for Pm in _mirror(cur[:, :, :2] * 1e3):
        pc = PolyCollection(Pm, array=ang, cmap="viridis", edgecolors="none")
        pc.set_clim(vmin, vmax)
        ax.add_collection(pc)
    ax.set_title(f"FE drape (explicit), n = {args.n}: acute yarn angle [deg]", fontsize=10)
    ax2 = axs[1]
    X, Y = net.nodes[..., 0] * 1e3, net.nodes[..., 1] * 1e3
    acute = np.minimum(net.cell_angle_deg, 180.0 - net.cell_angle_deg)
    m = ax2.pcolormesh(X, Y, acute, cmap="viridis", vmin=vmin, vmax=vmax, shading="flat")
    ax2.set_title(f"fishnet drape, spacing {net.spacing_m * 1e3:g} mm: acute yarn angle [deg]", fontsize=10)
    for a_ in axs:
        t = np.linspace(0, 2 * np.pi, 200)
        a_.plot(97 * np.cos(t), 97 * np.sin(t), "w--", lw=0.8)
        a_.set_aspect("equal")
        a_.set_xlim(-230, 230)
        a_.set_ylim(-230, 230)
        a_.set_xlabel("x [mm]")
        a_.set_ylabel("y [mm]")
    fig.colorbar(m, ax=axs, shrink=0.8)
    fig.savefig(out / "yarn_angle_plan.png", dpi=110)
    plt.close(fig)

    # edge profile (Fig. 16): free edges of the blank in plan view
    ref = res["cells"]["reference"]
    Lq = ref[:, :, 0].max()
    fig, ax = plt.subplots(figsize=(6, 6))
    edge = (np.abs(ref[:, :, 0] - Lq) < 1e-9) | (np.abs(ref[:, :, 1] - Lq) < 1e-9)
    pts = cur[edge][:, :2] * 1e3
    for k, Pm in enumerate(_mirror(pts)):
        ax.plot(Pm[:, 0], Pm[:, 1], "b.", ms=3, label="FE edge" if k == 0 else None)
    B = np.concatenate([net.nodes[0, :], net.nodes[-1, :], net.nodes[:, 0], net.nodes[:, -1]])
    ax.plot(B[:, 0] * 1e3, B[:, 1] * 1e3, "r.", ms=2, label="fishnet edge")
    sq = 160 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]])
    ax.plot(sq[:, 0], sq[:, 1], "k-", lw=1, label="initial blank")
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(97 * np.cos(t), 97 * np.sin(t), "k--", lw=0.8, label="dome equator")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title("edge profile of the draped blank (plan view)")
    fig.savefig(out / "edge_profile.png", dpi=110)
    plt.close(fig)

    # yarn angle along the diagonal; the sheet's gap to the dome near its foot
    fig, (ax, axg) = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [3, 2]})
    d = res["diagonal"]
    R = DOME_RADIUS_M
    r = np.asarray(d["plan_radius_m"])             # the fishnet's meridian arc: on the dome
    arc = np.where(r < R, np.radians(d["polar_angle_deg"]) * R, 0.5 * math.pi * R + (r - R))
    ax.plot(arc * 1e3, d["angle_deg"], "o-", ms=3, label="FE")
    s, a = net.diagonal()
    ax.plot(s * 1e3, np.minimum(a, 180.0 - a), "-", label="fishnet")
    ax.axvline(0.5 * math.pi * R * 1e3, color="k", ls="--", lw=0.8, label="equator")
    ax.set_xlabel("meridian arc from the apex on the diagonal (on the base: πR/2 + r − R) [mm]")
    ax.set_ylabel("yarn angle [deg]")
    ax.legend()
    g = res["diagonal_nodes"]
    pol = np.asarray(g["polar_angle_deg"])
    axg.plot(pol, np.asarray(g["gap_to_dome_m"]) * 1e3, "o", ms=3, label="FE diagonal nodes")
    th = np.linspace(60.0, math.degrees(math.atan2(args.cavity_radius, args.gap)), 200)  # to the rim
    axg.plot(th, bridge_gap_m(th, R, P.table2_drape().thickness_m, args.cavity_radius, args.gap) * 1e3, "-",
             label=f"straight bridge from θ_t = {res['liftoff_polar_angle_deg']:.1f}°")
    axg.axhline(0.0, color="k", lw=0.6)
    axg.set_xlim(60.0, 91.0)
    axg.set_xlabel("polar angle [deg]")
    axg.set_ylabel("gap of the mid-surface to the dome [mm]")
    axg.set_title("the sheet leaves the dome (fishnet: 0)", fontsize=10)
    axg.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "diagonal_angle.png", dpi=110)
    plt.close(fig)

    # energies and tool force
    h = [r.as_dict() for r in history]
    t = np.array([r["t"] for r in h]) * 1e3
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    for key in ("internal", "kinetic", "penalty", "friction", "damping", "gravity_work", "tool_work"):
        axs[0].plot(t, [r[key] for r in h], label=key)
    axs[0].plot(t, [r["balance"] for r in h], "k--", label="balance")
    axs[0].set_xlabel("t [ms]")
    axs[0].set_ylabel("energy [J]")
    axs[0].legend(fontsize=7)
    axs[1].plot(t, [r["tool_force_N"]["upper"][2] for r in h], label="upper mould, F_z (up)")
    axs[1].plot(t, [-r["tool_force_N"]["lower"][2] for r in h], label="lower mould, −F_z (down)")
    axs[1].set_xlabel("t [ms]")
    axs[1].set_ylabel("force on the quarter model [N]")
    axs[1].legend()
    fig.tight_layout()
    fig.savefig(out / "energy_force.png", dpi=110)
    plt.close(fig)


def run(args, out, log):
    comm = MPI.COMM_WORLD
    t_start = time.perf_counter()
    side = kinematic.BLANK_SIDE_M
    net = kinematic.fishnet_drape(side_m=side, spacing_m=args.kinematic_spacing,
                                  dome_radius_m=DOME_RADIUS_M)
    kin_res = {"spacing_m": net.spacing_m, "wall_time_s": net.wall_time_s,
               "equator_diagonal_angle_deg": net.equator_diagonal_angle_deg(),
               "apex_angle_deg": net.apex_angle_deg(),
               "min_cell_angle_deg": float(np.nanmin(net.cell_angle_deg))}
    # the same net at the FE mesh's spacing, sampled as the FE result is (like for like)
    h_fe = 0.5 * side / args.n
    kin_res["equator_sampled_like_fe_deg"] = kinematic.fishnet_drape(
        side_m=side, spacing_m=h_fe, dome_radius_m=DOME_RADIUS_M).equator_diagonal_cell_angle_deg()
    kin_res["fe_spacing_m"] = h_fe
    log(f"fishnet: equator angle {kin_res['equator_diagonal_angle_deg']:.2f} deg (dome-side limit) in "
        f"{net.wall_time_s:.3f} s; sampled at the FE spacing {h_fe * 1e3:.3g} mm as the FE is: "
        f"{kin_res['equator_sampled_like_fe_deg']:.2f} deg")
    drape = Drape(args, comm, log)
    log(f"explicit: dt = {drape.ex.dt:.3g} s (estimate {drape.ex.dt_estimate:.3g} s), "
        f"t_end = {drape.t_end:.4g} s, ~{int(drape.t_end / drape.ex.dt)} steps")
    history = drape.run(out)
    res = drape.results()
    bare = drape.bare_assembly_time()
    if comm.rank == 0:
        plots(out, res, net, history, args)
        c = res["cells"]
        np.savez(out / "final_cells.npz", reference=c["reference"], current=c["current"],
                 angle_deg=c["angle_deg"])
    cells = res.pop("cells")
    res["bare_assembly_ms"] = 1e3 * bare
    res["step_over_bare_assembly"] = res["time_per_step_ms"] / res["bare_assembly_ms"]
    log(f"FE: equator {res['equator_diagonal_angle_deg']:.2f} deg, apex {res['apex_angle_deg']:.2f} deg, "
        f"flange min {res['min_angle_flange_deg']:.2f} deg; {res['steps']} steps in {res['wall_time_s']:.1f} s "
        f"({res['time_per_step_ms']:.3f} ms/step, bare assembly {1e3 * bare:.3f} ms)")
    if res["kinetic_over_internal_end"] > 0.1:
        log(f"note: the sheet is not at rest at the end (kinetic / internal energy = "
            f"{res['kinetic_over_internal_end']:.3g}): the angles are those of a moving sheet; a "
            f"longer --hold with --hold-damping (e.g. 400/s) relaxes it, see docs/drape.md")
    return {"config": {"n": args.n, "num_cells": 2 * args.n ** 2, "speed_m_per_s": args.speed,
                       "ramp_s": args.ramp, "hold_s": args.hold, "mass_scaling": args.mass_scaling,
                       "damping_per_s": args.damping, "bending_rigidity_Nm": args.bending,
                       "yarn_bending_Nm": drape.yarn_bending,
                       "hold_damping_per_s": drape.hold_damping,
                       "compression": args.compression, "softening": args.softening,
                       "gap_m": args.gap, "penalty_factor": args.penalty_factor,
                       "dt_factor": args.dt_factor, "min_dt_ratio": drape.min_dt_ratio,
                       "gravity": not args.no_gravity,
                       "areal_density_kg_per_m2": sheet.TABLE2_AREAL_DENSITY,
                       "dome_radius_m": DOME_RADIUS_M, "cavity_radius_m": args.cavity_radius,
                       "rim_radius_m": drape.rim_radius,
                       "friction": {"upper": 0.5, "lower": 0.2}, "form": drape.form,
                       "increment": drape.increment,
                       "params": drape.fab.as_dict()},
            "fe": res, "kinematic": kin_res,
            "history": [r.as_dict() for r in history],
            "num_cells_total": len(cells["angle_deg"]) if cells is not None else None,
            "wall_time_total_s": time.perf_counter() - t_start,
            "files": ["results.json", "yarn_angle_plan.png", "edge_profile.png", "diagonal_angle.png",
                      "energy_force.png", "final_cells.npz"] + (["drape.xdmf"] if args.frames > 0 else [])}


# ------------------------------------------------------------------------------------ study
#: quick: the default drape (passes) and the same at twice the stable step (stopped at once)
#: error against the paper's 35.2° (its S3R shells); the goal 3.8° is the issue's window's upper
#: edge, 39° (before session 9 the reference was the fishnet sampled alike, goal 2.5°: the rows of
#: docs/study.csv were measured so)
PAPER_EQUATOR_ANGLE_DEG = 35.2
STUDY = {
    "goal": 3.8,
    "error": "|FE equator angle on the diagonal − the paper's 35.2°| [deg]",
    "quick": [{"frames": 0}, {"frames": 0, "dt_factor": 2.0}],
    "full": [{"frames": 0, **o} for o in (
        {}, {"n": 12}, {"n": 50}, {"speed": 0.5}, {"speed": 2.0},
        {"holder_force": 0.0}, {"holder_force": 0.0, "gap": 0.003},      # no holder: path-dependent
        {"holder_force": 100.0}, {"holder_force": 1000.0},
        {"bending": 0.0}, {"bending": 0.0, "holder_force": 0.0},
        {"compression": "softened"}, {"compression": "none"},
        {"penalty_factor": 0.1}, {"penalty_factor": 0.5},
        {"mass_scaling": 100.0}, {"mass_scaling": 100.0, "speed": 2.0, "ramp": 0.005},
        {"n": 12, "mass_scaling": 100.0}, {"dt_factor": 2.0},
        {"bending": 2e-4}, {"bending": 2e-4, "hold": 0.01, "hold_damping": 20.0},
        {"hold": 0.01, "hold_damping": 20.0}, {"n": 35}, {"n": 50, "jamming_angle": 20.0},
        {"rim_radius": 0.003}, {"yarn_bending": 0.1}, {"n": 35, "yarn_bending": 0.1},
        {"n": 50, "yarn_bending": 0.1})]
            # the scatter under small changes of the path (time step), bending on and off
            + [{"frames": 0, "dt_factor": f, **b} for b in ({}, {"bending": 0.0})
               for f in (0.7, 0.8, 0.85)],
}


def metrics(res: dict):
    """(error [deg], status) of one drape run (see STUDY)."""
    fe = res.get("fe", {})
    eq, ref = fe.get("equator_diagonal_angle_deg"), PAPER_EQUATOR_ANGLE_DEG
    if eq is None or not math.isfinite(eq):
        return None, "error"
    err = abs(eq - ref)
    if fe.get("energy_balance_rel_tool_work", 0.0) > 0.05:
        return err, "energy_blowup"
    if max(fe.get("penetration_max_mm", {}).values() or [0.0]) > 0.1:
        return err, "penetration"                      # beyond the 0.1 mm tolerance
    return err, "ok"
