"""The sweep of each scene: its configurations (quick and full), its accuracy goal and the
metric that reads one run's results.json.

A grid's configurations are option dicts in command-line form (``{"n": 20, "cell": "triangle"}``
is ``--n 20 --cell triangle``; ``{"no_compare": True}`` is the switch ``--no-compare``), so a
row of the CSV is a command a user can run. ``never_default`` lists option dicts that are shown
but may not be a scene's default (a quarter model, a 3D embedding of an in-plane scene).
``metric(results) -> (error, status)``: the error against the scene's reference (closed form,
kinematic curve, paper) and "ok" or a failure kind (sweep.FAILURE_KINDS).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable


@dataclasses.dataclass(frozen=True)
class Grid:
    goal: float
    error: str
    quick: list
    full: list
    metric: Callable
    never_default: list = dataclasses.field(default_factory=list)


# ----------------------------------------------------------------------------- uniaxial stretch
def _stretch_metric(res: dict):
    return res["final"]["relative_error"], "ok"


UNIAXIAL_STRETCH = Grid(
    goal=1e-8, error="relative error of the edge force against the closed form",
    quick=[{"n": 4, "form": "total"}, {"n": 4, "form": "single-frame", "steps": 2}],
    full=[{"n": n, "cell": c, "form": f, "steps": s}
          for n in (4, 10, 40) for c in ("quadrilateral", "triangle")
          for f in ("total", "incremental", "single-frame") for s in (1, 4, 16)]
         + [{"n": n, "embed": "surface"} for n in (4, 10, 40)]           # 2D vs surface in 3D
         + [{"n": n, "cell": "triangle", "solver": "explicit"} for n in (4, 10, 40)],  # vs explicit
    metric=_stretch_metric,
    #: the scene is in-plane: 2D is all it needs (the surface form is shown for its cost)
    never_default=[{"embed": "surface"}])


# ---------------------------------------------------------------------------------- the shears
def _shear_metric(res: dict):
    """|FE centre yarn angle − closed-form trellis angle of the applied load| [deg]."""
    run = res["runs"][0]
    if res.get("failure") or not run["steps"]:
        return None, "diverged"
    last = run["steps"][-1]
    if last.get("centre_yarn_angle_deg") is None:
        return None, "error"
    return abs(last["centre_yarn_angle_deg"] - last["trellis_angle_deg"]), "ok"


SHEAR = Grid(
    goal=0.5, error="|centre yarn angle − closed-form trellis angle at the final load| [deg]",
    quick=[{"no_compare": True, "steps": 10},
           {"no_compare": True, "law": "orthotropic", "max_cutbacks": 3}],
    full=([{"no_compare": True, "n": n, "cell": c, "form": f, "steps": s}
           for n in (5, 10, 20, 40) for c in ("quadrilateral", "triangle")
           for f in ("total", "incremental", "single-frame") for s in (5, 10, 40)]
          + [{"no_compare": True, "quadrature_degree": 1},
             {"no_compare": True, "form": "incremental", "increment": "linear", "steps": 10},
             {"no_compare": True, "law": "orthotropic", "max_cutbacks": 3},
             {"no_compare": True, "control": "displacement"}]
          + [{"no_compare": True, "n": n, "cell": c, "degree": 2}          # P2 / Q2
             for n in (5, 10) for c in ("quadrilateral", "triangle")]
          + [{"no_compare": True, "n": n, "cell": c, "embed": "surface"}   # 2D vs surface in 3D
             for n in (5, 10, 20) for c in ("quadrilateral", "triangle")]),
    metric=_shear_metric,
    #: the scenes are in-plane: 2D is all they need (the surface form is shown for its cost)
    never_default=[{"embed": "surface"}])


# ------------------------------------------------------------------------------ bias extension
def _bias_metric(res: dict):
    """|centre angle − pin-jointed angle| at 15 % [deg]; locking shows as several degrees."""
    row = res["at_stops"]["15%"]
    if row is None or row.get("kinematic_angle_deg") is None:
        return None, "diverged"
    err = abs(row["centre_angle_deg"] - row["kinematic_angle_deg"])
    hg = res.get("hourglass_ratio")
    if hg and hg["mean"] > 0.1:
        return err, "hourglass"
    return err, ("locked" if err > 5.0 else "ok")


_BIAS_BASE = {"no_jamming": True, "elongation": 0.15}
BIAS_EXTENSION = Grid(
    goal=1.0,
    error="|centre yarn angle − kinematic curve| at 15 % elongation, jamming off [deg]",
    quick=[{**_BIAS_BASE, "h_m": 0.0128},
           {**_BIAS_BASE, "h_m": 0.0128, "mesh_kind": "axis-quad"}],
    full=[{**_BIAS_BASE, "h_m": h, "mesh_kind": k, "degree": d, **q}
          for h in (0.0128, 0.0064, 0.0032)
          for k in ("aligned", "axis-quad", "axis-tri", "unstructured")
          for d in (1, 2)
          for q in ({}, {"quadrature_degree": 1})
          if not (k == "aligned" and d == 2)]
         + [{**_BIAS_BASE, "h_m": h, "quarter": True} for h in (0.0128, 0.0064)]    # full vs quarter
         + [{**_BIAS_BASE, "h_m": h, "embed": "surface"} for h in (0.0128, 0.0064)]   # 2D vs 3D
         + [{**_BIAS_BASE, "h_m": 0.0064, "mesh_angle_deg": a} for a in (44.0, 35.0, 30.0)]  # rotated
         + [{**_BIAS_BASE, "h_m": 0.0128, "form": f} for f in ("incremental", "single-frame")],
    metric=_bias_metric,
    #: the quarter model is an approximation (the mirror planes swap warp and weft of the
    #: unbalanced Table 1); the surface in 3D is more than an in-plane scene needs
    never_default=[{"quarter": True}, {"embed": "surface"}])


# ------------------------------------------------------------------------------------- drape
#: the paper's equator angle on the diagonal [deg] (its 1250 S3R shells)
PAPER_EQUATOR_ANGLE_DEG = 35.2


def _drape_metric(res: dict):
    """|FE equator angle on the diagonal − the paper's 35.2°| [deg]."""
    fe = res.get("fe", {})
    eq, ref = fe.get("equator_diagonal_angle_deg"), PAPER_EQUATOR_ANGLE_DEG
    if eq is None or not math.isfinite(eq):
        return None, "error"
    err = abs(eq - ref)
    if fe.get("energy_balance_rel_tool_work", 0.0) > 0.05:
        return err, "energy_blowup"
    if max(fe.get("penetration_max_mm", {}).values() or [0.0]) > 0.1:
        return err, "penetration"                      # beyond the 0.1 mm tolerance
    return err, "ok"


#: quick: the default drape (passes) and the same at twice the stable step (stopped at once);
#: the goal 3.8° is 39°, the upper edge of the window of 34–39° about the paper's and the
#: experiment's values
DRAPE = Grid(
    goal=3.8, error="|FE equator angle on the diagonal − the paper's 35.2°| [deg]",
    quick=[{"frames": 0}, {"frames": 0, "dt_factor": 2.0}],
    full=[{"frames": 0, **o} for o in (
        {}, {"n": 12}, {"n": 50}, {"speed": 0.5}, {"speed": 2.0},
        {"holder_force": 0.0}, {"holder_force": 0.0, "gap": 0.003},      # no holder: path-dependent
        {"holder_force": 100.0}, {"holder_force": 1000.0},
        {"bending": 0.0}, {"bending": 0.0, "holder_force": 0.0},
        {"compression": "softened"}, {"compression": "none"},
        {"penalty_factor": 0.1}, {"penalty_factor": 0.5},
        {"mass_scaling": 100.0}, {"mass_scaling": 100.0, "speed": 2.0, "ramp": 0.005},
        {"n": 12, "mass_scaling": 100.0}, {"dt_factor": 2.0},
        {"bending": 2e-4}, {"bending": 2e-4, "hold": 0.01, "hold_damping": 20.0},
        {"hold": 0.01, "hold_damping": 20.0}, {"n": 35}, {"n": 50, "jamming_angle": 20.0},
        {"rim_radius": 0.003}, {"yarn_bending": 0.1}, {"n": 35, "yarn_bending": 0.1},
        {"n": 50, "yarn_bending": 0.1})]
        # the scatter under small changes of the path (time step), bending on and off
        + [{"frames": 0, "dt_factor": f, **b} for b in ({}, {"bending": 0.0})
           for f in (0.7, 0.8, 0.85)],
    metric=_drape_metric)


#: scene name -> its grid
GRIDS = {"uniaxial-stretch": UNIAXIAL_STRETCH, "simple-shear": SHEAR, "pure-shear": SHEAR,
         "bias-extension": BIAS_EXTENSION, "hemisphere-drape": DRAPE}
