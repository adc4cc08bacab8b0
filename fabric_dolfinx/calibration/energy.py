"""The benchmark's energy method: pin-jointed zones of the bias extension (Harrison et al. 2004;
Cao et al., Composites Part A 39 (2008) 1037–1053) and the picture frame's trellis.

Bias extension of a W × H specimen (yarns at ±45°, D = H − W, clamp displacement d), inextensible
yarns pinned at their crossings, no slip. A yarn through a point ends on a clamp or on a free
edge; by how many of the two yarns through it end on a clamp the specimen falls into

- zone C (both yarns end on the same clamp: rigid, γ = 0), two triangles, area W²/2;
- zone A (no yarn on a clamp: pure shear γ), |x| + |y| < D/2 within the strip |x| <= W/2:
  area A_A = D²/2 if D <= W, else W·D − W²/2 = W·(2H − 3W)/2;
- zone B (one yarn on a clamp: shear γ/2), the rest: A_B = W·H − W²/2 − A_A (= W² for H >= 2W).

The centre's diagonal is D·√2·cos(θ/2), θ = 90° − γ its yarn angle, so D + d = √2·D·cos(45° − γ/2)
= D·(cos γ/2 + sin γ/2), i.e. γ(d) = 90° − 2·acos((D + d)/(√2·D)) and
dd/dγ = D·(cos γ/2 − sin γ/2)/2. With the torque per area M(γ) = F_sh(γ)·cos γ (the normalised
shear force F_sh [N/m], see :class:`fabric_dolfinx.params.TabulatedShearLaw`) the power balance
F·ḋ = A_A·M(γ)·γ̇ + A_B·M(γ/2)·γ̇/2 gives the forward prediction

    F(d) = [A_A·F_sh(γ)·cos γ + ½·A_B·F_sh(γ/2)·cos(γ/2)] / (½·D·(cos γ/2 − sin γ/2)),

and its inverse, for H >= 2W (A_A = W(2H − 3W)/2, A_B = W²) the benchmark's recursion

    F_sh(γ) = [(H/W − 1)·F·(cos γ/2 − sin γ/2) − W·F_sh(γ/2)·cos(γ/2)] / ((2H − 3W)·cos γ).

Picture frame of side L (pinned corners, pulled along a diagonal): the diagonal is
2L·cos(45° − γ/2), so ḋ = L·sin(45° − γ/2)·γ̇ and F·ḋ = L²·M(γ)·γ̇ give
F = 2·F_sh·L·cos(45° − γ/2) (2 sin x cos x = sin 2x = cos γ).

Units: SI (m, N, N/m, rad) unless a name says otherwise.
"""
from __future__ import annotations

import math

import numpy as np

from .. import checks
from ..cases.picture_frame import measures as frame


def check_specimen(width_m, length_m):
    """W, H [m] of a bias-extension specimen: positive, H > W."""
    W = checks.number("width_m", width_m, 0.0, 1e3, lo_open=True, hi_open=True, unit="m")
    checks.number("length_m", length_m, W, 1e3, lo_open=True, hi_open=True, unit="m")
    return W, float(length_m)


def zone_areas(width_m, length_m) -> tuple:
    """(A_A, A_B, A_C) [m²]: the pin-jointed zones of full shear, half shear and none."""
    W, H = check_specimen(width_m, length_m)
    D = H - W
    a = 0.5 * D * D if D <= W else W * D - 0.5 * W * W
    c = 0.5 * W * W
    return a, W * H - c - a, c


def shear_angle(d_m, width_m, length_m) -> np.ndarray:
    """Centre shear angle γ [rad] of the pin-jointed specimen at clamp displacement d [m];
    NaN past the kinematic limit (γ = 90°)."""
    W, H = check_specimen(width_m, length_m)
    D = H - W
    c = (D + np.asarray(d_m, dtype=float)) / (math.sqrt(2.0) * D)
    with np.errstate(invalid="ignore"):
        return np.where(c <= 1.0, 0.5 * math.pi - 2.0 * np.arccos(np.minimum(c, 1.0)), np.nan)


def displacement(gamma_rad, width_m, length_m) -> np.ndarray:
    """Clamp displacement d [m] at which the centre reaches shear γ [rad]."""
    W, H = check_specimen(width_m, length_m)
    g = np.asarray(gamma_rad, dtype=float)
    return (H - W) * (np.cos(g / 2) + np.sin(g / 2) - 1.0)


def kinematic_limit_m(width_m, length_m) -> float:
    """Displacement [m] at which the pin-jointed centre reaches γ = 90°: (√2 − 1)·(H − W)."""
    W, H = check_specimen(width_m, length_m)
    return (math.sqrt(2.0) - 1.0) * (H - W)


def bias_force(d_m, shear_force, width_m, length_m) -> np.ndarray:
    """Forward prediction F(d) [N] from ``shear_force(γ [rad]) -> F_sh [N/m]`` (vectorised)."""
    W, H = check_specimen(width_m, length_m)
    aa, ab, _ = zone_areas(W, H)
    g = shear_angle(d_m, W, H)
    num = aa * shear_force(g) * np.cos(g) + 0.5 * ab * shear_force(g / 2) * np.cos(g / 2)
    return num / (0.5 * (H - W) * (np.cos(g / 2) - np.sin(g / 2)))


def shear_force_from_bias(d_m, force_N, width_m, length_m, tol=1e-13, max_it=500):
    """The recursion's inverse: (γ [rad], F_sh [N/m]) at the measured points.

    F_sh(γ/2) is interpolated in the current estimate (linearly to F_sh(0) = 0 below the first
    point) and the relation iterated to a fixed point (a contraction: the zone B term is less than
    half the zone A term), all points at once."""
    W, H = check_specimen(width_m, length_m)
    aa, ab, _ = zone_areas(W, H)
    g = shear_angle(d_m, W, H)
    if np.any(~np.isfinite(g)):
        raise ValueError("shear_force_from_bias: displacements past the kinematic limit "
                         f"{1000 * kinematic_limit_m(W, H):.1f} mm")
    power = np.asarray(force_N, float) * 0.5 * (H - W) * (np.cos(g / 2) - np.sin(g / 2))
    gg, ff = np.concatenate([[0.0], g]), None
    fsh = power / (aa * np.cos(g))
    for _ in range(max_it):
        ff = np.concatenate([[0.0], fsh])
        half = np.interp(g / 2, gg, ff)
        new = (power - 0.5 * ab * half * np.cos(g / 2)) / (aa * np.cos(g))
        if np.max(np.abs(new - fsh)) <= tol * max(np.max(np.abs(new)), 1e-300):
            return g, new
        fsh = new
    return g, fsh


# the picture frame's closed forms live with its case; the fit reads them from there
picture_frame_force = frame.frame_force_N
picture_frame_shear_force = frame.shear_force_of_frame_force
picture_frame_angle = frame.shear_angle_of_growth
