"""Hemisphere draping (the paper's §3, case 4) — explicit FE drape and fishnet drape side by side.

    /usr/bin/python3 demos/hemisphere_drape.py --out results/hemisphere-drape       # ~1.5–2 min
    /usr/bin/python3 demos/hemisphere_drape.py --quick --out /tmp/drape-quick       # seconds
    mpirun -n 2 /usr/bin/python3 demos/hemisphere_drape.py --out ...                # 2 ranks

What happens (see fabric_dolfinx/cases/drape/ for every choice):
1. The fishnet (pin-jointed net) drape of the whole 320 × 320 mm blank on the dome and base, from
   the two yarns through the apex (fabric_dolfinx.fishnet; milliseconds).
2. The quarter blank (25 × 25 squares, 1250 triangles, Table 2 fabric, the shell's bending
   0.404 N·m as in the paper's S3R shells) lies flat on the dome's apex, its outer part (beyond
   110 mm from the axis) clamped between the cavity mould's flat face and a force-controlled
   blank-holder ring (300 N on the quarter); the cavity mould (R = 100 mm, flange gap 0.7 mm when
   closed) comes down at the tool speed with smooth ramps, then holds 40 ms while a damping of
   100/s brings the sheet to rest; explicit central differences with penalty contact and Coulomb
   friction (0.5 upper, 0.2 lower and holder), mass scaling and damping.
3. Output in --out: results.json (all numbers + configuration), yarn_angle_plan.png (FE next to
   fishnet, as Fig. 17), edge_profile.png (as Fig. 16), diagonal_angle.png, energy_force.png,
   drape.xdmf (displacement and yarn angle over time, for ParaView).
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fabric_dolfinx.cli import main  # noqa: E402

#: the reduced-cost variant: 8 × 8 squares, a faster tool, more mass scaling, a 3 mm flange gap
#: (a sheet this coarse wrinkles and would be crushed in the 0.7 mm gap), the dry fabric's
#: bending (the shell's creases 20 mm cells hard at the rim), no blank holder, and a 50 ms hold
#: at 3000/s that brings the sheet to rest (K/U ~ 5e-4): 1, 2 and 3 ranks then give the same
#: drape (equator within 1e-3°). With the holder its force balance, summed in another order on
#: each rank count, moves this coarse wrinkling sheet by ~0.5° between 1 and 2 ranks.
QUICK = ["--n", "8", "--speed", "4", "--ramp", "0.004", "--hold", "0.05", "--mass-scaling", "100",
         "--damping", "40", "--hold-damping", "3000", "--gap", "0.003", "--bending", "dry",
         "--holder-force", "0", "--frames", "4"]

if __name__ == "__main__":
    argv = sys.argv[1:]
    quick = "--quick" in argv
    argv = [a for a in argv if a != "--quick"]
    if "--out" not in argv:
        argv += ["--out", "results/hemisphere-drape" + ("-quick" if quick else "")]
    sys.exit(main(["run", "hemisphere-drape"] + (QUICK if quick else []) + argv))
