# # Bias extension of a dry woven preform
#
# A 203.2 × 406.4 mm sheet of glass fabric (the paper's Table 1 yarns, no resin) is clamped at
# both ends with its yarns at ±45° to the pull and stretched by 25 %. In a pin-jointed net
# three zones form: the grips (I) stay square, the centre (III) shears by the full trellis
# angle, the zones between (II) by half of it; the centre yarn angle follows
# θ = 2·acos((D + d)/(√2·D)), D = H − W, and reaches zero at d = (√2 − 1)·D (20.7 %). The law's
# fictitious yarn Ẽb resists the closing of the warp spacing: 15 N until the yarns touch at
# θ_j = asin(5.33/6.40) ≈ 56.4°, 2e4 N after (jamming). The model has no inter-yarn slip, so
# past jamming the elongation is taken by yarn strain.
#
# The demo builds the problem from the package's parts (mesh, material, SNES solver, load
# stepping); the scene `fabric-dolfinx run bias-extension` does the same with more output.
#
# Run: `python3 demos/bias_extension.py [--quick] [--out DIR]`, also with `mpirun -n 2`.

import argparse
import json
import math
from pathlib import Path

import numpy as np
import ufl
import dolfinx
from mpi4py import MPI

from fabric_dolfinx import compat, meshes, params, post
from fabric_dolfinx.material import FabricMaterial
from fabric_dolfinx.bcs import ReactionForce, facet_dofs, fix_component
from fabric_dolfinx.cases.bias_extension.measures import kinematic_angle_deg, kinematic_limit
from fabric_dolfinx.solvers import SNESProblem, solve_load_path

ap = argparse.ArgumentParser()
ap.add_argument("--quick", action="store_true", help="coarse mesh, to 15 % elongation")
ap.add_argument("--out", type=Path, default=Path("results/bias_extension"))
args = ap.parse_args()
comm = MPI.COMM_WORLD
W, H = 0.2032, 0.4064                                       # specimen [m]
final = 0.15 if args.quick else 0.25                        # elongation d/H

# ## The mesh: element edges along both yarn families
#
# On a mesh whose edges follow the yarns, a P1 triangle has one edge along each family, so
# inextensible yarns leave it free to shear: no locking. (Axis-aligned bilinear quadrilaterals
# with full integration, or unstructured linear triangles, lock: the centre angle comes out
# about 12° too large at 15 %.)
sm = meshes.bias_specimen(comm, width_m=W, length_m=H, mesh_kind="aligned",
                           h_m=0.0128 if args.quick else 0.0064)
mesh, ft, tags = sm.mesh, sm.facet_tags, sm.tags
V = compat.functionspace(mesh, "Lagrange", 1, (2,))
u = dolfinx.fem.Function(V, name="displacement_m")

# ## The material: Table 1 yarns at ±45°, E_M = 0, the jamming law, a small G_reg
#
# With E_M = 0 the tangent of the undeformed fabric is singular in shear (Eq. 25 has no
# first-order shear term at orthogonal yarns). G_reg = 1 N/m adds the energy
# ½·G_reg·(cos θ − cos θ0)²: enough for the first Newton step, negligible after (it moves the
# centre angle by less than 1e-3°).
fabric = params.table1_bias(shear_regularisation_N_per_m=1.0)
s = 0.0064 / math.sqrt(2.0)                                 # yarn spacing 6.4 mm, at ±45°
mat = FabricMaterial(mesh, fabric, u, warp0=(s, s), weft0=(-s, s))
R = mat.internal_work(ufl.TestFunction(V))

# ## Clamps: bottom fixed, top pulled along y by d
bcs = [fix_component(V, facet_dofs(V, ft, tags["bottom_clamp"], c), c)[0] for c in (0, 1)]
bcs.append(fix_component(V, facet_dofs(V, ft, tags["top_clamp"], 0), 0)[0])
bc_pull, pull = fix_component(V, facet_dofs(V, ft, tags["top_clamp"], 1), 1)
bcs.append(bc_pull)
# The total form's tangent is symmetric (the stress derives from a potential): MUMPS LDLᵀ.
problem = SNESProblem(R, u, bcs, mat.tangent(R), force_scale_N=fabric.warp_rigidity_N,
                      symmetric=mat.tangent_is_symmetric)

# ## What we measure: the centre yarn angle and the clamp force
#
# The centre yarn angle is the mean of the yarn angle over a disc of 20 mm (reference radius)
# at the specimen centre, inside zone III.
x = ufl.SpatialCoordinate(mesh)
disc = ufl.conditional(ufl.lt(ufl.dot(x, x), 0.02 ** 2), 1.0, 0.0)
angle_form = compat.form(disc * mat.yarn_angle_deg() * mat.dx)
area_form = compat.form(disc * mat.dx)
clamp = ReactionForce(mat, V, ft, tags["top_clamp"], 1)


def total(form):
    return comm.allreduce(dolfinx.fem.assemble_scalar(form), op=MPI.SUM)


# ## Load stepping with a predictor
#
# Each step starts from the linear extrapolation of the last two converged states; the stepper
# grows the step after easy solves and halves it after a failed one.
past = [(0.0, u.x.array.copy())]
rows = []


def set_load(t):
    pull.value = t * H
    if len(past) > 1 and t > past[-1][0]:
        (t1, u1), (t2, u2) = past[-2], past[-1]
        u.x.array[:] = u2 + (t - t2) / (t2 - t1) * (u2 - u1)


def on_commit(t):
    mat.commit()
    past.append((t, u.x.array.copy()))
    del past[:-2]


def monitor(rec):
    kin = float(kinematic_angle_deg(rec["t"], H, W))           # NaN past the kinematic limit
    rows.append({"elongation": rec["t"], "centre_angle_deg": total(angle_form) / total(area_form),
                 "kinematic_angle_deg": kin if math.isfinite(kin) else None,
                 "clamp_force_N": clamp(), "iterations": rec["iterations"]})


solve_load_path(problem, set_load, final, 0.01, dt_max=0.02, on_commit=on_commit,
                monitor=monitor, log=print)

# ## Results: curve, fields, numbers
dg0 = post.Projector(mesh, "DG0", dx=mat.dx)
angle = dg0(mat.yarn_angle_deg(), name="yarn_angle_deg")
if comm.rank == 0:
    args.out.mkdir(parents=True, exist_ok=True)
comm.barrier()
with compat.xdmf_file(comm, args.out / "fields.xdmf") as xf:
    xf.write_mesh(mesh)
    xf.write_function(u)
    xf.write_function(angle)
if comm.rank == 0:
    plt = post.plt()
    e = np.linspace(0.0, kinematic_limit(H, W), 200)
    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.plot(100 * e, kinematic_angle_deg(e, H, W), "k-", label="pin-jointed kinematics")
    ax.plot([0] + [100 * r["elongation"] for r in rows],
            [90] + [r["centre_angle_deg"] for r in rows], "o-", ms=3, label="FE, centre")
    ax.axhline(params.TABLE1_JAMMING_ANGLE_DEG, color="r", ls="--", lw=1, label="θ_j")
    ax.set_xlabel("elongation d/H [%]")
    ax.set_ylabel("centre yarn angle [deg]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "centre_angle.png", dpi=120)
    (args.out / "results.json").write_text(json.dumps(rows, indent=1, allow_nan=False))
    r = rows[-1]
    print(f"d/H = {100 * r['elongation']:.0f} %: centre angle {r['centre_angle_deg']:.2f}°, "
          f"clamp force {r['clamp_force_N']:.4g} N, {len(rows)} steps")
