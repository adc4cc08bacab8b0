"""Bias extension of the dry preform (paper Section 3, case 3; Figs. 12–14).

A 203.2 × 406.4 mm sheet of Table 1 yarns at ±45° to the pull, E_M = 0, clamped at both ends
(bottom fixed, top pulled along y by d; u_x = 0 on both clamps), sides free. Ẽb follows the
jamming law: 15 N before the jamming yarn angle θ_j = asin(w/s) = asin(5.33/6.40) ≈ 56.4°,
2e4 N after (a tangent rigidity, switched on the fictitious-yarn strain ε⊥ = ln sin θ_j).
Displacement control to 25 % elongation (d/H) with the SNES solver, adaptive steps and an
extrapolating predictor. The dry fabric's tangent is singular in shear at orthogonal yarns, so
a small G_reg (``shear_reg_N_per_m``) gives it a first-order shear stiffness.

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
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Optional

import numpy as np
import ufl
import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI

from .. import compat, meshing, params as P, post, yarn_bending
from ..material import FabricMaterial
from ..solvers import LINEAR_SOLVERS, SNESProblem, solve_load_path
from .common import (ReactionForce, add_linear_solver_argument, facet_dofs, fix_component,
                     hold_out_of_plane, symmetric_solve)

NAME = "bias-extension"
SUMMARY = "bias extension of the dry preform: centre yarn angle vs elongation, jamming, zones"

MESH_KINDS = ("aligned", "axis-quad", "axis-tri", "unstructured")
DEFAULT_STOPS = (0.05, 0.10, 0.12, 0.15, 0.20, 0.25)
#: G_reg [N/m] of the default run. Its effect on the centre angle is below 1e-3° (measured,
#: docs/bias_extension.md); on the clamp force 0.3 % at 12 % elongation, less later.
DEFAULT_SHEAR_REG_N_PER_M = 1.0
CORNER_RADIUS_M = 0.02          # max_yarn_strain_interior leaves out this radius at the corners


def kinematic_angle_deg(elongation, length_m=0.4064, width_m=0.2032):
    """Pin-jointed centre yarn angle [deg] θ = 2·acos((D + d)/(√2·D)), D = H − W, d = e·H;
    NaN past the kinematic limit."""
    e = np.asarray(elongation, dtype=float)
    D = length_m - width_m
    c = (D + e * length_m) / (math.sqrt(2.0) * D)
    with np.errstate(invalid="ignore"):
        return np.where(c <= 1.0, np.degrees(2.0 * np.arccos(np.minimum(c, 1.0))), np.nan)


def kinematic_limit(length_m=0.4064, width_m=0.2032) -> float:
    """Elongation d/H at which the pin-jointed centre angle reaches 0: (√2 − 1)·D/H."""
    return (math.sqrt(2.0) - 1.0) * (length_m - width_m) / length_m


def kinematic_elongation(angle_deg, length_m=0.4064, width_m=0.2032) -> float:
    """Elongation d/H at which the pin-jointed centre angle equals ``angle_deg``."""
    D = length_m - width_m
    return (math.sqrt(2.0) * D * math.cos(math.radians(angle_deg) / 2.0) - D) / length_m


def _finite_or_none(x):
    x = float(x)
    return x if math.isfinite(x) else None


@dataclasses.dataclass
class BiasConfig:
    """One bias-extension run (SI; elongation = d/H).

    Mesh: width_m, length_m (H > W), mesh_kind (meshes/bias_specimen.py), h_m, quarter;
    embed "plane" (2D mesh, the default: the scene is in-plane) or "surface" (the same specimen as
    a surface mesh in 3D, gdim 3, the law's surface form, u_z held at 0: for the study).
    mesh_angle_deg: None (the aligned lattice along the yarns, ±45°) or the angle [deg] of the
    aligned kind's lattice to the pull while the yarns stay at ±45°: a mesh rotated against the
    yarns, for the study (the lattice needs even counts: e.g. 30, 35, 44, 50 at h = 6.4 mm).
    Discretisation: element_degree 1 | 2 (vector Lagrange), quadrature_degree None (material
    default: 1 point on P1, 2×2 on Q1) or 1..8 (1 on Q1: reduced 1-point integration).
    Law: jamming (False: constant Ẽb = before_N), before_N, after_N [N], jamming_angle_deg,
    transition_deg (tanh blend about θ_j; 0: the sharp switch), shear_reg_N_per_m (G_reg [N/m]),
    form "total" | "incremental" | "single-frame" (the last for the study: it stalls at ~2 %
    elongation).
    Load path: elongation (final d/H), stops (elongations landed on exactly), dt0, dt_max;
    predictor: 0 none, 1 linear, 2 quadratic extrapolation (linear once points have jammed).
    Newton: stops at |R| < max(newton_atol_N, newton_force_rtol·|clamp force|) or
    |R| < newton_rtol·|R0|, at most max_it iterations; petsc_options passed to SNES;
    linear_solver "ldlt" (default: MUMPS LDLᵀ for the symmetric tangent of the total form, LU for
    the other forms) or "lu"; yarn_bending_Nm: in-plane yarn bending rigidity B [N·m] >= 0
    (fabric_dolfinx.yarn_bending; 0, the default: none, the law as published).
    """
    width_m: float = 0.2032
    length_m: float = 0.4064
    mesh_kind: str = "aligned"
    h_m: float = 0.0128
    quarter: bool = False
    embed: str = "plane"
    mesh_angle_deg: Optional[float] = None
    element_degree: int = 1
    quadrature_degree: Optional[int] = None
    jamming: bool = True
    before_N: float = 15.0
    after_N: float = 2.0e4
    jamming_angle_deg: float = P.TABLE1_JAMMING_ANGLE_DEG
    transition_deg: float = 0.0
    shear_reg_N_per_m: float = DEFAULT_SHEAR_REG_N_PER_M
    form: str = "total"
    elongation: float = 0.25
    stops: tuple = DEFAULT_STOPS
    dt0: float = 0.01
    dt_max: float = 0.02
    predictor: int = 2
    centre_radius_m: float = 0.02
    newton_rtol: float = 1e-10
    newton_atol_N: float = 1.5e-5
    newton_force_rtol: float = 1e-4
    max_it: int = 25
    petsc_options: Optional[dict] = None
    linear_solver: str = "ldlt"
    yarn_bending_Nm: float = 0.0

    def validate(self) -> "BiasConfig":
        """ValueError naming the bad field and its allowed range (before any work)."""
        def num(name, lo, hi, lo_open=True, hi_open=True):
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) \
                and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
            if not ok:
                raise ValueError(f"{name} must be in {'(' if lo_open else '['}{lo}, {hi}"
                                 f"{')' if hi_open else ']'}, got {v!r}")

        def integer(name, lo, hi):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {v!r}")
        num("width_m", 0.0, 1e3)
        num("length_m", self.width_m, 1e3)
        num("h_m", 0.0, 0.5 * self.width_m, hi_open=False)
        num("elongation", 0.0, 0.5, hi_open=False)
        num("before_N", 0.0, math.inf)
        num("after_N", 0.0, math.inf)
        num("jamming_angle_deg", 0.0, 90.0)
        num("transition_deg", 0.0, self.jamming_angle_deg, lo_open=False)
        num("shear_reg_N_per_m", 0.0, math.inf, lo_open=False)
        num("dt0", 0.0, 0.5, hi_open=False)
        num("dt_max", 0.0, 0.5, hi_open=False)
        num("centre_radius_m", 0.0, 0.5 * (self.length_m - self.width_m))
        num("newton_rtol", 0.0, 1.0)
        num("newton_atol_N", 0.0, 1e3)
        num("newton_force_rtol", 0.0, 1e-2, lo_open=False)
        if self.mesh_kind not in MESH_KINDS:
            raise ValueError(f"mesh_kind must be one of {MESH_KINDS}, got {self.mesh_kind!r}")
        if self.quarter not in (True, False):
            raise ValueError(f"quarter must be True or False, got {self.quarter!r}")
        if self.embed not in ("plane", "surface"):
            raise ValueError(f"embed must be 'plane' or 'surface', got {self.embed!r}")
        if self.mesh_angle_deg is not None:
            num("mesh_angle_deg", 10.0, 80.0)
            if self.mesh_kind != "aligned":
                raise ValueError(f"mesh_angle_deg applies to mesh_kind 'aligned' only, got "
                                 f"mesh_kind={self.mesh_kind!r}")
        integer("element_degree", 1, 2)
        if self.quadrature_degree is not None:
            integer("quadrature_degree", 1, 8)
        if self.form not in ("total", "incremental", "single-frame"):
            raise ValueError(f"form must be 'total', 'incremental' or 'single-frame', got "
                             f"{self.form!r}")
        integer("predictor", 0, 2)
        integer("max_it", 1, 1000)
        if self.linear_solver not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {LINEAR_SOLVERS}, got "
                             f"{self.linear_solver!r}")
        num("yarn_bending_Nm", 0.0, math.inf, lo_open=False)
        if self.petsc_options is not None and not isinstance(self.petsc_options, dict):
            raise ValueError(f"petsc_options must be None or a dict, got {self.petsc_options!r}")
        try:
            st = [float(s) for s in self.stops]
        except (TypeError, ValueError):
            st = None
        if st is None or any(not (0.0 < s <= self.elongation) for s in st) \
                or st != sorted(set(st)):
            raise ValueError(f"stops must be increasing elongations in (0, elongation="
                             f"{self.elongation}], got {self.stops!r}")
        return self

    def fabric(self) -> P.FabricParams:
        """Table 1 yarns, E_M = 0, Ẽb by the jamming law (or constant), G_reg."""
        sy = (P.JammingLaw(self.before_N, self.after_N, self.jamming_angle_deg,
                           self.transition_deg) if self.jamming else self.before_N)
        return P.table1_bias(shear_yarn=sy, shear_regularisation_N_per_m=self.shear_reg_N_per_m)

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["stops"] = [float(s) for s in self.stops]
        return d


class BiasExtension:
    """Mesh, material, boundary conditions, solver and measurements of one bias-extension run.

    ``solve()`` drives the load path and returns one row of measurements per converged step
    (see :meth:`measure`); ``cell_data()``/``zone_statistics()`` give the fields and zones.
    """

    def __init__(self, config: BiasConfig = None, comm=MPI.COMM_WORLD):
        self.cfg = cfg = (config or BiasConfig()).validate()
        self.comm = comm
        self.fab = cfg.fabric()
        W, H = cfg.width_m, cfg.length_m
        self.D = H - W
        self.sm = sm = meshing.bias_specimen(comm, width_m=W, length_m=H, mesh_kind=cfg.mesh_kind,
                                             h_m=cfg.h_m, quarter=cfg.quarter,
                                             gdim=3 if cfg.embed == "surface" else None,
                                             ghost_mode=yarn_bending.ghost_mode(cfg.yarn_bending_Nm),
                                             **({} if cfg.mesh_angle_deg is None
                                                else {"yarn_angle_deg": cfg.mesh_angle_deg}))
        mesh, ft, tags = sm.mesh, sm.facet_tags, sm.tags
        self.mesh = mesh
        gd = self.gdim = mesh.geometry.dim
        self.V = V = compat.functionspace(mesh, "Lagrange", cfg.element_degree, (gd,))
        self.u = u = dolfinx.fem.Function(V, name="displacement_m")
        s = float(np.hypot(*self.fab.warp0_m))          # yarn spacing, 6.4 mm
        r = 1.0 / math.sqrt(2.0)
        self.warp0 = (s * r, s * r)                       # warp at +45° to the pull (up-right)
        self.weft0 = (-s * r, s * r)                      # weft at −45° (up-left)
        self.mat = mat = FabricMaterial(mesh, self.fab, u, warp0=self.warp0, weft0=self.weft0,
                                        form=cfg.form, quadrature_degree=cfg.quadrature_degree,
                                        yarn_bending_Nm=cfg.yarn_bending_Nm)
        R = mat.internal_work(ufl.TestFunction(V))
        # Full model: bottom clamp fixed, top clamp u = (0, d). Quarter [0, W/2] x [0, H/2]:
        # u_x = 0 on x = 0, u_y = 0 on y = 0, top clamp u = (0, d/2) — an approximation: the
        # mirrors swap warp and weft (Table 1 is unbalanced and Ẽb acts across the warp only).
        top = tags["top_clamp"]
        bcs = [fix_component(V, facet_dofs(V, ft, top, 0), 0)[0]]
        bc_pull, self._pull = fix_component(V, facet_dofs(V, ft, top, 1), 1)
        bcs.append(bc_pull)
        if cfg.quarter:
            bcs.append(fix_component(V, facet_dofs(V, ft, tags["sym_x"], 0), 0)[0])
            bcs.append(fix_component(V, facet_dofs(V, ft, tags["sym_y"], 1), 1)[0])
            self._pull_factor = 0.5
        else:
            for c in (0, 1):
                bcs.append(fix_component(V, facet_dofs(V, ft, tags["bottom_clamp"], c), c)[0])
            self._pull_factor = 1.0
        if gd == 3:
            bcs.append(hold_out_of_plane(V))
        self.problem = SNESProblem(R, u, bcs, mat.tangent(R),
                                   force_scale_N=self.fab.warp_rigidity_N,
                                   rtol_abs=cfg.newton_atol_N / self.fab.warp_rigidity_N,
                                   rtol=cfg.newton_rtol, max_it=cfg.max_it,
                                   petsc_options=cfg.petsc_options,
                                   symmetric=symmetric_solve(cfg.linear_solver, mat))
        self._force = ReactionForce(mat, V, ft, top, 1)

        # ---- measurements (forms and expressions compiled once)
        x = ufl.SpatialCoordinate(mesh)
        dx = mat.dx
        self._theta = theta = mat.yarn_angle_deg()
        self._eps = mat.yarn_strains()
        disc = ufl.conditional(ufl.lt(x[0] ** 2 + x[1] ** 2, cfg.centre_radius_m ** 2), 1.0, 0.0)
        self._disc_angle = compat.form(disc * theta * dx)
        self._disc_area = self._sum(compat.form(disc * dx))
        self._disc_strains = [compat.form(disc * self._eps[i] * dx) for i in range(3)]
        zone1 = ufl.conditional(ufl.ge(abs(x[1]), abs(x[0]) + self.D / 2), 1.0, 0.0)
        self._zone1_angle = compat.form(zone1 * theta * dx)
        self._zone1_area = self._sum(compat.form(zone1 * dx))
        self._points = mat.qmap.compile(ufl.as_vector([self._eps[0], self._eps[1], self._eps[2],
                                                       theta]))
        X = compat.eval_expression(mat.qmap.compile(x), mesh, mat.qmap.owned_cells)
        X = X.reshape(-1, gd)
        ax, ay = np.abs(X[:, 0]), np.abs(X[:, 1])
        edge = sm.info.get("mesh_edge_m", cfg.h_m)
        self._zone1_inner = (ay - ax - self.D / 2) / math.sqrt(2.0) >= 2.0 * edge
        self._away = np.hypot(W / 2 - ax, H / 2 - ay) > CORNER_RADIUS_M
        self._dg0 = post.Projector(mesh, "DG0", dx=dx)
        self._dg0v = post.Projector(mesh, "DG0", (3,), dx=dx)
        self.angle_dg0 = dolfinx.fem.Function(self._dg0.V, name="yarn_angle_deg")
        self.strain_dg0 = dolfinx.fem.Function(self._dg0v.V, name="yarn_strains")
        self.zones_dg0 = dolfinx.fem.Function(self._dg0.V, name="zone_by_angle")
        if cfg.element_degree == 1:
            self.u_out = u
        else:                                       # XDMF needs the mesh's degree
            self.u_out = dolfinx.fem.Function(compat.functionspace(mesh, "Lagrange", 1, (gd,)),
                                              name="displacement_m")
        self._cells = self._cell_geometry()
        self.rows: list = []
        self.history: list = []
        self.num_cells = comm.allreduce(compat.num_owned_cells(mesh), op=MPI.SUM)
        self.num_dofs = V.dofmap.index_map.size_global * V.dofmap.index_map_bs

    # --------------------------------------------------------------------------- measurements
    def _sum(self, form) -> float:
        return self.comm.allreduce(dolfinx.fem.assemble_scalar(form), op=MPI.SUM)

    def _max(self, a) -> float:
        return self.comm.allreduce(float(a), op=MPI.MAX)

    def centre_angle_deg(self) -> float:
        """Mean yarn angle over the reference disc r < centre_radius_m at the centre [deg]."""
        return self._sum(self._disc_angle) / self._disc_area

    def clamp_force_N(self) -> float:
        """Pull on the top clamp of the whole specimen [N] (twice the quarter model's)."""
        return self._force() / self._pull_factor

    def point_values(self) -> np.ndarray:
        """(ε_α, ε_γ, ε_⊥, θ [deg]) at the owned quadrature points, shape (n, 4)."""
        vals = compat.eval_expression(self._points, self.mesh, self.mat.qmap.owned_cells)
        return vals.reshape(-1, 4)

    def measure(self, elongation) -> dict:
        """Centre angle and strains, clamp force, yarn strains, zone I angle now."""
        v = self.point_values()
        cfg = self.cfg
        ey = np.abs(v[:, :2]).max(axis=1)
        njam = int((v[:, 2] < self.fab.shear_yarn.jamming_strain).sum()) if cfg.jamming else 0
        njam, npts = self.comm.allreduce(np.array([njam, len(v)]), op=MPI.SUM)
        return {"elongation": float(elongation),
                "kinematic_angle_deg": _finite_or_none(kinematic_angle_deg(
                    elongation, cfg.length_m, cfg.width_m)),
                "centre_angle_deg": self.centre_angle_deg(),
                "centre_strains": [self._sum(f) / self._disc_area for f in self._disc_strains],
                "clamp_force_N": self.clamp_force_N(),
                "max_yarn_strain": self._max(ey.max(initial=0.0)),
                "max_yarn_strain_interior": self._max(ey[self._away].max(initial=0.0)),
                "min_yarn_angle_deg": -self._max(-v[:, 3].min(initial=np.inf)),
                "jammed_fraction": float(njam / npts),
                "zone1_mean_angle_deg": self._sum(self._zone1_angle) / self._zone1_area,
                "zone1_max_deviation_deg": self._max(
                    np.abs(v[self._zone1_inner, 3] - 90.0).max(initial=0.0))}

    def _cell_geometry(self):
        """Owned cells: reference centroids (n, 2) and areas (n,)."""
        V0 = self._dg0.V
        w = ufl.TestFunction(V0)
        x = ufl.SpatialCoordinate(self.mesh)
        nloc = compat.num_owned_cells(self.mesh)
        c0 = compat.cell_dofs(V0)[:nloc, 0]
        vals = []
        for f in (w * ufl.dx, x[0] * w * ufl.dx, x[1] * w * ufl.dx):
            b = dolfinx.fem.petsc.assemble_vector(compat.form(f))
            vals.append(b.array_r[c0].copy())
            b.destroy()
        return c0, np.stack([vals[1] / vals[0], vals[2] / vals[0]], axis=1), vals[0]

    def zones_by_position(self, centroids) -> np.ndarray:
        """1, 2, 3 (zones I, II, III of the pin-jointed net) from reference centroids."""
        ax, ay = np.abs(centroids[:, 0]), np.abs(centroids[:, 1])
        return np.where(ay >= ax + self.D / 2, 1, np.where(ax + ay < self.D / 2, 3, 2))

    @staticmethod
    def zones_by_angle(angle_deg, centre_angle_deg) -> np.ndarray:
        """1, 2, 3 by shear γ = 90° − θ: γ < γ_c/4 (I), γ > 3γ_c/4 (III), else II."""
        gc = 90.0 - centre_angle_deg
        g = 90.0 - np.asarray(angle_deg)
        return np.where(g < gc / 4, 1, np.where(g > 3 * gc / 4, 3, 2))

    def update_fields(self):
        """DG0 cell averages of yarn angle, strains and the zones by angle (XDMF and plots)."""
        self._dg0(self._theta, out=self.angle_dg0)
        self._dg0v(self._eps, out=self.strain_dg0)
        c0 = self._cells[0]
        self.zones_dg0.x.array[c0] = self.zones_by_angle(self.angle_dg0.x.array[c0],
                                                         self.centre_angle_deg())
        self.zones_dg0.x.scatter_forward()
        if self.u_out is not self.u:
            self.u_out.interpolate(self.u)

    def cell_data(self):
        """(reference centroids, areas, DG0 yarn angle, deformed vertex polygons (n, k, 2)) of
        all cells, gathered on rank 0 (None elsewhere). Call update_fields() first."""
        c0, cen, area = self._cells
        nloc = len(c0)
        ang = self.angle_dg0.x.array[c0]
        gdm = compat.mesh_geometry_dofmap(self.mesh)[:nloc]
        X = self.mesh.geometry.x[:, :2][gdm]
        cd = compat.cell_dofs(self.V)[:nloc, :gdm.shape[1]]   # vertex dofs, geometry order
        poly = X + self.u.x.array.reshape(-1, self.gdim)[cd][..., :2]
        if poly.shape[1] == 4:                               # tensor-product -> polygon order
            poly = poly[:, [0, 1, 3, 2]]
        g = self.comm.gather((cen, area, ang, poly), root=0)
        if self.comm.rank != 0:
            return None
        return tuple(np.concatenate([p[i] for p in g]) for i in range(4))

    def zone_statistics(self, data, centre_angle_deg) -> dict:
        """Areas [m², of the whole specimen] and mean angles [deg] of zones I, II, III by
        reference position and by angle; ``data`` from cell_data() (rank 0, not collective)."""
        cen, area, ang, _ = data
        centre = centre_angle_deg
        scale = 4.0 if self.cfg.quarter else 1.0
        out = {}
        for name, z in (("by_position", self.zones_by_position(cen)),
                        ("by_angle", self.zones_by_angle(ang, centre))):
            out[name] = {}
            for k, roman in ((1, "I"), (2, "II"), (3, "III")):
                m = z == k
                a = float(area[m].sum())
                out[name][roman] = {
                    "area_m2": scale * a, "area_fraction": a / float(area.sum()),
                    "mean_angle_deg": float((area[m] * ang[m]).sum() / a) if a > 0 else None,
                    "min_angle_deg": float(ang[m].min()) if a > 0 else None,
                    "max_angle_deg": float(ang[m].max()) if a > 0 else None}
        W, H, D = self.cfg.width_m, self.cfg.length_m, self.D
        out["pin_jointed_areas_m2"] = {"I": W * W / 2, "II": W * H - W * W / 2 - D * D / 2,
                                       "III": D * D / 2}
        out["definition"] = ("by_position: reference pin-jointed zones, I |y| >= |x| + D/2, "
                             "III |x| + |y| < D/2, II the rest; by_angle: shear g = 90 - theta, "
                             "I g < g_c/4, III g > 3 g_c/4, II between, g_c = 90 - centre angle; "
                             "DG0 cell averages, reference areas")
        return out

    def hourglass_ratio(self) -> dict:
        """Q1 meshes: hourglass amplitude |Σ Γ_i u_i|/4 (Γ = ±1 at the vertices) over the
        largest edge difference of u in the cell, max and mean over cells (0 for any affine
        field, O(h) for a smooth one, O(1) for hourglass modes); None for triangles and Q2."""
        if self.mesh.topology.cell_type != dolfinx.mesh.CellType.quadrilateral \
                or self.cfg.element_degree != 1:
            return None
        nloc = compat.num_owned_cells(self.mesh)
        cd = compat.cell_dofs(self.V)[:nloc, :4]
        U = self.u.x.array.reshape(-1, self.gdim)[cd][..., :2]        # (n, 4, 2)
        gamma = np.array([1.0, -1.0, -1.0, 1.0])                      # dolfinx vertex order
        hg = np.linalg.norm(np.einsum("k,nkd->nd", gamma, U), axis=1) / 4.0
        # mean gradient scale from the edge differences
        du = np.linalg.norm(U[:, [1, 3]] - U[:, [0, 2]], axis=2).max(axis=1)
        dv = np.linalg.norm(U[:, [2, 3]] - U[:, [0, 1]], axis=2).max(axis=1)
        scale = np.maximum(np.maximum(du, dv), 1e-300)
        r = hg / scale
        n = self.comm.allreduce(len(r), op=MPI.SUM)
        return {"max": self._max(r.max(initial=0.0)),
                "mean": self.comm.allreduce(float(r.sum()), op=MPI.SUM) / n,
                "definition": "|sum_i Gamma_i u_i|/4 over the largest edge difference of u"}

    # -------------------------------------------------------------------------------- solving
    def solve(self, log=None, on_stop=None):
        """Load path to cfg.elongation, landing on every stop; one row per converged step.

        on_stop(elongation) runs after each stop is reached. Raises SolverFailure (solvers)
        if the stepper gives up; the rows so far stay in self.rows."""
        cfg = self.cfg
        u, mat, H = self.u, self.mat, cfg.length_m
        past = [(0.0, u.x.array.copy())]           # converged (t, u), newest last (<= 3)
        force, smooth = [0.0], [True]

        def set_load(t):
            self._pull.value = self._pull_factor * t * H
            # Newton: |R| < max(newton_atol_N, newton_force_rtol * last clamp force) [N]
            self.problem.snes.setTolerances(atol=max(cfg.newton_atol_N,
                                                     cfg.newton_force_rtol * force[0]))
            # predictor: Lagrange extrapolation through the last converged states, of order
            # cfg.predictor while the path is smooth, linear once points have jammed (the
            # switch of Ẽb puts kinks into the path, where a quadratic overshoots)
            order = cfg.predictor if smooth[0] else min(cfg.predictor, 1)
            if order and len(past) > 1 and t > past[-1][0]:
                pts = past[-(min(order, len(past) - 1) + 1):]
                ts = [p[0] for p in pts]
                u.x.array[:] = 0.0
                for i, (ti, ui) in enumerate(pts):
                    li = np.prod([(t - tj) / (ti - tj) for j, tj in enumerate(ts) if j != i])
                    u.x.array[:] += li * ui

        def commit(t):
            mat.commit()
            past.append((t, u.x.array.copy()))
            del past[:-3]

        def monitor(rec):
            row = self.measure(rec["t"])
            force[0] = abs(row["clamp_force_N"]) * self._pull_factor
            smooth[0] = smooth[0] and row["jammed_fraction"] == 0.0
            row.update(step=len(self.rows) + 1, iterations=rec["iterations"],
                       cutbacks=rec["cutbacks"], dt=rec["dt"], wall_time_s=rec["wall_time_s"])
            self.rows.append(row)

        t0, dt = 0.0, cfg.dt0
        stops = [float(s) for s in cfg.stops if s < cfg.elongation] + [cfg.elongation]
        for stop in stops:
            hist = solve_load_path(self.problem, set_load, stop, min(dt, stop - t0), t0=t0,
                                   dt_max=cfg.dt_max, on_commit=commit, monitor=monitor,
                                   log=log, quiet=log is None)
            self.history += hist
            # next segment: the step the stepper used before it clipped the last one
            prev, last = hist[max(len(hist) - 2, 0)], hist[-1]
            dt = prev["dt"] * (1.5 if prev["iterations"] <= 4 else 1.0)
            if last["iterations"] > 4:
                dt = min(dt, prev["dt"])
            t0 = stop
            if on_stop is not None:
                on_stop(stop)
        return self.rows

    def row_at(self, elongation, tol=1e-9) -> dict:
        """The recorded row at a stop."""
        for r in self.rows:
            if abs(r["elongation"] - elongation) < tol:
                return r
        raise KeyError(f"no converged step at elongation {elongation}")

    def config_dict(self) -> dict:
        """The configuration for results.json: mesh kind and size, element, integration, form."""
        cfg = self.cfg
        cell = self.mesh.topology.cell_type.name
        q = self.mat.qmap
        return {**cfg.as_dict(), "cell": cell, "num_cells": self.num_cells,
                "num_dofs": self.num_dofs,
                "element": f"P{cfg.element_degree} vector Lagrange on {cell}s"
                           + (" (surface in 3D)" if self.gdim == 3 else ""),
                "gdim": self.gdim,
                "integration": f"quadrature degree {q.degree}, {q.num_points} point(s) per cell",
                "mesh_info": {k: v for k, v in self.sm.info.items() if k != "params"},
                "warp0_m": list(self.warp0), "weft0_m": list(self.weft0),
                "boundary_conditions": ("quarter: u_x = 0 on x = 0, u_y = 0 on y = 0, top clamp "
                                        "u = (0, d/2)" if cfg.quarter else
                                        "bottom clamp u = 0, top clamp u = (0, d), sides free"),
                "centre_angle_definition": (f"mean yarn angle over the reference disc r < "
                                            f"{cfg.centre_radius_m} m at the centre"),
                "params": self.fab.as_dict(), "mpi_ranks": self.comm.size,
                "linear_solver": self.problem.linear_solver}


# ------------------------------------------------------------------------------------- plots
def plot_curves(rows, cfg: BiasConfig, path, title=""):
    """Centre angle (with the kinematic curve), clamp force and max yarn strain vs elongation."""
    plt = post.plt()
    e = np.array([0.0] + [r["elongation"] for r in rows])
    th = np.array([90.0] + [r["centre_angle_deg"] for r in rows])
    fc = np.array([0.0] + [r["clamp_force_N"] for r in rows])
    ey = np.array([0.0] + [r["max_yarn_strain"] for r in rows])
    ei = np.array([0.0] + [r["max_yarn_strain_interior"] for r in rows])
    lim = kinematic_limit(cfg.length_m, cfg.width_m)
    ek = np.linspace(0.0, lim, 400)
    fig, axs = plt.subplots(1, 3, figsize=(13.5, 4.2))
    ax = axs[0]
    ax.plot(100 * ek, kinematic_angle_deg(ek, cfg.length_m, cfg.width_m), "k-",
            label="pin-jointed kinematics")
    ax.plot(100 * e, th, "o-", ms=3, label="FE centre yarn angle")
    if cfg.jamming:
        ax.axhline(cfg.jamming_angle_deg, color="r", ls="--", lw=1,
                   label=f"θ_j = {cfg.jamming_angle_deg:.1f}°")
    ax.set_ylabel("centre yarn angle [deg]")
    ax.set_ylim(0, 95)
    axs[1].plot(100 * e, fc, "o-", ms=3)
    axs[1].set_ylabel("clamp force [N]")
    if fc.max() > 50 * max(fc[e <= 0.12].max(initial=0.0), 1e-9):
        axs[1].set_yscale("symlog", linthresh=1.0)
    axs[2].plot(100 * e, 100 * ey, "o-", ms=3, label="max, all points")
    axs[2].plot(100 * e, 100 * ei, "s-", ms=3,
                label=f"max, > {1000 * CORNER_RADIUS_M:.0f} mm from the clamp corners")
    axs[2].set_ylabel("max yarn strain |ε_α|, |ε_γ| [%]")
    for a in axs:
        a.axvline(100 * lim, color="k", ls=":", lw=1, label="kinematic limit" if a is not
                  axs[1] else None)
        a.set_xlabel("elongation d/H [%]")
    axs[0].legend(fontsize=8)
    axs[2].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_field(data, zones, stats, path, title=""):
    """Plan view of the deformed specimen: the yarn angle field, the zones by reference
    position (the pin-jointed net's) and the zones by angle; ``zones`` = (by position,
    by angle) per cell, 1/2/3 for I/II/III."""
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Patch
    plt = post.plt()
    _, _, ang, poly = data
    fig, axs = plt.subplots(1, 3, figsize=(14, 7.5))
    pc = PolyCollection(1000 * poly, array=ang, cmap="viridis", edgecolors="none")
    axs[0].add_collection(pc)
    fig.colorbar(pc, ax=axs[0], label="yarn angle [deg]", shrink=0.7)
    axs[0].set_title("yarn angle (cell averages)", fontsize=10)
    colours = np.array([[0.85, 0.85, 0.85], [0.35, 0.6, 0.9], [0.9, 0.45, 0.3]])
    for ax, z, key, name in ((axs[1], zones[0], "by_position", "by reference position"),
                             (axs[2], zones[1], "by_angle", "by yarn angle")):
        ax.add_collection(PolyCollection(1000 * poly, facecolors=colours[z - 1],
                                         edgecolors="none"))
        handles = []
        for k, zn in enumerate(("I", "II", "III")):
            st = stats[key][zn]
            text = (f"{zn}: {100 * st['area_fraction']:.0f} % of the area, mean "
                    f"{st['mean_angle_deg']:.1f}°" if st["mean_angle_deg"] is not None
                    else f"{zn}: empty")
            handles.append(Patch(color=colours[k], label=text))
        ax.legend(handles=handles, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.07))
        ax.set_title(f"zones {name}: I grips, II, III centre", fontsize=10)
    for ax in axs:
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


# ------------------------------------------------------------------------------------ CLI scene
def add_arguments(p):
    p.add_argument("--mesh-kind", choices=MESH_KINDS, default="aligned",
                   help="specimen mesh (default aligned: element edges along both yarn families)")
    p.add_argument("--h-m", type=float, default=BiasConfig.h_m,
                   help=f"element size [m], default {BiasConfig.h_m} (the cheapest meeting the goal "
                        "in the study; the yarn spacing is 0.0064)")
    p.add_argument("--quarter", action="store_true",
                   help="quarter model with symmetry planes (an approximation, see the docs)")
    p.add_argument("--mesh-angle-deg", type=float, default=None,
                   help="aligned kind only: lattice angle to the pull [deg] while the yarns stay "
                        "at ±45° (a mesh rotated against the yarns; default: along the yarns)")
    p.add_argument("--embed", choices=("plane", "surface"), default="plane",
                   help="plane: 2D mesh (default: the scene is in-plane); surface: the same "
                        "specimen as a surface mesh in 3D (gdim 3, u_z held at 0)")
    p.add_argument("--degree", type=int, default=1, help="Lagrange degree 1 or 2, default 1")
    p.add_argument("--quadrature-degree", type=int, default=None,
                   help="quadrature degree (default: material default; 1 on quads = reduced)")
    p.add_argument("--no-jamming", action="store_true", help="constant Ẽb = 15 N")
    p.add_argument("--jamming-angle-deg", type=float, default=P.TABLE1_JAMMING_ANGLE_DEG,
                   help="jamming yarn angle [deg], default asin(5.33/6.40) = 56.4")
    p.add_argument("--after-N", type=float, default=2.0e4, help="Ẽb after jamming [N], 2e4")
    p.add_argument("--jamming-transition-deg", type=float, default=0.0,
                   help="blend the two rigidities smoothly (tanh about the jamming angle) over "
                        "about this yarn-angle width [deg], in [0, jamming angle); default 0: "
                        "the sharp switch. 0.25 lets the 1.25 mm mesh pass 18.8 %% "
                        "(docs/bias_extension.md)")
    p.add_argument("--shear-reg", type=float, default=DEFAULT_SHEAR_REG_N_PER_M,
                   help=f"G_reg [N/m], default {DEFAULT_SHEAR_REG_N_PER_M}")
    p.add_argument("--form", choices=("total", "incremental", "single-frame"), default="total")
    add_linear_solver_argument(p)
    p.add_argument("--yarn-bending-Nm", type=float, default=0.0,
                   help="in-plane yarn bending rigidity B [N·m] (default 0: none, the law as "
                        "published; see fabric_dolfinx.yarn_bending)")
    p.add_argument("--elongation", type=float, default=0.25, help="final d/H, default 0.25")
    p.add_argument("--dt0", type=float, default=0.01, help="first step in d/H, default 0.01")
    p.add_argument("--dt-max", type=float, default=0.02, help="largest step in d/H, default 0.02")


def config_from_args(args) -> BiasConfig:
    e = args.elongation
    if not (isinstance(e, float) and 0.0 < e <= 0.5):
        raise ValueError(f"--elongation must be in (0, 0.5], got {e!r}")
    return BiasConfig(mesh_kind=args.mesh_kind, h_m=args.h_m, quarter=args.quarter,
                      embed=args.embed, mesh_angle_deg=args.mesh_angle_deg,
                      element_degree=args.degree, quadrature_degree=args.quadrature_degree,
                      jamming=not args.no_jamming, jamming_angle_deg=args.jamming_angle_deg,
                      after_N=args.after_N, transition_deg=args.jamming_transition_deg,
                      shear_reg_N_per_m=args.shear_reg, form=args.form,
                      elongation=e, stops=tuple(s for s in DEFAULT_STOPS if s < e) + (e,),
                      dt0=args.dt0, dt_max=args.dt_max, linear_solver=args.linear_solver,
                      yarn_bending_Nm=args.yarn_bending_Nm)


def simulate(cfg: BiasConfig, out: Path, log=None, comm=MPI.COMM_WORLD) -> dict:
    """Run one configuration; write fields.xdmf and the two PNGs into ``out``; return results."""
    t_start = time.perf_counter()
    out = Path(out)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    say = log or (lambda s: None)
    case = BiasExtension(cfg, comm)
    say(f"{case.num_cells} cells, {case.num_dofs} dofs, {case.config_dict()['integration']}")
    xf = compat.xdmf_file(comm, out / "fields.xdmf")
    xf.write_mesh(case.mesh)

    def on_stop(e):
        case.update_fields()
        for f in (case.u_out, case.angle_dg0, case.strain_dg0, case.zones_dg0):
            xf.write_function(f, e)
        r = case.rows[-1]
        k = r["kinematic_angle_deg"]
        kin = "past the kinematic limit" if k is None else f"pin-jointed {k:.3f}°"
        say(f"d/H = {100 * e:4.1f} %: centre angle {r['centre_angle_deg']:.3f}° ({kin}), "
            f"clamp force {r['clamp_force_N']:.4g} N, "
            f"max yarn strain {r['max_yarn_strain']:.3g}, zone I {r['zone1_mean_angle_deg']:.2f}°")

    t_solve = time.perf_counter()
    try:
        # one line per load step (d/H as the load t), so that long runs show their progress
        rows = case.solve(log=(lambda m: say(f"  {m}")) if log else None, on_stop=on_stop)
    finally:
        xf.close()
    solve_time = time.perf_counter() - t_solve
    centre = case.centre_angle_deg()
    data = case.cell_data()
    stats = None
    e = rows[-1]["elongation"]
    title = (f"bias extension, {cfg.mesh_kind}{' quarter' if cfg.quarter else ''} mesh, "
             f"h = {1000 * cfg.h_m:.1f} mm, "
             f"{'jamming' if cfg.jamming else 'no jamming'}, d/H = {100 * e:.0f} %")
    if comm.rank == 0:
        stats = case.zone_statistics(data, centre)
        plot_curves(rows, cfg, out / "centre_angle_force_strain.png", title)
        zones = (case.zones_by_position(data[0]), case.zones_by_angle(data[2], centre))
        plot_field(data, zones, stats, out / "yarn_angle_zones.png", title)
    stats = comm.bcast(stats, root=0)
    its = [r["iterations"] for r in rows]
    at = {f"{100 * s:g}%": case.row_at(s) for s in cfg.stops}
    return {"config": case.config_dict(), "steps": rows, "at_stops": at, "zones_final": stats,
            "hourglass_ratio": case.hourglass_ratio(),
            "kinematic_limit_elongation": kinematic_limit(cfg.length_m, cfg.width_m),
            "kinematic_jamming_elongation": kinematic_elongation(
                cfg.jamming_angle_deg, cfg.length_m, cfg.width_m),
            "no_slip_note": ("the model has no inter-yarn slip: past jamming and past the "
                             "kinematic limit the elongation is taken by yarn strain"),
            "newton_iterations_total": int(sum(its)), "num_steps": len(rows),
            "newton_iterations_per_step": float(np.mean(its)),
            "cutbacks_total": int(sum(r["cutbacks"] for r in rows)),
            "solve_wall_time_s": solve_time, "wall_time_s": time.perf_counter() - t_start,
            "files": ["results.json", "centre_angle_force_strain.png", "yarn_angle_zones.png",
                      "fields.xdmf", "fields.h5"]}


def run(args, out, log):
    return simulate(config_from_args(args), out, log)


# ------------------------------------------------------------------- speed/accuracy study
#: Study of the mesh and integration choices before jamming (the kinematic curve is the
#: reference): error = |centre angle − pin-jointed angle| at 15 % elongation [deg].
_STUDY_BASE = {"no_jamming": True, "elongation": 0.15}
STUDY = {
    "goal": 1.0,
    "error": "|centre yarn angle − kinematic curve| at 15 % elongation, jamming off [deg]",
    "quick": [{**_STUDY_BASE, "h_m": 0.0128},
              {**_STUDY_BASE, "h_m": 0.0128, "mesh_kind": "axis-quad"}],
    "full": [{**_STUDY_BASE, "h_m": h, "mesh_kind": k, "degree": d, **q}
             for h in (0.0128, 0.0064, 0.0032)
             for k in ("aligned", "axis-quad", "axis-tri", "unstructured")
             for d in (1, 2)
             for q in ({}, {"quadrature_degree": 1})
             if not (k == "aligned" and d == 2)]
            + [{**_STUDY_BASE, "h_m": h, "quarter": True} for h in (0.0128, 0.0064)]    # full vs quarter
            + [{**_STUDY_BASE, "h_m": h, "embed": "surface"} for h in (0.0128, 0.0064)]   # 2D vs 3D
            + [{**_STUDY_BASE, "h_m": 0.0064, "mesh_angle_deg": a} for a in (44.0, 35.0, 30.0)]  # rotated
            + [{**_STUDY_BASE, "h_m": 0.0128, "form": f} for f in ("incremental", "single-frame")],
    #: the quarter model is an approximation (issue 5: the mirror planes swap warp and weft);
    #: the surface in 3D is more than an in-plane scene needs: shown, never a default
    "never_default": [{"quarter": True}, {"embed": "surface"}],
}


def metrics(res: dict):
    """(error [deg], status): locking shows as an error of several degrees."""
    row = res["at_stops"]["15%"]
    if row is None or row.get("kinematic_angle_deg") is None:
        return None, "diverged"
    err = abs(row["centre_angle_deg"] - row["kinematic_angle_deg"])
    hg = res.get("hourglass_ratio")
    if hg and hg["mean"] > 0.1:
        return err, "hourglass"
    return err, ("locked" if err > 5.0 else "ok")
