"""A query of a triangulated surface, compiled with numba when it is there (Debian's
python3-numba); :mod:`trisurface` falls back to its numpy path without numba (the same facets
to round-off). ``query_near`` does a whole query's exact part in one pass per point: its cell,
the cell's sign, the nearest of its candidate facets (a bounding-sphere test before the exact
point–triangle distance), the closest point and the normal; ``far_bounds`` the lower bound and
the sign off the band. F: packed facets (a, ab, ac, ab·ab, ab·ac, ac·ac), S: bounding spheres
(centroid, radius); the regions as ``trisurface._regions`` numbers them.
"""
from __future__ import annotations

import math

import numpy as np

try:
    import numba
except Exception:                                     # noqa: BLE001 - absent, or built for another numpy
    numba = None

AVAILABLE = numba is not None


def _nearest_one(px, py, pz, start, stop, cand, F, S):
    """(facet, wb, wc, feature) of the nearest of the candidates cand[start:stop] to (px, py, pz)."""
    best = np.inf
    bf, bwb, bwc, bft = -1, 0.0, 0.0, 0
    for j in range(start, stop):
        f = cand[j]
        dx, dy, dz = px - S[f, 0], py - S[f, 1], pz - S[f, 2]
        lb = math.sqrt(dx * dx + dy * dy + dz * dz) - S[f, 3]
        if lb > 0.0 and lb * lb > best:
            continue
        ax, ay, az = px - F[f, 0], py - F[f, 1], pz - F[f, 2]
        d1 = F[f, 3] * ax + F[f, 4] * ay + F[f, 5] * az
        d2 = F[f, 6] * ax + F[f, 7] * ay + F[f, 8] * az
        e00, e01, e11 = F[f, 9], F[f, 10], F[f, 11]
        d3, d4, d5, d6 = d1 - e00, d2 - e01, d1 - e01, d2 - e11
        if d1 <= 0.0 and d2 <= 0.0:
            wb, wc, ft = 0.0, 0.0, 1
        elif d3 >= 0.0 and d4 <= d3:
            wb, wc, ft = 1.0, 0.0, 2
        elif d6 >= 0.0 and d5 <= d6:
            wb, wc, ft = 0.0, 1.0, 3
        else:
            va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
            if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
                wb, wc, ft = d1 / (d1 - d3), 0.0, 4
            elif va <= 0.0 and d4 >= d3 and d5 >= d6:
                t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
                wb, wc, ft = 1.0 - t, t, 5
            elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
                wb, wc, ft = 0.0, d2 / (d2 - d6), 6
            else:
                inv = 1.0 / (va + vb + vc)
                wb, wc, ft = vb * inv, vc * inv, 0
        rx = ax - wb * F[f, 3] - wc * F[f, 6]
        ry = ay - wb * F[f, 4] - wc * F[f, 7]
        rz = az - wb * F[f, 5] - wc * F[f, 8]
        r2 = rx * rx + ry * ry + rz * rz
        if r2 < best:
            best, bf, bwb, bwc, bft = r2, f, wb, wc, ft
    return bf, bwb, bwc, bft


def _query_near(p, origin, h, shape, state, near, offsets, cand, F, S, pn, reach, tiny):
    """The exact part of a query, every point in one pass: its fine cell, the cell's sign
    (``state``: the dense map, empty if none; a far cell is left to the caller), the cell's
    candidates, the nearest facet, the closest point q, the pseudo-normal's sign and whether
    the distance is exact (within ``reach`` − |p − cell centre|). Returns (d, exact, q, n):
    d is set where the cell is near (NaN elsewhere); q and n (the outward normal: (p − q)/|p − q|,
    the pseudo-normal within ``tiny`` of the surface) where exact."""
    m = p.shape[0]
    nx, ny, nz = shape[0], shape[1], shape[2]
    d = np.full(m, np.nan)
    exact = np.zeros(m, dtype=np.bool_)
    q = np.zeros((m, 3))
    n = np.zeros((m, 3))
    dense = state.shape[0] > 0
    for i in range(m):
        i0 = int(math.floor((p[i, 0] - origin[0]) / h))
        j0 = int(math.floor((p[i, 1] - origin[1]) / h))
        k0 = int(math.floor((p[i, 2] - origin[2]) / h))
        if i0 < 0 or j0 < 0 or k0 < 0 or i0 >= nx or j0 >= ny or k0 >= nz:
            continue
        c = i0 + nx * (j0 + ny * k0)
        if dense and state[c] != 0:
            continue
        pos = np.searchsorted(near, c)
        if pos >= near.shape[0] or near[pos] != c:
            continue
        bf, bwb, bwc, bft = _nearest_one(p[i, 0], p[i, 1], p[i, 2], offsets[pos],
                                         offsets[pos + 1], cand, F, S)
        qx = F[bf, 0] + bwb * F[bf, 3] + bwc * F[bf, 6]
        qy = F[bf, 1] + bwb * F[bf, 4] + bwc * F[bf, 7]
        qz = F[bf, 2] + bwb * F[bf, 5] + bwc * F[bf, 8]
        rx, ry, rz = p[i, 0] - qx, p[i, 1] - qy, p[i, 2] - qz
        dist = math.sqrt(rx * rx + ry * ry + rz * rz)
        px, py, pz = pn[bf, bft, 0], pn[bf, bft, 1], pn[bf, bft, 2]
        sign = 1.0 if rx * px + ry * py + rz * pz >= 0 else -1.0
        cx = p[i, 0] - (origin[0] + (i0 + 0.5) * h)
        cy = p[i, 1] - (origin[1] + (j0 + 0.5) * h)
        cz = p[i, 2] - (origin[2] + (k0 + 0.5) * h)
        d[i] = sign * dist
        if dist <= reach - math.sqrt(cx * cx + cy * cy + cz * cz):
            exact[i] = True
            q[i, 0], q[i, 1], q[i, 2] = qx, qy, qz
            if dist > tiny:
                w = sign / dist
                n[i, 0], n[i, 1], n[i, 2] = rx * w, ry * w, rz * w
            else:
                n[i, 0], n[i, 1], n[i, 2] = px, py, pz
    return d, exact, q, n


def _far_bounds(p, origin, h, shape, state, box_lo, box_hi, hc, cshape, edt, slack, band,
                zspan, keys, above):
    """Off the exact band, as ``TriangulatedShape._far``: a lower bound of |d| (the bounding
    box, the coarse distance transform, the band) with the sign of the dense map or of a
    vertical ray's crossings (``keys``: sorted column + z/zspan; ``above``: the solid is above
    the surface)."""
    m = p.shape[0]
    nx, ny, nz = shape[0], shape[1], shape[2]
    dense = state.shape[0] > 0
    out = np.empty(m)
    for i in range(m):
        b2 = 0.0
        for a in range(3):
            e = max(box_lo[a] - p[i, a], p[i, a] - box_hi[a], 0.0)
            b2 += e * e
        c0 = min(max(int(math.floor((p[i, 0] - origin[0]) / hc)), 0), cshape[0] - 1)
        c1 = min(max(int(math.floor((p[i, 1] - origin[1]) / hc)), 0), cshape[1] - 1)
        c2 = min(max(int(math.floor((p[i, 2] - origin[2]) / hc)), 0), cshape[2] - 1)
        mag = max(math.sqrt(b2), edt[c0, c1, c2] - slack, band)
        i0 = int(math.floor((p[i, 0] - origin[0]) / h))
        j0 = int(math.floor((p[i, 1] - origin[1]) / h))
        k0 = int(math.floor((p[i, 2] - origin[2]) / h))
        incol = 0 <= i0 < nx and 0 <= j0 < ny
        st = 0
        if dense and incol and 0 <= k0 < nz:
            st = state[i0 + nx * (j0 + ny * k0)]
        if st == 0 and incol:
            frac = min(max((p[i, 2] - origin[2] + h) / zspan, 1e-6), 1.0 - 1e-6)
            col = float(i0 + nx * j0)
            key = col + frac
            below = np.searchsorted(keys, key)
            if above:
                count = below - np.searchsorted(keys, col)
            else:
                count = np.searchsorted(keys, col + 1.0) - below
            st = -1 if count % 2 == 1 else 1
        out[i] = -mag if st < 0 else mag
    return out


if AVAILABLE:
    _nearest_one = numba.njit(cache=True, nogil=True, inline="always")(_nearest_one)
    query_near = numba.njit(cache=True, nogil=True)(_query_near)
    far_bounds = numba.njit(cache=True, nogil=True)(_far_bounds)
else:
    query_near = far_bounds = None
