"""Explicit central-difference dynamics of a sheet (vector P1 on a mesh) with rigid tools.

    M·a = f_grav − f_int(u) + f_contact(u, v, t) − c·M·v

with a lumped (row-sum) mass M from an areal density, the internal force assembled from a UFL
linear form (``assemble_vector``), penalty contact and Coulomb friction from
:class:`fabric_dolfinx.tools.RigidTool` (per node, vectorised) and mass-proportional damping c.
Leapfrog: v^{n+½} = v^{n−½} + ½(Δt_{n−½} + Δt_{n+½})·a^n, u^{n+1} = u^n + Δt_{n+½}·v^{n+½}.

Parallel: every rank updates its owned dofs, then ``scatter_forward`` refreshes the ghosts; the
internal force is assembled locally and its ghost contributions summed into the owners.

Stable step: Δt_est = 2/√(ω_m² + k/m), ω_m = 2·max_e c_e/h_e over the cells, c_e = √(k_e/ρ) with
k_e the current membrane stiffness [N/m] of cell e (a callable the caller gives: the solver knows
nothing of fabrics), h_e the smallest altitude of the current triangle, k/m the contact penalty
frequency (2·k/m when a tool such as a blank holder squeezes the sheet against another).
Instead of k_e the caller may give a bound of each cell's largest membrane ω² itself
(``cell_frequency_sq``; the material's follows the reference cell and the yarns, so a sheared
cell's short altitude does not shorten the step). A bending term of rigidity B [N·m]
(``bending_rigidity_Nm``) adds C_B·B/(ρ·h_e⁴) to each cell's ω², with C_B
(``bending_frequency_factor``) the bound of that energy's frequencies that its caller gives
(fabric_dolfinx.energies measures and tests it for the facet energies).
Δt = dt_factor·Δt_est, re-estimated every ``dt_update_every`` steps.

Contact candidates: a tool whose gap is bounded by the motion (``RigidTool.gap_bounded_by_motion``:
a rigidly translated shape with a 1-Lipschitz signed distance) is checked on all owned nodes only
every so often; in between only on the candidates, the nodes whose gap was ≤ ``contact_margin_m``
at that full check. A node's gap falls by at most its own travel plus the tool's translation
since then; the solver sums Δt·max|v| over its owned nodes and checks every node again once that
sum plus |Δx_tool| reaches half the margin (and at every recorded step, for the exact minimum
gap), so a node left out cannot be in contact: the forces are those of the full check.

Friction: ``friction_law="capped"`` is the tools' regularised Coulomb law
f_t = −μ|f_n|·v_t/√(|v_t|² + ε²) with each node's force capped at F·(m/Δt)·|v_t|;
``"elastic"`` is elastic stick (contact_kernel.elastic_friction): each node in contact with a
tool carries a stick displacement s [m] in the tool's tangent plane, grown by the last step's
tangential slip Δt·v_t, and feels −k_t·s, returned to the cone μ·|f_n| (then it slides with
exactly μ·|f_n|). k_t = friction_stiffness_factor × the node's normal penalty k (≤ k: the
stable step's contact bound covers it); a node leaving the contact forgets its s. A static load
below the cone is held with no creep and no step-dependent cap. D_f is the work of the friction
force on the sheet: it includes the spring's stored ½·k_t·|s|² (at most μ²·|f_n|²/(2·k_t)).

State: a material with a stored state (the law's incremental form, yarn vectors and forces at
the quadrature points) is passed as ``state``; its ``commit`` runs once per step, right after the
internal force at the new position u^n, so the next force is the increment from u^n.

Energy accounting (J): internal U (from an energy form, or with ``energy="work"`` the work of the
internal force summed by the trapezoidal rule, ½·(f^{n−1} + f^n)·(u^n − u^{n−1}), for a stored
stress without a potential: it counts from the start, so U = 0 there, and from one force
evaluation per step: a change of u made by hand between runs is not counted), kinetic K,
penalty E_pen, friction and damping dissipation D_f, D_d, gravity work W_g and tool work
W_tool; the balance W_tool + W_g − (U + K + E_pen + D_f + D_d) is reported. Instability: the kinetic energy exceeds
100 × max(work put in, ½·M·v_ref²) (energy growth, checked every ``check_every`` steps) or any
value is non-finite; :class:`ExplicitInstability` names Δt and the estimate.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import ufl
import dolfinx
from mpi4py import MPI

from .. import compat, interrupts
from .. import contact_kernel as CK
from .. import tools as T
from ..checks import positive as check_positive


#: the friction laws (module docstring)
FRICTION_LAWS = ("capped", "elastic")


class ExplicitInstability(RuntimeError):
    """The explicit integration blew up (energy growth or non-finite values)."""

    def __init__(self, msg, step, t, dt, dt_estimate, kind=None):
        super().__init__(msg)
        self.step, self.t, self.dt, self.dt_estimate = step, t, dt, dt_estimate
        #: "dt_exceeded" (Δt above the estimate), "energy_blowup" or "dt_collapsed"
        self.kind = kind or ("dt_exceeded" if dt > dt_estimate else "energy_blowup")


@dataclass
class ToolContact:
    """A tool in contact with the sheet: penalty stiffness from ``penalty_factor`` (k = factor·m·ω_m²
    per node at the start, ω_m the membrane frequency limit), offset [m] (half the thickness)."""
    tool: object
    offset_m: float = 0.0


@dataclass
class EnergyRecord:
    step: int
    t: float
    dt: float
    dt_estimate: float
    internal: float
    kinetic: float
    penalty: float
    friction: float
    damping: float
    gravity_work: float
    tool_work: float
    initial: float = 0.0                               # U + K (+ E_pen) at the start [J]
    tool_force: dict = field(default_factory=dict)     # name -> (3,) force on the tool [N]
    min_gap: dict = field(default_factory=dict)        # name -> min (d − offset) [m]

    @property
    def balance(self) -> float:
        """E_0 + W_tool + W_g − (U + K + E_pen + D_f + D_d) [J], E_0 the energy at the start."""
        return (self.initial + self.tool_work + self.gravity_work
                - (self.internal + self.kinetic + self.penalty + self.friction + self.damping))

    def as_dict(self):
        d = {k: getattr(self, k) for k in ("step", "t", "dt", "dt_estimate", "internal", "kinetic",
                                            "penalty", "friction", "damping", "gravity_work",
                                            "tool_work", "initial")}
        d["balance"] = self.balance
        d["tool_force_N"] = {k: np.asarray(v).tolist() for k, v in self.tool_force.items()}
        d["min_gap_m"] = dict(self.min_gap)
        return d




class ExplicitDynamics:
    """Central-difference integrator for a vector P1 Function ``u`` [m] on a (surface) mesh.

    internal_force : UFL linear form in a test function of u's space [N] (e.g. the material's
        internal_work plus bending), assembled every step.
    energy : UFL scalar form of the stored energy [J]; "work": the internal force's work since
        the start (module docstring); None: U reported as NaN.
    state : None, or an object with ``commit(check_finite=False)`` (a FabricMaterial with
        form="incremental"), committed once per step after the internal force.
    areal_density_kg_per_m2 : ρ [kg/m²] > 0; mass_scaling ≥ 1 multiplies it (Δt grows as √).
    cell_stiffness : callable -> (n_owned_cells,) current membrane stiffness [N/m] for Δt
        (ω_e² = 4·k_e/(ρ·h_e²)), or None with cell_frequency_sq.
    cell_frequency_sq : None, or a callable ρ [kg/m²] -> (n_owned_cells,) a bound of each cell's
        largest membrane ω² [1/s²] (e.g. FabricMaterial.membrane_frequency_bound), used instead
        of cell_stiffness.
    bending_rigidity_Nm : B [N·m] ≥ 0 of a bending term in the internal force, for Δt only, and
        bending_frequency_factor : C_B of its frequency bound ω² ≤ C_B·B/(ρ·h⁴) (the energy's
        own: e.g. energies.HINGE_FREQUENCY_FACTOR).
    tools : sequence of ToolContact. penalty_factor : contact penalty k = factor·m·ω_m² (> 0).
    slip_velocity_m_per_s : friction regularisation speed ε [m/s].
    friction_cap : F in (0, 2): each node's friction is capped at F·(m/Δt)·|v_t| (F = 1: the
        force that stops its sliding within one step; the explicit damper is stable below 2).
        Where the cap binds, friction depends on Δt: a smaller step or a larger F lifts it.
    friction_law : "capped" or "elastic" (module docstring). friction_stiffness_factor : k_t/k
        of the elastic law, in (0, 1].
    damping_per_s : mass-proportional damping c [1/s]. gravity_m_per_s2 : (3,) [m/s²].
    fixed : sequence of (block dof indices, component): velocity components held at zero.
    dt_factor : Δt = dt_factor·Δt_est (> 0; default 0.9). reference_speed_m_per_s : v_ref of the
        instability bound (e.g. the tool speed). min_dt_ratio : stop (ExplicitInstability, kind
        "dt_collapsed") when Δt_est falls below this fraction of its initial value (0: never).
    contact_margin_m : the candidate margin [m] (module docstring); None: half the smallest cell
        altitude at the start; 0: check every node at every step.
    """

    def __init__(self, u, internal_force, energy=None, *, areal_density_kg_per_m2, state=None,
                 cell_stiffness=None, cell_frequency_sq=None, tools=(), penalty_factor=0.25,
                 slip_velocity_m_per_s=1e-3, friction_cap=1.0, friction_law="capped",
                 friction_stiffness_factor=1.0,
                 damping_per_s=0.0, gravity_m_per_s2=(0.0, 0.0, -9.81), mass_scaling=1.0,
                 fixed=(), dt_factor=0.9, dt_update_every=100, check_every=10,
                 reference_speed_m_per_s=1.0, min_dt_ratio=0.1, contact_margin_m=None,
                 bending_rigidity_Nm=0.0, bending_frequency_factor=0.0):
        self.u = u
        V = u.function_space
        self.V = V
        mesh = V.mesh
        self.mesh, self.comm = mesh, mesh.comm
        if mesh.topology.dim != 2 or tuple(u.ufl_shape) != (mesh.geometry.dim,):
            raise ValueError("u must be a vector Function with gdim components on a 2D/surface mesh")
        if compat.element_degree(V) != 1:
            raise ValueError("ExplicitDynamics needs a P1 (degree 1) space: lumped mass, node contact")
        self.rho = check_positive("areal_density_kg_per_m2", areal_density_kg_per_m2)
        self.mass_scaling = check_positive("mass_scaling", mass_scaling)
        if self.mass_scaling < 1.0:
            raise ValueError(f"mass_scaling must be >= 1, got {mass_scaling}")
        self.penalty_factor = check_positive("penalty_factor", penalty_factor)
        self.eps_v = check_positive("slip_velocity_m_per_s", slip_velocity_m_per_s)
        self.friction_cap = float(friction_cap)
        if not 0.0 < self.friction_cap < 2.0:
            raise ValueError(f"friction_cap must be in (0, 2) (the explicit friction's stability "
                             f"bound), got {friction_cap!r}")
        if friction_law not in FRICTION_LAWS:
            raise ValueError(f"friction_law must be one of {FRICTION_LAWS}, got {friction_law!r}")
        self.friction_law = friction_law
        self.kt_factor = float(friction_stiffness_factor)
        if not 0.0 < self.kt_factor <= 1.0:
            raise ValueError(f"friction_stiffness_factor must be in (0, 1] (k_t/k: the stable "
                             f"step covers k), got {friction_stiffness_factor!r}")
        self.damping = check_positive("damping_per_s", damping_per_s, allow_zero=True)
        self.dt_factor = check_positive("dt_factor", dt_factor)
        self.v_ref = check_positive("reference_speed_m_per_s", reference_speed_m_per_s)
        self.dt_update_every = max(1, int(dt_update_every))
        self.check_every = max(1, int(check_every))
        g = np.asarray(gravity_m_per_s2, dtype=float).reshape(-1)
        if g.size != 3 or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity_m_per_s2 must be 3 finite numbers, got {gravity_m_per_s2!r}")
        self.gravity = g
        self.tools = list(tools)
        if (cell_stiffness is None) == (cell_frequency_sq is None):
            raise ValueError("give one of cell_stiffness (N/m per cell) and cell_frequency_sq "
                             "(a bound of ω² per cell) for the stable step")
        self.cell_stiffness, self.cell_frequency_sq = cell_stiffness, cell_frequency_sq
        self.bending = check_positive("bending_rigidity_Nm", bending_rigidity_Nm, allow_zero=True)
        self.bending_factor = check_positive("bending_frequency_factor", bending_frequency_factor,
                                             allow_zero=True)
        if self.bending > 0 and self.bending_factor == 0:
            raise ValueError("bending_rigidity_Nm > 0 needs bending_frequency_factor > 0 (the "
                             "bound C_B of the bending term's frequencies, from its energy)")

        self.bs = V.dofmap.index_map_bs
        self.n_own = V.dofmap.index_map.size_local
        self.form = compat.form(internal_force)
        if isinstance(energy, str) and energy != "work":
            raise ValueError(f"energy must be a UFL form, 'work' or None, got {energy!r}")
        self._work_mode = isinstance(energy, str)
        self.energy_form = compat.form(energy) if energy is not None and not self._work_mode else None
        if state is not None and not callable(getattr(state, "commit", None)):
            raise ValueError("state must have a commit(check_finite=...) method (e.g. a "
                             "FabricMaterial with form='incremental'), or be None")
        self.state = state
        self._force_step = None       # step count of the last new-position force evaluation
        self._W_int = 0.0             # local work of the internal force since the start [J]
        self._f_prev = self._u_prev = None
        self.f_int = dolfinx.fem.Function(V)
        self._Xall = V.tabulate_dof_coordinates()[:, :3].copy()     # owned + ghost nodes
        self.X0 = self._Xall[:self.n_own]
        # lumped mass: m_i = ∫ ρ φ_i dA (each component)
        w = ufl.TestFunction(V)
        mf = compat.form(self.rho * self.mass_scaling * sum(w[i] for i in range(self.bs))
                         * ufl.dx(domain=mesh))
        mass = dolfinx.fem.Function(V)
        compat.assemble_vector_into(mass.x.array, mf)
        compat.scatter_reverse_add(mass.x)
        self.m = mass.x.array.reshape(-1, self.bs)[:self.n_own, 0].copy()
        self.total_mass = self.comm.allreduce(float(self.m.sum()), op=MPI.SUM)
        self.free = np.ones((self.n_own, self.bs), dtype=bool)
        for dofs, comp in fixed:
            d = np.asarray(dofs, dtype=np.int64)
            self.free[d[d < self.n_own], comp] = False
        self._freef = self.free.astype(float)
        self._inv_m = 1.0 / self.m[:, None]
        self.cells = compat.cell_dofs(V)[:compat.num_owned_cells(mesh)]
        self.v = np.zeros((self.n_own, self.bs))
        self.t, self.step_count = 0.0, 0
        self.dt_estimate = self.estimate_dt(include_contact=False)
        omega_m = 2.0 / self.dt_estimate
        self.k_pen = self.penalty_factor * self.m * omega_m ** 2       # per node [N/m]
        self.dt_estimate = self.estimate_dt()
        self.dt_estimate0 = self.dt_estimate
        self.min_dt_ratio = check_positive("min_dt_ratio", min_dt_ratio, allow_zero=True)
        self.dt = self.dt_factor * self.dt_estimate
        self.acc = {"tool_work": 0.0, "friction": 0.0, "damping": 0.0}   # local sums
        self._last_contact = {}
        self._E0 = None
        self.history = []
        self.timing = {"assemble_s": 0.0, "step_s": 0.0, "steps": 0}
        # work arrays, reused every step
        shp = (self.n_own, self.bs)
        self._x, self._fc, self._a = np.empty(shp), np.empty(shp), np.empty(shp)
        self._t1, self._vn = np.empty(shp), np.empty(shp)
        self._stick, self._stick_dt = None, None
        # elastic friction: per tool the stick displacements (n_own, 3) [m] at the last step
        # and at this one (the step it belongs to, and the last step's length)
        self._elastic = self.friction_law == "elastic"
        if self._elastic:
            self._k_t = self.kt_factor * self.k_pen
            self._no_stick = np.zeros(self.n_own)    # the tools' own friction capped at zero
            self._slip = [[np.zeros(shp), np.zeros(shp)] for _ in self.tools]
            self._slip_step, self._slip_dt = self.step_count, 0.0
        # contact candidates (module docstring): per tool, None (always every node) or a state
        if contact_margin_m is None:
            h = self._min_altitude()
            contact_margin_m = 0.5 * h if math.isfinite(h) else 0.0
        self.contact_margin = check_positive("contact_margin_m", contact_margin_m, allow_zero=True)
        self._cand = [{} if (self.contact_margin > 0
                             and getattr(tc.tool, "gap_bounded_by_motion", False)) else None
                      for tc in self.tools]
        self._filtering = any(c is not None for c in self._cand)
        self._travel = 0.0            # Σ Δt·max|v| over the owned nodes since the start [m]

    # --------------------------------------------------------------------------- helpers
    @property
    def u_own(self):
        return self.u.x.array.reshape(-1, self.bs)[:self.n_own]

    def positions(self):
        """Current owned node positions (n_own, 3) [m]."""
        return self.X0 + self.u_own

    def _min_altitude(self) -> float:
        """Smallest altitude [m] of the current owned cells over all ranks."""
        arr = self.u.x.array.reshape(-1, self.bs)
        P = self._Xall[self.cells] + arr[self.cells]
        e = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 1], P[:, 0] - P[:, 2]], axis=1)
        A = 0.5 * np.linalg.norm(np.cross(e[:, 0], -e[:, 2]), axis=1)
        h = 2.0 * A / np.linalg.norm(e, axis=2).max(axis=1)
        return self.comm.allreduce(float(h.min()) if h.size else math.inf, op=MPI.MIN)

    def estimate_dt(self, include_contact=True) -> float:
        """Stable Δt estimate [s] from the current cell stiffness and altitudes (global min)."""
        arr = self.u.x.array.reshape(-1, self.bs)
        P = self._Xall[self.cells] + arr[self.cells]           # (nc, 3, 3)
        e = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 1], P[:, 0] - P[:, 2]], axis=1)
        L = np.linalg.norm(e, axis=2)
        A = 0.5 * np.linalg.norm(np.cross(e[:, 0], -e[:, 2]), axis=1)
        h = 2.0 * A / L.max(axis=1)
        rho = self.rho * self.mass_scaling
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.cell_frequency_sq is not None:
                om2_e = np.maximum(np.asarray(self.cell_frequency_sq(rho), dtype=float).reshape(-1), 0.0)
            else:
                k = np.asarray(self.cell_stiffness(), dtype=float).reshape(-1)
                om2_e = 4.0 * np.maximum(k, 0.0) / (rho * h ** 2)
            if self.bending > 0:
                om2_e = om2_e + self.bending_factor * self.bending / (rho * h ** 4)
            om = np.sqrt(om2_e)
        om_loc = float(np.max(om)) if om.size else 0.0
        if not math.isfinite(om_loc):
            om_loc = math.inf
        om2 = self.comm.allreduce(om_loc, op=MPI.MAX) ** 2
        if include_contact and self.tools:
            kc = float(np.max(self.k_pen / self.m)) if self.m.size else 0.0
            # a node squeezed between two tools (a blank holder and a face) sees 2·k
            sides = 2.0 if any(getattr(tc.tool, "squeezes_sheet", False) for tc in self.tools) else 1.0
            om2 += sides * self.comm.allreduce(kc, op=MPI.MAX)
        return 2.0 / math.sqrt(om2) if om2 > 0 else math.inf

    def internal_force(self):
        """Assemble f_int(u) (owned rows, (n_own, bs)) [N]."""
        t0 = time.perf_counter()
        x = self.f_int.x
        x.array[:] = 0.0
        compat.assemble_vector_into(x.array, self.form)
        compat.scatter_reverse_add(x)
        self.timing["assemble_s"] += time.perf_counter() - t0
        return x.array.reshape(-1, self.bs)[:self.n_own]

    def internal_energy(self) -> float:
        if self._work_mode:
            return self.comm.allreduce(self._W_int, op=MPI.SUM)
        if self.energy_form is None:
            return float("nan")
        return self.comm.allreduce(dolfinx.fem.assemble_scalar(self.energy_form), op=MPI.SUM)

    def _acceleration(self, u_own, v, full=True):
        """a^n from u^n and v^{n−½} (damping and friction explicit); fixed components zeroed.

        The result lives in a work array, valid until the next call. full: check every node
        against every tool (else only the candidates where allowed)."""
        x = np.add(self.X0, u_own, out=self._x)
        fint = self.internal_force()
        if self.step_count != self._force_step:          # a new position u^n (once per step)
            self._force_step = self.step_count
            if self._work_mode:
                if self._f_prev is None:
                    self._f_prev, self._u_prev = fint.copy(), u_own.copy()
                else:
                    self._W_int += 0.5 * float(np.sum((self._f_prev + fint) * (u_own - self._u_prev)))
                    self._f_prev[:] = fint
                    self._u_prev[:] = u_own
            if self.state is not None:
                self.state.commit(check_finite=False)
        fc, contacts = self._contact(x, v, self.t, full)
        # a = g + (f_c − f_int)/m − c·v, in place (the same operations in the same order)
        a = np.subtract(fc, fint, out=self._a)
        a *= self._inv_m
        a += self.gravity
        a -= np.multiply(v, self.damping, out=self._t1)
        a *= self._freef
        return a, contacts

    def _contact(self, x, v, t, full=True):
        fc = self._fc
        fc.fill(0.0)
        out = {}
        if self._elastic:
            stick = self._no_stick
            if self.step_count != self._slip_step:  # a new step: this one's s becomes the last's
                self._slip_step = self.step_count
                for pair in self._slip:
                    pair.reverse()
        else:
            if self._stick_dt != self.dt:
                self._stick, self._stick_dt = self.friction_cap * self.m / self.dt, self.dt
            stick = self._stick
        for j, (tc, cand) in enumerate(zip(self.tools, self._cand)):
            tool = tc.tool
            c = None
            if cand is not None and not full and cand.get("use"):
                dT = tool.translation(t) - cand["translation"]
                moved = self._travel - cand["travel"] + math.sqrt(float(dT @ dT))
                if moved < 0.5 * self.contact_margin:
                    idx = cand["index"]
                    if idx.size:
                        c = tool.contact(x, v, t, self.k_pen, tc.offset_m, self.eps_v,
                                         stick_limit=stick, nodes=idx)
                    else:
                        z = np.zeros((0, 3))
                        c = T.ContactForces(idx, z, z, np.zeros(0), 0.0, gap_index=idx,
                                            num_nodes=x.shape[0])
            if c is None:
                c = tool.contact(x, v, t, self.k_pen, tc.offset_m, self.eps_v, stick_limit=stick)
                if cand is not None:                 # a full check: new candidates
                    idx = (c.gap <= self.contact_margin).nonzero()[0]
                    if c.gap_index is not None:
                        idx = c.gap_index[idx]
                    cand["index"] = idx
                    # worth it only when they are a small part (a gather costs as much as a check)
                    cand["use"] = idx.size <= 0.5 * x.shape[0]
                    cand["translation"] = np.array(tool.translation(t), dtype=float)
                    cand["travel"] = self._travel
            if self._elastic and tool.friction > 0:
                s_old, s_new = self._slip[j]
                s_new.fill(0.0)
                if c.index.size:
                    fric, f = CK.elastic_friction(c.index, c.normal_pen, v, tool.velocity(t),
                                                  tool.friction, self._k_t, s_old, s_new,
                                                  self._slip_dt)
                    c.set_friction(fric, f)
            if c.index.size:
                CK.scatter_add(fc, c.index, c.force_pen)
            out[tool.name] = c
        return fc, out

    # ----------------------------------------------------------------------------- stepping
    def record(self) -> EnergyRecord:
        """Energies at the current step (collective). The minimum gaps are those of the last
        contact evaluation: exact after a full check, as at every step the solver records."""
        c = self._last_contact
        m = self.m[:, None]
        loc = np.array([getattr(self, "_K_loc", 0.0),
                        sum(ci.penalty_energy for ci in c.values()),
                        self.acc["friction"], self.acc["damping"],
                        float(np.sum(m * self.u_own * self.gravity)), self.acc["tool_work"]])
        glob = self.comm.allreduce(loc, op=MPI.SUM)
        forces, gaps = {}, {}
        for tc in self.tools:
            name = tc.tool.name
            ci = c.get(name)
            f = -ci.force_pen.sum(axis=0) if ci is not None else np.zeros(3)
            forces[name] = self.comm.allreduce(f, op=MPI.SUM)
            gmin = float(ci.gap.min()) if ci is not None and ci.gap.size else math.inf
            gaps[name] = self.comm.allreduce(gmin, op=MPI.MIN)
        rec = EnergyRecord(self.step_count, self.t, self.dt, self.dt_estimate,
                           self.internal_energy(), *glob, tool_force=forces, min_gap=gaps)
        if self._E0 is None:
            self._E0 = rec.internal + rec.kinetic + rec.penalty
        rec.initial = self._E0
        return rec

    def _instability(self, reason, kind=None):
        msg = (f"explicit dynamics unstable at step {self.step_count} (t = {self.t:.6g} s): {reason}; "
               f"dt = {self.dt:.4g} s, stable estimate = {self.dt_estimate:.4g} s "
               f"(dt/estimate = {self.dt / self.dt_estimate:.3g})")
        raise ExplicitInstability(msg, self.step_count, self.t, self.dt, self.dt_estimate, kind)

    def run(self, t_end, record_every=None, on_record=None, max_steps=None):
        """Integrate to ``t_end`` [s]; a record every ``record_every`` steps (and at the end).

        Returns the list of EnergyRecord (also in ``self.history``)."""
        t_end = float(t_end)
        dt_prev = getattr(self, "_dt_prev", None)
        m = self.m[:, None]
        c = self.damping
        u = self.u
        arr = u.x.array.reshape(-1, self.bs)
        nloc = self.n_own
        v = self.v
        t_wall = time.perf_counter()
        for cand in self._cand:            # u may have been changed between runs: check all nodes
            if cand is not None:
                cand.clear()
        t1 = self._t1
        while self.t < t_end - 1e-15 and (max_steps is None or self.step_count < max_steps):
            n = self.step_count
            if n % self.dt_update_every == 0 and n > 0:
                self.dt_estimate = self.estimate_dt()
                self.dt = self.dt_factor * self.dt_estimate
                if self.dt_estimate < self.min_dt_ratio * self.dt_estimate0:
                    self._instability(
                        f"the stable time step collapsed to {self.dt_estimate / self.dt_estimate0:.3g} "
                        f"× its initial {self.dt_estimate0:.4g} s (below min_dt_ratio = "
                        f"{self.min_dt_ratio:g}): cells degenerate, e.g. yarns that carry no "
                        f"compression fold up", kind="dt_collapsed")
            dt = min(self.dt, t_end - self.t) if t_end - self.t > 1e-3 * self.dt else self.dt
            # at the first step v holds v^0 (start from rest or a given velocity): half step
            dtp = 0.0 if dt_prev is None else dt_prev
            recording = bool(record_every and n % record_every == 0) or self._E0 is None
            self._slip_dt = dtp                     # the slip since the last step: Δt·v^{n−½}
            a, contacts = self._acceleration(arr[:nloc], v, full=recording)
            v_n = np.add(v, np.multiply(a, 0.5 * dtp, out=t1), out=self._vn)   # v at t_n (energies)
            # work / dissipation over the step (rates at t_n times the mean step)
            hdt = 0.5 * (dtp + dt)
            for ci_tool in self.tools:
                tl = ci_tool.tool
                ci = contacts[tl.name]
                vt = tl.velocity(self.t)
                if ci.index.size:
                    self.acc["tool_work"] += hdt * float((ci.force_pen @ vt).sum())
                    if tl.friction > 0:
                        self.acc["friction"] -= hdt * float(
                            (ci.friction_pen * (v_n.take(ci.index, axis=0) - vt)).sum())
            if c > 0:
                self.acc["damping"] += hdt * c * float(np.einsum("i,ij,ij->", self.m, v_n, v))
            self._last_contact = contacts
            dv = np.multiply(a, hdt, out=t1)        # a is zero on fixed components
            if recording:
                v_next = v + dv
                # kinetic energy at t_n as ½·m·v^{n−½}·v^{n+½}: with U it is the energy leapfrog
                # conserves exactly for a linear system (½·m·v_n² oscillates by O((ω·Δt)²))
                # (at the start v^{∓½} = v^0 ∓ ½Δt·a^0)
                v_prev = v if dt_prev is not None else v - hdt * a
                self._K_loc = 0.5 * float(np.sum(m * v_prev * v_next))
                rec = self.record()
                self.history.append(rec)
                if on_record is not None:
                    on_record(rec)
            v += dv                                 # v^{n+½}
            arr[:nloc] += np.multiply(v, dt, out=t1)
            u.x.scatter_forward()
            if self._filtering and nloc:
                self._travel += dt * math.sqrt(float(np.einsum("ij,ij->i", v, v).max()))
            self.t += dt
            self.step_count += 1
            dt_prev = dt
            if self.step_count % self.check_every == 0:
                self._check(v)
        self._dt_prev = dt_prev
        self.timing["step_s"] += time.perf_counter() - t_wall
        self.timing["steps"] = self.step_count
        # final record with the forces and the velocity at the end state
        self._slip_dt = dt_prev or 0.0
        a, self._last_contact = self._acceleration(arr[:nloc], v)
        v_next = v + (dt_prev or 0.0) * a
        self._K_loc = 0.5 * float(np.sum(m * v * v_next))
        rec = self.record()
        self.history.append(rec)
        if on_record is not None:
            on_record(rec)
        return self.history

    def _check(self, v):
        K = 0.5 * float(np.sum(self.m[:, None] * v * v))
        fin = bool(np.isfinite(K)) and bool(np.all(np.isfinite(self.u_own)))
        W = self.acc["tool_work"] + float(np.sum(self.m[:, None] * self.u_own * self.gravity))
        loc = np.array([K if np.isfinite(K) else np.inf, W if np.isfinite(W) else 0.0,
                        0.0 if fin else 1.0, 1.0 if interrupts.pending() else 0.0])
        K, W, bad, sig = self.comm.allreduce(loc, op=MPI.SUM)
        if sig:                                  # every rank at this step: all raise here
            interrupts.check(self.comm, f"at explicit step {self.step_count} (t = {self.t:.6g} s)")
        if bad or not np.isfinite(K):
            self._instability("non-finite displacement or velocity")
        bound = 100.0 * max(abs(W), 0.5 * self.total_mass * self.v_ref ** 2)
        if K > bound:
            self._instability(f"kinetic energy {K:.3g} J exceeds 100 × max(work in, ½·M·v_ref²) = {bound:.3g} J")
