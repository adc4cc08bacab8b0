"""What the shear scenes are measured by: the trellis closed forms, and the observables of a run.

Closed forms (a pin-jointed trellis: inextensible yarns, one degree of freedom): the energy slope
:func:`trellis_energy_slope`, the edge traction :func:`trellis_load` and its inverse
:func:`trellis_angle_of_load`. :class:`Observables` holds a run's UFL fields (the two material
directions, the strains along them, their angle), evaluates the diagnostics of each converged
step (:meth:`Observables.observe`), projects the fields for XDMF and gathers the plot data.
Every output is in the paper frame (the pure-shear scene solves in a turned frame).
"""
from __future__ import annotations

import math

import numpy as np
import ufl
import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI
from petsc4py import PETSc

from ... import compat, law, params as P, post
from ...material import FabricMaterial
from .config import ANGLE_RANGE_DEG


def rotation(deg: float) -> np.ndarray:
    """2×2 rotation matrix by ``deg`` degrees (counter-clockwise)."""
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


# ------------------------------------------------------------------------------ closed form
def trellis_energy_slope(fab: P.FabricParams, theta_deg):
    """dW/dθ [J/m² per rad] of a pin-jointed trellis (inextensible yarns, ε_⊥ = ln sin θ) at yarn
    angle θ: fictitious yarn + resin + regularisation. Constant Ẽb (a jamming or user law enters
    with its small-strain rigidity: enough for a load ramp)."""
    th = np.radians(np.asarray(theta_deg, dtype=float))
    s, c = np.sin(th), np.cos(th)
    a0 = float(np.linalg.norm(fab.warp0_m))
    dW = fab.shear_rigidity_N / a0 * np.log(s) * c
    mu = fab.thickness_m * fab.resin_modulus_Pa / 3.0
    if fab.resin_form == "printed":           # c·(E_M/3)·E:E with E:E = cos²θ/2
        dW = dW - mu * s * c
    else:                                      # ½·c·μ·(tr C − 2 + J⁻² − 1), tr C = 2, J = sin θ
        dW = dW - mu * c / s ** 3
    dW = dW - fab.shear_regularisation_N_per_m * s * c
    return dW


def trellis_load(fab: P.FabricParams, theta_deg, m: int, kappa: float):
    """Edge traction p [N/m] in equilibrium with a trellis at yarn angle θ (energy balance).

    Shear angle φ = (90° − θ)/m, conjugate displacement Δ = L·sin φ, external power κ·L²·p·Δ̇/L:
    p = −m·W'(θ) / (κ·cos φ). Simple shear: m = κ = 1; pure shear: m = κ = 2."""
    th = np.asarray(theta_deg, dtype=float)
    phi = np.radians((90.0 - th) / m)
    return -m * trellis_energy_slope(fab, th) / (kappa * np.cos(phi))


def trellis_angle_of_load(fab, load, m, kappa, lo=ANGLE_RANGE_DEG[0]):
    """Inverse of :func:`trellis_load` by bisection (p grows monotonically as θ falls)."""
    a, b = lo, 90.0
    if not trellis_load(fab, a, m, kappa) >= load:
        raise ValueError(f"load_N_per_m must be in (0, {float(trellis_load(fab, a, m, kappa)):.4g}] "
                         f"N/m (trellis angle >= {lo} deg), got {load!r}")
    for _ in range(200):
        c = 0.5 * (a + b)
        if trellis_load(fab, c, m, kappa) > load:
            a = c
        else:
            b = c
    return 0.5 * (a + b)


# ------------------------------------------------------------------------ a run's observables
class Observables:
    """The fields and diagnostics of a :class:`~fabric_dolfinx.cases.shear.run.ShearRun`.

    Made once the run has its mesh, space, displacement and material (``run.mat``); reads
    ``run.p``, ``run.conjugate_displacement()`` and ``run._constraint_dofs`` when observing.
    ``strain_names``: the strains along the two directions (the fabric: warp, weft, perp);
    ``out_fields``: the DG0 fields of the XDMF (paper frame); ``u_out``: u on the vertices
    (P1), paper frame."""

    def __init__(self, run):
        self.run = run
        mat, mesh = run.mat, run.mesh
        self.comm, self.Q, self.gdim = run.comm, run.Q, run.gdim
        if isinstance(mat, FabricMaterial):
            d1, d2 = mat.warp(), mat.weft()
            strains = mat.yarn_strains()               # ε_α, ε_γ, ε_⊥
            self.strain_names = ("warp", "weft", "perp")
            angle = mat.yarn_angle_deg()
            line_angle = angle
        else:
            # the yarns of an orthotropic model are the material lines along the initial axes:
            # their log strains and angle are what compare with the non-orthogonal yarns
            d1, d2 = mat.axis_vectors()
            Q0 = self.Q @ rotation(run.params.axis_angle_deg)             # initial axes, solve frame
            e1, e2 = (ufl.as_vector(Q0[:, i].tolist()) for i in range(2))
            kin = law.Kinematics(mat.F, e1, e2)
            strains = ufl.as_vector([kin.eps[0], kin.eps[1]])
            self.strain_names = ("line1", "line2")
            line_angle = kin.yarn_angle_deg()
            cos = ufl.dot(d1, d2) / (law.norm(d1) * law.norm(d2))
            angle = ufl.acos(ufl.max_value(ufl.min_value(cos, 1.0), -1.0)) * (180.0 / math.pi)
        self.ufl_fields = {"dir1": d1, "dir2": d2, "strains": strains, "angle": angle,
                           "line_angle": line_angle}
        q = mat.qmap
        quads = [("angle", angle), ("strains", strains), ("line_angle", line_angle)]
        if not isinstance(mat, FabricMaterial):
            quads.append(("axis_strain", ufl.as_vector([mat.axis_strain[0], mat.axis_strain[1]])))
        self._q = {k: (q.compile(e), q.function(tuple(e.ufl_shape), k)) for k, e in quads}
        self._angle_int = compat.form(angle * mat.dx)
        self._area = self.comm.allreduce(dolfinx.fem.assemble_scalar(
            compat.form(1.0 * ufl.dx(domain=mesh))), op=MPI.SUM)
        # cells around the centre of the sheet (paper frame): within 0.75 h in x and y
        ncell = compat.num_owned_cells(mesh)
        mid = dolfinx.mesh.compute_midpoints(mesh, 2, np.arange(ncell, dtype=np.int32))[:, :2] @ self.Q
        h = run.L / run.cfg.n
        self._centre_cells = np.all(np.abs(mid - 0.5 * run.L) < 0.75 * h, axis=1)
        # projections for XDMF and plots
        self.dg0s = post.Projector(mesh, "DG0", dx=mat.dx)
        self.dg0v = post.Projector(mesh, "DG0", (self.gdim,), dx=mat.dx)
        self.dg0n = post.Projector(mesh, "DG0", (len(self.strain_names),), dx=mat.dx)
        self._proj = {"dir1": (self.dg0v, d1 / law.norm(d1)), "dir2": (self.dg0v, d2 / law.norm(d2)),
                      "strains": (self.dg0n, strains), "angle": (self.dg0s, angle)}
        names = {"dir1": "direction1" if not isinstance(mat, FabricMaterial) else "warp_direction",
                 "dir2": "direction2" if not isinstance(mat, FabricMaterial) else "weft_direction",
                 "strains": "strains_along_directions", "angle": "angle_deg"}
        if isinstance(mat, FabricMaterial):
            names["angle"] = "yarn_angle_deg"
            names["strains"] = "yarn_strains"
        self._pf = {k: dolfinx.fem.Function(pr.V, name=names[k]) for k, (pr, _) in self._proj.items()}
        self.out_fields = {k: dolfinx.fem.Function(pr.V, name=names[k])
                           for k, (pr, _) in self._proj.items()}
        # output and plots on the vertices (P1): u itself for P1, its interpolation for P2
        self.V1 = (run.V if run.cfg.degree == 1
                   else compat.functionspace(mesh, "Lagrange", 1, (self.gdim,)))
        self._u1 = run.u if run.cfg.degree == 1 else dolfinx.fem.Function(self.V1)
        self.u_out = dolfinx.fem.Function(self.V1, name="displacement_m")

    def _quad(self, key):
        compiled, f = self._q[key]
        self.run.mat.qmap.evaluate(compiled, f)
        return self.run.mat.qmap.values(f)

    def to_paper(self, vec_values):
        """Rows of computational-frame vectors (2 or 3 components; z is not turned) -> paper frame."""
        out = np.array(vec_values, dtype=float)
        out[:, :2] = out[:, :2] @ self.Q
        return out

    def nodal(self, boundary_only=False):
        """(X, u) of all nodes in the paper frame [m], gathered to every rank, sorted by X."""
        run = self.run
        n = run.V.dofmap.index_map.size_local
        X = run.V.tabulate_dof_coordinates()[:n, :2] @ self.Q
        U = run.u.x.array.reshape(-1, self.gdim)[:n, :2] @ self.Q
        if boundary_only:
            tol = 1e-8 * run.L
            keep = np.any((np.abs(X) < tol) | (np.abs(X - run.L) < tol), axis=1)
            X, U = X[keep], U[keep]
        Xs = np.concatenate(self.comm.allgather(X))
        Us = np.concatenate(self.comm.allgather(U))
        key = np.round(Xs / run.L, 9)                  # gmsh leaves ~1e-18 m of noise
        order = np.lexsort((key[:, 1], key[:, 0]))
        return Xs[order], Us[order]

    def observe(self) -> dict:
        """Diagnostics of the current state (collective; the same dict on every rank)."""
        run = self.run
        comm, L = self.comm, run.L
        ang = self._quad("angle").reshape(compat.num_owned_cells(run.mesh), -1)
        eps = self._quad("strains")
        lang = self._quad("line_angle")
        inf = float("inf")
        amin = comm.allreduce(float(ang.min(initial=inf)), op=MPI.MIN)
        amax = comm.allreduce(float(ang.max(initial=-inf)), op=MPI.MAX)
        amean = comm.allreduce(dolfinx.fem.assemble_scalar(self._angle_int), op=MPI.SUM) / self._area
        csum = comm.allreduce(float(ang[self._centre_cells].sum()), op=MPI.SUM)
        ccount = comm.allreduce(int(ang[self._centre_cells].size), op=MPI.SUM)
        emax = {nm: comm.allreduce(float(np.abs(eps[:, i]).max(initial=0.0)), op=MPI.MAX)
                for i, nm in enumerate(self.strain_names)}
        X, U = self.nodal(boundary_only=True)
        rec = {"load_N_per_m": float(run.p.value),
               "conjugate_displacement_m": float(run.conjugate_displacement()),
               "centre_yarn_angle_deg": csum / max(ccount, 1),
               "yarn_angle_deg": {"min": amin, "mean": amean, "max": amax},
               "max_abs_strain": emax,
               **boundary_measures(X, U, L)}
        if not isinstance(run.mat, FabricMaterial):
            # yarn_angle_deg above is the angle of the axes (90° by construction); the lines
            # along the initial axes shear: their angle is material_line_angle_deg
            rec["material_line_angle_deg"] = {
                "min": comm.allreduce(float(lang.min(initial=inf)), op=MPI.MIN),
                "max": comm.allreduce(float(lang.max(initial=-inf)), op=MPI.MAX)}
            ax = self._quad("axis_strain")
            rec["max_abs_axis_strain"] = [comm.allreduce(float(np.abs(ax[:, i]).max(initial=0.0)),
                                                         op=MPI.MAX) for i in range(2)]
        if run._constraint_dofs is not None:
            rec["constraint_reaction_N"] = self.constraint_reaction()
        return rec

    def constraint_reaction(self) -> float:
        """Force [N] the extra rigid-rotation constraint carries (residual at its dof)."""
        run = self.run
        b = dolfinx.fem.petsc.assemble_vector(run._residual_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        nown = run.V.dofmap.index_map.size_local * run.V.dofmap.index_map_bs
        dofs = run._constraint_dofs[run._constraint_dofs < nown]
        with b.localForm() as bl:
            r = float(np.sum(bl.array_r[dofs]))
        b.destroy()
        return self.comm.allreduce(r, op=MPI.SUM)

    # --------------------------------------------------------------------- fields and plots
    def project(self):
        """The DG0 fields and the vertex displacement of the current state, paper frame."""
        for k, (pr, expr) in self._proj.items():
            pr(expr, out=self._pf[k])
            src, dst = self._pf[k].x.array, self.out_fields[k].x.array
            if k in ("dir1", "dir2"):
                dst[:] = self.to_paper(src.reshape(-1, self.gdim)).ravel()
            else:
                dst[:] = src
        if self._u1 is not self.run.u:
            self._u1.interpolate(self.run.u)
        self.u_out.x.array[:] = self.to_paper(self._u1.x.array.reshape(-1, self.gdim)).ravel()

    def plot_data(self):
        """Reference and deformed cell polygons and the DG0 fields of the cells, paper frame,
        gathered on rank 0 (None on the others). Collective."""
        run = self.run
        self.project()
        ncell = compat.num_owned_cells(run.mesh)
        ref, cur = post.cell_vertices(self._u1, ncell)
        cd = compat.cell_dofs(self.dg0s.V)[:ncell, 0]
        f = self.out_fields
        keys = ("ref", "def", "dir1", "dir2", "strains", "angle")
        rows = (ref[..., :2] @ self.Q, cur[..., :2] @ self.Q,
                f["dir1"].x.array.reshape(-1, self.gdim)[cd, :2],
                f["dir2"].x.array.reshape(-1, self.gdim)[cd, :2],
                f["strains"].x.array.reshape(-1, len(self.strain_names))[cd],
                f["angle"].x.array[cd])
        parts = post.gather_rows(self.comm, rows)
        if parts is None:
            return None
        out = dict(zip(keys, parts))
        out.update(label=run.label, law=run.cfg.law, strain_names=self.strain_names, L=run.L)
        return out


def boundary_measures(X, U, L) -> dict:
    """Edges (relative length change, deviation from straight) and corner displacements of the
    sheet from its boundary nodes X [m] (paper frame, sorted) and their displacements U [m]."""
    x = X + U
    tol = 1e-8 * L
    edges = {}
    for name, k, val in (("left", 0, 0.0), ("right", 0, L), ("bottom", 1, 0.0), ("top", 1, L)):
        sel = np.abs(X[:, k] - val) < tol
        order = np.argsort(X[sel, 1 - k])
        pts = x[sel][order]
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        chord = pts[-1] - pts[0]
        nrm = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
        dev = float(np.abs((pts - pts[0]) @ nrm).max())
        edges[name] = {"relative_length_change": length / L - 1.0,
                       "max_deviation_from_straight_rel_side": dev / L}
    corners = {}
    for name, c in (("lower_left", (0, 0)), ("lower_right", (L, 0)),
                    ("upper_right", (L, L)), ("upper_left", (0, L))):
        i = int(np.argmin(np.linalg.norm(X - np.array(c), axis=1)))
        corners[name] = U[i].tolist()
    return {"edges": edges, "corner_displacements_m": corners}

