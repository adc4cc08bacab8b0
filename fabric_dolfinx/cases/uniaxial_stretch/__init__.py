"""Homogeneous uniaxial stretch of a square sheet along the warp (the end-to-end check case).

Left edge held in x, lower-left corner held in y, right edge displaced to a stretch ratio λ.
With yarns along x and y and the printed resin law (no Poisson coupling) the exact state is
F = diag(λ, 1): the edge force is L·(Ẽa·ln λ/|b̃0| + c·(E_M/3)·λ·(λ² − 1)) [N].
"""
from .. import Scene
from .config import StretchConfig
from .measures import closed_form_force  # noqa: F401
from .run import run

SCENES = [Scene("uniaxial-stretch", "square sheet stretched along the warp; FE edge force vs the "
                "closed form", StretchConfig, run, __doc__)]
