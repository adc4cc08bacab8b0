"""Settings of the bias extension (SI units; elongation = d/H)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

from ... import checks, material, params as P
from ...curves import read_curve
from ...meshes.bias_specimen import MESH_KINDS
from ...options import Options, option
from ...solvers import LINEAR_SOLVERS
from ...solvers.quasistatic import check_petsc_options

EMBEDS = ("plane", "surface")
#: the elongations the load path lands on exactly unless ``stops`` is given (those below the
#: final elongation, then the elongation itself)
DEFAULT_STOPS = (0.05, 0.10, 0.12, 0.15, 0.20, 0.25)
#: yarn strain past which the results are flagged: glass yarns fail at 2–3 %
YARN_STRAIN_BOUND = 0.02


def _file(text) -> str:
    """A path given on the command line or from code (checked to be a file in ``check``)."""
    if not isinstance(text, (str, Path)) or not str(text):
        raise ValueError(f"a file path is needed, got {text!r}")
    return str(text)


@dataclasses.dataclass(frozen=True)
class BiasConfig(Options):
    """One bias-extension run of the Table 1 dry preform, yarns at ±45° to the pull."""
    # ---- specimen and mesh
    width_m: float = option(0.2032, "specimen width W across the pull", unit="m",
                            lo=0.0, hi=1e3, lo_open=True, hi_open=True)
    length_m: float = option(0.4064, "specimen length H along the pull (H > W)", unit="m",
                             lo=0.0, hi=1e3, lo_open=True, hi_open=True)
    mesh_kind: str = option("aligned", "specimen mesh (fabric_dolfinx.meshes.bias_specimen; "
                            "aligned: element edges along both yarn families)", choices=MESH_KINDS)
    h_m: float = option(0.0128, "element size, at most W/2 (the cheapest meeting the goal in the "
                        "study; the yarn spacing is 0.0064)", unit="m", lo=0.0, hi=1e3,
                        lo_open=True)
    quarter: bool = option(False, "quarter model with symmetry planes (an approximation: the "
                           "mirrors swap warp and weft, see the docs)")
    embed: str = option("plane", "plane: 2D mesh (the case is in-plane); surface: the same "
                        "specimen as a surface mesh in 3D (gdim 3, the law's surface form, u_z "
                        "held at 0)", choices=EMBEDS)
    mesh_angle_deg: float = option(None, "aligned kind only: lattice angle to the pull while the "
                                   "yarns stay at ±45° (a mesh rotated against the yarns; the "
                                   "lattice needs even counts, e.g. 30, 35, 44, 50 at h = 6.4 mm); "
                                   "derived: along the yarns", unit="deg", lo=10.0, hi=80.0,
                                   lo_open=True, hi_open=True, optional=True)
    # ---- discretisation
    degree: int = option(1, "Lagrange degree of the displacement (vector P1/Q1 or P2/Q2)",
                         integer=True, lo=1, hi=2)
    quadrature_degree: int = option(None, "quadrature degree; derived: the material default (1 "
                                    "point on P1, 2×2 on Q1); 1 on quads = reduced 1-point "
                                    "integration", integer=True, lo=1, hi=8, optional=True)
    # ---- law
    jamming: bool = option(True, "Ẽb by the jamming law (before_N, after_N about "
                           "jamming_angle_deg); off (--no-jamming): constant Ẽb = before_N")
    before_N: float = option(15.0, "Ẽb before jamming", unit="N", lo=0.0, hi=1e9, lo_open=True)
    after_N: float = option(2.0e4, "Ẽb after jamming", unit="N", lo=0.0, hi=1e9, lo_open=True)
    jamming_angle_deg: float = option(P.TABLE1_JAMMING_ANGLE_DEG, "jamming yarn angle θ_j "
                                      "(Table 1: asin(5.33/6.40) = 56.4)", unit="deg", lo=0.0,
                                      hi=90.0, lo_open=True, hi_open=True)
    jamming_transition_deg: float = option(0.0, "blend the two rigidities smoothly (tanh about the "
                                           "jamming angle) over about this yarn-angle width, below "
                                           "the jamming angle; 0: the sharp switch; 0.25 lets the "
                                           "1.25 mm mesh pass 18.8 % (docs/bias_extension.md)",
                                           unit="deg", lo=0.0, hi=90.0, hi_open=True)
    shear_regularisation_N_per_m: float = option(
        1.0, "G_reg, a first-order shear stiffness for the dry fabric's singular tangent at "
        "orthogonal yarns (at 1 N/m it moves the centre angle by < 1e-3°, the clamp force by 0.3 % "
        "at 12 % elongation, less later: docs/bias_extension.md)", unit="N/m", lo=0.0, hi=1e9)
    shear_law: str = option(None, "a fitted shear law (JSON of 'fabric-dolfinx fit'): its F_sh(γ) "
                            "table replaces the jamming law, its fabric (yarn rigidities, "
                            "spacing, thickness, G_reg) replaces Table 1's; derived: Table 1",
                            optional=True, parse=_file)
    data: str = option(None, "a measured force–displacement curve (CSV: displacement [mm], force "
                       "[N]) to overlay on the force plot and compare with in results.json",
                       optional=True, parse=_file)
    yarn_strain_bound: float = option(YARN_STRAIN_BOUND, "the run is flagged (log warning, "
                                      "results.json 'validity') once the interior max yarn strain "
                                      "passes this (glass yarns fail at 2–3 %)", lo=0.0, hi=1.0,
                                      lo_open=True)
    form: str = option("total", "form of the law (single-frame, for the study, stalls at ~2 % "
                       "elongation)", choices=material.FORMS)
    yarn_bending_Nm: float = option(0.0, "in-plane yarn bending rigidity B (0: none, the law as "
                                    "published; fabric_dolfinx.energies)", unit="N·m", lo=0.0, hi=1e3)
    # ---- load path
    elongation: float = option(0.25, "final elongation d/H", lo=0.0, hi=0.5, lo_open=True)
    stops: tuple = option(None, "elongations landed on exactly, increasing, in (0, elongation] "
                          "(the elongation is always the last); derived: 0.05 0.1 0.12 0.15 0.2 "
                          "0.25 below the elongation, then the elongation", lo=0.0, hi=0.5,
                          lo_open=True, numbers=True, optional=True)
    dt0: float = option(0.01, "first step in d/H", lo=0.0, hi=0.5, lo_open=True)
    dt_max: float = option(0.02, "largest step in d/H", lo=0.0, hi=0.5, lo_open=True)
    predictor: int = option(2, "predictor: 0 none, 1 linear, 2 quadratic extrapolation of the "
                            "converged states (linear once points have jammed)", integer=True,
                            lo=0, hi=2)
    # ---- measurements
    centre_radius_m: float = option(0.02, "radius of the reference disc at the centre whose mean "
                                    "yarn angle is the centre angle, below (H − W)/2", unit="m",
                                    lo=0.0, hi=1e3, lo_open=True, hi_open=True)
    # ---- Newton
    newton_rtol: float = option(1e-10, "Newton stops at |R| < newton_rtol·|R0| (or the absolute "
                                "test)", lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    newton_atol_N: float = option(1.5e-5, "Newton stops at |R| < max(newton_atol_N, "
                                  "newton_force_rtol·|clamp force|)", unit="N", lo=0.0, hi=1e3,
                                  lo_open=True, hi_open=True)
    newton_force_rtol: float = option(1e-4, "see newton_atol_N", lo=0.0, hi=1e-2, hi_open=True)
    max_it: int = option(25, "Newton iterations per attempt at most", integer=True, lo=1, hi=1000)
    petsc_options: tuple = option((), "a PETSc option (without prefix) passed to SNES, "
                                  "repeatable: --petsc-option KEY VALUE ('' for a flag); in code "
                                  "a tuple of (key, value) pairs", pairs=True,
                                  flag="--petsc-option")
    linear_solver: str = option("ldlt", "ldlt: MUMPS LDLᵀ for the symmetric tangent of the total "
                                "form, LU for the other forms; lu: LU always",
                                choices=LINEAR_SOLVERS)

    def check(self):
        check_petsc_options(self.petsc_options)
        W, H = self.width_m, self.length_m
        checks.number("length_m", H, W, 1e3, lo_open=True, hi_open=True, unit="m")
        checks.number("h_m", self.h_m, 0.0, 0.5 * W, lo_open=True, unit="m")
        checks.number("jamming_transition_deg", self.jamming_transition_deg, 0.0,
                      self.jamming_angle_deg, hi_open=True, unit="deg")
        if self.mesh_angle_deg is not None and self.mesh_kind != "aligned":
            raise ValueError(f"mesh_angle_deg applies to mesh_kind 'aligned' only, got "
                             f"mesh_kind={self.mesh_kind!r}")
        checks.number("centre_radius_m", self.centre_radius_m, 0.0, 0.5 * (H - W),
                      lo_open=True, hi_open=True, unit="m")
        for name in ("shear_law", "data"):
            v = getattr(self, name)
            if v is not None and not Path(v).is_file():
                raise ValueError(f"{name} must be an existing file, got {v!r}")
        # the files' contents too, before any work (a bad file: its name and line)
        if self.shear_law is not None:
            P.read_shear_law_file(self.shear_law)
        if self.data is not None:
            read_curve(self.data)
        if self.stops is not None:
            st = list(self.stops)
            if any(not (0.0 < s <= self.elongation) for s in st) or st != sorted(set(st)):
                raise ValueError(f"stops must be increasing elongations in (0, elongation="
                                 f"{self.elongation:g}], got {self.stops!r}")

    @property
    def load_stops(self) -> tuple:
        """The elongations landed on exactly: ``stops``, or DEFAULT_STOPS below the elongation
        and the elongation when ``stops`` is None."""
        if self.stops is not None:
            return self.stops
        return tuple(s for s in DEFAULT_STOPS if s < self.elongation) + (self.elongation,)

    def fabric(self) -> P.FabricParams:
        """Table 1 yarns, E_M = 0, Ẽb by the jamming law (or constant), G_reg; or the fabric of
        ``shear_law`` (its own G_reg)."""
        if self.shear_law is not None:
            return P.read_shear_law_file(self.shear_law)
        sy = (P.JammingLaw(self.before_N, self.after_N, self.jamming_angle_deg,
                           self.jamming_transition_deg) if self.jamming else self.before_N)
        return P.table1_bias(shear_yarn=sy,
                             shear_regularisation_N_per_m=self.shear_regularisation_N_per_m)

    def as_dict(self) -> dict:
        """Every field, with the stops landed on (derived ones filled in)."""
        return {**super().as_dict(), "stops": [float(s) for s in self.load_stops]}
