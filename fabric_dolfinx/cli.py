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
    sp.add_argument("--out", type=Path, default=Path("results") / scene.name,
                    help="output folder (results.json, PNG, XDMF); default results/SCENE")
    sp.add_argument("--quiet", action="store_true", help="no progress output")
    scene.config.add_arguments(sp)
    return sp


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    top = argparse.ArgumentParser(prog="fabric-dolfinx", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="cmd")
    sub.add_parser("list", help="the scenes, one line each")
    runp = sub.add_parser("run", help="run a scene", add_help=False)
    runp.add_argument("scene", nargs="?")
    sub.add_parser("study", help="speed vs accuracy sweep (see 'study --help')", add_help=False)
    if not argv or argv[0] not in ("list", "run", "study"):
        top.print_help()
        return EXIT_OK if not argv or argv[0] in ("-h", "--help") else EXIT_USAGE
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


def run_scene(scene, cfg, out, quiet=False) -> int:
    """Run ``scene`` with the config ``cfg`` into the folder ``out``; write results.json."""
    from mpi4py import MPI
    from . import post
    from .solvers import SolverFailure
    from .solvers.explicit import ExplicitInstability
    comm = MPI.COMM_WORLD
    out = Path(out)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    log = post.Progress(comm, quiet=quiet)
    log(f"scene {scene.name} -> {out} on {comm.size} rank(s)")
    t0 = time.perf_counter()
    try:
        res = scene.run(cfg, out, log)
    except ValueError as e:
        if comm.rank == 0:
            print(f"fabric-dolfinx run {scene.name}: {e}", file=sys.stderr)
        return EXIT_INVALID_VALUE
    except SolverFailure as e:
        if comm.rank == 0:
            print(f"fabric-dolfinx run {scene.name}: the solver gave up (SolverFailure): {e}\n"
                  f"  last converged load t = {e.last_good_t:.6g}; what was written is in {out}",
                  file=sys.stderr)
        return EXIT_SOLVER_FAILURE
    except ExplicitInstability as e:
        if comm.rank == 0:
            print(f"fabric-dolfinx run {scene.name}: {e} [{e.kind}]\n"
                  f"  the last state is in {out}", file=sys.stderr)
        return EXIT_INSTABILITY
    res = {"scene": scene.name, **res, **post.metadata(comm),
           "total_wall_time_s": time.perf_counter() - t0}
    post.write_json(out / "results.json", res, comm)
    log(f"wrote {out / 'results.json'}")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
