"""Stable-step bounds against the drape's true largest frequency: at several steps of the
default hemisphere drape, the largest eigenvalue of M⁻¹K (K the Hessian of the sheet's energy,
membrane and bending, M the lumped mass; dense, on the free dofs) beside the two membrane
bounds the solver can use, each with the bending term added: the altitude bound 4·k/(ρ·h²)
on the current cells and the yarns' bound (FabricMaterial.membrane_frequency_bound). A bound
must lie above the eigenvalue; the closer, the longer the step. Serial; ~1 min.

    /usr/bin/python3 benchmarks/stable_step.py [--steps 0 10000 30000 45000 60000] [--n 25]
"""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
import ufl  # noqa: E402
import dolfinx.fem.petsc  # noqa: E402
from mpi4py import MPI  # noqa: E402

from fabric_dolfinx import compat  # noqa: E402
from fabric_dolfinx.cases.drape import Drape, DrapeConfig  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, nargs="+", default=[0, 10000, 30000, 45000, 60000])
    ap.add_argument("--n", type=int, default=25, help="squares per side of the quarter blank")
    a = ap.parse_args()
    if MPI.COMM_WORLD.size != 1:
        raise SystemExit("stable_step.py runs serially (a dense eigenvalue problem)")
    d = Drape(DrapeConfig(frames=0, n=a.n), MPI.COMM_SELF)
    ex, mat = d.ex, d.mat
    u = ex.u
    V = u.function_space
    v, w = ufl.TestFunction(V), ufl.TrialFunction(V)
    hessian = compat.form(ufl.derivative(ufl.derivative(mat.energy_form(), u, v), u, w))
    free = ex.free.reshape(-1)
    s = np.repeat(1.0 / np.sqrt(ex.m), 3)
    rho = ex.rho * ex.mass_scaling
    altitude_k, yarns = mat.membrane_stiffness(), mat.membrane_frequency_bound()
    print(f"{'step':>7} {'t [ms]':>7} {'true ω²_max':>12} {'altitude':>12} {'ratio':>6} "
          f"{'yarns':>12} {'ratio':>6}")
    for stop in sorted(a.steps):
        ex.run(1.0, max_steps=stop)
        K = dolfinx.fem.petsc.assemble_matrix(hessian)
        K.assemble()
        A = K.convert("dense").getDenseArray()
        A = (s[:, None] * A * s[None, :])[np.ix_(free, free)]
        lam = float(np.linalg.eigvalsh(0.5 * (A + A.T)).max())
        P = ex._Xall[ex.cells] + u.x.array.reshape(-1, 3)[ex.cells]
        e = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 1], P[:, 0] - P[:, 2]], axis=1)
        area = 0.5 * np.linalg.norm(np.cross(e[:, 0], -e[:, 2]), axis=1)
        h = 2.0 * area / np.linalg.norm(e, axis=2).max(axis=1)
        bend = ex.bending_factor * ex.bending / (rho * h ** 4)
        old = float((4.0 * altitude_k() / (rho * h ** 2) + bend).max())
        new = float((yarns(rho) + bend).max())
        print(f"{ex.step_count:7d} {1e3 * ex.t:7.1f} {lam:12.4e} {old:12.4e} {old / lam:6.2f} "
              f"{new:12.4e} {new / lam:6.2f}", flush=True)


if __name__ == "__main__":
    main()
