"""The ``fabric-dolfinx`` command: ``list``, ``run SCENE --out DIR [options]``, ``study``.

Every scene writes DIR/results.json (SI units; the configuration and the versions used),
PNG plots and XDMF fields.

Exit codes: 0 done; 2 usage error (unknown command, scene or option); 5 invalid parameter value
(the message names the parameter, its allowed range and unit, and the value); 3 the quasi-static
solver gave up (the last converged state is kept); 4 the explicit solver became unstable.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

#: exit codes (module docstring)
EXIT_OK, EXIT_USAGE, EXIT_SOLVER_FAILURE, EXIT_INSTABILITY, EXIT_INVALID_VALUE = 0, 2, 3, 4, 5


def _scenes():
    from .cases import registry
    return registry()


def scene_parser(scene) -> argparse.ArgumentParser:
    """The argument parser of ``fabric-dolfinx run SCENE``: --out, --quiet and the config's."""
    sp = argparse.ArgumentParser(prog=f"fabric-dolfinx run {scene.name}", description=scene.doc,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sp.add_argument("--out", default=str(Path("results") / scene.name),
                    help="output folder (results.json, PNG, XDMF); default results/SCENE")
    sp.add_argument("--quiet", action="store_true", help="no progress output")
    scene.config.add_arguments(sp)
    return sp


def main(argv=None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:                # outside a run (imports, set-up): one line
        print("fabric-dolfinx: interrupted", file=sys.stderr)
        return 130


def _main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    top = argparse.ArgumentParser(prog="fabric-dolfinx", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="cmd")
    sub.add_parser("list", help="the scenes, one line each")
    runp = sub.add_parser("run", help="run a scene", add_help=False)
    runp.add_argument("scene", nargs="?")
    sub.add_parser("study", help="speed vs accuracy sweep (see 'study --help')", add_help=False)
    sub.add_parser("fit", help="fit a shear law to measured test data (see 'fit --help')",
                   add_help=False)
    if not argv or argv[0] not in ("list", "run", "study", "fit"):
        top.print_help()
        return EXIT_OK if not argv or argv[0] in ("-h", "--help") else EXIT_USAGE
    if argv[0] == "fit":
        from .calibration.cli import main as fit_main
        return fit_main(argv[1:])
    scenes = _scenes()
    if argv[0] == "list":
        for name, sc in scenes.items():
            print(f"{name:20s} {sc.summary}")
        return EXIT_OK
    if argv[0] == "study":
        from .study import main as study_main
        return study_main(argv[1:], scenes)
    rest = argv[1:]
    if not rest or rest[0].startswith("-"):
        print("usage: fabric-dolfinx run SCENE --out DIR [options]; scenes: " + ", ".join(scenes),
              file=sys.stderr)
        return EXIT_USAGE
    name = rest[0]
    if name not in scenes:
        print(f"fabric-dolfinx: unknown scene {name!r}; known scenes:", file=sys.stderr)
        for n, sc in scenes.items():
            print(f"  {n:20s} {sc.summary}", file=sys.stderr)
        return EXIT_USAGE
    scene = scenes[name]
    try:
        args = scene_parser(scene).parse_args(rest[1:])
    except SystemExit as e:            # argparse: --help (0) or a usage error (2)
        return int(e.code or 0)
    try:
        cfg = scene.config.from_args(args)
    except ValueError as e:
        print(f"fabric-dolfinx run {name}: {e}", file=sys.stderr)
        return EXIT_INVALID_VALUE
    return run_scene(scene, cfg, args.out, quiet=args.quiet)


#: how long [s] a rank with an error waits for the other ranks to reach it too before it ends
#: all ranks with MPI_Abort (they may be waiting in a collective for it)
AGREE_TIMEOUT_S = 10.0


def _ranks_agree(comm, timeout_s=AGREE_TIMEOUT_S) -> bool:
    """True when every rank of ``comm`` (a duplicate kept for this) calls this within
    ``timeout_s``; False otherwise (some rank is elsewhere: stuck, or done)."""
    if comm.size == 1:
        return True
    req = comm.Ibarrier()
    t0 = time.monotonic()
    while not req.Test():
        if time.monotonic() - t0 > timeout_s:
            return False
        time.sleep(0.005)
    return True


def _outcome(exc):
    """(status, exit code, one-line message) of an exception a run ended with."""
    from . import interrupts
    from .solvers import SolverFailure
    from .solvers.explicit import ExplicitInstability
    if isinstance(exc, interrupts.Interrupted):
        return "interrupted", exc.exit_code, f"{exc}; the state at that point is written"
    if isinstance(exc, ValueError):
        return "failed", EXIT_INVALID_VALUE, str(exc)
    if isinstance(exc, SolverFailure):
        return "failed", EXIT_SOLVER_FAILURE, f"the solver gave up (SolverFailure): {exc}"
    if isinstance(exc, ExplicitInstability):
        return "failed", EXIT_INSTABILITY, f"{exc} [{exc.kind}]; the last state is written"
    return "failed", 1, f"{type(exc).__name__}: {exc}"


def run_scene(scene, cfg, out, quiet=False) -> int:
    """Run ``scene`` with the config ``cfg`` into the folder ``out``; write results.json.

    The folder is checked first (a bad one: exit 5 on every rank) and the files its previous
    run listed are removed. results.json records ``status`` complete | failed | interrupted, the
    files this run wrote, the config and the versions; it is written atomically at the end, also
    after a failure or an interrupt (SIGINT/SIGTERM end the run at the next step on every rank).
    A rank whose error the others do not reach within AGREE_TIMEOUT_S ends them all."""
    import traceback
    from mpi4py import MPI
    from . import interrupts, post, run_folder
    comm = MPI.COMM_WORLD
    log = post.Progress(comm, quiet=quiet)
    try:
        removed = run_folder.prepare(out, comm)
    except ValueError as e:
        if comm.rank == 0:
            print(f"fabric-dolfinx run {scene.name}: {e}", file=sys.stderr)
        return EXIT_INVALID_VALUE
    out = Path(out)
    if removed:
        log(f"removed the previous run's files from {out}: {', '.join(removed)}")
    agree_comm = comm.Dup()
    before = run_folder.snapshot(out) if comm.rank == 0 else None
    log(f"scene {scene.name} -> {out} on {comm.size} rank(s)")
    t0 = time.perf_counter()
    res, status, code, message = {}, "complete", EXIT_OK, None
    interrupts.install()
    try:
        res = scene.run(cfg, out, log)
    except Exception as exc:                 # every error ends the run the same way
        status, code, message = _outcome(exc)
        res = dict(getattr(exc, "results", None) or {})
        if code == 1:
            traceback.print_exc()
        if not _ranks_agree(agree_comm):
            print(f"fabric-dolfinx run {scene.name}: rank {comm.rank}: {message}; the other "
                  f"ranks did not reach this error within {AGREE_TIMEOUT_S:g} s: ending all "
                  f"ranks (MPI_Abort)", file=sys.stderr, flush=True)
            comm.Abort(code)
    finally:
        interrupts.uninstall()
        agree_comm.Free()
    res.setdefault("config", cfg.as_dict())
    res = {"scene": scene.name, "status": status, "exit_code": code,
           **({"error": message} if message else {}), **res, **post.metadata(comm),
           "total_wall_time_s": time.perf_counter() - t0}
    if comm.rank == 0:
        res["files"] = sorted(set(run_folder.written_since(out, before)) | {"results.json"})
    post.write_json(out / "results.json", res, comm)
    if message and comm.rank == 0:
        print(f"fabric-dolfinx run {scene.name}: {message}\n  results.json (status {status}) "
              f"and what was written are in {out}", file=sys.stderr)
    log(f"wrote {out / 'results.json'} (status {status})")
    return code


if __name__ == "__main__":
    sys.exit(main())
