"""Post-processing: projections for XDMF, results.json, plots (matplotlib, rank 0).

Quadrature Functions cannot be written to XDMF (dolfinx 0.5 segfaults), so fields are
projected onto DG0 (cell averages, exact L2 projection) or P1 (lumped L2 projection) first.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import ufl
import dolfinx
import dolfinx.fem.petsc
import dolfinx.mesh
from mpi4py import MPI
from petsc4py import PETSc

from . import compat


class Projector:
    """L2 projection of UFL expressions onto a DG0 or P1 space, forms compiled once per expression.

    kind "DG0": cell averages (diagonal mass matrix, exact); "P1": lumped mass (nodal average).
    ``dx`` should be the material's quadrature measure when the expressions read quadrature data.
    """

    def __init__(self, mesh, kind: str = "DG0", shape: tuple = (), dx=None):
        if kind not in ("DG0", "P1"):
            raise ValueError(f"kind must be 'DG0' or 'P1', got {kind!r}")
        family, deg = ("DG", 0) if kind == "DG0" else ("Lagrange", 1)
        self.V = compat.functionspace(mesh, family, deg, shape)
        self.dx = dx if dx is not None else ufl.dx(domain=mesh)
        w = ufl.TestFunction(self.V)
        ones = ufl.as_tensor(np.ones(shape).tolist()) if shape else 1.0
        m = dolfinx.fem.form(ufl.inner(ones, w) * ufl.dx(domain=mesh))
        self._lumped = dolfinx.fem.petsc.assemble_vector(m)
        self._lumped.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        self._w = w
        self._forms = {}

    def __call__(self, expr, out: dolfinx.fem.Function = None, name: str = None):
        """Project ``expr`` into ``out`` (created when None) and return it."""
        key = id(expr)
        if key not in self._forms:
            self._forms[key] = (expr, dolfinx.fem.form(ufl.inner(expr, self._w) * self.dx))
        L = self._forms[key][1]
        if out is None:
            out = dolfinx.fem.Function(self.V, name=name or "field")
        b = dolfinx.fem.petsc.assemble_vector(L)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        vec = compat.petsc_vec(out)
        vec.pointwiseDivide(b, self._lumped)
        out.x.scatter_forward()
        b.destroy()
        return out


def cell_vertices(u, num_cells=None):
    """Reference and current vertex positions (n_owned_cells, k, gdim) [m] of the owned cells of
    u's mesh, in polygon order (quadrilaterals reordered from dolfinx's tensor-product order),
    from the vertex dofs of u's Lagrange space (P1 or higher: the first k dofs of a cell)."""
    V = u.function_space
    mesh = V.mesh
    gdim = mesh.geometry.dim
    nc = compat.num_owned_cells(mesh) if num_cells is None else num_cells
    k = 4 if mesh.topology.cell_type == dolfinx.mesh.CellType.quadrilateral else 3
    cells = compat.cell_dofs(V)[:nc, :k]
    if k == 4:
        cells = cells[:, [0, 1, 3, 2]]
    X = V.tabulate_dof_coordinates()[:, :gdim]
    U = u.x.array.reshape(-1, gdim)
    ref = X[cells]
    return ref, ref + U[cells]


def gather_rows(comm, arrays, root: int = 0):
    """Arrays with one row per owned item (cells, points) on each rank, concatenated on ``root``
    in rank order (a tuple); None on the other ranks. Collective."""
    parts = comm.gather(tuple(np.asarray(a) for a in arrays), root=root)
    if comm.rank != root:
        return None
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(len(arrays)))


def write_json(path, data: dict, comm=MPI.COMM_WORLD):
    """Write results.json on rank 0 (numpy values converted), atomically (a temporary file
    renamed)."""
    if comm.rank != 0:
        return

    def conv(o):
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, (np.floating, np.integer)):
            return o.item()
        if isinstance(o, Path):
            return str(o)
        raise TypeError(f"not JSON serialisable: {type(o)}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as f:                # atomic: a reader sees the old file or the new
        json.dump(data, f, indent=1, default=conv)
    os.replace(tmp, path)


def _git_commit():
    """The commit of the checkout this package runs from, or None (an installed copy)."""
    import subprocess
    here = Path(__file__).resolve().parent
    if not (here.parent / ".git").exists():
        return None
    try:
        r = subprocess.run(["git", "-C", str(here.parent), "rev-parse", "HEAD"],
                           capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return (r.stdout.strip() or None) if r.returncode == 0 else None


def metadata(comm=MPI.COMM_WORLD) -> dict:
    """Versions (fabric_dolfinx's and its git commit when run from a checkout, the FEniCSx
    stack's), the command line, ranks and date for results.json."""
    import sys
    from . import __version__
    return {"versions": {"fabric_dolfinx": __version__, "git_commit": _git_commit(),
                         **compat.versions()},
            "command_line": list(sys.argv), "mpi_ranks": comm.size,
            "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def plt():
    """matplotlib.pyplot with a non-interactive backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as pyplot
    return pyplot


def save_figure(fig, path, dpi=110):
    """tight_layout, create the folder, write the PNG, close the figure; returns the path."""
    from pathlib import Path
    path = Path(path)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt().close(fig)
    return path


class Progress:
    """One line per step on rank 0 (step, load, iterations, wall time); silent when quiet."""

    def __init__(self, comm=MPI.COMM_WORLD, quiet=False, stream=None):
        self.comm, self.quiet = comm, quiet
        self.t0 = time.perf_counter()
        self.stream = stream

    def __call__(self, msg: str):
        if self.quiet or self.comm.rank != 0:
            return
        print(f"[{time.perf_counter() - self.t0:8.2f} s] {msg}", file=self.stream, flush=True)


def material_fields(material, kind: str = "DG0") -> dict:
    """Derived fields of a FabricMaterial projected for XDMF: name -> (expression, Projector).

    yarn_angle_deg, shear_angle_deg [deg]; yarn_strains (ε_α, ε_γ, ε_⊥) [-]; warp_m, weft_m
    (current yarn vectors, m). Call :func:`project_fields` to (re)compute the Functions.
    """
    mesh, dx = material.mesh, material.dx
    gdim = mesh.geometry.dim
    scalar = Projector(mesh, kind, (), dx=dx)
    vec3 = Projector(mesh, kind, (3,), dx=dx)
    vecg = Projector(mesh, kind, (gdim,), dx=dx)
    return {"yarn_angle_deg": (material.yarn_angle_deg(), scalar),
            "shear_angle_deg": (material.shear_angle_deg(), scalar),
            "yarn_strains": (material.yarn_strains(), vec3),
            "warp_m": (material.warp(), vecg),
            "weft_m": (material.weft(), vecg)}


def project_fields(fields: dict, out: dict = None) -> dict:
    """Project every field of :func:`material_fields`; reuses the Functions of ``out``."""
    out = {} if out is None else out
    for name, (expr, proj) in fields.items():
        out[name] = proj(expr, out.get(name), name=name)
    return out
