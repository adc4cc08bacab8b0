"""Hemisphere drape: the blank mesh, a reduced-cost explicit drape (contact, energy balance, apex,
instability detection, 1 rank = 2 ranks) and the full acceptance run (slow)."""
import argparse
import math

import numpy as np
import pytest
from mpi4py import MPI

from fabric_dolfinx import compat, energies, fishnet, meshes, tools as T
from fabric_dolfinx.cases import drape as H
from fabric_dolfinx.cases.drape import measures as HM, moulds
from fabric_dolfinx.cases.drape.config import DrapeConfig
from fabric_dolfinx.forming import bending_rigidity_Nm
from fabric_dolfinx.solvers.explicit import ExplicitInstability
from fabric_dolfinx.study import grids


def args(**kw):
    """The drape's config with no XDMF frames and the given changes."""
    return DrapeConfig(**{"frames": 0, **kw})


#: reduced-cost variant: 8 × 8 squares (128 triangles), faster tool, more mass scaling, a 3 mm
#: flange gap (the coarse sheet, wrinkled, would be crushed in the default 0.7 mm gap), a short
#: hold at the stroke's damping (it ends moving: the hold-damping test relaxes it), and the dry
#: fabric's bending: with the shell's 0.4 N·m these 20 mm cells crease so hard at the cavity's
#: rim that the holder's nodes penetrate 0.103 mm on 2 ranks (dolfinx 0.9). The default model
#: runs in full in the quick study (tests/test_study.py) and in the slow tests below.
QUICK = dict(n=8, speed=4.0, ramp=0.004, hold=0.01, mass_scaling=100.0, damping=40.0, gap=0.003,
             hold_damping=40.0, bending=2e-4)


def test_blank_mesh_follows_the_yarns(comm):
    sm = meshes.specimen_mesh("drape_blank", comm)
    mesh = sm.mesh
    n_cells = comm.allreduce(compat.num_owned_cells(mesh), op=MPI.SUM)
    assert n_cells == 1250
    assert mesh.geometry.dim == 3 and mesh.topology.dim == 2
    # every cell edge runs along x, along y or along the diagonal x = y ("/")
    x = mesh.geometry.x
    cells = compat.mesh_geometry_dofmap(mesh)[:compat.num_owned_cells(mesh)]
    P = x[cells]
    for i, j in ((0, 1), (1, 2), (2, 0)):
        e = P[:, j] - P[:, i]
        along = (np.abs(e[:, 0]) < 1e-12) | (np.abs(e[:, 1]) < 1e-12) | \
                (np.abs(np.abs(e[:, 0]) - np.abs(e[:, 1])) < 1e-12) & (e[:, 0] * e[:, 1] > 0)
        assert along.all()
    assert np.allclose(x[:, 2], 0.097 + 0.29e-3)
    for name in ("sym_x", "sym_y", "edge_x", "edge_y"):
        nf = comm.allreduce(int(np.sum(sm.facet_tags.values == sm.tags[name])), op=MPI.SUM)
        assert nf >= 25
    with pytest.raises(ValueError, match="n must be"):
        meshes.specimen_mesh("drape_blank", comm, n=0)


@pytest.fixture(scope="module")
def quick():
    d = H.Drape(args(**QUICK), MPI.COMM_WORLD)
    d.run()
    return d, d.results()


def test_quick_drape_contact_energy_and_apex(quick):
    d, res = quick
    assert max(res["penetration_max_mm"].values()) <= 0.1
    assert res["energy_balance_rel_tool_work"] < 0.05
    assert abs(res["apex_angle_deg"] - 90.0) < 2.0
    end = d.history[-1]
    assert end.tool_work > 0 and end.friction > 0 and end.damping > 0
    # the upper mould is closed: its translation is the stroke
    assert d.upper.translation(d.ex.t)[2] == pytest.approx(0.0, abs=1e-12)
    assert math.isfinite(res["equator_diagonal_angle_deg"])


@pytest.mark.parametrize("law", ["capped", "elastic"])
def test_quick_drape_same_on_serial_copy(comm, law):
    """Parallel correctness: the first 600 steps (upper mould in contact, friction sliding) on
    the distributed mesh and on a serial copy per rank agree to round-off, with either friction
    law (the elastic one's stick displacements are per owned node). (Later the drape wrinkles
    and the paths separate by round-off amplification.)"""
    out = []
    for c in (comm, MPI.COMM_SELF):
        d = H.Drape(args(**QUICK, friction_law=law), c)
        h = d.ex.run(d.t_end, max_steps=600)[-1]
        assert h.tool_work > 0 and h.friction > 0
        out.append([h.internal, h.kinetic, h.tool_work, h.friction, h.damping, h.penalty,
                    h.tool_force["upper"][2], h.t])
    # the holder's force solve sums in another order on 2 ranks: round-off, amplified by the
    # wrinkling sheet, reaches ~2e-6 of the penalty energy after 600 steps (a parallel bug: O(1))
    assert np.allclose(out[0], out[1], rtol=1e-5, atol=1e-12)


def test_quick_drape_incremental_form_equals_the_total_form(comm):
    """The incremental form (yarn vectors and forces stored at the quadrature points, committed
    every step) with log increments: for Table 2's constant rigidities T = T_c + Ẽ·ln(ℓ/ℓ_c)
    telescopes to Ẽ·ln(ℓ/ℓ0), the total form, so the two drapes differ by round-off only (the
    quick drape amplifies it: 1e-17 m after 10 steps, ~1e-12 m after 400, 1e-9 m after 600).
    Its internal energy is the internal force's work (trapezoidal rule); it matches the total
    form's potential to the rule's error, and the energy balance is the same."""
    hist, u = {}, {}
    for form in ("total", "incremental"):
        d = H.Drape(args(**QUICK, form=form), comm)
        assert (d.ex.state is d.mat) == (form == "incremental")
        hist[form] = d.ex.run(d.t_end, max_steps=400, record_every=20)
        u[form] = d.u.x.array.copy()
        if form == "incremental":          # the committed yarn vectors are those of the final u
            q = d.mat.qmap
            b_now, b_c = q.eval(q.compile(d.mat.weft())), q.values(d.mat.weft_committed)
            err = comm.allreduce(float(np.abs(b_c - b_now).max()) if b_c.size else 0.0, op=MPI.MAX)
            turned = comm.allreduce(float(np.abs(b_c[:, 2]).max()) if b_c.size else 0.0, op=MPI.MAX)
            assert err < 1e-15 and turned > 1e-4        # m; b̃0 = (0, 6.25 mm, 0)
    du = comm.allreduce(float(np.abs(u["total"] - u["incremental"]).max()), op=MPI.MAX)
    assert du < 1e-9                                     # m; the sheet has moved ~30 mm
    assert comm.allreduce(float(np.abs(u["total"]).max()), op=MPI.MAX) > 0.02
    U_tot = np.array([r.internal for r in hist["total"]])
    U_inc = np.array([r.internal for r in hist["incremental"]])
    assert U_tot.max() > 0 and np.abs(U_inc - U_tot).max() < 1e-3 * U_tot.max()
    a, b = hist["total"][-1], hist["incremental"][-1]
    assert b.tool_work == pytest.approx(a.tool_work, rel=1e-9)
    assert abs(b.balance - a.balance) < 1e-5 * a.tool_work


def test_hold_damping_brings_the_sheet_to_rest(comm, quick):
    """Dynamic relaxation in the hold: with --hold-damping 1000/s instead of the stroke's 40/s the
    quick drape ends near rest (K/U reported in the results: 0.007 against 1.9 measured); the
    stroke is the same run up to the tool's stop, and the energy balance still closes (the
    damping work is counted)."""
    d0, res0 = quick
    d = H.Drape(args(**{**QUICK, "hold_damping": 1000.0}), comm)
    d.run()
    res = d.results()
    assert d.ex.damping == 1000.0
    k0, k1 = res0["kinetic_over_internal_end"], res["kinetic_over_internal_end"]
    assert k0 > 0.1 and k1 < 0.05 and k1 < 0.1 * k0
    assert res["energy_balance_rel_tool_work"] < 0.05
    # up to the tool's stop both runs are the same (the split run's closing record at the stop
    # itself estimates v^{n+½}, so it is left out with a margin of two steps)
    t_stop = d.upper.motion.duration_s - 2.0 * d.ex.dt
    a = [r for r in d0.history if r.t < t_stop]
    b = [r for r in d.history if r.t < t_stop]
    assert len(a) > 5 and [(r.step, r.internal, r.kinetic) for r in a] == [(r.step, r.internal, r.kinetic) for r in b]
    with pytest.raises(ValueError, match="hold_damping"):
        H.Drape(args(**{**QUICK, "hold_damping": -1.0}), comm)


def test_quick_drape_with_a_rounded_rim(comm):
    """A fillet on the cavity's rim (tools.RoundedCavityBlock) goes through the solver unchanged:
    the quick drape closes with the same contact and energy lines."""
    d = H.Drape(args(**QUICK, rim_radius=0.003), comm)
    assert isinstance(d.upper.shape, T.RoundedCavityBlock) and d.upper.shape.rho == 0.003
    d.run()
    res = d.results()
    assert max(res["penetration_max_mm"].values()) <= 0.1
    assert res["energy_balance_rel_tool_work"] < 0.05
    assert d.history[-1].tool_force["upper"][2] > 0


def test_quick_drape_with_in_plane_yarn_bending(comm):
    """--yarn-bending adds the yarns' geodesic bending (energies.surface_yarn_bending_energy) to the
    force and to U: the quick drape closes with the same contact and energy lines, stores some
    energy in it, and the stable step counts it (B_out + B_in). B_in = 0.01 N·m: these 20 mm
    cells press into the cavity by 0.02–0.07 mm with it, serially and on 2 ranks, with the
    compiled contact and the numpy one (which round differently); with 0.02 N·m by 0.07–0.124 mm,
    so the bound of 0.1 mm would hang on round-off."""
    import dolfinx
    B_in = 0.01
    d = H.Drape(args(**QUICK, yarn_bending=B_in), comm)
    assert d.ex.bending == pytest.approx(QUICK["bending"] + B_in)
    d.run()
    res = d.results()
    assert max(res["penetration_max_mm"].values()) <= 0.1
    assert res["energy_balance_rel_tool_work"] < 0.05
    Eg = compat.form(energies.surface_yarn_bending_energy(d.u, B_in))
    E_in = comm.allreduce(dolfinx.fem.assemble_scalar(Eg), op=MPI.SUM)
    assert 0.0 < E_in < d.history[-1].internal


@pytest.mark.parametrize("rim", [0.0, 0.005])
def test_quick_drape_with_elastic_friction(quick, comm, rim):
    """--friction-law elastic on the quick drape: it runs to the end with the energy balance
    kept, friction does work, and every node's friction lies on or inside its Coulomb cone
    μ·|f_n| at the end. With a sharp rim the sheet, held by full stick, is pinched where it
    turns around the cavity's rim (its nodes there press ~0.6 mm into the upper mould, where
    the capped law's slip keeps them within 0.1 mm); a 5 mm fillet on the rim takes the pinch
    away: penetration within 0.1 mm (docs/drape.md, "Friction without the cap")."""
    d = H.Drape(args(**QUICK, friction_law="elastic", rim_radius=rim), comm)
    assert d.ex.friction_law == "elastic"
    d.run()
    res = d.results()
    assert res["energy_balance_rel_tool_work"] < 0.05
    if rim > 0:
        assert max(res["penetration_max_mm"].values()) <= 0.1
    assert d.history[-1].friction > 0
    inside, total = 0, 0
    for tc in d.ex.tools:
        c = d.ex._last_contact[tc.tool.name]
        ft = np.linalg.norm(c.friction_pen, axis=1)
        fn = np.linalg.norm(c.normal_pen, axis=1)
        inside += int(np.sum(ft <= tc.tool.friction * fn * (1 + 1e-12)))
        total += ft.size
    assert comm.allreduce(total, op=MPI.SUM) > 0
    assert comm.allreduce(inside, op=MPI.SUM) == comm.allreduce(total, op=MPI.SUM)
    with pytest.raises(ValueError, match="friction_law"):
        args(friction_law="sticky")


def test_quick_drape_with_the_yarns_stable_step(quick, comm):
    """--stable-step yarns (the material's bound along the reference cell's yarns) takes fewer
    steps than the altitude bound on the quick drape and keeps its contact and energy lines;
    its first step is the bound's own (no contact yet: the penalty from the same bound)."""
    d0, res0 = quick
    d = H.Drape(args(**QUICK, stable_step="yarns"), comm)
    assert d.ex.cell_frequency_sq is not None and d.ex.cell_stiffness is None
    d.run()
    res = d.results()
    assert res["steps"] < 0.9 * res0["steps"]
    assert max(res["penetration_max_mm"].values()) <= 0.1
    assert res["energy_balance_rel_tool_work"] < 0.05
    with pytest.raises(ValueError, match="stable_step"):
        args(stable_step="courant")


@pytest.mark.parametrize("law", ["capped", "elastic"])
def test_contact_candidates_change_nothing(comm, law):
    """Contact candidates (default margin) against a full check of every node at every step
    (--contact-margin 0): the same history, bitwise, over 1500 steps of the quick drape (the
    upper mould and the holder in contact, friction sliding), with either friction law."""
    hist = []
    for margin in (None, 0.0):
        d = H.Drape(args(**QUICK, contact_margin=margin, friction_law=law), comm)
        assert (d.ex.contact_margin > 0) == (margin is None)
        hist.append(d.ex.run(d.t_end, record_every=100, max_steps=1500))
    a, b = ([(r.step, r.internal, r.kinetic, r.penalty, r.friction, r.tool_work,
              tuple(r.tool_force["upper"])) for r in h] for h in hist)
    assert len(a) > 10 and a == b
    assert hist[0][-1].friction > 0 and hist[0][-1].tool_force["upper"][2] != 0.0


def test_quick_drape_blank_holder_holds_the_set_force(comm):
    """During the stroke the holder ring presses the flange against the upper mould's face with
    exactly its set force, standing one fabric thickness below the face (later, when the coarse
    flange wrinkles, the wrinkles push the force-controlled ring down)."""
    d = H.Drape(args(**QUICK), comm)
    F = d.cfg.holder_force
    assert F == DrapeConfig().holder_force == 300.0
    h = d.ex.run(d.t_end, max_steps=600, record_every=100)   # before the flange wrinkles
    for r in h[1:]:
        assert r.tool_force["holder"][2] == pytest.approx(-F, rel=1e-6)
    face = d.cfg.gap + d.upper.translation(d.ex.t)[2]
    assert face - d.holder.z == pytest.approx(d.c, abs=5e-5)
    assert comm.allreduce(d.holder.iterations, op=MPI.MAX) <= 10


def test_holder_mass_factor_between_0_and_1_is_refused():
    """A ring lighter than the flange outruns the stable step's estimate (docs/forming.md)."""
    with pytest.raises(ValueError, match="holder_mass_factor"):
        args(holder_mass_factor=0.5)


def test_drape_at_twice_the_stable_step_stops_with_a_message(comm):
    d = H.Drape(args(**QUICK, dt_factor=2.0), comm)
    with pytest.raises(ExplicitInstability, match=r"dt = .* stable estimate = ") as e:
        d.ex.run(d.t_end, max_steps=2000)
    assert e.value.step < 2000 and e.value.kind == "dt_exceeded"


def test_collapsing_time_step_stops_with_a_message(comm):
    """The guard against degenerating cells (found by the study: yarns without compression fold
    up and the stable step falls without bound): here armed at 0.999 of the initial estimate, so
    the first re-estimate that falls trips it."""
    d = H.Drape(args(**QUICK), comm)
    d.ex.min_dt_ratio = 0.999
    with pytest.raises(ExplicitInstability, match="stable time step collapsed") as e:
        d.ex.run(d.t_end, max_steps=3000)
    assert e.value.kind == "dt_collapsed"
    assert e.value.dt_estimate < 0.999 * d.ex.dt_estimate0


def test_bad_arguments(comm):
    with pytest.raises(ValueError, match="n must be an integer in"):
        H.Drape(args(n=1), comm)
    with pytest.raises(ValueError, match="mass_scaling"):
        H.Drape(args(mass_scaling=0.5), comm)
    with pytest.raises(ValueError, match="cavity_radius"):
        H.Drape(args(cavity_radius=0.097), comm)
    with pytest.raises(ValueError, match="form incremental needs compression full"):
        H.Drape(args(form="incremental", compression="none"), comm)
    with pytest.raises(ValueError, match="form must be one of"):
        H.Drape(args(form="single-frame"), comm)
    p = argparse.ArgumentParser()
    DrapeConfig.add_arguments(p)
    a = DrapeConfig.from_args(p.parse_args(["--form", "incremental", "--increment", "linear"]))
    assert (a.form, a.increment) == ("incremental", "linear")
    d = DrapeConfig.from_args(p.parse_args([]))
    assert (d.form, d.increment) == ("total", "log")
    # bending: the shell's (Ẽa·c²/(12·s), the default), a dry fabric's, or a number
    assert d.bending == pytest.approx(9.0e4 * 0.58e-3 ** 2 / (12 * 0.00625))
    assert DrapeConfig.from_args(p.parse_args(["--bending", "dry"])).bending == 2e-4
    assert DrapeConfig.from_args(p.parse_args(["--bending", "1e-3"])).bending == 1e-3
    with pytest.raises(ValueError, match="bending must be 'shell', 'dry' or a rigidity"):
        bending_rigidity_Nm("stiff")
    with pytest.raises(ValueError, match="bending"):
        H.Drape(args(bending=-1.0), comm)
    with pytest.raises(ValueError, match="bending must be"):
        H.Drape(args(bending="stiff"), comm)
    with pytest.raises(ValueError, match=r"rim_radius must be a finite number in \[0, 0.02\] m"):
        H.Drape(args(rim_radius=-1e-3), comm)
    with pytest.raises(ValueError, match="min_dt_ratio must be a finite number in"):
        H.Drape(args(min_dt_ratio=1.0), comm)
    with pytest.raises(ValueError, match=r"jamming_angle must be a finite number in \(0, 90\) deg"):
        H.Drape(args(jamming_angle=95.0), comm)
    with pytest.raises(ValueError, match=r"yarn_bending must be a finite number in \[0, 1000\] N·m"):
        H.Drape(args(yarn_bending=-0.1), comm)
    # shear locking on request: Table 2's Ẽb before, the bias case's 2e4 N after
    sy = H.Drape(args(n=4, jamming_angle=20.0), comm).fab.shear_yarn
    assert (sy.before_N, sy.after_N, sy.jamming_angle_deg) == (10.0, 2.0e4, 20.0)


def test_study_error_is_against_the_papers_angle():
    fe = {"equator_diagonal_angle_deg": 38.5, "energy_balance_rel_tool_work": 0.01,
          "penetration_max_mm": {"upper": 0.02}}
    metric = grids.DRAPE.metric
    err, status = metric({"fe": fe})
    assert err == pytest.approx(38.5 - 35.2) and status == "ok" and err <= grids.DRAPE.goal
    assert metric({"fe": {**fe, "penetration_max_mm": {"upper": 0.2}}})[1] == "penetration"
    assert metric({"fe": {}}) == (None, "error")


def test_dome_gaps_of_a_sheet_with_a_lifted_ring():
    """Nodes on the mid-surface sphere, those between polar 60° and 70° lifted radially by 1 mm:
    the 60–75° band reports 1 mm and the lifted share of its nodes, the others 0."""
    R, c = 0.097, 0.58e-3
    th, ph = np.meshgrid(np.radians(np.arange(0.5, 90.0, 1.0)), np.radians(np.arange(0.5, 90.0, 3.0)))
    lift = np.where((th >= np.radians(60)) & (th < np.radians(70)), 1e-3, 0.0)
    rad = R + c / 2 + lift
    X = np.stack([rad * np.sin(th) * np.cos(ph), rad * np.sin(th) * np.sin(ph), rad * np.cos(th)], -1)
    X = X.reshape(-1, 3)
    X = X[np.hypot(X[:, 0], X[:, 1]) < R]        # above the dome in plan view
    cur = X[:, None, :].repeat(3, axis=1)       # as (cells, 3 vertices, 3): one node per cell
    g = HM.dome_gaps(cur, cur, R, c)
    assert g["band_lo_deg"] == [0.0, 40.0, 60.0, 75.0, 85.0]
    gaps = dict(zip(g["band_lo_deg"], g["max_gap_m"]))
    assert gaps[60.0] == pytest.approx(1e-3, abs=1e-12)
    assert all(abs(gaps[b]) < 1e-12 for b in (0.0, 40.0, 75.0))
    frac = dict(zip(g["band_lo_deg"], g["lifted_fraction"]))
    assert frac[60.0] == pytest.approx(10 / 15) and frac[0.0] == 0.0


def test_liftoff_angle_against_a_numerical_tangent():
    """The closed-form lift-off of a taut sheet (the reason the FE equator angle stays above the
    window) against an independent construction: scan the tangent lines of the mid-surface circle
    R + c/2 and bisect for the one passing at c/2 from the rim corner; the bridge's gap from
    intersecting a ray at polar angle θ with that line."""
    R, c, Rc = 0.097, 0.58e-3, 0.100
    Rm = R + c / 2
    for g in (0.0007, 0.003):
        P = np.array([math.sqrt(Rc ** 2 - g ** 2), g])            # (r, z) of the rim corner

        def offset(th):                   # signed distance of P beyond the tangent line at th
            n = np.array([math.sin(th), math.cos(th)])
            return float(n @ P) - Rm - c / 2
        lo, hi = math.radians(60.0), math.radians(89.0)
        assert offset(lo) < 0 < offset(hi)
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if offset(mid) < 0 else (lo, mid)
        th_t = math.degrees(0.5 * (lo + hi))
        assert HM.liftoff_polar_angle_deg(R, c, Rc, g) == pytest.approx(th_t, abs=1e-9)
        # the ray at polar angle θ meets the tangent line n·x = Rm at |x| = Rm / (n·e_θ)
        for th in (th_t + 2.0, th_t + 8.0):
            n = np.array([math.sin(math.radians(th_t)), math.cos(math.radians(th_t))])
            e = np.array([math.sin(math.radians(th)), math.cos(math.radians(th))])
            assert HM.bridge_gap_m(th, R, c, Rc, g) == pytest.approx(Rm / float(n @ e) - Rm, rel=1e-12)
        assert HM.bridge_gap_m(th_t - 5.0, R, c, Rc, g) == 0.0
    # the numbers quoted in docs/drape.md
    assert HM.liftoff_polar_angle_deg(R, c, Rc, 0.0007) == pytest.approx(77.0, abs=0.05)
    assert HM.liftoff_polar_angle_deg(R, c, Rc, 0.003) == pytest.approx(75.65, abs=0.05)


# ------------------------------------------------------------------- full runs (slow)
#: measured (docs/drape.md; shell bending, at rest after a 40 ms hold at 100/s): default n = 25
#: serial 38.37°, 2 ranks 38.46°, half speed 38.43°, n = 35 35.32°; n = 50 stops [dt_collapsed]
#: (flange cells next to the cavity's rim fold), 48.85° with --jamming-angle 20, 47.86° with
#: --yarn-bending 0.1 (both at rest, the sheet on the dome); fishnet sampled alike 43.6° (n = 25)
_full = {}


def _full_run(comm, **kw):
    key = (comm.size, tuple(sorted(kw.items())))
    if key not in _full:
        d = H.Drape(args(**kw), comm)
        d.run()
        _full[key] = d.results()
    return _full[key]


def _equator_change(comm_a, kw_a, comm_b, kw_b):
    """|equator angle of run a − of run b| [deg] (full runs, cached)."""
    return abs(_full_run(comm_a, **kw_a)["equator_diagonal_angle_deg"]
               - _full_run(comm_b, **kw_b)["equator_diagonal_angle_deg"])


@pytest.mark.slow
def test_full_drape_default_acceptance(comm):
    """Default configuration (n = 25, 1250 cells, the shell's bending, holder 300 N, flange gap
    0.7 mm, 1 m/s, mass scaling 25, 40 ms hold at 100/s): contact, energy, apex, at rest; the
    diagonal follows the fishnet in the zero-shear zone around the apex (to a polar angle of 45°;
    further out the sheet bulges off the dome, docs/drape.md)."""
    res = _full_run(comm)
    assert max(res["penetration_max_mm"].values()) <= 0.1
    assert res["energy_balance_rel_tool_work"] < 0.05
    assert abs(res["apex_angle_deg"] - 90.0) < 2.0
    assert res["kinetic_over_internal_end"] < 0.01
    net = fishnet.fishnet_drape(side_m=0.32, spacing_m=0.00625, dome_radius_m=moulds.DOME_RADIUS_M)
    s, a = net.diagonal()
    d = res["diagonal"]
    pol = np.asarray(d["polar_angle_deg"])
    apex = pol < 45.0
    ref = np.interp(np.radians(pol[apex]) * moulds.DOME_RADIUS_M, s, np.minimum(a, 180 - a))
    assert np.max(np.abs(np.asarray(d["angle_deg"])[apex] - ref)) < 3.0


@pytest.mark.slow
def test_full_drape_equator_in_the_papers_window(comm):
    assert 34.0 <= _full_run(comm)["equator_diagonal_angle_deg"] <= 39.0


@pytest.mark.slow
def test_full_drape_half_tool_speed_within_1_degree(comm):
    assert _equator_change(comm, {}, comm, {"speed": 0.5}) < 1.0


@pytest.mark.slow
def test_full_drape_ranks_within_1_degree(comm):
    """2 ranks against a serial copy (the mesh partition is repeatable: one PT-Scotch thread);
    measured 38.455° against 38.373°."""
    if comm.size == 1:
        pytest.skip("run on 2 ranks: compares the distributed drape with a serial copy")
    assert _equator_change(comm, {}, MPI.COMM_SELF, {}) < 1.0


@pytest.mark.slow
@pytest.mark.xfail(strict=False, reason="at n = 50 cells of the flange next to the cavity's rim "
                   "fold (Table 2's constant shear rigidity has no locking) and the run stops "
                   "[dt_collapsed]; regularised (shear locking below 20 deg, or the yarns' in-plane "
                   "bending 0.1 N.m) it lies on the dome and gives 48.85 / 47.86 deg, against "
                   "38.4 deg at n = 25 where a bulge lifts the sheet off the dome, see docs/drape.md")
def test_full_drape_twice_finer_mesh_within_1_5_degrees(comm):
    assert _equator_change(comm, {}, comm, {"n": 50}) < 1.5


@pytest.mark.slow
def test_full_drape_dry_fabric_bending_stays_above_the_window(comm):
    """The dry fabric's bending (2e-4 N·m, 2000 × softer than the shell's) lets the sheet wrinkle
    into the 2.4 mm clearance between dome and cavity instead of shearing: at rest 50.8° at the
    equator, and nodes on the dome stand off it by more than 1 mm between polar 60° and 85°."""
    res = _full_run(comm, bending="dry")
    assert res["equator_diagonal_angle_deg"] > 45.0
    g = res["dome_gaps"]
    band = dict(zip(g["band_lo_deg"], g["max_gap_m"]))
    assert max(band[60.0], band[75.0]) > 1e-3


def test_well_posed_measures_of_synthetic_diagonals():
    """The measures that converge with the mesh, on closed forms: a yarn angle linear in the polar
    angle interpolates exactly at the stations; a quadratic one extrapolates exactly to the
    equator from the last three points on the dome (none when the sheet leaves it before 80°);
    a gap profile rising through 0.5 mm gives its
    crossing; a corner moved 10 mm towards the axis draws in by 10 mm."""
    pol = np.linspace(2.0, 88.0, 30)
    a = 90.0 - 0.4 * pol
    assert HM.at_polar_angles(pol, a) == pytest.approx([90.0 - 0.4 * s for s in HM.POLAR_STATIONS_DEG])
    assert HM.POLAR_BINS_DEG == (45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0, 80.0, 85.0)
    short = HM.at_polar_angles(pol[pol < 83.0], a[pol < 83.0], HM.POLAR_BINS_DEG)
    assert short[:-1] == pytest.approx([90.0 - 0.4 * s for s in HM.POLAR_BINS_DEG[:-1]])
    assert math.isnan(short[-1])                               # 85° lies past the last point
    quad = 90.0 - 0.2 * pol - 0.003 * pol ** 2
    assert HM.dome_side_equator_deg(pol, quad, pol < 85.0) == pytest.approx(90.0 - 18.0 - 0.003 * 8100.0)
    assert math.isnan(HM.dome_side_equator_deg(pol, quad, pol < 70.0))   # off the dome from 70°
    gap = np.where(pol < 60.0, 1e-5, 1e-4 * (pol - 60.0))      # 0.5 mm at 65°
    assert HM.liftoff_polar_deg(pol, gap) == pytest.approx(65.0, abs=1e-9)
    assert math.isnan(HM.liftoff_polar_deg(pol, np.zeros_like(pol)))
    ref = np.array([[[0.0, 0.0, 0.1], [0.16, 0.16, 0.1], [0.16, 0.0, 0.1]]])
    cur = ref.copy()
    cur[0, 1, :2] -= 0.01 * np.array([1.0, 1.0]) / math.sqrt(2.0)
    assert HM.corner_draw_in_m(ref, cur) == pytest.approx(0.01, rel=1e-12)


def test_quick_drape_reports_the_well_posed_measures(quick):
    _, res = quick
    wp = res["well_posed"]
    assert len(wp["diagonal_angle_at_stations_deg"]) == len(HM.POLAR_STATIONS_DEG)
    assert 60.0 < wp["diagonal_angle_at_stations_deg"][0] < 90.0       # polar 45°: mild shear
    assert 0.0 < wp["corner_draw_in_m"] < 0.05
    net = fishnet.fishnet_drape(side_m=0.32, spacing_m=0.00625, dome_radius_m=moulds.DOME_RADIUS_M)
    fw = HM.fishnet_well_posed(net)
    assert fw["dome_side_equator_deg"] == pytest.approx(net.equator_diagonal_angle_deg())
    # the fishnet's polar-angle curve against its own arc-length curve (on the dome arc = R·polar)
    s, ang = net.diagonal()
    for key in ("stations", "bins"):
        for st, val in zip(fw[f"polar_{key}_deg"], fw[f"diagonal_angle_at_{key}_deg"]):
            ref = np.interp(math.radians(st) * moulds.DOME_RADIUS_M, s, np.minimum(ang, 180 - ang))
            assert val == pytest.approx(ref, abs=1e-9)
    assert len(wp["diagonal_angle_at_bins_deg"]) == len(HM.POLAR_BINS_DEG)
    assert wp["diagonal_angle_at_bins_deg"][0] == wp["diagonal_angle_at_stations_deg"][0]


def test_quick_drape_on_meshed_moulds(comm):
    """The paper's moulds as gmsh surfaces (4 mm facets) through the meshed tools' distance
    queries: the quick drape closes, holds, balances its energy and stays out of the moulds
    like the analytic one (0.04 mm into the cavity there; the meshed rim's exact distance rounds
    the contact surface about the sharp rim, where the coarse sheet creases: ≤ 0.15 mm)."""
    d = H.Drape(args(**QUICK, mould_facet_m=0.004), comm)
    assert type(d.lower.shape).__name__ == "TriangulatedShape"
    d.run()
    res = d.results()
    assert res["penetration_max_mm"]["lower"] <= 0.1 and res["penetration_max_mm"]["upper"] <= 0.15
    assert res["energy_balance_rel_tool_work"] < 0.05
    assert abs(res["apex_angle_deg"] - 90.0) < 2.0
    assert d.upper.translation(d.ex.t)[2] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="rim_radius must be 0 with mould_facet_m"):
        args(mould_facet_m=0.004, rim_radius=0.003)
