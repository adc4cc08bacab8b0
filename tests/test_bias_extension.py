"""Bias extension of the dry preform (paper Section 3, case 3): the case package
fabric_dolfinx/cases/bias_extension/.

References, all computed here: the pin-jointed centre angle θ = 2·acos((D + d)/(√2·D)),
D = H − W (a closed form); the jamming angle asin(5.33/6.40) of Table 1's geometry; the full
model for the quarter model; a serial run for the 2-rank run. Each test names its configuration
(mesh kind and element size h, element, integration, law). The default suite uses the default
mesh (aligned, h = 12.8 mm, 1152 P1 triangles, 1 point: the cheapest configuration meeting the
scene's goal in the study; until then 6.4 mm, 3872 triangles) where it is cheap; the finer meshes
and the other discretisations are behind ``-m slow``.
"""
import json
import math

import numpy as np
import pytest
from mpi4py import MPI

from fabric_dolfinx import cli, params
from fabric_dolfinx.cases import bias_extension as bx
from fabric_dolfinx.solvers import SolverFailure

W, H = 0.2032, 0.4064
D = H - W
THETA_J = math.degrees(math.asin(5.33 / 6.40))        # Table 1: yarns touch when s·sin θ = w


def pin_jointed(e):
    """Centre angle of the pin-jointed net [deg], written out here."""
    c = (D + e * H) / (math.sqrt(2.0) * D)
    return math.degrees(2.0 * math.acos(c)) if c <= 1.0 else float("nan")


def run(comm=MPI.COMM_WORLD, **kw):
    case = bx.BiasExtension(bx.BiasConfig(**kw), comm)
    case.solve()
    return case


# --------------------------------------------------------------------------- closed forms
def test_pin_jointed_reference():
    assert bx.kinematic_angle_deg(0.0) == pytest.approx(90.0, abs=1e-12)
    for e in (0.05, 0.12, 0.15, 0.2):
        assert bx.kinematic_angle_deg(e) == pytest.approx(pin_jointed(e), abs=1e-12)
        assert bx.kinematic_elongation(pin_jointed(e)) == pytest.approx(e, abs=1e-12)
    lim = (math.sqrt(2.0) - 1.0) * D / H                 # 20.7 % for H = 2W
    assert bx.kinematic_limit() == pytest.approx(lim, rel=1e-14)
    assert lim == pytest.approx(0.2071, abs=1e-4)
    assert bx.kinematic_angle_deg(lim) == pytest.approx(0.0, abs=1e-5)
    assert np.isnan(bx.kinematic_angle_deg(0.25))
    assert params.TABLE1_JAMMING_ANGLE_DEG == pytest.approx(THETA_J, abs=1e-12)
    assert bx.BiasConfig().fabric().shear_yarn.jamming_angle_deg == pytest.approx(THETA_J)


@pytest.mark.parametrize("kw, word", [
    ({"length_m": 0.1}, "length_m"), ({"elongation": 0.0}, "elongation"),
    ({"elongation": 0.6}, "elongation"), ({"mesh_kind": "hex"}, "mesh_kind"),
    ({"quarter": "yes"}, "quarter"), ({"degree": 3}, "degree"),
    ({"quadrature_degree": 0}, "quadrature_degree"), ({"form": "orthotropic"}, "form"),
    ({"shear_regularisation_N_per_m": -1.0}, "shear_regularisation_N_per_m"),
    ({"after_N": 0.0}, "after_N"),
    ({"jamming_angle_deg": 95.0}, "jamming_angle_deg"), ({"stops": (0.2, 0.1)}, "stops"),
    ({"stops": (0.3,), "elongation": 0.25}, "stops"), ({"predictor": 3}, "predictor"),
    ({"h_m": float("nan")}, "h_m"), ({"centre_radius_m": 0.2}, "centre_radius_m"),
    ({"embed": "volume"}, "embed"), ({"mesh_angle_deg": 5.0}, "mesh_angle_deg"),
    ({"mesh_angle_deg": 30.0, "mesh_kind": "axis-quad"}, "mesh_angle_deg"),
    ({"linear_solver": "cholesky"}, "linear_solver"),
    ({"jamming_transition_deg": -1.0}, "jamming_transition_deg"),
    ({"jamming_transition_deg": 60.0}, "jamming_transition_deg"),
])
def test_bad_configuration(monkeypatch, kw, word):
    import gmsh
    started = []
    monkeypatch.setattr(gmsh, "initialize", lambda *a, **k: started.append(1))
    with pytest.raises(ValueError, match=word):
        bx.BiasExtension(bx.BiasConfig(**kw))
    assert not started                                   # rejected before any work


# ------------------------------------------------------------------ runs shared by the tests
@pytest.fixture(scope="module")
def no_jamming():
    """aligned h = 12.8 mm (the default mesh: the cheapest meeting the goal in the study), P1, 1 point, constant Ẽb = 15 N, to 20 %."""
    return run(jamming=False, elongation=0.20, stops=(0.05, 0.10, 0.12, 0.15, 0.20))


@pytest.fixture(scope="module")
def jamming():
    """The default run: aligned h = 12.8 mm, P1, 1 point, jamming 15 N -> 2e4 N, to 25 %."""
    return run()


# ------------------------------------------------------------------ kinematics before jamming
def test_kinematics_before_jamming(no_jamming):
    """aligned h = 12.8 mm, P1, 1 point, constant Ẽb = 15 N: the pin-jointed centre angle."""
    rows = no_jamming.rows
    for r in rows:
        e, th = r["elongation"], r["centre_angle_deg"]
        if e <= 0.12 + 1e-12:
            assert abs(th - pin_jointed(e)) <= 0.5, (e, th)
        if e <= 0.15 + 1e-12:
            assert abs(th - pin_jointed(e)) <= 1.0, (e, th)
            assert r["max_yarn_strain"] < 2e-3          # the yarns are all but inextensible
    assert sum(r["elongation"] <= 0.12 + 1e-12 for r in rows) >= 4
    r20 = no_jamming.row_at(0.20)
    assert abs(r20["zone1_mean_angle_deg"] - 90.0) <= 1.0          # grips (zone I) at 20 %
    assert r20["zone1_max_deviation_deg"] <= 1.0                   # ... two cells inside it
    assert no_jamming.cfg.mesh_kind == "aligned" and no_jamming.cfg.h_m == 0.0128


# ------------------------------------------------------------------------------ jamming
def test_jamming_follows_then_levels_off(jamming):
    """aligned h = 12.8 mm, P1, 1 point, jamming law: follows the pin-jointed curve until θ_j,
    then levels off (slope after 15 % below a third of the pin-jointed slope at θ_j); reaches
    25 % without diverging; past the kinematic limit the yarns must stretch (no slip)."""
    rows = jamming.rows
    assert rows[-1]["elongation"] == pytest.approx(0.25, abs=1e-12)
    e_j = math.sqrt(2.0) * D * math.cos(math.radians(THETA_J) / 2.0) / H - D / H  # 12.3 %
    for r in rows:
        if r["elongation"] <= 0.12 + 1e-12:
            assert abs(r["centre_angle_deg"] - pin_jointed(r["elongation"])) <= 0.5
            assert r["jammed_fraction"] == 0.0
    de = 1e-6
    slope_kin = (pin_jointed(e_j + de) - pin_jointed(e_j - de)) / (2 * de)       # deg per 1
    r15, r25 = jamming.row_at(0.15), jamming.row_at(0.25)
    slope_fe = (r25["centre_angle_deg"] - r15["centre_angle_deg"]) / 0.10
    assert slope_kin < 0 and slope_fe < 0
    assert abs(slope_fe) < abs(slope_kin) / 3
    assert r15["centre_angle_deg"] > pin_jointed(0.15) + 5.0
    assert r15["jammed_fraction"] > 0.0
    # the centre is jammed: its ε⊥ is past ε_j = ln sin θ_j
    assert r25["centre_strains"][2] < math.log(math.sin(math.radians(THETA_J)))
    # no slip: past the kinematic limit the elongation needs yarn strain
    assert r25["max_yarn_strain"] > 0.01 and r25["max_yarn_strain"] > jamming.row_at(0.20)[
        "max_yarn_strain"] > jamming.row_at(0.12)["max_yarn_strain"]
    for s in (0.20, 0.25):                                  # the numbers the docs report
        r = jamming.row_at(s)
        assert 0.0 < r["zone1_mean_angle_deg"] <= 90.0 and math.isfinite(r["max_yarn_strain"])


def test_smooth_jamming_switch_changes_the_answer_little(jamming):
    """aligned h = 12.8 mm, P1, 1 point, jamming law blended over 0.25° (tanh about θ_j, the
    remedy for fine meshes, which crawl past 18.8 % with the sharp switch: docs/bias_extension.md):
    at every stop the centre angle is within 0.01° of the sharp law's (measured: 5e-4°)."""
    smooth = run(jamming_transition_deg=0.25)
    for e in (0.05, 0.10, 0.12, 0.15, 0.20, 0.25):
        d = smooth.row_at(e)["centre_angle_deg"] - jamming.row_at(e)["centre_angle_deg"]
        assert abs(d) < 0.01, (e, d)
    assert smooth.cfg.fabric().shear_yarn.transition_deg == 0.25


def test_cli_jamming_transition_flags():
    import argparse
    p = argparse.ArgumentParser()
    bx.BiasConfig.add_arguments(p)
    cfg = bx.BiasConfig.from_args(p.parse_args(["--jamming-transition-deg", "0.5"]))
    assert cfg.validate().fabric().shear_yarn.transition_deg == 0.5
    sy0 = bx.BiasConfig.from_args(p.parse_args([])).fabric().shear_yarn
    assert sy0.transition_deg == 0.0                    # the sharp switch by default


def test_jamming_centre_angle_at_25_percent_as_the_model_gives_it(jamming):
    """aligned h = 12.8 mm, P1, 1 point, jamming law, 25 %: the centre angle the model gives,
    45.5° (the model's own measured value, not the paper's), within 0.5°; the run is flagged
    past the pin-jointed kinematic limit (no inter-yarn slip)."""
    r = jamming.row_at(0.25)
    assert r["centre_angle_deg"] == pytest.approx(45.5, abs=0.5)
    v = bx.measures.validity(jamming.rows, jamming.cfg)
    assert not v["valid"] and v["past_kinematic_limit_from_elongation"] > 0.2071


def test_zones_at_25_percent(jamming):
    """aligned h = 12.8 mm, jamming, 25 %: the three zones by reference position have the
    pin-jointed net's areas and are ordered I (grips) > II > III (centre) in mean angle."""
    case = jamming
    case.update_fields()
    centre = case.centre_angle_deg()
    data = case.cell_data()
    if case.comm.rank == 0:
        st = case.zone_statistics(data, centre)
        pos = st["by_position"]
        assert pos["I"]["area_m2"] == pytest.approx(W * W / 2, rel=1e-9)
        assert pos["III"]["area_m2"] == pytest.approx(D * D / 2, rel=1e-9)
        assert pos["II"]["area_m2"] == pytest.approx(W * H - W * W / 2 - D * D / 2, rel=1e-9)
        assert pos["I"]["mean_angle_deg"] > pos["II"]["mean_angle_deg"] > \
            pos["III"]["mean_angle_deg"]
        ang = st["by_angle"]
        assert sum(ang[z]["area_fraction"] for z in ("I", "II", "III")) == pytest.approx(1.0)


# ------------------------------------------------------------------------ approximations
def test_quarter_model_matches_full(jamming):
    """aligned h = 12.8 mm, jamming: quarter model (symmetry planes, an approximation: they swap
    warp and weft) against the full model, at 12, 15, 20, 25 %."""
    q = run(quarter=True)
    for s in (0.12, 0.15, 0.20, 0.25):
        rq, rf = q.row_at(s), jamming.row_at(s)
        assert abs(rq["centre_angle_deg"] - rf["centre_angle_deg"]) < 0.5, s
        assert rq["clamp_force_N"] == pytest.approx(rf["clamp_force_N"], rel=0.03), s


def test_surface_embedding_equals_plane(no_jamming):
    """aligned h = 12.8 mm, constant Ẽb = 15 N, to 15 %: the specimen as a surface in 3D
    (gdim 3, u_z held) follows the pin-jointed curve and equals the 2D run (1 and 2 ranks)."""
    surf = run(embed="surface", jamming=False, elongation=0.15, stops=(0.05, 0.10, 0.12, 0.15))
    assert surf.mesh.geometry.dim == 3 and surf.config_dict()["gdim"] == 3
    for s in (0.05, 0.10, 0.12, 0.15):
        a, b = surf.row_at(s), no_jamming.row_at(s)
        assert abs(a["centre_angle_deg"] - pin_jointed(s)) <= (0.5 if s <= 0.12 else 1.0), s
        assert abs(a["centre_angle_deg"] - b["centre_angle_deg"]) < 1e-8, s
        assert a["clamp_force_N"] == pytest.approx(b["clamp_force_N"], rel=1e-8), s
    assert np.abs(surf.u.x.array.reshape(-1, 3)[:, 2]).max(initial=0.0) == 0.0


def test_mesh_rotated_against_the_yarns():
    """mesh_angle_deg = 30: the aligned kind's lattice at ±30° to the pull, the yarns still at
    ±45° (for the study: a mesh rotated against the yarns)."""
    case = bx.BiasExtension(bx.BiasConfig(h_m=0.0064, mesh_angle_deg=30.0))
    assert case.sm.info["mesh_yarn_angle_deg"] == pytest.approx(30.0, abs=0.05)
    assert math.degrees(math.atan2(case.warp0[0], case.warp0[1])) == pytest.approx(45.0, abs=1e-12)
    assert case.config_dict()["mesh_angle_deg"] == 30.0


def test_ldlt_default_gives_the_lu_answer(jamming):
    """aligned h = 12.8 mm, P1, 1 point, jamming law, to 15 %: the default linear solver is MUMPS
    LDLᵀ (symmetric tangent of the total form); LU gives the same steps, iterations and answers."""
    assert jamming.problem.linear_solver == "preonly/cholesky (mumps)"
    lu = run(linear_solver="lu", elongation=0.15, stops=(0.05, 0.10, 0.12, 0.15))
    assert lu.problem.linear_solver == "preonly/lu (mumps)"
    rows = [r for r in jamming.rows if r["elongation"] <= 0.15 + 1e-12]
    assert [r["iterations"] for r in rows] == [r["iterations"] for r in lu.rows]
    for a, b in zip(rows, lu.rows):
        assert a["centre_angle_deg"] == pytest.approx(b["centre_angle_deg"], abs=1e-9)
        assert a["clamp_force_N"] == pytest.approx(b["clamp_force_N"], rel=1e-7, abs=1e-9)


def test_single_frame_form_stalls_with_a_clear_failure():
    """aligned h = 12.8 mm, P1, 1 point, jamming off, single-frame form (a plain VUMAT port): it
    creeps to ~2 % elongation and no further; the load stepper's stall test ends the run with a
    SolverFailure that says so, and the state is the last converged one (its rows end there)."""
    case = bx.BiasExtension(bx.BiasConfig(jamming=False, elongation=0.15, form="single-frame",
                                          stops=(0.05, 0.10, 0.12, 0.15)))
    with pytest.raises(SolverFailure) as info:
        case.solve()
    exc = info.value
    assert "a stall" in str(exc) and "stall_cutbacks=25" in str(exc), str(exc)
    assert 0.005 < exc.last_good_t < 0.05                  # measured: 2.06 %
    assert case.rows and case.rows[-1]["elongation"] == pytest.approx(exc.last_good_t, rel=1e-12)
    last = case.rows[-1]
    print(f"single-frame: stalled after {exc.last_good_t:.4%}, centre angle "
          f"{last['centre_angle_deg']:.3f}° (pin-jointed {pin_jointed(exc.last_good_t):.3f}°)")


def test_shear_regularisation_effect(jamming):
    """aligned h = 12.8 mm, jamming: G_reg = 0.1 N/m against the default 1 N/m moves the centre
    angle by < 0.1° (the bound required of G_reg); the effect is linear in G_reg, so this
    bounds G_reg's own."""
    small = run(shear_regularisation_N_per_m=0.1)
    for s in bx.DEFAULT_STOPS:
        diff = abs(small.row_at(s)["centre_angle_deg"] - jamming.row_at(s)["centre_angle_deg"])
        assert diff / 0.9 < 0.1, s                   # effect of G_reg = 1 N/m ≈ diff / 0.9


def test_two_ranks_equal_one_rank(comm):
    """aligned h = 12.8 mm, jamming, to 25 %: the distributed run against a serial copy."""
    if comm.size == 1:
        pytest.skip("needs 2 or more MPI ranks")
    kw = dict(h_m=0.0128)
    par = run(comm, **kw)
    ser = run(MPI.COMM_SELF, **kw)
    for s in bx.DEFAULT_STOPS:
        a, b = par.row_at(s), ser.row_at(s)
        assert abs(a["centre_angle_deg"] - b["centre_angle_deg"]) < 1e-6, s
        assert a["clamp_force_N"] == pytest.approx(b["clamp_force_N"], rel=1e-8), s
        assert a["max_yarn_strain"] == pytest.approx(b["max_yarn_strain"], rel=1e-6), s


def test_scene_cli_outputs(outdir):
    """The CLI scene, aligned h = 12.8 mm, jamming, to 25 %: results.json with the
    configuration, PNGs and XDMF."""
    from pathlib import Path
    out = Path(outdir) / "bias"
    rc = cli.main(["run", "bias-extension", "--out", str(out), "--quiet", "--h-m", "0.0128"])
    assert rc == 0
    MPI.COMM_WORLD.barrier()
    res = json.loads((out / "results.json").read_text())
    cfg = res["config"]
    for key in ("mesh_kind", "h_m", "element", "integration", "form", "num_cells", "params",
                "centre_angle_definition", "boundary_conditions"):
        assert key in cfg
    assert cfg["mesh_kind"] == "aligned" and cfg["form"] == "total"
    assert "1 point(s)" in cfg["integration"] and cfg["element"].startswith("P1")
    assert res["at_stops"]["12%"]["centre_angle_deg"] == pytest.approx(pin_jointed(0.12), abs=0.5)
    assert res["at_stops"]["25%"]["kinematic_angle_deg"] is None       # past the limit
    assert set(res["zones_final"]["by_angle"]) == {"I", "II", "III"}
    assert res["steps"][-1]["elongation"] == pytest.approx(0.25)
    for f in ("centre_angle_force_strain.png", "yarn_angle_zones.png", "fields.xdmf",
              "fields.h5"):
        assert (out / f).stat().st_size > 0
    # an elongation out of range: the invalid-value exit code (5), before any work
    assert cli.main(["run", "bias-extension", "--out", str(out), "--elongation", "0.7"]) == \
        cli.EXIT_INVALID_VALUE == 5


# ------------------------------------------------------------------ slow: full-resolution
@pytest.mark.slow
def test_mesh_independence_at_15_percent():
    """At 15 %: aligned h = 6.4 mm and 3.2 mm (P1, 1 point) and axis-aligned Q2 quads
    h = 6.4 mm with 2×2 Gauss points (reduced for Q2) agree within 1°, without jamming and
    with it."""
    cfgs = [dict(h_m=0.0064), dict(h_m=0.0032),
            dict(mesh_kind="axis-quad", degree=2, quadrature_degree=2, h_m=0.0064)]
    for jam in (False, True):
        th = [run(jamming=jam, elongation=0.15, stops=(0.12, 0.15), **c).row_at(0.15)[
            "centre_angle_deg"] for c in cfgs]
        assert max(th) - min(th) < 1.0, (jam, th)


@pytest.mark.slow
def test_locking_discretisations_are_off():
    """At 15 %, no jamming: axis-aligned Q1 with full (2×2) integration and unstructured P1
    triangles (h = 6.4 mm) lock: their centre angle is more than 5° off the pin-jointed one,
    the aligned meshes' are within 1° (test_kinematics_before_jamming)."""
    e = 0.15
    for c in (dict(mesh_kind="axis-quad", h_m=0.0064), dict(mesh_kind="unstructured", h_m=0.0064)):
        th = run(jamming=False, elongation=e, stops=(e,), **c).row_at(e)["centre_angle_deg"]
        assert abs(th - pin_jointed(e)) > 5.0, (c, th)


@pytest.mark.slow
def test_without_regularisation():
    """aligned h = 6.4 mm, jamming, G_reg = 0 (the singular tangent: the first step needs
    cutbacks) against G_reg = 1 N/m: centre angle within 0.01° at every stop."""
    a, b = run(shear_regularisation_N_per_m=0.0, h_m=0.0064), run(h_m=0.0064)
    for s in bx.DEFAULT_STOPS:
        assert abs(a.row_at(s)["centre_angle_deg"] - b.row_at(s)["centre_angle_deg"]) < 0.01


@pytest.mark.slow
def test_fine_mesh_reaches_25_percent_with_a_blended_switch(jamming):
    """aligned h = 1.25 mm (103 968 cells), P1, 1 point, jamming blended over 0.25°: reaches
    25 % (with the sharp switch this mesh crawls at 18.8 %: docs/bias_extension.md; 7 min
    serially). The centre angle at 25 % lies within 0.5° of the 12.8 mm default's (45.53°),
    as the discretisation study found for all locking-free meshes (0.2–0.4°)."""
    fine = run(h_m=0.00125, jamming_transition_deg=0.25)
    assert fine.rows[-1]["elongation"] == pytest.approx(0.25)
    d = fine.row_at(0.25)["centre_angle_deg"] - jamming.row_at(0.25)["centre_angle_deg"]
    assert abs(d) < 0.5, d
