"""Benchmark of the bias-extension scene: wall time and Newton iterations of the default run.

    mpirun -n 2 python3 benchmarks/bias_extension.py [--repeat 3] [--out results/bench_bias]
    python3 benchmarks/bias_extension.py --studies [--out DIR]     # the tables of the docs

Default run: aligned mesh h = 12.8 mm (1152 P1 triangles, 1 point; the scene's default since the
study found it the cheapest meeting the goal), Table 1 yarns, E_M = 0,
jamming 15 N -> 2e4 N at 56.4°, G_reg = 1 N/m, to 25 % elongation with stops at
5/10/12/15/20/25 %. Goals: <= 4 Newton iterations per step on average, <= 30 s on
2 cores. Times: "setup" = mesh + forms (JIT from the cache after the first run) + state,
"solve" = the load path with the per-step measurements. The first repeat includes JIT
compilation if the cache is cold; the best of the repeats is reported.

--studies (serial; a few minutes) prints and saves the comparisons in docs/bias_extension.md:
kinematics without jamming, mesh independence and locking at 15 %, G_reg, quarter model,
form, the jammed rigidity Ẽb_after, and the zones at 25 % — on the 6.4 mm mesh (the yarn
spacing; the default until the study), as the tables in the docs.
"""
import argparse
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from fabric_dolfinx import post
from fabric_dolfinx.cases import bias_extension as bx

comm = MPI.COMM_WORLD


def say(*a):
    if comm.rank == 0:
        print(*a, flush=True)


def timed_run(cfg, c=comm):
    t0 = time.perf_counter()
    case = bx.BiasExtension(cfg, c)
    t1 = time.perf_counter()
    case.solve()
    t2 = time.perf_counter()
    its = [r["iterations"] for r in case.rows]
    return case, {"setup_s": t1 - t0, "solve_s": t2 - t1, "total_s": t2 - t0,
                  "steps": len(its), "newton_iterations": int(sum(its)),
                  "iterations_per_step": float(np.mean(its)),
                  "max_iterations_in_a_step": int(max(its)),
                  "cutbacks": int(sum(r["cutbacks"] for r in case.rows))}


def benchmark(repeat):
    runs = []
    for k in range(repeat):
        case, rec = timed_run(bx.BiasConfig())
        runs.append(rec)
        say(f"run {k + 1}: setup {rec['setup_s']:.2f} s, solve {rec['solve_s']:.2f} s, "
            f"total {rec['total_s']:.2f} s; {rec['steps']} steps, {rec['newton_iterations']} "
            f"Newton iterations, {rec['iterations_per_step']:.2f} per step "
            f"(max {rec['max_iterations_in_a_step']}), {rec['cutbacks']} cutbacks")
    best = min(runs, key=lambda r: r["total_s"])
    r25 = case.row_at(0.25)
    say(f"\nbias extension, default run to 25 %, {comm.size} rank(s), {case.num_cells} cells:")
    say(f"  wall time (best of {repeat}): {best['total_s']:.2f} s "
        f"(setup {best['setup_s']:.2f} s + solve {best['solve_s']:.2f} s)   goal <= 30 s on 2 cores")
    say(f"  Newton iterations per step: {best['iterations_per_step']:.2f} "
        f"({best['newton_iterations']} in {best['steps']} steps)   goal <= 4")
    say(f"  centre angle at 25 %: {r25['centre_angle_deg']:.3f}°")
    per_step = [{"elongation": r["elongation"], "iterations": r["iterations"],
                 "dt": r["dt"], "cutbacks": r["cutbacks"]} for r in case.rows]
    return {"ranks": comm.size, "num_cells": case.num_cells, "runs": runs, "best": best,
            "steps": per_step, "centre_angle_25_deg": r25["centre_angle_deg"],
            "goals": {"iterations_per_step": 4.0, "wall_time_s_on_2_cores": 30.0}}


# ------------------------------------------------------------------------------- studies
def stops_15():
    return dict(elongation=0.15, stops=(0.12, 0.15))


def studies():
    """The comparisons of docs/bias_extension.md (serial)."""
    out = {}
    c = MPI.COMM_SELF

    # 1. kinematics without jamming, default mesh
    case, rec = timed_run(bx.BiasConfig(h_m=0.0064, jamming=False, elongation=0.20,
                                        stops=(0.05, 0.10, 0.12, 0.15, 0.20)), c)
    dev = lambda lim: max(abs(r["centre_angle_deg"] - r["kinematic_angle_deg"])
                          for r in case.rows if r["elongation"] <= lim + 1e-12)
    r20 = case.row_at(0.20)
    out["kinematics"] = {"max_dev_to_12_deg": dev(0.12), "max_dev_to_15_deg": dev(0.15),
                         "rows": case.rows, "zone1_mean_20_deg": r20["zone1_mean_angle_deg"],
                         "zone1_max_dev_20_deg": r20["zone1_max_deviation_deg"]}
    say(f"[kinematics, no jamming, aligned 6.4 mm] max |θ − θ_pin| to 12 %: {dev(0.12):.3f}°, "
        f"to 15 %: {dev(0.15):.3f}°; zone I at 20 %: mean {r20['zone1_mean_angle_deg']:.3f}°, "
        f"max deviation inside {r20['zone1_max_deviation_deg']:.3f}°; centre at 20 %: "
        f"{r20['centre_angle_deg']:.2f}° (pin-jointed {r20['kinematic_angle_deg']:.2f}°)")

    # 2. discretisations at 15 %
    discs = [("aligned P1, 1 pt, h 12.8", dict(h_m=0.0128)),
             ("aligned P1, 1 pt, h 6.4", dict()),
             ("aligned P1, 1 pt, h 4.5", dict(h_m=0.0045)),
             ("aligned P1, 1 pt, h 3.2", dict(h_m=0.0032)),
             ("aligned P2, 3 pts, h 6.4", dict(degree=2)),
             ("axis Q1, 1 pt (reduced), h 6.4", dict(mesh_kind="axis-quad", quadrature_degree=1)),
             ("axis Q1, 1 pt (reduced), h 3.2", dict(mesh_kind="axis-quad", quadrature_degree=1,
                                                     h_m=0.0032)),
             ("axis Q2, 2x2 (reduced), h 6.4", dict(mesh_kind="axis-quad", degree=2,
                                                    quadrature_degree=2)),
             ("axis Q2, 2x2 (reduced), h 3.2", dict(mesh_kind="axis-quad", degree=2,
                                                    quadrature_degree=2, h_m=0.0032)),
             ("LOCKS axis Q1, 2x2 (full), h 6.4", dict(mesh_kind="axis-quad")),
             ("LOCKS axis Q2, 3x3 (full), h 6.4", dict(mesh_kind="axis-quad", degree=2,
                                                       quadrature_degree=4)),
             ("LOCKS unstructured P1, 1 pt, h 6.4", dict(mesh_kind="unstructured")),
             ("unstructured P2, 3 pts, h 6.4", dict(mesh_kind="unstructured", degree=2)),
             ("LOCKS axis-tri P1 '/', 1 pt, h 6.4", dict(mesh_kind="axis-tri"))]
    out["discretisations_15"] = []
    for name, kw in discs:
        row = {"name": name, **{k: str(v) for k, v in kw.items()}}
        for jam in (False, True):
            key = "jamming" if jam else "no_jamming"
            try:
                case, rec = timed_run(bx.BiasConfig(jamming=jam, **stops_15(), **{"h_m": 0.0064, **kw}), c)
                r12, r15 = case.row_at(0.12), case.row_at(0.15)
                row[key] = {"angle_12_deg": r12["centre_angle_deg"],
                            "angle_15_deg": r15["centre_angle_deg"],
                            "force_15_N": r15["clamp_force_N"],
                            "max_yarn_strain_15": r15["max_yarn_strain"],
                            "num_cells": case.num_cells, "num_dofs": case.num_dofs,
                            "solve_s": rec["solve_s"], "hourglass": case.hourglass_ratio()}
                txt = f"{r12['centre_angle_deg']:.3f}° / {r15['centre_angle_deg']:.3f}°"
            except Exception as exc:                      # a locking mesh may not converge
                row[key] = {"failed": f"{type(exc).__name__}: {exc}"[:300]}
                txt = "failed: " + str(exc)[:80]
            say(f"[15 %] {name:38s} {'jam' if jam else 'no-jam'}: centre at 12 % / 15 %: {txt}")
        out["discretisations_15"].append(row)

    # 3. G_reg, 4. quarter, 5. form, 6. Ẽb after jamming: default mesh, jamming, to 25 %
    variants = [("G_reg 1 N/m (default)", dict()),
                ("G_reg 0", dict(shear_regularisation_N_per_m=0.0)),
                ("G_reg 0.1 N/m", dict(shear_regularisation_N_per_m=0.1)),
                ("G_reg 10 N/m", dict(shear_regularisation_N_per_m=10.0)),
                ("quarter model", dict(quarter=True)), ("incremental form", dict(form="incremental")),
                ("Ẽb_after 5e4 N", dict(after_N=5e4)), ("Ẽb_after 1e5 N", dict(after_N=1e5)),
                ("Ẽb_after 2e5 N", dict(after_N=2e5)), ("Ẽb_after 1e6 N", dict(after_N=1e6)),
                ("aligned h 3.2", dict(h_m=0.0032)),
                ("axis Q2 2x2 h 6.4", dict(mesh_kind="axis-quad", degree=2,
                                           quadrature_degree=2))]
    out["variants_25"] = []
    for name, kw in variants:
        try:
            case, rec = timed_run(bx.BiasConfig(**{"h_m": 0.0064, **kw}), c)
        except Exception as exc:
            out["variants_25"].append({"name": name, "failed": str(exc)[:300]})
            say(f"[25 %] {name}: failed {exc}")
            continue
        rows = {f"{100 * s:g}%": {k: case.row_at(s)[k] for k in (
            "centre_angle_deg", "clamp_force_N", "max_yarn_strain", "max_yarn_strain_interior",
            "zone1_mean_angle_deg", "centre_strains", "jammed_fraction")} for s in bx.DEFAULT_STOPS}
        out["variants_25"].append({"name": name, "kw": {k: str(v) for k, v in kw.items()},
                                   "rows": rows, **rec})
        say(f"[25 %] {name:24s} " + "  ".join(
            f"{k}: {v['centre_angle_deg']:.4f}° {v['clamp_force_N']:.5g} N" for k, v in rows.items()
            if k in ("12%", "15%", "20%", "25%")) + f"  ({rec['cutbacks']} cutbacks)")
        if name.startswith("G_reg 1"):
            case.update_fields()
            centre = case.centre_angle_deg()
            data = case.cell_data()
            out["zones_25"] = case.zone_statistics(data, centre)
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2, help="benchmark repeats (best is kept)")
    ap.add_argument("--studies", action="store_true", help="run the docs' comparisons instead")
    ap.add_argument("--out", type=Path, default=None, help="folder for benchmark.json/studies.json")
    a = ap.parse_args()
    res = studies() if a.studies else benchmark(max(1, a.repeat))
    if a.out is not None:
        post.write_json(a.out / ("studies.json" if a.studies else "benchmark.json"),
                        {**res, **post.metadata(comm)}, comm)
