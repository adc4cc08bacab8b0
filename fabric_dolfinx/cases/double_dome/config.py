"""Settings of the double-dome benchmark (SI units; what no source gives is ours, documented)."""
from __future__ import annotations

import dataclasses

from ...forming import PressOptions
from ...options import option
from .geometry import DoubleDomeDims

_D = DoubleDomeDims()

@dataclasses.dataclass(frozen=True)
class DoubleDomeConfig(PressOptions):
    """The quarter of the benchmark's 470 × 270 mm blank between its punch, die and holder."""
    blank_width_m: float = option(0.5 * _D.blank_length_m, "quarter blank's side along x (the "
                                  "long axis; the benchmark's 470/2 mm)", unit="m", lo=0.01, hi=1.0)
    blank_length_m: float = option(0.5 * _D.blank_width_m, "quarter blank's side along y (the "
                                   "benchmark's 270/2 mm)", unit="m", lo=0.01, hi=1.0)
    blank_centre_m: tuple = option((0.25 * _D.blank_length_m, 0.25 * _D.blank_width_m),
                                   "centre (x y) of the quarter blank", unit="m", lo=-1.0, hi=1.0,
                                   numbers=True)
    spacing_m: float = option(0.0045, "blank mesh size: 52 × 30 squares, 3120 triangles on the "
                              "quarter (the size of a free explicit code's 3.5k-shell quarter)",
                              unit="m", lo=5e-4, hi=0.05)
    symmetry: str = option("quarter", "symmetry: the quarter (planes x = 0 and y = 0)",
                           choices=("quarter",))
    holder_force: float = option(200.0, "blank-holder force on the quarter (no source gives "
                                 "one; ours)", unit="N", lo=0.0, hi=1e5)
    tool_facet_m: float = option(0.002, "facet size of the meshed tools", unit="m", lo=5e-4,
                                 hi=0.02)
    hold: float = option(0.02, "hold after closing", unit="s", lo=0.0, hi=10.0, lo_open=True)
    #: not in the paper's law, a regulariser (docs/forming.md, "The double dome"): without it the
    #: yarns that cross a symmetry plane buckle in the sheet's plane at the scale of a 2.25 mm
    #: blank (its first row of cells shears 20–29° where the 0/90 symmetry says 0); 0.01 N·m
    #: moves the default blank's lines by at most 0.23° RMS
    yarn_bending: float = option(0.01, "in-plane (geodesic) bending rigidity of the yarns "
                                 "(energies.surface_yarn_bending_energy; 0: the paper's law)",
                                 unit="N·m", lo=0.0, hi=1e3)

    def check(self):
        super().check()
        if self.blank_outline != "rectangle":
            raise ValueError(f"blank_outline must be 'rectangle' for the benchmark's blank, got "
                             f"{self.blank_outline!r}")

    def dims(self) -> DoubleDomeDims:
        """The benchmark's tools with this blank."""
        return dataclasses.replace(_D, blank_length_m=2 * self.blank_width_m,
                                   blank_width_m=2 * self.blank_length_m)
