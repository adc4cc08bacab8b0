"""Pure shear of a square sheet (Yu et al. 2002, Section 3 case 2, Figs. 8–11).

Load (the paper's): shear tractions p [N/m, per reference length, dead] on all four sides,
+y on the right, +x on the top, −y on the left, −x on the bottom; force- or
displacement-controlled (conjugate displacement Δ = ∫ t̂·u ds / (2L), see cases/shear/run.py).

Supports. The paper fixes the lower-left node only; the loads are self-equilibrated, so a rigid
rotation about that node stays free (at the undeformed state the dead loads do no work on it at
all), which an implicit solve cannot have. We also hold the upper-right corner on the diagonal
through the fixed node: u·(−1, 1)/√2 = 0 there. The symmetric pure-shear state (F symmetric,
the trellis F = [[cos φ, sin φ], [sin φ, cos φ]]) keeps that diagonal in place, so the
constraint removes the rotation without loading the sheet; its reaction (in results.json,
``constraint_reaction_N``) is zero up to the warp/weft asymmetry of Table 1 (Ẽa ≠ Ẽg). To make
it a plain Dirichlet condition the problem is solved in a frame turned by −45° (diagonal along x);
all outputs are turned back to the paper frame.

With inextensible yarns both families turn by φ towards each other (θ = 90° − 2φ), the four edge
tractions do the work 2·p·L²·sin φ and the energy balance gives
p(θ) = [(Ẽb/|ã0|)·|ln sin θ|·cos θ + c·(E_M/3)·sin θ·cos θ] / cos φ (tests/test_shear.py derives it
independently).
Orthotropic reference: E11 = 19 GPa, E22 = 79 MPa, ν = 0.1, G = 0.01 MPa — the boundary elongates.
"""
from __future__ import annotations

from ... import params as P
from ...bcs import fix_component, point_dofs
from .. import Scene
from .config import ShearConfig
from .measures import rotation
from .run import ShearGeometry, run as _run

NAME = "pure-shear"
SUMMARY = "square sheet with shear forces on all four sides (Figs. 8–11): non-orthogonal vs orthotropic"
ROTATION_DEG = -45.0


def _supports(run):
    V, L = run.V, run.L
    corner = [fix_component(V, point_dofs(V, (0.0, 0.0), c), c)[0] for c in (0, 1)]
    ur = rotation(ROTATION_DEG) @ (L, L)                  # = (L√2, 0) in the solve frame
    dofs = point_dofs(V, ur, 1)
    run._constraint_dofs = dofs
    diag, _ = fix_component(V, dofs, 1)
    return corner + [diag]


GEOMETRY = ShearGeometry(
    name=NAME,
    tractions={"right": (0.0, 1.0), "top": (1.0, 0.0), "left": (0.0, -1.0), "bottom": (-1.0, 0.0)},
    kappa=2.0, m=2, rotation_deg=ROTATION_DEG,
    supports=_supports, orthotropic=lambda c: P.orthotropic_pure_shear(thickness_m=c),
    description="lower-left node fixed; upper-right node held on the diagonal through it "
                "(removes the rigid rotation, workless for the symmetric state); tangential "
                "traction p on all four edges; Δ = ∫ t̂·u ds / (2L)")


def run(cfg: ShearConfig, out, log) -> dict:
    """The scene's run (:func:`fabric_dolfinx.cases.shear.run.run` on :data:`GEOMETRY`)."""
    return _run(GEOMETRY, cfg, out, log)


SCENE = Scene(NAME, SUMMARY, ShearConfig, run, __doc__)
