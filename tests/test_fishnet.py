"""Fishnet drape on the dome: geometric identities of the pin-jointed net and the equator angle
against an independent continuum (Chebyshev net, sine-Gordon Goursat problem) computed here."""
import math
import time

import numpy as np
import pytest

from fabric_dolfinx.fishnet import fishnet_drape as _fishnet_drape, surface_residual

R = 0.097            # the paper's dome [m]
SIDE = 0.32          # and blank [m]


def fishnet_drape(**kw):
    """The paper's blank on the paper's dome, with the given changes."""
    return _fishnet_drape(**{"side_m": SIDE, "spacing_m": 0.00625, "dome_radius_m": R, **kw})


def chebyshev_equator_angle(R, n=400, L=0.12):
    """Continuum Chebyshev net on a sphere with two orthogonal great-circle generators.

    In yarn arc-length coordinates (u, v) the net angle ω solves ω_uv = −K sin ω, K = 1/R²
    (Gauss); the generators are geodesics, so ω = π/2 on u = 0 and v = 0. Second-order Goursat
    scheme on a square grid. The diagonal u = v lies in the plane x = y (symmetry), a great
    circle, and its arc length is ∫ 2 cos(ω/2) du; the equator is at arc πR/2.
    Returns ω there [deg]."""
    h = L / n
    w = np.full((n + 1, n + 1), 0.5 * math.pi)
    for k in range(2, 2 * n + 1):
        i = np.arange(max(1, k - n), min(n, k - 1) + 1)
        j = k - i
        a, b, c = w[i - 1, j], w[i, j - 1], w[i - 1, j - 1]
        x = a + b - c
        for _ in range(4):                   # fixed point of the midpoint rule, contracting
            x = a + b - c - h * h / R ** 2 * np.sin((a + b + c + x) / 4)
        w[i, j] = x
    d = np.diag(w)
    s = np.concatenate([[0.0], np.cumsum(h * (np.cos(d[1:] / 2) + np.cos(d[:-1] / 2)))])
    assert s[-1] > 0.5 * math.pi * R
    return math.degrees(np.interp(0.5 * math.pi * R, s, d))


@pytest.fixture(scope="module")
def net():
    return fishnet_drape(side_m=0.32, spacing_m=0.00625, dome_radius_m=R)


def test_bars_have_the_net_spacing_and_nodes_lie_on_the_mould(net):
    P, h = net.nodes, net.spacing_m
    assert np.isfinite(P).all()
    warp = np.linalg.norm(P[1:] - P[:-1], axis=-1)
    weft = np.linalg.norm(P[:, 1:] - P[:, :-1], axis=-1)
    assert np.abs(warp - h).max() < 1e-12 * h * 1e3
    assert np.abs(weft - h).max() < 1e-12 * h * 1e3
    assert np.abs(surface_residual(P, R)).max() < 1e-13


def test_generators_are_great_circles_then_radial(net):
    n, P = net.n, net.nodes
    gx = P[:, n]                              # weft yarn index 0: the generator along x
    gy = P[n, :]
    assert np.abs(gx[:, 1]).max() < 1e-15 and np.abs(gy[:, 0]).max() < 1e-15
    on_dome = gx[:, 2] > 0
    assert np.abs(np.linalg.norm(gx[on_dome], axis=1) - R).max() < 1e-14
    # consecutive chords subtend equal angles on the dome: 2·asin(h/2R)
    ang = np.arctan2(np.abs(gx[n:, 0]), gx[n:, 2])[on_dome[n:]]
    assert np.allclose(np.diff(ang), 2 * math.asin(net.spacing_m / (2 * R)), rtol=0, atol=1e-13)


def test_net_is_symmetric_about_the_diagonal_and_the_axes(net):
    P = net.nodes
    # mirror in x = y: node (i, j) -> (j, i) with x, y swapped (not imposed by the algorithm)
    mirror = P.transpose(1, 0, 2)[..., [1, 0, 2]]
    assert np.abs(mirror - P).max() < 1e-12
    flip = P[::-1, :, :] * np.array([-1.0, 1.0, 1.0])
    assert np.abs(flip - P).max() < 1e-15


def test_apex_is_unsheared(net):
    assert net.apex_angle_deg() == pytest.approx(90.0, abs=1e-9)
    n = net.n
    assert np.abs(net.cell_angle_deg[n - 1:n + 1, n - 1:n + 1] - 90.0).max() < 0.5


def test_equator_angle_against_the_continuum_chebyshev_net():
    ref = chebyshev_equator_angle(R)
    assert 37.4 < ref < 37.8                  # sanity of the reference itself
    fine = fishnet_drape(spacing_m=0.001).equator_diagonal_angle_deg()
    assert fine == pytest.approx(ref, abs=0.02)
    coarse = fishnet_drape(spacing_m=0.00625).equator_diagonal_angle_deg()
    assert coarse == pytest.approx(ref, abs=0.2)     # the net at the yarn spacing, O(h²) apart


def test_equator_angle_sampled_like_the_fe_result():
    """Cell angles interpolated at the equator circle (the FE drape's measure): biased high at
    coarse spacings (the angle falls steeply into the dome/base corner), towards the continuum
    value as the cells shrink."""
    ref = chebyshev_equator_angle(R)
    vals = [fishnet_drape(spacing_m=0.16 / n).equator_diagonal_cell_angle_deg() for n in (25, 50, 160)]
    assert vals[0] > vals[1] > vals[2] > ref
    assert vals[2] - ref < 1.0
    assert vals[0] - ref > 5.0                       # at the FE's 6.4 mm cells: 43.6 deg


def test_whole_blank_at_1mm_within_a_second():
    """CPU time of this process (wall time on a shared, loaded machine measures the others)."""
    best = min(_timed(lambda: fishnet_drape(spacing_m=0.001)) for _ in range(3))
    assert best < 1.0


def _timed(f):
    t = time.process_time()
    f()
    return time.process_time() - t


@pytest.mark.parametrize("kw, name", [({"spacing_m": 0.0}, "spacing_m"), ({"spacing_m": 0.5}, "spacing_m"),
                                      ({"side_m": -1}, "side_m"), ({"dome_radius_m": "x"}, "dome_radius_m")])
def test_bad_input(kw, name):
    with pytest.raises(ValueError, match=name):
        fishnet_drape(**kw)
