# # Add the fabric law to an existing dolfinx model
#
# This is an ordinary dolfinx hyperelasticity script — a compressible neo-Hookean rubber sheet
# (plane strain, 2D) stretched along x, solved with dolfinx's own Newton solver. The lines
# marked `# + fabric` are all it takes to reinforce the sheet with a woven fabric of the
# paper's Table 1 (warp along x, weft along y): the law adds its internal virtual work to the
# residual, and dolfinx differentiates the sum for the consistent tangent.
#
# Run: `python3 demos/add_to_your_model.py [--quick] [--out DIR]` (also with `mpirun -n 2`).

import argparse
import json
from pathlib import Path

import numpy as np
import ufl
import dolfinx
import dolfinx.fem.petsc
import dolfinx.nls.petsc
from mpi4py import MPI
from petsc4py import PETSc

from fabric_dolfinx import FabricMaterial, table1_shear, compat       # + fabric

ap = argparse.ArgumentParser()
ap.add_argument("--quick", action="store_true", help="coarse mesh, two load steps")
ap.add_argument("--out", type=Path, default=Path("results/add_to_your_model"))
args = ap.parse_args()

# ## The user's model: mesh, space, neo-Hookean rubber
n = 8 if args.quick else 32
L = 0.2                                                    # side [m]
mesh = dolfinx.mesh.create_rectangle(MPI.COMM_WORLD, [np.zeros(2), np.array([L, L])], [n, n],
                                     dolfinx.mesh.CellType.quadrilateral)
V = compat.functionspace(mesh, "Lagrange", 1, (2,))
u = dolfinx.fem.Function(V, name="displacement_m")
v = ufl.TestFunction(V)
E, nu, thickness = 5e6, 0.45, 1e-3                         # rubber [Pa], [-], [m]
mu, lmbda = E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))
F = ufl.variable(ufl.Identity(2) + ufl.grad(u))
J = ufl.det(F)
psi = mu / 2 * (ufl.tr(F.T * F) - 2 - 2 * ufl.ln(J)) + lmbda / 2 * ufl.ln(J) ** 2
R = thickness * ufl.inner(ufl.diff(psi, F), ufl.grad(v)) * ufl.dx

fabric = FabricMaterial(mesh, table1_shear(), u)                      # + fabric
R = R + fabric.internal_work(v)                                       # + fabric

# ## Supports: left edge held in x, corner held in y, right edge pulled
fdim = mesh.topology.dim - 1
left = dolfinx.mesh.locate_entities_boundary(mesh, fdim, lambda x: np.isclose(x[0], 0.0))
right = dolfinx.mesh.locate_entities_boundary(mesh, fdim, lambda x: np.isclose(x[0], L))
corner = dolfinx.mesh.locate_entities_boundary(mesh, 0, lambda x: np.isclose(x[0], 0) & np.isclose(x[1], 0))
pull = dolfinx.fem.Constant(mesh, PETSc.ScalarType(0.0))
zero = dolfinx.fem.Constant(mesh, PETSc.ScalarType(0.0))
bcs = [dolfinx.fem.dirichletbc(zero, dolfinx.fem.locate_dofs_topological(V.sub(0), fdim, left), V.sub(0)),
       dolfinx.fem.dirichletbc(pull, dolfinx.fem.locate_dofs_topological(V.sub(0), fdim, right), V.sub(0)),
       dolfinx.fem.dirichletbc(zero, dolfinx.fem.locate_dofs_topological(V.sub(1), 0, corner), V.sub(1))]

# ## dolfinx's Newton solver, load steps
problem = dolfinx.fem.petsc.NonlinearProblem(R, u, bcs)
solver = dolfinx.nls.petsc.NewtonSolver(mesh.comm, problem)
solver.rtol, solver.atol = 1e-10, 1e-6
stretch = 1.02
for k, t in enumerate(np.linspace(0, 1, 3 if args.quick else 6)[1:]):
    pull.value = t * (stretch - 1.0) * L
    its, converged = solver.solve(u)
    fabric.commit()                                                   # + fabric
    if mesh.comm.rank == 0:
        print(f"step {k + 1}: pull {pull.value * 1e3:.2f} mm, {its} Newton iterations")

# ## Results: the warp strain must be ln(stretch) everywhere (homogeneous stretch)
eps = fabric.qmap.function((3,), "yarn_strains")
fabric.qmap.evaluate(fabric.qmap.compile(fabric.yarn_strains()), eps)
e = fabric.qmap.values(eps)
lo = mesh.comm.allreduce(e[:, 0].min(), op=MPI.MIN)
hi = mesh.comm.allreduce(e[:, 0].max(), op=MPI.MAX)
if mesh.comm.rank == 0:
    args.out.mkdir(parents=True, exist_ok=True)
    res = {"stretch": stretch, "warp_strain_min": lo, "warp_strain_max": hi,
           "ln_stretch": float(np.log(stretch)), "newton_iterations_last_step": int(its)}
    (args.out / "results.json").write_text(json.dumps(res, indent=1))
    print(f"warp strain in [{lo:.6e}, {hi:.6e}], ln(stretch) = {np.log(stretch):.6e}")
