"""The picture frame's kinematics and closed form.

Four rigid arms of length L pinned at the corners, the fabric's yarns along them, the frame
pulled along a diagonal: each arm turns by γ/2 towards the diagonal, so the fabric undergoes
the homogeneous trellis F = [[cos γ/2, sin γ/2], [sin γ/2, cos γ/2]] (yarn lengths kept, yarn
angle 90° − γ). The diagonal grows from √2·L to D = 2L·cos(45° − γ/2); the power balance
F·dD = L²·(dW/dγ)·dγ with the shear torque per area dW/dγ = F_sh·cos γ gives the frame force

    F = 2·F_sh(γ)·L·cos(45° − γ/2)        (Cao et al., Composites Part A 39 (2008)),

and for the law on this trellis (ε⊥ = ln cos γ, the yarns inextensible)
F_sh = −T⊥(ε⊥)·tan γ/|ã0| + G_reg·sin γ (the regularisation ½·G_reg·(cos θ − cos θ0)²).
"""
from __future__ import annotations

import math

import numpy as np

from ... import params as P


def trellis_F(gamma_rad) -> np.ndarray:
    """The frame's deformation gradient at shear γ [rad] (2×2)."""
    a = 0.5 * gamma_rad
    return np.array([[math.cos(a), math.sin(a)], [math.sin(a), math.cos(a)]])


def trellis_dF(gamma_rad) -> np.ndarray:
    """dF/dγ of :func:`trellis_F` (2×2)."""
    a = 0.5 * gamma_rad
    return 0.5 * np.array([[-math.sin(a), math.cos(a)], [math.cos(a), -math.sin(a)]])


def diagonal_growth_m(gamma_rad, side_m):
    """d = 2L·cos(45° − γ/2) − √2·L [m]: how far the frame's pulled corner has moved."""
    return 2.0 * side_m * np.cos(0.25 * math.pi - 0.5 * np.asarray(gamma_rad)) - math.sqrt(2.0) * side_m


def diagonal_rate(gamma_rad, side_m):
    """dD/dγ = L·sin(45° − γ/2) [m/rad]."""
    return side_m * np.sin(0.25 * math.pi - 0.5 * np.asarray(gamma_rad))


def frame_force_N(gamma_rad, shear_force_N_per_m, side_m):
    """F = 2·F_sh·L·cos(45° − γ/2) [N] at shear γ [rad]."""
    return 2.0 * np.asarray(shear_force_N_per_m) * side_m * np.cos(0.25 * math.pi - 0.5 * np.asarray(gamma_rad))


def shear_force_of_frame_force(gamma_rad, force_N, side_m):
    """F_sh [N/m] from the frame's pull F [N] at shear γ [rad] (the inverse of frame_force_N)."""
    return np.asarray(force_N) / (2.0 * side_m * np.cos(0.25 * math.pi - 0.5 * np.asarray(gamma_rad)))


def shear_angle_of_growth(d_m, side_m):
    """Shear γ [rad] of the frame whose diagonal has grown by d [m] (2L·cos(45° − γ/2) = √2·L + d);
    NaN beyond γ = 90°."""
    c = (math.sqrt(2.0) * side_m + np.asarray(d_m, float)) / (2.0 * side_m)
    with np.errstate(invalid="ignore"):
        return np.where(c <= 1.0, 2.0 * (0.25 * math.pi - np.arccos(np.minimum(c, 1.0))), np.nan)


def _perp_force(shear_yarn, eps):
    """T⊥(ε⊥) [N] of a constant, a sharp jamming or a tabulated law (numpy); None otherwise."""
    if isinstance(shear_yarn, P.TabulatedShearLaw):
        return shear_yarn.perp_force(eps)
    if isinstance(shear_yarn, P.JammingLaw):
        if shear_yarn.transition_deg > 0.0:
            return None
        E1, E2, ej = shear_yarn.before_N, shear_yarn.after_N, shear_yarn.jamming_strain
        return np.where(eps < ej, E1 * ej + E2 * (eps - ej), E1 * eps)
    if isinstance(shear_yarn, P.UserShearYarn):
        return None
    return float(shear_yarn) * eps


def closed_form_shear_force(fab: P.FabricParams, gamma_rad):
    """F_sh(γ) [N/m] of the law on the frame's trellis (module docstring); None for a law with
    no numpy form (a smooth jamming switch, a user's UFL function) or with a resin term."""
    g = np.asarray(gamma_rad, dtype=float)
    T = _perp_force(fab.shear_yarn, np.log(np.cos(g)))
    if T is None or fab.resin_modulus_Pa > 0.0:
        return None
    a0 = float(np.linalg.norm(fab.warp0_m))
    return -T * np.tan(g) / a0 + fab.shear_regularisation_N_per_m * np.sin(g)
