"""Parallel speed-up of an implicit solve with the fabric law (1 vs N ranks, same answer).

A 0.2 m square sheet of n×n Q1 cells, Table 1 fabric with slightly non-orthogonal yarns, left
edge clamped, right edge moved by (2 mm, 4 mm); one Newton solve (MUMPS). Prints the cells,
the wall time of set-up, of the solve and of one residual+Jacobian assembly, and the stored
energy (which must agree between rank counts). Run it on 1 and on 2 ranks:

    python benchmarks/mpi_scaling.py --n 320 && mpirun -n 2 python benchmarks/mpi_scaling.py --n 320

and, for the machine's ceiling (two independent serial copies at once; no answer is compared):

    mpirun -n 2 python benchmarks/mpi_scaling.py --n 320 --ceiling
"""
import argparse
import time

import numpy as np
import ufl
import dolfinx
from mpi4py import MPI
from petsc4py import PETSc

from fabric_dolfinx import compat, params
from fabric_dolfinx.material import FabricMaterial
from fabric_dolfinx.solvers import SNESProblem


#: linear solvers of the Newton steps (PETSc options). Measured at 102 400 cells on a 2-core VM
#: ("phases" from PETSc's log events; solve = the Newton solve alone; docs/performance.md):
#: - "mumps" = LU: 17.6 s on 1 rank (factorisation 15.7 s), 11.2 s on 2 ranks (1.58); whole
#:   process 16.3 -> 14.4 s (medians of 3 pairs, 1.13).
#: - "mumps-ldlt" (SNESProblem(symmetric=True), the cases' default for the symmetric tangent of
#:   the total form, with MUMPS's null-pivot detection ICNTL(24) = 1: without it one dry start
#:   from the exactly singular tangent failed on PETSc 3.22 with 2 ranks): solve 10.5–10.9 s on
#:   1 rank (Cholesky factorisations 9.4 s of it), 6.6–7.2 s on 2 ranks (1.47–1.60); whole
#:   process 12.0 -> 8.2 s (1.45); 1.6x faster than LU on 1 rank. The simple-shear scene at
#:   102 400 cells: 468.9 s serially, 322.9 s on 2 ranks (1.45; LU 613.6 / 432.8 s, 1.42).
#: - Work per rank (MUMPS RINFO(3), LU, 40 000 cells): 1.38e9 and 1.39e9 flops on the 2 ranks
#:   against 3.19e9 on 1: balanced; MUMPS's own timers (--icntl 4=2) give 0.65 of the serial
#:   rate per rank = 0.83 (two concurrent copies contend for memory) x 0.78 (MUMPS's parallel
#:   overhead at the shared top of the elimination tree).
#: - OpenBLAS instead of Debian's reference BLAS (libopenblas0-serial): LDLᵀ solve 4.9–5.1 s on
#:   1 rank, 3.2–3.3 s on 2 (1.47–1.58); LU 6.7 s on 1 rank.
#: - METIS or SCOTCH ordering (mumps-metis, mumps-scotch): Debian 12's MUMPS has neither and
#:   falls back to PORD; parallel analysis (ICNTL(28) = 2) fails with "Error in external library"
#:   in Debian 12's MUMPS; PETSc's own orderings are ignored with LDLᵀ and 70x slower with LU.
#: - SuperLU_DIST: 21.7 -> 16.7 s (1.30).
#: - Not usable here: BDDC (dolfinx 0.5.2's MATIS assembly segfaults on 2 ranks); a lagged LU as
#:   GMRES preconditioner (561 iterations, 137 s); CG + GAMG (no convergence in 2000
#:   iterations) and GMRES + BoomerAMG (287 s): Ẽ ~ 1e5 N yarns against a 10 N shear rigidity;
#:   GMRES + overlapping Schwarz (no convergence: the trellis's near-zero modes are global);
#:   ICNTL(13) = 1 (1.00x) and block low-rank (mumps-blr: 2-rank speed-up 1.06).
#: - The ceiling (--ceiling): each of 2 ranks solves its own serial copy at the same time, so
#:   2 x (1-rank time) / (their time) bounds what 2 ranks can give on this machine: 1.67 (LU,
#:   whole process), against 1.35 reached; solve phase 1.68–1.71 against 1.19–1.48; at 230 400
#:   cells 1.60 against 1.39–1.46.
#: Energies agree between rank counts to 13 digits in every run.
SOLVERS = {"mumps": {},                  # LU
           "mumps-ldlt": {},             # LDLᵀ (SNESProblem(symmetric=True)), as the cases
           "mumps-blr": {"mat_mumps_icntl_35": 1, "mat_mumps_cntl_7": 1e-12},
           "mumps-verbose": {"mat_mumps_icntl_4": 2},
           "mumps-metis": {"mat_mumps_icntl_7": 5},
           "mumps-scotch": {"mat_mumps_icntl_7": 3},
           "mumps-parmetis": {"mat_mumps_icntl_28": 2, "mat_mumps_icntl_29": 2},
           "mumps-ptscotch": {"mat_mumps_icntl_28": 2, "mat_mumps_icntl_29": 1},
           "superlu_dist": {"pc_factor_mat_solver_type": "superlu_dist"},
           "mumps-lagged": {"snes_lag_preconditioner": 100, "ksp_type": "gmres", "ksp_rtol": 1e-10,
                            "ksp_max_it": 200},
           "gmres-asm": {"ksp_type": "gmres", "pc_type": "asm", "pc_asm_overlap": 4,
                         "sub_ksp_type": "preonly", "sub_pc_type": "lu",
                         "sub_pc_factor_mat_solver_type": "mumps", "ksp_rtol": 1e-10,
                         "ksp_gmres_restart": 300, "ksp_max_it": 1000},
           "cg-gamg": {"ksp_type": "cg", "pc_type": "gamg", "ksp_rtol": 1e-10, "ksp_max_it": 2000},
           "gmres-hypre": {"ksp_type": "gmres", "pc_type": "hypre", "pc_hypre_type": "boomeramg",
                           "ksp_rtol": 1e-10, "ksp_max_it": 2000}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=320, help="cells per side (320: 102400 cells)")
    ap.add_argument("--form", default="total", choices=["total", "incremental"])
    ap.add_argument("--solver", default="mumps", choices=sorted(SOLVERS),
                    help="linear solver of each Newton step (default mumps: direct LU; "
                         "mumps-ldlt: LDLᵀ for the symmetric total form, as the scenes)")
    ap.add_argument("--icntl", nargs="*", default=[], metavar="K=V",
                    help="extra MUMPS integer controls, e.g. --icntl 7=5 13=1")
    ap.add_argument("--ceiling", action="store_true",
                    help="every rank solves its own serial copy at the same time (run with "
                         "mpirun -n 2): the machine's ceiling for the speed-up is "
                         "2 x (1-rank solve time) / (the time of these concurrent solves)")
    a = ap.parse_args()
    icntl = {}
    for kv in a.icntl:
        k, sep, v = kv.partition("=")
        if not (sep and k.isdigit() and v.lstrip("-").isdigit()):
            ap.error(f"--icntl takes K=V with integers K (a MUMPS ICNTL index) and V, got {kv!r}")
        icntl[f"mat_mumps_icntl_{k}"] = int(v)
    world = MPI.COMM_WORLD
    comm = MPI.COMM_SELF if a.ceiling else world
    PETSc.Log.begin()                     # per-phase times of the solve (PETSc's log events)
    t0 = time.perf_counter()
    mesh = dolfinx.mesh.create_rectangle(comm, [np.zeros(2), np.array([0.2, 0.2])], [a.n, a.n],
                                         dolfinx.mesh.CellType.quadrilateral)
    V = compat.functionspace(mesh, "Lagrange", 1, (2,))
    u = dolfinx.fem.Function(V)
    p = params.table1_shear(warp0_m=(0.0064, 0.0), weft0_m=(0.001, 0.0064))
    mat = FabricMaterial(mesh, p, u, form=a.form)
    R = mat.internal_work(ufl.TestFunction(V))
    left = dolfinx.fem.locate_dofs_geometrical(V, lambda x: np.isclose(x[0], 0.0))
    right = dolfinx.fem.locate_dofs_geometrical(V, lambda x: np.isclose(x[0], 0.2))
    g0, g1 = dolfinx.fem.Function(V), dolfinx.fem.Function(V)
    g1.interpolate(lambda x: np.vstack([np.full(x.shape[1], 2e-3), np.full(x.shape[1], 4e-3)]))
    bcs = [dolfinx.fem.dirichletbc(g0, left), dolfinx.fem.dirichletbc(g1, right)]
    pb = SNESProblem(R, u, bcs, mat.tangent(R), force_scale_N=p.warp_rigidity_N,
                     petsc_options={**SOLVERS[a.solver], **icntl},
                     symmetric=a.solver == "mumps-ldlt" and mat.tangent_is_symmetric)
    world.barrier()
    t_setup = time.perf_counter() - t0
    t1 = time.perf_counter()
    res = pb.solve()
    t_own = time.perf_counter() - t1      # this rank's copy (--ceiling)
    world.barrier()
    t_solve = time.perf_counter() - t1
    mat.commit()
    W = comm.allreduce(dolfinx.fem.assemble_scalar(dolfinx.fem.form(mat.energy_density() * mat.dx)),
                       op=MPI.SUM)
    ncells = comm.allreduce(compat.num_owned_cells(mesh), op=MPI.SUM)
    if a.ceiling:
        t_all = world.gather(t_own)
        if world.rank == 0:
            print(f"{world.size} concurrent serial copies, {ncells} cells each, solver {a.solver}: "
                  f"solve {max(t_all):.2f} s (slowest; all: "
                  + ", ".join(f"{t:.2f}" for t in t_all) + " s)")
        return
    if comm.rank == 0:
        print(f"ranks {comm.size}, {ncells} cells, form {a.form}, solver {a.solver} "
              f"[{pb.linear_solver}]: set-up {t_setup:.2f} s, "
              f"solve {t_solve:.2f} s ({res.iterations} Newton its, {res.reason}), "
              f"energy {W:.12e} J")
    phases = {"residual": "SNESFunctionEval", "jacobian": "SNESJacobianEval",
              "symbolic factorisation": "MatLUFactorSym", "numeric factorisation": "MatLUFactorNum",
              "Cholesky factorisation": "MatCholFctrNum", "triangular solves": "MatSolve",
              "mat-vec": "MatMult", "Krylov": "KSPSolve"}
    times = {k: comm.allreduce(PETSc.Log.Event(ev).getPerfInfo()["time"], op=MPI.MAX)
             for k, ev in phases.items()}
    if comm.rank == 0:
        print("  phases (max over ranks): " + ", ".join(f"{k} {v:.2f} s" for k, v in times.items()
                                                       if v > 0.0))


if __name__ == "__main__":
    main()
