"""In-plane shear of a square sheet (Yu et al. 2002, Section 3 cases 1–2, Figs. 5–11).

Two scenes on the same sheet, law and load path: ``simple-shear`` (:mod:`.simple`, the right
edge sheared, Figs. 5–6) and ``pure-shear`` (:mod:`.pure`, shear tractions on all four sides,
Figs. 8–11), each the non-orthogonal law of Yu et al. against the paper's orthotropic reference.
A scene is a :class:`~.run.ShearGeometry` (supports, traction pattern, trellis kinematics) run by
:func:`.run.run`; the settings are :class:`~.config.ShearConfig`; the trellis closed forms and the
observables are in :mod:`.measures`, the charts in :mod:`.plots` (the speed/accuracy grid is
``fabric_dolfinx.study.grids.SHEAR``). See docs/shear.md.
"""
from . import pure, simple
from .config import ShearConfig  # noqa: F401
from .measures import trellis_angle_of_load, trellis_energy_slope, trellis_load  # noqa: F401
from .run import ShearGeometry, ShearRun  # noqa: F401

SCENES = [simple.SCENE, pure.SCENE]
