"""Drape benchmark: time per explicit step / time of a bare assemble_vector of the same
internal-force form, at the default 1250 cells and at >= 50k cells; the fishnet drape of the
whole blank at 1 mm. Prints the ratios (goals: <= 2 at 1250 cells, <= 1.3 at >= 50k cells,
fishnet <= 1 s; whole drape <= 60 s on 2 cores: run the demo for that). The energies after the
timed steps must agree between rank counts; the ms/step of a 1-rank and a 2-rank run give the
parallel speed-up.

The steps are timed in ``--chunks`` runs, each followed by the bare assemblies it is compared
with (a shared, drifting machine then moves both alike); the ratio quoted is the median over the
chunks. "step" is the solver's own loop time (ExplicitDynamics.timing): the steps only; "run"
adds the closing record of each run() call (one more force evaluation and the energies: a fixed
cost per call, not per step, that weighs 1/steps-per-chunk on the figure).

    /usr/bin/python3 benchmarks/drape.py [--large-n 160] [--steps 300] [--chunks 3] [--form incremental]
    mpirun -n 2 /usr/bin/python3 benchmarks/drape.py
"""
import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
from mpi4py import MPI  # noqa: E402

from fabric_dolfinx import fishnet  # noqa: E402
from fabric_dolfinx.cases.drape import Drape, DrapeConfig, moulds  # noqa: E402


def step_ratio(n, steps, comm, chunks, form="total"):
    d = Drape(DrapeConfig(n=n, frames=0, form=form), comm)
    ex = d.ex
    ex.run(1.0, max_steps=20)                   # warm-up (JIT, caches)
    k = max(1, steps // chunks)
    loop, whole, bare = [], [], []
    for _ in range(chunks):
        comm.Barrier()
        s0, n0 = ex.timing["step_s"], ex.step_count
        t0 = time.perf_counter()
        h = ex.run(1.0, max_steps=n0 + k)[-1]
        whole.append(comm.allreduce(time.perf_counter() - t0, op=MPI.MAX) / k)
        loop.append(comm.allreduce(ex.timing["step_s"] - s0, op=MPI.MAX) / k)
        bare.append(d.bare_assembly_time(repeats=max(10, k // 2)))
    loop, whole, bare = (np.array(a) for a in (loop, whole, bare))
    return (2 * n * n, float(np.median(loop)), float(np.median(bare)), float(np.median(loop / bare)),
            float(np.median(whole / bare)), (h.step, h.internal, h.kinetic, h.tool_work))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--large-n", type=int, default=160, help="squares per side of the large mesh (2n² cells)")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--chunks", type=int, default=3, help="timed runs, each against its own bare assemblies")
    ap.add_argument("--form", choices=("total", "incremental"), default="total",
                    help="law form; incremental: the step includes the state commit, the bare "
                         "assembly is the incremental form's internal force")
    a = ap.parse_args()
    comm = MPI.COMM_WORLD
    rows = []
    for n, steps in ((25, a.steps), (a.large_n, max(20, a.steps // 10))):
        rows.append(step_ratio(n, steps, comm, max(1, a.chunks), a.form))
    tk = min(fishnet.fishnet_drape(side_m=moulds.BLANK_SIDE_M, spacing_m=0.001,
                                   dome_radius_m=moulds.DOME_RADIUS_M).wall_time_s
             for _ in range(3))
    if comm.rank == 0:
        print(f"ranks: {comm.size}, form: {a.form}")
        for cells, per_step, bare, ratio, ratio_run, (k, U, K, W) in rows:
            print(f"{cells:7d} cells: {1e3 * per_step:8.3f} ms/step, bare assemble_vector "
                  f"{1e3 * bare:8.3f} ms, ratio {ratio:5.2f} (run: {ratio_run:5.2f}); after {k} steps "
                  f"U = {U:.10e} J, K = {K:.10e} J, W_tool = {W:.10e} J (compare across ranks)")
        print(f"fishnet drape, whole blank at 1 mm spacing (321 x 321 nodes): {tk:.3f} s")


if __name__ == "__main__":
    main()
