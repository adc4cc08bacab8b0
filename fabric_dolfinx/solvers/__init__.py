"""Solvers: quasi-static SNES with load stepping; explicit central-difference dynamics."""
from .quasistatic import (LINEAR_SOLVERS, NewtonResult, SNESProblem, SolverFailure,
                          reason_text, solve_load_path, solve_with_stops, symmetric_solve)
from .explicit import EnergyRecord, ExplicitDynamics, ExplicitInstability, ToolContact

__all__ = ["LINEAR_SOLVERS", "EnergyRecord", "ExplicitDynamics", "ExplicitInstability",
           "ToolContact", "NewtonResult", "SNESProblem", "SolverFailure", "reason_text", "solve_load_path",
           "solve_with_stops", "symmetric_solve"]
