"""Rigid tools: signed distances, normals, motion, penalty and friction forces by hand."""
import math

import numpy as np
import pytest

from fabric_dolfinx import contact_kernel as CK
from fabric_dolfinx import tools as T

#: the contact paths installed here (the compiled one needs numba)
KERNELS = ["numpy"] + (["numba"] if CK.AVAILABLE else [])
needs_numba = pytest.mark.skipif(not CK.AVAILABLE, reason="numba not installed")


def test_sphere_distance_and_normal():
    s = T.Sphere(2.0, centre=(1.0, 0.0, 0.0))
    d, n = s.distance(np.array([[4.0, 0.0, 0.0], [1.0, 1.0, 0.0]]))
    assert d.tolist() == [1.0, -1.0]
    assert np.allclose(n, [[1, 0, 0], [0, 1, 0]])
    d, n = T.Sphere(2.0, inverted=True).distance(np.array([[0.0, 0.0, 1.5]]))
    assert d[0] == pytest.approx(0.5) and np.allclose(n, [[0, 0, -1]])


def test_plane_box_cylinder():
    d, n = T.HalfSpace((0, 0, 1), (0, 0, 2)).distance(np.array([[5.0, 3.0, 1.25]]))
    assert d[0] == pytest.approx(0.25) and np.allclose(n, [[0, 0, 1]])
    b = T.Box((0, 0, 0), (2, 2, 2))
    d, n = b.distance(np.array([[3.0, 1.0, 1.0], [3.0, 3.0, 1.0], [1.0, 1.0, 1.8]]))
    assert np.allclose(d, [1.0, math.sqrt(2), -0.2])
    assert np.allclose(n, [[1, 0, 0], [1 / math.sqrt(2), 1 / math.sqrt(2), 0], [0, 0, 1]])
    c = T.Cylinder(1.0, 2.0)
    d, n = c.distance(np.array([[0.0, 3.0, 0.0], [0.0, 0.0, 1.5], [2.0, 0.0, 2.0], [0.5, 0, 0.1]]))
    assert np.allclose(d, [2.0, 0.5, math.sqrt(2), -0.5])
    assert np.allclose(n[:3], [[0, 1, 0], [0, 0, 1], [1 / math.sqrt(2), 0, 1 / math.sqrt(2)]])
    assert np.allclose(n[3], [1, 0, 0])


def test_dome_on_base_and_cavity():
    for lower in (T.dome_on_base(0.097), T.dome_on_base(0.097, 0.26)):
        _check_lower(lower)
    upper = T.cavity_block(0.100, 0.003)
    d, n = upper.distance(np.array([[0, 0, 0.0973], [0.15, 0.0, 0.00029]]))
    assert np.allclose(d, [0.0027, 0.00271])
    assert np.allclose(n, [[0, 0, -1], [0, 0, -1]])


def test_rounded_cavity_rim_against_a_sampled_profile():
    """The rim fillet's signed distance against brute force: the nearest of 30 000 points
    sampled along the rounded meridian profile (face, fillet arc, cavity), for random points of
    the air near the rim, in a meridian plane turned by 0.3 rad; normals against central
    differences of the distance."""
    Rc, g, rho = 0.1, 0.0007, 0.003
    sh = T.cavity_block(Rc, g, rim_radius_m=rho)
    zc = g + rho
    C = np.array([math.sqrt((Rc + rho) ** 2 - zc ** 2), zc])      # written here, not read
    a_cav = math.atan2(-C[1], -C[0])                                # towards the cavity
    arc = np.linspace(a_cav, -0.5 * math.pi, 10000)
    prof = np.r_[np.c_[C[0] + rho * np.cos(arc), C[1] + rho * np.sin(arc)],
                 np.c_[np.linspace(C[0], 0.13, 10000), np.full(10000, g)],
                 np.c_[Rc * np.cos(np.linspace(math.atan2(C[1], C[0]), 0.5 * math.pi, 10000)),
                       Rc * np.sin(np.linspace(math.atan2(C[1], C[0]), 0.5 * math.pi, 10000))]]
    rng = np.random.default_rng(1)
    q = np.c_[rng.uniform(0.09, 0.112, 600), rng.uniform(-0.004, 0.008, 600)]
    p3 = np.c_[q[:, 0] * math.cos(0.3), q[:, 0] * math.sin(0.3), q[:, 1]]
    d, n = sh.distance(p3)
    assert np.array_equal(sh.sdf(p3), d)           # the distance-only path, bitwise
    air = d > 0
    assert air.sum() > 200
    brute = np.sqrt(((q[air, None, :] - prof[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    assert np.abs(d[air] - brute).max() < 1e-6        # m; the sampling's resolution
    h = 1e-7
    grad = np.stack([(sh.distance(p3 + h * e)[0] - sh.distance(p3 - h * e)[0]) / (2 * h)
                     for e in np.eye(3)], axis=1)
    assert np.abs(grad[air] - n[air]).max() < 1e-6
    # away from the rim it is the sharp block's distance
    far = np.array([[0.0, 0.0, 0.05], [0.2, 0.0, -0.001]])
    assert np.allclose(sh.distance(far)[0], T.cavity_block(Rc, g).distance(far)[0], atol=1e-15)
    with pytest.raises(ValueError, match="rim_radius_m"):
        T.cavity_block(Rc, g, rim_radius_m=-1.0)


def _check_lower(lower):
    pts = np.array([[0, 0, 0.1], [0.15, 0.0, 0.002], [0.097 * math.cos(0.3), 0, 0.097 * math.sin(0.3)]])
    d, n = lower.distance(pts)
    assert np.allclose(d, [0.003, 0.002, 0.0], atol=1e-15)
    assert np.allclose(n[:2], [[0, 0, 1], [0, 0, 1]])


def test_smooth_stroke():
    m = T.SmoothStroke(0.1, 0.5, 0.04)
    T_end = 0.1 / 0.5 + 0.04
    assert m.duration_s == pytest.approx(T_end)
    assert np.allclose(m.position(0.0), 0.0) and m.speed_at(0.0) == 0.0
    assert m.speed_at(0.02) == pytest.approx(0.5 * (3 * 0.25 - 2 * 0.125))
    assert m.position(0.04)[2] == pytest.approx(-0.5 * 0.04 / 2)           # half the ramp
    assert m.position(T_end)[2] == pytest.approx(-0.1)
    assert m.position(10.0)[2] == pytest.approx(-0.1) and m.speed_at(10.0) == 0.0
    # position is the integral of the speed (midpoint rule, fine grid)
    t = np.linspace(0, T_end, 20001)
    v = np.array([m.speed_at(x) for x in 0.5 * (t[1:] + t[:-1])])
    assert np.sum(v * np.diff(t)) == pytest.approx(0.1, rel=1e-6)
    with pytest.raises(ValueError, match="ramp_s"):
        T.SmoothStroke(0.01, 0.5, 0.04)


@pytest.mark.parametrize("kernel", KERNELS)
def test_penalty_and_friction_by_hand(kernel):
    tool = T.RigidTool("plate", T.HalfSpace((0, 0, 0), (0, 0, 1)), friction=0.5,
                       motion=T.SmoothStroke(1.0, 2.0, 0.0, direction=(1, 0, 0)), kernel=kernel)
    x = np.array([[0.0, 0.0, 0.0001], [0.0, 0.0, 0.01]])
    v = np.array([[5.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    k, off, eps = 1.0e6, 0.0003, 0.01
    c = tool.contact(x, v, 0.1, k, off, eps)
    g = 0.0001 - 0.0003
    assert c.gap[0] == pytest.approx(g) and c.gap[1] == pytest.approx(0.0097)
    assert np.allclose(c.normal_force[0], [0, 0, -k * g])
    vt = np.array([5.0 - 2.0, 1.0, 0.0])          # relative to the tool moving at 2 m/s along x
    ft = -0.5 * k * (-g) * vt / math.sqrt(vt @ vt + eps ** 2)
    assert np.allclose(c.friction_force[0], ft)
    assert np.allclose(c.force[1], 0.0)
    assert c.penalty_energy == pytest.approx(0.5 * k * g * g)
    # friction never exceeds μ·|f_n|
    assert np.linalg.norm(c.friction_force[0]) <= 0.5 * np.linalg.norm(c.normal_force[0])


def test_bad_input():
    with pytest.raises(ValueError, match="radius"):
        T.Sphere(-1.0)
    with pytest.raises(ValueError, match="friction"):
        T.RigidTool("x", T.Sphere(1.0), friction=-0.1)
    with pytest.raises(ValueError, match="base_radius_m"):
        T.dome_on_base(0.1, 0.05)


@pytest.mark.parametrize("kernel", KERNELS)
def test_friction_stick_limit(kernel):
    tool = T.RigidTool("plate", T.HalfSpace((0, 0, 0), (0, 0, 1)), friction=0.5, kernel=kernel)
    x = np.array([[0.0, 0.0, -0.001]])
    v = np.array([[1e-3, 0.0, 0.0]])
    c = tool.contact(x, v, 0.0, 1.0e6, 0.0, 1e-6, stick_limit=2.0)
    # μ|f_n| = 500 N would reverse the sliding; the cap (m/Δt)·|v_t| = 2e-3 N stops it exactly
    assert np.allclose(c.friction_force, [[-2.0e-3, 0.0, 0.0]])


def _near_the_moulds(m, rng):
    """Points around a dome of 97 mm on its base: on the sphere ± 1 mm, and on the flange."""
    th, ph = rng.uniform(0, np.pi / 2, m), rng.uniform(0, 2 * np.pi, m)
    r = 0.097 + rng.normal(0.0, 1e-3, m)
    x = np.column_stack([r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)])
    x[: m // 5, :2] *= 1.4
    x[: m // 5, 2] = rng.normal(0.0, 5e-4, m // 5)
    return x


@needs_numba
@pytest.mark.parametrize("name", ["dome", "cavity", "tilted plane", "three balls", "cavity, moving"])
def test_compiled_contact_equals_numpy(name):
    """The compiled pass gives the numpy path's contacts (nodes, forces, gaps, energy) to
    round-off, on all nodes and on a subset, with friction capped or not."""
    rng = np.random.default_rng(7)
    m = 600
    x = _near_the_moulds(m, rng)
    v = rng.normal(0.0, 0.3, (m, 3))
    k, stick = rng.uniform(1e4, 3e4, m), rng.uniform(0.0, 40.0, m)
    motion, mu = None, 0.3
    shape = {"dome": T.dome_on_base(0.097),
             "cavity": T.cavity_block(0.0974, 7e-4),
             "tilted plane": T.HalfSpace((0.0, 0.0, 0.05), (0.3, -0.2, 1.0)),
             "three balls": T.Union(T.Sphere(0.097), T.Sphere(0.05, centre=(0.06, 0.0, 0.08)),
                                    T.Sphere(0.2, inverted=True)),
             "cavity, moving": T.cavity_block(0.0974, 7e-4)}[name]
    if name == "cavity, moving":
        motion, mu = T.SmoothStroke(0.01, 1.0, 0.004), 0.5
    a, b = (T.RigidTool(name, shape, friction=mu, motion=motion, kernel=kn) for kn in ("numba", "numpy"))
    assert a._program is not None and b._program is None
    sub = rng.choice(m, 200, replace=False)
    for t, nodes, sl in ((0.0, None, stick), (0.006, None, None), (0.006, sub, stick)):
        ca = a.contact(x, v, t, k, 2.9e-4, 0.01, stick_limit=sl, nodes=nodes)
        cb = b.contact(x, v, t, k, 2.9e-4, 0.01, stick_limit=sl, nodes=nodes)
        assert ca.index.size > 10
        assert np.array_equal(ca.index, cb.index)
        assert np.allclose(ca.gap, cb.gap, rtol=0, atol=1e-15)
        scale = float(np.abs(cb.normal_pen).max())
        assert np.allclose(ca.normal_pen, cb.normal_pen, rtol=0, atol=1e-12 * scale)
        assert np.allclose(ca.friction_pen, cb.friction_pen, rtol=0, atol=1e-12 * scale)
        assert np.allclose(ca.force_pen, cb.normal_pen + cb.friction_pen, rtol=0, atol=1e-12 * scale)
        assert ca.penalty_energy == pytest.approx(cb.penalty_energy, rel=1e-12)
        if nodes is not None:
            assert np.array_equal(ca.gap_index, nodes) and ca.num_nodes == m


def _elastic_friction_by_hand(fn, v, v_tool, mu, kt, s_old, dt):
    """The elastic-stick update of one node written out from its definition: the old stick
    displacement turned into the tangent plane, plus the tangential slip, returned to the
    cone |k_t·s| ≤ μ·|f_n|."""
    n = fn / np.linalg.norm(fn)
    P = np.eye(3) - np.outer(n, n)
    s = P @ s_old + dt * (P @ (v - v_tool))
    lim = mu * np.linalg.norm(fn) / kt
    if np.linalg.norm(s) > lim:
        s = s * lim / np.linalg.norm(s)
    return -kt * s, s


@pytest.mark.parametrize("kernel", KERNELS)
def test_elastic_friction_sticks_inside_the_cone_and_slides_on_it(kernel):
    """Per node: the spring force of the grown stick displacement where it lies inside the
    Coulomb cone, the cone's force μ·|f_n| along it where not; a node not in the index keeps
    its s_new untouched; numba and numpy give the same to round-off."""
    rng = np.random.default_rng(11)
    m, p = 40, 30
    index = np.sort(rng.choice(m, p, replace=False)).astype(np.int64)
    fn = rng.normal(0.0, 1.0, (p, 3)) * rng.uniform(0.1, 5.0, (p, 1))
    v = rng.normal(0.0, 0.2, (m, 3))
    v_tool = np.array([0.0, 0.05, -1.0])
    kt = rng.uniform(1e3, 1e4, m)
    s_old = rng.normal(0.0, 2e-4, (m, 3))
    s_new = np.full((m, 3), 7.0)
    fric, f = CK.elastic_friction(index, fn, v, v_tool, 0.3, kt, s_old, s_new, 1e-4, kernel=kernel)
    sticking = 0
    for j, i in enumerate(index):
        fr, s = _elastic_friction_by_hand(fn[j], v[i], v_tool, 0.3, kt[i], s_old[i], 1e-4)
        assert np.allclose(fric[j], fr, rtol=1e-12, atol=1e-14)
        assert np.allclose(s_new[i], s, rtol=1e-12, atol=1e-18)
        assert abs(fric[j] @ fn[j]) < 1e-9 * np.linalg.norm(fn[j]) * (1.0 + np.linalg.norm(fr))
        assert np.linalg.norm(fric[j]) <= 0.3 * np.linalg.norm(fn[j]) * (1 + 1e-12)
        sticking += np.linalg.norm(fr) < 0.3 * np.linalg.norm(fn[j]) * (1 - 1e-9)
    assert 0 < sticking < p                            # both branches taken
    assert np.allclose(f, fn + fric, rtol=0, atol=1e-15)
    rest = np.setdiff1d(np.arange(m), index)
    assert np.all(s_new[rest] == 7.0)


@needs_numba
@pytest.mark.parametrize("mass", [None, 0.05])
def test_compiled_blank_holder_equals_numpy(mass):
    """The ring's compiled footprint, height and forces are the numpy path's: massless (the
    solved height) and rigid (its leapfrog), over a few steps."""
    rng = np.random.default_rng(3)
    m = 500
    x = np.column_stack([rng.uniform(0, 0.16, m), rng.uniform(0, 0.16, m),
                         rng.normal(3e-4, 2e-4, m)])
    v = rng.normal(0.0, 0.1, (m, 3))
    k, stick = rng.uniform(1e4, 2e4, m), rng.uniform(0.0, 50.0, m)
    rings = [T.BlankHolder("holder", lambda t: 2e-3 - 0.1 * t, lambda t: np.array([0.0, 0.0, -0.1]),
                           0.11, 300.0, friction=0.2, mass_kg=mass, kernel=kn, floor_z=-1.0)
             for kn in ("numba", "numpy")]
    touched = 0
    for n in range(20):
        t = 2e-5 * n
        ca, cb = (r.contact(x, v, t, k, 2.9e-4, 0.01, stick_limit=stick) for r in rings)
        assert rings[0].z == pytest.approx(rings[1].z, rel=0, abs=1e-15)
        assert np.array_equal(ca.index, cb.index) and np.array_equal(ca.gap_index, cb.gap_index)
        assert np.allclose(ca.gap, cb.gap, rtol=0, atol=1e-15)
        assert np.allclose(ca.force_pen, cb.force_pen, rtol=0, atol=1e-9)
        touched += ca.index.size
    assert touched > (100 if mass is None else 10)
    if mass is None:                                 # the set force, held
        assert float(ca.normal_pen[:, 2].sum()) == pytest.approx(300.0, rel=1e-9)


def test_contact_kernel_choice():
    with pytest.raises(ValueError, match="kernel must be one of"):
        T.RigidTool("x", T.Sphere(1.0), kernel="fortran")
    if CK.AVAILABLE:
        with pytest.raises(ValueError, match="Box has no program"):
            T.RigidTool("x", T.Box((0, 0, 0), (1, 1, 1)), kernel="numba")
        # a shape without a program takes the numpy path under "auto"
        assert T.RigidTool("x", T.Box((0, 0, 0), (1, 1, 1)))._program is None
        assert T.cavity_block(0.1, 7e-4, rim_radius_m=3e-3).program() is None
    # the translation is kept for its time and cannot be changed by its reader
    tool = T.RigidTool("x", T.Sphere(1.0), motion=T.SmoothStroke(1.0, 1.0, 0.1))
    tr = tool.translation(0.3)
    assert not tr.flags.writeable and tool.translation(0.3) is tr
    assert tool.translation(0.4)[2] < tr[2]
    with pytest.raises(ValueError, match="nodes must be None"):
        _holder(F=5.0).contact(np.zeros((2, 3)), np.zeros((2, 3)), 0.0, 1.0, 0.0, 1e-3, nodes=[0])


def test_sdf_matches_distance():
    rng = np.random.default_rng(1)
    p = rng.uniform(-0.3, 0.3, size=(200, 3))
    for s in (T.Sphere(0.1), T.Sphere(0.1, inverted=True), T.HalfSpace((0, 0, 0.01), (0, 1, 1)),
              T.Box((-0.1, -0.1, -0.1), (0.1, 0.05, 0.2)), T.Cylinder(0.1, 0.2),
              T.dome_on_base(0.097), T.dome_on_base(0.097, 0.26), T.cavity_block(0.1, 0.003)):
        assert np.allclose(s.sdf(p), s.distance(p)[0], rtol=0, atol=1e-15)


# ----------------------------------------------------------------------- blank holder
def _holder_height_by_sorting(zc, k, F):
    """Independent solution of Σ k_i·max(0, z − zc_i) = F: walk the sorted contact heights."""
    o = np.argsort(zc)
    zs, ks = zc[o], k[o]
    K = S = 0.0
    for i in range(len(zs)):
        K += ks[i]
        S += ks[i] * zs[i]
        z = (F + S) / K                   # all nodes 0..i in contact
        if i == len(zs) - 1 or z <= zs[i + 1]:
            return z
    raise AssertionError("unreachable")


def _holder(F=3.0, r_in=1.0, face=lambda t: 1.0, mu=0.0, comm=None):
    return T.BlankHolder("holder", face, lambda t: (0.0, 0.0, -0.5), r_in, F, friction=mu,
                         comm=comm, floor_z=-10.0)


def test_blank_holder_force_is_the_set_force():
    rng = np.random.default_rng(3)
    m = 40
    x = np.column_stack([rng.uniform(1.2, 2.0, m), rng.uniform(0, 1, m), rng.uniform(0.5, 0.9, m)])
    x[:5, :2] = 0.1                                  # inside the ring's hole: never touched
    k = rng.uniform(50.0, 150.0, m)
    off, F = 0.01, 3.0
    h = _holder(F)
    c = h.contact(x, np.zeros_like(x), 0.0, k, off, 1e-3)
    r = np.hypot(x[:, 0], x[:, 1])
    out = r < 1.0
    z_ref = _holder_height_by_sorting(x[~out, 2] - off, k[~out], F)
    assert h.z == pytest.approx(z_ref, rel=1e-12, abs=1e-14)
    assert c.normal_force[:, 2].sum() == pytest.approx(F, rel=1e-9)
    assert np.all(c.force[out] == 0.0) and np.all(c.normal_force[:, :2] == 0.0)
    pen = np.maximum(0.0, z_ref + off - x[:, 2])
    pen[out] = 0.0
    assert np.allclose(c.normal_force[:, 2], k * pen, rtol=1e-9, atol=1e-14)
    assert c.penalty_energy == pytest.approx(0.5 * np.sum(k * pen ** 2), rel=1e-9)
    # warm start from the last height, after the sheet moved: the same answer as from scratch
    x2 = x.copy()
    x2[:, 2] += 0.05 * rng.standard_normal(m)
    h.contact(x2, np.zeros_like(x), 1e-3, k, off, 1e-3)
    assert h.z == pytest.approx(_holder_height_by_sorting(x2[~out, 2] - off, k[~out], F), rel=1e-12)
    assert h.iterations <= 10


def test_blank_holder_cap_floor_and_velocity():
    off = 0.01
    x = np.array([[1.5, 0.0, 0.99]])                 # touching the face at z = 1
    k = np.array([1.0])                              # too soft to carry F below the cap
    h = _holder(F=3.0)
    c = h.contact(x, np.zeros_like(x), 0.0, k, off, 1e-3)
    assert h.z == pytest.approx(1.0 - off)           # capped at face − offset
    assert c.normal_force[0, 2] == pytest.approx(k[0] * (1.0 - off + off - 0.99))
    none = h.contact(np.array([[0.2, 0.0, 0.5]]), np.zeros((1, 3)), 1e-3, k, off, 1e-3)
    assert np.all(none.force == 0.0)                 # nothing in the footprint
    fl = T.BlankHolder("h", lambda t: 1.0, lambda t: (0, 0, -0.5), 1.0, 3.0, floor_z=0.5)
    fl.contact(np.array([[1.5, 0.0, 0.3]]), np.zeros((1, 3)), 0.0, np.array([100.0]), off, 1e-3)
    assert fl.z == 0.5                               # on its stop
    # ring velocity: the rate of its solved height
    h2 = _holder(F=1.0)
    xs = np.array([[1.5, 0.0, 0.5]])
    h2.contact(xs, np.zeros((1, 3)), 0.0, np.array([100.0]), off, 1e-3)
    assert np.allclose(h2.velocity(0.0), (0.0, 0.0, -0.5))      # one solve: the face's velocity
    h2.contact(xs - [0, 0, 0.02], np.zeros((1, 3)), 0.01, np.array([100.0]), off, 1e-3)
    assert np.allclose(h2.velocity(0.01), (0.0, 0.0, -2.0))


def test_blank_holder_friction_opposes_sliding():
    off = 0.0
    x = np.array([[1.5, 0.0, 0.5], [1.6, 0.0, 0.5]])
    v = np.array([[0.3, 0.0, 0.0], [0.0, -0.2, 0.0]])
    h = _holder(F=2.0, mu=0.4)
    c = h.contact(x, v, 0.0, np.array([10.0, 10.0]), off, 1e-9)
    assert np.allclose(c.normal_force[:, 2], [1.0, 1.0])
    assert np.allclose(c.friction_force, [[-0.4, 0, 0], [0, 0.4, 0]], atol=1e-8)


def test_blank_holder_parallel_equals_serial(comm):
    from mpi4py import MPI
    rng = np.random.default_rng(11)
    m = 30 * comm.size
    x = np.column_stack([rng.uniform(1.2, 2.0, m), np.zeros(m), rng.uniform(0.5, 0.9, m)])
    k = rng.uniform(50.0, 150.0, m)
    mine = np.arange(m) % comm.size == comm.rank
    hp = _holder(F=5.0, comm=comm)
    cp = hp.contact(x[mine], np.zeros((mine.sum(), 3)), 0.0, k[mine], 0.0, 1e-3)
    hs = _holder(F=5.0)
    hs.contact(x, np.zeros_like(x), 0.0, k, 0.0, 1e-3)
    assert hp.z == pytest.approx(hs.z, rel=1e-12)
    assert comm.allreduce(float(cp.normal_force[:, 2].sum()), op=MPI.SUM) == pytest.approx(5.0, rel=1e-9)


def test_blank_holder_bad_input():
    with pytest.raises(ValueError, match="force_N"):
        T.BlankHolder("h", lambda t: 0.0, lambda t: (0, 0, 0), 0.1, -1.0)
    with pytest.raises(ValueError, match="inner_radius_m"):
        T.BlankHolder("h", lambda t: 0.0, lambda t: (0, 0, 0), 0.0, 1.0)


def test_rigid_blank_holder_oscillates_as_a_mass_on_springs():
    """A rigid ring of mass M under a constant force F, placed touching N fixed nodes of
    stiffness k: M·z̈ = F − N·k·(z − z_t), so z − z_t = (F/K)(1 − cos ωt), ω = √(K/M), K = N·k
    (closed form); the leapfrog follows it to O((ω·Δt)²) and keeps ½Mż² + ½K·pen² − F·pen."""
    N, k, M, F, off = 20, 400.0, 0.5, 3.0, 0.01
    x = np.column_stack([np.linspace(1.2, 2.0, N), np.zeros(N), np.full(N, 0.5)])
    h = T.BlankHolder("holder", lambda t: 1.0, lambda t: (0.0, 0.0, 0.0), 1.0, F, floor_z=-10.0,
                      mass_kg=M)
    K = N * k
    w = math.sqrt(K / M)
    dt = 2 * math.pi / w / 200
    z_t = 0.5 - off
    zs, vs, ts, energy = [], [], [], []
    for n in range(401):                                     # two periods
        t = n * dt
        c = h.contact(x, np.zeros_like(x), t, np.full(N, k), off, 1e-3)
        pen = h.z - z_t
        assert c.normal_force[:, 2].sum() == pytest.approx(K * max(pen, 0.0), rel=1e-9, abs=1e-10 * F)
        vz = h.velocity(t)[2]
        zs.append(pen), vs.append(vz), ts.append(t)
        energy.append(0.5 * M * vz ** 2 + 0.5 * K * pen ** 2 - F * pen)
    ts, zs, vs = map(np.asarray, (ts, zs, vs))
    amp = F / K
    assert np.max(np.abs(zs - amp * (1 - np.cos(w * ts)))) < 2e-3 * amp
    assert np.max(np.abs(vs - amp * w * np.sin(w * ts))) < 2e-3 * amp * w
    assert np.ptp(energy) < 1e-3 * F * amp
    with pytest.raises(RuntimeError, match="already been placed"):
        h.set_mass(1.0)


def test_rigid_blank_holder_ramp_cap_floor_and_bad_mass():
    off = 0.01
    h = T.BlankHolder("h", lambda t: 1.0 - 0.5 * t, lambda t: (0.0, 0.0, -0.5), 1.0, 2.0,
                      floor_z=0.0, mass_kg=1.0, force_ramp_s=0.1)
    assert h.applied_force(0.0) == 0.0 and h.applied_force(0.05) == pytest.approx(1.0)
    assert h.applied_force(0.2) == 2.0
    # nothing in its footprint: it starts at the cap (face − offset) and moves with the face
    far = np.array([[0.2, 0.0, 0.5]])
    for n in range(5):
        h.contact(far, np.zeros((1, 3)), 0.2 + 0.01 * n, np.array([1.0]), off, 1e-3)
    assert h.z == pytest.approx(1.0 - 0.5 * 0.24 - off)
    assert h.velocity(0.24)[2] <= -0.5 + 1e-12
    # pulled down by a node it cannot hold (a sheet pushed below the floor): on its stop
    g = T.BlankHolder("g", lambda t: 1.0, lambda t: (0.0, 0.0, 0.0), 1.0, 1.0, floor_z=0.4,
                      mass_kg=1e-3)
    for n in range(50):
        x = np.array([[1.5, 0.0, 0.5 - 0.01 * n]])
        g.contact(x, np.zeros((1, 3)), 0.01 * n, np.array([1e4]), off, 1e-3)
        assert g.z >= 0.4
    assert g.z == 0.4 and g.velocity(0.49)[2] >= -1e-9
    with pytest.raises(ValueError, match="mass_kg"):
        T.BlankHolder("h", lambda t: 0.0, lambda t: (0, 0, 0), 0.1, 1.0, mass_kg=-1.0)
    with pytest.raises(ValueError, match="force_ramp_s"):
        T.BlankHolder("h", lambda t: 0.0, lambda t: (0, 0, 0), 0.1, 1.0, force_ramp_s=-1.0)
