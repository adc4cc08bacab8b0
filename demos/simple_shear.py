# # Simple shear of a woven-fabric sheet: non-orthogonal law vs orthotropic model
#
# This demo reproduces the first shear case of Yu et al. (2002), Figs. 5–6: a square sheet of
# the Table 1 fabric (S-2 glass, Ẽa = 1.5e5 N, Ẽg = 1.3e5 N, Ẽb = 10 N, resin E_M = 1 kPa) is
# sheared by a force on its right edge. With the non-orthogonal law the sheet becomes a
# parallelogram whose yarns keep their length (a trellis of the horizontal yarns); the
# orthotropic model, whose axes turn with the polar rotation R and so stay orthogonal, has to
# stretch its yarns instead, and its left edge grows.
#
# Run it with
#
#     mpirun -n 2 python3 demos/simple_shear.py [--quick] [--out DIR]
#
# It writes results.json, PNG figures and XDMF fields (open ``non-orthogonal.xdmf`` in ParaView)
# into DIR (default ``simple_shear_out``).
#
# ## The set-up
#
# The paper's supports: the left edge is held in x and free in y, the lower-left corner is
# fixed; a uniform shear traction p [N/m per reference length] acts along +y on the right edge.
# The paper gives neither the sheet size nor the composite thickness: we use a 0.2 m square and
# c = params.TABLE1_THICKNESS_M = 1.23 mm (see fabric_dolfinx/params.py), both parameters.

# +
import argparse
from pathlib import Path

from mpi4py import MPI

from fabric_dolfinx import params, post
from fabric_dolfinx.cases.shear import simple
from fabric_dolfinx.cases.shear.config import ShearConfig
from fabric_dolfinx.cases.shear.measures import trellis_load
from fabric_dolfinx.cases.shear.plots import plot_all
from fabric_dolfinx.cases.shear.run import ShearRun

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--quick", action="store_true", help="short load path (CI)")
parser.add_argument("--out", type=Path, default=Path("simple_shear_out"))
args = parser.parse_args()
comm = MPI.COMM_WORLD
log = post.Progress(comm)
if comm.rank == 0:
    args.out.mkdir(parents=True, exist_ok=True)
comm.barrier()
# -

# ## The closed form
#
# With inextensible yarns the warp turns by φ while the weft stays vertical: the yarn angle is
# θ = 90° − φ, the fictitious yarn (Ẽb, the spacing of the warp yarns) shortens to sin θ, and
# the energy balance p·L·dΔ = L²·dW with Δ = L·sin φ gives
#
#     p(θ) = (Ẽb/|ã0|)·|ln sin θ|·cot θ + c·(E_M/3)·cos θ.
#
# The load path of the scene follows this curve: its steps are even in the trellis angle, so the
# first steps, where the orthogonal fabric has almost no shear stiffness (only the resin's
# c·E_M/3 ≈ 0.41 N/m), are small in load.

fabric = params.table1_shear()
for theta in (80.0, 70.0, 60.0):
    log(f"closed form: p({theta:.0f}°) = {float(trellis_load(fabric, theta, 1, 1.0)):.4g} N/m")

# ## The non-orthogonal law, force-controlled
#
# `ShearRun` builds the mesh (10×10 quadrilaterals, as in the paper), the `FabricMaterial`
# (total form; `form="incremental"` gives the paper's Eqs. 31–32 route), the residual
# ∫P:∇v − p·∫v_y ds and a petsc4py SNES, and steps the load. `checkpoints_deg` makes load steps
# end at the closed-form loads of 80° and 70°.

angle = 70.0 if args.quick else 60.0
cfg = ShearConfig(n=10, angle_deg=angle, checkpoints_deg=(80.0,) if args.quick else (80.0, 70.0),
                  steps=5 if args.quick else 10)
fab_run = ShearRun(simple.GEOMETRY, cfg, comm, out=args.out, log=log)
fab_run.solve()
for s in fab_run.steps:
    if s["step"] and abs(s["trellis_angle_deg"] - round(s["trellis_angle_deg"])) < 1e-9 \
            and round(s["trellis_angle_deg"]) % 10 == 0:
        th = s["centre_yarn_angle_deg"]
        ref = float(trellis_load(fabric, th, 1, 1.0))
        log(f"p = {s['load_N_per_m']:8.4f} N/m: centre yarn angle {th:.4f}°, closed form at that "
            f"angle {ref:.4f} N/m ({100 * (s['load_N_per_m'] / ref - 1):+.3f} %)")
last = fab_run.steps[-1]
log("edge length changes: " + ", ".join(f"{k} {v['relative_length_change']:+.1e}"
                                          for k, v in last["edges"].items()))
log(f"max |yarn strain|: warp {last['max_abs_strain']['warp']:.2e}, "
    f"weft {last['max_abs_strain']['weft']:.2e}")

# ## The orthotropic model at the same displacement
#
# Under the fabric's load the orthotropic model (E11 = E22 = 19 GPa, ν = 0.1, G = 0.01 MPa)
# cannot converge: its shear stiffness c·G ≈ 12 N/m carries the load only far beyond the
# sheet's size. So we impose the displacement instead: the same traction pattern with its
# magnitude as an unknown, such that the mean lift Δ of the right edge equals the fabric's
# (a bordered Newton step inside SNES, see fabric_dolfinx/cases/shear/run.py).

ortho = ShearRun(simple.GEOMETRY,
                 cfg.replace(law="orthotropic", control="displacement", checkpoints_deg=(),
                             displacement_m=last["conjugate_displacement_m"]),
                 comm, out=args.out, log=log)
ortho.solve()
left = ortho.steps[-1]["edges"]["left"]["relative_length_change"]
log(f"orthotropic: left edge {100 * left:+.2f} % (fabric: "
    f"{100 * last['edges']['left']['relative_length_change']:+.4f} %), load "
    f"{ortho.steps[-1]['load_N_per_m']:.3g} N/m")

# ## Figures and results
#
# Fig. 6 analogue (`simple_shear_shapes.png`): the two deformed shapes on the undeformed outline;
# `simple_shear_directions.png`: the yarn directions / orthotropic axes as arrows;
# `simple_shear_strains.png`: the strains along both yarn families (one colour scale).

files = plot_all(simple.GEOMETRY, [fab_run, ortho], args.out) if comm.rank == 0 else []
post.write_json(args.out / "results.json",
                {"scene": simple.NAME, "runs": [fab_run.summary(), ortho.summary()],
                 "files": files, **post.metadata(comm)}, comm)
log(f"wrote {args.out}/results.json and {', '.join(files)}")
