"""Penalty contact and capped Coulomb friction of nodes against a rigid analytic tool, in one
compiled pass per tool and step (numba when it is there: Debian's python3-numba; without it
:mod:`tools` keeps its numpy path, the same forces to round-off).

The tool is a *program*: rows of primitives combined by one operation, as
:class:`tools.Union` (the smallest distance wins) or :class:`tools.Intersection` (the largest);
ties go to the earlier row, as there. A row is (kind, inverted, c_x, c_y, c_z, n_x, n_y, n_z, R):
kind 0 a ball of radius R [m] about c (inverted: the space outside it), kind 1 the half-space
(x − c)·n ≤ 0 with unit outward normal n. For each node i of ``nodes``: the signed distance d of
x_i − translation, the gap g = d − offset [m], and where g < 0 the penalty force −k_i·g·n and
the friction −min(μ·|f_n|/√(|v_t|² + ε²), stick_i)·v_t with v_t the tangential part of
v_i − v_tool, so the same formulas as ``RigidTool._forces``.

:func:`elastic_friction` is the other friction law the explicit solver offers, on any tool's
normal forces: elastic stick (a tangential spring per node, returned to the Coulomb cone), with
no regularisation speed and no cap that depends on the step.
"""
from __future__ import annotations

import math

import numpy as np

try:
    import numba
except Exception:                                     # noqa: BLE001 - absent, or built for another numpy
    numba = None

AVAILABLE = numba is not None

#: a row's kinds
BALL, HALF_SPACE = 0, 1
#: the combining operations
UNION, INTERSECTION = 0, 1


def ball_row(radius_m, centre, inverted):
    return np.array([BALL, 1.0 if inverted else 0.0, *centre, 0.0, 0.0, 0.0, radius_m])


def half_space_row(point, normal):
    return np.array([HALF_SPACE, 0.0, *point, *normal, 0.0])


def _sdf(P, j, px, py, pz):
    """Signed distance [m] of (px, py, pz) to row j (as Sphere.sdf / HalfSpace.sdf)."""
    if P[j, 0] == 0.0:
        rx, ry, rz = px - P[j, 2], py - P[j, 3], pz - P[j, 4]
        L = math.sqrt(rx * rx + ry * ry + rz * rz)
        return P[j, 8] - L if P[j, 1] != 0.0 else L - P[j, 8]
    return ((px - P[j, 2]) * P[j, 5] + (py - P[j, 3]) * P[j, 6]) + (pz - P[j, 4]) * P[j, 7]


def _contact(x, v, nodes, tr, P, op, offset, k, stick, use_stick, mu, eps, vtool,
             gap, index, fn, fric, f):
    """Fill gap (len(nodes),) and the first p rows of index, fn, fric and f = fn + fric;
    return (p, energy [J])."""
    p = 0
    energy = 0.0
    eps2 = eps * eps
    nrow = P.shape[0]
    for jn in range(nodes.shape[0]):
        i = nodes[jn]
        px, py, pz = x[i, 0] - tr[0], x[i, 1] - tr[1], x[i, 2] - tr[2]
        d = _sdf(P, 0, px, py, pz)
        w = 0
        for j in range(1, nrow):
            dj = _sdf(P, j, px, py, pz)
            if (dj < d) if op == 0 else (dj > d):
                d, w = dj, j
        g = d - offset
        gap[jn] = g
        if not g < 0.0:
            continue
        if P[w, 0] == 0.0:                           # the ball's normal r/|r|
            rx, ry, rz = px - P[w, 2], py - P[w, 3], pz - P[w, 4]
            L = math.sqrt(rx * rx + ry * ry + rz * rz)
            if L > 0.0:
                nx, ny, nz = rx / L, ry / L, rz / L
            else:
                nx, ny, nz = 0.0, 0.0, 1.0
            if P[w, 1] != 0.0:
                nx, ny, nz = -nx, -ny, -nz
        else:
            nx, ny, nz = P[w, 5], P[w, 6], P[w, 7]
        kk = k[i]
        fm = -kk * g
        fn[p, 0], fn[p, 1], fn[p, 2] = fm * nx, fm * ny, fm * nz
        if mu > 0.0:
            vx, vy, vz = v[i, 0] - vtool[0], v[i, 1] - vtool[1], v[i, 2] - vtool[2]
            vn = vx * nx + vy * ny + vz * nz
            tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
            coef = mu * fm / math.sqrt(tx * tx + ty * ty + tz * tz + eps2)
            if use_stick and stick[i] < coef:
                coef = stick[i]
            fric[p, 0], fric[p, 1], fric[p, 2] = -coef * tx, -coef * ty, -coef * tz
        else:
            fric[p, 0] = fric[p, 1] = fric[p, 2] = 0.0
        for c in range(3):
            f[p, c] = fn[p, c] + fric[p, c]
        energy += 0.5 * kk * g * g
        index[p] = i
        p += 1
    return p, energy


def _footprint(x, radius, nodes):
    """Fill nodes with the indices of the points whose plan distance to the z axis is ≥ radius
    [m] (the ring's footprint, as BlankHolder.in_footprint); return how many."""
    q = 0
    for i in range(x.shape[0]):
        if math.hypot(x[i, 0], x[i, 1]) >= radius:
            nodes[q] = i
            q += 1
    return q


def _ring_sums(x, nodes, k, offset, z):
    """(Σ k_i·(z − zc_i), Σ k_i) over the footprint's nodes touched by a ring at height z [m]
    (zc_i = z_i − offset: the height at which the ring touches node i), and min zc_i, max k_i."""
    s = 0.0
    ks = 0.0
    lo = math.inf
    kmax = 0.0
    for jn in range(nodes.shape[0]):
        i = nodes[jn]
        zc = x[i, 2] - offset
        if zc < z:
            s += k[i] * (z - zc)
            ks += k[i]
        if zc < lo:
            lo = zc
        if k[i] > kmax:
            kmax = k[i]
    return s, ks, lo, kmax


def _elastic_friction(index, fn, v, v_tool, mu, kt, s_old, s_new, dt, fric, f):
    """The elastic-stick Coulomb friction of the nodes ``index`` in contact (normal forces fn,
    (p, 3) [N]): each node's stick displacement s_old[i] [m], turned into the tangent plane of
    n = fn/|fn|, grows by the tangential slip Δt·v_t of the last step; the force is −kt_i·s,
    returned to the cone μ·|fn| when it lies outside it (the slip then keeps s on the cone).
    Writes s_new[i], fric[j] and f[j] = fn[j] + fric[j]."""
    for j in range(index.shape[0]):
        i = index[j]
        fx, fy, fz = fn[j, 0], fn[j, 1], fn[j, 2]
        F = math.sqrt(fx * fx + fy * fy + fz * fz)
        if F > 0.0:
            nx, ny, nz = fx / F, fy / F, fz / F
        else:
            nx, ny, nz = 0.0, 0.0, 0.0
        sx, sy, sz = s_old[i, 0], s_old[i, 1], s_old[i, 2]
        sn = sx * nx + sy * ny + sz * nz
        vx, vy, vz = v[i, 0] - v_tool[0], v[i, 1] - v_tool[1], v[i, 2] - v_tool[2]
        vn = vx * nx + vy * ny + vz * nz
        sx += dt * (vx - vn * nx) - sn * nx
        sy += dt * (vy - vn * ny) - sn * ny
        sz += dt * (vz - vn * nz) - sn * nz
        S = math.sqrt(sx * sx + sy * sy + sz * sz)
        lim = mu * F / kt[i]                         # the largest stick displacement [m]
        if S > lim:
            r = lim / S
            sx, sy, sz = r * sx, r * sy, r * sz
        s_new[i, 0], s_new[i, 1], s_new[i, 2] = sx, sy, sz
        k = kt[i]
        fric[j, 0], fric[j, 1], fric[j, 2] = -k * sx, -k * sy, -k * sz
        f[j, 0], f[j, 1], f[j, 2] = fx - k * sx, fy - k * sy, fz - k * sz


def _elastic_friction_numpy(index, fn, v, v_tool, mu, kt, s_old, s_new, dt, fric, f):
    """:func:`_elastic_friction` in numpy (the same operations, vectorised)."""
    F = np.sqrt(np.einsum("ij,ij->i", fn, fn))
    with np.errstate(invalid="ignore", divide="ignore"):
        n = np.where(F[:, None] > 0.0, fn / F[:, None], 0.0)
    s = s_old[index]
    vr = v[index] - v_tool
    s += dt * (vr - np.einsum("ij,ij->i", vr, n)[:, None] * n) - np.einsum("ij,ij->i", s, n)[:, None] * n
    S = np.sqrt(np.einsum("ij,ij->i", s, s))
    k = kt[index]
    lim = mu * F / k
    over = S > lim
    s[over] *= (lim[over] / S[over])[:, None]
    s_new[index] = s
    fric[:] = -k[:, None] * s
    f[:] = fn + fric


def _scatter_add(out, index, f):
    """out[index[j]] += f[j] row by row."""
    for j in range(index.shape[0]):
        i = index[j]
        out[i, 0] += f[j, 0]
        out[i, 1] += f[j, 1]
        out[i, 2] += f[j, 2]


if AVAILABLE:
    _scatter_add = numba.njit(cache=True, nogil=True)(_scatter_add)
    _sdf = numba.njit(cache=True, nogil=True, inline="always")(_sdf)
    _contact = numba.njit(cache=True, nogil=True)(_contact)
    _footprint = numba.njit(cache=True, nogil=True)(_footprint)
    _ring_sums = numba.njit(cache=True, nogil=True)(_ring_sums)
    _elastic_friction = numba.njit(cache=True, nogil=True)(_elastic_friction)


_warm = False


def warm_up():
    """Compile (or load from numba's cache) every kernel for the argument types the tools pass,
    once per process, before a run starts: its first step then does not wait for them (nor
    does an interrupt)."""
    global _warm
    if _warm or not AVAILABLE:
        return
    x, k = np.zeros((2, 3)), np.ones(2)
    nodes = np.arange(2, dtype=np.int64)
    rows = np.ascontiguousarray(np.vstack([ball_row(1.0, (0.0, 0.0, 0.0), False),
                                           half_space_row((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))]))
    contact(x, x.copy(), nodes, np.zeros(3), (rows, UNION), 0.1, k, k, 0.5, 0.01, np.zeros(3))
    contact(x, x.copy(), nodes, np.zeros(3), (rows, UNION), 0.1, k, None, 0.5, 0.01, np.zeros(3))
    scatter_add(np.zeros((2, 3)), nodes, x)
    ring_sums(x, footprint(x, 0.0), k, 0.1, 0.0)
    elastic_friction(nodes, x, x, np.zeros(3), 0.5, k, x.copy(), x.copy(), 1e-6)
    _warm = True


def contact(x, v, nodes, translation, program, offset, k, stick, mu, eps, v_tool):
    """(index (p,), normal force (p, 3) [N], friction (p, 3) [N], their sum (p, 3) [N],
    gap (len(nodes),) [m], penalty energy [J]) of the nodes ``nodes`` of x (m, 3) [m] with
    velocities v (m, 3) [m/s] against the program (rows, op) translated by ``translation``
    [m]; k, stick (m,) [N/m], [kg/s] (stick None: no cap)."""
    rows, op = program
    n = nodes.shape[0]
    gap = np.empty(n)
    index = np.empty(n, dtype=np.int64)
    fn = np.empty((n, 3))
    fric = np.empty((n, 3))
    f = np.empty((n, 3))
    use_stick = stick is not None
    p, energy = _contact(x, v, nodes, translation, rows, op, float(offset), k,
                         stick if use_stick else k, use_stick, float(mu), float(eps),
                         v_tool, gap, index, fn, fric, f)
    return index[:p], fn[:p], fric[:p], f[:p], gap, energy


def elastic_friction(index, fn, v, v_tool, mu, kt, s_old, s_new, dt, kernel=None):
    """(friction (p, 3) [N], normal plus friction (p, 3) [N]) of the elastic-stick law
    (:func:`_elastic_friction`) on the p nodes ``index`` with normal forces fn (p, 3) [N],
    velocities v (m, 3) [m/s] against a tool moving at v_tool (3,), friction coefficient μ,
    tangential stiffness kt (m,) [N/m], stick displacements s_old (m, 3) [m] of the last step
    and its length dt [s]; writes the new ones into the rows ``index`` of s_new (m, 3).
    kernel: "numba" or "numpy" (default: numba when it is there)."""
    p = index.shape[0]
    fric, f = np.empty((p, 3)), np.empty((p, 3))
    if p:
        use = (kernel or ("numba" if AVAILABLE else "numpy")) == "numba"
        (_elastic_friction if use else _elastic_friction_numpy)(
            index, fn, v, v_tool, float(mu), kt, s_old, s_new, float(dt), fric, f)
    return fric, f


def scatter_add(out, index, f):
    """out[index] += f for (m, 3) out and (p, 3) f, the indices distinct (compiled; numpy's
    column adds otherwise)."""
    if AVAILABLE:
        _scatter_add(out, index, f)
    else:
        for j in range(out.shape[1]):                # column by column: faster than rows
            out[:, j][index] += f[:, j]


def footprint(x, radius_m):
    """Indices of the points of x (m, 3) at a plan distance ≥ radius_m [m] from the z axis."""
    nodes = np.empty(x.shape[0], dtype=np.int64)
    return nodes[:_footprint(x, float(radius_m), nodes)]


def ring_sums(x, nodes, k, offset, z):
    """See :func:`_ring_sums`."""
    return _ring_sums(x, nodes, k, float(offset), float(z))
