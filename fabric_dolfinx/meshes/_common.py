"""What the specimen modules share: parameters completed with their defaults, a structured
square patch, physical groups by name."""
from __future__ import annotations


def with_defaults(specimen: str, params: dict, defaults: dict) -> dict:
    """``params`` completed with ``defaults``; ValueError naming any parameter not among them."""
    unknown = set(params) - set(defaults)
    if unknown:
        raise ValueError(f"{specimen}: unknown parameter(s) {sorted(unknown)}; "
                         f"allowed: {sorted(defaults)}")
    return {**defaults, **params}


def structured_square(model, L: float, n: int, z: float, arrangement: str):
    """The square [0, L]² at height z [m] as one transfinite surface of n × n squares (split by
    gmsh's ``arrangement``: "Right", "Left", "AlternateLeft"): returns (corners, the four edges
    from the lower-left corner counter-clockwise (y = 0, x = L, y = L, x = 0), the surface)."""
    g = model.geo
    corners = [(0.0, 0.0), (L, 0.0), (L, L), (0.0, L)]      # lower-left first, counter-clockwise
    pts = [g.addPoint(x, y, z) for x, y in corners]
    edges = [g.addLine(pts[i], pts[(i + 1) % 4]) for i in range(4)]
    loop = g.addCurveLoop(edges)
    surf = g.addPlaneSurface([loop])
    g.synchronize()
    for c in edges:
        model.mesh.setTransfiniteCurve(c, n + 1)
    model.mesh.setTransfiniteSurface(surf, arrangement, pts)
    return corners, edges, surf


def physical_groups(model, dim: int, tags: dict, entities: dict):
    """One named physical group of dimension ``dim`` per name of ``entities`` (name -> entity
    tag), with the integer tag ``tags[name]``."""
    for name, entity in entities.items():
        model.addPhysicalGroup(dim, [entity], tags[name])
        model.setPhysicalName(dim, tags[name], name)
