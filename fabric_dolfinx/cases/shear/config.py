"""Settings of the shear scenes (SI units): one frozen :class:`ShearConfig` for both.

Each field declares its range, unit and help (:func:`fabric_dolfinx.options.option`); the flags
of ``fabric-dolfinx run simple-shear|pure-shear`` are made from them. The checks between
fields are in :meth:`ShearConfig.check`.
"""
from __future__ import annotations

import dataclasses

from ... import checks, params as P
from ...law import INCREMENTS
from ...material import FORMS
from ...options import Options, option
from ...solvers import LINEAR_SOLVERS
from ...solvers.quasistatic import check_petsc_options

LAWS = ("non-orthogonal", "orthotropic")
CONTROLS = ("force", "displacement")
RAMPS = ("angle", "linear")
EMBEDS = ("plane", "surface")
CELLS = ("quadrilateral", "triangle")
#: the trellis yarn angles a load path may end at [deg] (open interval)
ANGLE_RANGE_DEG = (20.0, 90.0)


@dataclasses.dataclass(frozen=True)
class ShearConfig(Options):
    """Settings of one shear run (SI units); each field's help says what it does.

    Checkpoints: ``checkpoints_deg`` are trellis angles where a load step must end. The scene's
    run (:func:`fabric_dolfinx.cases.shear.run.run`, the command line) drops those at or
    below ``angle_deg`` (θ <= angle_deg: beyond the end of the path), so the default (80, 70)
    works with any ``--angle-deg``; :class:`ShearRun` itself refuses any outside
    (θ_end, 90) deg, θ_end the end of its load path."""
    law: str = option("non-orthogonal", "the law of the main run: non-orthogonal (Yu et al.) or "
                      "orthotropic (the paper's reference, axes turned by R)", choices=LAWS)
    compare: bool = option(True, "run the orthotropic reference too, displacement-controlled "
                           "to the main run's final conjugate displacement (on by default; "
                           "--no-compare: the main run only)")
    form: str = option("total", "non-orthogonal form (FabricMaterial)", choices=FORMS)
    increment: str = option("log", "strain increment of the incremental form (log exact, linear "
                            "first order)", choices=INCREMENTS)
    control: str = option("force", "force (the paper's) or displacement (the conjugate "
                          "displacement Δ imposed)", choices=CONTROLS)
    angle_deg: float = option(60.0, "trellis yarn angle at the end of the load path", unit="deg",
                              lo=ANGLE_RANGE_DEG[0], hi=ANGLE_RANGE_DEG[1], lo_open=True,
                              hi_open=True)
    load_N_per_m: float = option(None, "final edge traction (force control; derived: the trellis "
                                 "load at angle_deg)", unit="N/m", lo=0.0, hi=1e9, lo_open=True,
                                 optional=True)
    displacement_m: float = option(None, "final conjugate displacement, below side_m "
                                   "(displacement control; derived: the trellis's at angle_deg)",
                                   unit="m", lo=0.0, hi=1e3, lo_open=True, optional=True)
    checkpoints_deg: tuple = option((80.0, 70.0), "trellis angles where a load step must end; "
                                    "those at or below angle_deg are dropped", unit="deg",
                                    lo=0.0, hi=90.0, lo_open=True, hi_open=True, numbers=True)
    side_m: float = option(0.2, "sheet side (our choice: the paper gives no size)", unit="m",
                           lo=0.0, hi=1e3, lo_open=True)
    n: int = option(5, "elements per side (the cheapest meeting the goal in the study: the "
                    "homogeneous trellis needs no more; the paper used 10)", integer=True, lo=1,
                    hi=2000)
    cell: str = option("quadrilateral", "cell type of the square sheet", choices=CELLS)
    embed: str = option("plane", "plane: 2D mesh (gdim 2: the scene is in-plane); surface: the "
                        "same sheet as a surface mesh in 3D (gdim 3, the law's surface form, u_z "
                        "held at 0; non-orthogonal law only, the orthotropic comparison stays "
                        "2D)", choices=EMBEDS)
    thickness_m: float = option(P.TABLE1_THICKNESS_M, "composite thickness c "
                                "(params.TABLE1_THICKNESS_M, our documented choice)", unit="m",
                                lo=0.0, hi=1.0, lo_open=True)
    resin_modulus_Pa: float = option(1.0e3, "resin modulus E_M (Table 1: 1e3)", unit="Pa", lo=0.0, hi=1e12)
    shear_regularisation_N_per_m: float = option(0.0, "G_reg of the law (needed only for a dry "
                                                 "fabric, E_M = 0)", unit="N/m", lo=0.0, hi=1e9)
    steps: int = option(10, "initial number of load steps (dt0 = 1/steps)", integer=True, lo=1, hi=100_000)
    fixed_steps: bool = option(False, "keep the step size (no growth)")
    ramp: str = option("angle", "angle: steps even in the trellis angle (the remedy of the soft "
                       "orthogonal start); linear: load or Δ proportional to the load parameter "
                       "(for measuring the remedy)", choices=RAMPS)
    max_cutbacks: int = option(8, "consecutive cutbacks before giving up", integer=True, lo=0, hi=100)
    quadrature_degree: int = option(None, "quadrature degree (derived: 2x2 Gauss on quads, 1 "
                                    "point on triangles)", integer=True, lo=1, hi=20, optional=True)
    degree: int = option(1, "Lagrange degree of u (XDMF and plots use its P1 interpolation)",
                         integer=True, lo=1, hi=2)
    rtol_abs: float = option(1e-10, "Newton's absolute tolerance relative to the force scale",
                             lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    max_it: int = option(50, "Newton iterations per attempt", integer=True, lo=1, hi=1000)
    snes_options: tuple = option((), "PETSc SNES option without prefix, e.g. --snes-option "
                                 "snes_monitor '' ('' gives no value)", pairs=True,
                                 flag="--snes-option")
    linear_solver: str = option("ldlt", "ldlt: MUMPS LDLᵀ for the symmetric tangent of the total "
                                "form, LU for the other forms and laws; lu: LU always",
                                choices=LINEAR_SOLVERS)
    yarn_bending_Nm: float = option(0.0, "in-plane yarn bending rigidity B (fabric_dolfinx."
                                    "energies; 0: none, the law as published; 0.1 lets fine "
                                    "meshes pass where compressed yarns buckle, see "
                                    "docs/shear.md; costs ~4x per solve)", unit="N·m", lo=0.0, hi=1e3)

    def check(self):
        check_petsc_options(self.snes_options)
        if self.embed == "surface" and self.law != "non-orthogonal":
            raise ValueError("embed='surface' is for law='non-orthogonal' (the orthotropic "
                             "reference is a 2D material); use embed='plane'")
        if self.yarn_bending_Nm > 0.0 and self.law != "non-orthogonal":
            raise ValueError("yarn_bending_Nm is for law='non-orthogonal'; leave it 0 with "
                             f"law={self.law!r}")
        if self.load_N_per_m is not None and self.control != "force":
            raise ValueError("load_N_per_m is for control='force'; use displacement_m")
        if self.displacement_m is not None:
            checks.number("displacement_m", self.displacement_m, 0.0, self.side_m, lo_open=True,
                          hi_open=True, unit="m")
            if self.control != "displacement":
                raise ValueError("displacement_m is for control='displacement'; use load_N_per_m")
        ls = str(dict(self.snes_options).get("snes_linesearch_type", "basic"))
        if self.control == "displacement" and ls != "basic":
            raise ValueError("snes_linesearch_type must be 'basic' with control='displacement' "
                             f"(the bordered step assumes a full Newton step), got {ls!r}")
        if self.law == "orthotropic" and self.form != "total":
            raise ValueError("form applies to the non-orthogonal law only; leave it 'total' "
                             "with law='orthotropic'")

    def fabric(self) -> P.FabricParams:
        """Table 1 (Ẽb = 10 N) with this run's thickness, resin and regularisation."""
        return P.table1_shear(thickness_m=self.thickness_m, resin_modulus_Pa=self.resin_modulus_Pa,
                              shear_regularisation_N_per_m=self.shear_regularisation_N_per_m)

    def as_dict(self) -> dict:
        """Every field, JSON-friendly; snes_options as a dict {key: value} (as results.json
        always had it)."""
        d = super().as_dict()
        d["snes_options"] = {str(k): v for k, v in self.snes_options}
        return d
