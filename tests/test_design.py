"""Design optimisation (issue 12): every example's design against an independent answer
(root-finders on forward solves, Timoshenko's formula, finite differences), honest failures,
the KKT part of the success check, reduced gradients, designed.yaml and the CLI."""
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import brentq

from birod_ocp import Problem, load_scenes
from birod_ocp.cli import main
from birod_ocp.design import design, parse_design
from birod_ocp.design.nlp import DesignNLP
from birod_ocp.scene import load_scene_text

ROOT = Path(__file__).resolve().parents[1]
CFG = ROOT / "configs"


def scene(name, *overrides):
    return load_scenes(CFG / f"{name}.yaml", overrides=list(overrides))[0]


def uhat2(prob, p):
    res = prob.solve(p=p)
    assert res.success, res.message
    return res.summary["reference_curvature_uhat2"]["mean"]


# root-finders below stop at xtol 1e-13 relative: far below the 1e-9 compared; the designs meet
# their targets to ~1e-11 in uhat2 (objective ~1e-22), i.e. to ~1e-10 in the variables here
ROOT_RTOL = 1e-9


def test_open_biring_flat_both_roots():
    """Fig. 9B: the two E+ that make the open biring flat, from two starts, = brentq on the forward
    solves and the paper's 0.0797742, 15.4758 (6-7 digits)."""
    sc = scene("design-open-biring-flat")
    res = design(sc)
    assert res.success, res.message
    roots = sorted(r.values["Eplus"] for r in res.optima)
    assert len(roots) == 2
    prob = Problem(sc)
    ref = [brentq(lambda lg: uhat2(prob, {"Eplus": np.exp(lg)}), np.log(a), np.log(b), xtol=1e-13)
           for a, b in ((0.03, 0.3), (3.0, 50.0))]
    assert roots == pytest.approx(np.exp(ref), rel=ROOT_RTOL)
    assert roots[0] == pytest.approx(0.0797742, abs=5e-8) and roots[1] == pytest.approx(15.4758, abs=5e-5)
    for r in res.optima:
        assert r.verification["reproduced"] and r.kkt_residual <= 1e-6 and r.targets_met


def test_bimetal_temperature_for_a_target_curvature():
    sc = scene("design-bimetal-curvature")
    res = design(sc)
    assert res.success, res.message
    dT = res.values["t"]
    prob = Problem(sc)
    ref = brentq(lambda t: uhat2(prob, {"t": t}) + 1e-3, 1.0, 500.0, xtol=1e-12)
    assert dT == pytest.approx(ref, rel=ROOT_RTOL)
    # smaller targets against Timoshenko's linear law (5.37) with the scene's strips: the birod
    # agrees to first order in c dT (Sec. 5.3), so the relative deviation is O(c+ dT) and scales
    # with dT (measured: 0.78 c+ dT at both targets)
    m, n, h = 0.3 / 0.5, 2.0e5 / 1.0e5, 0.8
    per_K = 6 * (1.9e-5 - 1.2e-5) * (1 + m) ** 2 / (h * (3 * (1 + m) ** 2 + (1 + m * n) * (m**2 + 1 / (m * n))))
    dev = {}
    for target, upper in ((-1e-4, 50.0), (-1e-3, 500.0)):
        small = design(sc.with_overrides([f"design.objective[0].target={target!r}",  # bounds of the answer's size
                                          f"design.variables={{growth.time: {{lower: 0.0, upper: {upper}, "
                                          f"start: {upper / 10}}}}}"]))
        assert small.success, small.message
        dT = small.values["t"]
        dev[target] = dT / (-target / per_K) - 1
        assert 0 < dev[target] < 1.9e-5 * dT
    assert dev[-1e-3] / dev[-1e-4] == pytest.approx(10.0, rel=0.02)  # first order: linear in dT


def test_piecewise_growth_profile_matches_pointwise_inversion():
    """Each segment's growth = the uniform birod's g with that segment's target curvature (the
    reference state is local), found by brentq on uniform forward solves."""
    sc = scene("design-growth-profile")
    res = design(sc)
    assert res.success, res.message
    got = [res.values[f"d_growth_plus_stretch_{k}"] for k in range(4)]
    uniform = load_scene_text(sc.to_yaml().replace("design:", "parameters: {g: 1.0}\ngrowth: {plus: {stretch: g}}"
                                                   "\ndesign:"))[0]
    prob = Problem(uniform)
    for k, target in enumerate((-0.5, -1.0, -1.5, -0.75)):
        g = brentq(lambda g: uhat2(prob, {"g": g}) - target, 1.0, 1.2, xtol=1e-13)
        assert got[k] == pytest.approx(g, rel=ROOT_RTOL), k
    assert res.nlp["intervals"] % 4 == 0  # segment boundaries are mesh points


def test_active_stress_bound_multiplier_is_the_sensitivity():
    """Tip on target with n3+ >= b active along the rod: d(objective*)/db from the multipliers
    (their sum over the rows: one bound for every collocation point) = central difference of the
    optimal objective (step 1e-4: truncation ~ 1e-8 relative, IPOPT's optimum to ~1e-10)."""
    sc = scene("design-tip-stress")
    res = design(sc)
    assert res.success, res.message
    tip, bound = res.best.constraints
    assert tip["min"] == pytest.approx(-0.4, abs=1e-9)
    assert bound["min"] == pytest.approx(-0.1, abs=1e-8) and bound["active_rows"] >= 10
    h = 1e-4
    J = [design(sc.with_overrides([f"design.constraints[1].lower={-0.1 + s * h!r}"])).objective for s in (-1, 1)]
    assert bound["sensitivity"] == pytest.approx((J[1] - J[0]) / (2 * h), rel=1e-5)
    free = design(sc.with_overrides(["design.constraints[1].lower=-10.0"]))
    assert free.success and free.objective < res.objective  # the bound costs something


@pytest.mark.parametrize("name, values", [("design-open-biring-flat", [[0.05], [20.0]]),
                                          ("design-growth-profile", [[1.02, 1.05, 1.08, 1.01]])])
def test_reduced_gradient_against_finite_differences(name, values):
    """dJ/dv along the equilibrium (adjoint of the forward Jacobian) = central differences of J
    over forward solves (relative step 1e-6: truncation ~1e-12, solves to 1e-10 residual, so
    the FD quotient is good to ~1e-4 of the gradient's scale)."""
    sc = scene(name)
    from birod_ocp.design import profiles
    from birod_ocp.scene.loader import build_scene

    spec = parse_design(sc)
    doc, local = profiles.rewrite_document(sc.raw, spec.variables, local=True)
    prob = Problem(build_scene(doc, sc.source), parameters=[n for v in spec.variables for n in v.names
                                                           if "." in n and not v.segments], local=local)
    dn = DesignNLP(prob, spec, None)
    for vals in values:
        J, g = dn.reduced_gradient(vals)
        fd = []
        for i in range(len(vals)):
            h = 1e-6 * abs(vals[i])
            up, dn_ = list(vals), list(vals)
            up[i] += h
            dn_[i] -= h
            fd.append((dn.reduced_gradient(up)[0] - dn.reduced_gradient(dn_)[0]) / (2 * h))
        assert g == pytest.approx(fd, rel=1e-4, abs=1e-6 * max(np.abs(fd)))


def test_unreachable_target_and_infeasible_constraint_are_honest():
    sc = scene("design-bimetal-curvature")
    far = design(sc.with_overrides(["design.objective[0].target=-1.0"]))  # needs dT >> 1000
    assert not far.success and far.status == "target_unreachable"
    assert far.values["t"] == pytest.approx(1000.0, rel=1e-6)  # the closest design: at the bound
    bad = design(sc.with_overrides(["design.objective=[{term: regularisation}]",
                                    "design.constraints=[{quantity: uhat2, at: 0.5, equals: -1.0}]"]))
    assert not bad.success and bad.status in ("infeasible", "restoration_failed")


def test_kkt_check_can_fail():
    """The KKT residual is part of the success decision: an impossible kkt_tolerance fails it."""
    res = design(scene("design-bimetal-curvature", "design.kkt_tolerance=1.0e-30"))
    assert not res.success and res.status == "kkt_not_met" and res.best.kkt_residual > 1e-30


def test_designed_yaml_and_cli(tmp_path):
    out = tmp_path / "o"
    assert main(["design", str(CFG / "design-growth-profile.yaml"), "--out", str(out)]) == 0
    rec = json.loads((out / "design.json").read_text())
    assert rec["success"] and rec["best"]["verification"]["reproduced"]
    for f in ("designed.yaml", "result.json", "solution.npz", "design_history.png", "design_profiles.png",
              "design_shape.png"):
        assert (out / f).is_file(), f
    again = tmp_path / "again"
    assert main(["solve", str(out / "designed.yaml"), "--out", str(again), "--no-plots"]) == 0
    with np.load(again / "solution.npz") as z, np.load(out / "solution.npz") as d:
        assert np.abs(z["uhat2"] - d["uhat2"]).max() < 1e-9  # the designed shape, re-solved
    assert "design" not in yaml.safe_load((out / "designed.yaml").read_text())
    bad = tmp_path / "bad"
    for args in (["--starts", "0"], ["--set", "design.objective=[{term: bogus}]"],
                 ["--set", "design.objective=[{term: profile, quantity: uhat3}]"]):
        code = main(["design", str(CFG / "design-growth-profile.yaml"), "--out", str(bad)] + args)
        assert code == 2 and not bad.exists(), args


def test_design_examples_run(tmp_path):
    from examples_loader import load_example as load

    path, roots, res = load("design_open_biring").main(tmp_path)
    assert path.stat().st_size > 0 and len(roots) == 2 and res.success
    path, growth, mismatch, res = load("design_growth_profile").main(tmp_path)
    # the designed reference curvature equals the target away from the segment ends (samples at
    # the jumps excluded): a constant per segment, to the design's tolerance
    assert path.stat().st_size > 0 and res.success and mismatch < 1e-8


def test_seeded_multistart_and_lbfgs():
    """One given start plus 5 seeded log-uniform ones find both flat birings; L-BFGS reaches the
    same bimetal optimum as the exact Hessian (both to the design's ~1e-10)."""
    sc = scene("design-open-biring-flat", "design.variables.Eplus.start=1.0", "design.starts=6")
    res = design(sc)
    assert res.success and len(res.runs) == 6
    prob = Problem(sc)  # the roots by brentq on forward solves, as in test_open_biring_flat_both_roots
    ref = [np.exp(brentq(lambda lg: uhat2(prob, {"Eplus": np.exp(lg)}), np.log(a), np.log(b), xtol=1e-13))
           for a, b in ((0.03, 0.3), (3.0, 50.0))]
    assert sorted(r.values["Eplus"] for r in res.optima) == pytest.approx(ref, rel=ROOT_RTOL)
    exact = design(scene("design-bimetal-curvature"))
    lbfgs = design(scene("design-bimetal-curvature", "design.hessian=lbfgs"))
    assert lbfgs.success and lbfgs.values["t"] == pytest.approx(exact.values["t"], rel=1e-8)


def _helix_from_positions(data):
    """Radius and pitch of the minus rod's centreline from its sampled positions alone: Frenet
    curvature and torsion by central differences (kappa = |r' x r''|/|r'|^3, tau = (r' x r'').r'''
    / |r' x r''|^2), averaged over the interior -- independent of the model's curvature outputs."""
    r = np.vstack([data[f"{c}_minus"] for c in "xyz"]).T
    s = data["s0"]
    d1, d2 = np.gradient(r, s, axis=0, edge_order=2), None
    d2 = np.gradient(d1, s, axis=0, edge_order=2)
    d3 = np.gradient(d2, s, axis=0, edge_order=2)
    c = np.cross(d1, d2)
    k = np.linalg.norm(c, axis=1) / np.linalg.norm(d1, axis=1) ** 3
    t = np.einsum("ij,ij->i", c, d3) / np.einsum("ij,ij->i", c, c)
    k, t = np.mean(k[20:-20]), np.mean(t[20:-20])
    return k / (k**2 + t**2), 2 * np.pi * abs(t) / (k**2 + t**2)


def test_helix_design_both_roots_and_the_g_inverse_mirror():
    sc = scene("design-helix-3d")
    res = design(sc)
    assert res.success and len(res.optima) == 2, res.message
    by_g = sorted(res.optima, key=lambda r: r.values["growth.plus.stretch"])
    assert by_g[0].values["growth.plus.stretch"] < 1 < by_g[1].values["growth.plus.stretch"]
    for r in by_g:
        data = res.problem.samples(r.forward, 801)
        R, pitch = _helix_from_positions(data)
        # central differences on 801 samples of a smooth helix: O(h^2) ~ 1e-5 relative
        assert R == pytest.approx(1.5, rel=1e-4) and pitch == pytest.approx(5.0, rel=1e-4)
    # the mirror: the g < 1 root is 1/g of the design whose minus rod has radius R - a = 0.5
    inner = design(sc.with_overrides(["design.objective=[{term: helix, radius: 0.5, pitch: 5.0}]"]))
    assert inner.success
    g_out, th_out = by_g[0].values["growth.plus.stretch"], by_g[0].values["attachment.glue.rigid.theta"]
    mirrored = [r for r in inner.optima if abs(r.values["growth.plus.stretch"] * g_out - 1) < 1e-8
                and abs(r.values["attachment.glue.rigid.theta"] - th_out) < 1e-8]
    assert len(mirrored) == 1, [r.values for r in inner.optima]


def test_energy_growth_curve_terms_and_the_designs_stability():
    """The energy term is the model's energy functional (= the forward result's elastic energy);
    the growth term penalises growth; a curve target is met by the curve it was drawn from; every
    successful design carries the designed equilibrium's stability index."""
    sc = scene("design-bimetal-curvature")
    res = design(sc.with_overrides(["design.objective=[{term: profile, quantity: uhat2, target: -1.0e-3}, "
                                    "{term: energy, weight: 1.0e-3}]", "design.targets=best_fit"]))
    assert res.success, res.message
    J_energy = res.best.terms["objective[1]:energy"]
    E = res.best.forward.summary["elastic_energy"]
    assert J_energy == pytest.approx(E / res.problem.bvp.energy_scale, rel=1e-10)
    assert res.best.stability is not None and res.best.stability["index"] == 0  # a clamped bimetal: stable
    from birod_ocp.errors import SceneError

    with pytest.raises(SceneError, match="growth"):  # growth.time is no growth stretch: no growth to count
        design(sc.with_overrides(["design.objective=[{term: growth}]"]))
    prof = scene("design-growth-profile")
    free = design(prof)
    held = design(prof.with_overrides(["design.objective=[{term: profile, quantity: uhat2, target: "
                                       "'-0.5 - 0.5*step(s0 - 0.25) - 0.5*step(s0 - 0.5) + 0.75*step(s0 - 0.75)'}, "
                                       "{term: growth, weight: 10.0}]", "design.targets=best_fit"]))
    assert held.success
    for k in range(4):  # the growth penalty pulls every segment towards no growth
        n = f"d_growth_plus_stretch_{k}"
        assert 1.0 < held.values[n] < free.values[n]
    # a curve target: the centreline of the design-growth-profile optimum, as expressions? use a straight
    # line drawn from the start shape of an unloaded straight birod: y = 0, x = s0 -> g = 1 exactly
    flat = design(scene("design-growth-profile", "design.objective=[{term: curve, target: [s0, 0]}]"))
    assert flat.success and all(abs(v - 1.0) < 1e-8 for v in flat.values.values())


def test_linear_profile_recovers_the_growth_that_made_a_shape():
    """An inverse problem with a known answer: the shape of a birod grown by the linear profile
    gamma+ = 1 + 0.1 s0 (a forward solve with the profile as an expression), sampled at 4 points,
    is the target; a 2-segment continuous piecewise-linear design recovers its 3 node values."""
    base = scene("design-growth-profile")
    fwd_scene = load_scene_text(base.to_yaml().replace("design:", "growth: {plus: {stretch: 1 + 0.1*s0}}\ndesign:"))[0]
    prob = Problem(fwd_scene)
    res = prob.solve()
    sig = [0.25, 0.5, 0.75, 1.0]
    data = prob.samples(res, 5)
    pts = [[float(data["x"][i]), float(data["y"][i])] for i in (1, 2, 3, 4)]
    import json as _json
    obj = _json.dumps([{"term": "points", "at": sig, "target": pts}])
    var = ("{growth.plus.stretch: {profile: linear, segments: 2, lower: 0.8, upper: 1.25, start: 1.0}}")
    des = design(base.with_overrides([f"design.objective={obj}", f"design.variables={var}"]))
    assert des.success, des.message
    nodes = [des.values[f"d_growth_plus_stretch_{k}"] for k in range(3)]
    # exact recovery up to the design's convergence (relative RMS of the fit ~1e-11)
    assert nodes == pytest.approx([1.0, 1.05, 1.1], abs=1e-7)
    again = design(base.with_overrides([f"design.objective={obj}", f"design.variables={var}"]))
    doc = yaml.safe_load(again.designed_yaml())
    re_solved = Problem(load_scene_text(yaml.safe_dump(doc))[0]).solve()
    assert np.abs(np.asarray(re_solved.summary["end_position"]) - np.asarray(pts[-1])).max() < 1e-8


def test_validate_checks_the_design_block(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text((CFG / "design-bimetal-curvature.yaml").read_text().replace("upper: 1000.0", "upper: -1.0"))
    assert main(["validate", str(bad)]) == 2
    assert "design.variables.growth.time.upper" in capsys.readouterr().err
    assert main(["validate", str(CFG / "design-bimetal-curvature.yaml")]) == 0
