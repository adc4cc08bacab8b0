"""Measured curves from CSV files: two columns, displacement [mm] and force [N], one header line.

Every problem is a ``ValueError`` naming the file and the line (1-based, the header is line 1).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: fewest data points a curve must have
MIN_POINTS = 10
#: plausible largest displacement [mm] and force [N] of a fabric test; outside: units off
DISPLACEMENT_RANGE_MM = (1.0, 2000.0)
FORCE_RANGE_N = (1e-2, 1e4)


def read_curve(path, columns=("displacement", "force")) -> tuple:
    """(displacement [mm], force [N]) arrays of a measured curve; ``columns`` names the two
    columns (their header words, for the messages). Checks: two numeric, finite columns,
    displacement >= 0 and strictly increasing, at least MIN_POINTS rows, and magnitudes that fit
    mm and N (not m or µm, kN or mN)."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the file ({exc.strerror})") from None
    rows, where = [], []
    for no, line in enumerate(lines, start=1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        cells = [c.strip() for c in text.replace(";", ",").split(",")]
        if len(cells) != 2:
            raise ValueError(f"{path}, line {no}: expected two columns ({', '.join(columns)}), "
                             f"got {len(cells)}: {line!r}")
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            if not rows and not where:               # the header
                where.append(None)
                continue
            raise ValueError(f"{path}, line {no}: not a number: {line!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f"{path}, line {no}: not a finite number: {line!r}")
        rows.append(vals)
        where.append(no)
    nos = [n for n in where if n is not None]
    if len(rows) < MIN_POINTS:
        raise ValueError(f"{path}: {len(rows)} data points, at least {MIN_POINTS} needed "
                         f"(line {nos[-1] if nos else len(lines)} is the last)")
    a = np.array(rows)
    d, f = a[:, 0], a[:, 1]
    bad = np.flatnonzero(d < 0.0)
    if bad.size:
        raise ValueError(f"{path}, line {nos[bad[0]]}: negative {columns[0]} {d[bad[0]]:g} mm")
    bad = np.flatnonzero(np.diff(d) <= 0.0)
    if bad.size:
        k = bad[0] + 1
        raise ValueError(f"{path}, line {nos[k]}: {columns[0]} must increase (sorted rows), got "
                         f"{d[k]:g} mm after {d[k - 1]:g} mm")
    k = int(np.argmax(d))
    if not DISPLACEMENT_RANGE_MM[0] <= d[k] <= DISPLACEMENT_RANGE_MM[1]:
        raise ValueError(f"{path}, line {nos[k]}: largest {columns[0]} {d[k]:g} is outside "
                         f"[{DISPLACEMENT_RANGE_MM[0]:g}, {DISPLACEMENT_RANGE_MM[1]:g}] mm: "
                         f"units off (by 1000? expected mm)")
    k = int(np.argmax(np.abs(f)))
    if not FORCE_RANGE_N[0] <= abs(f[k]) <= FORCE_RANGE_N[1]:
        raise ValueError(f"{path}, line {nos[k]}: largest {columns[1]} {f[k]:g} is outside "
                         f"[{FORCE_RANGE_N[0]:g}, {FORCE_RANGE_N[1]:g}] N: units off (by 1000? "
                         f"expected N)")
    return d, f
