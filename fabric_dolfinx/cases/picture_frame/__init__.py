"""The picture-frame test: a square of fabric clamped in a frame of four rigid arms pinned at
the corners, yarns along the arms, pulled along its diagonal (the benchmark's shear test, Cao et
al., Composites Part A 39 (2008)). The frame imposes a homogeneous trellis, so the FE force is
checked against the closed form F = 2·F_sh(γ)·L·cos(45° − γ/2), with the law's own normalised
shear force F_sh; ``--shear-law FILE`` runs a law fitted by ``fabric-dolfinx fit``.
"""
from .. import Scene
from .config import FrameConfig
from .run import run

SCENES = [Scene("picture-frame", "fabric sheared in a picture frame: frame force vs shear "
                "angle, FE and closed form", FrameConfig, run, __doc__)]
