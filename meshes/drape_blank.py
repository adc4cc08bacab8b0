"""Quarter of the hemisphere-drape blank (the paper's case 4): a surface mesh in 3D.

The full blank is 320 × 320 mm with yarns along its edges, centred on the dome's apex; by the two
symmetry planes x = 0 and y = 0 only the quarter [0, L] × [0, L] (L = side/2) is meshed, lying flat
at height ``height_m`` (the fabric's mid-surface resting on the apex). Structured n × n grid, each
square split along "/" (lower-left to upper-right) into two triangles, so element edges run along
both yarn families and along the blank's diagonal x = y (default n = 25: 1250 triangles, as the
paper's 1250 S3R shells).

Parameters (SI):
    side_m    full blank side [m], default 0.32.
    n         squares per quarter side, default 25.
    height_m  z of the flat blank [m], default 0.09729 (dome radius 97 mm + half of 0.58 mm).

Physical groups: surface "sheet" = 1; edges "sym_x" = 1 (x = 0, symmetry), "sym_y" = 2 (y = 0,
symmetry), "edge_x" = 3 (x = L, free), "edge_y" = 4 (y = L, free).
"""
from __future__ import annotations

import math
import operator

DEFAULTS = {"side_m": 0.32, "n": 25, "height_m": 0.097 + 0.29e-3}
CELL_TAGS = {"sheet": 1}
FACET_TAGS = {"sym_x": 1, "sym_y": 2, "edge_x": 3, "edge_y": 4}
TAGS = {**CELL_TAGS, **FACET_TAGS}
GDIM = 3
#: interior-facet integrals (bending) need facets shared between ranks ghosted
GHOST_MODE = "shared_facet"
_MAX_N = 1000


def validate(**params) -> dict:
    """Complete ``params`` with DEFAULTS and check them; ValueError naming the bad parameter."""
    unknown = set(params) - set(DEFAULTS)
    if unknown:
        raise ValueError(f"drape_blank: unknown parameter(s) {sorted(unknown)}; allowed: {sorted(DEFAULTS)}")
    p = {**DEFAULTS, **params}
    out = {}
    for name, lo, hi in (("side_m", 0.0, 10.0), ("height_m", -10.0, 10.0)):
        try:
            v = float(p[name])
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number in ({lo}, {hi}] m, got {p[name]!r}") from None
        if not (math.isfinite(v) and lo < v <= hi):
            raise ValueError(f"{name} must be in ({lo}, {hi}] m, got {p[name]!r}")
        out[name] = v
    try:
        n = -1 if isinstance(p["n"], bool) else operator.index(p["n"])
    except TypeError:
        n = -1
    if not (1 <= n <= _MAX_N):
        raise ValueError(f"n must be an integer in [1, {_MAX_N}], got {p['n']!r}")
    out["n"] = n
    return out


def build(model, **params) -> dict:
    """Add the quarter blank's geometry, structured mesh and physical groups to ``model``."""
    p = validate(**params)
    L, n, z = 0.5 * p["side_m"], p["n"], p["height_m"]
    g = model.geo
    corners = [(0.0, 0.0), (L, 0.0), (L, L), (0.0, L)]
    pts = [g.addPoint(x, y, z) for x, y in corners]
    sym_y, edge_x, edge_y, sym_x = (g.addLine(pts[i], pts[(i + 1) % 4]) for i in range(4))
    loop = g.addCurveLoop([sym_y, edge_x, edge_y, sym_x])
    surf = g.addPlaneSurface([loop])
    g.synchronize()
    for c in (sym_y, edge_x, edge_y, sym_x):
        model.mesh.setTransfiniteCurve(c, n + 1)
    model.mesh.setTransfiniteSurface(surf, "Right", pts)
    model.addPhysicalGroup(2, [surf], CELL_TAGS["sheet"])
    model.setPhysicalName(2, CELL_TAGS["sheet"], "sheet")
    for name, curve in (("sym_x", sym_x), ("sym_y", sym_y), ("edge_x", edge_x), ("edge_y", edge_y)):
        model.addPhysicalGroup(1, [curve], FACET_TAGS[name])
        model.setPhysicalName(1, FACET_TAGS[name], name)
    model.mesh.generate(2)
    return {"specimen": "drape_blank", "params": p, "gdim": GDIM, "num_cells": 2 * n * n,
            "quarter_side_m": L, "element_size_m": L / n, "area_m2": L * L}
