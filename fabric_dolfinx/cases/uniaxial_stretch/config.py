"""Settings of the uniaxial stretch (SI units)."""
from __future__ import annotations

import dataclasses

from ... import material
from ...options import Options, option
from ...solvers import LINEAR_SOLVERS

SOLVERS = ("implicit", "explicit")
CELLS = ("quadrilateral", "triangle")
EMBEDS = ("plane", "surface")


@dataclasses.dataclass(frozen=True)
class StretchConfig(Options):
    """A square sheet of Table 1's fabric stretched along the warp to ``stretch``."""
    stretch: float = option(1.02, "final stretch ratio λ", lo=1.0, hi=1.5, lo_open=True)
    side_m: float = option(0.2, "side length", unit="m", lo=0.0, hi=1e3, lo_open=True)
    n: int = option(4, "elements per side (the cheapest meeting the goal in the study)",
                    integer=True, lo=1, hi=2000)
    cell: str = option("quadrilateral", "cell type", choices=CELLS)
    form: str = option("total", "form of the law", choices=material.FORMS)
    steps: int = option(4, "initial number of load steps", integer=True, lo=1, hi=100_000)
    solver: str = option("implicit", "implicit: Newton (SNES) on the displacement-controlled "
                         "path; explicit: central differences with damping under the closed-form "
                         "edge force (dynamic relaxation; needs cell triangle, a surface in 3D)",
                         choices=SOLVERS)
    linear_solver: str = option("ldlt", "ldlt: MUMPS LDLᵀ for the symmetric tangent of the total "
                                "form, LU otherwise; lu: LU always", choices=LINEAR_SOLVERS)
    embed: str = option("plane", "plane: 2D mesh (gdim 2); surface: the same sheet as a surface "
                        "mesh in 3D (gdim 3, the law's surface form, u_z held at 0)",
                        choices=EMBEDS)

    def check(self):
        if self.solver == "explicit" and self.cell != "triangle":
            raise ValueError("solver='explicit' needs cell='triangle' (P1 triangles: lumped mass, "
                             f"one quadrature point per cell), got cell={self.cell!r}")
