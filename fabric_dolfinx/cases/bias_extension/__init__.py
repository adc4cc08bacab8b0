"""Bias extension of the dry preform (paper Section 3, case 3; Figs. 12–14).

A 203.2 × 406.4 mm sheet of Table 1 yarns at ±45° to the pull, E_M = 0, clamped at both ends
(bottom fixed, top pulled along y by d; u_x = 0 on both clamps), sides free. Ẽb follows the
jamming law: 15 N before the jamming yarn angle θ_j = asin(w/s) = asin(5.33/6.40) ≈ 56.4°,
2e4 N after (a tangent rigidity, switched on the fictitious-yarn strain ε⊥ = ln sin θ_j).
Displacement control to 25 % elongation (d/H) with the SNES solver, adaptive steps and an
extrapolating predictor. The dry fabric's tangent is singular in shear at orthogonal yarns, so
a small G_reg (``--shear-regularisation-N-per-m``) gives it a first-order shear stiffness.

Reference (pin-jointed yarns, no slip): centre yarn angle θ = 2·acos((D + d)/(√2·D)), D = H − W;
it reaches 0 at d = (√2 − 1)·D (20.7 % for H = 2W). The model has NO inter-yarn slip: after
jamming, and past that limit, the elongation is taken by yarn strain, which is reported.

Definitions used in every result:

- centre yarn angle: mean yarn angle over the disc of reference radius ``centre_radius_m``
  (20 mm) at the specimen centre, ∫_disc θ dA / ∫_disc dA at the material's quadrature points;
- zones by reference position (the pin-jointed net's zones): I (grips) |y| ≥ |x| + D/2,
  III (centre) |x| + |y| < D/2, II the rest; zones by angle: shear γ = 90° − θ below γ_c/4 (I),
  above 3γ_c/4 (III), between (II), with γ_c the centre shear;
- zone I angle: mean over zone I (by position); zone I deviation: max |θ − 90°| over the
  points of zone I at least two element sizes inside its boundary;
- max yarn strain: max |ε_α|, |ε_γ| (log strains of warp and weft) over all quadrature points
  (it sits at the clamp corners and grows with mesh refinement: a corner singularity);
  ``max_yarn_strain_interior`` leaves out the points within 20 mm of the four clamp corners.
"""
from .. import Scene
from .config import DEFAULT_STOPS, BiasConfig  # noqa: F401
from .measures import kinematic_angle_deg, kinematic_elongation, kinematic_limit  # noqa: F401
from .run import BiasExtension, run  # noqa: F401

SCENES = [Scene("bias-extension", "bias extension of the dry preform: centre yarn angle vs "
                "elongation, jamming, zones", BiasConfig, run, __doc__)]
