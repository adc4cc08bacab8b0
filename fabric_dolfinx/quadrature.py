"""Quadrature spaces, compiled Expressions evaluated into them, committed state copies.

A :class:`QuadratureMap` owns the quadrature spaces of one mesh at one degree, the matching
integration measure ``dx`` and the reference points; it compiles each UFL expression once and
evaluates it vectorised over all owned cells into quadrature Functions.
"""
from __future__ import annotations

import numpy as np
import ufl
import dolfinx

from . import checks, compat

#: the highest quadrature degree taken (degree 20: 121 points a triangle, 121 a quadrilateral)
MAX_DEGREE = 20


class QuadratureMap:
    """Quadrature data of ``mesh`` at ``degree`` (default scheme, so ``self.dx`` matches)."""

    def __init__(self, mesh, degree: int):
        checks.integer("quadrature_degree", degree, 0, MAX_DEGREE)
        self.mesh = mesh
        self.degree = int(degree)
        self.points = compat.quadrature_points(mesh, self.degree)
        self.dx = compat.quadrature_measure(mesh, self.degree)
        self.num_points = self.points.shape[0]
        self._spaces = {}
        self.owned_cells = np.arange(compat.num_owned_cells(mesh), dtype=np.int32)

    def space(self, shape: tuple = ()):
        shape = tuple(shape)
        if shape not in self._spaces:
            V = compat.quadrature_space(self.mesh, self.degree, shape)
            self._spaces[shape] = (V, compat.cell_dofs(V))
        return self._spaces[shape][0]

    def function(self, shape: tuple = (), name: str = "q") -> dolfinx.fem.Function:
        f = dolfinx.fem.Function(self.space(shape), name=name)
        return f

    def compile(self, expr):
        """Compile a UFL expression at the quadrature points (do this once, outside loops)."""
        return compat.expression(expr, self.points)

    def eval(self, compiled) -> np.ndarray:
        """Values (n_owned_cells · n_points, value size) of a compiled Expression."""
        vals = compat.eval_expression(compiled, self.mesh, self.owned_cells)
        return vals.reshape(len(self.owned_cells) * self.num_points, -1)

    def write(self, f, values: np.ndarray):
        """Write owned point values (n_owned_points, size) into a quadrature Function; ghosts updated."""
        self._write(f, values)

    def _owned_dofs(self, shape) -> np.ndarray:
        """Block-dof indices of the owned points of the space of ``shape`` (cached; a slice when
        they are contiguous)."""
        shape = tuple(shape)
        key = ("owned", shape)
        if key not in self._spaces:
            d = np.ascontiguousarray(self._spaces[shape][1][self.owned_cells].ravel())
            # the usual numbering: owned points first, in cell order -> a slice (a view, no gather)
            if d.size and np.array_equal(d, np.arange(d[0], d[0] + d.size)):
                d = slice(int(d[0]), int(d[0]) + d.size)
            self._spaces[key] = d
        return self._spaces[key]

    def _write(self, f, values: np.ndarray):
        shape = f.ufl_shape
        dofs = self._owned_dofs(shape)
        bs = int(np.prod(shape)) if shape else 1
        arr = f.x.array.reshape(-1, bs)
        arr[dofs] = values.reshape(-1, bs)
        f.x.scatter_forward()

    def evaluate(self, compiled, out: dolfinx.fem.Function):
        """Evaluate a compiled Expression on every owned cell into ``out`` (ghosts updated)."""
        vals = compat.eval_expression(compiled, self.mesh, self.owned_cells)
        self._write(out, vals)

    def fill(self, out: dolfinx.fem.Function, value):
        """Set a quadrature Function to a constant value (scalar/vector/tensor)."""
        v = np.asarray(value, dtype=float).reshape(-1)
        bs = v.size
        arr = out.x.array.reshape(-1, bs)
        arr[:] = v
        out.x.scatter_forward()

    def values(self, f) -> np.ndarray:
        """Owned values of a quadrature Function as (n_owned_points, *shape)."""
        shape = tuple(f.ufl_shape)
        dofs = self._owned_dofs(shape)
        bs = int(np.prod(shape)) if shape else 1
        out = f.x.array.reshape(-1, bs)[dofs]
        if isinstance(dofs, slice):
            out = out.copy()              # a copy, as the gather gives: callers may modify it
        return out.reshape((-1,) + shape)

    def set_from(self, out, value):
        """Fill ``out`` from a constant, a UFL expression (of x, Functions …) or a Function."""
        if isinstance(value, dolfinx.fem.Function) and value.function_space == out.function_space:
            out.x.array[:] = value.x.array
            return
        if isinstance(value, ufl.core.expr.Expr) and compat.expr_domain(value) is not None:
            self.evaluate(self.compile(value), out)
            return
        self.fill(out, np.asarray(value, dtype=float))
