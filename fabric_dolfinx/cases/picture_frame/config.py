"""Settings of the picture-frame test (SI units)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

from ... import material, params as P
from ...options import Options, option
from ...solvers import LINEAR_SOLVERS

CELLS = ("quadrilateral", "triangle")


def _file(value):
    return None if value is None else str(value)


@dataclasses.dataclass(frozen=True)
class FrameConfig(Options):
    """A square of fabric clamped in a frame of four rigid arms pinned at the corners, yarns
    along the arms, pulled along its diagonal: the frame shears the fabric homogeneously."""
    side_m: float = option(0.2, "frame side L (the fabric's clamped square)", unit="m", lo=0.0,
                           hi=10.0, lo_open=True)
    shear_angle_deg: float = option(50.0, "shear angle γ at the end of the test (90° − the angle "
                                    "between the arms)", unit="deg", lo=0.0, hi=80.0,
                                    lo_open=True)
    steps: int = option(10, "load steps, even in the shear angle", integer=True, lo=1, hi=10_000)
    n: int = option(2, "elements per side (the deformation is homogeneous: one interior node "
                    "is all it needs)", integer=True, lo=1, hi=200)
    cell: str = option("quadrilateral", "cell type", choices=CELLS)
    form: str = option("total", "form of the law", choices=material.FORMS)
    jamming: bool = option(True, "Table 1's bias-case jamming law for Ẽb (off: constant 15 N)")
    shear_law: str = option(None, "a fitted shear law (JSON of 'fabric-dolfinx fit') instead of "
                            "Table 1's: its fabric and F_sh(γ) table; derived: Table 1",
                            optional=True, parse=_file)
    shear_regularisation_N_per_m: float = option(0.0, "G_reg of the law (Table 1's fabric)",
                                                 unit="N/m", lo=0.0, hi=1e9)
    linear_solver: str = option("ldlt", "ldlt: MUMPS LDLᵀ for the symmetric tangent of the total "
                                "form, LU otherwise; lu: LU always", choices=LINEAR_SOLVERS)

    def check(self):
        if self.shear_law is not None:
            if not Path(self.shear_law).is_file():
                raise ValueError(f"shear_law must be an existing file, got {self.shear_law!r}")
            P.read_shear_law_file(self.shear_law)            # its contents, before any work

    def fabric(self) -> P.FabricParams:
        """Table 1's dry fabric (bias case: E_M = 0, the jamming law) or the fitted law's."""
        if self.shear_law is not None:
            return P.read_shear_law_file(self.shear_law)
        base = P.table1_bias()
        sy = base.shear_yarn if self.jamming else base.shear_rigidity_N
        return base.replace(shear_yarn=sy,
                            shear_regularisation_N_per_m=self.shear_regularisation_N_per_m)
