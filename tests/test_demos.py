"""The scene demos, run as users run them (``--quick``), in this process: on 1 rank, and on 2
under ``mpirun -n 2`` (the README's promise that the demos run with MPI).

Each demo's numbers are checked against a reference written here or in the paper:
- shear: the paper's contrast (Figs. 6 and 9): the fabric's left edge keeps its length, the
  orthotropic model's grows by percents;
- bias extension: the centre angle against the pin-jointed curve θ = 2·acos((D + d)/(√2·D)),
  D = H − W, up to 12 % elongation (before jamming), within 0.5°;
- hemisphere drape: apex within 2° of 90°, no penetration beyond 0.1 mm, energy balance
  within 5 % of the tool work (the quick drape is coarse and short).
"""
import json
import math
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

DEMOS = Path(__file__).resolve().parents[1] / "demos"


def run_demo(name, out, monkeypatch):
    monkeypatch.setattr(sys, "argv", [str(DEMOS / f"{name}.py"), "--quick", "--out", str(out)])
    try:
        runpy.run_path(str(DEMOS / f"{name}.py"), run_name="__main__")
    except SystemExit as exc:            # the CLI-backed demos end with sys.exit(main(...))
        assert exc.code in (0, None), f"{name} exited with {exc.code}"
    MPI.COMM_WORLD.barrier()
    return json.loads((Path(out) / "results.json").read_text())


@pytest.mark.parametrize("name", ["simple_shear", "pure_shear"])
def test_shear_demo(name, outdir, monkeypatch):
    res = run_demo(name, Path(outdir) / name, monkeypatch)
    fabric, ortho = res["runs"][0], res["runs"][1]
    assert res["mpi_ranks"] == MPI.COMM_WORLD.size
    left_fabric = fabric["steps"][-1]["edges"]["left"]["relative_length_change"]
    left_ortho = ortho["steps"][-1]["edges"]["left"]["relative_length_change"]
    assert abs(left_fabric) < 1e-3 < 1e-2 < left_ortho
    for f in res["files"]:
        assert (Path(outdir) / name / f).exists(), f


def test_bias_extension_demo(outdir, monkeypatch):
    rows = run_demo("bias_extension", Path(outdir) / "bias", monkeypatch)
    W, H = 0.2032, 0.4064                          # the paper's specimen [m]
    D = H - W
    before = [r for r in rows if r["elongation"] <= 0.12 + 1e-12]
    assert len(before) >= 3 and before[-1]["elongation"] > 0.1
    for r in before:
        pin = math.degrees(2.0 * math.acos((D + r["elongation"] * H) / (math.sqrt(2.0) * D)))
        assert abs(r["centre_angle_deg"] - pin) < 0.5, r
    assert (Path(outdir) / "bias" / "centre_angle.png").exists()


def test_hemisphere_drape_demo(outdir, monkeypatch):
    res = run_demo("hemisphere_drape", Path(outdir) / "drape", monkeypatch)
    fe = res["fe"]
    assert abs(fe["apex_angle_deg"] - 90.0) < 2.0
    assert max(fe["penetration_max_mm"].values()) < 0.1          # per tool
    assert abs(fe["energy_balance_rel_tool_work"]) < 0.05
    for f in ("yarn_angle_plan.png", "edge_profile.png", "drape.xdmf"):
        assert (Path(outdir) / "drape" / f).exists(), f


def test_form_demo_from_step_files(outdir, monkeypatch):
    """form_your_tools.py --quick: the punch and die written as STEP files (millimetres), meshed
    by gmsh's OpenCASCADE kernel, closed solids, formed to the end."""
    out = Path(outdir) / "form-demo"
    res = run_demo("form_your_tools", out, monkeypatch)
    fe = res["fe"]
    assert res["status"] == "complete" and (out / "tools" / "punch.step").exists()
    assert max(fe["penetration_max_mm"].values()) < 0.1
    assert fe["energy_balance_rel_tool_work"] < 0.05
    # the blank's free edge draws in over the punch's edges; the punch's top stays unsheared
    assert fe["draw_in_m"]["corner"] > 0.01
    line = fe["lines"]["line"]
    shear = np.array(line["shear_deg"], dtype=float)
    assert np.nanmax(np.abs(shear[np.array(line["s_m"]) < 0.05])) < 3.0


@pytest.mark.skipif(MPI.COMM_WORLD.size == 1, reason="the double dome's run to the end is "
                    "checked on 2 ranks (the parallel suite); serially: its serial-copy test")
def test_double_dome_demo_runs_to_the_end(outdir, monkeypatch):
    """double_dome.py --quick on 2 ranks: at rest, in contact, the energy balanced, the 0/90 symmetry's
    unsheared axes, the domes' flanks sheared most."""
    res = run_demo("double_dome", Path(outdir) / "dd", monkeypatch)
    fe = res["fe"]
    assert res["status"] == "complete"
    assert max(fe["penetration_max_mm"].values()) < 0.1
    # 1.05 % measured on 2 ranks (1.30 % serially); the drape's bound is 5 %
    assert fe["energy_balance_rel_tool_work"] < 0.05
    assert fe["kinetic_over_internal_end"] < 1e-2
    lines = {k: np.array(v["shear_deg"], dtype=float) for k, v in fe["lines"].items()}
    assert np.nanmax(lines["short_axis"]) < 5.0 and np.nanmax(lines["long_axis"]) < 10.0
    assert np.nanmax(lines["dome_diagonal"]) > 20.0
    assert np.nanmax(lines["dome_diagonal"]) > 3 * np.nanmax(lines["short_axis"])
    # the blank's end draws in over the dome more than its side over the ridge
    assert fe["draw_in_m"]["end_x"] > fe["draw_in_m"]["side_y"] > 0
