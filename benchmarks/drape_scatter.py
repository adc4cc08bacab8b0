"""Scatter of the drape's equator angle under small changes of the path, from the study's runs.

The drape without bending (and without a blank holder) is the known path-dependent case: its
answer moves by degrees when the time step or the tool speed changes a little. This script
groups the hemisphere-drape runs of a study folder by model (holder + bending, holder without
bending, no holder), plots the equator angle of each run against the fishnet sampled alike and
the paper's window, and prints each group's spread.

    python3 benchmarks/drape_scatter.py [--study benchmarks/out/study] [--out docs/img/drape_scatter.png]

The runs come from ``fabric-dolfinx study --level full --scenes hemisphere-drape`` (the rows with
``dt_factor`` 0.7/0.8/0.85 and the default 0.9 are the time-step perturbations).
"""
import argparse
import csv
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fabric_dolfinx import post  # noqa: E402

#: the model a run belongs to, from its options (runs with other changes are left out)
PERTURBATIONS = {"frames", "dt_factor", "speed"}


def group_of(opts):
    """'holder, bending', 'holder, no bending', 'no holder' or None (another kind of change)."""
    o = dict(opts)
    if o.get("speed", 1.0) not in (1.0, 0.5):
        return None
    hf, bend = o.pop("holder_force", None), o.pop("bending", None)
    if hf not in (None, 0.0) or bend not in (None, 0.0):
        return None                                   # another holder force or rigidity
    holder, bending = hf is None, bend is None
    if not holder:
        o.pop("gap", None)
    if set(o) - PERTURBATIONS:
        return None
    if not holder:
        return "no holder"
    return "holder, bending" if bending else "holder, no bending"


def collect(study: Path):
    rows = []
    with open(study / "study.csv") as f:
        for r in csv.DictReader(f):
            if r["scene"] != "hemisphere-drape" or r["status"] not in ("ok", "inaccurate"):
                continue
            opts = json.loads(r["options"])
            g = group_of(opts)
            res = Path(r["out"]) / "results.json"
            if g is None or not res.exists():
                continue
            fe = json.loads(res.read_text())["fe"]
            kin = json.loads(res.read_text())["kinematic"]
            rows.append((g, opts, fe["equator_diagonal_angle_deg"], kin["equator_sampled_like_fe_deg"]))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", type=Path, default=Path("benchmarks/out/study"))
    ap.add_argument("--out", type=Path, default=Path("docs/img/drape_scatter.png"))
    a = ap.parse_args()
    rows = collect(a.study)
    if not rows:
        sys.exit(f"no hemisphere-drape runs in {a.study / 'study.csv'}: run the study first")
    groups = ["holder, bending", "holder, no bending", "no holder"]
    plt = post.plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.axhspan(34.0, 39.0, color="0.9", label="paper's window 34–39°")
    ref = rows[0][3]
    ax.axhline(ref, color="k", ls="--", lw=1, label=f"fishnet sampled alike ({ref:.2f}°)")
    for i, g in enumerate(groups):
        vals = [(o, e) for gg, o, e, _ in rows if gg == g]
        if not vals:
            continue
        es = [e for _, e in vals]
        xs = [i + 0.08 * ((k % 5) - 2) for k in range(len(vals))]
        ax.plot(xs, es, "o", ms=6, alpha=0.8)
        ax.text(i, max(es) + 0.8, f"spread {max(es) - min(es):.1f}°", ha="center", fontsize=8)
        print(f"{g:20s} {len(es)} runs: {min(es):.2f}–{max(es):.2f}° (spread {max(es) - min(es):.2f}°)")
        for o, e in vals:
            print(f"    {e:7.3f}°  {json.dumps({k: v for k, v in o.items() if k != 'frames'})}")
    ax.set_ylim(min(33.0, min(r[2] for r in rows) - 1.0), max(r[2] for r in rows) + 2.5)
    ax.set_xlim(-0.5, len(groups) - 0.5)
    ax.set_xticks(range(len(groups)))
    ax.set_xticklabels(groups)
    ax.set_ylabel("yarn angle at the equator, diagonal [deg]")
    ax.set_title("drape: equator angle under small path changes (Δt factor 0.7–0.9, half speed)",
                 fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    print(f"wrote {post.save_figure(fig, a.out)}")


if __name__ == "__main__":
    main()
