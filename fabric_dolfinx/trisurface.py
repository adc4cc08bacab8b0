"""A rigid tool from a triangulated surface: checks, orientation, and vectorised signed distance.

:class:`TriangulatedShape` is a :class:`~fabric_dolfinx.tools.Shape`, so a meshed mould moves,
contacts and rubs through :class:`~fabric_dolfinx.tools.RigidTool` exactly as the analytic ones.

Distance queries, all points at once (numpy, no loop over points):

- within ``exact_band_m`` of the surface the signed distance, closest point and normal are exact:
  the point–triangle distance to the candidate facets of the point's grid cell. A cell's
  candidates are every facet within E + (cell diagonal)/2 of its centre (E = exact_band_m),
  found from the facets' bounding boxes and kept by an exact distance test, so a large or sliver
  CAD facet is never missed. The sign comes from angle-weighted pseudo-normals (Bærentzen &
  Aanæs 2005): exact for a consistently oriented surface.
- farther away the value is a lower bound of |d| with the exact sign: max(E, the distance to the
  surface's bounding box, a coarse-grid distance transform), the sign by the parity of a ray's
  crossings (upwards for a solid below or inside the surface, downwards for a solid above). A
  penalty contact needs only the exact band, and a solver that skips nodes until they could have
  reached the tool stays safe with a lower bound (``lipschitz``).

A surface may be open (a mould's working face): ``solid`` says on which side the tool is.
Units: metres.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from . import checks, trisurface_kernel
from .tools import Shape

#: the nearest-facet search: compiled (numba), numpy, or the first of them that is installed
KERNELS = ("auto", "numba", "numpy")
#: which side of the surface is the tool's solid
SOLID_SIDES = ("inside", "below", "above")
#: a facet is degenerate when its smallest altitude is below this fraction of the mean edge
DEGENERATE_ALTITUDE = 1e-6
#: where a column's vertical ray runs, in cell units from the column's corner (off the lines of
#: structured meshes), and the farthest a point of the column is from it in plan [cells]
RAY_OFFSET = (0.5137, 0.5291)
RAY_REACH = math.hypot(*RAY_OFFSET) * (1 + 1e-9)
#: the most fine cells for which a dense map of far cells' signs is kept (1 byte each)
DENSE_CELLS = 50_000_000
#: the most (cell, facet) pairs formed at once while binning (memory bound)
_PAIR_CHUNK = 4_000_000


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


def _unit(a):
    L = np.linalg.norm(a, axis=1)
    return a / np.where(L > 0, L, 1.0)[:, None]


def _regions(d1, d2, e00, e01, e11):
    """Barycentric weights (wb, wc) of the closest point a + wb·ab + wc·ac and the feature
    (0 face, 1–3 vertex a/b/c, 4–6 edge ab/bc/ca: the triangle's Voronoi regions, tested in
    the order vertex a, b, c, edge ab, bc, ca; written here from the last to the first, so the
    first that holds stays) from d1 = ab·(p − a), d2 = ac·(p − a) and ab·ab, ab·ac, ac·ac."""
    d3, d4 = d1 - e00, d2 - e01                       # ab·(p − b), ac·(p − b)
    d5, d6 = d1 - e01, d2 - e11                       # ab·(p − c), ac·(p − c)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    where = np.where
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = 1.0 / (va + vb + vc)
        wb, wc = vb * inv, vc * inv
        feature = np.zeros(d1.shape, dtype=np.int8)
        m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)                           # edge ca
        wb, wc, feature[m] = where(m, 0.0, wb), where(m, d2 / (d2 - d6), wc), 6
        m = (va <= 0) & (d4 >= d3) & (d5 >= d6)                         # edge bc
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        wb, wc, feature[m] = where(m, 1.0 - t, wb), where(m, t, wc), 5
        m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)                           # edge ab
        wb, wc, feature[m] = where(m, d1 / (d1 - d3), wb), where(m, 0.0, wc), 4
        m = (d6 >= 0) & (d5 <= d6)                                      # vertex c
        wb, wc, feature[m] = where(m, 0.0, wb), where(m, 1.0, wc), 3
        m = (d3 >= 0) & (d4 <= d3)                                      # vertex b
        wb, wc, feature[m] = where(m, 1.0, wb), where(m, 0.0, wc), 2
        m = (d1 <= 0) & (d2 <= 0)                                       # vertex a
        wb, wc, feature[m] = where(m, 0.0, wb), where(m, 0.0, wc), 1
    return wb, wc, feature


def closest_on_triangles(p, a, b, c):
    """Closest points on triangles (a, b, c) to points p, all (m, 3) [m].

    Returns (q (m, 3), feature (m,)): feature 0 the face, 1–3 vertex a/b/c, 4–6 edge ab/bc/ca."""
    ab, ac, ap = b - a, c - a, p - a
    wb, wc, feature = _regions(_dot(ab, ap), _dot(ac, ap), _dot(ab, ab), _dot(ab, ac), _dot(ac, ac))
    return a + wb[:, None] * ab + wc[:, None] * ac, feature


def _squared_distances(p, F):
    """Squared distances (m,), weights and features of points p (m, 3) to the facets of the
    packed rows F (m, 12): a, ab, ac, ab·ab, ab·ac, ac·ac (scalar work, no closest point)."""
    ap = p - F[:, 0:3]
    d1 = np.einsum("ij,ij->i", F[:, 3:6], ap)
    d2 = np.einsum("ij,ij->i", F[:, 6:9], ap)
    e00, e01, e11 = F[:, 9], F[:, 10], F[:, 11]
    wb, wc, feature = _regions(d1, d2, e00, e01, e11)
    d2sq = (np.einsum("ij,ij->i", ap, ap) - 2.0 * (wb * d1 + wc * d2)
            + wb * wb * e00 + 2.0 * wb * wc * e01 + wc * wc * e11)
    return np.maximum(d2sq, 0.0), wb, wc, feature


def is_closed(triangles) -> bool:
    """Whether every edge of the triangles is shared by two of them (a closed surface)."""
    e = np.sort(np.asarray(triangles)[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, count = np.unique(e, axis=0, return_counts=True)
    return bool(np.all(count == 2))


def check_scale(points, blank_extent_m, name="tool"):
    """ValueError when a tool's size is off by about 1000 (units) against the blank's [m]."""
    P = np.asarray(points, dtype=float)
    extent = float(np.max(P.max(axis=0) - P.min(axis=0)))
    ratio = extent / blank_extent_m
    if not 0.02 < ratio < 50.0:
        raise ValueError(f"{name}: the tool is {extent:.4g} m across, the blank "
                         f"{blank_extent_m:.4g} m: a ratio of {ratio:.3g} (units off by 1000? the "
                         "surface must be in metres; give its unit to the reader)")


class TriangulatedShape(Shape):
    """A rigid tool bounded by a triangulated surface (points (p, 3) [m], triangles (t, 3)).

    solid: 'inside' (a closed surface), 'below' (the solid is under an open surface: a lower
    mould, a punch) or 'above' (an upper mould, a die). The facets are checked (finite points,
    indices in range, no degenerate facet, no edge of more than two facets) and oriented: an
    inconsistent orientation is made consistent and the whole surface turned so that its normals
    point out of the solid; ``notes`` says what was changed. exact_band_m: E [m], the distance
    within which queries are exact; cell_m: the grid cell [m] (at most E/0.74, the default);
    kernel: the nearest-facet search (trisurface_kernel: compiled by numba when installed)."""

    lipschitz = True

    def __init__(self, points, triangles, solid="inside", exact_band_m=1e-3, cell_m=None,
                 name="tool", kernel="auto"):
        self.name = str(name)
        kernel = checks.choice("kernel", kernel, KERNELS)
        if kernel == "numba" and not trisurface_kernel.AVAILABLE:
            raise ValueError("kernel 'numba' needs numba (Debian: apt install python3-numba)")
        self.kernel = ("numba" if trisurface_kernel.AVAILABLE else "numpy") if kernel == "auto" else kernel
        self.solid = checks.choice("solid", solid, SOLID_SIDES)
        P = np.asarray(points, dtype=float)
        Tr = np.asarray(triangles)
        if P.ndim != 2 or P.shape[1] != 3 or len(P) < 3 or not np.all(np.isfinite(P)):
            raise ValueError(f"{self.name}: points must be a finite (p, 3) array with p >= 3 [m], "
                             f"got shape {P.shape}")
        if (Tr.ndim != 2 or Tr.shape[1] != 3 or len(Tr) == 0
                or not np.issubdtype(Tr.dtype, np.integer)):
            raise ValueError(f"{self.name}: triangles must be a non-empty (t, 3) integer array, "
                             f"got shape {Tr.shape} of {Tr.dtype}")
        if Tr.min() < 0 or Tr.max() >= len(P):
            raise ValueError(f"{self.name}: triangle indices must be in [0, {len(P) - 1}], got "
                             f"[{Tr.min()}, {Tr.max()}]")
        self.points, self.notes = P, []
        self.triangles = self._oriented(Tr.astype(np.int64))
        self._box_lo, self._box_hi = P.min(axis=0), P.max(axis=0)
        self.extent_m = float(np.max(self._box_hi - self._box_lo))
        self.exact_band_m = checks.number("exact_band_m", exact_band_m, 0.0, 0.5 * self.extent_m,
                                          lo_open=True, unit="m")
        # a point off the band takes the sign of a ray from a point of its cell's column at most
        # RAY_REACH·h away in plan: no surface may lie between the two (see _query)
        h_max = self.exact_band_m / RAY_REACH
        h = cell_m if cell_m is not None else 0.999 * h_max
        self.cell_m = checks.number("cell_m", h, 1e-3 * self.extent_m, h_max, unit="m")
        self._pseudo_normals()
        self._bin_facets()
        self._coarse_bound()
        self._ray_crossings()
        self._state_or_empty = (self._state if self._state is not None
                                else np.zeros(0, dtype=np.int8))

    # ------------------------------------------------------------------ checks and orientation
    @staticmethod
    def _edges(Tr):
        """Directed edges (3t, 2), their undirected ids (3t,) and the facet counts per id."""
        e = Tr[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        key = np.sort(e, axis=1)
        _, eid, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        return e, eid.reshape(-1), count

    def _oriented(self, Tr):
        P = self.points
        A, B, C = P[Tr[:, 0]], P[Tr[:, 1]], P[Tr[:, 2]]
        cr = np.cross(B - A, C - A)
        area2 = np.linalg.norm(cr, axis=1)
        L = np.stack([np.linalg.norm(B - A, axis=1), np.linalg.norm(C - B, axis=1),
                      np.linalg.norm(A - C, axis=1)], axis=1)
        self.mean_edge_m = float(L.mean())
        bad = np.flatnonzero(area2 / L.max(axis=1) < DEGENERATE_ALTITUDE * self.mean_edge_m)
        if bad.size:
            raise ValueError(f"{self.name}: {bad.size} degenerate facet(s) (smallest altitude "
                             f"below {DEGENERATE_ALTITUDE:g} of the mean edge), e.g. facet "
                             f"{bad[0]} at {np.round(A[bad[0]], 6).tolist()} m")
        e, eid, count = self._edges(Tr)
        if count.max() > 2:
            k = int(np.flatnonzero(count[eid] > 2)[0]) // 3
            raise ValueError(f"{self.name}: {int((count > 2).sum())} edge(s) shared by more than "
                             f"two facets (not a manifold surface), e.g. at facet {k}")
        flip = self._consistency_flips(Tr, e, eid, count)
        if flip.any():
            Tr = np.where(flip[:, None], Tr[:, [0, 2, 1]], Tr)
            self.notes.append(f"{int(flip.sum())} of {len(Tr)} facets flipped to orient the "
                              "surface consistently")
        self.open_edges = np.sort(e[count[eid] == 1], axis=1)
        if self.solid == "inside" and len(self.open_edges):
            raise ValueError(f"{self.name}: solid 'inside' needs a closed surface, but "
                             f"{len(self.open_edges)} edges bound a single facet (give solid "
                             "'below' or 'above' for an open mould surface)")
        A, B, C = P[Tr[:, 0]], P[Tr[:, 1]], P[Tr[:, 2]]
        cr = np.cross(B - A, C - A)
        if self.solid == "inside":
            outward = np.einsum("ij,ij->", A, cr) > 0          # 6 × enclosed volume > 0
        else:
            up = cr[:, 2].sum() > 0                            # area-weighted mean normal
            outward = up if self.solid == "below" else not up
        if not outward:
            Tr = Tr[:, [0, 2, 1]]
            self.notes.append(f"all facets flipped: their normals pointed into the solid "
                              f"({self.solid})")
        return Tr

    @staticmethod
    def _consistency_flips(Tr, e, eid, count):
        """Facets to flip (bool (t,)) so that every interior edge is run both ways: a
        breadth-first tree over the facet graph and flip parities by pointer doubling."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import breadth_first_order, connected_components
        t = len(Tr)
        inner = np.flatnonzero(count[eid] == 2)
        order = np.argsort(eid[inner], kind="stable")
        pair = inner[order].reshape(-1, 2)                    # the two half-edges of each edge
        f0, f1 = pair[:, 0] // 3, pair[:, 1] // 3
        same = np.all(e[pair[:, 0]] == e[pair[:, 1]], axis=1)  # run the same way: one must flip
        if not same.any():
            return np.zeros(t, dtype=bool)
        G = coo_matrix((np.ones(len(f0)), (f0, f1)), shape=(t, t)).tocsr()
        G = G + G.T
        ncomp, label = connected_components(G, directed=False)
        pred = np.arange(t)
        for c in range(ncomp):                                 # one tree per connected patch
            root = int(np.flatnonzero(label == c)[0])
            _, p = breadth_first_order(G, root, directed=False, return_predecessors=True)
            mine = label == c
            pred[mine] = np.where(p[mine] < 0, np.flatnonzero(mine), p[mine])
        S = coo_matrix((same.astype(float) + 1.0, (f0, f1)), shape=(t, t)).tocsr()
        S = S + S.T
        rel = np.asarray(S[np.arange(t), pred]).reshape(-1)     # 2: same way, 1: opposite
        parity = (rel == 2) & (pred != np.arange(t))
        ptr = pred.copy()
        for _ in range(int(math.ceil(math.log2(max(t, 2)))) + 1):
            parity = parity ^ parity[ptr]
            ptr = ptr[ptr]
        flipped = np.where(parity[:, None], Tr[:, [0, 2, 1]], Tr)
        e2, _, _ = TriangulatedShape._edges(flipped)
        if np.any(np.all(e2[pair[:, 0]] == e2[pair[:, 1]], axis=1)):
            raise ValueError("the surface cannot be oriented consistently (a Möbius-like patch)")
        return parity

    def check_covers(self, lower_xy_m, upper_xy_m, blank_extent_m=None):
        """ValueError when the surface is open where a blank in the plan box [lower, upper] [m]
        lands (an open edge inside the box, away from the tool's far end in z), or when its
        size is off by 1000 (units) against the blank's extent [m]."""
        lo, hi = np.asarray(lower_xy_m, float), np.asarray(upper_xy_m, float)
        check_scale(self.points, blank_extent_m if blank_extent_m is not None
                    else float(np.max(hi - lo)), self.name)
        if not len(self.open_edges):
            return
        E = self.open_edges
        mid = 0.5 * (self.points[E[:, 0]] + self.points[E[:, 1]])
        tol = 1e-6 * self.extent_m               # edges on the box's sides: symmetry planes
        inside = np.all((mid[:, :2] > lo + tol) & (mid[:, :2] < hi - tol), axis=1)
        # the open edges' loops; a loop whose plan box lies within another's is a hole
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
        n = len(self.points)
        _, label = connected_components(coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])),
                                                   shape=(n, n)), directed=False)
        loop = label[E[:, 0]]
        _, loop = np.unique(loop, return_inverse=True)
        k = loop.max() + 1
        bl = np.full((k, 2), np.inf)
        bh = np.full((k, 2), -np.inf)
        np.minimum.at(bl, loop, mid[:, :2])
        np.maximum.at(bh, loop, mid[:, :2])
        enclosed = np.any(np.all(bl[:, None] > bl[None, :], axis=2)
                          & np.all(bh[:, None] < bh[None, :], axis=2), axis=1)
        # an outer rim is open legitimately at the tool's far end (a punch's or a die's base)
        z = self.points[:, 2]
        far = z.min() if self.solid == "below" else z.max()
        at_far_end = np.abs(mid[:, 2] - far) <= 1e-3 * self.extent_m
        bad = inside & (enclosed[loop] | ~at_far_end)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{self.name}: the surface is open where the blank lands: "
                             f"{int(bad.sum())} open edge(s) (a hole, or a rim short of the "
                             f"tool's base) inside the blank's plan [{lo.tolist()}, {hi.tolist()}] "
                             f"m, e.g. at {np.round(mid[j], 5).tolist()} m")

    # ------------------------------------------------------------------------ precomputation
    def _pseudo_normals(self):
        """Per facet (t, 7, 3): face, vertex a/b/c, edge ab/bc/ca pseudo-normals."""
        P, Tr = self.points, self.triangles
        A, B, C = P[Tr[:, 0]], P[Tr[:, 1]], P[Tr[:, 2]]
        nf = _unit(np.cross(B - A, C - A))
        self.face_normals = nf
        # vertex: angle-weighted sum of the incident face normals
        corners = [(A, B, C), (B, C, A), (C, A, B)]
        nv = np.zeros_like(P)
        for k, (X, Y, Z) in enumerate(corners):
            cosang = np.clip(_dot(_unit(Y - X), _unit(Z - X)), -1.0, 1.0)
            np.add.at(nv, Tr[:, k], np.arccos(cosang)[:, None] * nf)
        nv = _unit(nv)
        e, eid, count = self._edges(Tr)
        ne = np.zeros((count.size, 3))
        np.add.at(ne, eid, np.repeat(nf, 3, axis=0))
        ne = _unit(ne)[eid].reshape(-1, 3, 3)
        self._pn = np.concatenate([nf[:, None], nv[Tr], ne], axis=1)
        self._a, self._b, self._c = A, B, C
        ab, ac = B - A, C - A
        self._F = np.concatenate([A, ab, ac, _dot(ab, ab)[:, None], _dot(ab, ac)[:, None],
                                  _dot(ac, ac)[:, None]], axis=1)
        # bounding spheres: centroid and radius (a cheap lower bound before the exact distance)
        cen = (A + B + C) / 3.0
        rad = np.sqrt(np.max([_dot(X - cen, X - cen) for X in (A, B, C)], axis=0))
        self._S = np.concatenate([cen, rad[:, None]], axis=1)

    def _cells(self, p):
        """Integer cell indices (m, 3) of points p in the fine grid."""
        return np.floor((p - self._origin) / self.cell_m).astype(np.int64)

    def _bin_facets(self):
        """Candidate facets of every fine cell within E + diag/2 of a facet (sorted cell ids,
        offsets, facet ids)."""
        E, h = self.exact_band_m, self.cell_m
        self._reach = r = E + 0.5 * math.sqrt(3.0) * h
        lo = self.points.min(axis=0) - r - h
        self._origin = lo
        self._shape = np.floor((self.points.max(axis=0) + r + h - lo) / h).astype(np.int64) + 1
        nx, ny, _ = self._shape
        tmin = np.minimum(np.minimum(self._a, self._b), self._c) - r
        tmax = np.maximum(np.maximum(self._a, self._b), self._c) + r
        i0 = np.ceil((tmin - lo) / h - 0.5).astype(np.int64)
        i1 = np.floor((tmax - lo) / h - 0.5).astype(np.int64)
        n3 = np.maximum(i1 - i0 + 1, 0)
        per = n3.prod(axis=1)
        cells, facets, gaps = [], [], []
        start = 0
        bounds = np.cumsum(per)
        while start < len(per):
            stop = int(np.searchsorted(bounds, bounds[start - 1] + _PAIR_CHUNK if start else
                                       _PAIR_CHUNK, side="right"))
            stop = max(stop, start + 1)
            f = np.repeat(np.arange(start, stop), per[start:stop])
            first = np.repeat(np.cumsum(per[start:stop]) - per[start:stop], per[start:stop])
            k = np.arange(f.size) - first                     # index inside the facet's box
            sz = n3[f]
            ijk = i0[f] + np.stack([k % sz[:, 0], (k // sz[:, 0]) % sz[:, 1],
                                    k // (sz[:, 0] * sz[:, 1])], axis=1)
            centre = lo + (ijk + 0.5) * h
            slab = np.abs(np.einsum("ij,ij->i", centre - self._a[f], self.face_normals[f])) <= r
            f, ijk, centre = f[slab], ijk[slab], centre[slab]
            d2 = _squared_distances(centre, self._F.take(f, axis=0))[0]
            keep = d2 <= r * r
            ijk = ijk[keep]
            cells.append(ijk[:, 0] + nx * (ijk[:, 1] + ny * ijk[:, 2]))
            facets.append(f[keep].astype(np.int32))
            gaps.append(d2[keep])
            start = stop
        cid, fid = np.concatenate(cells), np.concatenate(facets)
        # a cell's candidates nearest its centre first: the search's first distance is then
        # tight and the bounding spheres skip most of the others
        order = np.lexsort((np.concatenate(gaps), cid))
        cid, self._cand = cid[order], fid[order]
        self._near, first = np.unique(cid, return_index=True)
        self._offsets = np.append(first, cid.size)

    def _coarse_bound(self):
        """A coarse grid's Euclidean distance transform: a lower bound of |d| off the band."""
        ext = self._shape * self.cell_m
        hc = max(self.cell_m, float(np.cbrt(ext.prod() / 2e5)))
        self._hc = hc
        shape = np.floor(ext / hc).astype(np.int64) + 1
        occ = np.zeros(shape, dtype=bool)
        centres = (self._a + self._b + self._c) / 3.0
        ij = np.clip(np.floor((np.concatenate([self._a, self._b, self._c, centres]) - self._origin)
                              / hc).astype(np.int64), 0, shape - 1)
        occ[ij[:, 0], ij[:, 1], ij[:, 2]] = True
        # a facet larger than a coarse cell: its corners and centroid may miss a cell it crosses;
        # the bound below subtracts the largest facet's size to stay a lower bound
        span = np.max(np.linalg.norm(np.stack([self._b - self._a, self._c - self._a,
                                               self._c - self._b]), axis=2))
        self._edt = ndimage.distance_transform_edt(~occ) * hc
        self._edt_slack = math.sqrt(3.0) * hc + span
        self._cshape = shape

    def _ray_crossings(self):
        """Sorted keys column + z/zspan of the surface's crossings with one vertical line per
        fine column (a point off the exact band takes the sign of its ray's parity)."""
        h, lo = self.cell_m, self._origin
        nx, ny, nz = self._shape
        off = np.array(RAY_OFFSET) * h
        A, B, C = self._a, self._b, self._c
        xy_min = np.minimum(np.minimum(A, B), C)[:, :2]
        xy_max = np.maximum(np.maximum(A, B), C)[:, :2]
        i0 = np.ceil((xy_min - lo[:2] - off) / h).astype(np.int64)
        i1 = np.floor((xy_max - lo[:2] - off) / h).astype(np.int64)
        n2 = np.maximum(i1 - i0 + 1, 0)
        per = n2.prod(axis=1)
        f = np.repeat(np.arange(len(A)), per)
        k = np.arange(f.size) - np.repeat(np.cumsum(per) - per, per)
        ij = i0[f] + np.stack([k % n2[f, 0], k // n2[f, 0]], axis=1)
        x = lo[:2] + ij * h + off
        a, b, c = A[f], B[f], C[f]
        det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
        ok = det != 0
        with np.errstate(invalid="ignore", divide="ignore"):
            s = ((x[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (x[:, 1] - a[:, 1])) / det
            t = ((b[:, 0] - a[:, 0]) * (x[:, 1] - a[:, 1]) - (x[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
        hit = ok & (s >= 0) & (t >= 0) & (s + t <= 1)
        z = (a[:, 2] + s * (b[:, 2] - a[:, 2]) + t * (c[:, 2] - a[:, 2]))[hit]
        col = (ij[hit, 0] + nx * ij[hit, 1]).astype(float)
        self._zspan = (nz + 2) * h
        self._keys = np.sort(col + (z - lo[2] + h) / self._zspan)
        self._state = None
        if nx * ny * nz <= DENSE_CELLS:
            # per fine cell: 0 near the surface, +1 far outside, −1 far inside (a far cell holds
            # no crossing, so its parity is that of the crossings above / below the whole cell)
            k = np.clip(np.floor((z - lo[2]) / h).astype(np.int64), 0, nz - 1)
            cnt = np.zeros((nz, ny * nx), dtype=np.int32)
            np.add.at(cnt, (k, col.astype(np.int64)), 1)
            before = np.cumsum(cnt, axis=0) - cnt             # crossings below the cell
            ray = before if self.solid == "above" else cnt.sum(axis=0) - before - cnt
            state = np.where(ray % 2 == 1, -1, 1).astype(np.int8).reshape(-1)
            state[self._near] = 0
            self._state = state

    # ------------------------------------------------------------------------------- queries
    def _query(self, p):
        """(d, q, N, exact): signed distance (m,), closest points and normals (m, 3; valid
        where exact) and the bool mask of the exact points."""
        p = np.ascontiguousarray(p, dtype=float)
        m = len(p)
        if self.kernel == "numba":
            d, exact, q, N = trisurface_kernel.query_near(
                p, self._origin, self.cell_m, self._shape, self._state_or_empty, self._near,
                self._offsets, self._cand, self._F, self._S, self._pn, self._reach,
                1e-12 * self.extent_m)
            far = np.flatnonzero(~exact)
            if far.size:
                d[far] = trisurface_kernel.far_bounds(
                    p.take(far, axis=0), self._origin, self.cell_m, self._shape,
                    self._state_or_empty, self._box_lo, self._box_hi, self._hc, self._cshape,
                    self._edt, self._edt_slack, self.exact_band_m, self._zspan, self._keys,
                    self.solid == "above")
            return d, q, N, exact
        ijk = self._cells(p)
        nx, ny, nz = self._shape
        inbox = np.all((ijk >= 0) & (ijk < self._shape), axis=1)
        cid = ijk[:, 0] + nx * (ijk[:, 1] + ny * ijk[:, 2])
        state = None
        if self._state is not None:
            state = np.zeros(m, dtype=np.int8)
            state[inbox] = self._state[cid[inbox]]
            near = inbox & (state == 0)
            pos = np.zeros(m, dtype=np.int64)
            pos[near] = np.searchsorted(self._near, cid[near])
        else:
            pos = np.minimum(np.searchsorted(self._near, cid), len(self._near) - 1)
            near = inbox & (self._near[pos] == cid)
        d = np.empty(m)
        idx = np.flatnonzero(near)
        q, N = np.zeros((m, 3)), np.zeros((m, 3))
        exact = np.zeros(m, dtype=bool)
        if idx.size:
            s, e = self._offsets[pos[idx]], self._offsets[pos[idx] + 1]
            pp = p.take(idx, axis=0)
            fw, wbw, wcw, featw, Fw = self._nearest_numpy(pp, s, e - s)
            qw = Fw[:, 0:3] + wbw[:, None] * Fw[:, 3:6] + wcw[:, None] * Fw[:, 6:9]
            Nw = self._pn[fw, featw]
            r = pp - qw
            dist = np.sqrt(np.einsum("ij,ij->i", r, r))      # from q: no cancellation
            sign = np.where(np.einsum("ij,ij->i", r, Nw) >= 0, 1.0, -1.0)
            # the candidates hold every facet within reach − |p − centre| of p: exact below it
            centre = self._origin + (ijk[idx] + 0.5) * self.cell_m
            ok = dist <= self._reach - np.linalg.norm(p[idx] - centre, axis=1)
            d[idx] = sign * dist
            ex = idx[ok]
            exact[ex] = True
            L = dist[ok]
            q[ex] = qw[ok]
            N[ex] = np.where((L > 1e-12 * self.extent_m)[:, None],
                             r[ok] * (sign[ok] / np.where(L > 0, L, 1.0))[:, None], Nw[ok])
        far = np.flatnonzero(~exact)
        if far.size:
            known = None if state is None else state[far]
            d[far] = self._far(p[far], ijk[far], inbox[far], known)
        return d, q, N, exact

    def _nearest_numpy(self, pp, s, cnt):
        """(facet, wb, wc, feature, packed facet rows) of the nearest candidate per point:
        1. the facet of the nearest centroid gives an upper bound ub of the distance; 2. only
        the facets whose bounding sphere comes within ub are measured exactly."""
        owner = np.repeat(np.arange(len(pp)), cnt)
        f = self._cand[np.repeat(s - np.cumsum(cnt) + cnt, cnt) + np.arange(cnt.sum())]
        Sf = self._S.take(f, axis=0)
        rc = pp.take(owner, axis=0) - Sf[:, :3]
        dc2 = np.einsum("ij,ij->i", rc, rc)
        first = np.cumsum(cnt) - cnt
        near_c = np.flatnonzero(dc2 <= np.minimum.reduceat(dc2, first)[owner])
        oc = owner[near_c]
        near_c = near_c[np.r_[True, oc[1:] != oc[:-1]]]
        ub = np.sqrt(_squared_distances(pp, self._F.take(f[near_c], axis=0))[0])
        lim = ub[owner] + Sf[:, 3]
        keep = np.flatnonzero(dc2 <= lim * lim * (1 + 1e-12))
        owner, f = owner[keep], f[keep]
        F = self._F.take(f, axis=0)
        d2, wb, wc, feat = _squared_distances(pp.take(owner, axis=0), F)
        first = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
        best = np.minimum.reduceat(d2, first)
        win = np.flatnonzero(d2 <= best[owner])
        ow = owner[win]                                   # ascending: keep the first per point
        win = win[np.r_[True, ow[1:] != ow[:-1]]]
        return f[win], wb[win], wc[win], feat[win], F[win]

    def _far(self, p, ijk, inbox, state=None):
        """Lower bounds of |d| off the exact band, with the ray-parity sign (``state``: the
        dense map's sign, 0 where the cell is near and the ray is counted here)."""
        out = np.maximum(np.maximum(self._box_lo - p, p - self._box_hi), 0.0)
        box = np.sqrt(np.einsum("ij,ij->i", out, out))
        cj = np.clip(np.floor((p - self._origin) / self._hc).astype(np.int64), 0, self._cshape - 1)
        edt = self._edt[cj[:, 0], cj[:, 1], cj[:, 2]] - self._edt_slack
        mag = np.maximum(np.maximum(box, edt), self.exact_band_m)
        if state is None:
            state = np.zeros(len(p), dtype=np.int8)
        # the ray parity where the dense map has no sign: near cells, and above or below the
        # grid within its plan (there the column's crossings all lie on one side)
        nx, ny, _ = self._shape
        incol = (ijk[:, 0] >= 0) & (ijk[:, 0] < nx) & (ijk[:, 1] >= 0) & (ijk[:, 1] < ny)
        ray = np.flatnonzero(incol & (state == 0))
        if ray.size:
            frac = np.clip((p[ray, 2] - self._origin[2] + self.cell_m) / self._zspan, 1e-6,
                           1.0 - 1e-6)
            key = (ijk[ray, 0] + nx * ijk[ray, 1]) + frac
            col = np.floor(key)
            below = np.searchsorted(self._keys, key)
            if self.solid == "above":
                count = below - np.searchsorted(self._keys, col)
            else:
                count = np.searchsorted(self._keys, col + 1.0) - below
            state = state.copy()
            state[ray] = np.where(count % 2 == 1, -1, 1)
        return np.where(state < 0, -mag, mag)

    def distance(self, p):
        """(d, n): signed distance [m] (exact within exact_band_m, elsewhere a lower bound of
        |d| with the exact sign) and the outward normal (exact within the band; ±z elsewhere)."""
        d, _, N, exact = self._query(p)
        return d, self._normals(N, exact, d)

    @staticmethod
    def _normals(N, exact, d):
        """N where exact, else ±z by the sign of d (in place)."""
        off = ~exact
        if off.any():
            N[off] = 0.0
            N[off, 2] = np.where(d[off] >= 0, 1.0, -1.0)
        return N

    def closest_point(self, p):
        """Closest points (m, 3) [m] on the surface; NaN off the exact band."""
        _, q, _, exact = self._query(p)
        q[~exact] = np.nan
        return q

    def sdf(self, p):
        return self._query(p)[0]

    def sdf_context(self, p):
        d, _, N, exact = self._query(p)
        return d, (N, exact, d)

    def normal_at(self, context, idx):
        N, exact, d = context
        return self._normals(N.take(idx, axis=0), exact.take(idx), d.take(idx))
