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

from .. import checks
from ._common import physical_groups, structured_square, with_defaults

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
    p = with_defaults("square_sheet", params, DEFAULTS)
    side = checks.number("side_m", p["side_m"], 0.0, 1e3, lo_open=True, unit="m")
    n = checks.integer("n", p["n"], 1, _MAX_N)
    checks.choice("cell", p["cell"], _CELLS)
    checks.choice("diagonal", p["diagonal"], tuple(_DIAGONALS))
    return {"side_m": side, "n": n, "cell": p["cell"], "diagonal": p["diagonal"]}


def build(model, **params) -> dict:
    """Add the sheet's geometry, mesh and physical groups to the gmsh ``model``; returns info."""
    p = validate(**params)
    L, n = p["side_m"], p["n"]
    corners, (bottom, right, top, left), surf = structured_square(model, L, n, 0.0,
                                                                   _DIAGONALS[p["diagonal"]])
    if p["cell"] == "quadrilateral":
        model.mesh.setRecombine(2, surf)
    physical_groups(model, 2, CELL_TAGS, {"sheet": surf})
    physical_groups(model, 1, FACET_TAGS, {"left": left, "right": right, "bottom": bottom,
                                           "top": top})
    model.mesh.generate(2)
    ncells = n * n * (1 if p["cell"] == "quadrilateral" else 2)
    return {"specimen": "square_sheet", "params": p, "gdim": GDIM, "num_cells": ncells,
            "corners": {"lower_left": corners[0], "lower_right": corners[1],
                        "upper_right": corners[2], "upper_left": corners[3]},
            "area_m2": L * L}
