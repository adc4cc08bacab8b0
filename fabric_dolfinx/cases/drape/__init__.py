"""Hemisphere draping (the paper's Section 3, case 4): explicit dynamics of the Table 2 blank
between a dome and a cavity, with the fishnet (kinematic) drape beside it.

Set-up (SI; choices the paper does not state are ours, documented in the config's fields):
- Lower mould: hemisphere R = 97 mm on a flat base (z = 0), fixed, friction 0.2.
- Upper mould: hemispherical cavity R = 100 mm about the dome's centre (3 mm radial clearance,
  the paper's) in a block whose flat face stands ``gap`` = 0.7 mm above the base when closed (the
  fabric's 0.58 mm + 0.12 mm: ours; a uniform 3 mm gap lets the flange wrinkle freely),
  friction 0.5; it starts with its face on the blank (1 mm above it without a holder) and moves
  down by a C¹ ramped stroke, then holds.
- Blank holder (ours, see moulds.py): a rigid ring under the blank beyond 110 mm from the axis,
  pressing it against the upper mould's face with a constant 300 N on the quarter model
  (1.2 kN on the blank; ~19 kPa on the clamped area at the start), friction 0.2, moving with the
  face. Without it nothing pulls the sheet onto the dome: it floats in the clearance and
  wrinkles, and the answer follows the path (docs/drape.md). ``--holder-force 0`` removes it.
- Blank: quarter of 320 × 320 mm (symmetry planes x = 0, y = 0), yarns along the edges, Table 2
  (Ẽa = Ẽg = 90 kN, Ẽb = 10 N, E_M = 0, c = 0.58 mm, spacing 6.25 mm), flat on the apex at the
  start; mid-surface contact offset c/2 from each mould. Areal density 0.8 kg/m² (ours), bending
  rigidity the shell's, Ẽa·c²/(12·s) = 0.404 N·m: what a shell of the law's material carries, as
  the paper's S3R shells do (``--bending dry``: a dry fabric's 2e-4 N·m, which wrinkles into the
  clearance instead of shearing; docs/drape.md). After closing, a 40 ms hold at a damping of
  100/s brings the sheet to rest (dynamic relaxation; K/U ~ 3e-4). ``--yarn-bending B`` adds the
  yarns' in-plane (geodesic) bending (an option the paper's law has not): with 0.1 N·m the
  twice-finer mesh (n = 50) runs to the end without shear locking (docs/drape.md). The law's
  total form by default; ``--form incremental`` stores the yarn vectors and forces at the
  quadrature points, committed by the solver every step (U is then the internal force's work).
- Equator point on the diagonal (defined exactly): the point where the draped diagonal x = y
  crosses the equator circle in plan view (distance R + c/2 from the axis); the acute yarn angle
  there is interpolated linearly between the diagonal edges (each the mean of its two mirror
  cells). Apex: mean of the two cells at the apex. Flange minimum: cells whose current centroid is
  farther than R + c from the axis. Angles reported are acute (≤ 90°).
"""
from .. import Scene
from .config import DrapeConfig
from .run import Drape, run  # noqa: F401

SCENES = [Scene("hemisphere-drape", "Table 2 blank draped on a hemisphere by a cavity mould "
                "(explicit) + fishnet drape", DrapeConfig, run, __doc__)]
