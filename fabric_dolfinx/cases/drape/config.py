"""Settings of the hemisphere drape (SI units; what the paper does not state is ours, documented)."""
from __future__ import annotations

import dataclasses

from ... import checks, law, material, params as P
from ...options import Options, option
from . import moulds as M

#: the law's forms an explicit drape can use (the single-frame port is for the quasi-static study)
FORMS = tuple(f for f in material.FORMS if f != "single-frame")
#: hold after closing [s] and its damping [1/s]: a dynamic relaxation that brings the sheet to
#: rest (K/U ~ 3e-4; the equator angle changes by < 0.1° from 40 to 50 ms at 100/s; 400/s
#: over-damps the soft shear modes and creeps, 20/s leaves the sheet moving: docs/drape.md)
HOLD_S = 0.04
HOLD_DAMPING_PER_S = 100.0
#: optional shear locking (jamming_angle): Ẽb after the jamming angle [N] (the paper's bias
#: case, Table 1) and the width of a smooth switch [deg] (0: a sharp one, which has a potential)
JAMMED_SHEAR_RIGIDITY_N = 2.0e4
JAMMING_TRANSITION_DEG = 0.0


def bending_rigidity_Nm(value) -> float:
    """A bending value: 'shell' (what a shell of Table 2's material carries, Ẽa·c²/(12·s)),
    'dry' (a dry E-glass plain weave's, params.DRY_FABRIC_BENDING_NM) or a number >= 0 [N·m]."""
    if isinstance(value, str):
        word = value.strip().lower()
        if word == "shell":
            return P.table2_drape().shell_bending_rigidity_Nm
        if word == "dry":
            return P.DRY_FABRIC_BENDING_NM
        try:
            value = float(value)
        except ValueError:
            raise ValueError(f"bending must be 'shell', 'dry' or a rigidity >= 0 [N·m], "
                             f"got {value!r}") from None
    return checks.positive("bending ('shell', 'dry' or a rigidity)", value, allow_zero=True,
                           unit="N·m")


@dataclasses.dataclass(frozen=True)
class DrapeConfig(Options):
    """The quarter blank of Table 2 between the paper's moulds, driven by explicit dynamics."""
    n: int = option(25, "squares per quarter side (2n² triangles; 25: the paper's 1250 shells)",
                    integer=True, lo=2, hi=200)
    speed: float = option(1.0, "tool speed", unit="m/s", lo=0.0, hi=100.0, lo_open=True)
    ramp: float = option(0.01, "speed ramp time (C¹ smoothstep at both ends of the stroke)",
                         unit="s", lo=0.0, hi=1.0, lo_open=True)
    hold: float = option(HOLD_S, "hold after closing", unit="s", lo=0.0, hi=10.0, lo_open=True)
    mass_scaling: float = option(25.0, "mass scaling factor", lo=1.0, hi=1e4)
    damping: float = option(20.0, "mass-proportional damping during the stroke", unit="1/s",
                            lo=0.0, hi=1e5)
    hold_damping: float = option(HOLD_DAMPING_PER_S, "damping during the hold (dynamic "
                                 "relaxation towards rest)", unit="1/s", lo=0.0, hi=1e5)
    bending: float = option("shell", "out-of-plane bending rigidity: 'shell' (what a shell of "
                            "the law's material carries, as the paper's S3R shells: Ẽa·c²/(12·s) = "
                            "0.404 N·m), 'dry' (a dry E-glass plain weave's cantilever value, "
                            "2e-4 N·m) or a number; 0 = membrane only", unit="N·m",
                            parse=bending_rigidity_Nm)
    yarn_bending: float = option(0.0, "in-plane (geodesic) bending rigidity of the yarns "
                                 "(energies.surface_yarn_bending_energy; 0: the paper's law)",
                                 unit="N·m", lo=0.0, hi=1e3)
    compression: str = option("full", "yarn compression: full (published law), none, softened",
                              choices=law.COMPRESSION)
    softening: float = option(0.1, "compression factor for 'softened'", lo=0.0, hi=1.0)
    form: str = option("total", "law form: total (hyperelastic) or incremental (yarn vectors and "
                       "forces stored at the quadrature points, updated every step)", choices=FORMS)
    increment: str = option("log", "strain increment of the incremental form (log exact, linear "
                            "first order)", choices=law.INCREMENTS)
    gap: float = option(0.0007, "flange gap when closed (face above the base; the fabric's "
                        "0.58 mm + 0.12 mm, our choice)", unit="m", lo=0.0, hi=0.05, lo_open=True)
    dome_radius_m: float = option(M.DOME_RADIUS_M, "lower mould's hemisphere radius (the paper's)",
                                  unit="m", lo=0.0, hi=10.0, lo_open=True)
    cavity_radius: float = option(M.CAVITY_RADIUS_M, "upper mould's cavity radius (the paper's)",
                                  unit="m", lo=0.0, hi=10.0, lo_open=True)
    rim_radius: float = option(0.0, "fillet radius of the cavity's rim (0: sharp, the paper's)",
                               unit="m", lo=0.0, hi=0.02)
    dome_friction: float = option(M.DOME_FRICTION, "Coulomb friction dome/fabric (the paper's)",
                                  lo=0.0, hi=10.0)
    cavity_friction: float = option(M.CAVITY_FRICTION, "Coulomb friction cavity/fabric (the "
                                    "paper's)", lo=0.0, hi=10.0)
    jamming_angle: float = option(None, "shear locking: Ẽb jumps from Table 2's 10 N to 2e4 N "
                                  "(the paper's bias-case value) where the yarn angle closes "
                                  "below this (default none: Table 2)", unit="deg", lo=0.0,
                                  hi=90.0, lo_open=True, hi_open=True, optional=True)
    holder_force: float = option(300.0, "blank-holder force on the quarter model (our choice; "
                                 "0 = no holder)", unit="N", lo=0.0, hi=1e6)
    holder_radius: float = option(0.110, "inner radius of the holder ring", unit="m", lo=0.0,
                                  hi=0.3, lo_open=True)
    holder_friction: float = option(0.2, "Coulomb friction holder/fabric", lo=0.0, hi=10.0)
    blank_side_m: float = option(M.BLANK_SIDE_M, "side of the square blank (the paper's)",
                                 unit="m", lo=0.0, hi=10.0, lo_open=True)
    areal_density_kg_per_m2: float = option(P.TABLE2_AREAL_DENSITY_KG_PER_M2, "areal density of "
                                            "the fabric (the paper gives none; ours)",
                                            unit="kg/m²", lo=0.0, hi=1e3, lo_open=True)
    penalty_factor: float = option(0.25, "contact penalty k = factor·m·ω²", lo=0.0, hi=1e3,
                                   lo_open=True)
    dt_factor: float = option(0.9, "Δt / stable estimate", lo=0.0, hi=4.0, lo_open=True)
    min_dt_ratio: float = option(0.1, "stop when the stable Δt falls below this fraction of its "
                                 "initial value (cells folding up); 0 = never", lo=0.0, hi=1.0,
                                 hi_open=True)
    contact_margin: float = option(None, "contact candidates: between full checks only nodes "
                                   "within this gap of a mould are checked (the forces are those "
                                   "of a full check); default half the smallest cell altitude, "
                                   "0 = every node every step", unit="m", lo=0.0, hi=1.0,
                                   optional=True)
    gravity: bool = option(True, "gravity (9.81 m/s² down)")
    frames: int = option(10, "XDMF frames over the run (0: none)", integer=True, lo=0, hi=10_000)
    max_steps: int = option(10_000_000, "the most explicit steps a run may take: a run whose "
                            "stroke and hold need more at the initial stable step is refused "
                            "before it starts", integer=True, lo=1, hi=10**9)
    kinematic_spacing: float = option(0.00625, "fishnet bar length (the yarn spacing)", unit="m",
                                      lo=1e-4, hi=0.1)

    def check(self):
        c = P.table2_drape().thickness_m
        if self.cavity_radius <= self.dome_radius_m + c * (1 - 1e-9):
            raise ValueError(f"cavity_radius must exceed the dome radius + thickness = "
                             f"{self.dome_radius_m + c} m, got {self.cavity_radius}")
        if self.gap >= self.cavity_radius:
            raise ValueError(f"gap must be below cavity_radius = {self.cavity_radius} m, got {self.gap}")
        if self.holder_force > 0 and not (self.cavity_radius < self.holder_radius <= 0.3):
            raise ValueError(f"holder_radius must be in (cavity_radius = {self.cavity_radius}, "
                             f"0.3] m, got {self.holder_radius}")
        if self.form == "incremental" and self.compression != "full":
            raise ValueError(f"form incremental needs compression full (the stored yarn forces "
                             f"follow the published law), got compression {self.compression!r}")
        stroke = self.dome_radius_m + c - self.gap          # the upper mould's travel [m]
        if self.ramp * self.speed > stroke:
            raise ValueError(f"ramp must be <= stroke/speed = {stroke / self.speed:.4g} s (the "
                             f"speed ramps up and down within the stroke of {stroke:.4g} m), "
                             f"got {self.ramp}")
        if self.kinematic_spacing > 0.5 * self.blank_side_m:
            raise ValueError(f"kinematic_spacing must be <= blank_side_m/2 = "
                             f"{0.5 * self.blank_side_m} m, got {self.kinematic_spacing}")

    def fabric(self) -> P.FabricParams:
        """Table 2 (the paper's), with the optional shear locking."""
        fab = P.table2_drape()
        if self.jamming_angle is not None:
            fab = fab.replace(shear_yarn=P.JammingLaw(fab.shear_rigidity_N, JAMMED_SHEAR_RIGIDITY_N,
                                                      self.jamming_angle, JAMMING_TRANSITION_DEG))
        return fab
