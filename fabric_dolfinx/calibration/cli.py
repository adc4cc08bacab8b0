"""``fabric-dolfinx fit``: a shear law from a measured bias-extension or picture-frame curve.

    fabric-dolfinx fit --data FILE --width-m 0.15 --length-m 0.45 --method energy|fe|both
                       --out DIR
    fabric-dolfinx fit --test picture-frame --data FILE --side-m 0.2 --out DIR

writes DIR/law.json (the law for ``run bias-extension --shear-law``: knots, the F_sh table in N/m,
the fabric, both fits' residuals, the uncertainty of the table from the digitising noise) and
DIR/fit.png. Exit codes: 0 done, 2 usage, 5 an invalid value or file.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from .. import checks, post
from . import data, energy, fitting

METHODS = ("energy", "fe", "both")
TESTS = ("bias-extension", "picture-frame")
EXIT_OK, EXIT_USAGE, EXIT_INVALID_VALUE = 0, 2, 5


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fabric-dolfinx fit", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="CSV: displacement [mm], force [N]")
    p.add_argument("--test", default="bias-extension", help=f"one of {TESTS}: the test the data "
                   "come from (default bias-extension)")
    p.add_argument("--width-m", help="bias extension: specimen width W [m]")
    p.add_argument("--length-m", help="bias extension: specimen length H [m] (H > W)")
    p.add_argument("--side-m", help="picture frame: the frame's side L [m] (the data's "
                   "displacement is the growth of its diagonal; the fit is exact for the frame's "
                   "homogeneous trellis, so --method is energy)")
    p.add_argument("--method", default="both", help=f"one of {METHODS} (default both: the FE "
                   "fit's law is written, started from the energy fit)")
    p.add_argument("--out", default="results/fit", help="output folder")
    p.add_argument("--from-mm", default="5", help="fit the points with d >= this [mm] "
                   "(default 5)")
    p.add_argument("--refits", default="20", help="perturbed refits for the uncertainty "
                   "(default 20; 0: none)")
    p.add_argument("--quiet", action="store_true")
    return p


def _fit_dict(fit) -> dict:
    rel = fit["model_N"] / fit["force_N"] - 1.0
    return {"law": fit["law"].as_dict(), "range_mm": fit["range_mm"],
            "displacement_mm": fit["d_mm"].tolist(), "measured_N": fit["force_N"].tolist(),
            "model_N": fit["model_N"].tolist(), "relative_residual": rel.tolist(),
            "rms_relative": fitting.rms_relative(fit["model_N"], fit["force_N"]),
            "max_abs_relative": float(np.abs(rel).max())}


def run(data_path, width_m, length_m, method="both", out="results/fit", lo_mm=5.0, refits=20,
        log=None) -> dict:
    """The fit as a library call; returns the content of law.json."""
    say = log or (lambda s: None)
    checks.choice("method", method, METHODS)
    W, H = energy.check_specimen(width_m, length_m)
    d, F = data.read_curve(data_path)
    t0 = time.perf_counter()
    en = fitting.fit_energy(d, F, W, H, lo_mm=lo_mm)
    t_energy = time.perf_counter() - t0
    say(f"energy fit: RMS relative {fitting.rms_relative(en['model_N'], en['force_N']):.4f} "
        f"({t_energy:.2f} s)")
    res = {"source": str(data_path), "specimen": {"width_m": W, "length_m": H},
           "method": method, "fits": {"energy": {**_fit_dict(en), "wall_time_s": t_energy}}}
    best = en
    if method in ("fe", "both"):
        from . import inverse
        fe = inverse.fit_fe(d, F, W, H, start=en, lo_mm=lo_mm, log=say)
        res["fits"]["fe"] = {**_fit_dict(fe), "wall_time_s": fe["wall_time_s"],
                             "fe_runs": fe["fe_runs"], "history": fe["history"],
                             "solver": fe["method"]}
        best = fe
        if method == "fe":
            del res["fits"]["energy"]["law"]
    knots = best["knots_deg"]
    unc = _uncertainty(lambda dd, ff: fitting.fit_energy(dd, ff, W, H, knots, lo_mm)["values"],
                       d, F, best["values"], refits)
    law = best["law"]
    fab = fitting.cao2008_fabric(law)
    res.update({
        "law": law.as_dict(),
        "fabric": {k: v for k, v in fab.as_dict().items() if k != "shear_yarn"},
        "table": {"shear_angle_deg": list(law.shear_angle_deg),
                  "shear_force_N_per_m": list(law.shear_force_N_per_m),
                  "torque_per_area_N_per_m": (np.asarray(law.shear_force_N_per_m)
                                              * np.cos(law.gamma_rad)).tolist()},
        "uncertainty": unc,
        "notes": ["F_sh: normalised shear force (Cao et al. 2008), torque per area / cos γ",
                  "G_reg = 0: the law carries all the shear stiffness",
                  f"yarn rigidity {fitting.CAO2008_YARN_RIGIDITY_N:g} N chosen "
                  "(not measured; 10x changes the FE force by < 1 %)",
                  "knots: torque M = F_sh·cos γ increasing with slope >= "
                  f"{fitting.MIN_SLOPE_FRACTION:g} of its mean (a stable FE trellis)"]})
    _write(res, d, F, out)
    return res


def run_picture_frame(data_path, side_m, out="results/fit", refits=20, log=None) -> dict:
    """The fit of a picture-frame curve as a library call; returns the content of law.json."""
    say = log or (lambda s: None)
    L = checks.number("side_m", side_m, 0.0, 10.0, lo_open=True, unit="m")
    d, F = data.read_curve(data_path)
    t0 = time.perf_counter()
    fit = fitting.fit_picture_frame(d, F, L)
    say(f"picture-frame fit: RMS relative {fitting.rms_relative(fit['model_N'], fit['force_N']):.4f}")
    unc = _uncertainty(lambda dd, ff: fitting.fit_picture_frame(dd, ff, L, fit["knots_deg"])["values"],
                       d, F, fit["values"], refits)
    law = fit["law"]
    fab = fitting.cao2008_fabric(law)
    res = {"source": str(data_path), "test": "picture-frame", "specimen": {"side_m": L},
           "method": "energy", "fits": {"energy": {**_fit_dict(fit),
                                                   "wall_time_s": time.perf_counter() - t0}},
           "law": law.as_dict(),
           "fabric": {k: v for k, v in fab.as_dict().items() if k != "shear_yarn"},
           "table": {"shear_angle_deg": list(law.shear_angle_deg),
                     "shear_force_N_per_m": list(law.shear_force_N_per_m)},
           "uncertainty": unc,
           "notes": ["F_sh = F / (2·L·cos(45° − γ/2)) at γ(d) of the frame's trellis"]}
    _write(res, d, F, out)
    return res


def _uncertainty(fit_values, d, F, values, refits):
    """The table's uncertainty from ``refits`` refits (``fit_values(d, F) -> knot values``) of
    the data with the digitising noise added; None for 0 refits."""
    if not refits:
        return None
    t1 = time.perf_counter()
    vals = fitting.perturbed_refits(fit_values, d, F, n=refits)
    rel = vals.std(axis=0, ddof=1) / vals.mean(axis=0)
    return {"shear_force_std_N_per_m": (rel * np.asarray(values)).tolist(),
            "relative_std": rel.tolist(), "refits": refits,
            "noise": f"uniform ±{fitting.NOISE_FORCE_N} N, ±{fitting.NOISE_DISPLACEMENT_MM} mm",
            "definition": "standard deviation of the knot values over refits of the perturbed "
                          "data (the energy method), relative, applied to the written table",
            "wall_time_s": time.perf_counter() - t1}


def _write(res, d, F, out):
    """law.json and fit.png in ``out`` (rank 0)."""
    if MPI.COMM_WORLD.rank == 0:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        post.write_json(out / "law.json", res)
        _plot(res, d, F, out / "fit.png")


def _plot(res, d, F, path):
    plt = post.plt()
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    axs[0].plot(d, F, "k.", label="measured")
    for name, fit in res["fits"].items():
        axs[0].plot(fit["displacement_mm"], fit["model_N"], "-",
                    label=f"{name} fit (RMS {100 * fit['rms_relative']:.1f} %)")
    axs[0].set_xlabel("clamp displacement [mm]")
    axs[0].set_ylabel("force [N]")
    axs[0].legend(fontsize=8)
    t = res["table"]
    err = None if res["uncertainty"] is None else res["uncertainty"]["shear_force_std_N_per_m"]
    axs[1].errorbar(t["shear_angle_deg"], t["shear_force_N_per_m"], yerr=err, fmt="o-", ms=3)
    axs[1].set_xlabel("shear angle γ [deg]")
    axs[1].set_ylabel("normalised shear force F_sh [N/m]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    try:
        ns = parser().parse_args(argv)
    except SystemExit as e:
        return EXIT_OK if e.code == 0 else EXIT_USAGE
    say = None if ns.quiet else (lambda s: print(s, flush=True) if MPI.COMM_WORLD.rank == 0
                                 else None)
    try:
        checks.choice("test", ns.test, TESTS)
        n = checks.integer("refits", int(_num(ns.refits)) if _num(ns.refits) == int(
            _num(ns.refits)) else _num(ns.refits), 0, 1000)
        if ns.test == "picture-frame":
            if ns.method != "energy" and ns.method != "both":
                raise ValueError("method must be 'energy' for test picture-frame (its trellis is "
                                 f"homogeneous: the energy balance is exact), got {ns.method!r}")
            L = checks.number("side_m", _num(ns.side_m), 0.0, 10.0, lo_open=True, unit="m")
            res = run_picture_frame(ns.data, L, ns.out, n, say)
        else:
            W = checks.number("width_m", _num(ns.width_m), 0.0, 1e3, lo_open=True, unit="m")
            H = checks.number("length_m", _num(ns.length_m), 0.0, 1e3, lo_open=True, unit="m")
            lo = checks.number("from_mm", _num(ns.from_mm), 0.0, 1e4, unit="mm")
            res = run(ns.data, W, H, ns.method, ns.out, lo, n, say)
    except ValueError as e:
        print(f"fabric-dolfinx fit: error: {e}", flush=True)
        return EXIT_INVALID_VALUE
    if say:
        say(f"wrote {Path(ns.out) / 'law.json'} ({res['method']}) and fit.png")
    return EXIT_OK


def _num(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return text
