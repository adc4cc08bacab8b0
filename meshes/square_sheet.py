"""Square sheet of the paper's shear cases (Section 3, cases 1 and 2), 2D, lower-left corner at the origin.

Parameters (SI):
    side_m    side length [m], default 0.2. Our choice: the paper gives no size (only the 10x10 mesh).
    n         elements per side, default 10 (the paper's 10x10 CPS4R).
    cell      "quadrilateral" (default; transfinite, recombined) or "triangle" (each structured
              quad split in two).
    diagonal  for triangles: "right" (every diagonal from lower-left to upper-right, "/"),
              "left" ("\\") or "alternate" (the lower-left square "/", neighbours alternate).

Physical groups (integer tags, see TAGS): surface "sheet" = 1; edges "left" = 1 (x = 0),
"right" = 2 (x = side), "bottom" = 3 (y = 0), "top" = 4 (y = side).
"""
from __future__ import annotations

import operator

DEFAULTS = {"side_m": 0.2, "n": 10, "cell": "quadrilateral", "diagonal": "right"}
CELL_TAGS = {"sheet": 1}
FACET_TAGS = {"left": 1, "right": 2, "bottom": 3, "top": 4}
TAGS = {**CELL_TAGS, **FACET_TAGS}
GDIM = 2

_CELLS = ("quadrilateral", "triangle")
_DIAGONALS = {"right": "Right", "left": "Left", "alternate": "AlternateLeft"}
_MAX_N = 2000


def validate(**params) -> dict:
    """Complete ``params`` with DEFAULTS and check them; ValueError naming the bad parameter."""
    unknown = set(params) - set(DEFAULTS)
    if unknown:
        raise ValueError(f"square_sheet: unknown parameter(s) {sorted(unknown)}; "
                         f"allowed: {sorted(DEFAULTS)}")
    p = {**DEFAULTS, **params}
    try:
        side = float(p["side_m"])
    except (TypeError, ValueError):
        raise ValueError(f"side_m must be a number in (0, 1e3] m, got {p['side_m']!r}") from None
    if not (0.0 < side <= 1e3):
        raise ValueError(f"side_m must be in (0, 1e3] m, got {p['side_m']!r}")
    try:
        n = -1 if isinstance(p["n"], bool) else operator.index(p["n"])
    except TypeError:
        n = -1
    if not (1 <= n <= _MAX_N):
        raise ValueError(f"n must be an integer in [1, {_MAX_N}], got {p['n']!r}")
    if p["cell"] not in _CELLS:
        raise ValueError(f"cell must be one of {_CELLS}, got {p['cell']!r}")
    if p["diagonal"] not in _DIAGONALS:
        raise ValueError(f"diagonal must be one of {tuple(_DIAGONALS)}, got {p['diagonal']!r}")
    return {"side_m": side, "n": n, "cell": p["cell"], "diagonal": p["diagonal"]}


def build(model, **params) -> dict:
    """Add the sheet's geometry, mesh and physical groups to the gmsh ``model``; returns info."""
    p = validate(**params)
    L, n = p["side_m"], p["n"]
    g = model.geo
    corners = [(0.0, 0.0), (L, 0.0), (L, L), (0.0, L)]      # lower-left first, counter-clockwise
    pts = [g.addPoint(x, y, 0.0) for x, y in corners]
    bottom, right, top, left = (g.addLine(pts[i], pts[(i + 1) % 4]) for i in range(4))
    loop = g.addCurveLoop([bottom, right, top, left])
    surf = g.addPlaneSurface([loop])
    g.synchronize()
    for c in (bottom, right, top, left):
        model.mesh.setTransfiniteCurve(c, n + 1)
    model.mesh.setTransfiniteSurface(surf, _DIAGONALS[p["diagonal"]], pts)
    if p["cell"] == "quadrilateral":
        model.mesh.setRecombine(2, surf)
    model.addPhysicalGroup(2, [surf], CELL_TAGS["sheet"])
    model.setPhysicalName(2, CELL_TAGS["sheet"], "sheet")
    for name, curve in (("left", left), ("right", right), ("bottom", bottom), ("top", top)):
        model.addPhysicalGroup(1, [curve], FACET_TAGS[name])
        model.setPhysicalName(1, FACET_TAGS[name], name)
    model.mesh.generate(2)
    ncells = n * n * (1 if p["cell"] == "quadrilateral" else 2)
    return {"specimen": "square_sheet", "params": p, "gdim": GDIM, "num_cells": ncells,
            "corners": {"lower_left": corners[0], "lower_right": corners[1],
                        "upper_right": corners[2], "upper_left": corners[3]},
            "area_m2": L * L}
