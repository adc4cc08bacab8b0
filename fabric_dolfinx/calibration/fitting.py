"""The fitted law: its knots, the fabric it belongs to, the least squares and the uncertainty.

The unknowns are the knot values of F_sh [N/m] at fixed shear angles γ_k, written through the
torque per area M = F_sh·cos γ as M_0 = exp(p_0), M_k = M_(k−1) + exp(p_k), F_k = M_k/cos γ_k:
every parameter vector gives a positive, increasing table (the TabulatedShearLaw's requirement)
whose trellis energy is convex at the knots (dW/dγ = M increasing). A softening M (the measured
curve's plateau near 10° of shear read literally) makes the FE trellis unstable. The residuals are relative, F_model/F_measured − 1,
at the measured points in the fit's displacement range.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from .. import params as P
from . import energy

#: the benchmark's plain weave (Cao et al. 2008, Table 1): 1.91–1.95 yarns/cm, so a spacing of
#: 1/(1.93 /cm) = 5.18 mm; 1.2 mm thick; 743 g/m²; locking seen near 45° of shear
CAO2008_SPACING_M = 0.01 / 1.93
CAO2008_THICKNESS_M = 1.2e-3
CAO2008_AREAL_DENSITY_KG_PER_M2 = 0.743
#: yarn tensile rigidity Ẽa = Ẽg [N], not given by the benchmark: 743 g/m² over 2 × 193 yarns/m
#: is 1.93 g/m per yarn; as E-glass (2560 kg/m³, 72 GPa) 7.5e-7 m² and E·A = 54 kN, less for
#: the PP share: we take 3e4 N. The bias extension's yarn strains are < 1e-4 before locking, so
#: it does not matter (10× moves the FE force by 0.5 % at most, 0.1 % RMS: tests/test_calibration.py).
CAO2008_YARN_RIGIDITY_N = 3.0e4
#: first knot [deg]; below it the law is the C¹ ramp of TabulatedShearLaw
FIRST_KNOT_DEG = 2.0
NUM_KNOTS = 12
#: digitising noise of the benchmark curve: ±0.1 N, ±0.5 mm
NOISE_FORCE_N = 0.1
NOISE_DISPLACEMENT_MM = 0.5


def cao2008_fabric(law, yarn_rigidity_N=CAO2008_YARN_RIGIDITY_N) -> P.FabricParams:
    """The benchmark's fabric with shear law ``law`` (G_reg = 0: the law carries all the shear)."""
    s = law.warp_spacing_m
    return P.FabricParams(warp_rigidity_N=yarn_rigidity_N, weft_rigidity_N=yarn_rigidity_N,
                          shear_yarn=law, thickness_m=CAO2008_THICKNESS_M,
                          warp0_m=(s, 0.0), weft0_m=(0.0, s),
                          areal_density_kg_per_m2=CAO2008_AREAL_DENSITY_KG_PER_M2,
                          shear_regularisation_N_per_m=0.0, name="cao2008-plain-weave")


def knot_angles_deg(gamma_max_deg, n=NUM_KNOTS, first=FIRST_KNOT_DEG) -> np.ndarray:
    """n knots from ``first`` to γ_max, denser at small shear (uniform in √γ)."""
    return gamma_max_deg * np.linspace(math.sqrt(first / gamma_max_deg), 1.0, n) ** 2


#: smallest torque slope dM/dγ between knots, as a fraction of the table's mean slope
#: M_last/γ_last: keeps the FE trellis stiff enough for Newton (a flat M is a neutral
#: equilibrium)
MIN_SLOPE_FRACTION = 0.1


def values_of(p, knots_deg, scale) -> np.ndarray:
    """Knot values F_sh [N/m] of the parameters: M_0 = exp(p_0),
    M_k = M_(k−1) + Δγ_k·(k_min + exp(p_k)) with k_min = MIN_SLOPE_FRACTION·``scale``
    [N/m per rad], F_k = M_k/cos γ_k (positive, increasing)."""
    p = np.asarray(p, dtype=float)
    g = np.radians(knots_deg)
    e = np.exp(np.clip(p, -60.0, 60.0))
    inc = np.concatenate([[e[0]], np.diff(g) * (MIN_SLOPE_FRACTION * scale + e[1:])])
    return np.cumsum(inc) / np.cos(g)


def params_of(values, knots_deg, scale) -> np.ndarray:
    """The inverse of :func:`values_of` (slopes below k_min raised to 1.01·k_min)."""
    g = np.radians(knots_deg)
    M = np.asarray(values, dtype=float) * np.cos(g)
    kmin = MIN_SLOPE_FRACTION * scale
    slope = np.maximum(np.diff(M) / np.diff(g) - kmin, 0.01 * kmin)
    return np.log(np.concatenate([[max(M[0], 1e-12)], slope]))


def slope_scale(values, knots_deg) -> float:
    """The table's mean torque slope M_last/γ_last [N/m per rad]."""
    g = np.radians(knots_deg[-1])
    return float(values[-1] * np.cos(g) / g)


def make_law(knots_deg, values, spacing_m=CAO2008_SPACING_M, name="fitted"):
    return P.TabulatedShearLaw(tuple(knots_deg), tuple(values), spacing_m, name)


def energy_model(d_mm, knots_deg, width_m, length_m, spacing_m=CAO2008_SPACING_M):
    """callable(values) -> predicted bias force [N] at d [mm] by the energy method."""
    d = np.asarray(d_mm, float) / 1000.0

    def model(values):
        law = make_law(knots_deg, values, spacing_m)
        return energy.bias_force(d, lambda g: law.shear_force(np.degrees(g)), width_m, length_m)
    return model


def initial_values(d_mm, force_N, knots_deg, width_m, length_m) -> np.ndarray:
    """Knot values from the pointwise recursion (energy.shear_force_from_bias), made increasing."""
    g, fsh = energy.shear_force_from_bias(np.asarray(d_mm) / 1000.0, force_N, width_m, length_m)
    v = np.interp(np.radians(knots_deg), g, np.maximum.accumulate(np.maximum(fsh, 0.0)))
    v = np.maximum.accumulate(np.maximum(v, 1e-3 * max(v.max(), 1e-9)))
    return v + 1e-6 * np.arange(len(v)) * v.max()


def least_squares_values(model, force_N, values0, knots_deg, offset=None,
                         scale=None) -> np.ndarray:
    """Knot values minimising Σ ((model(values) + offset)/F − 1)² (offset: a fixed correction
    of the model, the FE defect; scale: the slope floor's scale, from ``values0`` if None)."""
    F = np.asarray(force_N, float)
    off = 0.0 if offset is None else np.asarray(offset, float)
    scale = slope_scale(values0, knots_deg) if scale is None else scale

    def res(p):
        return (model(values_of(p, knots_deg, scale)) + off) / F - 1.0
    sol = least_squares(res, params_of(values0, knots_deg, scale), method="lm", x_scale="jac",
                        xtol=1e-12, ftol=1e-12, max_nfev=4000)
    return values_of(sol.x, knots_deg, scale)


def fit_range(d_mm, lo_mm, hi_mm) -> np.ndarray:
    d = np.asarray(d_mm, float)
    return (d >= lo_mm) & (d <= hi_mm)


def fit_energy(d_mm, force_N, width_m, length_m, knots_deg=None, lo_mm=5.0, hi_mm=np.inf,
               spacing_m=CAO2008_SPACING_M) -> dict:
    """The energy-method fit: knot values and the law; residuals over the fit range."""
    m = fit_range(d_mm, lo_mm, hi_mm)
    d, F = np.asarray(d_mm, float)[m], np.asarray(force_N, float)[m]
    if knots_deg is None:
        gmax = float(np.degrees(energy.shear_angle(d.max() / 1000.0, width_m, length_m)))
        knots_deg = knot_angles_deg(gmax)
    model = energy_model(d, knots_deg, width_m, length_m, spacing_m)
    v0 = initial_values(d, F, knots_deg, width_m, length_m)
    v = least_squares_values(model, F, v0, knots_deg)
    return {"knots_deg": np.asarray(knots_deg), "values": v,
            "law": make_law(knots_deg, v, spacing_m, "energy-fit"),
            "d_mm": d, "force_N": F, "model_N": model(v), "range_mm": [lo_mm, float(d.max())]}


def perturbed_refits(fit_once, d_mm, force_N, n=20, seed=0) -> np.ndarray:
    """Knot values of ``n`` refits with the digitising noise added (uniform ±0.1 N, ±0.5 mm;
    the displacements kept increasing): an (n, knots) array."""
    rng = np.random.default_rng(seed)
    out = []
    d0, F0 = np.asarray(d_mm, float), np.asarray(force_N, float)
    for _ in range(n):
        d = np.sort(d0 + rng.uniform(-NOISE_DISPLACEMENT_MM, NOISE_DISPLACEMENT_MM, d0.shape))
        d = np.maximum(d, 1e-3)
        F = np.maximum(F0 + rng.uniform(-NOISE_FORCE_N, NOISE_FORCE_N, F0.shape), 0.5 * F0)
        out.append(fit_once(d, F))
    return np.array(out)


def rms_relative(model, measured) -> float:
    return float(np.sqrt(np.mean((np.asarray(model) / np.asarray(measured) - 1.0) ** 2)))


def frame_model(d_mm, knots_deg, side_m, spacing_m=CAO2008_SPACING_M):
    """callable(values) -> picture-frame force [N] at diagonal growth d [mm] (exact: the frame
    imposes a homogeneous trellis)."""
    g = energy.picture_frame_angle(np.asarray(d_mm, float) / 1000.0, side_m)

    def model(values):
        law = make_law(knots_deg, values, spacing_m)
        return energy.picture_frame_force(g, law.shear_force(np.degrees(g)), side_m)
    return model


def fit_picture_frame(d_mm, force_N, side_m, knots_deg=None, lo_mm=0.5,
                      spacing_m=CAO2008_SPACING_M) -> dict:
    """The fit of a picture-frame curve (d [mm] the diagonal's growth, F [N] the pull): the
    measured F_sh = F/(2L·cos(45° − γ/2)) at γ(d), knot values by least squares on the force,
    over the points at or beyond the first knot (below it the law is its C¹ ramp)."""
    m = fit_range(d_mm, lo_mm, np.inf)
    d, F = np.asarray(d_mm, float)[m], np.asarray(force_N, float)[m]
    g = energy.picture_frame_angle(d / 1000.0, side_m)
    table = ~(g < math.radians(FIRST_KNOT_DEG))          # the points in the law's table
    d, F, g = d[table], F[table], g[table]
    if not np.all(np.isfinite(g)):
        raise ValueError(f"the picture frame's diagonal cannot grow by {d.max():g} mm at side "
                         f"{side_m:g} m (shear past 90°): check --side-m and the data's units")
    if knots_deg is None:
        knots_deg = knot_angles_deg(float(np.degrees(g.max())))
    fsh = energy.picture_frame_shear_force(g, F, side_m)
    v0 = np.interp(np.radians(knots_deg), g, np.maximum.accumulate(np.maximum(fsh, 0.0)))
    v0 = np.maximum.accumulate(np.maximum(v0, 1e-3 * max(v0.max(), 1e-9)))
    v0 = v0 + 1e-6 * np.arange(len(v0)) * v0.max()
    model = frame_model(d, knots_deg, side_m, spacing_m)
    # the frame's trellis is imposed (no Newton on a neutral equilibrium): a slope floor of a
    # thousandth of the bias fit's keeps the torque increasing without lifting small forces
    v = least_squares_values(model, F, v0, knots_deg, scale=1e-3 * slope_scale(v0, knots_deg))
    if rms_relative(model(v0), F) < rms_relative(model(v), F):
        v = v0                  # the measured F_sh at the knots: the frame measures it pointwise
    return {"knots_deg": np.asarray(knots_deg), "values": v,
            "law": make_law(knots_deg, v, spacing_m, "picture-frame-fit"),
            "d_mm": d, "force_N": F, "model_N": model(v), "range_mm": [lo_mm, float(d.max())]}
