"""The shear law from data, the benchmark's energy method, the fits and their acceptance.

References: scipy's PchipInterpolator (the tabulated law's interpolant), closed forms written here
(the trellis energy balance, the pin-jointed zones of the bias extension, the picture frame),
the benchmark's bias-extension curve in data/ (Cao et al. 2008, Fig. 38).
"""
import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI
from scipy.interpolate import PchipInterpolator

from fabric_dolfinx import material_point, params as P
from fabric_dolfinx.calibration import data, energy, fitting, inverse
from fabric_dolfinx.cases import bias_extension as bx

CSV = Path(__file__).resolve().parents[1] / "data" / "cao2008_fig38_bias_150x450.csv"
S = 0.0052                                              # warp spacing [m]
G = np.array([1, 2, 4, 7, 10, 15, 20, 25, 30, 35, 40, 45, 50, 55.0])


def table(g):
    """A smooth increasing F_sh [N/m] against γ [deg]."""
    return 2.0 + 0.15 * g + 0.002 * g ** 2 + 1e-6 * g ** 4


def law(g=G):
    return P.TabulatedShearLaw(g, table(g), S)


def trellis_shear_force(fab, gamma_deg):
    """F_sh = (dW/dγ)/cos γ of the material on the trellis F = [[1, sin γ], [0, cos γ]]
    (warp along x, weft turned by γ, both inextensible): dW/dγ = P : dF/dγ."""
    gam = np.radians(gamma_deg)
    F = np.array([[[1.0, math.sin(x)], [0.0, math.cos(x)]] for x in gam])
    r = material_point.drive(fab, F)
    dF = np.array([[[0.0, math.cos(x)], [0.0, -math.sin(x)]] for x in gam])
    Pk = fab.thickness_m * np.linalg.det(F)[:, None, None] * np.einsum(
        "nij,nkj->nik", r.cauchy, np.linalg.inv(F))
    return np.einsum("nij,nij->n", Pk, dF) / np.cos(gam)


def fabric(lw):
    return P.FabricParams(3e4, 3e4, lw, 1.2e-3, warp0_m=(lw.warp_spacing_m, 0.0),
                          weft0_m=(0.0, lw.warp_spacing_m))


# ------------------------------------------------------------------------- the law itself
def test_table_is_the_pchip_and_the_ufl_reproduces_it_on_a_trellis():
    """Inside the table F_sh is scipy's PCHIP; the UFL law (FabricMaterial, total form) on a
    trellis path gives it back through the energy balance (measured: 3e-13)."""
    lw = law()
    gd = np.linspace(0.0, 60.0, 241)
    ref = PchipInterpolator(np.radians(G), table(G))(np.radians(gd))
    inside = (gd >= G[0]) & (gd <= G[-1])
    assert np.allclose(lw.shear_force(gd[inside]), ref[inside], rtol=1e-13)
    fe = trellis_shear_force(fabric(lw), gd)
    assert np.allclose(fe[inside], ref[inside], rtol=1e-9)
    # below the first knot and beyond the last: the numpy twin of the UFL
    assert np.allclose(fe, lw.shear_force(gd), rtol=1e-9, atol=1e-12)
    assert fe[0] == 0.0 and np.all(np.diff(fe) > 0)                 # monotone from 0


def test_link_to_the_fictitious_yarn_and_the_limit_at_zero_shear():
    """T⊥ = −F_sh·|ã0|/tan γ: a table of the constant-Ẽb trellis (dW/dθ = Ẽb·ln sin θ·cos θ/|ã0|,
    so F_sh = −Ẽb·ln(cos γ)·tan γ/|ã0|) gives T⊥ = Ẽb·ε⊥ at its knots; T⊥(0) = 0, T⊥ < 0 below."""
    from fabric_dolfinx.cases.shear.measures import trellis_energy_slope
    Eb = 15.0
    g = np.linspace(2.0, 60.0, 30)
    th = 90.0 - g
    const = P.FabricParams(3e4, 3e4, Eb, 1.2e-3, warp0_m=(S, 0.0), weft0_m=(0.0, S))
    fsh = -trellis_energy_slope(const, th) / np.cos(np.radians(g))          # dW/dγ = −dW/dθ
    closed = -Eb * np.log(np.cos(np.radians(g))) * np.tan(np.radians(g)) / S
    assert np.allclose(fsh, closed, rtol=1e-12) and np.all(fsh > 0)
    lw = P.TabulatedShearLaw(g, fsh, S)
    e, T, _ = lw.perp_knots()
    assert np.allclose(T, Eb * e, rtol=1e-12)
    assert lw.perp_force(np.array([0.0]))[0] == 0.0
    small = np.log(np.cos(np.radians([1e-3, 0.1, 1.0])))
    assert np.all(lw.perp_force(small) < 0) and abs(lw.perp_force(small)[0]) < 1e-6
    # a table with F_sh(γ) ~ γ would have T⊥ → −|ã0|·dF_sh/dγ(0) ≠ 0: hence the ramp
    gam = np.radians(1e-4)
    assert -S * (7.0 * gam) / math.tan(gam) == pytest.approx(-7.0 * S, rel=1e-8)


def test_c1_at_the_knots_and_at_zero():
    lw = law()
    ek, _, dT = lw.perp_knots()
    h = 1e-9
    for e, slope in zip(ek, dT):
        left = (lw.perp_force(np.array([e])) - lw.perp_force(np.array([e - h]))) / h
        right = (lw.perp_force(np.array([e + h])) - lw.perp_force(np.array([e]))) / h
        assert left[0] == pytest.approx(right[0], rel=1e-4, abs=1e-3)
        assert left[0] == pytest.approx(slope, rel=1e-4, abs=1e-3)
        assert lw.perp_force(np.array([e]))[0] == pytest.approx(
            lw.perp_force(np.array([e + 1e-14]))[0], rel=1e-8)
    at0 = (lw.perp_force(np.array([1e-9])) - lw.perp_force(np.array([-1e-9]))) / 2e-9
    assert at0[0] == pytest.approx(lw.rigidity_N, rel=1e-4)
    assert fabric(lw).shear_rigidity_N == lw.rigidity_N


@pytest.mark.parametrize("kw, word", [
    ({"shear_angle_deg": G[:9], "shear_force_N_per_m": table(G[:9])}, "knots"),
    ({"shear_angle_deg": G[::-1]}, "increase"),
    ({"shear_force_N_per_m": table(G)[::-1]}, "not decrease"),
    ({"shear_force_N_per_m": np.r_[np.nan, table(G)[1:]]}, r"shear_force_N_per_m\[0\]"),
    ({"shear_angle_deg": np.r_[G[:-1], 95.0]}, r"shear_angle_deg\[13\]"),
    ({"warp_spacing_m": -1.0}, "warp_spacing_m"),
    ({"shear_force_N_per_m": "abc"}, "sequences of numbers"),
])
def test_bad_tables(kw, word):
    args = dict(shear_angle_deg=G, shear_force_N_per_m=table(G), warp_spacing_m=S)
    args.update(kw)
    with pytest.raises(ValueError, match=word):
        P.TabulatedShearLaw(**args)


def test_fabric_takes_the_law_with_its_spacing():
    lw = law()
    fab = fabric(lw)
    assert fab.as_dict()["shear_yarn"]["kind"] == "tabulated"
    with pytest.raises(ValueError, match="warp spacing"):
        P.FabricParams(3e4, 3e4, lw, 1.2e-3, warp0_m=(0.0064, 0.0), weft0_m=(0.0, 0.0064))
    from fabric_dolfinx import law as L
    with pytest.raises(ValueError, match="TabulatedShearLaw"):
        L.shear_yarn_potential(None, lw)
    back = P.fabric_from_shear_law({"law": lw.as_dict(), "fabric": {
        k: v for k, v in fab.as_dict().items() if k != "shear_yarn"}})
    assert back.shear_yarn == lw and back.warp0_m == fab.warp0_m


# ---------------------------------------------------------------------- the energy method
def test_zones_and_the_benchmark_recursion():
    """Zone areas (H >= 2W: W(2H − 3W)/2, W², W²/2); the forward relation written here from the
    power balance; the benchmark's printed recursion; forward then inverse recovers F_sh."""
    W, H = 0.15, 0.45
    aa, ab, ac = energy.zone_areas(W, H)
    assert (aa, ab, ac) == pytest.approx((W * (2 * H - 3 * W) / 2, W * W, W * W / 2), rel=1e-14)
    assert sum(energy.zone_areas(0.2, 0.3)) == pytest.approx(0.06, rel=1e-14)

    def fsh(g):                                   # a known law [N/m] of γ [rad]
        return 3.0 * np.sin(g) + 40.0 * np.tan(g) ** 3

    d = np.linspace(0.5, 100.0, 2000) / 1000.0
    F = energy.bias_force(d, fsh, W, H)
    g = energy.shear_angle(d, W, H)
    # the power balance by finite differences of the displacement: F·dd = A_A·M(γ)dγ + ...
    dd_dg = np.gradient(d, g)
    rhs = (aa * fsh(g) * np.cos(g) + ab * fsh(g / 2) * np.cos(g / 2) / 2) / dd_dg
    assert np.allclose(F[5:-5], rhs[5:-5], rtol=1e-4)
    printed = ((H / W - 1) * F * (np.cos(g / 2) - np.sin(g / 2))
               - W * fsh(g / 2) * np.cos(g / 2)) / ((2 * H - 3 * W) * np.cos(g))
    assert np.allclose(printed, fsh(g), rtol=1e-12)
    g2, rec = energy.shear_force_from_bias(d, F, W, H)
    assert np.allclose(rec[20:], fsh(g2[20:]), rtol=1e-4)
    assert energy.displacement(g, W, H) == pytest.approx(d, rel=1e-12)


def test_picture_frame_closed_form():
    """Frame of side L: diagonal 2L·cos(45° − γ/2); F·ḋ = L²·M(γ)·γ̇ with M = F_sh·cos γ gives
    F = 2·F_sh·L·cos(45° − γ/2) (checked by finite differences)."""
    L = 0.2
    g = np.linspace(0.01, 1.0, 500)
    diag = 2 * L * np.cos(math.pi / 4 - g / 2)
    fsh = 5.0 + 30.0 * g ** 2
    F = energy.picture_frame_force(g, fsh, L)
    assert np.allclose(F[2:-2] * np.gradient(diag, g)[2:-2], (L * L * fsh * np.cos(g))[2:-2],
                       rtol=1e-4)
    assert np.allclose(energy.picture_frame_shear_force(g, F, L), fsh, rtol=1e-13)
    assert np.allclose(energy.picture_frame_angle(diag - math.sqrt(2) * L, L), g, rtol=1e-9)


# ---------------------------------------------------------------------------------- data
def _write(tmp_path, rows, header="displacement, force"):
    p = tmp_path / "curve.csv"
    p.write_text("\n".join([header] + [f"{a}, {b}" for a, b in rows]) + "\n")
    return p


GOOD = [(1.0 * k, 0.1 * k + 0.2) for k in range(1, 13)]


@pytest.mark.parametrize("change, word", [
    (lambda r: r[:3] + [r[4], r[3]] + r[5:], "line 6: displacement must increase"),
    (lambda r: r[:2] + [("1.5x", 2.0)] + r[3:], "line 4: not a number"),
    (lambda r: [(-0.5, 0.1)] + r, "line 2: negative displacement"),
    (lambda r: r[:5], "5 data points, at least 10"),
    (lambda r: [(a / 1000.0, b) for a, b in r], "line 13: .*units off"),
    (lambda r: [(a, b * 1e5) for a, b in r], "line 13: .*units off"),
])
def test_bad_csv(tmp_path, change, word):
    p = _write(tmp_path, change(list(GOOD)))
    with pytest.raises(ValueError, match=word) as info:
        data.read_curve(p)
    assert str(p) in str(info.value)


def test_the_benchmark_curve_reads_and_the_energy_fit_fits():
    """The measured curve reads, and the energy fit reproduces it (its time, ~0.3 s on a quiet
    machine, is printed, not asserted: a loaded machine takes several times longer)."""
    d, F = data.read_curve(CSV)
    assert len(d) == 59 and d[0] > 0 and F.max() == pytest.approx(22.52, abs=0.01)
    t = time.perf_counter()
    fit = fitting.fit_energy(d, F, 0.15, 0.45)
    dt = time.perf_counter() - t
    m = (fit["d_mm"] >= 5) & (fit["d_mm"] <= 90)
    rms = fitting.rms_relative(fit["model_N"][m], fit["force_N"][m])
    print(f"energy fit {dt:.2f} s, RMS relative 5–90 mm {rms:.4f}")
    assert rms < 0.03                               # measured: 0.022
    assert len(fit["law"].shear_angle_deg) >= 10


# ------------------------------------------------------------------------------ FE runs
@pytest.fixture(scope="module")
def cao_fit():
    d, F = data.read_curve(CSV)
    return d, F, fitting.fit_energy(d, F, 0.15, 0.45)


def test_fe_bias_with_the_fitted_law_reproduces_the_curve(cao_fit):
    """150 × 450 mm, aligned h = 12.8 mm, steps <= 0.5 %: the FE force with the energy fit's law
    against the measured curve, RMS relative over 5–90 mm < 5 % (measured 2.4 %; the FE fit's
    law 2.1 %); 10× the yarn rigidity moves the force by < 1 % (measured below)."""
    d, F, fit = cao_fit
    m = (d >= 5) & (d <= 90)
    t = time.perf_counter()
    fe = inverse.fe_force(fit["law"], d[m], 0.15, 0.45, comm=MPI.COMM_WORLD)
    print(f"one FE bias run {time.perf_counter() - t:.1f} s")
    rms = fitting.rms_relative(fe, F[m])
    assert rms < 0.05, rms
    stiff = inverse.fe_force(fit["law"], d[m], 0.15, 0.45, comm=MPI.COMM_WORLD,
                             yarn_rigidity_N=10 * fitting.CAO2008_YARN_RIGIDITY_N)
    diff = np.abs(stiff / fe - 1.0)
    print(f"RMS {rms:.4f}; 10x yarn rigidity: relative change max {diff.max():.2e}, "
          f"RMS {np.sqrt(np.mean(diff ** 2)):.2e}")
    assert diff.max() < 0.01


def test_prediction_of_another_specimen_and_the_cli(cao_fit, outdir):
    """fit --method energy writes law.json; run bias-extension 115 × 230 mm --shear-law --data:
    the FE force within 3 % of the energy method's prediction over 10–35 mm (measured 0.12 %),
    the measured curve compared, validity recorded."""
    from fabric_dolfinx import cli
    out = Path(outdir)
    assert cli.main(["fit", "--data", str(CSV), "--width-m", "0.15", "--length-m", "0.45",
                     "--method", "energy", "--refits", "3", "--out", str(out / "fit"),
                     "--quiet"]) == 0
    MPI.COMM_WORLD.barrier()
    res = json.loads((out / "fit" / "law.json").read_text())
    assert res["uncertainty"]["refits"] == 3 and len(res["table"]["shear_force_N_per_m"]) >= 10
    assert res["fabric"]["shear_regularisation_N_per_m"] == 0.0
    rc = cli.main(["run", "bias-extension", "--width-m", "0.115", "--length-m", "0.23",
                   "--shear-law", str(out / "fit" / "law.json"), "--data", str(CSV),
                   "--elongation", "0.16", "--dt-max", "0.005", "--out", str(out / "b"),
                   "--quiet"])
    assert rc == 0
    MPI.COMM_WORLD.barrier()
    r = json.loads((out / "b" / "results.json").read_text())
    cur = r["force_displacement"]
    dd = np.linspace(10.0, 35.0, 26)
    fe = bx.measures.curve_at(cur, dd)
    lw = P.TabulatedShearLaw.from_dict(res["law"])
    en = inverse.energy_prediction(lw, dd, 0.115, 0.23)
    rel = np.abs(fe / en - 1.0)
    print(f"115 x 230: FE vs energy method, max relative difference {rel.max():.4f}")
    assert rel.max() < 0.03
    assert r["measured_comparison"]["rms_relative"] is not None
    assert r["validity"]["valid"] and (out / "b" / "force_displacement.png").stat().st_size > 0
    assert cli.main(["fit", "--data", str(out / "nope.csv"), "--width-m", "0.15",
                     "--length-m", "0.45", "--quiet"]) == 5


@pytest.mark.slow
def test_fe_inverse_fit_recovers_a_known_law():
    """Synthetic data: the FE force of a known law at the benchmark's displacements; the FE
    inverse fit (started from the energy fit of the same data) recovers the force within 1 %
    (RMS relative) in under 5 min."""
    d, _ = data.read_curve(CSV)
    d = d[(d >= 5) & (d <= 100)]
    knots = fitting.knot_angles_deg(50.0)
    true = fitting.make_law(knots, 3.0 + 4.0 * np.tan(np.radians(knots)) ** 2 * 20)
    F = inverse.fe_force(true, d, 0.15, 0.45)
    en = fitting.fit_energy(d, F, 0.15, 0.45)
    fit = inverse.fit_fe(d, F, 0.15, 0.45, start=en)
    rms_fe = fitting.rms_relative(fit["model_N"], F)
    rms_en = fitting.rms_relative(inverse.fe_force(en["law"], d, 0.15, 0.45), F)
    print(f"synthetic: FE fit RMS {rms_fe:.5f} ({fit['wall_time_s']:.0f} s, {fit['fe_runs']} "
          f"runs); the energy fit's law in the FE: RMS {rms_en:.5f}")
    assert rms_fe < 0.01 and fit["wall_time_s"] < 300
