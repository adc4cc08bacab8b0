# # Pure shear of a woven-fabric sheet: non-orthogonal law vs orthotropic model
#
# The second shear case of Yu et al. (2002), Figs. 8–11: shear forces on all four sides of a
# square sheet of the Table 1 fabric. With the non-orthogonal law both yarn families turn
# towards each other, the boundary keeps its length and the strains along the yarns stay near
# zero (Fig. 11); the orthotropic model (E11 = 19 GPa, E22 = 79 MPa, ν = 0.1, G = 0.01 MPa),
# whose axes stay orthogonal, elongates the boundary instead.
#
#     mpirun -n 2 python3 demos/pure_shear.py [--quick] [--out DIR]
#
# Outputs in DIR (default ``pure_shear_out``): results.json, PNG figures, XDMF fields.
#
# ## Supports: removing the rigid rotation
#
# The paper fixes the lower-left node only. The four edge forces balance, so the sheet could
# still turn about that node — at the undeformed state the dead loads do no work on such a
# rotation at all, and the implicit solve would have a singular tangent. The scene also holds
# the upper-right node on the diagonal through the fixed node. The symmetric pure-shear state
# keeps that diagonal in place, so this support carries (almost) nothing: its reaction is
# reported as ``constraint_reaction_N`` (it is not exactly zero only because Ẽa ≠ Ẽg). To make it
# a plain Dirichlet condition the scene solves in a frame turned by −45°, and turns every output
# back to the paper's frame.

# +
import argparse
from pathlib import Path

from mpi4py import MPI

from fabric_dolfinx import params, post
from fabric_dolfinx.cases.shear import pure
from fabric_dolfinx.cases.shear.config import ShearConfig
from fabric_dolfinx.cases.shear.measures import trellis_load
from fabric_dolfinx.cases.shear.plots import plot_all
from fabric_dolfinx.cases.shear.run import ShearRun

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--quick", action="store_true", help="short load path (CI)")
parser.add_argument("--out", type=Path, default=Path("pure_shear_out"))
args = parser.parse_args()
comm = MPI.COMM_WORLD
log = post.Progress(comm)
if comm.rank == 0:
    args.out.mkdir(parents=True, exist_ok=True)
comm.barrier()
# -

# ## The closed form
#
# With inextensible yarns, F = [[cos φ, sin φ], [sin φ, cos φ]]: both families turn by φ, the
# yarn angle is θ = 90° − 2φ. The work of the four edge tractions is 2·p·L²·sin φ and the stored
# energy per area W(θ) is that of simple shear (ε_⊥ = ln sin θ, E:E = cos²θ/2), so
#
#     p(θ) = [(Ẽb/|ã0|)·|ln sin θ|·cos θ + c·(E_M/3)·sin θ·cos θ] / cos φ.

fabric = params.table1_shear()
for theta in (80.0, 70.0, 60.0):
    log(f"closed form: p({theta:.0f}°) = {float(trellis_load(fabric, theta, 2, 2.0)):.4g} N/m")

# ## The non-orthogonal law, force-controlled

angle = 70.0 if args.quick else 60.0
cfg = ShearConfig(n=10, angle_deg=angle, checkpoints_deg=(80.0,) if args.quick else (80.0, 70.0),
                  steps=5 if args.quick else 10)
fab_run = ShearRun(pure.GEOMETRY, cfg, comm, out=args.out, log=log)
fab_run.solve()
last = fab_run.steps[-1]
th = last["centre_yarn_angle_deg"]
log(f"p = {last['load_N_per_m']:.4f} N/m: centre yarn angle {th:.4f}°, closed form at that angle "
    f"{float(trellis_load(fabric, th, 2, 2.0)):.4f} N/m")
log("edge length changes: " + ", ".join(f"{k} {v['relative_length_change']:+.1e}"
                                          for k, v in last["edges"].items()))
log(f"max |yarn strain|: warp {last['max_abs_strain']['warp']:.2e}, weft "
    f"{last['max_abs_strain']['weft']:.2e}; reaction of the diagonal support "
    f"{last['constraint_reaction_N']:.1e} N (edge force p·L = {last['load_N_per_m'] * 0.2:.3g} N)")

# ## The orthotropic model at the same conjugate displacement
#
# Imposed: Δ = ∫ t̂·u ds / (2L), the displacement work-conjugate to the traction pattern (for the
# trellis Δ = L·sin φ); the traction magnitude is the unknown of a bordered Newton step.

ortho = ShearRun(pure.GEOMETRY,
                 cfg.replace(law="orthotropic", control="displacement", checkpoints_deg=(),
                             displacement_m=last["conjugate_displacement_m"]),
                 comm, out=args.out, log=log)
ortho.solve()
log("orthotropic edge length changes: " + ", ".join(
    f"{k} {100 * v['relative_length_change']:+.2f} %" for k, v in ortho.steps[-1]["edges"].items()))

# ## Figures: Fig. 9b/10b (directions as arrows), Fig. 11 (yarn strains), shapes

files = plot_all(pure.GEOMETRY, [fab_run, ortho], args.out) if comm.rank == 0 else []
post.write_json(args.out / "results.json",
                {"scene": pure.NAME, "runs": [fab_run.summary(), ortho.summary()],
                 "files": files, **post.metadata(comm)}, comm)
log(f"wrote {args.out}/results.json and {', '.join(files)}")
