"""The picture-frame case against closed forms written here, and a shear law fitted to a
picture-frame curve (the frame's trellis is homogeneous: the fit is exact up to the table)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from fabric_dolfinx import cli, params as P
from fabric_dolfinx.calibration import cli as fit_cli


def _frame(outdir, name, *args):
    out = Path(outdir) / name
    assert cli.main(["run", "picture-frame", "--out", str(out), "--quiet", *args]) == 0
    MPI.COMM_WORLD.barrier()
    return json.loads((out / "results.json").read_text())


def test_frame_force_of_a_constant_shear_rigidity_and_g_reg(outdir):
    """Constant Ẽb = 15 N (Table 1's before jamming) and G_reg = 2 N/m: the frame's trellis keeps
    the yarns' lengths, ε⊥ = ln cos γ, so F_sh = −Ẽb·ln(cos γ)·tan γ/|ã0| + G_reg·sin γ and the
    pull F = 2·F_sh·L·cos(45° − γ/2) (the power balance F·dD = L²·F_sh·cos γ·dγ with
    D = 2L·cos(45° − γ/2))."""
    res = _frame(outdir, "constant", "--no-jamming", "--shear-regularisation-N-per-m", "2",
                 "--shear-angle-deg", "40", "--steps", "4", "--side-m", "0.25")
    L, a0, Eb, G = 0.25, 0.0064, 15.0, 2.0
    for s in res["steps"]:
        g = math.radians(s["shear_angle_deg"])
        fsh = -Eb * math.log(math.cos(g)) * math.tan(g) / a0 + G * math.sin(g)
        F = 2.0 * fsh * L * math.cos(math.pi / 4 - g / 2)
        assert s["frame_force_N"] == pytest.approx(F, rel=1e-9)
        assert s["diagonal_growth_m"] == pytest.approx(2 * L * math.cos(math.pi / 4 - g / 2)
                                                       - math.sqrt(2) * L, rel=1e-12)
    assert res["closed_form_max_relative_error"] < 1e-9
    assert len(res["steps"]) == 4 and res["status"] == "complete"


def test_frame_with_the_jamming_law_locks_past_the_jamming_angle(outdir):
    """Table 1's jamming law: Ẽb jumps from 15 N to 2e4 N where the yarn angle closes below
    θ_j = 56.4° (shear 33.6°): the frame force grows by orders of magnitude there."""
    res = _frame(outdir, "jamming", "--shear-angle-deg", "40", "--steps", "8")
    th_j = P.TABLE1_JAMMING_ANGLE_DEG
    before = [s for s in res["steps"] if 90.0 - s["shear_angle_deg"] > th_j]
    after = [s for s in res["steps"] if 90.0 - s["shear_angle_deg"] < th_j]
    assert before and after
    assert after[-1]["frame_force_N"] > 100.0 * before[-1]["frame_force_N"]
    assert res["closed_form_max_relative_error"] < 1e-9


def test_a_law_fitted_to_a_picture_frame_curve_reproduces_it(outdir):
    """A frame curve made here from a known monotone F_sh(γ) = 300·γ³ + 2000·γ⁵ [N/m] (γ in rad;
    O(γ³) at small shear like the law's own fictitious yarn, T⊥ ~ −Ẽb·γ²/2 — a term linear in γ
    is the regularisation's, G_reg·sin γ): the fit recovers the force within 1 % from 5° of
    shear on (measured: 0.8 % at most; between the first knot, 2°, and 5° the twelve knots spread
    as √γ resolve the γ³ rise coarsely, tens of per cent of forces of a few mN), and the frame
    case run with the fitted law gives the same force."""
    L = 0.2
    g = np.radians(np.linspace(1.0, 50.0, 40))
    fsh = 300.0 * g ** 3 + 2000.0 * g ** 5                     # N/m, monotone, C¹
    d_mm = 1000.0 * (2 * L * np.cos(np.pi / 4 - g / 2) - math.sqrt(2) * L)
    F = 2.0 * fsh * L * np.cos(np.pi / 4 - g / 2)
    base = Path(outdir) / "frame-fit"
    csv = base / "frame.csv"
    if MPI.COMM_WORLD.rank == 0:
        base.mkdir(parents=True, exist_ok=True)
        csv.write_text("displacement, force\n" + "".join(f"{a}, {b}\n" for a, b in zip(d_mm, F)))
    MPI.COMM_WORLD.barrier()
    rc = fit_cli.main(["--test", "picture-frame", "--data", str(csv), "--side-m", str(L),
                       "--out", str(base / "fit"), "--refits", "3", "--quiet"])
    assert rc == 0
    MPI.COMM_WORLD.barrier()
    law = json.loads((base / "fit" / "law.json").read_text())
    rel = np.asarray(law["fits"]["energy"]["relative_residual"])
    d_fit = np.asarray(law["fits"]["energy"]["displacement_mm"])
    beyond = d_fit >= 1000.0 * (2 * L * math.cos(math.pi / 4 - math.radians(5.0)) - math.sqrt(2) * L)
    assert np.abs(rel[beyond]).max() < 0.01
    res = _frame(outdir, "frame-with-fit", "--shear-law", str(base / "fit" / "law.json"),
                 "--shear-angle-deg", "40", "--steps", "4")
    for s in res["steps"]:
        gs = math.radians(s["shear_angle_deg"])
        ref = 2.0 * (300.0 * gs ** 3 + 2000.0 * gs ** 5) * L * math.cos(math.pi / 4 - gs / 2)
        # between the data points the table's cubics leave 2.8 % at 10° (measured), 0.15 % beyond
        assert s["frame_force_N"] == pytest.approx(ref, rel=0.05 if s["shear_angle_deg"] < 15 else 0.005)


def test_bad_frame_input_is_refused(outdir, capsys):
    for args, word in ((["--shear-angle-deg", "85"], "shear_angle_deg"),
                       (["--side-m", "-1"], "side_m"),
                       (["--shear-law", "/no/such/file.json"], "shear_law")):
        rc = cli.main(["run", "picture-frame", "--out", str(Path(outdir) / "never"), *args])
        assert rc == cli.EXIT_INVALID_VALUE
        if MPI.COMM_WORLD.rank == 0:
            assert word in capsys.readouterr().err
    assert fit_cli.main(["--test", "picture-frame", "--data", "x.csv", "--side-m", "-2"]) == 5
