"""The double-dome benchmark case: 1 rank = a serial copy over its first steps (the demo's run to
the end: tests/test_demos.py; the geometry's own tests: tests/test_double_dome_geometry.py)."""
import numpy as np
import pytest
from mpi4py import MPI

from fabric_dolfinx.cases.double_dome.config import DoubleDomeConfig
from fabric_dolfinx.cases.double_dome.run import tools
from fabric_dolfinx.forming import PressForming, meshed_contact_margin_m

#: the demo's reduced-cost variant: 12 mm cells (20 × 11 squares on the quarter), 5 mm tool
#: facets, heavy mass scaling, a short hold at 400/s (the default: 4.5 mm cells, 2 mm facets,
#: mass scaling 25)
QUICK = dict(spacing_m=0.012, tool_facet_m=0.005, mass_scaling=100.0, hold=0.01,
             hold_damping=400.0, frames=0)


def test_double_dome_same_on_serial_copy(comm):
    """The distributed run and a serial copy per rank agree over the first 200 steps (die and
    holder clamping the flange, the blank bending over the punch): 3e-8 relative measured on 2
    ranks. Later the paths part on round-off, amplified by the contacts switching: the small
    penalty energy parts first (3e-5 at 250 steps, 1e-3 at 400), the rest follows (O(1) in the
    small figures by 1600; the formed part agrees within 0.06° RMS on the lines between 1 and 2
    ranks: docs/forming.md)."""
    cfg = DoubleDomeConfig(**QUICK)
    fab = cfg.fabric()
    punch, die, footprint = tools(cfg, fab.thickness_m)
    out = []
    for c in (comm, MPI.COMM_SELF):
        m = PressForming(cfg, fab, punch, die, footprint, c,
                         contact_margin_m=meshed_contact_margin_m(), holder_floor_z_m=0.0)
        h = m.ex.run(m.t_end, max_steps=200)[-1]
        assert h.penalty > 0 and h.friction > 0 and abs(h.tool_force["die"][2]) > 1.0
        out.append([h.internal, h.kinetic, h.tool_work, h.friction, h.damping, h.penalty,
                    h.tool_force["die"][2], h.t])
    assert np.allclose(out[0], out[1], rtol=1e-5, atol=1e-12)


def _over(points, triangles, xy):
    """Whether plan points xy lie over the facets (exact barycentric test, every facet)."""
    P, T = points[:, :2], triangles
    inside = np.zeros(len(xy), dtype=bool)
    for k in range(0, len(T), 2000):
        a, b, c = (P[T[k:k + 2000, j]] for j in range(3))
        e1, e2 = b - a, c - a
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        ok = np.abs(det) > 1e-14
        a, e1, e2, det = a[ok], e1[ok], e2[ok], det[ok]
        r = xy[:, None, :] - a[None]
        s = (r[..., 0] * e2[:, 1] - r[..., 1] * e2[:, 0]) / det
        t = (e1[:, 0] * r[..., 1] - e1[:, 1] * r[..., 0]) / det
        inside |= np.any((s >= -1e-12) & (t >= -1e-12) & (s + t <= 1 + 1e-12), axis=1)
    return inside


def test_holder_footprint_reaches_every_point_under_the_die_face():
    """The holder presses wherever the die's flat face is over its plane: every plan point over
    both (an exact test of their facets) is in its footprint, the rows of the default blank's
    lattice included (one lies 0.23 mm beyond the ridge's foot; a node there that the die pushes
    with nothing under it is kicked off the flange and feeds the flange's chatter)."""
    from fabric_dolfinx.cases.double_dome.geometry import tool_meshes
    from fabric_dolfinx.forming import press
    cfg = DoubleDomeConfig(tool_facet_m=0.005, holder_force=200.0)
    fab = cfg.fabric()
    punch, die, footprint = tools(cfg, fab.thickness_m)
    pr = press(punch, die, fab.thickness_m, speed_m_per_s=1.0, ramp_s=0.01, punch_friction=0.2,
               die_friction=0.2, holder_footprint=footprint, holder_force_N=200.0)
    m = tool_meshes(cfg.dims(), cfg.tool_facet_m, tools=("die", "holder"))
    (Pd, Td), (Ph, Th) = m["die"], m["holder"]
    flat = np.all(np.abs(Pd[Td, 2] - Pd[:, 2].min()) <= 1e-9, axis=1)
    h = DoubleDomeConfig().spacing_m
    gx, gy = np.meshgrid(np.arange(0.0, 0.2351, h), np.arange(0.0, 0.1351, h), indexing="ij")
    rng = np.random.default_rng(4)
    xy = np.concatenate([np.column_stack([gx.ravel(), gy.ravel()]),
                         rng.uniform((0, 0), (0.235, 0.135), (20000, 2))])
    both = _over(Pd, Td[flat], xy) & _over(Ph, Th, xy)
    assert both.sum() > 1000
    assert np.all(pr.holder.in_footprint(xy[both]))


def test_rigid_holder_ring_closes_the_energy_balance(comm):
    """``holder_mass_factor`` 2 on the quick double dome: the ring, a rigid body of twice the
    mass-scaled flange over its footprint, moves with the die; the run ends at rest with the
    energy balanced (measured 0.32 % serially, 0.14 % on 2 ranks; the massless ring 1.30 % /
    1.05 %). On the violent quick hemisphere drape (4 m/s, 20 mm cells) the heavy ring strikes a
    few nodes and penetrates 1.1 mm on 2 ranks: it is an option for flat, clamped flanges."""
    cfg = DoubleDomeConfig(**QUICK, holder_mass_factor=2.0)
    fab = cfg.fabric()
    punch, die, footprint = tools(cfg, fab.thickness_m)
    m = PressForming(cfg, fab, punch, die, footprint, comm,
                     contact_margin_m=meshed_contact_margin_m(), holder_floor_z_m=0.0)
    over = m.holder.in_footprint(m.ex.positions()[:, :2])
    assert m.holder.mass == pytest.approx(
        2.0 * comm.allreduce(float(m.ex.m[over].sum()), op=MPI.SUM), rel=1e-12)
    m.run()
    res = m.solver_results()
    assert res["energy_balance_rel_tool_work"] < 0.01
    assert res["kinetic_over_internal_end"] < 2e-3
    assert max(res["penetration_max_mm"].values()) < 0.1
