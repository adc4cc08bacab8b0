"""The CLI chain end to end (scene -> results.json, PNG, XDMF), on 1 and 2 ranks, and its errors."""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from mpi4py import MPI

from fabric_dolfinx import cli, params

ROOT = Path(__file__).resolve().parent.parent


def _run_cli(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "fabric_dolfinx", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=300)


@pytest.mark.serial
def test_unknown_scene_lists_known_scenes_and_exits_2():
    r = _run_cli("run", "nosuchscene")
    assert r.returncode == 2
    assert "unknown scene 'nosuchscene'" in r.stderr and "uniaxial-stretch" in r.stderr


@pytest.mark.serial
def test_list_and_scene_help():
    r = _run_cli("list")
    assert r.returncode == 0 and "uniaxial-stretch" in r.stdout
    r = _run_cli("run", "uniaxial-stretch", "--help")
    assert r.returncode == 0 and "--stretch" in r.stdout and "--out" in r.stdout


@pytest.mark.serial
def test_bad_scene_option_value_is_a_clear_error_with_its_own_exit_code(tmp_path):
    """A value out of range (exit 5) names the option, its range and the value; an unknown
    option is a usage error (exit 2); nothing is written in either case."""
    r = _run_cli("run", "uniaxial-stretch", "--out", str(tmp_path / "a"), "--stretch", "0.5")
    assert r.returncode == cli.EXIT_INVALID_VALUE == 5
    assert "--stretch: stretch must be a finite number in (1, 1.5], got 0.5" in r.stderr
    r = _run_cli("run", "uniaxial-stretch", "--out", str(tmp_path / "b"), "--n", "2.5")
    assert r.returncode == 5 and "n must be an integer in [1, 2000], got '2.5'" in r.stderr
    r = _run_cli("run", "uniaxial-stretch", "--out", str(tmp_path / "c"), "--cell", "hexagon")
    assert r.returncode == 5 and "cell must be one of ('quadrilateral', 'triangle')" in r.stderr
    r = _run_cli("run", "uniaxial-stretch", "--out", str(tmp_path / "d"), "--no-such-option", "1")
    assert r.returncode == cli.EXIT_USAGE == 2
    assert not any((tmp_path / k).exists() for k in "abcd")


@pytest.mark.parametrize("form,cell,embed", [("total", "quadrilateral", "plane"),
                                             ("incremental", "triangle", "plane"),
                                             ("total", "triangle", "surface")])
def test_uniaxial_stretch_scene_matches_closed_form(outdir, form, cell, embed):
    """2D sheet and the same sheet as a surface mesh in 3D (the law's surface form)."""
    out = Path(outdir) / f"{form}-{cell}-{embed}"
    rc = cli.main(["run", "uniaxial-stretch", "--out", str(out), "--quiet", "--form", form,
                   "--cell", cell, "--n", "4", "--stretch", "1.05", "--embed", embed])
    assert rc == 0
    MPI.COMM_WORLD.barrier()
    res = json.loads((out / "results.json").read_text())
    p = params.table1_shear()
    # Independent closed form: F = diag(λ, 1); warp force Ẽa·ln λ per yarn, spacing |b̃0|;
    # printed resin P = F·S, S = 2c(E_M/3)·E, E_xx = (λ² − 1)/2.
    lam, L = 1.05, 0.2
    expect = L * (p.warp_rigidity_N * math.log(lam) / 0.0064
                  + p.thickness_m * p.resin_modulus_Pa / 3 * lam * (lam ** 2 - 1))
    assert res["final"]["edge_force_N"] == pytest.approx(expect, rel=1e-10)
    assert res["config"]["gdim"] == (3 if embed == "surface" else 2)
    assert res["mpi_ranks"] == MPI.COMM_WORLD.size
    assert res["versions"]["dolfinx"]
    for f in ("results.json", "force_stretch.png", "fields.xdmf", "fields.h5"):
        assert (out / f).exists(), f


def test_uniaxial_stretch_explicit_dynamic_relaxation(outdir):
    """The explicit solver (damped central differences) under the closed-form edge force relaxes
    to the closed-form stretch; the implicit scene's quadrilaterals are refused before any work."""
    out = Path(outdir) / "explicit"
    rc = cli.main(["run", "uniaxial-stretch", "--out", str(out), "--quiet", "--solver", "explicit",
                   "--cell", "triangle", "--n", "4", "--stretch", "1.05"])
    assert rc == 0
    MPI.COMM_WORLD.barrier()
    res = json.loads((out / "results.json").read_text())
    assert res["final"]["stretch"] == pytest.approx(1.05, rel=1e-10)
    assert res["final"]["relative_error"] < 1e-10 and res["steps_total"] > 100
    assert (out / "fields.xdmf").exists()
    assert cli.main(["run", "uniaxial-stretch", "--out", str(out), "--solver", "explicit"]) == 5


@pytest.mark.parametrize("form", ["incremental", "single-frame"])
def test_uniaxial_stretch_explicit_with_stored_state(outdir, form):
    """The stored-state forms under the explicit solver, committed every step: log increments
    reach the closed-form stretch to round-off; the single-frame port's linear increments sum
    to ln λ to first order in the step (2e-4 measured). Without the per-step commit the
    single-frame stress would be one linear increment from the reference, Ẽ·(λ − 1) instead of
    Ẽ·ln λ: 2.4 % off."""
    out = Path(outdir) / f"explicit-{form}"
    rc = cli.main(["run", "uniaxial-stretch", "--out", str(out), "--quiet", "--solver", "explicit",
                   "--cell", "triangle", "--n", "4", "--stretch", "1.05", "--form", form])
    assert rc == 0
    MPI.COMM_WORLD.barrier()
    err = json.loads((out / "results.json").read_text())["final"]["relative_error"]
    if form == "incremental":
        assert err < 1e-10
    else:
        assert 1e-6 < err < 1e-3


@pytest.mark.serial
def test_add_the_law_to_an_existing_model_in_few_lines(tmp_path):
    demo = ROOT / "demos" / "add_to_your_model.py"
    added = [l for l in demo.read_text().splitlines() if l.rstrip().endswith("# + fabric")]
    assert 1 <= len(added) <= 10
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, str(demo), "--quick", "--out", str(tmp_path)],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    res = json.loads((tmp_path / "results.json").read_text())
    # homogeneous stretch: the warp log strain is ln λ at every point
    assert res["warp_strain_min"] == pytest.approx(math.log(1.02), rel=1e-9)
    assert res["warp_strain_max"] == pytest.approx(math.log(1.02), rel=1e-9)


@pytest.mark.serial
def test_a_non_editable_install_runs_a_scene_from_another_folder(tmp_path):
    """``pip install --no-deps --no-build-isolation .`` into a fresh venv (with the system's
    dolfinx), then the command line from a folder outside the checkout: the specimen meshes are
    package modules, so the scene builds its mesh and writes its results."""
    venv = tmp_path / "venv"
    subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(venv)],
                   check=True, timeout=120)
    r = subprocess.run([str(venv / "bin" / "pip"), "install", "-q", "--no-deps",
                        "--no-build-isolation", "--no-index", str(ROOT)], capture_output=True,
                       text=True, timeout=300, cwd=tmp_path,
                       env=dict(os.environ, PIP_NO_INPUT="1", TMPDIR=str(tmp_path)))
    assert r.returncode == 0, r.stderr[-2000:]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    work = tmp_path / "elsewhere"
    work.mkdir()
    r = subprocess.run([str(venv / "bin" / "fabric-dolfinx"), "run", "simple-shear", "--out", "out",
                        "--quiet", "--no-compare"], capture_output=True, text=True, timeout=300,
                       cwd=work, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    res = json.loads((work / "out" / "results.json").read_text())
    where = subprocess.run([str(venv / "bin" / "python"), "-c",
                            "import fabric_dolfinx; print(fabric_dolfinx.__file__)"],
                           capture_output=True, text=True, cwd=work, env=env).stdout
    assert str(venv) in where and str(ROOT) not in where          # the installed copy ran
    last = res["runs"][0]["steps"][-1]
    assert abs(last["centre_yarn_angle_deg"] - last["trellis_angle_deg"]) < 0.5
