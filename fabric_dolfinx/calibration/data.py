"""Reading and checking measured curves: :func:`fabric_dolfinx.curves.read_curve` (a library
module, so that the cases can read a curve to compare with), and the benchmark's data file."""
from __future__ import annotations

from pathlib import Path

from ..curves import DISPLACEMENT_RANGE_MM, FORCE_RANGE_N, MIN_POINTS, read_curve  # noqa: F401

#: the benchmark's bias-extension curve in the repository (data/README.md)
CAO2008_BIAS_CSV = Path(__file__).resolve().parents[2] / "data" / "cao2008_fig38_bias_150x450.csv"
