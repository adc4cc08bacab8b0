"""Simple shear of a square sheet (Yu et al. 2002, Section 3 case 1, Figs. 5–6).

Supports (the paper's): left edge held in x and free in y, lower-left corner fixed. Load: a
uniform shear traction p [N/m, per reference length] along +y on the right edge (dead load),
force-controlled as in the paper, or displacement-controlled through the work-conjugate
displacement Δ = (1/L)·∫_right u_y ds (the mean lift of the right edge, see cases/shear/run.py).

With inextensible yarns the sheet is a trellis of the horizontal (warp) yarns: the weft stays
vertical, the warp turns by φ, the yarn angle is θ = 90° − φ, the sheet a parallelogram, and the
energy balance gives p(θ) = (Ẽb/|ã0|)·|ln sin θ|·cot θ + c·(E_M/3)·cos θ (printed resin).
The orthotropic reference (E11 = E22 = 19 GPa, ν = 0.1, G = 0.01 MPa, axes turned by R) instead
changes the length of the left edge.
"""
from __future__ import annotations

from ... import params as P
from ...bcs import facet_dofs, fix_component, point_dofs
from .. import Scene
from .config import ShearConfig
from .run import ShearGeometry, run as _run

NAME = "simple-shear"
SUMMARY = "square sheet sheared on its right edge (Figs. 5–6): non-orthogonal vs orthotropic"


def _supports(run):
    V, sheet = run.V, run.sheet
    left, _ = fix_component(V, facet_dofs(V, sheet.facet_tags, sheet.tags["left"], 0), 0)
    corner, _ = fix_component(V, point_dofs(V, (0.0, 0.0), 1), 1)
    return [left, corner]


GEOMETRY = ShearGeometry(
    name=NAME, tractions={"right": (0.0, 1.0)}, kappa=1.0, m=1, rotation_deg=0.0,
    supports=_supports, orthotropic=lambda c: P.orthotropic_simple_shear(thickness_m=c),
    description="left edge u_x = 0 (free in y), lower-left corner fixed; traction p·e_y on the "
                "right edge; Δ = mean u_y of the right edge")


def run(cfg: ShearConfig, out, log) -> dict:
    """The scene's run (:func:`fabric_dolfinx.cases.shear.run.run` on :data:`GEOMETRY`)."""
    return _run(GEOMETRY, cfg, out, log)


SCENE = Scene(NAME, SUMMARY, ShearConfig, run, __doc__)
