"""Homotopy done by the tool itself (issue 6, item 4): a cold solve that fails is retried by
continuation from an easier scene (birod_ocp.strategy.homotopy), and the answer is checked independently."""
import json

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from birod_ocp.cli import main
from birod_ocp.colloc.transcription import Transcription
from birod_ocp.expr import Expr
from birod_ocp.strategy.homotopy import LAMBDA, homotopy_scene
from birod_ocp.problem import Problem
from birod_ocp.scene import SceneError, load_scene_text

A = 0.1  # distance between the centrelines


def cantilever(contrast, P, homotopy="auto", intervals=40):
    """Straight planar birod (g = 1, linear laws, diagonal beta) clamped at s = 0 with a tip force
    -P e_y; plus rod = contrast x minus rod (EA, EI)."""
    km, Km = 1.0, 1e-3
    return load_scene_text(f"""
model: planar
rods:
  minus: {{length: 1.0, stiffness: {{stretch: {km}, bend: {Km}}}}}
  plus: {{length: 1.0, stiffness: {{stretch: {km * contrast}, bend: {Km * contrast}}}}}
attachment: {{distance: {A}}}
boundary: {{start: clamped, end: {{force: [0.0, {-P}]}}}}
solve: {{degree: 4, intervals: {intervals}, tolerance: 1.0e-10, homotopy: {homotopy}}}
""")[0]


def elastica_tip(k, K, P):
    """Tip (x, y) of the extensible elastica N3 = k (alpha - 1), M2 = K u2 (what the birod above
    reduces to, (5.16) with (5.26)), by scipy's solve_bvp with its own continuation in the load
    (tol 1e-10 on up to 2e5 nodes; 1e-12 is below its round-off here): an independent route."""
    def rhs(s, Y, p):
        x, y, th, u = Y  # u = M2 / K: every state O(1..30)
        alpha = 1 - p * np.sin(th) / k
        return np.vstack([alpha * np.cos(th), alpha * np.sin(th), u, alpha * p * np.cos(th) / K])

    bc = lambda Ya, Yb, p: np.array([Ya[0], Ya[1], Ya[2], Yb[3]])
    s = np.linspace(0, 1, 201)
    sol = None
    for p in P * np.linspace(0.05, 1.0, 20):
        Y0 = np.vstack([s, 0 * s, 0 * s, 0 * s]) if sol is None else sol.sol(s)
        sol = solve_bvp(lambda s, Y: rhs(s, Y, p), lambda a, b: bc(a, b, p), s, Y0, tol=1e-10, max_nodes=200000)
        assert sol.success, sol.message
    return sol.sol(1.0)[:2]


@pytest.mark.parametrize("contrast", [1e-6, 1e6])
def test_direct_start_fails_and_the_homotopy_succeeds(contrast):
    """E+/E- = 1e+-6 and a tip load P L^2/K = 30 (~90 degrees): from the straight guess IPOPT
    fails; the tool continues stiffness then load by itself and matches the elastica."""
    km, Km = 1.0, 1e-3
    kp, Kp = contrast * km, contrast * Km
    k, K = km + kp, Km + Kp + A**2 * km * kp / (km + kp)  # (5.26)
    P = 30 * max(Km, Kp)
    direct = Problem(cantilever(contrast, P, homotopy="off")).solve()
    assert not direct.success and direct.homotopy is None  # the direct start really fails
    res = Problem(cantilever(contrast, P)).solve()
    assert res.success, res.message
    assert res.max_residual <= 1e-10 and "homotopy" in res.message
    h = res.homotopy
    assert h["succeeded"] and h["phases"] == ["stiffness", "loads"]
    assert 2 <= h["steps"] <= 24 and h["path"][-1]["stiffness"] == h["path"][-1]["loads"] == 1.0
    x_ref, y_ref = elastica_tip(k, K, P)
    # collocation at 40 intervals, degree 4 (order 8 at mesh points) plus scipy's tol 1e-10: both
    # far below 1e-7 of the unit length; a wrong branch or load would be off by O(0.1)
    assert res.summary["end_position"][0] == pytest.approx(x_ref, abs=1e-7)
    assert res.summary["end_position"][1] == pytest.approx(y_ref, abs=1e-7)
    assert -res.summary["end_angle"] > 1.5  # genuinely large deflection


def test_homotopy_driver_small_load_limit_is_PL3_over_3K():
    """The driver alone, handed a failed direct result (from a max_iter = 1 IPOPT copy, where the
    homotopy cannot help either), continues contrast 1e6 and a small tip load to the real
    problem: the tip deflection is P L^3 / (3 K) with K of (5.26)."""
    from birod_ocp.strategy.homotopy import solve_by_homotopy

    P = 1e-3  # P L^2 / K = 1e-6: linear theory's relative error ~ (P L^2/K)^2 = 1e-12
    prob = Problem(cantilever(1e6, P))
    # one IPOPT iteration cannot solve it (one Newton step would: the problem is nearly linear)
    limited = Problem(cantilever(1e6, P).with_overrides(["solve.max_iter=1", "solve.method=ipopt"])).solve()
    assert limited.status == "max_iter"  # with max_iter = 1 the homotopy cannot help either
    assert limited.homotopy is not None and not limited.homotopy["succeeded"]
    res = prob.finish(solve_by_homotopy(prob, None, limited))  # as Problem.solve does after a failed cold start
    assert res.success and res.homotopy["succeeded"]
    K = 1e-3 + 1e3 + A**2 * 1e6 / (1 + 1e6)
    assert -res.summary["end_position"][1] == pytest.approx(P / (3 * K), rel=1e-6)


def test_result_json_records_the_homotopy(tmp_path):
    sc = tmp_path / "s.yaml"
    sc.write_text(cantilever(1e6, 3e4).to_yaml())
    out = tmp_path / "o"
    assert main(["solve", str(sc), "--out", str(out), "--no-plots"]) == 0
    rec = json.loads((out / "result.json").read_text())
    assert rec["success"] and rec["homotopy"]["succeeded"] and rec["homotopy"]["steps"] >= 2
    assert rec["timing"]["homotopy_s"] > 0


def test_homotopy_scene_interpolates_moduli_geometrically_and_scales_loads():
    """S(lam_k, lam_f): k+(lam_k) = k+ (k-/k+)^(1-lam_k); loads x lam_f; lam = 1 is the scene,
    exactly; and the homotopy NLP is built once for the whole path (issue 11, item 3)."""
    sc = cantilever(1e6, 5.0)
    hs, phases = homotopy_scene(sc)
    assert phases == ("stiffness", "loads")
    d = hs.data

    def at(v, lam_k, lam_f):
        env = {LAMBDA["stiffness"]: lam_k, LAMBDA["loads"]: lam_f, "s0": 0.3, "t": 0.0}
        return [at(x, lam_k, lam_f) for x in v] if isinstance(v, list) else (
            v.evaluate(**env) if isinstance(v, Expr) else v)

    st, force = d["rods"]["plus"]["stiffness"], d["boundary"]["end"]["force"]
    assert at(st["stretch"], 0.5, 0.25) == pytest.approx(1e3, rel=1e-12)
    assert at(st["bend"], 0.5, 0.25) == pytest.approx(1.0, rel=1e-12)
    assert at(force, 0.5, 0.25) == pytest.approx([0.0, -1.25])
    assert at(st["stretch"], 0.0, 0.0) == pytest.approx(1.0, rel=1e-12) and at(force, 0.0, 0.0) == [0.0, 0.0]
    assert at(st["stretch"], 1.0, 1.0) == 1e6 and at(force, 1.0, 1.0) == [0.0, -5.0]  # exactly the scene
    prob = Problem(cantilever(1e6, 30e3, homotopy="auto"))
    built = Transcription.built
    res = prob.solve()
    assert res.success and res.homotopy["succeeded"] and res.homotopy["steps"] >= 3
    assert Transcription.built - built == 1  # one homotopy NLP for every step (was one per step)


def test_homotopy_failure_keeps_the_honest_direct_status():
    """Truly infeasible (inextensible birod held beyond its length, plus a load to continue):
    the homotopy cannot help; the direct status stays, and the message says both."""
    sc = load_scene_text("""
model: planar
rods:
  minus: {length: 1.0, inextensible: true, stiffness: {bend: 0.01}}
  plus: {length: 1.0, stiffness: {stretch: 10.0, bend: 0.01}}
attachment: {distance: 0.1}
loads: {force: [0.0, -0.1]}
boundary: {start: clamped, end: {position: [1.5, 0.0], angle: 0.0}}
solve: {degree: 4, intervals: 20, tolerance: 1.0e-10, homotopy: {max_steps: 6}}
""")[0]
    res = Problem(sc).solve()
    assert not res.success and res.status != "success"
    assert res.homotopy is not None and not res.homotopy["succeeded"] and res.homotopy["steps"] <= 6
    assert "homotopy" in res.message


@pytest.mark.parametrize("value,keypath,found", [
    ("on", "solve.homotopy", "'on'"), ("{mode: sometimes}", "solve.homotopy.mode", "'sometimes'"),
    ("{max_steps: 0}", "solve.homotopy.max_steps", "0"), ("{min_step: 1.5}", "solve.homotopy.min_step", "1.5"),
    ("{steps: 3}", "solve.homotopy.steps", "steps")])
def test_bad_homotopy_option_is_a_located_error(value, keypath, found, tmp_path, capsys):
    with pytest.raises(SceneError) as exc:
        cantilever(1.0, 0.0, homotopy=value)
    assert keypath in str(exc.value) and found in str(exc.value)
    sc = tmp_path / "s.yaml"
    sc.write_text(f"""model: line
rods: {{minus: {{length: 1.0, stiffness: {{stretch: 1.0}}}}, plus: {{length: 0.9, stiffness: {{stretch: 2.0}}}}}}
boundary: {{start: {{position: 0.0}}, end: {{force: 0.01}}}}
solve:
  homotopy: {value}
""")
    assert main(["solve", str(sc), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert keypath in err and "s.yaml:5:" in err and "Traceback" not in err  # file:line


@pytest.mark.parametrize("P_units", [28.0, 90.0])
def test_large_loads_follow_the_loading_path_not_another_equilibrium(P_units):
    """F L^2 / K = 28 and 90 (load number > LOAD_CONTINUATION): a direct start from the straight
    shape converges to *another* equilibrium (a looped one; asserted with homotopy off), while
    the default loads the birod quasi-statically and lands on the elastica reached by loading
    (scipy solve_bvp with its own load continuation): tip to 1e-7 (collocation at 40 x 4 and
    scipy's tol 1e-10 are both far below; a different equilibrium is off by O(0.1..1))."""
    from birod_ocp.strategy.homotopy import LOAD_CONTINUATION

    contrast = 2.0
    km, Km = 1.0, 1e-3
    k, K = km * (1 + contrast), Km * (1 + contrast) + A**2 * km * km * contrast / (km + km * contrast)
    P = P_units * K
    prob = Problem(cantilever(contrast, P))
    assert prob.model.load_number() == pytest.approx(P_units, rel=1e-6)
    assert prob.model.load_number() > LOAD_CONTINUATION
    res = prob.solve()
    assert res.success, res.message
    assert res.homotopy["succeeded"] and "load continuation" in res.homotopy["reason"]
    x_ref, y_ref = elastica_tip(k, K, P)
    assert res.summary["end_position"][0] == pytest.approx(x_ref, abs=1e-7)
    assert res.summary["end_position"][1] == pytest.approx(y_ref, abs=1e-7)
    direct = Problem(cantilever(contrast, P, homotopy="off")).solve()
    if direct.success:  # the trap this guards against: an equilibrium, but not the loaded one
        assert abs(direct.summary["end_position"][1] - y_ref) > 1e-2


def test_target_error_refinement_starts_from_the_loaded_equilibrium_too():
    """solve.target_error (what `birod solve` runs with it) takes the same cold start as solve():
    load continuation first, then refinement -- not a direct start that can land on another
    equilibrium (review finding): the tip agrees with the default solve's to 1e-8."""
    contrast, km, Km = 2.0, 1.0, 1e-3
    K = Km * (1 + contrast) + A**2 * km * km * contrast / (km + km * contrast)
    base = Problem(cantilever(contrast, 28 * K)).solve()
    res = Problem(cantilever(contrast, 28 * K).with_overrides(["solve.target_error=1e-6"])).solve_scene_settings()
    assert res.success and res.refinement["reached"]
    assert "load continuation" in res.homotopy["reason"]
    assert res.summary["end_position"] == pytest.approx(base.summary["end_position"], abs=1e-8)
