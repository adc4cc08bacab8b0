"""What the bias extension is measured against and how it is measured.

The pin-jointed net's centre angle (the reference before jamming), the zones I/II/III by
reference position and by yarn angle, and :class:`BiasMeasures`: the centre angle, clamp force,
yarn strains and zone I angle of a run, with the forms and expressions compiled once.
"""
from __future__ import annotations

import math

import numpy as np
import ufl
import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI

from ... import compat, post

#: max_yarn_strain_interior leaves out the points within this radius [m] of the clamp corners
CORNER_RADIUS_M = 0.02


# ------------------------------------------------------------------ pin-jointed kinematics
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


# ------------------------------------------------------------- force curve, validity, data
def force_curve(rows, length_m) -> dict:
    """The clamp force [N] against the clamp displacement d = e·H [mm] of the converged steps
    (with the undeformed start)."""
    return {"displacement_mm": [0.0] + [1000.0 * r["elongation"] * length_m for r in rows],
            "force_N": [0.0] + [r["clamp_force_N"] for r in rows]}


def curve_at(curve, d_mm) -> np.ndarray:
    """The FE force [N] at displacements d [mm] (monotone cubic through the steps; NaN outside)."""
    from scipy.interpolate import PchipInterpolator
    x, y = np.asarray(curve["displacement_mm"]), np.asarray(curve["force_N"])
    return PchipInterpolator(x, y, extrapolate=False)(np.asarray(d_mm, float))


def compare_with_data(curve, d_mm, force_N, source="", lo_mm=5.0) -> dict:
    """The FE force against a measured curve at its points in [lo_mm, end of the run]:
    relative differences, their RMS and mean |.|, max |.|."""
    d, F = np.asarray(d_mm, float), np.asarray(force_N, float)
    m = (d >= lo_mm) & (d <= curve["displacement_mm"][-1]) & (F > 0)
    fe = curve_at(curve, d[m])
    rel = fe / F[m] - 1.0
    return {"source": str(source), "range_mm": [float(d[m].min()), float(d[m].max())]
            if m.any() else None, "displacement_mm": d[m].tolist(), "measured_N": F[m].tolist(),
            "model_N": fe.tolist(), "relative_difference": rel.tolist(),
            "rms_relative": float(np.sqrt(np.mean(rel ** 2))) if m.any() else None,
            "mean_abs_relative": float(np.mean(np.abs(rel))) if m.any() else None,
            "max_abs_relative": float(np.max(np.abs(rel))) if m.any() else None,
            "definition": f"model/measured - 1 at the measured points with d >= {lo_mm:g} mm "
                          "up to the end of the run (model interpolated between steps by PCHIP)"}


def validity(rows, cfg) -> dict:
    """Where the model stops being valid: no inter-yarn slip, so past the pin-jointed kinematic
    limit (the centre's yarns parallel) the elongation is taken by yarn strain; and the yarns
    themselves fail at 2–3 % strain (``cfg.yarn_strain_bound``, checked on the interior max, away
    from the clamp corners' singularity)."""
    lim = kinematic_limit(cfg.length_m, cfg.width_m)
    past = [r["elongation"] for r in rows if r["elongation"] > lim]
    over = [r for r in rows if r["max_yarn_strain_interior"] > cfg.yarn_strain_bound]
    warnings = []
    if past:
        warnings.append(f"elongation {past[0]:.4g} (d = {1000 * past[0] * cfg.length_m:.1f} mm) "
                        f"is past the pin-jointed kinematic limit {lim:.4g}: the model has no "
                        f"inter-yarn slip, the yarns stretch instead")
    if over:
        r = over[0]
        warnings.append(f"interior yarn strain {r['max_yarn_strain_interior']:.3g} passes the "
                        f"bound {cfg.yarn_strain_bound:g} at elongation {r['elongation']:.4g} "
                        f"(glass yarns fail at 2–3 %)")
    return {"valid": not warnings, "warnings": warnings, "kinematic_limit_elongation": lim,
            "past_kinematic_limit_from_elongation": past[0] if past else None,
            "yarn_strain_bound": cfg.yarn_strain_bound,
            "yarn_strain_bound_passed_from_elongation": over[0]["elongation"] if over else None}


# -------------------------------------------------------------------------------- zones
def zones_by_position(centroids, D) -> np.ndarray:
    """1, 2, 3 (zones I, II, III of the pin-jointed net) from reference centroids (n, 2) [m]:
    I (grips) |y| >= |x| + D/2, III (centre) |x| + |y| < D/2, II the rest; D = H − W [m]."""
    ax, ay = np.abs(centroids[:, 0]), np.abs(centroids[:, 1])
    return np.where(ay >= ax + D / 2, 1, np.where(ax + ay < D / 2, 3, 2))


def zones_by_angle(angle_deg, centre_angle_deg) -> np.ndarray:
    """1, 2, 3 by shear γ = 90° − θ: γ < γ_c/4 (I), γ > 3γ_c/4 (III), else II; γ_c the centre's."""
    gc = 90.0 - centre_angle_deg
    g = 90.0 - np.asarray(angle_deg)
    return np.where(g < gc / 4, 1, np.where(g > 3 * gc / 4, 3, 2))


def zone_statistics(data, centre_angle_deg, width_m, length_m, quarter) -> dict:
    """Areas [m², of the whole specimen] and mean angles [deg] of zones I, II, III by reference
    position and by angle; ``data`` from :meth:`BiasMeasures.cell_data` (rank 0)."""
    cen, area, ang, _ = data
    centre = centre_angle_deg
    W, H = width_m, length_m
    D = H - W
    scale = 4.0 if quarter else 1.0
    out = {}
    for name, z in (("by_position", zones_by_position(cen, D)),
                    ("by_angle", zones_by_angle(ang, centre))):
        out[name] = {}
        for k, roman in ((1, "I"), (2, "II"), (3, "III")):
            m = z == k
            a = float(area[m].sum())
            out[name][roman] = {
                "area_m2": scale * a, "area_fraction": a / float(area.sum()),
                "mean_angle_deg": float((area[m] * ang[m]).sum() / a) if a > 0 else None,
                "min_angle_deg": float(ang[m].min()) if a > 0 else None,
                "max_angle_deg": float(ang[m].max()) if a > 0 else None}
    a3 = D * D / 2 if D <= W else W * D - W * W / 2      # the centre diamond within the strip
    out["pin_jointed_areas_m2"] = {"I": W * W / 2, "II": W * H - W * W / 2 - a3, "III": a3}
    out["definition"] = ("by_position: reference pin-jointed zones, I |y| >= |x| + D/2, "
                         "III |x| + |y| < D/2, II the rest; by_angle: shear g = 90 - theta, "
                         "I g < g_c/4, III g > 3 g_c/4, II between, g_c = 90 - centre angle; "
                         "DG0 cell averages, reference areas")
    return out


# ------------------------------------------------------------------------- measurements
class BiasMeasures:
    """The measurements of one run (collective unless said otherwise).

    cfg : the BiasConfig; mat : the FabricMaterial of ``u``; mesh_edge_m : the meshed element
    edge [m] (zone I's inner points lie two of them inside its boundary); clamp_force_N :
    callable() -> the pull on the top clamp of the whole specimen [N]; jamming_strain : the
    fictitious-yarn strain ε_j below which a point counts as jammed (None: no jamming).
    """

    def __init__(self, cfg, mat, u, mesh_edge_m, clamp_force_N, jamming_strain=None):
        self.cfg = cfg
        self.mat = mat
        self.u = u
        self.V = V = u.function_space
        self.mesh = mesh = V.mesh
        self.comm = mesh.comm
        self.gdim = gd = mesh.geometry.dim
        self.clamp_force_N = clamp_force_N
        self.jamming_strain = jamming_strain
        W, H = cfg.width_m, cfg.length_m
        self.D = H - W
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
        self._zone1_inner = (ay - ax - self.D / 2) / math.sqrt(2.0) >= 2.0 * mesh_edge_m
        self._away = np.hypot(W / 2 - ax, H / 2 - ay) > CORNER_RADIUS_M
        self._dg0 = post.Projector(mesh, "DG0", dx=dx)
        self._dg0v = post.Projector(mesh, "DG0", (3,), dx=dx)
        self.angle_dg0 = dolfinx.fem.Function(self._dg0.V, name="yarn_angle_deg")
        self.strain_dg0 = dolfinx.fem.Function(self._dg0v.V, name="yarn_strains")
        self.zones_dg0 = dolfinx.fem.Function(self._dg0.V, name="zone_by_angle")
        if cfg.degree == 1:
            self.u_out = u
        else:                                       # XDMF needs the mesh's degree
            self.u_out = dolfinx.fem.Function(compat.functionspace(mesh, "Lagrange", 1, (gd,)),
                                              name="displacement_m")
        self._cells = self._cell_geometry()

    def _sum(self, form) -> float:
        return self.comm.allreduce(dolfinx.fem.assemble_scalar(form), op=MPI.SUM)

    def _max(self, a) -> float:
        return self.comm.allreduce(float(a), op=MPI.MAX)

    def centre_angle_deg(self) -> float:
        """Mean yarn angle over the reference disc r < centre_radius_m at the centre [deg]."""
        return self._sum(self._disc_angle) / self._disc_area

    def point_values(self) -> np.ndarray:
        """(ε_α, ε_γ, ε_⊥, θ [deg]) at the owned quadrature points, shape (n, 4)."""
        vals = compat.eval_expression(self._points, self.mesh, self.mat.qmap.owned_cells)
        return vals.reshape(-1, 4)

    def measure(self, elongation) -> dict:
        """Centre angle and strains, clamp force, yarn strains, zone I angle now."""
        v = self.point_values()
        cfg = self.cfg
        ey = np.abs(v[:, :2]).max(axis=1)
        njam = int((v[:, 2] < self.jamming_strain).sum()) if self.jamming_strain is not None else 0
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
        """Owned cells: DG0 dofs (n,), reference centroids (n, 2) [m] and areas (n,) [m²]."""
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

    def update_fields(self):
        """DG0 cell averages of yarn angle, strains and the zones by angle (XDMF and plots)."""
        self._dg0(self._theta, out=self.angle_dg0)
        self._dg0v(self._eps, out=self.strain_dg0)
        c0 = self._cells[0]
        self.zones_dg0.x.array[c0] = zones_by_angle(self.angle_dg0.x.array[c0],
                                                    self.centre_angle_deg())
        self.zones_dg0.x.scatter_forward()
        if self.u_out is not self.u:
            self.u_out.interpolate(self.u)

    def cell_data(self):
        """(reference centroids, areas, DG0 yarn angle, deformed vertex polygons (n, k, 2)) of
        all cells, gathered on rank 0 (None elsewhere). Call update_fields() first."""
        c0, cen, area = self._cells
        ang = self.angle_dg0.x.array[c0]
        _, cur = post.cell_vertices(self.u, len(c0))
        return post.gather_rows(self.comm, (cen, area, ang, cur[..., :2]))

    def hourglass_ratio(self) -> dict:
        """Q1 meshes: hourglass amplitude |Σ Γ_i u_i|/4 (Γ = ±1 at the vertices) over the
        largest edge difference of u in the cell, max and mean over cells (0 for any affine
        field, O(h) for a smooth one, O(1) for hourglass modes); None for triangles and Q2."""
        if self.mesh.topology.cell_type != dolfinx.mesh.CellType.quadrilateral \
                or self.cfg.degree != 1:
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
