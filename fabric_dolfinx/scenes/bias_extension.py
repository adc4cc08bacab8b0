"""Bias extension of the dry preform (paper Section 3, case 3; Figs. 12–14).

A 203.2 × 406.4 mm sheet of Table 1 yarns at ±45° to the pull, E_M = 0, clamped at both ends
(bottom fixed, top pulled along y by d), sides free. Ẽb follows the jamming law (15 N before the
jamming yarn angle θ_j = asin(w/s) ≈ 56.4°, 2e4 N after, a tangent rigidity). Displacement
control to 25 % elongation (d/H) with the SNES solver, adaptive steps and a linear predictor.

Reference (pin-jointed yarns, no slip): centre yarn angle θ = 2·acos((D + d)/(√2·D)), D = H − W,
which reaches 0 at d = (√2 − 1)·D (20.7 % for H = 2W). The model has no inter-yarn slip: past
jamming and past that limit the imposed elongation is taken by yarn strain, reported here.

Definitions used in every result:
- centre yarn angle: the mean of the yarn angle over the disc of reference radius
  ``centre_radius_m`` (default 20 mm) around the specimen centre, ∫_disc θ dA / ∫_disc dA,
  integrated at the material's quadrature points (zone III is homogeneous, so this is its value);
- zones (reference positions, the pin-jointed net's zones): I (grips) |y| ≥ |x| + D/2,
  III (centre) |x| + |y| < D/2, II the rest; and zones by angle at the end of the run:
  shear γ = 90° − θ below γ_c/4 (I), above 3γ_c/4 (III), between (II), γ_c the centre shear;
- max yarn strain: max |ε_α|, |ε_γ| (log strains of warp and weft) over all quadrature points.
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import ufl
import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI

from .. import compat, meshing, params as P, post
from ..material import FabricMaterial
from ..solvers import SNESProblem, solve_load_path
from .common import ReactionForce, facet_dofs, fix_component

NAME = "bias-extension"
SUMMARY = "bias extension of the dry preform: centre yarn angle vs elongation, jamming, zones"

MESH_KINDS = ("aligned", "axis-quad", "axis-tri", "unstructured")
DEFAULT_STOPS = (0.05, 0.10, 0.12, 0.15, 0.20, 0.25)
#: G_reg [N/m] of the default run: a first-order shear stiffness for the undeformed dry fabric
#: (Eq. 25 alone is singular in shear at orthogonal yarns). Measured effect on the centre angle:
#: see docs/bias_extension.md.
DEFAULT_SHEAR_REG_N_PER_M = 1.0


def kinematic_angle_deg(elongation, length_m=0.4064, width_m=0.2032):
    """Pin-jointed centre yarn angle [deg] θ = 2·acos((D + d)/(√2·D)), D = H − W, d = e·H;
    NaN past the kinematic limit e = (√2 − 1)·D/H."""
    e = np.asarray(elongation, dtype=float)
    D = length_m - width_m
    c = (D + e * length_m) / (math.sqrt(2.0) * D)
    with np.errstate(invalid="ignore"):
        return np.where(c <= 1.0, np.degrees(2.0 * np.arccos(np.minimum(c, 1.0))), np.nan)


def kinematic_limit(length_m=0.4064, width_m=0.2032) -> float:
    """Elongation d/H at which the pin-jointed centre angle reaches 0."""
    return (math.sqrt(2.0) - 1.0) * (length_m - width_m) / length_m


def kinematic_elongation(angle_deg, length_m=0.4064, width_m=0.2032) -> float:
    """Elongation at which the pin-jointed centre angle equals ``angle_deg``."""
    D = length_m - width_m
    return (math.sqrt(2.0) * D * math.cos(math.radians(angle_deg) / 2.0) - D) / length_m


@dataclasses.dataclass
class BiasConfig:
    """Configuration of one bias-extension run (SI; elongation = d/H).

    mesh_kind, h_m, quarter: the specimen mesh (meshes/bias_specimen.py); element_degree: 1 or 2
    (Lagrange); quadrature_degree: None (material default: 1 point on P1, 2×2 on Q1) or an
    integer (1 on Q1: reduced 1-point integration); jamming: True (JammingLaw) or False
    (constant Ẽb = before_N); form: "total" | "incremental"; shear_reg_N_per_m: G_reg >= 0;
    stops: elongations the load path lands on exactly (results recorded at every step).
    """
    width_m: float = 0.2032
    length_m: float = 0.4064
    mesh_kind: str = "aligned"
    h_m: float = 0.0064
    quarter: bool = False
    element_degree: int = 1
    quadrature_degree: object = None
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
    max_it: int = 25
    newton_rtol: float = 1e-10
    newton_atol_N: float = 1.5e-5
    newton_force_rtol: float = 1e-6
    petsc_options: dict = None

    def validate(self) -> "BiasConfig":
        """ValueError naming the bad field (before any work)."""
        def num(name, lo, hi, lo_open=True, hi_open=True):
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) \
                and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
            if not ok:
                raise ValueError(f"{name} must be in {'(' if lo_open else '['}{lo}, {hi}"
                                 f"{')' if hi_open else ']'}, got {v!r}")
        num("width_m", 0.0, 1e3)
        num("length_m", self.width_m, 1e3)
        num("h_m", 0.0, 0.5 * self.width_m, hi_open=False)
        num("elongation", 0.0, 0.5, hi_open=False)
        num("before_N", 0.0, math.inf)
        num("after_N", 0.0, math.inf)
        num("jamming_angle_deg", 0.0, 90.0)
        num("transition_deg", 0.0, self.jamming_angle_deg, lo_open=False)
        num("shear_reg_N_per_m", 0.0, math.inf, lo_open=False)
        num("dt0", 0.0, self.elongation, hi_open=False)
        num("dt_max", 0.0, self.elongation, hi_open=False)
        num("newton_rtol", 0.0, 1.0)
        num("newton_atol_N", 0.0, 1e3)
        num("newton_force_rtol", 0.0, 1e-2, lo_open=False)
        num("centre_radius_m", 0.0, 0.5 * (self.length_m - self.width_m))
        if self.mesh_kind not in MESH_KINDS:
            raise ValueError(f"mesh_kind must be one of {MESH_KINDS}, got {self.mesh_kind!r}")
        if self.quarter not in (True, False):
            raise ValueError(f"quarter must be True or False, got {self.quarter!r}")
        if self.element_degree not in (1, 2):
            raise ValueError(f"element_degree must be 1 or 2, got {self.element_degree!r}")
        q = self.quadrature_degree
        if q is not None and (isinstance(q, bool) or not isinstance(q, int) or not 1 <= q <= 8):
            raise ValueError(f"quadrature_degree must be None or an integer in [1, 8], got {q!r}")
        if self.form not in ("total", "incremental"):
            raise ValueError(f"form must be 'total' or 'incremental', got {self.form!r}")
        if isinstance(self.max_it, bool) or not isinstance(self.max_it, int) or self.max_it < 1:
            raise ValueError(f"max_it must be an integer in [1, inf), got {self.max_it!r}")
        st = tuple(float(s) for s in self.stops)
        if any(not (0.0 < s <= self.elongation) for s in st) or list(st) != sorted(set(st)):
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
        d["stops"] = list(self.stops)
        return d


class BiasExtension:
    """Mesh, material, boundary conditions, solver and measurements of one bias-extension run."""

    def __init__(self, config: BiasConfig = None, comm=MPI.COMM_WORLD):
        self.cfg = cfg = (config or BiasConfig()).validate()
        self.comm = comm
        self.fab = cfg.fabric()
        W, H = cfg.width_m, cfg.length_m
        self.D = H - W
        self.sm = sm = meshing.bias_specimen(comm, width_m=W, length_m=H, mesh_kind=cfg.mesh_kind,
                                             h_m=cfg.h_m, quarter=cfg.quarter)
        mesh, ft, tags = sm.mesh, sm.facet_tags, sm.tags
        self.mesh = mesh
        self.V = V = compat.functionspace(mesh, "Lagrange", cfg.element_degree, (2,))
        self.u = u = dolfinx.fem.Function(V, name="displacement_m")
        s = float(np.hypot(*self.fab.warp0_m))          # yarn spacing 6.4 mm
        r = 1.0 / math.sqrt(2.0)
        self.warp0 = (s * r, s * r)                       # +45° (up-right)
        self.weft0 = (-s * r, s * r)                      # −45° (up-left)
        self.mat = mat = FabricMaterial(mesh, self.fab, u, warp0=self.warp0, weft0=self.weft0,
                                        form=cfg.form, quadrature_degree=cfg.quadrature_degree)
        v = ufl.TestFunction(V)
        R = mat.internal_work(v)
        # clamps: full model bottom fixed, top pulled by d; quarter: symmetry planes x = 0, y = 0
        # and the top clamp pulled by d/2 (an approximation: the mirrors swap warp and weft).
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
        self.problem = SNESProblem(R, u, bcs, mat.tangent(R),
                                   force_scale_N=self.fab.warp_rigidity_N,
                                   rtol_abs=cfg.newton_atol_N / self.fab.warp_rigidity_N,
                                   rtol=cfg.newton_rtol, max_it=cfg.max_it,
                                   petsc_options=cfg.petsc_options)
        self._force = ReactionForce(mat, V, ft, top, 1)
        # measurements (forms and expressions compiled once)
        x = ufl.SpatialCoordinate(mesh)
        disc = ufl.conditional(ufl.lt(x[0] ** 2 + x[1] ** 2, cfg.centre_radius_m ** 2), 1.0, 0.0)
        theta = mat.yarn_angle_deg()
        dx = mat.dx
        self._disc_angle = compat.form(disc * theta * dx)
        self._disc_area = self._sum(compat.form(disc * dx))
        self._disc_strains = [compat.form(disc * e * dx) for e in mat.yarn_strains()]
        ax, ay = abs(x[0]), abs(x[1])
        zone1 = ufl.conditional(ufl.ge(ay, ax + self.D / 2), 1.0, 0.0)
        self._zone1_angle = compat.form(zone1 * theta * dx)
        self._zone1_dev = None
        self._zone1_area = self._sum(compat.form(zone1 * dx))
        self._strains = mat.qmap.compile(ufl.as_vector([*mat.yarn_strains(), theta]))
        qx = mat.qmap.compile(x)
        self._qx = compat.eval_expression(qx, mesh, mat.qmap.owned_cells).reshape(-1, 2)
        self._dg0 = post.Projector(mesh, "DG0", dx=dx)
        self._dg0v = post.Projector(mesh, "DG0", (3,), dx=dx)
        self.angle_dg0 = dolfinx.fem.Function(self._dg0.V, name="yarn_angle_deg")
        self.strain_dg0 = dolfinx.fem.Function(self._dg0v.V, name="yarn_strains")
        self.zones_dg0 = dolfinx.fem.Function(self._dg0.V, name="zone")
        self._theta = theta
        self._eps = mat.yarn_strains()
        self.rows: list = []
        self.history: list = []
        self.num_cells = comm.allreduce(compat.num_owned_cells(mesh), op=MPI.SUM)
        self.num_dofs = V.dofmap.index_map.size_global * V.dofmap.index_map_bs

    # --------------------------------------------------------------------------- measurements
    def _sum(self, form) -> float:
        return self.comm.allreduce(dolfinx.fem.assemble_scalar(form), op=MPI.SUM)

    def centre_angle_deg(self) -> float:
        """Mean yarn angle over the reference disc of radius centre_radius_m at the centre [deg]."""
        return self._sum(self._disc_angle) / self._disc_area

    def clamp_force_N(self) -> float:
        """Pull force on the top clamp of the whole specimen [N] (twice the quarter's)."""
        return self._force() / self._pull_factor

    def point_values(self):
        """Owned quadrature-point values: reference x (n, 2) and (ε_α, ε_γ, ε_⊥, θ°) (n, 4)."""
        vals = compat.eval_expression(self._strains, self.mesh, self.mat.qmap.owned_cells)
        return self._qx, vals.reshape(-1, 4)

    def measure(self, elongation) -> dict:
        """Centre angle, clamp force, yarn strains and zone I angle at the current state."""
        x, v = self.point_values()
        comm = self.comm
        eps_y = np.abs(v[:, :2])
        zone1 = np.abs(x[:, 1]) >= np.abs(x[:, 0]) + self.D / 2
        dev1 = np.abs(v[zone1, 3] - 90.0).max(initial=0.0)
        mx = lambda a: comm.allreduce(float(a), op=MPI.MAX)
        sy = self.fab.shear_yarn
        njam = int((v[:, 2] < sy.jamming_strain).sum()) if self.cfg.jamming else 0
        njam, npts = comm.allreduce(np.array([njam, len(v)]), op=MPI.SUM)
        return {"elongation": float(elongation),
                "kinematic_angle_deg": float(kinematic_angle_deg(
                    elongation, self.cfg.length_m, self.cfg.width_m)),
                "centre_angle_deg": self.centre_angle_deg(),
                "clamp_force_N": self.clamp_force_N(),
                "centre_strains": [self._sum(f) / self._disc_area for f in self._disc_strains],
                "max_yarn_strain": mx(eps_y.max(initial=0.0)),
                "max_warp_strain": mx(v[:, 0].max(initial=-np.inf)),
                "max_weft_strain": mx(v[:, 1].max(initial=-np.inf)),
                "min_yarn_strain": -mx(-v[:, :2].min(initial=np.inf)),
                "min_yarn_angle_deg": -mx(-v[:, 3].min(initial=np.inf)),
                "jammed_fraction": float(njam / npts),
                "zone1_mean_angle_deg": self._sum(self._zone1_angle) / self._zone1_area,
                "zone1_max_deviation_deg": mx(dev1)}

    def project_fields(self):
        """DG0 cell averages of the yarn angle and strains (for XDMF and plots)."""
        self._dg0(self._theta, out=self.angle_dg0)
        self._dg0v(self._eps, out=self.strain_dg0)

    def cell_data(self):
        """Owned cells: reference centroids (n, 2), areas (n,), DG0 angle (n,) and deformed
        vertex polygons (n, k, 2); gathered on rank 0 (None elsewhere)."""
        mesh, V0 = self.mesh, self._dg0.V
        w = ufl.TestFunction(V0)
        x = ufl.SpatialCoordinate(mesh)
        nloc = compat.num_owned_cells(mesh)
        c0 = compat.cell_dofs(V0)[:nloc, 0]
        vals = []
        for f in (w * ufl.dx, x[0] * w * ufl.dx, x[1] * w * ufl.dx):
            b = dolfinx.fem.petsc.assemble_vector(compat.form(f))
            vals.append(b.array_r[c0].copy())
            b.destroy()
        area = vals[0]
        cen = np.stack([vals[1] / area, vals[2] / area], axis=1)
        ang = self.angle_dg0.x.array[c0]
        gdm = compat.mesh_geometry_dofmap(mesh)[:nloc]
        X = mesh.geometry.x[:, :2][gdm]
        # P1/Q1 displacement at the vertices (cell-local order matches the geometry's)
        cd = compat.cell_dofs(self.V)[:nloc]
        nv = gdm.shape[1]
        U = self.u.x.array.reshape(-1, 2)[cd[:, :nv]]
        poly = X + U
        if poly.shape[1] == 4:                      # dolfinx quad order -> polygon order
            poly = poly[:, [0, 1, 3, 2]]
        g = self.comm.gather((cen, area, ang, poly), root=0)
        if self.comm.rank != 0:
            return None
        return tuple(np.concatenate([p[i] for p in g]) for i in range(4))

    # -------------------------------------------------------------------------------- solving
    def solve(self, log=None, on_stop=None):
        """Load path to cfg.elongation, landing on every stop; returns the rows (one per step)."""
        cfg = self.cfg
        u, mat = self.u, self.mat
        H = cfg.length_m
        past = [(0.0, u.x.array.copy())]           # converged (t, u), newest last (<= 3)

        force, smooth = [0.0], [True]

        def set_load(t):
            self._pull.value = self._pull_factor * t * H
            # Newton stops at |R| < max(newton_atol_N, newton_force_rtol * last clamp force)
            self.problem.snes.setTolerances(atol=max(cfg.newton_atol_N,
                                                     cfg.newton_force_rtol * force[0]))
            tc = past[-1][0]
            # Lagrange extrapolation through the last converged states: order cfg.predictor
            # while the path is smooth, linear once points have jammed (the switch of Ẽb puts
            # kinks into the path, where a higher order overshoots)
            order = cfg.predictor if smooth[0] else min(cfg.predictor, 1)
            if order and len(past) > 1 and t > tc:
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
        stops = [s for s in cfg.stops if s < cfg.elongation] + [cfg.elongation]
        for stop in stops:
            hist = solve_load_path(self.problem, set_load, stop, min(dt, stop - t0), t0=t0,
                                   dt_max=cfg.dt_max, on_commit=commit, monitor=monitor,
                                   log=log, quiet=log is None)
            self.history += hist
            # next segment: the step the stepper was using before it clipped the last one
            prev, last = hist[max(len(hist) - 2, 0)], hist[-1]
            dt = prev["dt"] * (1.5 if prev["iterations"] <= 4 else 1.0)
            if last["iterations"] > 4:
                dt = min(dt, prev["dt"])
            t0 = stop
            if on_stop is not None:
                on_stop(stop)
        return self.rows

    def zones(self, data=None, centre_angle=None) -> dict:
        """Zone areas [m²] and mean angles [deg] by reference position and by angle thresholds
        (rank 0 only; None elsewhere)."""
        data = self.cell_data() if data is None else data
        if self.comm.rank != 0:
            return None
        cen, area, ang, _ = data
        ax, ay = np.abs(cen[:, 0]), np.abs(cen[:, 1])
        half = self.D / 2
        pos = np.where(ay >= ax + half, 1, np.where(ax + ay < half, 3, 2))
        gc = 90.0 - (self.centre_angle_deg() if centre_angle is None else centre_angle)
        g = 90.0 - ang
        by_angle = np.where(g < gc / 4, 1, np.where(g > 3 * gc / 4, 3, 2))
        scale = 4.0 if self.cfg.quarter else 1.0           # areas of the whole specimen
        out = {}
        for name, z in (("by_position", pos), ("by_angle", by_angle)):
            out[name] = {}
            for k, roman in ((1, "I"), (2, "II"), (3, "III")):
                m = z == k
                a = float(area[m].sum())
                out[name][roman] = {"area_m2": scale * a,
                                    "area_fraction": a / float(area.sum()),
                                    "mean_angle_deg": float((area[m] * ang[m]).sum() / a)
                                    if a > 0 else None}
        W, H = self.cfg.width_m, self.cfg.length_m
        out["pin_jointed_areas_m2"] = {"I": W * W / 2, "II": W * H - W * W / 2 - self.D ** 2 / 2,
                                       "III": self.D ** 2 / 2}
        out["thresholds"] = ("by_angle: shear γ = 90° − θ; I: γ < γ_c/4, III: γ > 3γ_c/4, II "
                             "between; γ_c = 90° − centre angle; by_position: reference "
                             "pin-jointed zones, I |y| ≥ |x| + D/2, III |x| + |y| < D/2")
        return out, pos, by_angle

    def config_dict(self) -> dict:
        cfg = self.cfg
        cell = self.mesh.topology.cell_type.name
        return {**cfg.as_dict(), "cell": cell, "num_cells": self.num_cells,
                "num_dofs": self.num_dofs,
                "element": f"P{cfg.element_degree} vector Lagrange on {cell}",
                "integration": (f"quadrature degree {self.mat.qmap.degree} "
                                f"({self.mat.qmap.num_points} point(s) per cell)"),
                "mesh_info": {k: v for k, v in self.sm.info.items() if k != "params"},
                "warp0_m": list(self.warp0), "weft0_m": list(self.weft0),
                "centre_angle_definition": (f"mean yarn angle over the reference disc r < "
                                            f"{cfg.centre_radius_m} m at the centre"),
                "params": self.fab.as_dict(), "mpi_ranks": self.comm.size}


# ------------------------------------------------------------------------------------ CLI scene
def add_arguments(p):
    p.add_argument("--mesh-kind", choices=MESH_KINDS, default="aligned",
                   help="specimen mesh (default aligned: edges along both yarn families)")
    p.add_argument("--h-m", type=float, default=0.0064, help="element size [m], default 0.0064")
    p.add_argument("--quarter", action="store_true",
                   help="quarter model with symmetry planes (an approximation, see docs)")
    p.add_argument("--degree", type=int, default=1, choices=(1, 2), help="Lagrange degree")
    p.add_argument("--quadrature-degree", type=int, default=None,
                   help="quadrature degree (default: material default; 1 on quads = reduced)")
    p.add_argument("--no-jamming", action="store_true", help="constant Ẽb = 15 N")
    p.add_argument("--jamming-angle-deg", type=float, default=P.TABLE1_JAMMING_ANGLE_DEG,
                   help="jamming yarn angle [deg], default asin(5.33/6.40) = 56.4")
    p.add_argument("--shear-reg", type=float, default=DEFAULT_SHEAR_REG_N_PER_M,
                   help=f"G_reg [N/m], default {DEFAULT_SHEAR_REG_N_PER_M}")
    p.add_argument("--form", choices=("total", "incremental"), default="total")
    p.add_argument("--elongation", type=float, default=0.25, help="final d/H, default 0.25")
    p.add_argument("--dt0", type=float, default=0.01, help="first step in d/H, default 0.01")
    p.add_argument("--dt-max", type=float, default=0.02, help="largest step in d/H, default 0.02")


def config_from_args(args) -> BiasConfig:
    e = args.elongation
    return BiasConfig(mesh_kind=args.mesh_kind, h_m=args.h_m, quarter=args.quarter,
                      element_degree=args.degree, quadrature_degree=args.quadrature_degree,
                      jamming=not args.no_jamming, jamming_angle_deg=args.jamming_angle_deg,
                      shear_reg_N_per_m=args.shear_reg, form=args.form, elongation=e,
                      stops=tuple(s for s in DEFAULT_STOPS if s < e) + (e,),
                      dt0=min(args.dt0, e), dt_max=min(args.dt_max, e))


def plot_curves(rows, cfg: BiasConfig, path, title=""):
    """Centre angle (with the kinematic curve), clamp force and max yarn strain vs elongation."""
    plt = post.plt()
    e = np.array([0.0] + [r["elongation"] for r in rows])
    th = np.array([90.0] + [r["centre_angle_deg"] for r in rows])
    fc = np.array([0.0] + [r["clamp_force_N"] for r in rows])
    ey = np.array([0.0] + [r["max_yarn_strain"] for r in rows])
    ek = np.linspace(0.0, kinematic_limit(cfg.length_m, cfg.width_m), 200)
    fig, axs = plt.subplots(1, 3, figsize=(13, 4))
    ax = axs[0]
    ax.plot(100 * ek, kinematic_angle_deg(ek, cfg.length_m, cfg.width_m), "k-",
            label="pin-jointed kinematics")
    ax.plot(100 * e, th, "o-", ms=3, label="FE centre yarn angle")
    if cfg.jamming:
        ax.axhline(cfg.jamming_angle_deg, color="r", ls="--", lw=1,
                   label=f"θ_j = {cfg.jamming_angle_deg:.1f}°")
    ax.set_xlabel("elongation d/H [%]")
    ax.set_ylabel("centre yarn angle [deg]")
    ax.set_ylim(0, 95)
    ax.legend(fontsize=8)
    axs[1].plot(100 * e, fc, "o-", ms=3)
    axs[1].set_xlabel("elongation d/H [%]")
    axs[1].set_ylabel("clamp force [N]")
    axs[2].plot(100 * e, 100 * ey, "o-", ms=3)
    axs[2].axvline(100 * kinematic_limit(cfg.length_m, cfg.width_m), color="k", ls=":", lw=1,
                   label="kinematic limit")
    axs[2].set_xlabel("elongation d/H [%]")
    axs[2].set_ylabel("max yarn strain |ε_α|, |ε_γ| [%]")
    axs[2].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_field(data, zones_by_angle, zone_stats, path, title=""):
    """Plan view of the deformed specimen: yarn angle field and the three zones."""
    from matplotlib.collections import PolyCollection
    plt = post.plt()
    cen, area, ang, poly = data
    fig, axs = plt.subplots(1, 2, figsize=(10, 7.5))
    pc = PolyCollection(1000 * poly, array=ang, cmap="viridis", edgecolors="none")
    axs[0].add_collection(pc)
    fig.colorbar(pc, ax=axs[0], label="yarn angle [deg]", shrink=0.8)
    axs[0].set_title("yarn angle", fontsize=10)
    colours = np.array([[0.85, 0.85, 0.85], [0.35, 0.6, 0.9], [0.9, 0.45, 0.3]])
    pz = PolyCollection(1000 * poly, facecolors=colours[zones_by_angle - 1], edgecolors="none")
    axs[1].add_collection(pz)
    from matplotlib.patches import Patch
    st = zone_stats["by_angle"]
    handles = [Patch(color=colours[k], label=f"{z}: {st[z]['area_fraction'] * 100:.0f} % of area, "
                     f"mean {st[z]['mean_angle_deg']:.1f}°" if st[z]['mean_angle_deg'] is not None
                     else f"{z}: none") for k, z in enumerate(("I", "II", "III"))]
    axs[1].legend(handles=handles, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.06))
    axs[1].set_title("zones by yarn angle (I grips, II, III centre)", fontsize=10)
    for ax in axs:
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_outputs(case: BiasExtension, out: Path, xdmf=None, final=True):
    """PNG of the curves and of the final field (rank 0), zone statistics; returns the zones."""
    case.project_fields()
    data = case.cell_data()
    z = case.zones(data)
    e = case.rows[-1]["elongation"] if case.rows else 0.0
    title = (f"bias extension, {case.cfg.mesh_kind} mesh h = {1000 * case.cfg.h_m:.1f} mm, "
             f"{'jamming' if case.cfg.jamming else 'no jamming'}, d/H = {100 * e:.0f} %")
    if case.comm.rank == 0:
        stats, pos, by_angle = z
        plot_curves(case.rows, case.cfg, out / "centre_angle_force_strain.png", title)
        plot_field(data, by_angle, stats, out / "yarn_angle_zones.png", title)
        zone_cells = by_angle
    else:
        stats, zone_cells = None, None
    return case.comm.bcast(stats, root=0)


def run(args, out, log):
    cfg = config_from_args(args)
    t_start = time.perf_counter()
    case = BiasExtension(cfg)
    log(f"{case.num_cells} cells, {case.num_dofs} dofs, {case.config_dict()['integration']}")
    xf = compat.xdmf_file(case.comm, out / "fields.xdmf")
    xf.write_mesh(case.mesh)

    def on_stop(e):
        case.project_fields()
        for f in (case.u, case.angle_dg0, case.strain_dg0):
            xf.write_function(f, e)
        r = case.rows[-1]
        log(f"d/H = {100 * e:.1f} %: centre angle {r['centre_angle_deg']:.3f}° (kinematic "
            f"{r['kinematic_angle_deg']:.3f}°), clamp force {r['clamp_force_N']:.4g} N, "
            f"max yarn strain {r['max_yarn_strain']:.3e}")

    t_solve = time.perf_counter()
    rows = case.solve(log=None, on_stop=on_stop)
    solve_time = time.perf_counter() - t_solve
    xf.close()
    zones = write_outputs(case, out)
    its = [r["iterations"] for r in rows]
    at = {f"{100 * s:g}%": r for s in cfg.stops for r in rows if abs(r["elongation"] - s) < 1e-12}
    return {"config": case.config_dict(), "steps": rows, "at_stops": at,
            "zones_final": zones,
            "kinematic_limit_elongation": kinematic_limit(cfg.length_m, cfg.width_m),
            "kinematic_jamming_elongation": kinematic_elongation(
                cfg.jamming_angle_deg, cfg.length_m, cfg.width_m),
            "newton_iterations_total": int(sum(its)), "num_steps": len(rows),
            "newton_iterations_per_step": float(np.mean(its)),
            "cutbacks_total": int(sum(r["cutbacks"] for r in rows)),
            "solve_wall_time_s": solve_time, "wall_time_s": time.perf_counter() - t_start,
            "files": ["results.json", "centre_angle_force_strain.png", "yarn_angle_zones.png",
                      "fields.xdmf"]}
