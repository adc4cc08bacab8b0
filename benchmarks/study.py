"""Speed versus accuracy study of every scene: ``python benchmarks/study.py [--level full]``.

Same as ``fabric-dolfinx study``; writes results/study/study.csv and PNG charts (error vs wall
time with the Pareto front, and a stability map per scene). Finished points are not rerun.
"""
import sys

from fabric_dolfinx.cli import main

if __name__ == "__main__":
    sys.exit(main(["study", *sys.argv[1:]]))
