"""Rigid analytic tools for explicit forming: shapes, motion, penalty contact, Coulomb friction.

A shape gives the signed distance d [m] of points to its solid (d > 0 outside) and the outward
unit normal, vectorised over points (m, 3). Union and intersection use min/max of the distances
(exact sign and exact zero set; the distance away from the surface is a bound, which is all a
penalty needs). A :class:`RigidTool` is a shape translated by a motion x_tool(t) with a Coulomb
friction coefficient; :meth:`RigidTool.contact` returns the nodal penalty and friction forces.
Any shape with ``distance(p) -> (d, n)`` fits; the solver only calls ``RigidTool.contact``.
Units: SI.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from . import contact_kernel as CK
from .checks import positive as check_positive

#: how contact is computed: compiled (numba, for tools whose shape has a ``program``), numpy,
#: or the first of them that is installed
KERNELS = ("auto", "numba", "numpy")


def _rows(a, idx):
    """a[idx] for the rows of a 2D array (``take``: the same values, several times faster)."""
    return a.take(idx, axis=0)


def _kernel(kernel):
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
    if kernel == "numba" and not CK.AVAILABLE:
        raise ValueError("kernel 'numba' needs numba (Debian: apt install python3-numba)")
    return ("numba" if CK.AVAILABLE else "numpy") if kernel == "auto" else kernel


def _per_node(a, m):
    """A scalar or (m,) per-node value as a contiguous float (m,) array."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        return np.full(m, float(a))
    if a.shape != (m,):
        raise ValueError(f"per-node values must be a scalar or of shape ({m},), got {a.shape}")
    return np.ascontiguousarray(a)


def _vec3(name, v):
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.size != 3 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be 3 finite numbers [m], got {v!r}")
    return a




# ------------------------------------------------------------------------------------ shapes
class Shape:
    """Base: ``distance(p)`` -> (d (m,), n (m, 3)), d > 0 outside the solid, n outward.

    ``lipschitz``: the signed distance changes by at most |Δp| when a point moves by Δp (an exact
    distance, or a min/max of such): a solver may then skip points far from the surface until
    they have moved that far. False unless a subclass states it (a shape of yours may not be)."""
    lipschitz = False

    def distance(self, p):
        raise NotImplementedError

    def sdf(self, p):
        """Signed distance only (cheaper when the normal is not needed)."""
        return self.distance(p)[0]

    def sdf_context(self, p):
        """(sdf(p), context): the signed distance of all points and what :meth:`normal_at` needs
        to give the normals of some of them without starting again (contact: the distance of
        every node, the normal of the few in contact)."""
        return self.sdf(p), p

    def normal_at(self, context, idx):
        """Outward normals (len(idx), 3) of the points ``idx`` of the last :meth:`sdf_context`;
        read-only (may be a broadcast view)."""
        return self.distance(context[idx])[1]

    def program(self):
        """(rows, op) of :mod:`contact_kernel` giving this shape's signed distance and normals,
        or None (the contact then takes the numpy path)."""
        return None

    def __or__(self, other):
        return Union(self, other)

    def __and__(self, other):
        return Intersection(self, other)


class Sphere(Shape):
    """Solid ball of ``radius`` about ``centre``; ``inverted``: the solid is everything outside
    the ball (a spherical cavity)."""

    lipschitz = True

    def __init__(self, radius, centre=(0.0, 0.0, 0.0), inverted=False):
        self.radius = check_positive("radius", radius)
        self.centre = _vec3("centre", centre)
        self.inverted = bool(inverted)

    def distance(self, p):
        r = np.asarray(p, dtype=float) - self.centre
        L = np.linalg.norm(r, axis=1)
        n = r / np.where(L > 0, L, 1.0)[:, None]
        n[L == 0] = (0.0, 0.0, 1.0)
        d = L - self.radius
        return (-d, -n) if self.inverted else (d, n)

    def program(self):
        return CK.ball_row(self.radius, self.centre, self.inverted)[None, :], CK.UNION

    def sdf(self, p):
        return self.sdf_context(p)[0]

    def sdf_context(self, p):
        r = np.asarray(p, dtype=float) - self.centre
        d = np.sqrt(np.einsum("ij,ij->i", r, r))
        # inverted: R − |r| (= −(|r| − R) exactly: rounding is symmetric)
        return (np.subtract(self.radius, d, out=d) if self.inverted
                else np.subtract(d, self.radius, out=d)), r

    def normal_at(self, r, idx):
        r = _rows(r, idx)                            # as distance(p[idx]) computes it
        L = np.sqrt((r * r).sum(axis=1))             # = np.linalg.norm(r, axis=1), op for op
        n = r / np.where(L > 0, L, 1.0)[:, None]
        n[L == 0] = (0.0, 0.0, 1.0)
        return -n if self.inverted else n


class HalfSpace(Shape):
    """Solid {x : (x − point)·normal ≤ 0}; the plane through ``point`` with outward ``normal``."""

    lipschitz = True

    def __init__(self, point, normal):
        self.point = _vec3("point", point)
        n = _vec3("normal", normal)
        ln = np.linalg.norm(n)
        if ln == 0:
            raise ValueError("normal must be non-zero")
        self.normal = n / ln
        self._normal_row = self.normal[None, :]
        # normal along an axis: d = ±(p_k − point_k), the value of the dot product with the
        # other terms exactly zero, without the (m, 3) temporaries
        ax = np.flatnonzero(self.normal != 0.0)
        self._axis = int(ax[0]) if ax.size == 1 and abs(self.normal[ax[0]]) == 1.0 else None

    def distance(self, p):
        d = self.sdf(p)
        return d, np.broadcast_to(self.normal, (len(d), 3)).copy()

    def sdf(self, p):
        p = np.asarray(p, dtype=float)
        k = self._axis
        if k is None:
            return (p - self.point) @ self.normal
        d = p[:, k] - self.point[k]
        return np.negative(d, out=d) if self.normal[k] < 0 else d

    def sdf_context(self, p):
        return self.sdf(p), None

    def normal_at(self, context, idx):
        return self._normal_row.repeat(len(idx), axis=0)

    def program(self):
        return CK.half_space_row(self.point, self.normal)[None, :], CK.UNION


class Box(Shape):
    """Axis-aligned solid box between corners ``lower`` and ``upper`` (exact signed distance)."""

    lipschitz = True

    def __init__(self, lower, upper):
        self.lower, self.upper = _vec3("lower", lower), _vec3("upper", upper)
        if np.any(self.upper <= self.lower):
            raise ValueError(f"upper must exceed lower in every component, got {lower} {upper}")

    def distance(self, p):
        p = np.asarray(p, dtype=float)
        c = 0.5 * (self.lower + self.upper)
        h = 0.5 * (self.upper - self.lower)
        q = np.abs(p - c) - h
        s = np.sign(p - c)
        s[s == 0] = 1.0
        outside = np.maximum(q, 0.0)
        lo = np.linalg.norm(outside, axis=1)
        inside = np.minimum(q.max(axis=1), 0.0)
        d = lo + inside
        n = outside * s
        k = np.argmax(q, axis=1)
        inner = lo == 0
        n[inner] = 0.0
        n[inner, k[inner]] = s[inner, k[inner]]
        n /= np.linalg.norm(n, axis=1)[:, None]
        return d, n


class Cylinder(Shape):
    """Solid circular cylinder of ``radius`` about an axis parallel to z through ``centre``
    (x, y, z of its mid-height), height ``height`` (exact signed distance)."""

    lipschitz = True

    def __init__(self, radius, height, centre=(0.0, 0.0, 0.0)):
        self.radius, self.height = check_positive("radius", radius), check_positive("height", height)
        self.centre = _vec3("centre", centre)

    def distance(self, p):
        r = np.asarray(p, dtype=float) - self.centre
        rho = np.hypot(r[:, 0], r[:, 1])
        er = np.zeros_like(r)
        ok = rho > 0
        er[ok, 0], er[ok, 1] = r[ok, 0] / rho[ok], r[ok, 1] / rho[ok]
        er[~ok, 0] = 1.0
        qr = rho - self.radius
        qz = np.abs(r[:, 2]) - 0.5 * self.height
        sz = np.where(r[:, 2] >= 0, 1.0, -1.0)
        a, b = np.maximum(qr, 0.0), np.maximum(qz, 0.0)
        d = np.hypot(a, b) + np.minimum(np.maximum(qr, qz), 0.0)
        n = a[:, None] * er + (b * sz)[:, None] * np.array([0.0, 0.0, 1.0])
        inner = (a == 0) & (b == 0)
        side = qr >= qz
        n[inner & side] = er[inner & side]
        n[inner & ~side] = 0.0
        n[inner & ~side, 2] = sz[inner & ~side]
        n /= np.linalg.norm(n, axis=1)[:, None]
        return d, n


class _Combination(Shape):
    """Solid union (pick the smallest distance) or intersection (the largest) of shapes."""
    _name = "combination"

    def __init__(self, *shapes):
        if len(shapes) < 2:
            raise ValueError(f"{self._name} needs at least two shapes")
        self.shapes = shapes
        self.lipschitz = all(getattr(sh, "lipschitz", False) for sh in shapes)

    _op = None

    @staticmethod
    def _better(d_new, d):
        raise NotImplementedError

    def program(self):
        """The members' rows under this combination, when every member is one primitive."""
        rows = []
        for s in self.shapes:
            prog = s.program()
            if prog is None or prog[0].shape[0] != 1:
                return None
            rows.append(prog[0])
        return np.ascontiguousarray(np.vstack(rows)), self._op

    def distance(self, p):
        d, n = self.shapes[0].distance(p)
        for s in self.shapes[1:]:
            d2, n2 = s.distance(p)
            take = self._better(d2, d)
            d = np.where(take, d2, d)
            n = np.where(take[:, None], n2, n)
        return d, n

    def sdf(self, p):
        d = self.shapes[0].sdf(p)
        for s in self.shapes[1:]:
            d2 = s.sdf(p)
            d = np.where(self._better(d2, d), d2, d)
        return d

    def sdf_context(self, p):
        """The context: which member gives each point's distance, and the members' contexts."""
        d, c = self.shapes[0].sdf_context(p)
        ctx, which = [c], None
        for k, s in enumerate(self.shapes[1:], start=1):
            d2, c = s.sdf_context(p)
            ctx.append(c)
            take = self._better(d2, d)
            d = np.where(take, d2, d)
            # two members: the mask itself (True: the second)
            which = take if which is None else np.where(take, np.int8(k), which.astype(np.int8))
        return d, (which, ctx)

    def normal_at(self, context, idx):
        which, ctx = context
        w = which[idx]
        n = np.empty((len(idx), 3))
        if w.dtype == bool:
            sels = ((~w).nonzero()[0], w.nonzero()[0])
        else:
            sels = [(w == k).nonzero()[0] for k in range(len(self.shapes))]
        for s, c, sel in zip(self.shapes, ctx, sels):
            if sel.size == len(idx):                 # one member gives them all
                return s.normal_at(c, idx)
        for s, c, sel in zip(self.shapes, ctx, sels):
            if sel.size:
                ns = s.normal_at(c, idx[sel])
                for j in range(3):                   # column by column: faster than rows
                    n[:, j][sel] = ns[:, j]
        return n


class Union(_Combination):
    """Solid union: d = min of the members' distances, normal of the nearest member."""
    _name = "Union"
    _op = CK.UNION

    @staticmethod
    def _better(d_new, d):
        return d_new < d


class Intersection(_Combination):
    """Solid intersection: d = max of the members' distances, normal of the farthest member."""
    _name = "Intersection"
    _op = CK.INTERSECTION

    @staticmethod
    def _better(d_new, d):
        return d_new > d


# ------------------------------------------------------------------------------------ motion
class Fixed:
    """No motion."""

    def position(self, t):
        return np.zeros(3)

    def velocity(self, t):
        return np.zeros(3)

    @property
    def duration_s(self):
        return 0.0


class SmoothStroke:
    """Translation by ``stroke_m`` along ``direction`` at ``speed_m_per_s``, the speed ramped up and
    down over ``ramp_s`` each with the C¹ smoothstep 3s² − 2s³, then held. Starts at rest at t = 0,
    ends at rest at ``duration_s`` = stroke/speed + ramp."""

    def __init__(self, stroke_m, speed_m_per_s, ramp_s, direction=(0.0, 0.0, -1.0)):
        self.stroke = check_positive("stroke_m", stroke_m, allow_zero=True)
        self.speed = check_positive("speed_m_per_s", speed_m_per_s)
        self.ramp = check_positive("ramp_s", ramp_s, allow_zero=True)
        if self.speed * self.ramp > self.stroke:
            raise ValueError(f"ramp_s must be <= stroke_m/speed_m_per_s = {self.stroke / self.speed} s, "
                             f"got {ramp_s}")
        d = _vec3("direction", direction)
        self.direction = d / np.linalg.norm(d)

    @property
    def duration_s(self):
        return self.stroke / self.speed + self.ramp

    def _s(self, t):
        """Distance travelled [m] at time t."""
        v, tr, T = self.speed, self.ramp, self.duration_s
        t = min(max(float(t), 0.0), T)
        if tr == 0:
            return v * t

        def up(x):                       # ∫0^x (3s² − 2s³) ds, x in [0, 1], times tr
            return tr * (x ** 3 - 0.5 * x ** 4)
        if t < tr:
            return v * up(t / tr)
        if t <= T - tr:
            return v * (0.5 * tr + (t - tr))
        return self.stroke - v * up((T - t) / tr)

    def speed_at(self, t):
        v, tr, T = self.speed, self.ramp, self.duration_s
        t = float(t)
        if t <= 0 or t >= T:
            return 0.0
        if tr == 0:
            return v
        for x in (t / tr, (T - t) / tr):
            if x < 1:
                return v * (3 * x * x - 2 * x ** 3)
        return v

    def position(self, t):
        return self._s(t) * self.direction

    def velocity(self, t):
        return self.speed_at(t) * self.direction


# ----------------------------------------------------------------------------------- contact
@dataclass
class ContactForces:
    """Per-node contact result over the m nodes passed in, stored sparsely: only the nodes in
    contact (``index``) carry forces; ``force``, ``normal_force`` and ``friction_force`` expand
    them to (m, 3) arrays."""
    index: np.ndarray          # (p,) nodes in contact
    normal_pen: np.ndarray     # (p, 3) penalty force on them [N]
    friction_pen: np.ndarray   # (p, 3) friction force on them [N]
    gap: np.ndarray            # (m,) d − offset [m] (< 0: penetration of the offset surface)
    penalty_energy: float      # Σ ½ k g² over penetrating nodes [J] (local sum)
    #: None: ``gap`` is of all m nodes; else ``gap`` is of the nodes ``gap_index`` only (a
    #: solver that checked only the candidate nodes near the tool) and ``num_nodes`` is m
    gap_index: np.ndarray = None
    num_nodes: int = -1

    @property
    def force_pen(self) -> np.ndarray:
        """(p, 3) total force on the nodes in contact [N] (computed once)."""
        f = self.__dict__.get("_force_pen")
        if f is None:
            f = self.__dict__["_force_pen"] = self.normal_pen + self.friction_pen
        return f

    def set_friction(self, friction_pen, force_pen=None):
        """Replace the friction (p, 3) [N] with another law's, and the total force with it
        (``force_pen``: normal + friction, when the law has it already)."""
        self.friction_pen = friction_pen
        self.__dict__["_force_pen"] = (self.normal_pen + friction_pen if force_pen is None
                                       else force_pen)

    def _full(self, a):
        m = self.gap.shape[0] if self.num_nodes < 0 else self.num_nodes
        out = np.zeros((m, 3))
        out[self.index] = a
        return out

    @property
    def force(self) -> np.ndarray:
        return self._full(self.force_pen)

    @property
    def normal_force(self) -> np.ndarray:
        return self._full(self.normal_pen)

    @property
    def friction_force(self) -> np.ndarray:
        return self._full(self.friction_pen)


class RigidTool:
    """A rigid shape moving by ``motion`` with Coulomb friction ``friction`` (μ ≥ 0)."""

    def __init__(self, name, shape, friction=0.0, motion=None, initial_offset=(0.0, 0.0, 0.0),
                 kernel="auto"):
        if not hasattr(shape, "distance"):
            raise ValueError("shape must provide distance(points) -> (d, n)")
        self.name = str(name)
        self.shape = shape
        self.friction = check_positive("friction", friction, allow_zero=True)
        self.motion = motion if motion is not None else Fixed()
        self.initial_offset = _vec3("initial_offset", initial_offset)
        self.kernel = _kernel(kernel)
        prog = getattr(shape, "program", None)
        #: the shape as rows for the compiled contact, or None (the numpy path)
        self._program = prog() if self.kernel == "numba" and callable(prog) else None
        if self._program is not None:
            CK.warm_up()
        if kernel == "numba" and self._program is None:
            raise ValueError(f"kernel 'numba': the shape {type(shape).__name__} has no program "
                             "(balls and half-spaces, or one union or intersection of them)")
        self._all = None                             # arange of the last node count
        self._at = self._vt = (None, None)           # (t, translation), (t, velocity)

    def translation(self, t):
        """Tool translation [m] from its shape's frame at time t (read-only; the last time's
        value is kept: a step asks for it several times)."""
        if t != self._at[0]:
            tr = self.initial_offset + self.motion.position(t)
            tr.flags.writeable = False
            self._at = (t, tr)
        return self._at[1]

    def velocity(self, t):
        """Tool velocity [m/s] at time t (read-only, kept as the translation is)."""
        if t != self._vt[0]:
            vt = np.array(self.motion.velocity(t), dtype=float)
            vt.flags.writeable = False
            self._vt = (t, vt)
        return self._vt[1]

    @property
    def gap_bounded_by_motion(self) -> bool:
        """True when a node's gap changes by at most its own motion plus the tool's translation
        (a translated shape with a 1-Lipschitz signed distance, contact as defined here): a
        solver may then check only the nodes near the tool until they could have reached it."""
        cls = type(self)
        return (cls.contact is RigidTool.contact and cls.distance is RigidTool.distance
                and bool(getattr(self.shape, "lipschitz", False)))

    def distance(self, x, t):
        """Signed distance [m] and outward normal of points x (m, 3) to the tool at time t."""
        return self.shape.distance(np.asarray(x, dtype=float) - self.translation(t))

    def contact(self, x, v, t, stiffness, offset, slip_velocity, stick_limit=None, nodes=None):
        """Penalty normal force and regularised Coulomb friction on nodes x (m, 3) with velocity
        v (m, 3) at time t; ``nodes``: only those of the m (the result's gaps are theirs,
        ``gap_index``).

        stiffness : penalty stiffness per node [N/m] (scalar or (m,)); offset : the contact
        surface stands ``offset`` [m] off the tool (half the fabric thickness); slip_velocity :
        regularisation speed ε [m/s] of f_t = −μ|f_n|·v_t/√(|v_t|² + ε²); stick_limit : optional
        m/Δt per node [kg/s]: |f_t| is capped at (m/Δt)·|v_t|, the force that stops the relative
        sliding within one explicit step (so friction never reverses it: stable for any ε)."""
        x = np.asarray(x, dtype=float)
        if self._program is not None:
            return self._compiled(x, v, t, stiffness, offset, slip_velocity, stick_limit, nodes)
        if nodes is not None:                        # the subset, then its numbering undone
            nodes = np.asarray(nodes, dtype=np.int64)
            sl = stick_limit
            if sl is not None and np.ndim(sl):
                sl = np.asarray(sl, dtype=float)[nodes]
            k = stiffness if not np.ndim(stiffness) else np.asarray(stiffness, dtype=float)[nodes]
            c = self.contact(_rows(x, nodes), _rows(np.asarray(v, dtype=float), nodes), t, k,
                             offset, slip_velocity, stick_limit=sl)
            return ContactForces(nodes[c.index], c.normal_pen, c.friction_pen, c.gap,
                                 c.penalty_energy, gap_index=nodes, num_nodes=x.shape[0])
        xs = x - self.translation(t)
        shape = self.shape
        if hasattr(shape, "sdf_context"):
            d, ctx = shape.sdf_context(xs)
        else:                                        # a shape of one's own: distance (and sdf)
            d, ctx = shape.sdf(xs), xs
        g = d - offset
        pen = (g < 0).nonzero()[0]
        if pen.size == 0:
            z = np.zeros((0, 3))
            return ContactForces(pen, z, z, g, 0.0)
        n = shape.normal_at(ctx, pen) if hasattr(shape, "normal_at") else shape.distance(xs[pen])[1]
        fn, fric, energy = self._forces(pen, g[pen], n, v, t, stiffness, slip_velocity, stick_limit)
        return ContactForces(pen, fn, fric, g, energy)

    def _compiled(self, x, v, t, stiffness, offset, slip_velocity, stick_limit, nodes):
        """:meth:`contact` in one compiled pass (contact_kernel)."""
        m = x.shape[0]
        k = _per_node(stiffness, m)
        sl = None if stick_limit is None else _per_node(stick_limit, m)
        if nodes is None:
            if self._all is None or self._all.shape[0] != m:
                self._all = np.arange(m, dtype=np.int64)
            idx = self._all
        else:
            idx = np.ascontiguousarray(nodes, dtype=np.int64)
        index, fn, fric, f, gap, energy = CK.contact(
            np.ascontiguousarray(x), np.ascontiguousarray(v, dtype=float), idx,
            np.array(self.translation(t), dtype=float), self._program, offset, k, sl,
            self.friction, slip_velocity, np.array(self.velocity(t), dtype=float))
        c = (ContactForces(index, fn, fric, gap, energy) if nodes is None else
             ContactForces(index, fn, fric, gap, energy, gap_index=idx, num_nodes=m))
        c.__dict__["_force_pen"] = f
        return c

    def _forces(self, pen, gp, n, v, t, stiffness, slip_velocity, stick_limit):
        """Penalty and friction forces (p, 3) and penalty energy on the penetrating nodes ``pen``
        of gaps gp (< 0) and normals n; v, stiffness, stick_limit over all the nodes."""
        k = np.asarray(stiffness, dtype=float)
        k = k[pen] if k.ndim else np.full(pen.size, float(k))
        fn_mag = -k * gp
        fn = fn_mag[:, None] * n
        if self.friction > 0:
            vr = _rows(v, pen) - self.velocity(t)
            vt = vr - np.einsum("ij,ij->i", vr, n)[:, None] * n
            s = np.sqrt(np.einsum("ij,ij->i", vt, vt) + slip_velocity ** 2)
            coef = self.friction * fn_mag / s
            if stick_limit is not None:
                sl = np.asarray(stick_limit, dtype=float)
                coef = np.minimum(coef, sl[pen] if sl.ndim else sl)
            fric = -coef[:, None] * vt
        else:
            fric = np.zeros_like(fn)
        return fn, fric, float(0.5 * (k * gp * gp).sum())


# --------------------------------------------------------------------------- analytic moulds
def dome_on_base(radius_m, base_radius_m=None):
    """A hemisphere of ``radius_m`` [m] about the origin on a flat base, top face z = 0.

    base_radius_m None: the base is the half-space z ≤ 0 (cheapest, for a base wider than the
    blank); a number [m]: a 50 mm thick disc of that radius."""
    R = check_positive("radius_m", radius_m)
    if base_radius_m is None:
        return Union(Sphere(R), HalfSpace((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)))
    Rb = check_positive("base_radius_m", base_radius_m)
    if Rb <= R:
        raise ValueError(f"base_radius_m must exceed radius_m = {R}, got {base_radius_m}")
    return Union(Sphere(R), Cylinder(Rb, 0.05, centre=(0.0, 0.0, -0.025)))


def cavity_block(radius_m, gap_m, rim_radius_m=0.0):
    """A block in its closed position: the half-space above its flat face z = ``gap_m`` [m]
    minus a hemispherical cavity of ``radius_m`` [m] about the origin; the rim where the cavity
    meets the face is sharp, or rounded with a fillet of ``rim_radius_m`` [m] > 0."""
    Rc = check_positive("radius_m", radius_m)
    gap = check_positive("gap_m", gap_m, allow_zero=True)
    if gap >= Rc:
        raise ValueError(f"gap_m must be below radius_m = {Rc}, got {gap_m}")
    rho = check_positive("rim_radius_m", rim_radius_m, allow_zero=True)
    if rho > 0:
        return RoundedCavityBlock(Rc, gap, rho)
    return Intersection(HalfSpace((0.0, 0.0, gap), (0.0, 0.0, -1.0)), Sphere(Rc, inverted=True))


class RoundedCavityBlock(Shape):
    """The cavity block of :func:`cavity_block` with its rim rounded by a torus of radius ρ.

    In a meridian plane (r = √(x² + y²), z) the fillet is the circle about
    C = (√((Rc + ρ)² − (g + ρ)²), g + ρ), tangent to the face z = g below it and to the cavity
    |x| = Rc towards the axis. A point whose direction from C lies between the two tangency
    directions, (0, −1) and −C/|C|, is nearest to the fillet: d = |p − C| − ρ; elsewhere the
    sharp block's max(g − z, Rc − |p|), exact outside the solid there."""

    lipschitz = True

    def __init__(self, radius_m, gap_m, rim_radius_m):
        self.Rc, self.g = float(radius_m), float(gap_m)
        self.rho = check_positive("rim_radius_m", rim_radius_m)
        zc = self.g + self.rho
        if zc >= self.Rc + self.rho:
            raise ValueError(f"rim_radius_m too large for the cavity: got {rim_radius_m}")
        self.c = np.array([math.sqrt((self.Rc + self.rho) ** 2 - zc ** 2), zc])
        self._b = -self.c / np.linalg.norm(self.c)     # towards the cavity's tangency point

    def _sdf_parts(self, p):
        """Signed distance and what the normals need: |p|, face mask, r, (q_r, q_z), wedge mask."""
        r = np.hypot(p[:, 0], p[:, 1])
        L = np.linalg.norm(p, axis=1)
        d_face, d_cav = self.g - p[:, 2], self.Rc - L
        face = d_face >= d_cav
        d = np.where(face, d_face, d_cav)
        # the fillet's wedge at C between a = (0, −1) and b = −C/|C|
        qr, qz = r - self.c[0], p[:, 2] - self.c[1]
        br, bz = self._b
        # 2D cross products u × v = u_r·v_z − u_z·v_r: a × b = b_r (< 0), a × q = q_r,
        # q × b = q_r·b_z − q_z·b_r; q lies between a and b when both share the sign of a × b
        in_w = (qr * br >= 0) & ((qr * bz - qz * br) * br >= 0)
        if in_w.any():
            d[in_w] = np.hypot(qr[in_w], qz[in_w]) - self.rho
        return d, (L, face, r, qr, qz, in_w)

    def sdf(self, p):
        """Signed distance only (contact evaluates it on every node; normals on the few in contact)."""
        return self._sdf_parts(np.asarray(p, dtype=float))[0]

    def distance(self, p):
        p = np.asarray(p, dtype=float)
        d, (L, face, r, qr, qz, in_w) = self._sdf_parts(p)
        n = np.zeros((len(p), 3))
        n[face, 2] = -1.0
        cav = ~face
        n[cav] = -p[cav] / np.where(L[cav] > 0, L[cav], 1.0)[:, None]
        if in_w.any():
            qn = np.hypot(qr[in_w], qz[in_w])
            ri = np.where(r[in_w] > 0, r[in_w], 1.0)
            nr = qr[in_w] / np.where(qn > 0, qn, 1.0)
            n[in_w, 0] = nr * p[in_w, 0] / ri
            n[in_w, 1] = nr * p[in_w, 1] / ri
            n[in_w, 2] = qz[in_w] / np.where(qn > 0, qn, 1.0)
        return d, n


# ------------------------------------------------------------------ force-controlled holder
class BlankHolder(RigidTool):
    """Force-controlled blank holder: a rigid flat ring under the sheet, outside
    ``inner_radius_m`` (distance from the z axis) or over ``footprint`` (a plan region),
    pressing the sheet up against a flat face at height ``face_z(t)`` [m] moving at
    ``face_velocity(t)`` [m/s] (the upper mould's underside) with a constant total force
    ``force_N`` [N] (a quarter model carries a quarter of the press force).

    The ring's height z_h is not prescribed: at every call it is solved so that the penalty
    forces on the nodes inside its footprint sum to ``force_N`` (Σ k_i·max(0, z_h + offset − z_i)
    = F: convex, increasing, piecewise linear; Newton from the last z_h, one allreduce per
    iteration when ``comm`` is given). It never rises above ``face_z(t) − offset`` (room for the
    penalty penetrations on both sides of the fabric; with no sheet left in its footprint it
    touches nothing) and never sinks below ``floor_z`` [m] (flush with the base; on that stop its
    force is below F). In-plane it is at rest; its vertical velocity is the rate of its solved
    height (for the tool work).

    With ``mass_kg`` (or :meth:`set_mass`) the ring is a rigid body instead, moved by the same
    leapfrog as the sheet in the frame of the upper face (a press cushion: it follows the
    face's prescribed motion, so its inertia adds no force when the face speeds up or slows
    down): M·ẅ = F(t) − Σ f_i,z for its height w = z − z_face, F ramped up over
    ``force_ramp_s`` with 3s² − 2s³ (undamped: a dashpot against the upper face adds force
    wherever the sheet between thins). The massless ring holds the force exactly but jumps to
    the lowest node of a rattling flange with all of it; the rigid one moves smoothly but its
    force rings about F (docs/forming.md compares the two)."""
    #: the sheet can be squeezed between this tool and another (doubles the contact frequency)
    squeezes_sheet = True

    def __init__(self, name, face_z, face_velocity, inner_radius_m, force_N, friction=0.0,
                 comm=None, floor_z=0.0, tol=1e-10, max_iter=50, footprint=None,
                 mass_kg=None, force_ramp_s=0.0, kernel="auto"):
        super().__init__(name, HalfSpace((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)), friction=friction,
                         kernel=kernel)
        self.face_z, self.face_velocity = face_z, face_velocity
        #: footprint(xy (m, 2)) -> bool (m,): the nodes over the ring (default: beyond the
        #: inner radius from the z axis)
        self.footprint = footprint
        self.inner_radius = (None if footprint is not None and inner_radius_m is None
                             else check_positive("inner_radius_m", inner_radius_m))
        self.force = check_positive("force_N", force_N)
        self.comm = comm
        self.tol, self.max_iter = float(tol), int(max_iter)
        self.floor_z = None if floor_z is None else float(floor_z)
        self.z = None                 # current ring height [m]
        self._prev = self._last = None    # (t, z) of the last two solves at distinct times
        self.iterations = 0           # Newton iterations of the last solve
        self.mass = None if mass_kg is None else check_positive("mass_kg", mass_kg)
        self.force_ramp = check_positive("force_ramp_s", force_ramp_s, allow_zero=True)
        # rigid ring: height w below the upper face [m], its rate vz [m/s] (v^{n−½}) and
        # acceleration [m/s²], the time and step of the last advance, on a stop (+1 face, −1 floor)
        self.w, self.vz, self._a, self._t, self._dtp, self._stop = None, 0.0, 0.0, None, 0.0, 0

    def set_mass(self, mass_kg, force_ramp_s=None):
        """Make the ring a rigid body of ``mass_kg`` [kg], its force ramped up over
        ``force_ramp_s`` [s] (None: unchanged); before the first contact."""
        if self.z is not None:
            raise RuntimeError("BlankHolder.set_mass: the ring has already been placed")
        self.mass = check_positive("mass_kg", mass_kg)
        if force_ramp_s is not None:
            self.force_ramp = check_positive("force_ramp_s", force_ramp_s, allow_zero=True)

    def applied_force(self, t):
        """The force pressing the ring up at time t [N] (ramped over force_ramp_s)."""
        if self.force_ramp > 0 and t < self.force_ramp:
            s = max(float(t), 0.0) / self.force_ramp
            return self.force * s * s * (3.0 - 2.0 * s)
        return self.force

    def in_footprint(self, xy):
        """bool (m,): the plan points xy (m, 2) [m] over the ring."""
        xy = np.asarray(xy, dtype=float)
        if self.footprint is not None:
            return np.asarray(self.footprint(xy), dtype=bool)
        return np.hypot(xy[:, 0], xy[:, 1]) >= self.inner_radius

    def translation(self, t):
        z = self.z if self.z is not None else -math.inf
        return np.array([0.0, 0.0, z])

    def velocity(self, t):
        """Ring velocity [m/s]: vertical; a rigid ring's at t_n (the face's + ẇ^{n−½} +
        ½Δt·a^n), a massless one's the backward difference of its last two solved heights (the
        face's velocity before the second solve)."""
        if self.mass is not None:
            vf = float(self.face_velocity(t)[2])
            return np.array([0.0, 0.0, vf + self.vz + 0.5 * self._dtp * self._a])
        if self._prev is None or self._last is None or self._last[0] <= self._prev[0]:
            return np.asarray(self.face_velocity(t), dtype=float)
        (t0, z0), (t1, z1) = self._prev, self._last
        return np.array([0.0, 0.0, (z1 - z0) / (t1 - t0)])

    def _parallel(self):
        return self.comm is not None and self.comm.size > 1

    def _sum(self, a):
        if not self._parallel():
            return a
        return self.comm.allreduce(np.asarray(a, dtype=float), op=MPI.SUM)

    def _min(self, v):
        if not self._parallel():
            return v
        return self.comm.allreduce(v, op=MPI.MIN)

    def solve_height(self, z_nodes, k, offset, t):
        """Ring height z_h [m] for nodes at heights z_nodes (in the footprint) of stiffness k."""
        zc = z_nodes - offset                        # ring height at which node i is touched

        def sums(z):
            kact = np.where(zc < z, k, 0.0)
            return float(kact @ (z - zc)), float(kact.sum())

        return self._newton(sums, lambda: (float(zc.min()) if zc.size else math.inf,
                                           float(k.max()) if k.size else 0.0), offset, t)

    def _newton(self, sums, bounds, offset, t):
        """The ring height for the local sums(z) = (Σ k_i·(z − zc_i), Σ k_i) over the nodes a ring
        at z touches, and bounds() = (min zc_i, max k_i) over the footprint (local values)."""
        cap = float(self.face_z(t)) - offset
        z = cap if self.z is None else min(self.z, cap)
        self.iterations = 0
        for it in range(self.max_iter):
            g, dg = self._sum(sums(z))
            g -= self.force
            self.iterations = it + 1
            if dg == 0.0:                            # no node touched: rise to the lowest one
                lo_loc, kmax_loc = bounds()
                lo = self._min(lo_loc)
                if not math.isfinite(lo) or lo >= cap:
                    z = cap                          # nothing in the footprint below the cap
                    break
                kmax = -self._min(-kmax_loc)
                z = min(lo + self.force / kmax, cap)  # the lowest node is then in contact
                continue
            if abs(g) <= self.tol * self.force:
                break
            z_new = min(z - g / dg, cap)
            if z_new == z:
                break
            z = z_new
        if self.floor_z is not None and z < self.floor_z:
            z = self.floor_z                         # on its stop: the force is then below F
        self.z = z
        t = float(t)
        if self._last is None or t > self._last[0]:
            self._prev, self._last = self._last, (t, z)
        else:
            self._last = (t, z)
        return z

    def advance(self, z_nodes, offset, t):
        """The rigid ring's height [m] at t: placed touching the lowest node in its footprint at
        the first call, then one leapfrog step per new t of its height w below the upper face
        (Collective)."""
        t = float(t)
        face = float(self.face_z(t))
        if self.z is None:
            lo = self._min(float(z_nodes.min()) - offset if z_nodes.size else math.inf)
            self.w = min(lo - face, -offset) if math.isfinite(lo) else -offset
            self._t, self._stop = t, 1 if self.w >= -offset else 0
        elif t > self._t:
            dt = t - self._t
            self.vz += self._a * 0.5 * (self._dtp + dt)
            self.w += self.vz * dt
            self._stop = 0
            if self.w >= -offset:                    # on the upper face: it moves with it
                self.w, self.vz, self._stop = -offset, min(self.vz, 0.0), 1
            if self.floor_z is not None and face + self.w <= self.floor_z:   # on its stop
                self.w, self._stop = self.floor_z - face, -1
                self.vz = max(self.vz, -float(self.face_velocity(t)[2]))
            self._t, self._dtp = t, dt
        self.z = face + self.w
        return self.z

    def _react(self, fz_on_sheet, t):
        """The rigid ring's acceleration relative to the upper face at t from the force it puts
        on the sheet (local sum)."""
        a = (self.applied_force(t) - float(self._sum(fz_on_sheet))) / self.mass
        # on the face or the stop, the push into it is taken up there
        self._a = min(a, 0.0) if self._stop > 0 else max(a, 0.0) if self._stop < 0 else a

    def contact(self, x, v, t, stiffness, offset, slip_velocity, stick_limit=None, nodes=None):
        if nodes is not None:
            raise ValueError("BlankHolder.contact finds its own footprint: nodes must be None")
        x = np.asarray(x, dtype=float)
        m = x.shape[0]
        if self._program is not None:
            return self._compiled_ring(x, v, t, stiffness, offset, slip_velocity, stick_limit)
        k_all = np.asarray(stiffness, dtype=float)
        if k_all.shape != (m,):
            k_all = np.broadcast_to(k_all, (m,))
        inside = self.in_footprint(x[:, :2]).nonzero()[0]
        z_in = x[:, 2][inside]
        if self.mass is None:
            self.solve_height(z_in, k_all[inside], offset, t)
        else:
            self.advance(z_in, offset, t)
        c = self._contact_in(x, v, t, k_all, offset, slip_velocity, stick_limit, inside, z_in, m)
        if self.mass is not None:
            self._react(float(c.normal_pen[:, 2].sum()) if c.index.size else 0.0, t)
        return c

    def _compiled_ring(self, x, v, t, stiffness, offset, slip_velocity, stick_limit):
        """:meth:`contact` with the footprint, the height's sums and the forces compiled."""
        m = x.shape[0]
        x = np.ascontiguousarray(x)
        k = _per_node(stiffness, m)
        if self.footprint is None:
            inside = CK.footprint(x, self.inner_radius)
        else:
            inside = self.in_footprint(x[:, :2]).nonzero()[0].astype(np.int64)
        if self.mass is None:
            self._newton(lambda z: CK.ring_sums(x, inside, k, offset, z)[:2],
                         lambda: CK.ring_sums(x, inside, k, offset, -math.inf)[2:], offset, t)
        else:
            self.advance(x[:, 2].take(inside), offset, t)
        c = self._compiled(x, v, t, k, offset, slip_velocity, stick_limit, inside)
        if self.mass is not None:
            self._react(float(c.normal_pen[:, 2].sum()) if c.index.size else 0.0, t)
        return c

    def _contact_in(self, x, v, t, k_all, offset, slip_velocity, stick_limit, inside, z_in, m):
        """The contact of the nodes ``inside`` the footprint with the ring at its height."""
        # contact of the nodes in the footprint only; the others feel nothing (gap: +inf, not
        # stored: the result keeps the gaps of the footprint's nodes). RigidTool.contact on the
        # footprint, written out for the flat ring (normal +z, through z_h): the same values
        # (its gap is ((x − (0, 0, z_h)) − 0)·e_z − offset), without the (m, 3) copies
        g = (z_in - self.translation(t)[2]) - offset
        pen_in = (g < 0).nonzero()[0]
        pen = inside[pen_in]
        if pen.size == 0:
            z = np.zeros((0, 3))
            return ContactForces(pen, z, z, g, 0.0, gap_index=inside, num_nodes=m)
        if stick_limit is not None:
            stick_limit = np.asarray(stick_limit, dtype=float)
            if stick_limit.ndim and stick_limit.shape != (m,):
                stick_limit = np.broadcast_to(stick_limit, (m,))
        n = self.shape.normal_at(None, pen)
        fn, fric, energy = self._forces(pen, g[pen_in], n, v, t, k_all, slip_velocity, stick_limit)
        return ContactForces(pen, fn, fric, g, energy, gap_index=inside, num_nodes=m)
