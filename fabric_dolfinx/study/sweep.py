"""The sweep: run each scene over its grid's configurations, record cost and error in a CSV.

Every run is a separate process (``python -m fabric_dolfinx run``) so wall time and peak memory
are the run's own; a finished point (its key already in the CSV) is not run again. Every
configuration of a sweep is checked by the scene's config before the first run starts.
"""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from .grids import GRIDS

FAILURE_KINDS = {"diverged": "x", "locked": "s", "hourglass": "D", "dt_exceeded": "^",
                 "energy_blowup": "v", "dt_collapsed": "<", "penetration": "X", "inaccurate": "P",
                 "error": "*"}
FIELDS = ["scene", "key", "options", "ranks", "status", "error", "goal", "wall_time_s",
          "peak_memory_MB", "iterations_or_steps", "out"]


def option_args(opts: dict) -> list:
    args = []
    for k, v in sorted(opts.items()):
        flag = "--" + k.replace("_", "-")
        if v is True:
            args.append(flag)
        elif v is False or v is None:
            continue
        else:
            args += [flag, str(v)]
    return args


def run_key(scene: str, opts: dict, ranks: int) -> str:
    body = ",".join(f"{k}={v}" for k, v in sorted(opts.items()))
    return f"{scene}[{body}]@{ranks}"


def _run_one(scene, opts, ranks, out: Path, timeout_s: float):
    cmd = [sys.executable, "-m", "fabric_dolfinx", "run", scene, "--out", str(out), "--quiet",
           *option_args(opts)]
    if ranks > 1:
        mpiexec = os.environ.get("MPIEXEC", "mpirun")
        cmd = [mpiexec, "-n", str(ranks)] + (["--oversubscribe"] if "mpirun" in mpiexec else []) + cmd
    t0 = time.perf_counter()
    with open(out / "log.txt", "w") as logf:
        proc = subprocess.Popen(cmd, stdout=logf, stderr=subprocess.STDOUT)
        rc, ru = None, None
        while rc is None:
            pid, status, ru_ = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                rc, ru = os.waitstatus_to_exitcode(status), ru_
                proc.returncode = rc
            elif time.perf_counter() - t0 > timeout_s:
                proc.kill()
                logf.write("\n[study] timeout\n")
            else:
                time.sleep(0.05)
    wall = time.perf_counter() - t0
    peak = ru.ru_maxrss / 1024.0 if ru is not None else float("nan")   # MB (Linux: kB)
    return rc, wall, peak


def check_grid(scene, grid, level: str):
    """ValueError naming the configuration unless each of the ``level`` option dicts makes a
    valid config of ``scene`` (through its command line, as the runs will)."""
    import argparse
    for opts in getattr(grid, level):
        p = argparse.ArgumentParser(prog=scene.name)
        scene.config.add_arguments(p)
        try:
            scene.config.from_args(p.parse_args(option_args(opts)))
        except (ValueError, SystemExit) as e:
            raise ValueError(f"study grid of {scene.name}: {opts} is not a valid configuration: {e}")


def sweep(scenes: dict, out_dir: Path, level: str = "quick", ranks: int = 1,
          timeout_s: float = 600.0, log=print) -> Path:
    """Run the ``level`` ("quick"/"full") configurations of every scene in ``scenes`` (name ->
    Scene with a grid in grids.GRIDS); append to out_dir/study.csv; return its path."""
    for name, scene in scenes.items():
        if name in GRIDS:
            check_grid(scene, GRIDS[name], level)
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = out_dir / "study.csv"
    done = set()
    if csv_path.exists():
        with open(csv_path) as f:
            done = {row["key"] for row in csv.DictReader(f)}
    new = not csv_path.exists()
    with open(csv_path, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        if new:
            w.writeheader()
        for name in scenes:
            st = GRIDS.get(name)
            if st is None:
                continue
            for opts in getattr(st, level):
                key = run_key(name, opts, ranks)
                if key in done:
                    log(f"[study] skip (done) {key}")
                    continue
                out = out_dir / "runs" / key.replace("/", "_")
                out.mkdir(parents=True, exist_ok=True)
                rc, wall, peak = _run_one(name, opts, ranks, out, timeout_s)
                res_file = out / "results.json"
                if rc == 0 and res_file.exists():
                    res = json.loads(res_file.read_text())
                    error, status = st.metric(res)
                    its = res.get("newton_iterations_total", res.get("steps_total", ""))
                    if status == "ok" and error is not None and error > st.goal:
                        status = "inaccurate"
                else:
                    text = (out / "log.txt").read_text()
                    status = "diverged" if ("SolverFailure" in text or "did not converge" in text
                                            or "gave up" in text) else "error"
                    for kind in ("dt_exceeded", "energy_blowup", "dt_collapsed"):
                        if kind in text:
                            status = kind
                    error, its = None, ""
                row = {"scene": name, "key": key, "options": json.dumps(opts), "ranks": ranks,
                       "status": status, "error": "" if error is None else f"{error:.6g}",
                       "goal": st.goal, "wall_time_s": f"{wall:.3f}",
                       "peak_memory_MB": f"{peak:.1f}", "iterations_or_steps": its,
                       "out": str(out)}
                w.writerow(row)
                f.flush()
                log(f"[study] {key}: {status}, error {row['error'] or '-'}, {wall:.1f} s")
    return csv_path


