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

from .. import checks
from ._common import physical_groups, structured_square, with_defaults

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
    p = with_defaults("drape_blank", params, DEFAULTS)
    out = {}
    for name, lo, hi in (("side_m", 0.0, 10.0), ("height_m", -10.0, 10.0)):
        out[name] = checks.number(name, p[name], lo, hi, lo_open=True, unit="m")
    n = checks.integer("n", p["n"], 1, _MAX_N)
    out["n"] = n
    return out


def build(model, **params) -> dict:
    """Add the quarter blank's geometry, structured mesh and physical groups to ``model``."""
    p = validate(**params)
    L, n, z = 0.5 * p["side_m"], p["n"], p["height_m"]
    _, (sym_y, edge_x, edge_y, sym_x), surf = structured_square(model, L, n, z, "Right")
    physical_groups(model, 2, CELL_TAGS, {"sheet": surf})
    physical_groups(model, 1, FACET_TAGS, {"sym_x": sym_x, "sym_y": sym_y, "edge_x": edge_x,
                                           "edge_y": edge_y})
    model.mesh.generate(2)
    return {"specimen": "drape_blank", "params": p, "gdim": GDIM, "num_cells": 2 * n * n,
            "quarter_side_m": L, "element_size_m": L / n, "area_m2": L * L}
