"""The drape's diagonal against the explicit friction's cap.

Each node's friction is capped at F·(m/Δt)·|v_t| (``--friction-cap F``); a shorter step
(``--dt-factor``) raises the same cap. This runs the default hemisphere drape (serial, n = 25)
with the cap changed either way, or reads the results.json of runs made before, and charts the
diagonal's yarn angle at polar 45/60/70/75° against the cap relative to the default's,
F·0.9/(dt factor), beside the fishnet's angles; prints a table. ~1–3 min a run.

    python3 benchmarks/drape_friction_cap.py [--runs benchmarks/out/drape_friction_cap]
        [--out docs/img/drape_friction_cap.png] [--reuse | --only-read] [--only NAME ...]
"""
import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fabric_dolfinx import post  # noqa: E402
from fabric_dolfinx.cases.drape import DrapeConfig  # noqa: E402
from drape_runs import add_arguments, run  # noqa: E402

#: (folder, scene arguments); locked: shear locking below 20°, without which the strongest cap
#: lets the flange's cells collapse
SETTINGS = [
    ("cap0.5", "--friction-cap 0.5"),
    ("dt1.0", "--dt-factor 1.0"),
    ("default", ""),
    ("dt0.8", "--dt-factor 0.8"),
    ("cap1.5", "--friction-cap 1.5"),
    ("dt0.6", "--dt-factor 0.6"),
    ("cap1.9", "--friction-cap 1.9"),
    ("dt0.45", "--dt-factor 0.45"),
    ("dt0.45-cap1.9", "--dt-factor 0.45 --friction-cap 1.9"),
    ("dt0.45-cap1.9-locked", "--dt-factor 0.45 --friction-cap 1.9 --jamming-angle 20"),
    ("dt0.3-cap1.9-locked", "--dt-factor 0.3 --friction-cap 1.9 --jamming-angle 20"),
]


def cap_value(config) -> float:
    """The run's friction cap relative to the default's: F·(0.9/dt factor)."""
    d = DrapeConfig()
    return config.get("friction_cap", 1.0) * d.dt_factor / config["dt_factor"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap, ROOT / "benchmarks" / "out" / "drape_friction_cap",
                  ROOT / "docs" / "img" / "drape_friction_cap.png")
    a = ap.parse_args()
    rows, kin = [], None
    for name, extra in SETTINGS:
        if a.only and name not in a.only:
            continue
        r = run(name, extra.split(), a.runs, a.reuse, a.only_read)
        if not isinstance(r, dict):                 # nothing to read, or it stopped
            continue
        wp = r["fe"]["well_posed"]
        kin = r["kinematic"]["well_posed"]
        rows.append((cap_value(r["config"]), name, wp["polar_stations_deg"][:4],
                     wp["diagonal_angle_at_stations_deg"][:4], wp["liftoff_polar_angle_deg"],
                     r["fe"]["steps"], "jamming_angle" in extra))
    if not rows:
        raise SystemExit("no run finished: nothing to chart")
    rows.sort(key=lambda x: (x[0], x[1]))
    print(f"{'cap':>5} {'run':>22} " + " ".join(f"{p:>6.0f}°" for p in rows[0][2])
          + f" {'lift-off':>9} {'steps':>7}")
    for cap, name, _, ang, lift, steps, _ in rows:
        print(f"{cap:5.2f} {name:>22} " + " ".join(f"{x:7.2f}" for x in ang)
              + f" {lift:9.2f} {steps:7d}")
    plt = post.plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for j, polar in enumerate(rows[0][2]):
        col = f"C{j}"
        free = [r for r in rows if not r[6]]
        ax.plot([r[0] for r in free], [r[3][j] for r in free], "o-", color=col,
                label=f"polar {polar:.0f}°")
        lock = [r for r in rows if r[6]]
        if lock:
            ax.plot([r[0] for r in lock], [r[3][j] for r in lock], "s--", color=col, mfc="none")
        if kin is not None and math.isfinite(kin["diagonal_angle_at_stations_deg"][j]):
            ax.axhline(kin["diagonal_angle_at_stations_deg"][j], color=col, lw=0.7, ls=":")
    ax.axvline(1.0, color="0.6", lw=0.8)
    ax.set_xscale("log")
    ticks = [0.5, 1.0, 2.0, 4.0]
    ax.set_xticks(ticks)
    ax.set_xticklabels([f"{t:g}" for t in ticks])
    ax.minorticks_off()
    ax.set_xlabel("friction cap / the default's  (F · 0.9 / dt factor)")
    ax.set_ylabel("yarn angle on the diagonal [deg]")
    ax.set_title("Hemisphere drape (n = 25): the diagonal against the friction's cap\n"
                 "(squares: shear locking below 20°; dotted: the fishnet)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    print(f"wrote {post.save_figure(fig, a.out)}")


if __name__ == "__main__":
    main()
