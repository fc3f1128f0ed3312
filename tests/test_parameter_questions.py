"""Issue 32 section 3, the items of the parameter module (issue 31): one parameter named twice in
one question, settings as sweep keys, and a sweep whose path leaves the scene's domain."""
import subprocess
import sys

import pytest

from birod_ocp.errors import SceneError
from birod_ocp.scene.loader import load_scene_text
from birod_ocp.sweep import run_sweep
from birod_ocp.templates import template_text


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "birod_ocp.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


@pytest.fixture
def line_file(tmp_path):
    path = tmp_path / "l.yaml"
    path.write_text(template_text("line", "strip"))
    return path


def test_one_parameter_named_twice_in_an_atlas_is_exit_2(line_file, tmp_path):
    r = _cli("atlas", line_file, "--grid", "t=0:1:2", "--grid", "growth.time=5:6:2", "--out", tmp_path / "a",
             cwd=tmp_path)
    assert r.returncode == 2 and "name the same parameter 't'" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "a").exists() or not any((tmp_path / "a").iterdir())


def test_one_parameter_named_twice_in_a_design_is_refused():
    from birod_ocp.design import design

    text = template_text("line", "strip") + """
design:
  variables:
    t: {lower: 0.0, upper: 2.0, start: 1.0}
    growth.time: {lower: 0.0, upper: 2.0, start: 1.0}
  objective: [{term: at, quantity: current_length, target: 1.02}]
"""
    with pytest.raises(SceneError, match="name the same parameter 't'"):
        design(load_scene_text(text)[0])


@pytest.mark.parametrize("key", ["solve.intervals", "solve.degree", "solve.tolerance", "outputs.samples"])
def test_settings_are_refused_as_sweep_keys(line_file, tmp_path, key):
    r = _cli("sweep", line_file, "--over", key, "--from", "10", "--to", "20", "--steps", "2", "--out",
             tmp_path / "s", cwd=tmp_path)
    assert r.returncode == 2 and "a setting of the solve, not physics" in r.stderr and "Traceback" not in r.stderr


def test_a_sweep_stops_at_the_edge_of_the_scenes_domain():
    """gamma+ = (1 - t)^2 swept over t from 0 to 2: the scene is valid at both ends but not at t = 1,
    where the plus rod's reference length vanishes; the sweep used to crawl towards t = 1 for 135
    steps reported as success (L down to 3e-9). It now stops where gamma+ has fallen to 1e-6 of its
    start, i.e. |1 - t| <= 1e-3, naming the key."""
    scene = load_scene_text(template_text("line", "strip"))[0].with_overrides(
        ['growth.plus={stretch: "(1 - t)^2"}', "growth.time=0"])
    out = run_sweep(scene, over="growth.time", start=0.0, stop=2.0)
    assert out.status == "domain_edge", out.message
    assert "growth.plus.stretch" in out.message
    lam = out.steps[-1].parameter
    assert 1 - 1e-3 - 1e-9 <= lam < 1.0  # (1 - lam)^2 <= 1e-6: the threshold DOMAIN_EDGE
