"""Materials bound to a mesh: the law + its quadrature state, handed to the user's UFL forms.

Usage inside any dolfinx script (u a vector Function, v a test function)::

    mat = FabricMaterial(mesh, params.table1_shear(), u)
    R = mat.internal_work(v) - external_work          # residual, N·m
    J = ufl.derivative(R, u, du)                     # consistent tangent
    ...  after each converged load step:  mat.commit()

``mat.dx`` is the measure at the material's quadrature degree (use it for every integral that
reads quadrature data); ``mat.cauchy`` [Pa] and ``mat.piola`` [N/m] are UFL expressions.
"""
from __future__ import annotations

import logging

import numpy as np
import ufl
import dolfinx
from mpi4py import MPI

from . import checks, compat, energies, law
from .params import FabricParams, OrthotropicParams, check_yarn_vectors
from .quadrature import QuadratureMap

log = logging.getLogger("fabric_dolfinx")

FORMS = ("total", "incremental", "single-frame")


def default_quadrature_degree(V) -> int:
    """2×2 Gauss for Q1, one point for P1 triangles; 2p (quads) / 2(p−1) (simplices) in general."""
    p = compat.element_degree(V)
    cell = V.mesh.ufl_cell().cellname()
    if cell in ("quadrilateral", "hexahedron"):
        return 2 * p
    return max(1, 2 * (p - 1))


class _StateMaterial:
    """Committed quadrature state + the compiled trial expressions that replace it on commit."""

    def __init__(self, mesh, u, quadrature_degree):
        if not isinstance(u, dolfinx.fem.Function):
            raise ValueError(f"u must be a dolfinx Function (the displacement), got "
                             f"{type(u).__name__}")
        if u.function_space.mesh is not mesh:
            raise ValueError("u must live on the material's mesh: its function space is on "
                             "another mesh")
        self.mesh = mesh
        self.u = u
        V = u.function_space
        if quadrature_degree is None:
            quadrature_degree = default_quadrature_degree(V)
        self.qmap = QuadratureMap(mesh, quadrature_degree)
        self.dx = self.qmap.dx
        self._updates = []          # committed state Functions, in the order of self._trial
        self.F = ufl.Identity(mesh.geometry.dim) + ufl.grad(u)

    def _state(self, shape, name, trial_expr):
        """A committed state Function and the trial expression that is committed into it."""
        f = self.qmap.function(shape, name)
        self._pending.append((f, trial_expr))
        return f

    def _compile_updates(self):
        """One Expression for all trial state values (stacked), compiled once."""
        self._updates = [f for f, _ in self._pending]
        comps = []
        for f, expr in self._pending:
            shape = tuple(f.ufl_shape)
            if shape == ():
                comps.append(expr)
            elif len(shape) == 1:
                comps += [expr[i] for i in range(shape[0])]
            else:
                comps += [expr[i, j] for i in range(shape[0]) for j in range(shape[1])]
        self._sizes = [int(np.prod(f.ufl_shape)) if f.ufl_shape else 1 for f in self._updates]
        self._trial = self.qmap.compile(ufl.as_vector(comps)) if comps else None
        self._pending = []

    def commit(self, check_finite=True):
        """Accept the current u: the trial state becomes the committed state.

        All trial values are evaluated first (one compiled Expression) and copied only when all
        are finite, so a failed state never corrupts the committed one (ValueError instead).
        ``check_finite=False`` skips that test and its collective (an explicit solver commits
        every step and checks its own state for non-finite values)."""
        if self._trial is None:
            return
        vals = self.qmap.eval(self._trial)                   # (n_owned_points, sum of sizes)
        ok = (not check_finite) or self.mesh.comm.allreduce(bool(np.all(np.isfinite(vals))),
                                                            op=MPI.LAND)
        if not ok:
            bad = [f.name for f, c in zip(self._updates, np.split(vals, np.cumsum(self._sizes)[:-1], axis=1))
                   if not np.all(np.isfinite(c))]
            bad = self.mesh.comm.allreduce(bad, op=MPI.SUM)
            raise ValueError(f"commit refused: non-finite trial state in {sorted(set(bad))}")
        for f, c in zip(self._updates, np.split(vals, np.cumsum(self._sizes)[:-1], axis=1)):
            self.qmap.write(f, c)

    def revert(self):
        """Nothing to undo: trial values are functions of u, the committed state is untouched
        until :meth:`commit`. Restoring u restores the trial state."""

    def internal_work(self, v):
        """∫ P : ∇v dA over the reference mesh [N·m] (per unit virtual displacement), plus the
        variation of each facet energy the material has (bending options)."""
        W = ufl.inner(self.piola, ufl.grad(v)) * self.dx
        for E in self.facet_energies:
            W = W + ufl.derivative(E, self.u, v)
        return W

    #: the consistent tangent of internal_work is symmetric (the stress derives from a potential)
    tangent_is_symmetric = False
    #: energy forms [J] of the terms outside the quadrature state (fabric_dolfinx.energies)
    facet_energies = ()

    @property
    def bending(self):
        """The facet energies summed, a UFL form [J]; None without bending options."""
        if not self.facet_energies:
            return None
        E = self.facet_energies[0]
        for Ef in self.facet_energies[1:]:
            E = E + Ef
        return E

    def tangent(self, residual, du=None):
        """Consistent tangent of a residual form by ufl.derivative."""
        if du is None:
            du = ufl.TrialFunction(self.u.function_space)
        return ufl.derivative(residual, self.u, du)


class FabricMaterial(_StateMaterial):
    """The non-orthogonal law (Yu et al. 2002) on a 2D or surface (3D) mesh.

    mesh, u : dolfinx mesh and displacement Function [m] (vector, gdim components).
    params : FabricParams.
    warp0, weft0 : initial yarn vectors ã0, b̃0 [m] — constants, UFL expressions of x, or
        Lagrange/DG/quadrature Functions (default params.warp0_m, params.weft0_m).
    form : "total" (default; hyperelastic total form), "incremental" (Eqs. 31–32, one force per
        yarn family; ``increment`` "log" exact or "linear" first order), "single-frame" (the
        stored stress in one frame attached to ã, as a plain VUMAT port would).
    quadrature_degree : default 2×2 Gauss on Q1, 1 point on P1.
    Options the paper's law does not have (fabric_dolfinx.energies; 0 / "full": none):
    yarn_bending_Nm : in-plane yarn bending rigidity B [N·m] >= 0; yarn_bending_form "kink" (a
        plane or flat sheet) or "geodesic" (a curved surface: the kink in the tangent plane only).
    bending_Nm : the sheet's out-of-plane (hinge) bending rigidity [N·m] >= 0, surfaces only;
        bending_symmetry : (ds of a symmetry edge, unit normal of its plane) pairs, where the
        hinge and the geodesic yarn bending keep half of the kink with the mirror image.
    compression : "full" (the law), "none" or "softened" (warp and weft compression times
        ``softening`` in [0, 1]); the total form only.
    The facet energies' forms [J] are ``self.facet_energies``; internal_work includes their
    variations.
    """

    def __init__(self, mesh, params: FabricParams, u, warp0=None, weft0=None, form="total",
                 increment="log", quadrature_degree=None, yarn_bending_Nm=0.0,
                 yarn_bending_form="kink", bending_Nm=0.0, bending_symmetry=(),
                 compression="full", softening=0.0):
        if not isinstance(params, FabricParams):
            raise ValueError(f"params must be a FabricParams, got {type(params).__name__}")
        checks.choice("form", form, FORMS)
        checks.choice("increment", increment, law.INCREMENTS)
        checks.choice("compression", compression, law.COMPRESSION)
        softening = checks.number("softening", softening, 0.0, 1.0)
        if compression != "full" and form != "total":
            raise ValueError(f"compression={compression!r} is for form='total' (the stored yarn "
                             f"forces follow the published law); got form={form!r}")
        checks.choice("yarn_bending_form", yarn_bending_form, energies.YARN_BENDING_FORMS)
        self.yarn_bending_Nm = energies.check_rigidity(yarn_bending_Nm)
        self.bending_Nm = energies.check_rigidity(bending_Nm, "bending_Nm")
        gdim, tdim = mesh.geometry.dim, mesh.topology.dim
        if tdim != 2 or gdim not in (2, 3):
            raise ValueError(f"mesh must be 2D (gdim 2) or a surface in 3D (tdim 2, gdim 3), got tdim={tdim}, gdim={gdim}")
        if tuple(u.ufl_shape) != (gdim,):
            raise ValueError(f"u must be a vector Function with {gdim} components, got shape {u.ufl_shape}")
        if gdim == 2 and (self.bending_Nm > 0.0 or yarn_bending_form == "geodesic"):
            raise ValueError("bending_Nm > 0 and yarn_bending_form='geodesic' are for surface "
                             "meshes (gdim 3); a plane sheet has no out-of-plane bending")
        if self.yarn_bending_Nm > 0.0 or self.bending_Nm > 0.0:
            energies.check_ghosting(mesh)
        super().__init__(mesh, u, quadrature_degree)
        self.params, self.form, self.increment = params, form, increment
        self.compression, self.softening = compression, softening
        self.surface = gdim == 3
        self._pending = []
        q = self.qmap
        self.warp0 = q.function((gdim,), "warp0")
        self.weft0 = q.function((gdim,), "weft0")
        a_in = self._pad(params.warp0_m if warp0 is None else warp0, gdim, "warp0")
        b_in = self._pad(params.weft0_m if weft0 is None else weft0, gdim, "weft0")
        if (self.yarn_bending_Nm > 0.0 or self.bending_Nm > 0.0) and not (
                isinstance(a_in, np.ndarray) and isinstance(b_in, np.ndarray)):
            raise ValueError("yarn_bending_Nm > 0 or bending_Nm > 0 needs uniform initial yarn "
                             "vectors (warp0, weft0 as constants): the facet integral cannot "
                             "read quadrature data; leave them 0 with yarn-vector fields")
        q.set_from(self.warp0, a_in)
        q.set_from(self.weft0, b_in)
        self.normal0 = ufl.CellNormal(mesh) if self.surface else None
        self._validate_vectors()

        # Uniform initial vectors enter the forms as Constants (no per-point coefficient data
        # to pack: cheaper assembly); the quadrature copies above hold them for state and output.
        F = self.F
        if isinstance(a_in, np.ndarray) and isinstance(b_in, np.ndarray):
            a0 = dolfinx.fem.Constant(mesh, a_in.astype(compat.scalar_type()))
            b0 = dolfinx.fem.Constant(mesh, b_in.astype(compat.scalar_type()))
        else:
            a0, b0 = self.warp0, self.weft0
        self._a0, self._b0 = a0, b0
        kin = self.kin = law.Kinematics(F, a0, b0)
        c = params.thickness_m
        extra = ufl.zero((gdim, gdim))
        if params.shear_regularisation_N_per_m > 0.0:
            extra = extra + law.regularisation_piola(kin, params)
        if params.resin_modulus_Pa > 0.0:
            extra = extra + law.resin_piola(F, params, a0, b0, self.normal0)

        if form == "total":
            self.forces = law.yarn_forces(kin, params, compression, softening)
            yarn_P = law.yarn_piola(kin, self.forces)
            yarn_sigma = law.yarn_cauchy(kin, self.forces, c)
        else:
            a_c = self._state((gdim,), "warp", kin.a)
            b_c = self._state((gdim,), "weft", kin.b)
            q.set_from(a_c, self.warp0)
            q.set_from(b_c, self.weft0)
            self.warp_committed, self.weft_committed = a_c, b_c
            if form == "incremental":
                T_c = self.qmap.function((3,), "yarn_forces")
                self.forces = law.incremental_forces(kin, params, a_c, b_c, T_c, increment)
                self._pending.append((T_c, ufl.as_vector(self.forces)))
                self.forces_committed = T_c
                yarn_P = law.yarn_piola(kin, self.forces)
                yarn_sigma = law.yarn_cauchy(kin, self.forces, c)
            else:
                s_c = self.qmap.function((3,), "frame_stress")
                s, yarn_sigma = law.single_frame_stress(kin, params, a_c, b_c, s_c)
                self._pending.append((s_c, s))
                self.stress_committed = s_c
                yarn_P = law.frame_piola(kin, s, c)
                self.forces = None
        self.piola = yarn_P + extra
        self.facet_energies = self._facet_energies(u, a0, b0, a_in, b_in, yarn_bending_form,
                                                   bending_symmetry)
        self.cauchy = law.cauchy_from_piola(self.piola, F, kin, c)
        self.yarn_cauchy = yarn_sigma
        self._compile_updates()
        self._warn_singular()

    @property
    def tangent_is_symmetric(self) -> bool:
        """True for the total form: every family's force T_i(ε_i) makes δW the variation of
        W = Σ (ℓ_i0/A0)·∫ T_i(ε)·e^ε dε (and the resin and G_reg terms have potentials), so the
        consistent tangent is symmetric (SNESProblem may then use LDLᵀ). The incremental forms
        carry a stored stress: not a potential, not symmetric."""
        return self.form == "total"

    def _facet_energies(self, u, a0, b0, a_in, b_in, yarn_bending_form, symmetry):
        """The bending options' energy forms, in the order hinge, in-plane yarn bending."""
        out = []
        if self.bending_Nm > 0.0 or yarn_bending_form == "geodesic":
            t1, t2 = (tuple(float(x) for x in v / np.linalg.norm(v)) for v in (a_in, b_in)) \
                if isinstance(a_in, np.ndarray) else (None, None)
        if self.bending_Nm > 0.0:
            out.append(energies.hinge_bending_energy(u, self.bending_Nm, t1, t2, symmetry))
        if self.yarn_bending_Nm > 0.0:
            if yarn_bending_form == "geodesic":
                out.append(energies.surface_yarn_bending_energy(u, self.yarn_bending_Nm, t1, t2,
                                                                symmetry))
            else:
                out.append(energies.yarn_bending_energy(u, (a0, b0), self.yarn_bending_Nm))
        return tuple(out)

    @property
    def facet_bending_Nm(self) -> float:
        """The facet energies' rigidities summed [N·m] (for a stable-step bound; 0 without)."""
        return self.bending_Nm + self.yarn_bending_Nm

    def energy_form(self):
        """Stored energy [J]: the yarns' (total form, constant or sharp Ẽb) over the mesh plus
        the facet energies."""
        E = self.energy_density() * self.dx
        for Ef in self.facet_energies:
            E = E + Ef
        return E

    def membrane_stiffness(self):
        """Callable -> (n_owned_cells,) current membrane stiffness [N/m] for an explicit stable
        step, on P1 (one quadrature point per cell): max over the yarn families of
        (ℓ_i0/A0)·(Ẽ_i + |T_i|), with the material's own yarn forces T_i."""
        kin, p = self.kin, self.params
        T = self.forces if self.forces is not None else law.yarn_forces(kin, p)
        E = law.yarn_rigidities(kin.eps, p)
        l0 = kin.lengths0
        k = [(l0[i] / kin.A0) * (E[i] + abs(T[i])) for i in range(3)]
        expr = ufl.max_value(ufl.max_value(k[0], k[1]), k[2])
        q = self.qmap
        if q.num_points != 1:
            raise ValueError("membrane_stiffness expects one quadrature point per cell (P1 triangles)")
        compiled = q.compile(expr)
        f = q.function((), "membrane_stiffness")

        def evaluate():
            q.evaluate(compiled, f)
            return q.values(f)
        return evaluate

    def membrane_frequency_bound(self):
        """Callable rho [kg/m²] -> (n_owned_cells,) an upper bound of each P1 cell's largest
        membrane ω² [1/s²] under a lumped mass ρ·A/3 per node, for an explicit stable step.

        Per yarn family the cell's energy is a bar's along ã = F·ã0 (the law's ε = ln(ℓ/ℓ0),
        T = Ẽ·ε): its Hessian in the nodes is (g ⊗ g) ⊗ (A/A0)·[(Ẽ/ℓ)·d̂⊗d̂ + (T/ℓ)·(I − d̂⊗d̂)]
        with g_n = ∇φ_n·ã0 in the reference cell. So (3/ρ)·(λ_axial + λ_tension + λ_⊥): λ_axial of
        the warp's and the weft's axial terms (two rank-one terms, closed form, coupled by
        (g_a·g_b)·(d̂_a·d̂_b)), λ_tension of their tension terms (|T|, so compression too), λ_⊥ the
        fictitious shear yarn's taken as a bar along its reference pre-image b̃0 − (ã·b̃/|ã|²)·ã0.
        It follows the reference cell, not the current one: a sheared cell's short altitude does
        not lower it, its yarns' lengths do (tested against the dense eigenvalues of the
        energy's Hessian)."""
        kin, p = self.kin, self.params
        if self.qmap.num_points != 1:
            raise ValueError("membrane_frequency_bound expects one quadrature point per cell (P1 triangles)")
        T = self.forces if self.forces is not None else law.yarn_forces(kin, p)
        E = law.yarn_rigidities(kin.eps, p)
        Kinv = ufl.JacobianInverse(self.mesh)
        S = ufl.as_matrix([[2.0, 1.0], [1.0, 2.0]])     # Σ_n ∇φ̂_n ⊗ ∇φ̂_n on the reference triangle
        c0 = kin.b0 - kin.k * kin.a0

        def gram(x, y):                                  # Σ_n (∇φ_n·x)(∇φ_n·y)
            return ufl.dot(Kinv * x, S * (Kinv * y))

        gaa, gbb, gab = gram(kin.a0, kin.a0), gram(kin.b0, kin.b0), gram(kin.a0, kin.b0)
        gcc = gram(c0, c0)
        l = kin.lengths
        w = [1.0 / (kin.A0 * l[i]) for i in range(3)]     # (A/A0)/ℓ per cell area A

        def two_rank_one(al, be, ga2):                   # λ_max of al·u⊗u + be·v⊗v, (u·v)² al·be = ga2
            return 0.5 * (al + be + ufl.sqrt((al - be) ** 2 + 4.0 * ga2))

        ea, eb = E[0] * w[0], E[1] * w[1]
        ta, tb = abs(T[0]) * w[0], abs(T[1]) * w[1]
        axial = two_rank_one(ea * gaa, eb * gbb, ea * eb * (gab * kin.cos) ** 2)
        tension = two_rank_one(ta * gaa, tb * gbb, ta * tb * gab ** 2)
        perp = (E[2] + abs(T[2])) * w[2] * gcc
        q = self.qmap
        compiled = q.compile(3.0 * (axial + tension + perp))
        f = q.function((), "membrane_frequency_bound")

        def evaluate(rho):
            q.evaluate(compiled, f)
            return q.values(f) / float(rho)
        return evaluate

    def _pad(self, value, gdim, name):
        """A yarn vector as given: a constant (2 components on a 2D mesh; 2 or 3 on a surface,
        2 padded with z = 0), a UFL expression or a Function on the material's mesh."""
        if isinstance(value, (tuple, list, np.ndarray)):
            try:
                v = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be a vector of {gdim} numbers [m], got {value!r}") from None
            ok = v.ndim == 1 and (v.size == gdim or (gdim == 3 and v.size == 2))
            if not ok:
                raise ValueError(f"{name} must have {gdim} components [m]"
                                 + (" (or 2, padded with z = 0)" if gdim == 3 else "")
                                 + f", got shape {v.shape}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be finite, got {value!r}")
            return np.concatenate([v, np.zeros(gdim - v.size)]) if v.size < gdim else v
        if isinstance(value, ufl.core.expr.Expr):
            dom = compat.expr_domain(value)
            if dom is not None and dom is not self.mesh.ufl_domain():
                raise ValueError(f"{name} must live on the material's mesh: it is defined on "
                                 "another mesh")
            if tuple(value.ufl_shape) != (gdim,):
                raise ValueError(f"{name} must be a vector of {gdim} components, got UFL shape "
                                 f"{value.ufl_shape}")
            if isinstance(value, dolfinx.fem.Function):
                q = compat.quadrature_degree_of(value.function_space)
                if q is not None and q != self.qmap.degree:
                    raise ValueError(f"{name} is a quadrature Function of degree {q}; the "
                                     f"material's quadrature_degree is {self.qmap.degree}: use "
                                     "the same degree (or a Lagrange/DG Function)")
            return value
        raise ValueError(f"{name} must be a vector [m] (numbers, a UFL expression or a Function), "
                         f"got {type(value).__name__}")

    def _validate_vectors(self):
        q = self.qmap
        a = q.values(self.warp0)
        b = q.values(self.weft0)
        err = None
        try:
            if a.size:
                check_yarn_vectors(a, b, "warp0", "weft0")
        except ValueError as e:
            err = str(e)
        if err is None and self.surface and a.size:
            nrm = q.function((3,), "normal0")
            q.evaluate(q.compile(self.normal0), nrm)
            n = q.values(nrm)
            for name, v in (("warp0", a), ("weft0", b)):
                dev = np.abs(np.sum(v * n, axis=1)) / np.linalg.norm(v, axis=1)
                if dev.max() > 1e-6:
                    err = (f"{name} must be tangent to the surface mesh (|cos| to the normal "
                           f"<= 1e-6), got {dev.max():.3g}")
                    break
        errs = [e for e in self.mesh.comm.allgather(err) if e]
        if errs:
            raise ValueError(errs[0])

    def _warn_singular(self):
        p = self.params
        if p.resin_modulus_Pa == 0.0 and p.shear_regularisation_N_per_m == 0.0:
            a = self.qmap.values(self.warp0)
            b = self.qmap.values(self.weft0)
            cos = np.abs(np.sum(a * b, axis=1)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)) if a.size else np.ones(1)
            if self.mesh.comm.allreduce(float(cos.min()), op=MPI.MIN) < 1e-8:
                log.warning("FabricMaterial: E_M = 0 and shear_regularisation_N_per_m = 0 with "
                            "orthogonal yarns: the tangent of the undeformed fabric is singular "
                            "in shear; set a small shear_regularisation_N_per_m or use a load ramp")

    # ----------------------------------------------------------------- derived fields (UFL)
    def yarn_angle_deg(self):
        """Current angle between warp and weft [deg]."""
        return self.kin.yarn_angle_deg()

    def shear_angle_deg(self):
        """90° − yarn angle [deg]."""
        return self.kin.shear_angle_deg()

    def yarn_strains(self):
        """Log strains (ε_α, ε_γ, ε_⊥) of warp, weft and the fictitious yarn (UFL vector)."""
        return ufl.as_vector(self.kin.eps)

    def warp(self):
        """Current warp vector ã = F·ã0 [m]."""
        return self.kin.a

    def weft(self):
        """Current weft vector b̃ = F·b̃0 [m]."""
        return self.kin.b

    def energy_density(self):
        """Stored energy per reference area [J/m²] (total form; constant or sharp Ẽb)."""
        return law.total_energy(self.F, self._a0, self._b0, self.params, self.normal0,
                                self.compression, self.softening)


class OrthotropicMaterial(_StateMaterial):
    """Reference law: plane-stress orthotropic elasticity, axes turned by R (Green–Naghdi), 2D."""

    def __init__(self, mesh, params: OrthotropicParams, u, quadrature_degree=None):
        if not isinstance(params, OrthotropicParams):
            raise ValueError(f"params must be OrthotropicParams, got {type(params).__name__}")
        if mesh.geometry.dim != 2 or mesh.topology.dim != 2:
            raise ValueError("OrthotropicMaterial: mesh must be 2D (gdim 2, tdim 2)")
        super().__init__(mesh, u, quadrature_degree)
        self.params = params
        self._pending = []
        F = self.F
        F_c = self._state((2, 2), "F_committed", F)
        self.qmap.fill(F_c, np.eye(2))
        s_c = self.qmap.function((3,), "axis_stress")
        e_c = self.qmap.function((3,), "axis_strain")
        s, e, sig, Q = law.orthotropic_update(F, F_c, s_c, e_c, params)
        self._pending += [(s_c, s), (e_c, e)]
        self.axis_stress, self.axis_strain = s, e
        self.axes = Q
        self.cauchy = sig
        self.piola = law.orthotropic_piola(F, sig, params.thickness_m)
        self._compile_updates()

    def axis_vectors(self):
        """Current material axes (unit vectors), columns of R·Q0."""
        return self.axes[:, 0], self.axes[:, 1]
