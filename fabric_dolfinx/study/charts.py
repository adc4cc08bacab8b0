"""The study's charts and tables: error against wall time with the Pareto front, stability maps,
and the cheapest configuration meeting each scene's goal."""
from __future__ import annotations

import csv
import json
from pathlib import Path

from .sweep import FAILURE_KINDS

#: statuses whose error still counts for the Pareto front (the others failed in another way)
FRONT_STATUSES = ("ok", "inaccurate")


def read_csv(path: Path) -> list:
    with open(path) as f:
        return list(csv.DictReader(f))


def pareto(points):
    """Indices of the Pareto front (minimise both cost and error) of (cost, error) pairs."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], float("inf")
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def charts(csv_path: Path, out_dir: Path) -> list:
    """Per scene: error vs wall time (log–log, Pareto front marked) and a stability map."""
    from ..post import plt as _plt
    plt = _plt()
    rows = read_csv(csv_path)
    files = []
    for scene in sorted({r["scene"] for r in rows}):
        rs = [r for r in rows if r["scene"] == scene]
        ok = [r for r in rs if r["error"] not in ("", None)]
        fig, ax = plt.subplots(figsize=(6, 4))
        if ok:
            pts = [(float(r["wall_time_s"]), max(float(r["error"]), 1e-16)) for r in ok]
            for r, (t, e) in zip(ok, pts):
                mk = "o" if r["status"] == "ok" else FAILURE_KINDS.get(r["status"], "*")
                ax.loglog(t, e, mk, color="C0" if r["status"] == "ok" else "C3")
            on = [i for i, r in enumerate(ok) if r["status"] in FRONT_STATUSES]
            fr = [on[i] for i in pareto([pts[i] for i in on])]
            ax.loglog([pts[i][0] for i in fr], [pts[i][1] for i in fr], "k--", lw=1,
                      label="Pareto front (ok or inaccurate runs)")
            ax.axhline(float(rs[0]["goal"]), color="C2", lw=1, label="accuracy goal")
            ax.legend(fontsize=8)
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("error against the reference")
        ax.set_title(f"{scene}: error vs cost")
        fig.tight_layout()
        p = out_dir / f"{scene}_pareto.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p)
        # stability map: one row per configuration, marker per outcome
        fig, ax = plt.subplots(figsize=(7, 0.35 * len(rs) + 1.2))
        for k, r in enumerate(rs):
            st = r["status"]
            mk = "o" if st == "ok" else FAILURE_KINDS.get(st, "*")
            ax.plot(0, k, mk, color="C0" if st == "ok" else "C3", ms=8)
            ax.text(0.02, k, f"{r['options']}  [{st}]", va="center", fontsize=7)
        ax.set_xlim(-0.02, 1)
        ax.set_ylim(-1, len(rs))
        ax.axis("off")
        ax.set_title(f"{scene}: stability map\n(o ok, x diverged, s locked, D hourglass, "
                     f"^ dt exceeded, v energy blow-up, < dt collapsed, X penetration, P inaccurate)", fontsize=8)
        fig.tight_layout()
        p = out_dir / f"{scene}_stability.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p)
    return files


def _excluded(opts: dict, exclude) -> bool:
    return any(all(opts.get(k) == v for k, v in e.items()) for e in exclude)


def cheapest_meeting_goal(rows: list, scene: str, noise: float = 0.1, exclude=(),
                          noise_s: float = 0.5) -> list:
    """Runs of ``scene`` that pass (status ok, error ≤ goal) within ``noise`` (relative) or
    ``noise_s`` [s] of the cheapest such run's wall time, cheapest first: the configurations a
    default may take (closer wall times are not told apart on a shared machine; start-up
    dominates runs of a few seconds). ``exclude``: option dicts (a scene's
    STUDY["never_default"], e.g. {"quarter": True}) that may not be defaults."""
    good = [r for r in rows if r["scene"] == scene and r["status"] == "ok"
            and r["error"] not in ("", None) and float(r["error"]) <= float(r["goal"])
            and not _excluded(json.loads(r["options"]), exclude)]
    if not good:
        return []
    t_min = min(float(r["wall_time_s"]) for r in good)
    return sorted((r for r in good if float(r["wall_time_s"]) <= max((1 + noise) * t_min,
                                                                      t_min + noise_s)),
                  key=lambda r: float(r["wall_time_s"]))


def default_matches(rows: list, scene: str, defaults: dict, noise: float = 0.1, exclude=()):
    """The cheapest run (see cheapest_meeting_goal) whose model options all equal the scene's
    CLI ``defaults`` (options every run of the scene sets alike, the study's base, are not model
    choices and are left out), or None."""
    runs = [r for r in rows if r["scene"] == scene]
    opts = [json.loads(r["options"]) for r in runs]
    base = {k for k in set().union(*opts) if all(k in o and o[k] == opts[0][k] for o in opts)}
    for r in cheapest_meeting_goal(rows, scene, noise, exclude):
        o = {k: v for k, v in json.loads(r["options"]).items() if k not in base}
        if all(k in defaults and defaults[k] == v for k, v in o.items()):
            return r
    return None


def summary_markdown(csv_path: Path, defaults: dict = None, exclude: dict = None) -> str:
    """Per scene: runs, failures by kind, the cheapest configuration meeting the goal, and (with
    ``defaults``: scene -> its CLI defaults) the run that is the scene's default (``exclude``:
    scene -> option dicts that may not be defaults)."""
    exclude = exclude or {}
    rows = read_csv(csv_path)
    lines = ["| scene | runs | failures (kind: count) | cheapest run meeting the goal | its error "
             "| its wall time | the CLI default's run |", "|---|---|---|---|---|---|---|"]
    for scene in sorted({r["scene"] for r in rows}):
        rs = [r for r in rows if r["scene"] == scene]
        fails = {}
        for r in rs:
            if r["status"] != "ok":
                fails[r["status"]] = fails.get(r["status"], 0) + 1
        ex = exclude.get(scene, ())
        cheap = cheapest_meeting_goal(rows, scene, exclude=ex)
        f = ", ".join(f"{k}: {v}" for k, v in sorted(fails.items())) or "none"
        d = (default_matches(rows, scene, defaults[scene], exclude=ex)
             if defaults and scene in defaults else None)
        dtxt = (f"`{d['options']}`: {float(d['error']):.3g}, {float(d['wall_time_s']):.1f} s"
                if d else ("not among them" if defaults else ""))
        if cheap:
            best = cheap[0]
            lines.append(f"| {scene} | {len(rs)} | {f} | `{best['options']}` | "
                         f"{float(best['error']):.3g} (goal {best['goal']}) | "
                         f"{float(best['wall_time_s']):.1f} s | {dtxt} |")
        else:
            lines.append(f"| {scene} | {len(rs)} | {f} | none | | | {dtxt} |")
    return "\n".join(lines)
