"""Input checks, one place: numbers in a range, integers, choices, booleans.

Every check raises ``ValueError`` naming the parameter, the allowed range (with its unit) and the
value it got, and returns the value converted (float, int, ...). Booleans and strings are never
numbers; NaN and infinities are never in a range. No other module of the package is imported.
"""
from __future__ import annotations

import math
import numbers

import numpy as np


def _interval(lo, hi, lo_open, hi_open) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def number(name: str, value, lo=-math.inf, hi=math.inf, *, lo_open=False, hi_open=False,
           unit: str = "") -> float:
    """A finite real number in [lo, hi] (``lo_open``/``hi_open``: open ends) as a float."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
    v = float(value) if ok else math.nan
    ok = ok and math.isfinite(v) and (v > lo if lo_open or lo == -math.inf else v >= lo) \
        and (v < hi if hi_open or hi == math.inf else v <= hi)
    if not ok:
        rng = _interval(lo, hi, lo_open or lo == -math.inf, hi_open or hi == math.inf)
        raise ValueError(f"{name} must be a finite number in {rng}{_unit(unit)}, got {value!r}")
    return v


def positive(name: str, value, allow_zero: bool = False, unit: str = "") -> float:
    """A finite number > 0 (or >= 0 with ``allow_zero``)."""
    return number(name, value, 0.0, math.inf, lo_open=not allow_zero, unit=unit)


def integer(name: str, value, lo=-math.inf, hi=math.inf, unit: str = "") -> int:
    """An integer (not a bool, not a float) in [lo, hi] as an int."""
    ok = isinstance(value, (numbers.Integral, np.integer)) and not isinstance(value, (bool, np.bool_))
    if not ok or not lo <= int(value) <= hi:
        lo_s = "-inf" if lo == -math.inf else f"{int(lo)}"
        hi_s = "inf" if hi == math.inf else f"{int(hi)}"
        raise ValueError(f"{name} must be an integer in [{lo_s}, {hi_s}]{_unit(unit)}, got {value!r}")
    return int(value)


def choice(name: str, value, allowed):
    """One of ``allowed`` (compared with ==)."""
    allowed = tuple(allowed)
    if isinstance(value, (list, dict, set)) or value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def boolean(name: str, value) -> bool:
    """True or False (not 0/1, not a string)."""
    if value not in (True, False) or not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)
