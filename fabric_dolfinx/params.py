"""Validated, immutable parameter sets (SI units) and the paper's Table 1 / Table 2 presets.

Names carry their units: ``*_N`` newtons (yarn rigidities, forces per yarn), ``*_Pa`` pascals,
``*_m`` metres, ``*_deg`` degrees, ``*_N_per_m`` membrane stiffness.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Union

import numpy as np

from . import checks


def check_positive(name: str, value, allow_zero: bool = False) -> float:
    """Finite number > 0 (or >= 0); ValueError naming ``name`` otherwise (checks.positive)."""
    return checks.positive(name, value, allow_zero)


def check_yarn_vectors(warp, weft, name_warp="warp0_m", name_weft="weft0_m", tol=1e-8):
    """Validate two yarn vectors (shape (2,) or (3,), or arrays (..., d)): finite, non-zero, not parallel."""
    a = np.asarray(warp, dtype=float)
    b = np.asarray(weft, dtype=float)
    for nm, v in ((name_warp, a), (name_weft, b)):
        if v.ndim < 1 or v.shape[-1] not in (2, 3):
            raise ValueError(f"{nm} must have last dimension 2 or 3 (a vector in m), got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{nm} must be finite, got {v!r}")
    if a.shape != b.shape:
        raise ValueError(f"{name_warp} and {name_weft} must have the same shape, got {a.shape} and {b.shape}")
    la = np.linalg.norm(a, axis=-1)
    lb = np.linalg.norm(b, axis=-1)
    if np.any(la <= 0) or np.any(lb <= 0):
        nm = name_warp if np.any(la <= 0) else name_weft
        raise ValueError(f"{nm} must be non-zero (length in (0, inf) m)")
    a3 = np.concatenate([a, np.zeros(a.shape[:-1] + (3 - a.shape[-1],))], axis=-1)
    b3 = np.concatenate([b, np.zeros(b.shape[:-1] + (3 - b.shape[-1],))], axis=-1)
    sin = np.linalg.norm(np.cross(a3, b3), axis=-1) / (la * lb)
    if np.any(sin < tol):
        raise ValueError(f"{name_warp} and {name_weft} must not be parallel "
                         f"(yarn angle in (0, 180) deg), got min |sin| = {sin.min():.3g}")
    return a, b


@dataclass(frozen=True)
class JammingLaw:
    """Two-stage tangent rigidity of the fictitious yarn, Ẽb [N], switched at a jamming yarn angle.

    Ẽb is a *tangent* rigidity: T⊥(ε⊥) = ∫ Ẽb dε⊥, continuous through the switch. The switch is on
    the fictitious-yarn strain ε⊥ (the log strain of the warp spacing), at ε_j = ln sin θ_j: under
    trellising ε⊥ = ln sin θ, which is the same for shear of either sign.
    ``transition_deg`` > 0 blends the two rigidities smoothly (tanh) over about that yarn-angle width.
    """
    before_N: float
    after_N: float
    jamming_angle_deg: float
    transition_deg: float = 0.0

    def __post_init__(self):
        check_positive("JammingLaw.before_N", self.before_N)
        check_positive("JammingLaw.after_N", self.after_N)
        th = checks.number("JammingLaw.jamming_angle_deg", self.jamming_angle_deg, 0.0, 90.0,
                           lo_open=True, hi_open=True, unit="deg")
        checks.number("JammingLaw.transition_deg", self.transition_deg, 0.0, th, hi_open=True,
                      unit="deg")

    @property
    def jamming_strain(self) -> float:
        """ε⊥ at the switch: ln sin θ_j (< 0)."""
        return math.log(math.sin(math.radians(self.jamming_angle_deg)))

    @property
    def transition_strain(self) -> float:
        """Width of the tanh blend in ε⊥ (dε⊥/dθ = cot θ at θ_j)."""
        th = math.radians(self.jamming_angle_deg)
        return math.radians(self.transition_deg) / math.tan(th)


@dataclass(frozen=True)
class UserShearYarn:
    """Fictitious-yarn force T⊥(ε⊥) [N] given by the user as a function ``force_N(eps)``.

    ``eps`` is a UFL expression: write the function with :mod:`ufl` operations (ufl.ln,
    ufl.conditional, ufl.exp …) so that UFL can differentiate it; T⊥(0) must be 0.
    ``rigidity_N`` is the tangent at ε⊥ = 0, used for time-step and conditioning estimates.
    Under trellising ε⊥ = ln(sin θ / sin θ0): see :func:`fabric_dolfinx.law.angle_of_perp_strain`.
    """
    force_N: Callable
    rigidity_N: float

    def __post_init__(self):
        if not callable(self.force_N):
            raise ValueError("UserShearYarn.force_N must be callable force_N(eps) -> N")
        check_positive("UserShearYarn.rigidity_N", self.rigidity_N)


def pchip_slopes(x, y) -> np.ndarray:
    """Fritsch–Carlson (PCHIP) knot slopes dy/dx of a monotone cubic Hermite through (x, y):
    the weighted harmonic mean of the neighbouring secants inside (0 at a local extremum or a
    flat secant), the shape-preserving three-point formula at the two ends."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    h = np.diff(x)
    d = np.diff(y) / h
    m = np.zeros_like(y)
    w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
    same = (np.sign(d[1:]) == np.sign(d[:-1])) & (d[1:] != 0.0) & (d[:-1] != 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = (w1 + w2) / (w1 / d[:-1] + w2 / d[1:])
    m[1:-1] = np.where(same, inner, 0.0)

    def edge(h0, h1, d0, d1):
        e = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
        if np.sign(e) != np.sign(d0):
            return 0.0
        if np.sign(d0) != np.sign(d1) and abs(e) > 3.0 * abs(d0):
            return 3.0 * d0
        return e
    m[0] = edge(h[0], h[1], d[0], d[1])
    m[-1] = edge(h[-1], h[-2], d[-1], d[-2])
    return m


def hermite(t, y0, y1, m0, m1, h):
    """Cubic Hermite on one interval, t in [0, 1] (numpy or UFL); slopes m per unit of x, h the
    interval's length."""
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * h * m0
            + (-2 * t3 + 3 * t2) * y1 + (t3 - t2) * h * m1)


@dataclass(frozen=True)
class TabulatedShearLaw:
    """A measured shear response: the normalised shear force F_sh(γ) [N/m] (the benchmark's
    quantity, Cao et al., Composites Part A 39 (2008)) at knots of the shear angle γ [deg].

    F_sh is the shear torque per reference area over cos γ: a picture frame of side L pulled by F
    along its diagonal has F_sh = F / (2·L·cos(45° − γ/2)). Between the knots F_sh is the monotone
    cubic Hermite with PCHIP (Fritsch–Carlson) slopes in γ [rad]: C¹, and monotone because the
    forces are.

    The law enters the model as the fictitious yarn's force T⊥(ε⊥) [N]. For a pin-jointed trellis
    with inextensible yarns (yarn angle θ = 90° − γ, ε⊥ = ln sin θ = ln cos γ) the stored energy
    per reference area has dW/dθ = T⊥·cos θ/|ã0| (W = (1/A0)∫T⊥ dℓ⊥, ℓ⊥ = ℓ⊥0·sin θ,
    A0 = |ã0|·ℓ⊥0), so the torque per area is dW/dγ = −T⊥·sin γ/|ã0| and
    F_sh = (dW/dγ)/cos γ = −T⊥·tan γ/|ã0|, i.e.

        T⊥(ε⊥) = −F_sh(γ)·|ã0| / tan γ,   γ = acos(exp ε⊥)   (T⊥ < 0: the warp spacing shrinks).

    |ã0| is ``warp_spacing_m`` (the FabricParams' warp vector must have that length). As γ → 0
    T⊥ tends to −|ã0|·dF_sh/dγ(0), not 0: a smooth T⊥(ε⊥) with T⊥(0) = 0 gives F_sh = O(γ³). So
    below the first knot γ_0 > 0, T⊥ is the cubic Hermite in ε⊥ from T⊥(0) = 0 with the secant
    slope T⊥(ε_0)/ε_0 (``rigidity_N``) to the table's value and slope at ε_0 (C¹); above ε⊥ = 0
    (the warp spacing grows: no trellis) and beyond the last knot T⊥ is linear in ε⊥ with the end
    slopes. Reproduced exactly in a trellis of orthogonal reference yarns (θ0 = 90°).
    T⊥ itself need not be monotone in ε⊥ (a fabric stiff at small shear); F_sh(γ) is.
    """
    shear_angle_deg: tuple
    shear_force_N_per_m: tuple
    warp_spacing_m: float
    name: str = "tabulated"

    MIN_KNOTS = 10

    def __post_init__(self):
        g = np.asarray(self.shear_angle_deg, dtype=float).ravel() if _numeric(
            self.shear_angle_deg) else None
        f = np.asarray(self.shear_force_N_per_m, dtype=float).ravel() if _numeric(
            self.shear_force_N_per_m) else None
        if g is None or f is None:
            raise ValueError("TabulatedShearLaw.shear_angle_deg and shear_force_N_per_m must be "
                             "sequences of numbers")
        if len(g) != len(f):
            raise ValueError(f"TabulatedShearLaw: {len(g)} shear angles but {len(f)} forces")
        checks.integer("TabulatedShearLaw knots (number of)", len(g), self.MIN_KNOTS, 10_000)
        for k, (gk, fk) in enumerate(zip(g, f)):
            checks.number(f"TabulatedShearLaw.shear_angle_deg[{k}]", float(gk), 0.0, 90.0,
                          lo_open=True, hi_open=True, unit="deg")
            checks.positive(f"TabulatedShearLaw.shear_force_N_per_m[{k}]", float(fk),
                            unit="N/m")
        k = np.flatnonzero(np.diff(g) <= 0.0)
        if k.size:
            raise ValueError(f"TabulatedShearLaw.shear_angle_deg must increase, got "
                             f"{g[k[0]]:g} then {g[k[0] + 1]:g} deg at knots {k[0]}, {k[0] + 1}")
        k = np.flatnonzero(np.diff(f) < 0.0)
        if k.size:
            raise ValueError(f"TabulatedShearLaw.shear_force_N_per_m must not decrease, got "
                             f"{f[k[0]]:g} then {f[k[0] + 1]:g} N/m at knots {k[0]}, {k[0] + 1}")
        check_positive("TabulatedShearLaw.warp_spacing_m", self.warp_spacing_m)
        object.__setattr__(self, "shear_angle_deg", tuple(float(x) for x in g))
        object.__setattr__(self, "shear_force_N_per_m", tuple(float(x) for x in f))
        object.__setattr__(self, "warp_spacing_m", float(self.warp_spacing_m))

    # ------------------------------------------------------------------ the table and its knots
    @property
    def gamma_rad(self) -> np.ndarray:
        return np.radians(np.asarray(self.shear_angle_deg))

    @property
    def forces(self) -> np.ndarray:
        return np.asarray(self.shear_force_N_per_m)

    @property
    def slopes(self) -> np.ndarray:
        """PCHIP slopes dF_sh/dγ [N/m per rad] at the knots."""
        return pchip_slopes(self.gamma_rad, self.forces)

    def perp_knots(self):
        """(ε_k, T⊥_k [N], dT⊥/dε⊥_k [N]) at the knots (ε_k = ln cos γ_k, decreasing)."""
        g, f, m, s = self.gamma_rad, self.forces, self.slopes, self.warp_spacing_m
        t = np.tan(g)
        T = -s * f / t
        dT_dg = -s * (m / t - f / np.sin(g) ** 2)
        return np.log(np.cos(g)), T, dT_dg / (-t)          # dε/dγ = −tan γ

    @property
    def rigidity_N(self) -> float:
        """Ẽb at ε⊥ = 0 [N]: the secant T⊥(ε_0)/ε_0 of the first knot."""
        e, T, _ = self.perp_knots()
        return float(T[0] / e[0])

    # ---------------------------------------------------------------------- numpy evaluation
    def shear_force(self, gamma_deg) -> np.ndarray:
        """F_sh(γ) [N/m] of the model (numpy): the PCHIP inside the table, −T⊥·tan γ/|ã0| below
        the first knot and beyond the last."""
        g = np.radians(np.asarray(gamma_deg, dtype=float))
        with np.errstate(divide="ignore", invalid="ignore"):
            out = -self.perp_force(np.log(np.cos(g))) * np.tan(g) / self.warp_spacing_m
        gk, f, m = self.gamma_rad, self.forces, self.slopes
        inside = (g >= gk[0]) & (g <= gk[-1])
        i = np.clip(np.searchsorted(gk, g[inside], side="right") - 1, 0, len(gk) - 2)
        h = gk[i + 1] - gk[i]
        out[inside] = hermite((g[inside] - gk[i]) / h, f[i], f[i + 1], m[i], m[i + 1], h)
        return np.where(g == 0.0, 0.0, out)

    def perp_force(self, eps) -> np.ndarray:
        """T⊥(ε⊥) [N] (numpy), the same function as the UFL of :func:`law.shear_yarn_force`."""
        e = np.asarray(eps, dtype=float)
        ek, T, dT = self.perp_knots()
        E0 = self.rigidity_N
        out = np.empty_like(e)
        pos = e >= 0.0
        out[pos] = E0 * e[pos]
        first = (e < 0.0) & (e >= ek[0])
        out[first] = hermite(e[first] / ek[0], 0.0, T[0], E0, dT[0], ek[0])
        last = e < ek[-1]
        out[last] = T[-1] + dT[-1] * (e[last] - ek[-1])
        mid = (e < ek[0]) & ~last
        g = np.arccos(np.exp(e[mid]))
        gk, f, m = self.gamma_rad, self.forces, self.slopes
        i = np.clip(np.searchsorted(gk, g, side="right") - 1, 0, len(gk) - 2)
        h = gk[i + 1] - gk[i]
        F = hermite((g - gk[i]) / h, f[i], f[i + 1], m[i], m[i + 1], h)
        out[mid] = -self.warp_spacing_m * F / np.tan(g)
        return out

    # -------------------------------------------------------------------------------- files
    def as_dict(self) -> dict:
        return {"kind": "tabulated", "name": self.name,
                "shear_angle_deg": list(self.shear_angle_deg),
                "shear_force_N_per_m": list(self.shear_force_N_per_m),
                "warp_spacing_m": self.warp_spacing_m, "rigidity_N": self.rigidity_N}

    @classmethod
    def from_dict(cls, d: dict, where: str = "shear law") -> "TabulatedShearLaw":
        try:
            return cls(tuple(d["shear_angle_deg"]), tuple(d["shear_force_N_per_m"]),
                       d["warp_spacing_m"], str(d.get("name", "tabulated")))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"{where}: needs shear_angle_deg, shear_force_N_per_m and "
                             f"warp_spacing_m ({exc!r})") from None


def _numeric(v) -> bool:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return False
    return a.ndim == 1


ShearYarn = Union[float, JammingLaw, UserShearYarn, TabulatedShearLaw]

RESIN_FORMS = ("printed", "incompressible")


@dataclass(frozen=True)
class FabricParams:
    """Material data of the non-orthogonal law (Yu et al. 2002).

    warp_rigidity_N, weft_rigidity_N : Ẽa = Eα·Aα, Ẽg = Eγ·Aγ, per yarn [N], > 0.
    shear_yarn : Ẽb [N] of the fictitious yarn across the warp: a constant > 0, a JammingLaw, a
        UserShearYarn or a TabulatedShearLaw (measured F_sh(γ)).
    thickness_m : composite thickness c [m] > 0 (enters stresses, resin and mass, not the
        membrane resultants of the yarns).
    warp0_m, weft0_m : initial unit-cell yarn vectors ã0, b̃0 [m] (2 or 3 components); their
        lengths are the yarn spacings. A material may override them with fields.
    resin_modulus_Pa : E_M [Pa] >= 0 (0: no resin term at all).
    resin_form : "printed" — Eqs. 28–30 as printed, σ = (2E_M/3)·ε (Green–Lagrange energy
        c·(E_M/3)·E:E); "incompressible" — plane-stress incompressible neo-Hookean, μ = E_M/3,
        σ11 = (E_M/3)(4ε11 + 2ε22) at small strain.
    shear_regularisation_N_per_m : G_reg >= 0 [N/m], energy ½·G_reg·(cos θ − cos θ0)² per reference
        area: a first-order shear stiffness for the undeformed dry fabric, whose Eq. 25 tangent is
        singular at orthogonal yarns. 0 switches it off.
    areal_density_kg_per_m2 : mass per area for dynamics [kg/m²] >= 0.
    """
    warp_rigidity_N: float
    weft_rigidity_N: float
    shear_yarn: ShearYarn
    thickness_m: float
    warp0_m: tuple = (0.0064, 0.0)
    weft0_m: tuple = (0.0, 0.0064)
    resin_modulus_Pa: float = 0.0
    resin_form: str = "printed"
    shear_regularisation_N_per_m: float = 0.0
    areal_density_kg_per_m2: float = 0.0
    name: str = "custom"

    def __post_init__(self):
        check_positive("warp_rigidity_N (Ẽa)", self.warp_rigidity_N)
        check_positive("weft_rigidity_N (Ẽg)", self.weft_rigidity_N)
        if not isinstance(self.shear_yarn, (JammingLaw, UserShearYarn, TabulatedShearLaw)):
            check_positive("shear_yarn (Ẽb) [N]", self.shear_yarn)
        check_positive("thickness_m (c)", self.thickness_m)
        check_positive("resin_modulus_Pa (E_M)", self.resin_modulus_Pa, allow_zero=True)
        checks.choice("resin_form", self.resin_form, RESIN_FORMS)
        check_positive("shear_regularisation_N_per_m", self.shear_regularisation_N_per_m, allow_zero=True)
        check_positive("areal_density_kg_per_m2", self.areal_density_kg_per_m2, allow_zero=True)
        a, b = check_yarn_vectors(self.warp0_m, self.weft0_m)
        if a.ndim != 1:
            raise ValueError(f"warp0_m must be a single vector of 2 or 3 components, got shape {a.shape}")
        object.__setattr__(self, "warp0_m", tuple(float(x) for x in a))
        object.__setattr__(self, "weft0_m", tuple(float(x) for x in b))
        if isinstance(self.shear_yarn, TabulatedShearLaw):
            la, ls = float(np.linalg.norm(a)), self.shear_yarn.warp_spacing_m
            if abs(la - ls) > 1e-9 * ls:
                raise ValueError(f"warp0_m must have the tabulated shear law's warp spacing "
                                 f"{ls:g} m (T⊥ = −F_sh·|ã0|/tan γ), got length {la:g} m")

    def replace(self, **changes) -> "FabricParams":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    @property
    def shear_rigidity_N(self) -> float:
        """Ẽb at small strain [N] (the first stage of a jamming law)."""
        s = self.shear_yarn
        if isinstance(s, JammingLaw):
            return s.before_N
        if isinstance(s, (UserShearYarn, TabulatedShearLaw)):
            return s.rigidity_N
        return float(s)

    @property
    def shell_bending_rigidities_Nm(self) -> tuple:
        """Bending rigidities [N·m] about the warp and the weft of a shell made of this material.

        Along a yarn Eq. 25's leading term is σ = Ẽa·ε/(s·c) (s the spacing of the other family,
        c the thickness), so a curvature κ, ε = κ·z through the thickness, gives the moment
        ∫ σ·z dz = Ẽa·c²/(12·s)·κ per unit width: B_warp = Ẽa·c²/(12·|b̃0|),
        B_weft = Ẽg·c²/(12·|ã0|). This is what a shell element with the law as its material
        carries (the paper's S3R shells, through-thickness integration); a dry fabric is far
        softer (``DRY_FABRIC_BENDING_NM``)."""
        c = self.thickness_m
        a = float(np.linalg.norm(self.warp0_m))
        b = float(np.linalg.norm(self.weft0_m))
        return (self.warp_rigidity_N * c ** 2 / (12.0 * b),
                self.weft_rigidity_N * c ** 2 / (12.0 * a))

    @property
    def shell_bending_rigidity_Nm(self) -> float:
        """The mean of :attr:`shell_bending_rigidities_Nm` [N·m] (one isotropic hinge rigidity)."""
        return float(np.mean(self.shell_bending_rigidities_Nm))

    def as_dict(self) -> dict:
        """JSON-friendly summary (for results.json)."""
        s = self.shear_yarn
        if isinstance(s, JammingLaw):
            sy = {"kind": "jamming", "before_N": s.before_N, "after_N": s.after_N,
                  "jamming_angle_deg": s.jamming_angle_deg, "transition_deg": s.transition_deg}
        elif isinstance(s, UserShearYarn):
            sy = {"kind": "user", "rigidity_N": s.rigidity_N}
        elif isinstance(s, TabulatedShearLaw):
            sy = s.as_dict()
        else:
            sy = {"kind": "constant", "rigidity_N": float(s)}
        return {"name": self.name, "warp_rigidity_N": self.warp_rigidity_N,
                "weft_rigidity_N": self.weft_rigidity_N, "shear_yarn": sy,
                "thickness_m": self.thickness_m, "warp0_m": list(self.warp0_m),
                "weft0_m": list(self.weft0_m), "resin_modulus_Pa": self.resin_modulus_Pa,
                "resin_form": self.resin_form,
                "shear_regularisation_N_per_m": self.shear_regularisation_N_per_m,
                "areal_density_kg_per_m2": self.areal_density_kg_per_m2}


@dataclass(frozen=True)
class OrthotropicParams:
    """Plane-stress orthotropic elasticity with axes turned by the polar rotation R (the reference).

    E11_Pa, E22_Pa > 0, G12_Pa > 0, nu12 with nu12² < E11/E22; thickness_m > 0;
    axis_angle_deg: angle of axis 1 from x in the reference configuration.
    """
    E11_Pa: float
    E22_Pa: float
    nu12: float
    G12_Pa: float
    thickness_m: float
    axis_angle_deg: float = 0.0
    name: str = "orthotropic"

    def __post_init__(self):
        check_positive("E11_Pa", self.E11_Pa)
        check_positive("E22_Pa", self.E22_Pa)
        check_positive("G12_Pa", self.G12_Pa)
        check_positive("thickness_m", self.thickness_m)
        lim = math.sqrt(self.E11_Pa / self.E22_Pa)
        checks.number("nu12 (|nu12| < sqrt(E11/E22))", self.nu12, -lim, lim, lo_open=True,
                      hi_open=True)
        checks.number("axis_angle_deg", self.axis_angle_deg, unit="deg")

    def stiffness(self) -> np.ndarray:
        """Plane-stress matrix Q [Pa]: (σ11, σ22, σ12) = Q·(ε11, ε22, 2ε12)."""
        nu21 = self.nu12 * self.E22_Pa / self.E11_Pa
        d = 1.0 - self.nu12 * nu21
        return np.array([[self.E11_Pa / d, self.nu12 * self.E22_Pa / d, 0.0],
                         [self.nu12 * self.E22_Pa / d, self.E22_Pa / d, 0.0],
                         [0.0, 0.0, self.G12_Pa]])

    def as_dict(self) -> dict:
        return {"name": self.name, "E11_Pa": self.E11_Pa, "E22_Pa": self.E22_Pa,
                "nu12": self.nu12, "G12_Pa": self.G12_Pa, "thickness_m": self.thickness_m,
                "axis_angle_deg": self.axis_angle_deg}


# ------------------------------------------------------------------------------------ presets
#: Composite thickness chosen for Table 1, which states none: the thickness at which the warp's
#: Eq. 25 stiffness Ẽa/(|b̃|·c) equals the E11 = 19 GPa of the paper's orthotropic comparison,
#: c = 1.5e5 N / (0.0064 m · 19e9 Pa) = 1.2336 mm (about three yarn thicknesses of 0.41 mm).
TABLE1_THICKNESS_M = 1.5e5 / (0.0064 * 19e9)

#: Table 1 yarns' jamming angle from their own geometry: yarns touch when s·sin θ = w,
#: θ_j = asin(5.33 mm / 6.40 mm) ≈ 56.4°.
TABLE1_JAMMING_ANGLE_DEG = math.degrees(math.asin(5.33 / 6.40))


#: Areal density of the Table 2 E-glass plain weave [kg/m²] (a 0.58 mm E-glass plain weave; the
#: paper gives none, so Table 2's preset keeps 0 and a dynamic case takes this named choice)
TABLE2_AREAL_DENSITY_KG_PER_M2 = 0.8

#: A dry E-glass plain weave's bending rigidity per unit width [N·m] (0.2 N·mm), of the order of
#: cantilever (Peirce) measurements on dry E-glass plain weaves of 0.5–0.8 kg/m² (1e-4–1e-3 N·m):
#: the fibres slide past each other. A choice of ours; the shell's is derived
#: (:attr:`FabricParams.shell_bending_rigidities_Nm`).
DRY_FABRIC_BENDING_NM = 2.0e-4


def table1_shear(**changes) -> FabricParams:
    """Table 1, shear cases: S-2 glass, Ẽa = 1.5e5 N, Ẽg = 1.3e5 N, Ẽb = 10 N, E_M = 0.001 MPa."""
    p = FabricParams(warp_rigidity_N=1.5e5, weft_rigidity_N=1.3e5, shear_yarn=10.0,
                     thickness_m=TABLE1_THICKNESS_M, warp0_m=(0.0064, 0.0), weft0_m=(0.0, 0.0064),
                     resin_modulus_Pa=1.0e3, name="table1-shear")
    return p.replace(**changes) if changes else p


def table1_bias(**changes) -> FabricParams:
    """Table 1, bias extension of the dry preform: E_M = 0, Ẽb = 15 N → 2e4 N at θ_j ≈ 56.4°."""
    p = FabricParams(warp_rigidity_N=1.5e5, weft_rigidity_N=1.3e5,
                     shear_yarn=JammingLaw(15.0, 2.0e4, TABLE1_JAMMING_ANGLE_DEG),
                     thickness_m=TABLE1_THICKNESS_M, warp0_m=(0.0064, 0.0), weft0_m=(0.0, 0.0064),
                     resin_modulus_Pa=0.0, name="table1-bias")
    return p.replace(**changes) if changes else p


def table2_drape(**changes) -> FabricParams:
    """Table 2, draping: E-glass plain weave, Ẽa = Ẽg = 90 kN, Ẽb = 10 N, E_M = 0, c = 0.58 mm,
    spacing 6.25 mm."""
    p = FabricParams(warp_rigidity_N=9.0e4, weft_rigidity_N=9.0e4, shear_yarn=10.0,
                     thickness_m=0.58e-3, warp0_m=(0.00625, 0.0, 0.0),
                     weft0_m=(0.0, 0.00625, 0.0), resin_modulus_Pa=0.0, name="table2-drape")
    return p.replace(**changes) if changes else p


def orthotropic_simple_shear(**changes) -> OrthotropicParams:
    """The paper's orthotropic comparison for simple shear: E11 = E22 = 19 GPa, ν = 0.1, G = 0.01 MPa."""
    p = OrthotropicParams(19e9, 19e9, 0.1, 1.0e4, TABLE1_THICKNESS_M, name="orthotropic-simple-shear")
    return replace(p, **changes) if changes else p


def orthotropic_pure_shear(**changes) -> OrthotropicParams:
    """The paper's orthotropic comparison for pure shear: E11 = 19 GPa, E22 = 79 MPa, ν = 0.1, G = 0.01 MPa."""
    p = OrthotropicParams(19e9, 79e6, 0.1, 1.0e4, TABLE1_THICKNESS_M, name="orthotropic-pure-shear")
    return replace(p, **changes) if changes else p


def fabric_from_shear_law(d: dict, where: str = "shear law") -> FabricParams:
    """FabricParams of a fitted shear law's JSON content (``fabric-dolfinx fit``):
    ``{"law": TabulatedShearLaw.as_dict(), "fabric": {warp_rigidity_N, weft_rigidity_N,
    thickness_m, warp0_m, weft0_m, areal_density_kg_per_m2, shear_regularisation_N_per_m,
    name}}``; ValueError naming ``where`` for a missing or bad entry."""
    if not isinstance(d, dict) or not isinstance(d.get("law"), dict) \
            or not isinstance(d.get("fabric"), dict):
        raise ValueError(f"{where}: needs the objects 'law' and 'fabric'")
    law = TabulatedShearLaw.from_dict(d["law"], where)
    fab = d["fabric"]
    keys = ("warp_rigidity_N", "weft_rigidity_N", "thickness_m", "warp0_m", "weft0_m")
    missing = [k for k in keys if k not in fab]
    if missing:
        raise ValueError(f"{where}: fabric needs {', '.join(missing)}")
    try:
        return FabricParams(shear_yarn=law, name=str(fab.get("name", law.name)),
                            areal_density_kg_per_m2=fab.get("areal_density_kg_per_m2", 0.0),
                            shear_regularisation_N_per_m=fab.get(
                                "shear_regularisation_N_per_m", 0.0),
                            **{k: (tuple(fab[k]) if k.endswith("0_m") else fab[k])
                               for k in keys})
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def read_shear_law_file(path) -> FabricParams:
    """:func:`fabric_from_shear_law` of a JSON file."""
    import json
    from pathlib import Path
    try:
        d = json.loads(Path(path).read_text())
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the shear law ({exc.strerror})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}, line {exc.lineno}: not JSON ({exc.msg})") from None
    return fabric_from_shear_law(d, str(path))


PRESETS = {"table1-shear": table1_shear, "table1-bias": table1_bias, "table2-drape": table2_drape}
