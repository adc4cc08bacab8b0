"""Solvers: quasi-static SNES with load stepping (explicit dynamics to come)."""
from .quasistatic import (NewtonResult, SNESProblem, SolverFailure, reason_text,
                          solve_load_path)

__all__ = ["NewtonResult", "SNESProblem", "SolverFailure", "reason_text", "solve_load_path"]
