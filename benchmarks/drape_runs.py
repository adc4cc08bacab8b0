"""What the drape benchmarks share: running the hemisphere drape into a folder (serial, no
frames) or reading the results.json a run wrote before, and the command-line flags for that."""
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: what :func:`run` returns for a run that stopped (results.json with status "failed")
STOPPED = "stopped"


def add_arguments(ap, runs: Path, out: Path):
    """--runs (one folder per run), --out (the chart), --reuse, --only-read, --only."""
    ap.add_argument("--runs", type=Path, default=runs, help="one folder per run")
    ap.add_argument("--out", type=Path, default=out, help="the chart")
    ap.add_argument("--reuse", action="store_true", help="read results.json where it exists")
    ap.add_argument("--only-read", action="store_true", help="run nothing: chart what exists")
    ap.add_argument("--only", nargs="+", help="these runs only (folder names)")


def run(name, args, folder: Path, reuse: bool, only_read: bool):
    """The results of the drape with scene arguments ``args`` (a list) in ``folder/name``: run
    now, or read (``reuse``: where they exist; ``only_read``: never run). None where there is
    nothing to read, :data:`STOPPED` where the drape stopped (the CLI has said why)."""
    res = folder / name / "results.json"
    if only_read and not res.exists():
        print(f"{name}: no {res}; left out", flush=True)
        return None
    if not ((reuse or only_read) and res.exists()):
        cmd = [sys.executable, "-m", "fabric_dolfinx", "run", "hemisphere-drape", "--frames", "0",
               "--out", str(folder / name), *args]
        print(" ".join(cmd), flush=True)
        subprocess.run(cmd, cwd=ROOT)
        if not res.exists():
            print(f"{name}: no results.json; left out", flush=True)
            return None
    r = json.loads(res.read_text())
    if r.get("status") != "complete":
        print(f"{name}: the drape stopped ({r.get('error', r.get('status'))})", flush=True)
        return STOPPED
    return r
