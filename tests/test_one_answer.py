"""One answer whatever the path (issue 31): a value reached by re-solving one built NLP (cold at
the new value, or warm from the scene's), by a sweep, an atlas or a design gives the same result
as a cold build of the scene with that value written in -- in every array of solution.npz and
every summary number -- and the same success. Cases 1-4 of the issue are kept as tests.

Tolerance (PATH_RTOL = 1e-9): both sides are converged to solve.tolerance = 1e-10..1e-11 in
dimensionless residuals; the solutions' difference is the residual times the conditioning of
the small collocation systems (~10), i.e. ~1e-10 relative, so 1e-9 has a factor 10 of margin
while a nominal-value physics constant (the old mid-rod beta) differed by 1e-3 to 4e-2.
"""
import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from birod_ocp import Problem
from birod_ocp.errors import SceneError
from birod_ocp.scene.loader import load_scene_text
from birod_ocp.scene.parameters import get_value, promotable
from birod_ocp.sweep.records import flatten
from birod_ocp.templates import template_text

PATH_RTOL = 1e-9

STRIPS = """
name: case1
model: planar
rods:
  minus: {length: 1.0, section: {shape: rectangle, width: 1.0, thickness: 0.2}, material: {youngs_modulus: 1.0}}
  plus: {length: 1.0, section: {shape: rectangle, width: 1.0, thickness: 0.2}, material: {youngs_modulus: 1.0}}
attachment: {distance: 0.2, gluing: proportional, centreline: diagonal}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 16, tolerance: 1.0e-11}
"""
DESIGN = """
design:
  variables:
    growth.plus.stretch: {profile: constant, segments: 2, lower: 0.7, upper: 1.4, start: 1.0}
  objective:
    - {term: profile, quantity: uhat2, target: "-0.3 + 0.6*step(s0 - 0.5)"}
"""
BIMETAL = """
name: case2
model: planar
rods:
  minus: {length: 1.0, section: {shape: rectangle, width: 1.0, thickness: 0.3}, material: {youngs_modulus: 2.0}}
  plus: {length: 1.0, section: {shape: rectangle, width: 1.0, thickness: 0.5}, material: {youngs_modulus: 1.0}}
attachment: {distance: 0.4, centreline: diagonal}
growth:
  time: 1.0
  minus: {stretch: "1 + 1.0e-3*t"}
  plus: {stretch: "1 + 3.0e-3*t*(1 + s0)"}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-11}
"""
NONPROP = """
name: nonproportional
model: planar
rods:
  minus: {length: 1.0, stiffness: {stretch: 50.0, bend: 0.02}}
  plus: {length: 1.1, stiffness: {stretch: "40.0*(1 + 0.3*s0)", bend: 0.03}}
attachment: {distance: 0.1, gluing: "1.1*s0 - 0.05*s0*(1 - s0)", centreline: diagonal}
growth: {time: 1.0, plus: {stretch: "1 + 0.02*t*s0"}}
boundary: {start: clamped, end: {force: [0.0, -0.01]}}
solve: {degree: 3, intervals: 16, tolerance: 1.0e-11}
"""


def _close(a, b, what):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape, what
    scale = max(1.0, float(np.max(np.abs(b)))) if b.size else 1.0
    err = float(np.max(np.abs(a - b))) if b.size else 0.0
    assert err <= PATH_RTOL * scale, f"{what}: {err:.3g} (scale {scale:.3g})"


def _numbers(summary) -> dict:
    return {k: v for k, v in flatten(summary).items() if isinstance(v, (int, float)) and not isinstance(v, bool)
            and math.isfinite(v) and not k.startswith("stability")}


def assert_same_answer(prob_a, res_a, prob_b, res_b, what=""):
    """Every sampled array (solution.npz) and every summary number of two results agree."""
    assert res_a.success == res_b.success, (what, res_a.status, res_b.status)
    sa, sb = prob_a.samples(res_a, 101), prob_b.samples(res_b, 101)
    assert set(sa) == set(sb)
    for k in sb:
        _close(sa[k], sb[k], f"{what} solution.npz[{k}]")
    na, nb = _numbers(res_a.summary), _numbers(res_b.summary)
    assert set(na) == set(nb), (what, set(na) ^ set(nb))
    for k in nb:
        _close(na[k], nb[k], f"{what} summary {k}")


def _keys(scene):
    """Every promotable numeric key path present in the scene (its raw document's number leaves)."""
    out = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{path}.{k}" if path else k)
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{path}[{i}]")
        elif isinstance(node, (int, float)) and not isinstance(node, bool) and not path.startswith("parameters"):
            if promotable(path, scene) is None:
                out.append(path)

    walk(scene.raw, "")
    return out


GIVEN_BETA = STRIPS.replace("centreline: diagonal", "centreline: 0.3").replace(
    "end: free", "end: {force: [0.0, -0.02]}") + "growth: {plus: {stretch: 1.05}}\n"
SYMBOLS = """
name: symbols
model: planar
parameters: {dT: 50.0, kp: 1.0, ell: 0.1}
rods:
  minus: {length: 1.0, stiffness: {stretch: 10.0, bend: 0.01}}
  plus: {length: 1.0, stiffness: {stretch: "20.0*kp", bend: "0.03*kp*(1 + ell*s0)"}}
attachment: {distance: 0.1, centreline: diagonal}
growth: {minus: {stretch: "1 + 1.2e-4*dT"}, plus: {stretch: "1 + 1.9e-4*dT*(1 + ell*s0)"}}
boundary: {start: clamped, end: {force: [0.0, -0.005]}}
solve: {degree: 3, intervals: 16, tolerance: 1.0e-11}
"""
SCENES = {"symbols": SYMBOLS, "strips-diagonal": STRIPS + "growth: {plus: {stretch: 1.05}}\n",
          "bimetal-nonuniform": BIMETAL, "nonproportional": NONPROP, "strips-given-beta": GIVEN_BETA,
          "planar-template": template_text("planar", "bimetal"), "line-template": template_text("line", "strip"),
          "spatial-cantilever": template_text("spatial", "cantilever")}


def _scene(text):
    return load_scene_text(text)[0]


@pytest.mark.parametrize("name", sorted(SCENES))
def test_every_promotable_key_resolves_as_a_cold_build(name):
    """Item 2: every promotable key of the scene and the growth time: one NLP built at the scene's
    values, re-solved at v cold and warm, equals a cold build of the scene with v written in."""
    scene = _scene(SCENES[name])
    keys = _keys(scene) + sorted(scene.data["parameters"]["symbols"]) + (
        ["t"] if "t" in Problem(scene).parameter_names else [])
    assert keys
    checked = 0
    for key in keys:
        v0 = float(scene.data["growth"]["time"]) if key == "t" else float(scene.parameters[key]) \
            if key in scene.parameters else float(get_value(scene.raw, key))
        v1 = v0 * 1.05 if v0 else 0.01
        try:
            cold_scene = scene.with_values({key: v1})
        except SceneError:
            continue  # the moved value leaves the format's domain
        prob = Problem(scene, parameters=[key] if key != "t" and key not in scene.parameters else ())
        ref_prob = Problem(cold_scene)
        ref = ref_prob.solve()
        if not ref.success:
            continue
        cold = prob.solve(p={key: v1})
        assert_same_answer(prob, cold, ref_prob, ref, f"{name} {key} cold")
        warm = prob.solve(p={key: v1}, guess=prob.solve())
        assert_same_answer(prob, warm, ref_prob, ref, f"{name} {key} warm")
        checked += 1
    assert checked >= max(1, len(keys) // 2), (checked, keys)


def test_case2_sweep_equals_a_cold_solve_at_its_end():
    """Case 2: the bimetal with non-uniform growth swept over t to 100 ends where a cold solve at
    t = 100 is (the diagonal beta follows t inside the NLP)."""
    from birod_ocp.sweep import run_sweep

    scene = _scene(BIMETAL)
    out = run_sweep(scene, over="growth.time", start=1.0, stop=100.0, steps=5)
    assert out.status == "success"
    last = out.steps[-1]
    ref_prob = Problem(scene.with_values({"t": 100.0}))
    ref = ref_prob.solve()
    assert_same_answer(last.problem, last.result, ref_prob, ref, "sweep end")
    # the numbers: the cold solve's uhat2(0) (the sweep gave -0.31498 before)
    assert abs(ref_prob.samples(ref, 3)["uhat2"][0] - last.problem.samples(last.result, 3)["uhat2"][0]) < 1e-9


def test_case3_far_parameter_values_succeed_as_in_solve(tmp_path):
    """Case 3: E+ 5e5 times its scene value as an NLP parameter: the atlas points succeed, as the
    cold solves with the value written in do (the NLP is rescaled at values far from its scales)."""
    scene = load_scene_text(template_text("planar", "bimetal"))[0]
    key = "rods.plus.material.youngs_modulus"
    prob = Problem(scene, parameters=[key])
    for t in (11.11, 22.22):
        for E in (5e10, 7.14e10):
            res = prob.solve(p={"t": t, key: E})
            ref_prob = Problem(scene.with_values({"t": t, key: E}))
            ref = ref_prob.solve()
            assert ref.success and res.success, (t, E, res.status)
            assert_same_answer(prob, res, ref_prob, ref, f"t={t} E={E}")
    r = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "new", "planar"], capture_output=True, text=True)
    (tmp_path / "p.yaml").write_text(r.stdout)
    for chain in ([], ["--no-chain"]):
        out = tmp_path / f"a{len(chain)}"
        r = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "atlas", str(tmp_path / "p.yaml"), "--grid",
                            "growth.time=11.11:22.22:2", "--grid", f"{key}=5e10:7.14e10:2", *chain, "--out", str(out)],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        rows = (out / "atlas.csv").read_text().splitlines()[1:]
        assert len(rows) == 4 and all(",success,true" in row for row in rows), rows


def test_case1_design_is_reproduced_by_its_designed_yaml_and_case4_no_spike(tmp_path):
    """Case 1: the verified design's designed.yaml, solved cold, gives the design's equilibrium
    (every array to 1e-9) and meets the targets -0.3 / +0.3; case 4: the sample at the profile's
    step takes one side (-0.3 at s0 = 0.5, the left segment), never a blend (was -0.50)."""
    scene_file = tmp_path / "strips.yaml"
    scene_file.write_text(STRIPS + DESIGN)
    r = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "design", str(scene_file), "--out",
                        str(tmp_path / "d"), "--no-plots"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    r = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "solve", str(tmp_path / "d" / "designed.yaml"),
                        "--out", str(tmp_path / "s"), "--no-plots"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    d, s = np.load(tmp_path / "d" / "solution.npz"), np.load(tmp_path / "s" / "solution.npz")
    for k in s.files:
        _close(d[k], s[k], f"designed.yaml {k}")
    u, s0 = s["uhat2"], s["s0"]
    left, right = s0 <= 0.5, s0 > 0.5
    assert np.max(np.abs(u[left] + 0.3)) < 1e-6 and np.max(np.abs(u[right] - 0.3)) < 1e-6
    rd = json.loads((tmp_path / "d" / "result.json").read_text())
    rs = json.loads((tmp_path / "s" / "result.json").read_text())
    for k, v in _numbers(rs["summary"]).items():
        _close(_numbers(rd["summary"])[k], v, f"summary {k}")


def test_nonuniform_diagonal_beta_is_the_rod_average_and_does_not_flip():
    """The definition of docs/guide/scene-format.md (attachment.centreline): beta of a non-uniform
    birod with centreline: diagonal solves int_0^1 (beta den - num) dsigma = 0; for linear
    identical strips den = k (1 + g) a and num = k a, so beta = 1 / (1 + <g>) is checked by
    quadrature of the two segments' g; moving the step by 1e-9 moves beta by O(1e-9), not
    0.48 -> 0.52."""
    base = STRIPS + "parameters: {c0: 1.0833333333, c1: 0.9230769231}\n"
    betas = []
    for shift in (0.0, 1e-9, -1e-9):
        text = base + f"growth: {{plus: {{stretch: 'c0 + (c1 - c0)*step(s0 - {0.5 + shift!r})'}}}}\n"
        scene = load_scene_text(text)[0]
        prob = Problem(scene)
        res = prob.solve()
        assert res.success
        betas.append(res.summary["beta"])
    # identical strips, linear laws (E.3): beta(g) = 1/(1 + g) pointwise; averaged num/den:
    # <num>/<den> = 1/(1 + <g>) with <g> the sigma-average of g = gamma+ (proportional gluing)
    g_mean = 0.5 * (1.0833333333 + 0.9230769231)
    assert abs(betas[0] - 1.0 / (1.0 + g_mean)) < 1e-9
    assert max(betas) - min(betas) < 1e-7


DESIGNS = sorted((pathlib.Path(__file__).parent.parent / "configs").glob("design-*.yaml"))


@pytest.mark.parametrize("path", DESIGNS, ids=[p.stem for p in DESIGNS])
def test_every_design_example_is_reproduced_by_a_cold_solve_of_designed_yaml(path):
    """Item 2: every design example (one start): the design's equilibrium equals the cold build and
    solve of its designed.yaml in every array and summary number, and the design's own
    verification is that cold build (not a re-solve of the design NLP)."""
    from birod_ocp.design import design
    from birod_ocp.scene import load_scenes

    scene = load_scenes(path)[0]
    res = design(scene, starts=1)
    assert res.success, res.message
    assert res.best.verification["forward"].startswith("designed.yaml")
    cold_scene = load_scene_text(res.designed_yaml())[0]
    cold_prob = Problem(cold_scene)
    cold = cold_prob.solve()
    assert_same_answer(res.problem, res.best.forward, cold_prob, cold, path.stem)
