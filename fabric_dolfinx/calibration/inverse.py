"""FE inverse analysis: the knot values whose FE bias extension fits the measured force.

Least squares Σ (F_FE(d_i)/F_i − 1)² over the knot values (the parameterisation of
:mod:`.fitting`), solved by defect correction: the FE force is the energy method's prediction
plus a defect δ = F_FE − F_energy that varies slowly with the law; each iteration runs the FE
once with the current law, freezes δ and refits the cheap model F_energy + δ. This is a
Gauss–Newton iteration with the energy method's Jacobian in place of the FE one; at its fixed
point J_energyᵀ·r_FE = 0, and r_FE = 0 when the FE can reproduce the data (synthetic data).
The runs are the bias-extension case in-process (coarse aligned mesh, P1, one point).
"""
from __future__ import annotations

import time

import numpy as np
from mpi4py import MPI

from ..cases import bias_extension as bx
from . import energy, fitting

#: the FE runs of the fit: aligned mesh of 12.8 mm, steps of at most 0.5 % elongation
FE_H_M = 0.0128
FE_DT_MAX = 0.005


def fe_force(law, d_mm, width_m, length_m, comm=MPI.COMM_SELF, h_m=FE_H_M, dt_max=FE_DT_MAX,
             yarn_rigidity_N=fitting.CAO2008_YARN_RIGIDITY_N, fabric=None) -> np.ndarray:
    """The FE clamp force [N] at displacements d [mm] (one bias run to the largest)."""
    d = np.asarray(d_mm, float)
    fab = fabric if fabric is not None else fitting.cao2008_fabric(law, yarn_rigidity_N)
    e = float(d.max()) / 1000.0 / length_m * (1.0 + 1e-9)
    cfg = bx.BiasConfig(width_m=width_m, length_m=length_m, h_m=min(h_m, 0.5 * width_m),
                        jamming=False, elongation=e, stops=(e,), dt_max=dt_max,
                        dt0=min(0.002, e), centre_radius_m=min(0.02, 0.25 * (length_m - width_m)))
    case = bx.BiasExtension(cfg, comm, fabric=fab)
    case.solve()
    return bx.measures.curve_at(bx.measures.force_curve(case.rows, length_m), d)


def fit_fe(d_mm, force_N, width_m, length_m, start=None, knots_deg=None, lo_mm=5.0,
           hi_mm=np.inf, max_it=8, rtol=1e-3, comm=MPI.COMM_SELF, log=None) -> dict:
    """FE inverse fit from ``start`` (an energy fit of the same data, made if None); stops when
    the knot values change by less than ``rtol`` (relative, max) or after ``max_it`` FE runs."""
    say = log or (lambda s: None)
    t0 = time.perf_counter()
    start = start or fitting.fit_energy(d_mm, force_N, width_m, length_m, knots_deg, lo_mm,
                                        hi_mm)
    knots, v = start["knots_deg"], np.array(start["values"])
    d, F = start["d_mm"], start["force_N"]
    model = fitting.energy_model(d, knots, width_m, length_m)
    scale = fitting.slope_scale(v, knots)
    history = []
    for it in range(max_it):
        law = fitting.make_law(knots, v, name="fe-fit")
        fe = fe_force(law, d, width_m, length_m, comm)
        rms = fitting.rms_relative(fe, F)
        history.append({"iteration": it, "rms_relative": rms,
                        "wall_time_s": time.perf_counter() - t0})
        say(f"FE fit {it}: RMS relative {rms:.5f} ({time.perf_counter() - t0:.1f} s)")
        new = fitting.least_squares_values(model, F, v, knots, offset=fe - model(v), scale=scale)
        change = float(np.max(np.abs(new / v - 1.0)))
        v = new
        if change < rtol:
            break
    law = fitting.make_law(knots, v, name="fe-fit")
    fe = fe_force(law, d, width_m, length_m, comm)
    history.append({"iteration": len(history), "rms_relative": fitting.rms_relative(fe, F),
                    "wall_time_s": time.perf_counter() - t0})
    return {"knots_deg": knots, "values": v, "law": law, "d_mm": d, "force_N": F,
            "model_N": fe, "history": history, "fe_runs": len(history),
            "wall_time_s": time.perf_counter() - t0, "range_mm": start["range_mm"],
            "method": "defect correction (Gauss–Newton with the energy method's Jacobian), "
                      f"aligned mesh h = {1000 * FE_H_M:.1f} mm, steps <= {100 * FE_DT_MAX:g} %"}


def energy_prediction(law, d_mm, width_m, length_m) -> np.ndarray:
    """The energy method's force [N] at d [mm] for a specimen of another size."""
    return energy.bias_force(np.asarray(d_mm, float) / 1000.0,
                             lambda g: law.shear_force(np.degrees(g)), width_m, length_m)
