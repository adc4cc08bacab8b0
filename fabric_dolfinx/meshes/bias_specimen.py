"""Bias-extension specimen (paper Section 3, case 3), 2D, centred at the origin, pulled along y.

The full specimen is [-W/2, W/2] x [-H/2, H/2]; ``quarter=True`` gives [0, W/2] x [0, H/2].
The yarn families run along d± = (±sin θ, cos θ), θ = ``yarn_angle_deg`` measured from the pull.

Parameters (SI):
    width_m         W, across the pull [m], default 0.2032 (paper: 203.2 mm).
    length_m        H, along the pull [m], default 0.4064 (paper: 406.4 mm, H = 2W).
    yarn_angle_deg  θ, yarn angle to the pull [deg] in (0, 90), default 45 (only used by "aligned").
    mesh_kind       "aligned" (default): triangles of the ±θ yarn lattice; every lattice edge (both
                    yarn families, length ~h_m) is an element edge; each rhombus is split by its
                    diagonal across the pull (along x); the rhombi cut by the boundary are halves.
                    "axis-quad": structured quads along x, y, size ~h_m.
                    "axis-tri": the same quads each split in two (``diagonal`` "right" = "/",
                    "left" = "\\", "alternate").
                    "unstructured": gmsh frontal-Delaunay triangles of size h_m.
    h_m             element size [m] (for "aligned": the edge length along the yarns), default
                    0.0064 (our choice: the yarn spacing of Table 1; aligned quarter: 968
                    triangles, near the paper's 900 S3R).
    quarter         False (default) or True.
    diagonal        "right" (default), "left" or "alternate"; for "axis-tri" only.

"aligned" needs lattice counts M, N (even, so that the quarter and the full mesh match) with
W/(2M) : H/(2N) = tan θ; the pair whose edge length is nearest h_m (within ±30 %) and whose edges
are within 0.05° of θ is taken (exact for θ = 45° and H = 2W). info["mesh_yarn_angle_deg"] gives
the edge angle actually meshed.

Physical groups (integer tags, see TAGS): surface "specimen" = 1; edges "bottom_clamp" = 1
(y = -H/2, full only), "top_clamp" = 2 (y = H/2), "left" = 3 (x = -W/2, full only),
"right" = 4 (x = W/2), "sym_x" = 5 (x = 0, quarter only), "sym_y" = 6 (y = 0, quarter only).
"""
from __future__ import annotations

import math

import numpy as np

from .. import checks
from ._common import physical_groups, with_defaults

DEFAULTS = {"width_m": 0.2032, "length_m": 0.4064, "yarn_angle_deg": 45.0,
            "mesh_kind": "aligned", "h_m": 0.0064, "quarter": False, "diagonal": "right"}
CELL_TAGS = {"specimen": 1}
FACET_TAGS = {"bottom_clamp": 1, "top_clamp": 2, "left": 3, "right": 4, "sym_x": 5, "sym_y": 6}
TAGS = {**CELL_TAGS, **FACET_TAGS}
GDIM = 2

MESH_KINDS = ("aligned", "axis-quad", "axis-tri", "unstructured")
_DIAGONALS = {"right": "Right", "left": "Left", "alternate": "AlternateLeft"}
ANGLE_TOL_DEG = 0.05
_MAX_CELLS = 2_000_000


def _number(p, name, lo, hi, lo_open=True):
    return checks.number(name, p[name], lo, hi, lo_open=lo_open, hi_open=True)


def _lattice(W, H, theta, h):
    """Even lattice counts (M, N) over the half-width/half-length and the meshed edge angle."""
    s, c = math.sin(theta), math.cos(theta)
    best = None
    m0 = W / (2.0 * h * s)
    for M in range(2, max(4, int(2 * m0) + 4), 2):
        for N in (2 * math.floor(H * s * M / (W * c) / 2), 2 * math.ceil(H * s * M / (W * c) / 2)):
            if N < 2:
                continue
            hx, hy = W / (2 * M), H / (2 * N)
            edge = math.hypot(hx, hy)
            ang = math.atan2(hx, hy)
            if abs(ang - theta) > math.radians(ANGLE_TOL_DEG) or abs(edge / h - 1) > 0.3:
                continue
            key = (abs(edge / h - 1) + abs(ang - theta), M)
            if best is None or key < best[0]:
                best = (key, M, N, ang, edge)
    return best


def validate(**params) -> dict:
    """Complete ``params`` with DEFAULTS and check them; ValueError naming the bad parameter."""
    p = with_defaults("bias_specimen", params, DEFAULTS)
    W = _number(p, "width_m", 0.0, 1e3)
    H = _number(p, "length_m", 0.0, 1e3)
    th = _number(p, "yarn_angle_deg", 0.0, 90.0)
    h = _number(p, "h_m", 0.0, 1e3)
    checks.choice("mesh_kind", p["mesh_kind"], MESH_KINDS)
    checks.boolean("quarter", p["quarter"])
    checks.choice("diagonal", p["diagonal"], tuple(_DIAGONALS))
    if h > 0.5 * min(W, H):
        raise ValueError(f"h_m must be in (0, {0.5 * min(W, H)}] m (half the smaller side), got {h!r}")
    if W * H / h ** 2 > _MAX_CELLS:
        raise ValueError(f"h_m too small: about {W * H / h ** 2:.3g} cells, allowed up to "
                         f"{_MAX_CELLS}; h_m must be >= {math.sqrt(W * H / _MAX_CELLS):.3g} m")
    out = {"width_m": W, "length_m": H, "yarn_angle_deg": th, "mesh_kind": p["mesh_kind"],
           "h_m": h, "quarter": bool(p["quarter"]), "diagonal": p["diagonal"]}
    if out["mesh_kind"] == "aligned" and _lattice(W, H, math.radians(th), h) is None:
        raise ValueError(
            f"mesh_kind 'aligned': no yarn lattice fits the {W} x {H} m rectangle with edges within "
            f"{ANGLE_TOL_DEG} deg of yarn_angle_deg={th} and edge length within 30 % of h_m={h}; "
            "change h_m, yarn_angle_deg or the specimen size")
    return out


def _box(p):
    W, H = p["width_m"], p["length_m"]
    if p["quarter"]:
        return 0.0, W / 2, 0.0, H / 2
    return -W / 2, W / 2, -H / 2, H / 2


def _edge_names(p):
    """Names of the edges bottom, right, top, left of the meshed box."""
    if p["quarter"]:
        return ("sym_y", "right", "top_clamp", "sym_x")
    return ("bottom_clamp", "right", "top_clamp", "left")


def _build_geo(model, p):
    import gmsh
    x0, x1, y0, y1 = _box(p)
    h = p["h_m"]
    g = model.geo
    pts = [g.addPoint(x, y, 0.0, h) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
    curves = [g.addLine(pts[i], pts[(i + 1) % 4]) for i in range(4)]   # bottom, right, top, left
    surf = g.addPlaneSurface([g.addCurveLoop(curves)])
    g.synchronize()
    if p["mesh_kind"] == "unstructured":
        gmsh.option.setNumber("Mesh.MeshSizeMin", 0.5 * h)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        model.mesh.setAlgorithm(2, surf, 6)      # frontal-Delaunay
    else:
        nx = max(1, round((x1 - x0) / h))
        ny = max(1, round((y1 - y0) / h))
        for c, n in zip(curves, (nx, ny, nx, ny)):
            model.mesh.setTransfiniteCurve(c, n + 1)
        model.mesh.setTransfiniteSurface(surf, _DIAGONALS[p["diagonal"]], pts)
        if p["mesh_kind"] == "axis-quad":
            model.mesh.setRecombine(2, surf)
    physical_groups(model, 2, CELL_TAGS, {"specimen": surf})
    physical_groups(model, 1, FACET_TAGS, dict(zip(_edge_names(p), curves)))
    model.mesh.generate(2)
    return surf, {}


def _build_aligned(model, p):
    """Yarn-lattice triangles written into discrete gmsh entities (nodes and elements by hand)."""
    W, H = p["width_m"], p["length_m"]
    _, M, N, ang, edge = _lattice(W, H, math.radians(p["yarn_angle_deg"]), p["h_m"])
    hx, hy = W / (2 * M), H / (2 * N)
    # lattice index box (I, J): node (I, J) at (I hx, J hy) exists iff I + J is even
    I0, I1, J0, J1 = (0, M, 0, N) if p["quarter"] else (-M, M, -N, N)
    I, J = np.meshgrid(np.arange(I0, I1 + 1), np.arange(J0, J1 + 1), indexing="ij")
    I, J = I.ravel(), J.ravel()
    is_node = (I + J) % 2 == 0
    nid = np.zeros((I1 - I0 + 1, J1 - J0 + 1), dtype=np.int64)
    nid[I[is_node] - I0, J[is_node] - J0] = np.arange(1, is_node.sum() + 1)

    def node(i, j):
        return nid[i - I0, j - J0]

    ci, cj = I[~is_node], J[~is_node]                       # rhombus centres
    tris = []
    inner = (ci > I0) & (ci < I1)
    up = inner & (cj < J1)                                  # upper half (I-1,J),(I+1,J),(I,J+1)
    tris.append(np.stack([node(ci[up] - 1, cj[up]), node(ci[up] + 1, cj[up]),
                          node(ci[up], cj[up] + 1)], axis=1))
    lo = inner & (cj > J0)                                  # lower half (I-1,J),(I,J-1),(I+1,J)
    tris.append(np.stack([node(ci[lo] - 1, cj[lo]), node(ci[lo], cj[lo] - 1),
                          node(ci[lo] + 1, cj[lo])], axis=1))
    lf = ci == I0                                           # cut by the left edge
    tris.append(np.stack([node(ci[lf], cj[lf] - 1), node(ci[lf] + 1, cj[lf]),
                          node(ci[lf], cj[lf] + 1)], axis=1))
    rt = ci == I1                                           # cut by the right edge
    tris.append(np.stack([node(ci[rt], cj[rt] - 1), node(ci[rt], cj[rt] + 1),
                          node(ci[rt] - 1, cj[rt])], axis=1))
    tris = np.concatenate(tris)

    xy = np.stack([I[is_node] * hx, J[is_node] * hy, np.zeros(is_node.sum())], axis=1)
    # boundary edges (consecutive nodes along each side), in the order bottom, right, top, left
    sides = []
    for fixed, val in (("J", J0), ("I", I1), ("J", J1), ("I", I0)):
        if fixed == "J":
            ii = np.arange(I0, I1 + 1)
            ii = ii[(ii + val) % 2 == 0]
            ids = node(ii, np.full_like(ii, val))
        else:
            jj = np.arange(J0, J1 + 1)
            jj = jj[(jj + val) % 2 == 0]
            ids = node(np.full_like(jj, val), jj)
        sides.append(np.stack([ids[:-1], ids[1:]], axis=1))

    corner_ids = [int(node(i, j)) for i, j in ((I0, J0), (I1, J0), (I1, J1), (I0, J1))]
    pts = [model.addDiscreteEntity(0) for _ in range(4)]
    curves = [model.addDiscreteEntity(1, -1, [pts[k], pts[(k + 1) % 4]]) for k in range(4)]
    surf = model.addDiscreteEntity(2, -1, curves)
    model.mesh.addNodes(2, surf, np.arange(1, len(xy) + 1), xy.ravel())
    tag = 1
    model.mesh.addElementsByType(surf, 2, np.arange(tag, tag + len(tris)), tris.ravel())
    tag += len(tris)
    for c, e in zip(curves, sides):
        model.mesh.addElementsByType(c, 1, np.arange(tag, tag + len(e)), e.ravel())
        tag += len(e)
    for pt, nd in zip(pts, corner_ids):
        model.mesh.addElementsByType(pt, 15, [tag], [nd])
        tag += 1
    physical_groups(model, 2, CELL_TAGS, {"specimen": surf})
    physical_groups(model, 1, FACET_TAGS, dict(zip(_edge_names(p), curves)))
    return surf, {"lattice_MN": (M, N), "mesh_yarn_angle_deg": math.degrees(ang),
                  "mesh_edge_m": edge, "yarn_directions": [(math.sin(ang), math.cos(ang)),
                                                           (-math.sin(ang), math.cos(ang))]}


def build(model, **params) -> dict:
    """Add the specimen's geometry, mesh and physical groups to the gmsh ``model``; returns info."""
    p = validate(**params)
    if p["mesh_kind"] == "aligned":
        surf, extra = _build_aligned(model, p)
    else:
        surf, extra = _build_geo(model, p)
    _, etags, _ = model.mesh.getElements(2, surf)
    x0, x1, y0, y1 = _box(p)
    return {"specimen": "bias_specimen", "params": p, "gdim": GDIM,
            "num_cells": int(sum(len(t) for t in etags)),
            "box": {"x": (x0, x1), "y": (y0, y1)}, "area_m2": (x1 - x0) * (y1 - y0),
            "edges": {n: FACET_TAGS[n] for n in _edge_names(p)}, **extra}
