"""The closed form the uniaxial stretch is measured against."""
from __future__ import annotations

import math

from ... import params as P


def closed_form_force(p: P.FabricParams, stretch, side_m):
    """Edge force [N] of the homogeneous state F = diag(λ, 1), yarns along x and y: the warp's
    Ẽa·ln λ per yarn over the weft spacing |b̃0|, plus the printed resin's c·(E_M/3)·λ·(λ² − 1)
    per length (Eqs. 28–30, no Poisson coupling)."""
    mu = p.resin_modulus_Pa / 3.0
    return side_m * (p.warp_rigidity_N * math.log(stretch) / abs(p.weft0_m[1])
                     + p.thickness_m * mu * stretch * (stretch ** 2 - 1.0))
