"""Boundary conditions by tag, component or point, and the reaction force on a tagged edge."""
from __future__ import annotations

import numpy as np
import dolfinx
from mpi4py import MPI

from . import compat


def facet_dofs(V, facet_tags, tag: int, component=None):
    """Dofs of V (or of its sub-space ``component``) on the facets tagged ``tag``."""
    mesh = V.mesh
    fdim = mesh.topology.dim - 1
    facets = facet_tags.find(tag)
    if component is None:
        return dolfinx.fem.locate_dofs_topological(V, fdim, facets)
    return dolfinx.fem.locate_dofs_topological(V.sub(component), fdim, facets)


def fix_component(V, dofs, component, value=0.0):
    """Dirichlet condition u_component = value [m] (a Constant, so it can be changed)."""
    c = dolfinx.fem.Constant(V.mesh, compat.scalar_type()(value))
    return dolfinx.fem.dirichletbc(c, dofs, V.sub(component)), c


def hold_out_of_plane(V):
    """Dirichlet condition u_z = 0 on every node: a planar membrane embedded as a surface in 3D
    has no stiffness out of its plane (an in-plane scene on a gdim-3 mesh)."""
    Vz, _ = V.sub(2).collapse()
    dofs = dolfinx.fem.locate_dofs_geometrical((V.sub(2), Vz), lambda x: np.full(x.shape[1], True))[0]
    return fix_component(V, dofs, 2)[0]


def point_dofs(V, point, component, tol=1e-10):
    """Dofs (in V) of component ``component`` at the vertex ``point`` (may be empty on a rank)."""
    p = np.asarray(point, dtype=float)

    def at(x):
        return np.linalg.norm(x[:len(p)].T - p, axis=1) < tol
    Vc, _ = V.sub(component).collapse()
    return dolfinx.fem.locate_dofs_geometrical((V.sub(component), Vc), at)[0]


class ReactionForce:
    """R = ∫ P : ∇w dA with w = e_component on a tagged edge: the force [N] the supports carry there."""

    def __init__(self, material, V, facet_tags, tag, component):
        mesh = V.mesh
        self.w = dolfinx.fem.Function(V)
        fdim = mesh.topology.dim - 1
        Vc, _ = V.sub(component).collapse()
        dofs = dolfinx.fem.locate_dofs_topological((V.sub(component), Vc), fdim,
                                                   facet_tags.find(tag))[0]
        self.w.x.array[dofs] = 1.0
        self.w.x.scatter_forward()
        self.form = dolfinx.fem.form(material.internal_work(self.w))
        self.comm = mesh.comm

    def __call__(self) -> float:
        return self.comm.allreduce(dolfinx.fem.assemble_scalar(self.form), op=MPI.SUM)
