"""Explicit dynamics: lumped mass, energy conservation, instability detection, contact equilibrium,
bending energy against the closed form, and the same answer on a distributed and a serial mesh."""
import math

import numpy as np
import pytest
import ufl
import dolfinx
from mpi4py import MPI

from fabric_dolfinx import compat, energies, meshes, params as P, tools as T
from fabric_dolfinx.material import FabricMaterial
from fabric_dolfinx.solvers.explicit import ExplicitDynamics, ExplicitInstability, ToolContact

RHO = 0.8


def make(comm, n=4, side=0.04, bending=2e-4, height=0.0):
    sm = meshes.specimen_mesh("drape_blank", comm, n=n, side_m=side, height_m=height)
    V = compat.functionspace(sm.mesh, "Lagrange", 1, (3,))
    u = dolfinx.fem.Function(V)
    mat = FabricMaterial(sm.mesh, P.table2_drape(shear_regularisation_N_per_m=50.0), u)
    v = ufl.TestFunction(V)
    Eb = energies.hinge_bending_energy(u, bending)
    L = mat.internal_work(v) + ufl.derivative(Eb, u, v)
    U = mat.energy_density() * mat.dx + Eb
    return sm, V, u, mat, L, U


def stretch(u, eps):
    """u = eps·(x, y, 0) on the owned and ghost dofs."""
    x = u.function_space.tabulate_dof_coordinates()
    a = u.x.array.reshape(-1, 3)
    a[:, 0] = eps * x[:, 0]
    a[:, 1] = -0.5 * eps * x[:, 1]


def test_lumped_mass_is_the_areal_density_times_area(comm):
    sm, V, u, mat, L, U = make(comm)
    ex = ExplicitDynamics(u, L, U, areal_density_kg_per_m2=RHO, mass_scaling=4.0,
                          cell_stiffness=mat.membrane_stiffness(), gravity_m_per_s2=(0, 0, 0))
    assert ex.total_mass == pytest.approx(RHO * 4.0 * 0.02 * 0.02, rel=1e-12)
    # the estimate is the 1D bar limit h/c on the smallest altitude: c = √(Ẽ/(s·ρ))
    c = math.sqrt(9.0e4 / 0.00625 / (4.0 * RHO))
    assert ex.dt_estimate == pytest.approx((0.005 / math.sqrt(2)) / c, rel=1e-6)


def test_free_vibration_conserves_energy(comm):
    sm, V, u, mat, L, U = make(comm)
    stretch(u, 1e-3)
    ex = ExplicitDynamics(u, L, U, areal_density_kg_per_m2=RHO,
                          cell_stiffness=mat.membrane_stiffness(), gravity_m_per_s2=(0, 0, 0))
    E0 = ex.internal_energy()
    assert E0 > 0
    hist = ex.run(1.0, record_every=50, max_steps=600)
    tot = np.array([r.internal + r.kinetic for r in hist])
    assert max(r.kinetic for r in hist) > 0.3 * E0          # it does vibrate
    # the discrete energy U + ½·m·v^{n−½}·v^{n+½} is conserved; at the start it is
    # U0 − ⅛·Δt²·Σ m|a0|² (the half-step start), a few % below U0 at Δt near the limit
    assert 0.8 * E0 < tot[0] < E0
    assert np.abs(tot - tot[0]).max() < 1e-3 * E0
    assert abs(hist[-1].balance) < 1e-3 * E0


@pytest.mark.parametrize("increment", ["log", "linear"])
def test_incremental_form_in_free_vibration(comm, increment):
    """The incremental form committed by the solver every step, its energy the internal force's
    work: against the total form on the same vibration. Log increments reproduce the total form
    (Ẽ constant: the sum of ln(ℓ/ℓ_c) telescopes) to round-off; linear ones are first order in
    the step (measured: 2 % of the amplitude after 600 steps from a 1e-3 stretch, energy 1.4e-3
    of U0). The work U_w (0 at the start) + K is conserved like U + K."""
    runs = {}
    for form in ("total", "incremental"):
        sm, V, u, mat, L, U = make(comm)
        if form == "incremental":
            mat = FabricMaterial(sm.mesh, P.table2_drape(shear_regularisation_N_per_m=50.0), u,
                                 form="incremental", increment=increment)
            v = ufl.TestFunction(V)
            L = mat.internal_work(v) + ufl.derivative(energies.hinge_bending_energy(u, 2e-4), u, v)
        stretch(u, 1e-3)
        E0 = FabricMaterial(sm.mesh, P.table2_drape(shear_regularisation_N_per_m=50.0), u)
        E0 = comm.allreduce(dolfinx.fem.assemble_scalar(compat.form(E0.energy_density() * E0.dx)),
                            op=MPI.SUM)
        ex = ExplicitDynamics(u, L, U if form == "total" else "work", state=None if form == "total" else mat,
                              areal_density_kg_per_m2=RHO, cell_stiffness=mat.membrane_stiffness(),
                              gravity_m_per_s2=(0, 0, 0))
        runs[form] = (ex.run(1.0, record_every=50, max_steps=600), u.x.array.copy(), E0)
        if form == "incremental":          # the solver committed the state at the final u
            q = mat.qmap
            a_now = q.eval(q.compile(mat.warp()))
            a_c = q.values(mat.warp_committed)
            moved = comm.allreduce(float(np.abs(a_now - 0.00625 * np.array([1, 0, 0])).max()
                                         if a_c.size else 0.0), op=MPI.MAX)
            err = comm.allreduce(float(np.abs(a_c - a_now).max()) if a_c.size else 0.0, op=MPI.MAX)
            assert moved > 1e-9 and err < 1e-15
    (h_t, u_t, E0), (h_i, u_i, _) = runs["total"], runs["incremental"]
    du = comm.allreduce(float(np.abs(u_t - u_i).max()), op=MPI.MAX)
    amp = comm.allreduce(float(np.abs(u_t).max()), op=MPI.MAX)
    assert du < (1e-10 if increment == "log" else 0.05) * amp
    assert h_i[0].internal == 0.0
    tot = np.array([r.internal + r.kinetic for r in h_i])
    assert np.abs(tot - tot[0]).max() < 1e-3 * E0
    # U_w = U − U(start): the two energies agree along the vibration
    Ut = np.array([r.internal for r in h_t])
    Ui = np.array([r.internal for r in h_i])
    assert np.abs(Ui - (Ut - Ut[0])).max() < (1e-3 if increment == "log" else 5e-3) * E0


def test_twice_the_estimated_step_is_detected(comm):
    sm, V, u, mat, L, U = make(comm)
    stretch(u, 1e-3)
    ex = ExplicitDynamics(u, L, U, areal_density_kg_per_m2=RHO, dt_factor=2.0,
                          cell_stiffness=mat.membrane_stiffness(), gravity_m_per_s2=(0, 0, 0),
                          reference_speed_m_per_s=0.1)
    with pytest.raises(ExplicitInstability, match=r"dt = .* stable estimate = ") as err:
        ex.run(1.0, max_steps=2000)
    assert err.value.step < 2000
    assert err.value.dt == pytest.approx(2.0 * err.value.dt_estimate)


def test_sheet_comes_to_rest_on_a_plane(comm):
    """Gravity, damping, penalty contact: the contact force carries the weight, the energy
    balance closes, the penetration of the offset surface is m·g/k per node."""
    sm, V, u, mat, L, U = make(comm, height=0.0013)
    plate = T.RigidTool("plate", T.HalfSpace((0, 0, 0), (0, 0, 1)), friction=0.2)
    ex = ExplicitDynamics(u, L, U, areal_density_kg_per_m2=RHO, mass_scaling=100.0,
                          cell_stiffness=mat.membrane_stiffness(), damping_per_s=400.0,
                          tools=[ToolContact(plate, 0.29e-3)], reference_speed_m_per_s=0.1,
                          penalty_factor=1e-4)
    hist = ex.run(0.1, record_every=500)
    end = hist[-1]
    W = ex.total_mass * 9.81
    assert end.tool_force["plate"][2] == pytest.approx(-W, rel=1e-3)   # the sheet pushes down
    assert end.kinetic < 1e-6 * end.gravity_work
    dissipated = end.damping + end.friction
    assert end.gravity_work > 0 and abs(end.balance) < 0.02 * end.gravity_work
    assert dissipated > 0.5 * end.gravity_work
    k_over_m = comm.allreduce(float((ex.k_pen / ex.m).max()) if ex.m.size else 0.0, op=MPI.MAX)
    assert end.min_gap["plate"] == pytest.approx(-9.81 / k_over_m, rel=1e-2)


@pytest.mark.parametrize("cap", [1.0, 0.5, 1.5])
def test_friction_cap_takes_that_share_of_the_sliding_per_step(comm, cap):
    """A sheet sliding at 0.1 m/s on a plane it is pressed into, with friction far above the cap:
    each node's friction is friction_cap·(m/Δt)·|v_t|, so the first (half) step keeps
    1 − F/2 of the sliding speed and each full step 1 − F of it (closed form, every node)."""
    sm, V, u, mat, L, U = make(comm, height=0.0002)          # 0.09 mm into the offset surface
    plate = T.RigidTool("plate", T.HalfSpace((0, 0, 0), (0, 0, 1)), friction=0.5)
    ex = ExplicitDynamics(u, L, U, areal_density_kg_per_m2=RHO, gravity_m_per_s2=(0, 0, 0),
                          cell_stiffness=mat.membrane_stiffness(), friction_cap=cap,
                          tools=[ToolContact(plate, 0.29e-3)], slip_velocity_m_per_s=1e-6,
                          penalty_factor=0.25, contact_margin_m=0.0)
    ex.v[:, 0] = 0.1
    ex.run(1.0, max_steps=1)
    assert ex.v[:, 0] == pytest.approx(0.1 * (1.0 - 0.5 * cap), rel=1e-9)
    ex.run(1.0, max_steps=2)
    assert ex.v[:, 0] == pytest.approx(0.1 * (1.0 - 0.5 * cap) * (1.0 - cap), rel=1e-9)
    with pytest.raises(ValueError, match="friction_cap must be in"):
        ExplicitDynamics(u, L, U, areal_density_kg_per_m2=RHO, cell_stiffness=lambda: 1.0,
                         friction_cap=2.0)


def _on_incline(comm, law, tan_slope, mu, t_end=0.01):
    """A sheet resting on a plane under gravity tilted to slope tan_slope along x, pressed in
    by exactly its weight's normal part (so no normal bounce); returns (the solver, the range of
    its nodes' x displacement [m] after t_end [s], the static penetration [m])."""
    th, g = math.atan(tan_slope), 9.81
    sm, V, u, mat, L, U = make(comm)
    plate = T.RigidTool("plate", T.HalfSpace((0, 0, 0), (0, 0, 1)), friction=mu)
    ex = ExplicitDynamics(u, L, U, areal_density_kg_per_m2=RHO,
                          gravity_m_per_s2=(g * math.sin(th), 0.0, -g * math.cos(th)),
                          cell_stiffness=mat.membrane_stiffness(), friction_law=law,
                          tools=[ToolContact(plate, 0.29e-3)], slip_velocity_m_per_s=1e-3,
                          contact_margin_m=0.0)
    k_over_m = comm.allreduce(float((ex.k_pen / ex.m).max()), op=MPI.MAX)   # one value: k ∝ m
    delta = g * math.cos(th) / k_over_m
    u.x.array.reshape(-1, 3)[:, 2] = 0.29e-3 - delta
    ex.run(t_end)
    ux = ex.u_own[:, 0]
    lo = comm.allreduce(float(ux.min()), op=MPI.MIN)
    hi = comm.allreduce(float(ux.max()), op=MPI.MAX)
    return ex, lo, hi, delta


def test_elastic_friction_holds_a_sheet_on_an_incline_that_the_capped_law_lets_creep(comm):
    """Slope 0.3 under μ = 0.5: the elastic-stick law holds the sheet (it moves less than its
    static penetration δ, a few pm: the spring's stretch m·g·sinθ/k_t = 0.3·δ and its
    overshoot); the regularised law creeps at about ε·tanθ/μ = 0.6 mm/s."""
    ex, lo, hi, delta = _on_incline(comm, "elastic", 0.3, 0.5)
    assert -1e-15 < lo <= hi < delta
    assert hi - lo < 0.01 * delta                     # as one
    ex, lo, hi, delta = _on_incline(comm, "capped", 0.3, 0.5)
    assert lo > 0.3 * 0.6e-3 * 0.01                    # creep: ~6 μm in 10 ms


@pytest.mark.parametrize("law", ["elastic", "capped"])
def test_friction_slides_a_sheet_down_a_steep_incline_at_the_closed_form_rate(comm, law):
    """Slope 0.6 under μ = 0.3: the sheet slides with a = g·(sinθ − μ·cosθ), so it moves
    ½·a·t² with the elastic law (exactly μ·|f_n| once sliding). The regularised law's friction
    μ·|f_n|·v/√(v² + ε²) lags while v is small: it slides further, by less than the
    μ·g·cosθ·(ε/a)·t its lag adds at most (∫(1 − s/√(s² + 1)) ds = 1 over s = v/ε)."""
    ex, lo, hi, delta = _on_incline(comm, law, 0.6, 0.3)
    th, t = math.atan(0.6), 0.01
    a = 9.81 * (math.sin(th) - 0.3 * math.cos(th))
    x = 0.5 * a * t ** 2
    if law == "elastic":
        assert lo == pytest.approx(x, rel=1e-3)
    else:
        assert x < lo < x + 0.3 * 9.81 * math.cos(th) * (1e-3 / a) * t
    assert hi - lo < 1e-9 * lo                         # the sheet slides as one


def test_friction_law_and_stiffness_are_checked(comm):
    sm, V, u, mat, L, U = make(comm)
    for kw, match in (({"friction_law": "sticky"}, "friction_law must be one of"),
                      ({"friction_law": "elastic", "friction_stiffness_factor": 1.5},
                       r"friction_stiffness_factor must be in \(0, 1\]")):
        with pytest.raises(ValueError, match=match):
            ExplicitDynamics(u, L, U, areal_density_kg_per_m2=RHO, cell_stiffness=lambda: 1.0, **kw)


class _Roller(T.Shape):
    """A shape of one's own, written in the test with ``distance`` only: a solid cylinder of
    radius r about the line x = xc, z = zc parallel to the y axis (infinitely long)."""

    def __init__(self, r, xc, zc):
        self.r, self.xc, self.zc = r, xc, zc

    def distance(self, p):
        q = np.stack([p[:, 0] - self.xc, np.zeros(len(p)), p[:, 2] - self.zc], axis=1)
        rho = np.linalg.norm(q, axis=1)
        return rho - self.r, q / rho[:, None]


def test_sheet_settles_on_a_shape_of_ones_own(comm):
    """The solver takes any object with distance(points) -> (d, n): a sheet falls under gravity
    onto a roller and comes to rest draped over it; the roller carries the weight, no node lies
    inside it deeper than the penalty's m·g/k, the sheet's centre line touches the roller."""
    sm, V, u, mat, L, U = make(comm, height=0.0003)
    roller = T.RigidTool("roller", _Roller(0.01, 0.01, -0.01), friction=0.2)
    ex = ExplicitDynamics(u, L, U, areal_density_kg_per_m2=RHO, mass_scaling=400.0,
                          cell_stiffness=mat.membrane_stiffness(), damping_per_s=120.0,
                          tools=[ToolContact(roller, 0.29e-3)], reference_speed_m_per_s=0.1,
                          penalty_factor=1e-3)
    assert not ex.tools[0].tool.gap_bounded_by_motion      # no Lipschitz claim: every node checked
    end = ex.run(0.2, record_every=5000)[-1]
    W = ex.total_mass * 9.81
    # (the edges still creep down by friction-limited slip: 0.09 % off the weight at 0.2 s)
    assert end.tool_force["roller"][2] == pytest.approx(-W, rel=3e-3)
    assert end.kinetic < 1e-4 * end.gravity_work and abs(end.balance) < 0.02 * end.gravity_work
    # (the sheet's tension over the curved roller presses more than its weight: a few μm)
    assert end.min_gap["roller"] > -1e-5
    # the nodes on the line x = 10 mm (the roller's crest) rest on it at the offset
    x = ex.positions()
    crest = np.abs(ex.X0[:, 0] - 0.01) < 1e-12
    zmax = comm.allreduce(float(x[crest, 2].max()) if crest.any() else -1.0, op=MPI.MAX)
    assert zmax == pytest.approx(0.29e-3, abs=1e-5)
    # and the sheet has bent over it: its free edges x = 0 and 20 mm hang below the crest
    edge = (np.abs(ex.X0[:, 0]) < 1e-12) | (np.abs(ex.X0[:, 0] - 0.02) < 1e-12)
    zedge = comm.allreduce(float(x[edge, 2].max()) if edge.any() else -1.0, op=MPI.MAX)
    assert zedge < -1e-3


def _cylinder(u, kappa, axis):
    """Map the flat sheet onto a cylinder of curvature κ bending the ``axis`` coordinate."""
    x = u.function_space.tabulate_dof_coordinates()
    a = u.x.array.reshape(-1, 3)
    s = x[:, axis]
    a[:, axis] = np.sin(kappa * s) / kappa - s
    a[:, 2] = (1 - np.cos(kappa * s)) / kappa


@pytest.mark.parametrize("axis", [0, 1])
def test_bending_energy_of_a_cylinder_about_a_yarn_axis(comm, axis):
    B, kappa, side = 2e-4, 5.0, 0.08
    sm, V, u, mat, L, U = make(comm, n=16, side=side, bending=B)
    _cylinder(u, kappa, axis)
    Eb = compat.form(energies.hinge_bending_energy(u, B))
    E = comm.allreduce(dolfinx.fem.assemble_scalar(Eb), op=MPI.SUM)
    # hinges at the grid lines across the bending: 16 columns → 15 interior lines; the
    # closed form over the strip between the first and last centroid lines
    a = side / 2 / 16
    exact = 0.5 * B * kappa ** 2 * (side / 2) * (15 * a)
    assert E == pytest.approx(exact, rel=2e-3)


def _arc_in_plane(X, kappa):
    """Bend the warp yarns (x) in the plane into arcs of curvature κ about (0, 1/κ) (isometric
    along y: the weft lines stay straight radii)."""
    R = 1.0 / kappa
    r, th = R - X[:, 1], X[:, 0] / R
    return np.stack([r * np.sin(th), R - r * np.cos(th), X[:, 2]], axis=1)


def test_in_plane_yarn_bending_sees_only_the_geodesic_kink(comm):
    """energies.surface_yarn_bending_energy: zero for a sheet bent out of its plane (cylinders about
    either yarn axis) and for homogeneous deformations; on a flat sheet the in-plane module's
    energy (yarn_bending, tested against concentric arcs); unchanged when that flat arc is
    then wrapped isometrically onto a cylinder (geodesic curvature is intrinsic), where the
    total yarn kink grows."""
    B, kappa, side = 0.1, 5.0, 0.08
    sm, V, u, mat, L, U = make(comm, n=16, side=side, bending=B)
    Eg = compat.form(energies.surface_yarn_bending_energy(u, B))
    Etot = compat.form(energies.yarn_bending_energy(u, (ufl.as_vector((1.0, 0, 0)), ufl.as_vector((0, 1.0, 0))), B))
    Eh = compat.form(energies.hinge_bending_energy(u, B))

    def measured():
        return [comm.allreduce(dolfinx.fem.assemble_scalar(f), op=MPI.SUM) for f in (Eg, Etot, Eh)]
    X = V.tabulate_dof_coordinates()[:, :3]
    a = u.x.array.reshape(-1, 3)
    hinge_scale = 0.5 * B * kappa ** 2 * (side / 2) ** 2          # ½·B·κ²·area [J]
    for axis in (0, 1):
        a[:] = 0.0
        _cylinder(u, kappa, axis)
        g, tot, h = measured()
        assert h > 0.5 * hinge_scale
        assert abs(g) < 1e-12 * h
        assert tot == pytest.approx(h, rel=0.05)      # the total kink is the out-of-plane one here
    # trellis shear by 30° with a rigid rotation: straight yarns, nothing stored
    c30, s30 = math.cos(math.radians(30)), math.sin(math.radians(30))
    Fh = np.array([[1.0, s30, 0], [0, c30, 0], [0, 0, 1.0]])
    Q = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, c30, -s30], [0, s30, c30]])
    a[:] = X @ (Q @ Fh).T - X
    assert abs(measured()[0]) < 1e-14
    # in-plane arcs, flat: the in-plane module's energy to O(φ²)
    P_arc = _arc_in_plane(X, kappa)
    a[:] = P_arc - X
    g_flat, tot_flat, h_flat = measured()
    assert g_flat > 0.5 * hinge_scale and abs(h_flat) < 1e-12 * g_flat
    assert g_flat == pytest.approx(tot_flat, rel=2e-3)
    # the same flat arc wrapped onto a cylinder about y (isometric): the geodesic kink stays
    k2 = 4.0
    w = np.stack([np.sin(k2 * P_arc[:, 0]) / k2, P_arc[:, 1], (1 - np.cos(k2 * P_arc[:, 0])) / k2], axis=1)
    a[:] = w - X
    g_wrap, tot_wrap, _ = measured()
    assert g_wrap == pytest.approx(g_flat, rel=0.02)
    # the total kink adds the wrap's normal curvature: of the order of ½·B·k2²·area
    assert tot_wrap - g_wrap > 0.3 * 0.5 * B * k2 ** 2 * (side / 2) ** 2
    for bad in (-0.1, float("inf")):
        with pytest.raises(ValueError, match=r"yarn_bending_Nm must be a finite number in \[0, inf\) N·m"):
            energies.surface_yarn_bending_energy(u, bad)
        with pytest.raises(ValueError, match=r"bending_Nm must be a finite number in \[0, inf\) N·m"):
            energies.hinge_bending_energy(u, bad)


def _symmetry_edges(sm, axes):
    """[(ds of the blank's symmetry edge x_axis = 0, its plane's unit normal)] for each axis."""
    ds = ufl.Measure("ds", domain=sm.mesh, subdomain_data=sm.facet_tags,
                     metadata={"quadrature_degree": 1})
    return [(ds(sm.tags["sym_" + "xy"[k]]), tuple(float(j == k) for j in range(3))) for k in axes]


@pytest.mark.parametrize("axis", [0, 1])
def test_symmetry_edges_keep_half_the_kink_with_the_mirror(comm, axis):
    """On a quarter sheet (edges x = 0, y = 0 on symmetry planes), closed forms per edge of
    length L, cells of altitude a over it:
    - a rigid tilt by θ about the edge: the hinge with the mirror kinks by 2θ, half of it is
      (B/a)·sin²θ·L (the interior hinges store nothing);
    - a homogeneous shear turning the yarns that cross the edge by α = atan γ: each meets its
      mirror at a kink of 2α, half of ½·(B/a)·sin² 2α·L is (B/a)·γ²/(1 + γ²)²·L; the yarns
      along the edge and every interior facet store nothing;
    - without the symmetry edge both are zero, and the other edge adds nothing when the
      deformation is symmetric about its plane."""
    B, side, n = 0.1, 0.08, 16
    sm, V, u, mat, L, U = make(comm, n=n, side=side, bending=B)
    a_cell, L_edge = side / 2 / n, side / 2
    sym = _symmetry_edges(sm, [axis])
    both = _symmetry_edges(sm, [0, 1])
    forms = {k: [compat.form(energies.hinge_bending_energy(u, B, symmetry=s)),
                 compat.form(energies.surface_yarn_bending_energy(u, B, symmetry=s))]
             for k, s in (("none", ()), ("one", sym), ("both", both))}

    def energies_of(key):
        return [comm.allreduce(dolfinx.fem.assemble_scalar(f), op=MPI.SUM) for f in forms[key]]
    X = V.tabulate_dof_coordinates()[:, :3]
    a = u.x.array.reshape(-1, 3)
    other = 1 - axis
    # tilt about the edge (rotation about the in-plane axis `other`): x_axis → (cos θ, sin θ)
    th = 0.3
    a[:] = 0.0
    a[:, axis] = X[:, axis] * (math.cos(th) - 1.0)
    a[:, 2] = X[:, axis] * math.sin(th)
    hinge, yarn = energies_of("one")
    assert hinge == pytest.approx(B / a_cell * math.sin(th) ** 2 * L_edge, rel=1e-10)
    assert abs(yarn) < 1e-12 * hinge
    assert max(abs(e) for e in energies_of("none")) < 1e-12 * hinge
    assert energies_of("both")[0] == pytest.approx(hinge, rel=1e-10)   # symmetric about the other
    # shear: the yarns across the edge turn by α, the ones along it stay
    g = 0.4
    a[:] = 0.0
    a[:, other] = g * X[:, axis]
    hinge, yarn = energies_of("one")
    assert yarn == pytest.approx(B / a_cell * g ** 2 / (1 + g ** 2) ** 2 * L_edge, rel=1e-10)
    assert abs(hinge) < 1e-12 * yarn
    assert max(abs(e) for e in energies_of("none")) < 1e-12 * yarn


def test_shell_bending_rigidity_is_the_laws_stress_through_the_thickness(comm):
    """B_shell·κ equals the moment of the law's stress under ε = κ·z, integrated through c."""
    from fabric_dolfinx import law
    from lawtools import eval_at_first_point
    s = 0.00625
    p = P.table2_drape(warp0_m=(s, 0.0), weft0_m=(0.0, 0.0075))       # unequal spacings
    c, kappa = p.thickness_m, 0.05                                       # κ [1/m]: ε ≤ 1.5e-5
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 1, 1)
    z, w = np.polynomial.legendre.leggauss(3)
    z, w = 0.5 * c * z, 0.5 * c * w
    moments = []
    for axis in (0, 1):
        M = 0.0
        for zi, wi in zip(z, w):
            e = dolfinx.fem.Constant(mesh, kappa * zi)                  # strain at z
            F = ufl.Identity(2) + e * ufl.outer(ufl.unit_vector(axis, 2), ufl.unit_vector(axis, 2))
            kin = law.Kinematics(F, ufl.as_vector(p.warp0_m), ufl.as_vector(p.weft0_m))
            sig = law.yarn_cauchy(kin, law.yarn_forces(kin, p), c)
            M += wi * zi * eval_at_first_point(mesh, sig[axis, axis], np.zeros((1, 2)))[0]
        moments.append(M / kappa)
    B = p.shell_bending_rigidities_Nm
    # about the weft the fictitious shear yarn adds Ẽb/Ẽg = 1.1e-4 (left out of the closed form)
    assert moments == pytest.approx(list(B), rel=2e-4)
    assert B[0] == pytest.approx(9.0e4 * c ** 2 / (12 * 0.0075))
    # Table 2: 0.404 N·m, three orders above the dry fabric's
    assert P.table2_drape().shell_bending_rigidities_Nm[0] == pytest.approx(0.40368, rel=1e-4)


def test_stable_step_bounds_the_bending_frequency():
    """With bending only, Δt_est lies below 2/ω_max of the hinge (M⁻¹K_b's largest eigenvalue,
    dense, computed here) and within 10 % of it."""
    import dolfinx.fem.petsc
    B, side, n = 0.4, 0.04, 6
    sm = meshes.specimen_mesh("drape_blank", MPI.COMM_SELF, n=n, side_m=side, height_m=0.0)
    V = compat.functionspace(sm.mesh, "Lagrange", 1, (3,))
    u = dolfinx.fem.Function(V)
    Eb = energies.hinge_bending_energy(u, B)
    v, w = ufl.TestFunction(V), ufl.TrialFunction(V)
    K = dolfinx.fem.petsc.assemble_matrix(compat.form(ufl.derivative(ufl.derivative(Eb, u, v), u, w)))
    K.assemble()
    ex = ExplicitDynamics(u, ufl.derivative(Eb, u, v), areal_density_kg_per_m2=RHO,
                          cell_stiffness=lambda: np.zeros(compat.num_owned_cells(sm.mesh)),
                          gravity_m_per_s2=(0, 0, 0), bending_rigidity_Nm=B,
                          bending_frequency_factor=energies.HINGE_FREQUENCY_FACTOR)
    m = np.repeat(ex.m, 3)
    s = 1.0 / np.sqrt(m)
    lam = np.linalg.eigvalsh(s[:, None] * K.convert("dense").getDenseArray() * s[None, :]).max()
    exact = 2.0 / math.sqrt(lam)
    assert exact * 0.9 < ex.dt_estimate <= exact
    # the yarns' in-plane bending (largest eigenvalue 8.05·B/(ρ·h⁴), half the hinge's) stays
    # below the same bound, so B_out + B_in is a safe input
    Eg = energies.surface_yarn_bending_energy(u, B)
    K = dolfinx.fem.petsc.assemble_matrix(compat.form(ufl.derivative(ufl.derivative(Eg, u, v), u, w)))
    K.assemble()
    lam = np.linalg.eigvalsh(s[:, None] * K.convert("dense").getDenseArray() * s[None, :]).max()
    assert 0.6 * 2.0 / math.sqrt(lam) < ex.dt_estimate <= 2.0 / math.sqrt(lam)
    with pytest.raises(ValueError, match="bending_rigidity_Nm"):
        ExplicitDynamics(u, ufl.derivative(Eb, u, v), areal_density_kg_per_m2=RHO,
                         cell_stiffness=lambda: np.zeros(1), bending_rigidity_Nm=-1.0)


def _deform(u, kind):
    """Set u on a flat sheet: a stretch, a trellis shear (to a 50° yarn angle) with a wave out
    of the plane, or a shear to a 30° yarn angle; the states of a drape's cells."""
    X = u.function_space.tabulate_dof_coordinates()
    a = u.x.array.reshape(-1, 3)
    x, y = X[:, 0], X[:, 1]
    if kind == "stretch":                      # warp in tension, weft in compression
        a[:, 0], a[:, 1] = 0.01 * x, -0.004 * y
    else:
        angle = {"shear 50": 50.0, "shear 30": 30.0}[kind]
        g = math.tan(math.radians(90.0 - angle))
        a[:, 0] = g * y + 0.002 * x
        a[:, 2] = 5e-4 * np.sin(300.0 * x) * np.cos(200.0 * y)


@pytest.mark.parametrize("kind, shear", [("undeformed", 10.0), ("stretch", 10.0),
                                         ("shear 50", 10.0), ("shear 30", "jamming")])
def test_membrane_frequency_bound_bounds_the_dense_eigenvalues(kind, shear):
    """FabricMaterial.membrane_frequency_bound lies above the largest eigenvalue of M⁻¹K (K the
    Hessian of the law's energy, M the lumped mass; dense, computed here) and within 2.5× of
    it, also where the cells are sheared (where the altitude bound 4·k/(ρ·h²) is several
    times too high) and where the shear yarn has locked."""
    import dolfinx.fem.petsc
    sm = meshes.specimen_mesh("drape_blank", MPI.COMM_SELF, n=6, side_m=0.04, height_m=0.0)
    V = compat.functionspace(sm.mesh, "Lagrange", 1, (3,))
    u = dolfinx.fem.Function(V)
    sy = P.JammingLaw(before_N=10.0, after_N=2.0e4, jamming_angle_deg=40.0) if shear == "jamming" else shear
    mat = FabricMaterial(sm.mesh, P.table2_drape(shear_yarn=sy), u)
    if kind != "undeformed":
        _deform(u, kind)
    v, w = ufl.TestFunction(V), ufl.TrialFunction(V)
    E = mat.energy_density() * mat.dx
    K = dolfinx.fem.petsc.assemble_matrix(compat.form(ufl.derivative(ufl.derivative(E, u, v), u, w)))
    K.assemble()
    ex = ExplicitDynamics(u, ufl.derivative(E, u, v), E, areal_density_kg_per_m2=RHO,
                          cell_frequency_sq=mat.membrane_frequency_bound(), gravity_m_per_s2=(0, 0, 0))
    s = np.repeat(1.0 / np.sqrt(ex.m), 3)
    lam = np.linalg.eigvalsh(s[:, None] * K.convert("dense").getDenseArray() * s[None, :]).max()
    bound = float(mat.membrane_frequency_bound()(RHO).max())
    assert lam <= bound <= 2.5 * lam
    assert ex.dt_estimate == pytest.approx(2.0 / math.sqrt(bound), rel=1e-12)
    old = ExplicitDynamics(u, ufl.derivative(E, u, v), E, areal_density_kg_per_m2=RHO,
                           cell_stiffness=mat.membrane_stiffness(), gravity_m_per_s2=(0, 0, 0))
    assert (2.0 / old.dt_estimate) ** 2 >= lam            # the altitude bound holds too …
    if kind.startswith("shear"):                          # … but far above on sheared cells
        assert (2.0 / old.dt_estimate) ** 2 > 2.0 * bound


def test_distributed_equals_serial(comm):
    """The same short drop on a plane on the distributed mesh and on a serial copy per rank."""
    out = []
    for c in (comm, MPI.COMM_SELF):
        sm, V, u, mat, L, U = make(c, n=6, height=0.0005)
        stretch(u, 5e-4)
        plate = T.RigidTool("plate", T.HalfSpace((0, 0, 0), (0, 0, 1)), friction=0.2)
        ex = ExplicitDynamics(u, L, U, areal_density_kg_per_m2=RHO, mass_scaling=10.0,
                              cell_stiffness=mat.membrane_stiffness(), damping_per_s=10.0,
                              tools=[ToolContact(plate, 0.29e-3)], reference_speed_m_per_s=0.1)
        h = ex.run(1.0, max_steps=400)[-1]
        out.append([h.internal, h.kinetic, h.tool_work, h.friction, h.tool_force["plate"][2], h.t])
    assert np.allclose(out[0], out[1], rtol=1e-8, atol=1e-14)


def test_bad_input(comm):
    sm, V, u, mat, L, U = make(comm)
    with pytest.raises(ValueError, match="areal_density_kg_per_m2"):
        ExplicitDynamics(u, L, U, areal_density_kg_per_m2=0.0, cell_stiffness=lambda: 1.0)
    with pytest.raises(ValueError, match="mass_scaling"):
        ExplicitDynamics(u, L, U, areal_density_kg_per_m2=1.0, mass_scaling=0.5,
                         cell_stiffness=lambda: 1.0)
    with pytest.raises(ValueError, match="energy must be"):
        ExplicitDynamics(u, L, "potential", areal_density_kg_per_m2=1.0, cell_stiffness=lambda: 1.0)
    with pytest.raises(ValueError, match="give one of cell_stiffness"):
        ExplicitDynamics(u, L, U, areal_density_kg_per_m2=1.0)
    with pytest.raises(ValueError, match="state must have a commit"):
        ExplicitDynamics(u, L, U, areal_density_kg_per_m2=1.0, cell_stiffness=lambda: 1.0,
                         state=object())
