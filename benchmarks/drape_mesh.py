"""Mesh study of the drape: the equator angle on the diagonal against the cell size.

Runs the default hemisphere drape (serial) at several mesh sizes n (2n² triangles on the quarter
blank), or reads the results.json of runs made before, and charts the FE equator angle, the
fishnet sampled as the FE is at the same spacing, the fishnet's dome-side limit and the paper's
window against the cell size; prints a table. The large meshes are slow (n = 50: 10–15 min,
n = 70: ~25 min on these machines; the default model needs a regulariser beyond n = 35, e.g.
``--variant "shear locking below 20°" "--jamming-angle 20"``: docs/drape.md).

    python3 benchmarks/drape_mesh.py [--n 12 18 25 35 50] [--runs benchmarks/out/drape_mesh]
                                     [--out docs/img/drape_mesh.png] [--reuse | --only-read]
                                     [--out-well-posed docs/img/drape_mesh_well_posed.png]
                                     [--variant LABEL "SCENE ARGS" ...]

A second chart (``--out-well-posed``) has the well-posed measures against the cell size, one
panel per series: the diagonal's yarn angle at polar 45/60/70/75/80° and the dome-side equator
value, the fishnet's values as dashes and the paper's 35.2° (S3R) and the measured 34° marked.

Each ``--variant`` is a series of its own (runs in ``<runs>/<label as a folder name>/n<N>``),
e.g. ``--variant "shear locking below 20°" "--jamming-angle 20"``; without one, the scene's
defaults (runs in ``<runs>/n<N>``, as before). A run that stops is left out of the chart.
"""
import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from fabric_dolfinx import fishnet, post  # noqa: E402
from fabric_dolfinx.cases.drape import DrapeConfig, measures  # noqa: E402
from drape_runs import run  # noqa: E402


def fishnet_at_liftoff_deg():
    """(θ_t, angle) [deg]: the closed-form lift-off polar angle of a taut sheet and the fishnet's
    diagonal angle there (1 mm net): where a sheet that bridges the corner stops shearing."""
    cfg = DrapeConfig()
    R = cfg.dome_radius_m
    th = measures.liftoff_polar_angle_deg(R, cfg.fabric().thickness_m, cfg.cavity_radius, cfg.gap)
    s, a = fishnet.fishnet_drape(side_m=cfg.blank_side_m, spacing_m=0.001, dome_radius_m=R).diagonal()
    return th, float(np.interp(np.radians(th) * R, s, np.minimum(a, 180.0 - a)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[12, 18, 25, 35, 50])
    ap.add_argument("--runs", type=Path, default=ROOT / "benchmarks" / "out" / "drape_mesh",
                    help="one folder n<N> per run")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "drape_mesh.png")
    ap.add_argument("--out-well-posed", type=Path,
                    default=ROOT / "docs" / "img" / "drape_mesh_well_posed.png")
    ap.add_argument("--reuse", action="store_true", help="read results.json where it exists")
    ap.add_argument("--only-read", action="store_true",
                    help="run nothing: chart the results.json that exist (e.g. runs made by hand)")
    ap.add_argument("--variant", nargs=2, action="append", metavar=("LABEL", "ARGS"),
                    help="a series: its label and the scene arguments (one string); repeatable")
    a = ap.parse_args()
    variants = a.variant or [("the scene's defaults", "")]
    series = []
    for label, extra in variants:
        folder = a.runs if not a.variant else a.runs / "".join(c if c.isalnum() else "_" for c in label)
        rows = []
        for n in sorted(a.n):
            r = run(f"n{n}", ["--n", str(n), *extra.split()], folder, a.reuse, a.only_read)
            if not isinstance(r, dict):               # nothing to read, or it stopped
                continue
            fe, kin = r["fe"], r["kinematic"]
            rows.append((n, 160.0 / n, fe["equator_diagonal_angle_deg"],
                         kin["equator_sampled_like_fe_deg"], kin["equator_diagonal_angle_deg"],
                         fe["steps"], fe["wall_time_s"], fe["well_posed"], kin["well_posed"]))
        print(f"{label} ({extra or 'no arguments'}):")
        print(f"{'n':>4} {'h [mm]':>7} {'FE [deg]':>9} {'fishnet alike':>14} {'steps':>7} {'wall [s]':>9}")
        for n, h, eq, alike, lim, steps, wall, wp, _ in rows:
            print(f"{n:4d} {h:7.2f} {eq:9.2f} {alike:14.2f} {steps:7d} {wall:9.1f}   diagonal at "
                  + " / ".join(f"{x:.2f}" for x in wp["diagonal_angle_at_stations_deg"])
                  + f", dome-side equator {wp['dome_side_equator_deg']:.2f}, lift-off "
                  f"{wp['liftoff_polar_angle_deg']:.2f}, draw-in {1e3 * wp['corner_draw_in_m']:.2f} mm")
        for (n0, _, e0, *_), (n1, _, e1, *_) in zip(rows, rows[1:]):
            print(f"n = {n0} -> {n1}: change {e1 - e0:+.2f} deg")
        series.append((label, rows))
    alike = {r[0]: (r[1], r[3], r[4]) for _, rows in series for r in rows}
    if not alike:
        raise SystemExit("no run finished: nothing to chart")
    plt = post.plt()
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    ax.axhspan(34.0, 39.0, color="0.9", label="window 34–39° about the paper's 35.2°")
    for label, rows in series:
        ax.plot([r[1] for r in rows], [r[2] for r in rows], "o-", label=f"FE: {label}")
        for n, hh, eq, *_ in rows:
            ax.annotate(f"n={n}", (hh, eq), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ns = sorted(alike)
    ax.plot([alike[n][0] for n in ns], [alike[n][1] for n in ns], "s--", color="0.4",
            label="fishnet sampled as the FE is")
    lim = alike[ns[0]][2]
    ax.axhline(lim, color="k", lw=0.8, ls=":", label=f"fishnet at the equator {lim:.2f}°")
    th_t, lift = fishnet_at_liftoff_deg()
    print(f"fishnet at the lift-off polar angle {th_t:.2f} deg: {lift:.2f} deg")
    ax.axhline(lift, color="C0", lw=0.8, ls="-.",
               label=f"fishnet at the taut sheet's lift-off ({th_t:.1f}°): {lift:.2f}°")
    ax.set_xlabel("cell size h = 160 mm / n [mm]")
    ax.set_ylabel("yarn angle at the equator, diagonal [deg]")
    ax.set_title("Hemisphere drape: equator angle against the mesh")
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    fig.tight_layout()
    print(f"wrote {post.save_figure(fig, a.out)}")
    well_posed_chart(plt, series, a.out_well_posed)


def well_posed_chart(plt, series, out):
    """The well-posed measures against the cell size, one panel per series."""
    fig, axes = plt.subplots(1, len(series), figsize=(5.2 * len(series) + 2.0, 4.8), sharex=True,
                             sharey=True, squeeze=False)
    for ax, (label, rows) in zip(axes[0], series):
        if not rows:
            continue
        h = [r[1] for r in rows]
        stations = rows[0][7]["polar_stations_deg"]
        net = rows[0][8]
        for j, st in enumerate(stations):
            ax.plot(h, [r[7]["diagonal_angle_at_stations_deg"][j] for r in rows], "o-",
                    color=f"C{j}", label=f"diagonal at polar {st:.0f}°")
            ax.axhline(net["diagonal_angle_at_stations_deg"][j], color=f"C{j}", lw=0.8, ls="--")
        ax.plot(h, [r[7]["dome_side_equator_deg"] for r in rows], "s-", color="k",
                label="dome-side equator value")
        ax.axhline(net["dome_side_equator_deg"], color="k", lw=0.8, ls="--",
                   label="fishnet (dashes, same colours)")
        ax.axhline(35.2, color="C3", lw=0.8, ls="-.", label="paper (S3R) 35.2°")
        ax.axhline(34.0, color="C3", lw=0.8, ls=":", label="measured 34°")
        ax.set_ylim(28.0, 78.0)
        for n, hh, *_ in rows:
            ax.annotate(f"n={n}", (hh, 28.0), textcoords="offset points", xytext=(2, 4),
                        fontsize=7)
        ax.set_xlabel("cell size h = 160 mm / n [mm]")
        ax.set_title(label, fontsize=9)
    axes[0][0].invert_xaxis()
    axes[0][0].set_ylabel("yarn angle [deg]")
    axes[0][-1].legend(*axes[0][0].get_legend_handles_labels(), loc="center left",
                       bbox_to_anchor=(1.02, 0.5), fontsize=7)
    fig.suptitle("Hemisphere drape: well-posed measures against the mesh (finer to the right)",
                 fontsize=10)
    fig.tight_layout()
    print(f"wrote {post.save_figure(fig, out)}")


if __name__ == "__main__":
    main()
