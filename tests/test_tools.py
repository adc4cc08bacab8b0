"""Rigid tools: signed distances, normals, motion, penalty and friction forces by hand."""
import math

import numpy as np
import pytest

from fabric_dolfinx import tools as T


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


def test_penalty_and_friction_by_hand():
    tool = T.RigidTool("plate", T.HalfSpace((0, 0, 0), (0, 0, 1)), friction=0.5,
                       motion=T.SmoothStroke(1.0, 2.0, 0.0, direction=(1, 0, 0)))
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


def test_friction_stick_limit():
    tool = T.RigidTool("plate", T.HalfSpace((0, 0, 0), (0, 0, 1)), friction=0.5)
    x = np.array([[0.0, 0.0, -0.001]])
    v = np.array([[1e-3, 0.0, 0.0]])
    c = tool.contact(x, v, 0.0, 1.0e6, 0.0, 1e-6, stick_limit=2.0)
    # μ|f_n| = 500 N would reverse the sliding; the cap (m/Δt)·|v_t| = 2e-3 N stops it exactly
    assert np.allclose(c.friction_force, [[-2.0e-3, 0.0, 0.0]])


def test_sdf_matches_distance():
    rng = np.random.default_rng(1)
    p = rng.uniform(-0.3, 0.3, size=(200, 3))
    for s in (T.Sphere(0.1), T.Sphere(0.1, inverted=True), T.HalfSpace((0, 0, 0.01), (0, 1, 1)),
              T.Box((-0.1, -0.1, -0.1), (0.1, 0.05, 0.2)), T.Cylinder(0.1, 0.2),
              T.dome_on_base(0.097), T.dome_on_base(0.097, 0.26), T.cavity_block(0.1, 0.003)):
        assert np.allclose(s.sdf(p), s.distance(p)[0], rtol=0, atol=1e-15)
