"""The speed/accuracy study runs from the CLI, resumes, and writes its CSV and charts."""
import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fabric_dolfinx import study
from fabric_dolfinx.cases import registry
from fabric_dolfinx.study import grids

ROOT = Path(__file__).resolve().parent.parent


def test_pareto_front_of_known_points():
    pts = [(1.0, 1.0), (2.0, 0.5), (3.0, 0.7), (0.5, 2.0), (4.0, 0.1)]
    assert sorted(study.pareto(pts)) == [0, 1, 3, 4]


#: the drape's quick grid runs its default drape (about a minute serially): behind the marker
SLOW_QUICK_SCENES = ("hemisphere-drape",)


def _quick_study(tmp_path, scenes):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "fabric_dolfinx", "study", "--out", str(tmp_path),
           "--scenes", ",".join(scenes)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    rows = list(csv.DictReader(open(tmp_path / "study.csv")))
    assert {row["scene"] for row in rows} == set(scenes)
    for s in scenes:
        st = {row["status"] for row in rows if row["scene"] == s}
        assert "ok" in st and st - {"ok"}, (s, st)
        assert (tmp_path / f"{s}_pareto.png").stat().st_size > 0
        assert (tmp_path / f"{s}_stability.png").stat().st_size > 0
    # resuming runs nothing again
    r2 = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert r2.returncode == 0 and "skip (done)" in r2.stdout
    assert len(list(csv.DictReader(open(tmp_path / "study.csv")))) == len(rows)


@pytest.mark.serial
def test_quick_study_has_passing_and_failing_runs_per_scene(tmp_path):
    scenes = [n for n in registry() if n in grids.GRIDS and n not in SLOW_QUICK_SCENES]
    assert scenes
    _quick_study(tmp_path, scenes)


@pytest.mark.serial
@pytest.mark.slow
@pytest.mark.parametrize("scene", SLOW_QUICK_SCENES)
def test_quick_study_of_a_long_scene(tmp_path, scene):
    assert scene in grids.GRIDS and scene in registry()
    _quick_study(tmp_path, [scene])


def test_cli_defaults_are_the_cheapest_configuration_meeting_the_goal():
    """Every scene's CLI default is (within 10 % or 0.5 s of timing noise) the cheapest
    configuration of the committed full sweep (docs/study.csv) that meets the scene's accuracy
    goal."""
    rows = study.read_csv(ROOT / "docs" / "study.csv")
    for name, scene in registry().items():
        if name not in grids.GRIDS:
            continue
        defaults = scene.config.cli_defaults()
        ex = grids.GRIDS[name].never_default        # e.g. the quarter model: never a default
        assert study.cheapest_meeting_goal(rows, name, exclude=ex), name
        assert study.default_matches(rows, name, defaults, exclude=ex) is not None, (
            name, [r["options"] for r in study.cheapest_meeting_goal(rows, name, exclude=ex)])


def test_every_grid_configuration_is_a_valid_config():
    """The sweep checks each configuration through the scene's config before any run."""
    scenes = registry()
    for name, grid in grids.GRIDS.items():
        for level in ("quick", "full"):
            study.check_grid(scenes[name], grid, level)
    bad = grids.Grid(goal=1.0, error="", quick=[{"n": 0}], full=[], metric=None)
    with pytest.raises(ValueError, match="n must be an integer"):
        study.check_grid(scenes["uniaxial-stretch"], bad, "quick")


def test_bad_study_options_are_refused(capsys):
    """A bad rank count or time limit: the invalid-value exit code and a message, no traceback."""
    from fabric_dolfinx import cli
    for args, word in ((["--timeout-s", "-1"], "timeout_s"), (["--ranks", "0"], "ranks")):
        assert cli.main(["study", "--out", "never", *args]) == 5
        err = capsys.readouterr().err
        assert word in err and "Traceback" not in err
    assert not Path("never").exists()
