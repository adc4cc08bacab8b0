"""The non-orthogonal law of Yu et al. (2002) as pure UFL functions of F and the yarn vectors.

No dolfinx objects here. Conventions (the paper's Section 2; Eq. 25 for the stress):

- ã = F·ã0 (warp, α), b̃ = F·b̃0 (weft, γ); A = |ã × b̃| the cell area, J = A/A0.
- Three yarn families i ∈ {α, γ, ⊥}: lengths ℓ_α = |ã|, ℓ_γ = |b̃|, ℓ_⊥ = A/|ã| (the spacing of
  the warp yarns, the fictitious yarn of Ẽb), log strains ε_i = ln(ℓ_i/ℓ_i0), forces T_i [N].
- Virtual work per reference area δW = (1/A0)·Σ T_i·δℓ_i, i.e. first Piola (membrane, N/m)
      P = (1/A0)·[T_α â⊗ã0 + T_γ b̂⊗b̃0 + T_⊥ n̂⊗(b̃0 − (ã·b̃/|ã|²)·ã0)]
  and Cauchy σ = P·Fᵀ/(c·J) = 1/(c·A)·Σ T_i ℓ_i d_i⊗d_i, which is Eq. 25 in rate form.
- Works for 2D meshes (F 2×2) and for surfaces in 3D (F = I + ∇_s u, 3×3, yarn vectors tangent).
"""
from __future__ import annotations

import math

import ufl

from . import checks
from .params import (FabricParams, JammingLaw, UserShearYarn, OrthotropicParams,
                     TabulatedShearLaw, hermite)


# ----------------------------------------------------------------------------- small helpers
def norm(v):
    return ufl.sqrt(ufl.dot(v, v))


def cross_norm(a, b):
    """|a × b| for 2-vectors (absolute scalar cross product) or 3-vectors."""
    if a.ufl_shape[0] == 2:
        c = a[0] * b[1] - a[1] * b[0]
        return ufl.sqrt(c * c)
    c = ufl.cross(a, b)
    return ufl.sqrt(ufl.dot(c, c))


def _ln_cosh(x):
    """ln cosh x without overflow."""
    ax = ufl.sqrt(x * x)
    return ax + ufl.ln(1.0 + ufl.exp(-2.0 * ax)) - math.log(2.0)


# ------------------------------------------------------------------------------- kinematics
class Kinematics:
    """Current yarn geometry from F and the reference yarn vectors ã0, b̃0 (UFL).

    Attributes: a, b (current vectors, m), la, lb, lp (ℓ_α, ℓ_γ, ℓ_⊥, m), A, A0 (cell areas, m²),
    J (area ratio), da, db, n (unit warp, weft, in-plane normal to warp), cos (â·b̂),
    eps (ε_α, ε_γ, ε_⊥), lengths0 (ℓ_i0).
    """

    def __init__(self, F, a0, b0):
        self.F, self.a0, self.b0 = F, a0, b0
        self.a = F * a0
        self.b = F * b0
        self.la = norm(self.a)
        self.lb = norm(self.b)
        self.A0 = cross_norm(a0, b0)
        if F.ufl_shape == (2, 2):
            # In the plane ã × b̃ = det F · (ã0 × b̃0): cheaper, and its derivative is linear in F.
            self.J = ufl.det(F)
            self.A = self.J * self.A0
        else:
            self.A = cross_norm(self.a, self.b)
            self.J = self.A / self.A0
        self.lp = self.A / self.la
        self.da = self.a / self.la
        self.db = self.b / self.lb
        self.k = ufl.dot(self.a, self.b) / (self.la * self.la)   # ã·b̃/|ã|²
        self.n = (self.b - self.k * self.a) / self.lp
        self.cos = ufl.dot(self.da, self.db)
        la0, lb0 = norm(a0), norm(b0)
        self.lengths0 = (la0, lb0, self.A0 / la0)
        self.lengths = (self.la, self.lb, self.lp)
        self.eps = tuple(ufl.ln(l / l0) for l, l0 in zip(self.lengths, self.lengths0))

    @property
    def cos0(self):
        return ufl.dot(self.a0, self.b0) / (norm(self.a0) * norm(self.b0))

    def yarn_angle_deg(self):
        """Angle between warp and weft [deg] (90 for orthogonal yarns)."""
        c = ufl.max_value(ufl.min_value(self.cos, 1.0), -1.0)
        return ufl.acos(c) * (180.0 / math.pi)

    def shear_angle_deg(self):
        """90° minus the yarn angle [deg]."""
        return 90.0 - self.yarn_angle_deg()

    def dlength_dF(self):
        """∂ℓ_i/∂F for the three families (tensors with the shape of F)."""
        dlp = ufl.outer(self.n, self.b0 - self.k * self.a0)
        return (ufl.outer(self.da, self.a0), ufl.outer(self.db, self.b0), dlp)

    def preimage(self, p, q):
        """F⁻¹ of the tangent vector p·ã + q·b̃ (= p·ã0 + q·b̃0), without inverting F."""
        return p * self.a0 + q * self.b0

    def frame(self):
        """The ã-frame (â, n̂) and the reference pre-images of its vectors."""
        return (self.da, self.n), (self.a0 / self.la, (self.b0 - self.k * self.a0) / self.lp)


# ------------------------------------------------------------------------------ yarn forces
def _select(x, bounds, values):
    """values[i] where bounds[i] <= x < bounds[i + 1] (values[0] below, values[-1] above): one
    UFL expression of nested conditionals."""
    out = values[-1]
    for b, v in zip(reversed(bounds[1:len(values)]), reversed(values[:-1])):
        out = ufl.conditional(ufl.lt(x, b), v, out)
    return out


def tabulated_perp_force(eps, law: TabulatedShearLaw):
    """T⊥(ε⊥) [N] of a :class:`~fabric_dolfinx.params.TabulatedShearLaw` as one UFL expression:
    T⊥ = −F_sh(γ)·|ã0|/tan γ with γ = acos(exp ε⊥) and F_sh the PCHIP in γ between the knots,
    the cubic Hermite in ε⊥ from T⊥(0) = 0 below the first knot, linear in ε⊥ beyond (C¹)."""
    ek, T, dT = law.perp_knots()
    gk, f, m = law.gamma_rad, law.forces, law.slopes
    E0 = law.rigidity_N
    c = ufl.exp(ufl.min_value(eps, ek[0]))            # cos γ, kept <= cos γ_0 (no acos'(1))
    g = ufl.acos(c)
    h = [float(gk[i + 1] - gk[i]) for i in range(len(gk) - 1)]
    lo = [float(x) for x in gk[:-1]]
    sel = [_select(g, lo, [float(v[i]) for i in range(len(h))]) for v in (
        gk, f, f[1:], m, m[1:])]
    hs = _select(g, lo, h)
    F = hermite((g - sel[0]) / hs, sel[1], sel[2], sel[3], sel[4], hs)
    table = -law.warp_spacing_m * F * c / ufl.sqrt(1.0 - c * c)
    first = hermite(eps / float(ek[0]), 0.0, float(T[0]), E0, float(dT[0]), float(ek[0]))
    beyond = float(T[-1]) + float(dT[-1]) * (eps - float(ek[-1]))
    return ufl.conditional(ufl.ge(eps, 0.0), E0 * eps, ufl.conditional(
        ufl.ge(eps, float(ek[0])), first, ufl.conditional(ufl.lt(eps, float(ek[-1])), beyond,
                                                          table)))


def shear_yarn_force(eps, shear_yarn):
    """T_⊥(ε_⊥) [N] = ∫ Ẽb dε_⊥ for a constant, a JammingLaw, a UserShearYarn or a
    TabulatedShearLaw."""
    if isinstance(shear_yarn, UserShearYarn):
        return shear_yarn.force_N(eps)
    if isinstance(shear_yarn, TabulatedShearLaw):
        return tabulated_perp_force(eps, shear_yarn)
    if isinstance(shear_yarn, JammingLaw):
        E1, E2, ej = shear_yarn.before_N, shear_yarn.after_N, shear_yarn.jamming_strain
        w = shear_yarn.transition_strain
        if w > 0.0:
            # Ẽb(ε) = E1 + (E2 − E1)·½(1 − tanh((ε − ε_j)/w)), integrated from 0.
            return E1 * eps + 0.5 * (E2 - E1) * (
                eps - w * _ln_cosh((eps - ej) / w) + w * _ln_cosh(-ej / w))
        return ufl.conditional(ufl.lt(eps, ej), E1 * ej + E2 * (eps - ej), E1 * eps)
    return float(shear_yarn) * eps


def shear_yarn_rigidity(eps, shear_yarn):
    """Tangent Ẽb(ε_⊥) = dT_⊥/dε_⊥ [N]."""
    if isinstance(shear_yarn, (UserShearYarn, TabulatedShearLaw)):
        e = ufl.variable(eps)
        return ufl.diff(shear_yarn_force(e, shear_yarn), e)
    if isinstance(shear_yarn, JammingLaw):
        E1, E2, ej = shear_yarn.before_N, shear_yarn.after_N, shear_yarn.jamming_strain
        w = shear_yarn.transition_strain
        if w > 0.0:
            return E1 + 0.5 * (E2 - E1) * (1.0 - ufl.tanh((eps - ej) / w))
        return ufl.conditional(ufl.lt(eps, ej), E2, E1)
    return float(shear_yarn)


def _psi(e):
    """∫_0^e s·exp(s) ds = 1 + (e − 1)·exp(e)."""
    return 1.0 + (e - 1.0) * ufl.exp(e)


def shear_yarn_potential(eps, shear_yarn):
    """Φ_⊥(ε) = ∫_0^ε T_⊥(s)·exp(s) ds [N] for a constant or a sharp JammingLaw.

    (For a smooth or user law there is no closed form: energies are then integrated from the
    work, see post-processing.)"""
    if isinstance(shear_yarn, JammingLaw):
        if shear_yarn.transition_deg > 0.0:
            raise ValueError("shear_yarn_potential: no closed form for transition_deg > 0")
        E1, E2, ej = shear_yarn.before_N, shear_yarn.after_N, shear_yarn.jamming_strain
        lo = (E1 * _psi(ej) + (E1 - E2) * ej * (ufl.exp(eps) - math.exp(ej))
              + E2 * ((eps - 1.0) * ufl.exp(eps) - (ej - 1.0) * math.exp(ej)))
        return ufl.conditional(ufl.lt(eps, ej), lo, E1 * _psi(eps))
    if isinstance(shear_yarn, (UserShearYarn, TabulatedShearLaw)):
        raise ValueError(f"shear_yarn_potential: no closed form for a "
                         f"{type(shear_yarn).__name__}")
    return float(shear_yarn) * _psi(eps)


#: yarn compression options: "full" (the law as published), "none", "softened" (a factor s)
COMPRESSION = ("full", "none", "softened")


def _compression_factor(compression, softening) -> float:
    """The factor s of warp and weft forces under compression (ε < 0): 1, 0 or ``softening``."""
    checks.choice("compression", compression, COMPRESSION)
    if compression == "full":
        return 1.0
    if compression == "none":
        return 0.0
    return checks.number("softening", softening, 0.0, 1.0)


def yarn_forces(kin: Kinematics, p: FabricParams, compression: str = "full",
                softening: float = 0.0):
    """Total form: (T_α, T_γ, T_⊥) [N] at the current strains.

    compression (an option; the paper's law is "full"): warp and weft carry compression fully,
    not at all ("none") or softened by the factor ``softening`` s in [0, 1]: T_i = Ẽ_i·ε_i for
    ε_i ≥ 0, s·Ẽ_i·ε_i below."""
    ea, eg, ep = kin.eps
    T = [p.warp_rigidity_N * ea, p.weft_rigidity_N * eg, shear_yarn_force(ep, p.shear_yarn)]
    s = _compression_factor(compression, softening)
    if compression != "full":
        for i in (0, 1):
            T[i] = ufl.conditional(ufl.ge(kin.eps[i], 0.0), T[i], s * T[i])
    return tuple(T)


def yarn_rigidities(eps, p: FabricParams):
    """Tangent rigidities (Ẽa, Ẽg, Ẽb(ε_⊥)) [N]."""
    return (p.warp_rigidity_N, p.weft_rigidity_N, shear_yarn_rigidity(eps[2], p.shear_yarn))


# ------------------------------------------------------------------------------ stresses
def yarn_piola(kin: Kinematics, T):
    """First Piola (membrane, per reference length, N/m) of yarn forces T = (T_α, T_γ, T_⊥)."""
    dl = kin.dlength_dF()
    return (T[0] * dl[0] + T[1] * dl[1] + T[2] * dl[2]) / kin.A0


def yarn_cauchy(kin: Kinematics, T, thickness_m):
    """Cauchy stress [Pa] of yarn forces: 1/(c·A)·Σ T_i ℓ_i d_i⊗d_i."""
    d = (kin.da, kin.db, kin.n)
    s = sum(Ti * li * ufl.outer(di, di) for Ti, li, di in zip(T, kin.lengths, d))
    return s / (thickness_m * kin.A)


def yarn_energy(kin: Kinematics, p: FabricParams, compression: str = "full",
                softening: float = 0.0):
    """Stored energy of the yarns per reference area [J/m²] (constant Ẽa, Ẽg; Φ_⊥ of Ẽb),
    matching :func:`yarn_forces` with the same compression option."""
    ea, eg, ep = kin.eps
    l0 = kin.lengths0
    if compression == "full":
        return (l0[0] * p.warp_rigidity_N * _psi(ea) + l0[1] * p.weft_rigidity_N * _psi(eg)
                + l0[2] * shear_yarn_potential(ep, p.shear_yarn)) / kin.A0
    s = _compression_factor(compression, softening)
    out = l0[2] * shear_yarn_potential(ep, p.shear_yarn)
    for i, E in ((0, p.warp_rigidity_N), (1, p.weft_rigidity_N)):
        psi = _psi(kin.eps[i])
        out = out + l0[i] * E * ufl.conditional(ufl.ge(kin.eps[i], 0.0), psi, s * psi)
    return out / kin.A0


def regularisation_energy(kin: Kinematics, p: FabricParams):
    """½·G_reg·(cos θ − cos θ0)² per reference area [J/m²]."""
    g = p.shear_regularisation_N_per_m
    return 0.5 * g * (kin.cos - kin.cos0) ** 2


def regularisation_piola(kin: Kinematics, p: FabricParams):
    """∂/∂F of the regularisation energy [N/m]."""
    g = p.shear_regularisation_N_per_m
    dcos = (ufl.outer(kin.db - kin.cos * kin.da, kin.a0) / kin.la
            + ufl.outer(kin.da - kin.cos * kin.db, kin.b0) / kin.lb)
    return g * (kin.cos - kin.cos0) * dcos


def _surface_right_cauchy_green(F, normal0):
    """C restricted to the reference tangent plane: P0·FᵀF·P0 and its projector P0."""
    d = F.ufl_shape[0]
    I = ufl.Identity(d)
    if normal0 is None:
        return F.T * F, I
    P0 = I - ufl.outer(normal0, normal0)
    return P0 * F.T * F * P0, P0


def resin_energy(F, p: FabricParams, J, normal0=None):
    """Resin energy per reference area [J/m²] (see FabricParams.resin_form); J the area ratio."""
    if p.resin_modulus_Pa == 0.0:
        return 0.0
    mu = p.resin_modulus_Pa / 3.0
    C, P0 = _surface_right_cauchy_green(F, normal0)
    if p.resin_form == "printed":
        E = 0.5 * (C - P0)
        return p.thickness_m * mu * ufl.inner(E, E)
    return 0.5 * p.thickness_m * mu * (ufl.tr(C) - ufl.tr(P0) + 1.0 / J ** 2 - 1.0)


def resin_piola(F, p: FabricParams, a0, b0, normal0=None):
    """∂/∂F of the resin energy [N/m] (zero tensor when E_M = 0)."""
    if p.resin_modulus_Pa == 0.0:
        return ufl.zero(F.ufl_shape)
    if normal0 is None and p.resin_form == "printed":
        # P = F·S, S = 2c·(E_M/3)·E (Green–Lagrange), written out: cheaper than ufl.diff.
        E = 0.5 * (F.T * F - ufl.Identity(F.ufl_shape[0]))
        return (2.0 * p.thickness_m * p.resin_modulus_Pa / 3.0) * F * E
    Fv = ufl.variable(F)
    J = ufl.det(Fv) if F.ufl_shape == (2, 2) else cross_norm(Fv * a0, Fv * b0) / cross_norm(a0, b0)
    return ufl.diff(resin_energy(Fv, p, J, normal0), Fv)


def total_piola(F, a0, b0, p: FabricParams, normal0=None):
    """Total (hyper) form: first Piola [N/m] of yarns + regularisation + resin."""
    kin = Kinematics(F, a0, b0)
    P = yarn_piola(kin, yarn_forces(kin, p))
    if p.shear_regularisation_N_per_m > 0.0:
        P = P + regularisation_piola(kin, p)
    if p.resin_modulus_Pa > 0.0:
        P = P + resin_piola(F, p, a0, b0, normal0)
    return P


def total_energy(F, a0, b0, p: FabricParams, normal0=None, compression="full", softening=0.0):
    """Total stored energy per reference area [J/m²] (constant or sharp-jamming Ẽb)."""
    kin = Kinematics(F, a0, b0)
    W = yarn_energy(kin, p, compression, softening)
    if p.shear_regularisation_N_per_m > 0.0:
        W = W + regularisation_energy(kin, p)
    if p.resin_modulus_Pa > 0.0:
        W = W + resin_energy(F, p, kin.J, normal0)
    return W


def cauchy_from_piola(P, F, kin: Kinematics, thickness_m):
    """σ = P·Fᵀ/(c·J) [Pa]."""
    return P * F.T / (thickness_m * kin.J)


# ---------------------------------------------------------------------- incremental forms
INCREMENTS = ("log", "linear")


def strain_increments(kin: Kinematics, a_c, b_c, increment: str = "log"):
    """Yarn strain increments (Δε_α, Δε_γ, Δε_⊥) from committed vectors a_c, b_c to the trial state.

    "log": ln(ℓ_i/ℓ_i,c) — exact; the incremental route then equals the total form.
    "linear": d_c·sym(ΔF − I)·d_c with ΔF·ã_c = ã, ΔF·b̃_c = b̃ (first order in the step).
    """
    la_c, lb_c = norm(a_c), norm(b_c)
    lp_c = cross_norm(a_c, b_c) / la_c
    if increment == "log":
        return (ufl.ln(kin.la / la_c), ufl.ln(kin.lb / lb_c), ufl.ln(kin.lp / lp_c))
    checks.choice("increment", increment, INCREMENTS)
    k_c = ufl.dot(a_c, b_c) / (la_c * la_c)
    n_c = (b_c - k_c * a_c) / lp_c
    dF_n = (kin.b - k_c * kin.a) / lp_c             # ΔF·n̂_c
    return (ufl.dot(a_c, kin.a) / (la_c * la_c) - 1.0,
            ufl.dot(b_c, kin.b) / (lb_c * lb_c) - 1.0,
            ufl.dot(n_c, dF_n) - 1.0)


def committed_strains(a_c, b_c, kin: Kinematics):
    """Log strains of the committed vectors relative to the reference."""
    la_c = norm(a_c)
    l_c = (la_c, norm(b_c), cross_norm(a_c, b_c) / la_c)
    return tuple(ufl.ln(l / l0) for l, l0 in zip(l_c, kin.lengths0))


def incremental_forces(kin: Kinematics, p: FabricParams, a_c, b_c, T_c, increment="log"):
    """Trial yarn forces T = T_c + Ẽ_i(ε_mid)·Δε_i (Eqs. 31–32 route, one force per family)."""
    de = strain_increments(kin, a_c, b_c, increment)
    e_c = committed_strains(a_c, b_c, kin)
    e_mid = tuple(ec + 0.5 * d for ec, d in zip(e_c, de))
    E = yarn_rigidities(e_mid, p)
    return tuple(T_c[i] + E[i] * de[i] for i in range(3))


def eq25_voigt(kin: Kinematics, p: FabricParams, E_perp, frame):
    """Eq. 25 as a 3×3 UFL matrix on (ε11, ε22, 2ε12) in the basis ``frame`` = (e1, e2) [Pa]."""
    e1, e2 = frame

    def v(d):
        d1, d2 = ufl.dot(d, e1), ufl.dot(d, e2)
        return ufl.as_vector([d1 * d1, d2 * d2, d1 * d2])
    terms = ((p.warp_rigidity_N * kin.la, v(kin.da)), (p.weft_rigidity_N * kin.lb, v(kin.db)),
             (E_perp * kin.lp, v(kin.n)))
    return sum(k * ufl.outer(w, w) for k, w in terms) / (p.thickness_m * kin.A)


def single_frame_stress(kin: Kinematics, p: FabricParams, a_c, b_c, s_c):
    """Single-frame VUMAT port: stress components s (σ11, σ22, σ12) [Pa] stored in the ã-frame and
    advanced by Eq. 25 × the linear strain increment in that frame; all families turn with ã.

    Returns (s_trial components as a UFL 3-vector, the Cauchy stress tensor)."""
    la_c = norm(a_c)
    lp_c = cross_norm(a_c, b_c) / la_c
    k_c = ufl.dot(a_c, b_c) / (la_c * la_c)
    e1, e2 = a_c / la_c, (b_c - k_c * a_c) / lp_c
    f1, f2 = kin.a / la_c, (kin.b - k_c * kin.a) / lp_c        # ΔF·e1, ΔF·e2
    de = ufl.as_vector([ufl.dot(e1, f1) - 1.0, ufl.dot(e2, f2) - 1.0,
                        ufl.dot(e1, f2) + ufl.dot(e2, f1)])
    eps = kin.eps
    E_perp = shear_yarn_rigidity(eps[2], p.shear_yarn)
    (g1, g2), _ = kin.frame()
    C = eq25_voigt(kin, p, E_perp, (g1, g2))
    s = s_c + C * de
    sig = s[0] * ufl.outer(g1, g1) + s[1] * ufl.outer(g2, g2) + s[2] * (
        ufl.outer(g1, g2) + ufl.outer(g2, g1))
    return s, sig


def frame_piola(kin: Kinematics, s, thickness_m):
    """P = c·J·σ·F⁻ᵀ for σ given by components s in the current ã-frame [N/m]."""
    (g1, g2), (r1, r2) = kin.frame()
    P = s[0] * ufl.outer(g1, r1) + s[1] * ufl.outer(g2, r2) + s[2] * (
        ufl.outer(g1, r2) + ufl.outer(g2, r1))
    return thickness_m * kin.J * P


# ----------------------------------------------------------------------- orthotropic reference
def polar_rotation_2d(F):
    """Rotation R of the polar decomposition F = R·U of a 2×2 F (det F > 0)."""
    c = F[0, 0] + F[1, 1]
    s = F[1, 0] - F[0, 1]
    r = ufl.sqrt(c * c + s * s)
    c, s = c / r, s / r
    return ufl.as_matrix([[c, -s], [s, c]])


def orthotropic_update(F, F_c, s_c, e_c, q: OrthotropicParams):
    """Hypoelastic orthotropic law, axes turned by R (Green–Naghdi), midpoint rule, 2D.

    D = sym((F − F_c)·F_mid⁻¹), strain increment in the mid-step axes Q_mid = R(F_mid)·Q0,
    s = s_c + Q·Δε (plane stress), σ = Q(F)·s·Q(F)ᵀ. Returns (s, e, σ, axes Q(F))
    with s, e the stress [Pa] and accumulated strain in the axes as (11, 22, 12 / 2·12) vectors.
    """
    th = math.radians(q.axis_angle_deg)
    Q0 = ufl.as_matrix([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    F_mid = 0.5 * (F + F_c)
    D = ufl.sym((F - F_c) * ufl.inv(F_mid))
    Qm = polar_rotation_2d(F_mid) * Q0
    d = Qm.T * D * Qm
    de = ufl.as_vector([d[0, 0], d[1, 1], 2.0 * d[0, 1]])
    Cm = ufl.as_matrix(q.stiffness().tolist())
    s = s_c + Cm * de
    e = e_c + de
    Qn = polar_rotation_2d(F) * Q0
    sig_axes = ufl.as_matrix([[s[0], s[2]], [s[2], s[1]]])
    sig = Qn * sig_axes * Qn.T
    return s, e, sig, Qn


def orthotropic_piola(F, sig, thickness_m):
    """P = c·det F·σ·F⁻ᵀ [N/m] (2D)."""
    return thickness_m * ufl.det(F) * sig * ufl.inv(F).T


def angle_of_perp_strain(eps_perp, sin_theta0=1.0):
    """Yarn angle [deg] that a pure trellis reaches at fictitious-yarn strain ε_⊥ (numpy/float)."""
    import numpy as np
    return np.degrees(np.arcsin(np.clip(sin_theta0 * np.exp(eps_perp), -1.0, 1.0)))
