"""A run's output folder: checked before any work, cleared of the previous run's files (those its
results.json lists, nothing else), and the files this run wrote listed for its results.json."""
from __future__ import annotations

import json
import os
from pathlib import Path


def _check_and_clear(out):
    """(error message or None, names removed) on the calling process (rank 0)."""
    if str(out).strip() == "":
        return f"out must be a folder path, got {str(out)!r}", []
    out = Path(out)
    for p in [out, *out.parents]:
        if p.exists() and not p.is_dir():
            what = "out" if p == out else f"out's parent {p}"
            return f"{what} exists and is not a folder (out = {str(out)!r})", []
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        return f"out = {str(out)!r} cannot be made: {e.strerror or e}", []
    if not os.access(out, os.W_OK | os.X_OK):
        return f"out = {str(out)!r} is not writable", []
    removed = []
    previous = out / "results.json"
    if previous.is_file():
        try:
            names = json.loads(previous.read_text()).get("files") or []
        except (OSError, ValueError, AttributeError):
            names = []
        root = out.resolve()
        for name in list(names) + ["results.json"]:
            f = (out / str(name)).resolve()
            if f.parent == root and f.is_file() and f.name not in removed:
                f.unlink()
                removed.append(f.name)
    return None, removed


def prepare(out, comm) -> list:
    """Make ``out`` ready for a run on every rank of ``comm`` (collective; rank 0 touches the
    file system): ValueError naming ``out`` if it cannot be a folder of results. Returns the
    names of the previous run's files that were removed."""
    res = _check_and_clear(out) if comm.rank == 0 else None
    err, removed = comm.bcast(res, root=0)
    if err:
        raise ValueError(err)
    return removed


def snapshot(out) -> dict:
    """name -> modification time [ns] of the files in ``out`` (call on rank 0)."""
    return {e.name: e.stat().st_mtime_ns for e in os.scandir(out) if e.is_file()}


def written_since(out, before: dict) -> list:
    """The files of ``out`` made or changed since ``before`` (a :func:`snapshot`), sorted."""
    now = snapshot(out)
    return sorted(n for n, t in now.items() if before.get(n) != t and not n.startswith("."))
