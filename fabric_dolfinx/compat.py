"""dolfinx 0.5 / 0.9 (/ 0.10) differences, and nothing else.

Every other module imports dolfinx features that changed between releases from here, so a new
dolfinx release touches this one file.
"""
from __future__ import annotations

import numpy as np
import ufl
import basix
import dolfinx
import dolfinx.fem
import dolfinx.fem.petsc
import dolfinx.geometry
import dolfinx.mesh

DOLFINX_VERSION = dolfinx.__version__
_V = tuple(int(p) for p in DOLFINX_VERSION.split(".")[:2])
NEW_API = _V >= (0, 7)          # basix.ufl elements, fem.functionspace, Expression.eval(mesh, ...)

if NEW_API:
    import basix.ufl


def versions() -> dict:
    """Versions of the FEniCSx stack in use (for results.json)."""
    from petsc4py import PETSc
    return {"dolfinx": DOLFINX_VERSION, "ufl": getattr(ufl, "__version__", "?"),
            "basix": basix.__version__,
            "petsc": "%d.%d.%d" % PETSc.Sys.getVersion()}


# ------------------------------------------------------------------------------------- spaces
def _cell_name(mesh) -> str:
    return mesh.ufl_cell().cellname()


def functionspace(mesh, family: str, degree: int, shape: tuple = ()):
    """Lagrange/DG space: ``shape`` () scalar, (n,) vector, (n, m) tensor."""
    if NEW_API:
        el = basix.ufl.element(family, _cell_name(mesh), degree,
                               shape=shape if shape else None)
        return dolfinx.fem.functionspace(mesh, el)
    cell = mesh.ufl_cell()
    if shape == ():
        el = ufl.FiniteElement(family, cell, degree)
    elif len(shape) == 1:
        el = ufl.VectorElement(family, cell, degree, dim=shape[0])
    else:
        el = ufl.TensorElement(family, cell, degree, shape=shape)
    return dolfinx.fem.FunctionSpace(mesh, el)


def quadrature_points(mesh, degree: int) -> np.ndarray:
    """Reference points (n, tdim) of the default scheme FFCx uses for ``quadrature_degree``."""
    ct = getattr(basix.CellType, _cell_name(mesh))
    pts, _ = basix.make_quadrature(ct, degree)
    return pts


def quadrature_space(mesh, degree: int, shape: tuple = ()):
    """Quadrature space of the default scheme at ``degree``; ``shape`` as in functionspace."""
    if NEW_API:
        el = basix.ufl.quadrature_element(_cell_name(mesh), value_shape=shape,
                                          scheme="default", degree=degree)
        return dolfinx.fem.functionspace(mesh, el)
    cell = mesh.ufl_cell()
    if shape == ():
        el = ufl.FiniteElement("Quadrature", cell, degree, quad_scheme="default")
    elif len(shape) == 1:
        el = ufl.VectorElement("Quadrature", cell, degree, dim=shape[0],
                               quad_scheme="default")
    else:
        el = ufl.TensorElement("Quadrature", cell, degree, shape=shape,
                               quad_scheme="default")
    return dolfinx.fem.FunctionSpace(mesh, el)


def quadrature_measure(mesh, degree: int, subdomain_data=None, name: str = "dx"):
    """Measure whose points are those of :func:`quadrature_space` at the same degree."""
    md = {"quadrature_degree": degree, "quadrature_scheme": "default"}
    return ufl.Measure(name, domain=mesh, subdomain_data=subdomain_data, metadata=md)


# -------------------------------------------------------------------------------------- forms
def form(expr, form_compiler_options=None, jit_options=None):
    """fem.form; the option keywords were ``form_compiler_params``/``jit_params`` before 0.6."""
    fco, jo = dict(form_compiler_options or {}), dict(jit_options or {})
    if _V >= (0, 6):
        return dolfinx.fem.form(expr, form_compiler_options=fco, jit_options=jo)
    return dolfinx.fem.form(expr, form_compiler_params=fco, jit_params=jo)


# --------------------------------------------------------------------------------- expressions
def expression(expr, points: np.ndarray):
    """Compile a UFL expression at reference points (compiled once; evaluate with eval_expression)."""
    return dolfinx.fem.Expression(expr, points)


def eval_expression(expr, mesh, cells: np.ndarray) -> np.ndarray:
    """Values (ncells, npoints * value_size) of a compiled Expression on ``cells``."""
    if NEW_API:
        out = expr.eval(mesh, cells)
    else:
        out = expr.eval(cells)
    return np.asarray(out).reshape(len(cells), -1)


def expr_domain(expr):
    """The mesh domain of a UFL expression, or None (pure constants)."""
    try:
        from ufl.domain import extract_unique_domain
        return extract_unique_domain(expr)
    except ImportError:
        return expr.ufl_domain()


# ------------------------------------------------------------------------------------ vectors
def petsc_vec(f):
    """The PETSc Vec that wraps a Function's values."""
    return f.x.petsc_vec if hasattr(f.x, "petsc_vec") else f.vector


def apply_lifting(b, a_forms, bcs, x0, alpha: float):
    """``b -= alpha * A (g - x0)`` for Dirichlet data, keyword renamed scale -> alpha."""
    try:
        dolfinx.fem.petsc.apply_lifting(b, a_forms, bcs=bcs, x0=x0, alpha=alpha)
    except TypeError:
        dolfinx.fem.petsc.apply_lifting(b, a_forms, bcs=bcs, x0=x0, scale=alpha)


def set_bc(b, bcs, x0=None, alpha: float = 1.0):
    """Set Dirichlet rows of ``b`` to ``alpha * (g - x0)``."""
    try:
        dolfinx.fem.petsc.set_bc(b, bcs, x0, alpha=alpha)
    except TypeError:
        dolfinx.fem.petsc.set_bc(b, bcs, x0, scale=alpha)


def scalar_type():
    return getattr(dolfinx, "default_scalar_type", None) or np.float64


# ----------------------------------------------------------------------------------- geometry
def bb_tree(mesh, dim: int):
    if hasattr(dolfinx.geometry, "bb_tree"):
        return dolfinx.geometry.bb_tree(mesh, dim)
    return dolfinx.geometry.BoundingBoxTree(mesh, dim)


def cells_at_points(mesh, points: np.ndarray) -> np.ndarray:
    """One local cell per point (-1 where the point is not on this rank); points (n, 3)."""
    tree = bb_tree(mesh, mesh.topology.dim)
    pts = np.ascontiguousarray(points, dtype=np.float64)
    cand = dolfinx.geometry.compute_collisions_points(tree, pts) if hasattr(
        dolfinx.geometry, "compute_collisions_points") else \
        dolfinx.geometry.compute_collisions(tree, pts)
    coll = dolfinx.geometry.compute_colliding_cells(mesh, cand, pts)
    out = np.full(len(pts), -1, dtype=np.int32)
    for i in range(len(pts)):
        c = coll.links(i)
        if len(c):
            out[i] = c[0]
    return out


def num_owned_cells(mesh) -> int:
    return mesh.topology.index_map(mesh.topology.dim).size_local


def mesh_geometry_dofmap(mesh) -> np.ndarray:
    """Geometry dofmap as an (ncells, nnodes) array."""
    dm = mesh.geometry.dofmap
    if hasattr(dm, "array"):            # 0.5: AdjacencyList
        n = len(dm.links(0))
        return dm.array.reshape(-1, n)
    return np.asarray(dm)


# --------------------------------------------------------------------------------------- gmsh
def gmsh_initialize():
    """gmsh.initialize() that leaves the process's SIGINT handler alone: gmsh 4.11 and later
    (Debian 13) set SIGINT to its default action unless ``interruptible=False`` (and do not
    restore it at finalize), which would end a run on Ctrl-C without closing its files;
    gmsh 4.8 (Debian 12) has no such argument and touches no handler."""
    import gmsh
    try:
        gmsh.initialize(interruptible=False)
    except TypeError:
        gmsh.initialize()


def model_to_mesh(model, comm, rank: int, gdim: int, ghost_mode: str = "none"):
    """(mesh, cell_tags, facet_tags) from a gmsh model; collective: call on every rank.

    ghost_mode "shared_facet" ghosts the cells across facets shared between ranks (needed by
    interior-facet integrals); 0.5 always does so, from 0.7 the default is "none"."""
    from dolfinx.io import gmshio
    if ghost_mode not in ("none", "shared_facet"):
        raise ValueError(f"ghost_mode must be 'none' or 'shared_facet', got {ghost_mode!r}")
    if NEW_API and ghost_mode == "shared_facet":
        part = dolfinx.mesh.create_cell_partitioner(dolfinx.mesh.GhostMode.shared_facet)
        out = gmshio.model_to_mesh(model, comm, rank, gdim=gdim, partitioner=part)
    else:
        out = gmshio.model_to_mesh(model, comm, rank, gdim=gdim)
    if hasattr(out, "mesh"):            # 0.10 MeshData
        return out.mesh, out.cell_tags, out.facet_tags
    return out[0], out[1], out[2]


def xdmf_file(comm, path, mode="w"):
    from dolfinx.io import XDMFFile
    return XDMFFile(comm, str(path), mode)


# -------------------------------------------------------------------------------- dofmaps
def cell_dofs(V) -> np.ndarray:
    """Dofmap of V as an (ncells incl. ghosts, ndofs per cell) array of block indices."""
    dl = V.dofmap.list
    if hasattr(dl, "array"):            # 0.5: AdjacencyList
        n = V.dofmap.dof_layout.num_dofs
        return dl.array.reshape(-1, n)
    return np.asarray(dl)


def quadrature_degree_of(V):
    """The degree of V's quadrature element, or None when V is not a quadrature space."""
    el = V.ufl_element()
    fam = getattr(el, "family", None)
    fam = fam() if callable(fam) else fam
    name = str(fam or getattr(el, "family_name", "") or type(el).__name__).lower()
    if "quadrature" not in name:
        return None
    return element_degree(V)


def element_degree(V) -> int:
    """Polynomial degree of the element of V."""
    el = V.ufl_element()
    d = el.degree
    return int(d() if callable(d) else d)




def create_mesh(comm, cells: np.ndarray, x: np.ndarray, cell: str, gdim: int, degree: int = 1):
    """Mesh from a cell-vertex array and coordinates (n, gdim); a surface mesh when gdim > tdim."""
    if NEW_API:
        domain = ufl.Mesh(basix.ufl.element("Lagrange", cell, degree, shape=(gdim,)))
    else:
        domain = ufl.Mesh(ufl.VectorElement("Lagrange", ufl.Cell(cell, geometric_dimension=gdim),
                                            degree, dim=gdim))
    return dolfinx.mesh.create_mesh(comm, cells, x, domain)


# ------------------------------------------------------------------------- explicit dynamics
def assemble_vector_into(b: np.ndarray, form) -> None:
    """Add the local contributions of a linear form into the array ``b`` (ghosts included;
    follow with :func:`scatter_reverse_add`)."""
    dolfinx.fem.assemble_vector(b, form)


def scatter_reverse_add(x) -> None:
    """Sum ghost contributions of a Function's ``x`` (la.Vector) into their owners."""
    import dolfinx.la
    mode = dolfinx.la.InsertMode.add if hasattr(dolfinx.la, "InsertMode") else dolfinx.la.ScatterMode.add
    x.scatter_reverse(mode)


# ---------------------------------------------------------------------------------- PETSc
def snes_divergence_test_off() -> int:
    """Value of ``-snes_divergence_tolerance`` that switches SNES's divergence test off:
    PETSC_UNLIMITED (-3) from PETSc 3.22 on, where -1 means "default" (1e4); -1 before."""
    from petsc4py import PETSc
    return int(getattr(PETSc, "UNLIMITED", -1))
