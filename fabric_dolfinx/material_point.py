"""The law on a deformation-gradient path, without a user mesh (a single-element test).

>>> from fabric_dolfinx import params, material_point
>>> F = np.array([[[1.0, 0.1 * k], [0.0, 1.0]] for k in range(5)])
>>> r = material_point.drive(params.table1_shear(), F)
>>> r.cauchy.shape, r.angle[-1]

Internally this runs the very same FabricMaterial / OrthotropicMaterial as a mesh would, on a
two-triangle mesh of the unit square on MPI.COMM_SELF with the homogeneous displacement
u = (F − I)·X (exact for P1), committing the state after every step of the path.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import dolfinx
from mpi4py import MPI

from . import checks, compat
from .material import FabricMaterial, OrthotropicMaterial
from .params import FabricParams, OrthotropicParams

MP_FORMS = ("total", "incremental", "single-frame", "orthotropic")


@dataclass
class PointResult:
    """Path results: cauchy (n, 2, 2) [Pa]; warp, weft (n, 2) current yarn vectors [m]
    (for the orthotropic law: the material axes 1 and 2, unit); angle (n,) yarn angle [deg];
    strain (n, 3): yarn log strains (ε_α, ε_γ, ε_⊥), or for the orthotropic law the accumulated
    axis strains (ε11, ε22, 2ε12)."""
    cauchy: np.ndarray
    warp: np.ndarray
    weft: np.ndarray
    angle: np.ndarray
    strain: np.ndarray


#: the deformation gradients a path may hold: |F_ij| <= F_MAX, det F in [DET_MIN, DET_MAX]
#: (beyond them the law's logarithmic strains and their exponentials leave double precision's
#: useful range: NaN stresses instead of numbers)
F_MAX, DET_MIN, DET_MAX = 1e3, 1e-6, 1e6
MAX_PATH_STEPS = 1_000_000


def _check_path(F_path):
    try:
        F = np.asarray(F_path, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("F_path must be an array of numbers of shape (n, 2, 2)") from None
    if F.ndim != 3 or F.shape[1:] != (2, 2) or not 1 <= F.shape[0] <= MAX_PATH_STEPS:
        raise ValueError(f"F_path must be an array of shape (n, 2, 2), n in [1, "
                         f"{MAX_PATH_STEPS}], got {F.shape}")
    if not np.all(np.isfinite(F)):
        raise ValueError("F_path must be finite")
    big = np.abs(F).max(axis=(1, 2))
    if np.any(big > F_MAX):
        raise ValueError(f"F_path must have |F_ij| <= {F_MAX:g}; step {int(np.argmax(big))} has "
                         f"{big.max():.3g}")
    det = np.linalg.det(F)
    if np.any(det < DET_MIN) or np.any(det > DET_MAX):
        k = int(np.argmin(det)) if det.min() < DET_MIN else int(np.argmax(det))
        raise ValueError(f"F_path must have det F in [{DET_MIN:g}, {DET_MAX:g}]; step {k} has "
                         f"det {det[k]:.3g}")
    return F


def drive(params, F_path, form: str = "total", increment: str = "log",
          orthotropic: OrthotropicParams = None) -> PointResult:
    """Run the law along ``F_path`` (n, 2, 2); ``form`` "total", "incremental", "single-frame"
    or "orthotropic" (then ``orthotropic`` gives its OrthotropicParams, or pass them as params).
    The incremental forms take each row of F_path as one increment."""
    checks.choice("form", form, MP_FORMS)
    F = _check_path(F_path)
    if form == "orthotropic":
        q = orthotropic if orthotropic is not None else params
        if not isinstance(q, OrthotropicParams):
            raise ValueError("form='orthotropic' needs OrthotropicParams (params or orthotropic=)")
    elif not isinstance(params, FabricParams):
        raise ValueError(f"params must be FabricParams, got {type(params).__name__}")

    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 1, 1, dolfinx.mesh.CellType.triangle)
    V = compat.functionspace(mesh, "Lagrange", 1, (2,))
    u = dolfinx.fem.Function(V)
    if form == "orthotropic":
        mat = OrthotropicMaterial(mesh, q, u, quadrature_degree=1)
        axes = mat.axes
        exprs = [mat.cauchy, axes[:, 0], axes[:, 1], mat.axis_strain]
    else:
        mat = FabricMaterial(mesh, params, u, form=form, increment=increment,
                             quadrature_degree=1)
        exprs = [mat.cauchy, mat.warp(), mat.weft(), mat.yarn_strains()]
    compiled = [compat.expression(e, mat.qmap.points) for e in exprs]
    cell = np.array([0], dtype=np.int32)
    n = F.shape[0]
    out = [np.zeros((n, 2, 2)), np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 3))]
    for k in range(n):
        G = F[k] - np.eye(2)
        u.interpolate(lambda x: G @ x[:2])
        vals = [compat.eval_expression(c, mesh, cell)[0] for c in compiled]
        out[0][k] = vals[0].reshape(2, 2)
        out[1][k] = vals[1]
        out[2][k] = vals[2]
        out[3][k] = vals[3]
        mat.commit()
    sig, warp, weft, strain = out
    bad = [k for k in range(n) if not (np.all(np.isfinite(sig[k])) and np.all(np.isfinite(strain[k])))]
    if bad:
        raise ValueError(f"F_path: the law gives non-finite stress or strain at step {bad[0]} "
                         "(the state there is beyond what the law can represent)")
    cos = np.sum(warp * weft, axis=1) / (np.linalg.norm(warp, axis=1) * np.linalg.norm(weft, axis=1))
    angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return PointResult(cauchy=sig, warp=warp, weft=weft, angle=angle, strain=strain)
