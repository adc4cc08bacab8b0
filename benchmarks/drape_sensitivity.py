"""The drape against what the paper does not give: blank-holder force, flange gap,
clearance, the cavity rim's fillet.

Runs the hemisphere drape (serial, n = 25 unless ``--scene-args`` says otherwise) with one of
these changed at a time, or reads the results.json of runs made before, and charts the
well-posed measures against each: the diagonal's yarn angle at polar 45/60/70/75°, the
dome-side equator value (NaN where the sheet leaves the dome first) and, for information, the
plan-radius equator point, with the paper's 35.2° and the measured 34° marked; prints a table.
~1.2 min a run, ~17 min for the whole series.

    python3 benchmarks/drape_sensitivity.py [--runs benchmarks/out/drape_sensitivity]
        [--out docs/img/drape_sensitivity.png] [--scene-args "--friction-law elastic ..."]
        [--reuse | --only-read] [--only NAME ...]
"""
import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fabric_dolfinx import post  # noqa: E402
from fabric_dolfinx.cases.drape import DrapeConfig  # noqa: E402
from drape_runs import STOPPED, add_arguments, run  # noqa: E402

D = DrapeConfig()
#: per parameter: (its label with unit, the config field, the values, the value in the chart's
#: unit); the default's value is in every series
SERIES = [
    ("blank-holder force [N] (quarter model)", "holder_force", [0.0, 150.0, 300.0, 600.0], 1.0),
    ("flange gap [mm] (fabric 0.58 mm)", "gap", [0.0006, 0.0007, 0.001, 0.002], 1e3),
    ("cavity radius [mm] (dome 97 mm, fabric 0.58 mm)", "cavity_radius",
     [0.0977, 0.0985, 0.100, 0.103], 1e3),
    ("cavity rim fillet radius [mm] (0: sharp)", "rim_radius", [0.0, 0.002, 0.005, 0.01], 1e3),
]
PAPER_DEG, MEASURED_DEG = 35.2, 34.0


def folder_name(field, value):
    return "default" if value == getattr(D, field) else f"{field}={value:g}"


def measures(r):
    wp = r["fe"]["well_posed"]
    return (wp["diagonal_angle_at_stations_deg"][:4], wp["dome_side_equator_deg"],
            r["fe"]["equator_diagonal_angle_deg"], wp["liftoff_polar_angle_deg"],
            1e3 * wp["corner_draw_in_m"], wp["polar_stations_deg"][:4])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap, ROOT / "benchmarks" / "out" / "drape_sensitivity",
                  ROOT / "docs" / "img" / "drape_sensitivity.png")
    ap.add_argument("--scene-args", default="", help="arguments every run gets (one string)")
    a = ap.parse_args()
    base = a.scene_args.split()
    plt = post.plt()
    fig, axes = plt.subplots(1, len(SERIES), figsize=(4.2 * len(SERIES), 4.6), sharey=True)
    stations, n = None, D.n
    print(f"{'run':>22} {'45°':>7} {'60°':>7} {'70°':>7} {'75°':>7} {'dome-side eq.':>13} "
          f"{'plan-radius eq.':>15} {'lift-off':>8} {'draw-in':>8}")
    for ax, (label, field, values, scale) in zip(axes, SERIES):
        pts, stopped = [], []
        for value in values:
            name = folder_name(field, value)
            if a.only and name not in a.only:
                continue
            flag = "--" + field.replace("_", "-")
            r = run(name, base + ([] if name == "default" else [flag, repr(value)]), a.runs,
                    a.reuse, a.only_read)
            if r is None:
                continue
            if r == STOPPED:
                stopped.append(value * scale)
                print(f"{name:>22}  stops")
                continue
            ang, eq, plan, lift, draw, stations = measures(r)
            n = r["config"]["n"]
            pts.append((value * scale, ang, eq, plan))
            print(f"{name:>22} " + " ".join(f"{x:7.2f}" for x in ang)
                  + f" {eq:13.2f} {plan:15.2f} {lift:8.2f} {draw:8.2f}")
        if stopped:
            ax.plot(stopped, [PAPER_DEG + 2.0] * len(stopped), "rv", ms=9,
                    label="stops (cells collapse)")
        if not pts:
            continue
        xs = [p[0] for p in pts]
        for j in range(4):
            ax.plot(xs, [p[1][j] for p in pts], "o-", color=f"C{j}",
                    label=f"diagonal at polar {stations[j]:.0f}°")
        ax.plot(xs, [p[2] for p in pts], "s-", color="k", label="dome-side equator value")
        ax.plot(xs, [p[3] for p in pts], "x:", color="0.5", label="plan-radius equator point")
        ax.axhline(PAPER_DEG, color="C3", lw=0.8, ls="--", label=f"paper (S3R) {PAPER_DEG}°")
        ax.axhline(MEASURED_DEG, color="C3", lw=0.8, ls=":", label=f"measured {MEASURED_DEG}°")
        ax.axvline(getattr(D, field) * scale, color="0.7", lw=0.8)
        ax.set_xlabel(label)
        if not all(math.isfinite(p[2]) for p in pts):
            ax.text(0.02, 0.015, "no dome-side value where the sheet leaves the dome "
                    "before 80°",
                    transform=ax.transAxes, fontsize=7)
    axes[0].set_ylabel("yarn angle [deg]")
    axes[0].set_ylim(28.0, None)
    seen = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(lab, h)
    axes[0].legend(list(seen.values()), list(seen), fontsize=7, loc="center left")
    fig.suptitle(f"Hemisphere drape, n = {n}" + (f" ({a.scene_args})" if a.scene_args else "")
                 + ": one setting changed at a time (grey line: the default)", fontsize=10)
    fig.tight_layout()
    print(f"wrote {post.save_figure(fig, a.out)}")


if __name__ == "__main__":
    main()
