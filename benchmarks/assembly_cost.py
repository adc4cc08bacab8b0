"""Cost of assembling residual + Jacobian with the fabric law vs a plain neo-Hookean residual.

Same mesh, same P1/Q1 space, same quadrature degree. Prints measured ratios (the project's
goals: total ≤ 2×, incremental ≤ 3× including its state update). Run:

    python benchmarks/assembly_cost.py [--n 200] [--cell quadrilateral] [--repeat 5]
    mpirun -n 2 python benchmarks/assembly_cost.py
"""
import argparse
import time

import numpy as np
import ufl
import dolfinx
import dolfinx.fem.petsc
from mpi4py import MPI

from fabric_dolfinx import compat, params
from fabric_dolfinx.material import FabricMaterial


def neo_hookean_residual(u, v, dx, mu=1e6, lmbda=1e6):
    d = len(u)
    F = ufl.variable(ufl.Identity(d) + ufl.grad(u))
    J = ufl.det(F)
    psi = mu / 2 * (ufl.tr(F.T * F) - d - 2 * ufl.ln(J)) + lmbda / 2 * ufl.ln(J) ** 2
    return ufl.inner(ufl.diff(psi, F), ufl.grad(v)) * dx


def timed(fn, repeat):
    fn()                                    # warm-up (JIT, sparsity)
    best = np.inf
    for _ in range(repeat):
        MPI.COMM_WORLD.barrier()
        t = time.perf_counter()
        fn()
        best = min(best, MPI.COMM_WORLD.allreduce(time.perf_counter() - t, op=MPI.MAX))
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="cells per side (default 200)")
    ap.add_argument("--cell", choices=["quadrilateral", "triangle"], default="quadrilateral")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    comm = MPI.COMM_WORLD
    ct = getattr(dolfinx.mesh.CellType, a.cell)
    mesh = dolfinx.mesh.create_rectangle(comm, [np.zeros(2), np.array([0.2, 0.2])], [a.n, a.n], ct)
    V = compat.functionspace(mesh, "Lagrange", 1, (2,))
    u = dolfinx.fem.Function(V)
    rng = np.random.default_rng(comm.rank)
    u.x.array[:] = rng.normal(scale=1e-4, size=u.x.array.size)
    u.x.scatter_forward()
    v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
    p = params.table1_shear(warp0_m=(0.0064, 0.0005), weft0_m=(0.0003, 0.0064))

    def cost(R, extra=None):
        Rf = dolfinx.fem.form(R)
        Jf = dolfinx.fem.form(ufl.derivative(R, u, du))
        b = dolfinx.fem.petsc.create_vector(Rf)
        A = dolfinx.fem.petsc.create_matrix(Jf)

        def run():
            if extra is not None:
                extra()
            with b.localForm() as bl:
                bl.set(0.0)
            dolfinx.fem.petsc.assemble_vector(b, Rf)
            A.zeroEntries()
            dolfinx.fem.petsc.assemble_matrix(A, Jf)
            A.assemble()
        return timed(run, a.repeat)

    rows = []
    mat_t = FabricMaterial(mesh, p, u, form="total")
    qdeg = mat_t.qmap.degree
    t_ref = cost(neo_hookean_residual(u, v, mat_t.dx))
    rows.append(("neo-Hookean (reference)", t_ref))
    rows.append(("fabric, total form", cost(mat_t.internal_work(v))))
    mat_i = FabricMaterial(mesh, p, u, form="incremental")
    rows.append(("fabric, incremental (no commit)", cost(mat_i.internal_work(v))))
    rows.append(("fabric, incremental + commit every call", cost(mat_i.internal_work(v), mat_i.commit)))
    mat_s = FabricMaterial(mesh, p, u, form="single-frame")
    rows.append(("fabric, single-frame", cost(mat_s.internal_work(v))))
    ncells = comm.allreduce(compat.num_owned_cells(mesh), op=MPI.SUM)
    if comm.rank == 0:
        print(f"dolfinx {compat.DOLFINX_VERSION}, {comm.size} rank(s), {ncells} {a.cell} cells, "
              f"P1 vector, quadrature degree {qdeg}; residual + Jacobian assembly, best of {a.repeat}")
        for name, t in rows:
            print(f"  {name:42s} {t * 1e3:9.2f} ms   ratio {t / t_ref:5.2f}")


if __name__ == "__main__":
    main()
