"""Speed versus accuracy: sweep the scenes over their grids, record cost and error, chart them.

``fabric-dolfinx study [--level quick|full] [--scenes a,b] [--ranks N] --out DIR`` writes
DIR/study.csv (one row a run), DIR/<scene>_pareto.png and _stability.png, and DIR/summary.md
(the cheapest configuration meeting each scene's goal, and whether the scene's default is one).
The grids live in :mod:`fabric_dolfinx.study.grids`.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .charts import (FRONT_STATUSES, charts, cheapest_meeting_goal, default_matches,  # noqa: F401
                     pareto, read_csv, summary_markdown)
from .grids import GRIDS, Grid  # noqa: F401
from .sweep import FAILURE_KINDS, check_grid, option_args, run_key, sweep  # noqa: F401


def main(argv, scenes) -> int:
    """``fabric-dolfinx study``: sweep, CSV, charts (serial driver; runs are subprocesses)."""
    sp = argparse.ArgumentParser(prog="fabric-dolfinx study", description=__doc__.splitlines()[0])
    sp.add_argument("--out", type=Path, default=Path("results") / "study")
    sp.add_argument("--level", choices=["quick", "full"], default="quick",
                    help="quick: a reduced sweep (CI); full: every configuration")
    sp.add_argument("--scenes", default="all", help="comma-separated scene names, default all")
    sp.add_argument("--ranks", type=int, default=1, help="MPI ranks per run (mpirun), default 1")
    sp.add_argument("--timeout-s", type=float, default=900.0, help="per run [s], default 900")
    try:
        a = sp.parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)
    names = list(scenes) if a.scenes == "all" else a.scenes.split(",")
    bad = [n for n in names if n not in scenes]
    if bad:
        print(f"fabric-dolfinx study: unknown scene(s) {bad}; known: {', '.join(scenes)}",
              file=sys.stderr)
        return 2
    if not 1 <= a.ranks <= 256:
        print(f"fabric-dolfinx study: ranks must be an integer in [1, 256], got {a.ranks}",
              file=sys.stderr)
        return 5
    if not 0.0 < a.timeout_s < 1e6:
        print(f"fabric-dolfinx study: timeout_s must be in (0, 1e6) s, got {a.timeout_s}",
              file=sys.stderr)
        return 5
    try:
        csv_path = sweep({n: scenes[n] for n in names}, a.out, a.level, a.ranks, a.timeout_s)
    except ValueError as e:
        print(f"fabric-dolfinx study: {e}", file=sys.stderr)
        return 5
    for f in charts(csv_path, a.out):
        print(f"[study] chart {f}")
    print(f"[study] table {csv_path}")
    defaults = {n: sc.config.cli_defaults() for n, sc in scenes.items()}
    exclude = {n: GRIDS[n].never_default for n in scenes if n in GRIDS}
    summary = summary_markdown(csv_path, defaults, exclude)
    (a.out / "summary.md").write_text(summary + "\n")
    print(f"[study] summary {a.out / 'summary.md'}")
    return 0
