"""Helpers for the law tests: homogeneous states on tiny meshes (independent of the package's
material-point driver)."""
import numpy as np
import dolfinx
import dolfinx.fem.petsc
import ufl
from mpi4py import MPI

from fabric_dolfinx import compat


def square_mesh(comm=MPI.COMM_SELF, n=1, cell=dolfinx.mesh.CellType.triangle):
    return dolfinx.mesh.create_unit_square(comm, n, n, cell)


def homogeneous_u(mesh, F):
    """P1 displacement u = (F − I)·X (exact for a homogeneous F)."""
    gdim = mesh.geometry.dim
    V = compat.functionspace(mesh, "Lagrange", 1, (gdim,))
    u = dolfinx.fem.Function(V)
    G = np.asarray(F, dtype=float) - np.eye(gdim)
    u.interpolate(lambda x: G @ x[:gdim])
    return u


def eval_at_first_point(mesh, expr, points):
    e = compat.expression(expr, points)
    return compat.eval_expression(e, mesh, np.array([0], dtype=np.int32))[0]


def dense(A):
    """A PETSc matrix (serial) as a numpy array."""
    A.assemble()
    m, n = A.getSize()
    return A.getValues(range(m), range(n))


def rotation(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])
