"""Fitting growth to measured shapes (issue 24), on synthetic truth: a planar strip grown by a
4-segment plus-rod profile, its centreline sampled, Gaussian noise added, and fitted.

Checked against independent references: the reduced Jacobian against central differences of
forward solves; the estimates against the truth that made the data (within 3 standard errors);
coverage and the covariance against the spread of the estimates over 40 noise seeds; the profile
likelihood against the Wald interval (the problem is nearly linear at this noise); a measured
curvature profile; identifiability on cases whose null directions are known exactly; bad data
files (exit 2, file:line:column, nothing written).
"""
import fcntl
import json
import os
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from birod_ocp import Problem, fit, load_scenes
from birod_ocp.cli import main
from birod_ocp.design import fitting
from birod_ocp.design.dataterm import read_term_data
from birod_ocp.design.fitting import FIT_IPOPT
from birod_ocp.design.heldfit import HeldStage
from birod_ocp.design.nlp import DesignNLP
from birod_ocp.design.run import design_problem
from birod_ocp.design.spec import parse_design
from birod_ocp.models.base import sample_outputs
from birod_ocp.scene import load_scene_text

ROOT = Path(__file__).resolve().parents[1]
TRUTH = [1.02, 1.05, 1.03, 1.06]
NAMES = [f"d_growth_plus_stretch_{k}" for k in range(4)]
NOISE = 1e-3   # the points' standard deviation (the strip is 1 long: 0.1 % of its length)
SCENE = """name: fit-strip
model: planar
rods:
  minus: {length: 1.0, stiffness: {stretch: 100.0, bend: 0.01}}
  plus: {length: 1.0, stiffness: {stretch: 100.0, bend: 0.01}}
attachment: {distance: 0.05, centreline: 0.5}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 16, tolerance: 1.0e-10, stability: off}
design:
  variables:
    growth.plus.stretch: {profile: constant, segments: 4, lower: 0.8, upper: 1.25, start: 1.0}
  objective:
    - {term: data, file: points.csv}
"""


def true_equilibrium(d, text=SCENE):
    """(the design Problem, its equilibrium at TRUTH) of the strip scene `text` written in directory d."""
    (d / "strip.yaml").write_text(text)
    sc = load_scenes(d / "strip.yaml")[0]
    _, prob, _, _ = design_problem(sc, parse_design(sc))
    res = prob.solve(p=dict(zip(NAMES, TRUTH)))
    assert res.success, res.message
    return prob, res


def noisy_points(curve, path, m: int, seed: int):
    """m points of curve(sigma) at sigma in [0.05, 1] with Gaussian noise NOISE, written to path."""
    P = curve(np.linspace(0.05, 1.0, m)) + NOISE * np.random.default_rng(seed).standard_normal((m, 2))
    write_points(path, P, sigma=NOISE)
    return P


@pytest.fixture(scope="module")
def truth_curve(tmp_path_factory):
    """curve(sigma, comps) -> (m, k) of the true strip (the design Problem at TRUTH)."""
    prob, res = true_equilibrium(tmp_path_factory.mktemp("truth"))
    return lambda sig, comps=("x", "y"): np.array([sample_outputs(prob.model, res, sig)[c] for c in comps]).T


def write_points(path, P, s=None, sigma=None):
    cols, names = [P[:, 0], P[:, 1]], ["x", "y"]
    if s is not None:
        cols.append(s)
        names.append("s")
    if sigma is not None:
        cols.append(np.full(len(P), sigma))
        names.append("sigma")
    np.savetxt(path, np.column_stack(cols), delimiter=",", header=",".join(names), comments="", fmt="%.17g")


def strip(tmp_path, text=SCENE, *overrides):
    (tmp_path / "strip.yaml").write_text(text)
    return load_scenes(tmp_path / "strip.yaml", overrides=list(overrides))[0]


def noisy_fit(tmp_path, truth_curve, seed, m=20, sigma_column=True, **kw):
    sig = np.linspace(0.05, 1.0, m)
    rng = np.random.default_rng(seed)
    P = truth_curve(sig) + NOISE * rng.standard_normal((m, 2))
    write_points(tmp_path / "points.csv", P, s=sig, sigma=NOISE if sigma_column else None)
    return fit(strip(tmp_path), tmp_path / "points.csv", **kw)


def test_reduced_jacobian_against_finite_differences(tmp_path, truth_curve):
    """J_r = dr/dv along the equilibrium (implicit function, one LU) = central differences of the
    residuals over forward solves (relative step 1e-6: truncation ~1e-12 relative, solves to 1e-10
    of residuals of size ~1/NOISE, so the quotients are good to ~1e-4 of J's scale)."""
    res = noisy_fit(tmp_path, truth_curve, 0)
    assert res.success, res.message
    v = np.array([res.values[n] for n in NAMES])
    fd = []
    for i in range(4):
        h = 1e-6 * v[i]
        up, dn = v.copy(), v.copy()
        up[i] += h
        dn[i] -= h
        fd.append((res.residuals.at(up, []) - res.residuals.at(dn, [])) / (2 * h))
    fd = np.array(fd).T
    assert np.abs(res.jacobian[:, :4] - fd).max() <= 1e-4 * np.abs(fd).max()
    # the estimate: within 3 standard errors of the truth that made the data
    assert np.all(np.abs(res.estimate - TRUTH) < 3 * res.se), (res.estimate, res.se)
    # the fitted scene re-solves to the fitted equilibrium (written by the API as by the CLI)
    again = Problem(load_scene_text(res.fitted_yaml())[0]).solve()
    P = again.summary["end_position"]
    assert np.abs(np.asarray(P) - np.asarray(res.run.forward.summary["end_position"])).max() < 1e-8


def test_coverage_and_covariance_over_seeds(tmp_path, truth_curve):
    """40 noise seeds (the issue's check; ~0.25 s a fit): each variable's 95 % interval holds the
    truth in 85-100 % of the seeds, and its standard error matches the estimates' spread over the
    seeds within 25 % (the sample SD of 40 has a relative SD of 11 %: 25 % is 2.2 of them; the
    seeds are fixed). A sharper, pooled check: sum_seeds (e - truth)^T Cov^-1 (e - truth) is
    chi^2 with 160 degrees of freedom if the covariance is right, asserted within its 0.1 % and
    99.9 % quantiles (0.68 and 1.38 of its mean: a covariance 40 % off fails it)."""
    SEEDS = 40
    chi, hits, est = 0.0, np.zeros(4), []
    for seed in range(SEEDS):
        res = noisy_fit(tmp_path, truth_curve, 100 + seed)
        assert res.success, res.message
        e = res.estimate - TRUTH
        chi += float(e @ np.linalg.solve(res.covariance, e))
        hits += (res.intervals[:, 0] <= TRUTH) & (TRUTH <= res.intervals[:, 1])
        est.append(res.estimate)
    n = SEEDS * 4
    assert stats.chi2.ppf(0.001, n) < chi < stats.chi2.ppf(0.999, n), chi / n
    assert np.all(hits >= 0.85 * SEEDS), hits
    mc = np.std(est, axis=0, ddof=1)
    assert np.all(np.abs(mc / res.se - 1) < 0.25), mc / res.se


def test_estimated_sigma_and_profile_likelihood(tmp_path, truth_curve):
    """Without a sigma column one sigma is estimated from the residuals: it matches the noise
    (RSS / dof is a chi^2_dof / dof variable: 36 dof, sd 24 %, asserted within 3 sd). The profile
    likelihood of one segment, at this noise nearly quadratic, gives the Wald interval to 10 %."""
    res = noisy_fit(tmp_path, truth_curve, 7, sigma_column=False, profile="growth.plus.stretch[2]", grid=5)
    assert res.success, res.message
    assert not res.sigma["given"] and abs(res.sigma["estimate"] / NOISE - 1) < 3 * np.sqrt(2 / res.dof)
    assert np.all(np.abs(res.estimate - TRUTH) < 3 * res.se)
    lo, hi = res.profile["interval_95"]
    wlo, whi = res.profile["wald_95"]
    assert lo is not None and hi is not None
    assert abs(lo - wlo) < 0.1 * (whi - wlo) and abs(hi - whi) < 0.1 * (whi - wlo)


def test_unknown_positions_and_a_rigid_motion(tmp_path, truth_curve):
    """Points with no arc length, photographed rotated by 0.3 rad and shifted: each point's
    position and the motion are fitted too; the growth and the motion (its inverse: model =
    R(-0.3) (data - t0)) come back within 3 standard errors."""
    m, th, t0 = 40, 0.3, np.array([0.2, -0.1])
    rng = np.random.default_rng(3)
    P = truth_curve(np.linspace(0.05, 1.0, m)) + NOISE * rng.standard_normal((m, 2))
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    write_points(tmp_path / "points.csv", P @ R.T + t0, sigma=NOISE)
    sc = strip(tmp_path, SCENE.replace("file: points.csv}", "file: points.csv, rigid: true}"))
    res = fit(sc)
    assert res.success, res.message
    truth = TRUTH + [-th, *(-R.T @ t0)]
    assert res.names[4:] == ["objective[0].rigid.angle", "objective[0].rigid.x", "objective[0].rigid.y"]
    assert np.all(np.abs(res.estimate - truth) < 3 * res.se), (res.estimate - truth) / res.se
    assert len(res.positions["objective[0]"]["s"]) == m


def test_a_warm_restart_with_the_intervals_re_assigned(tmp_path, truth_curve, monkeypatch):
    """A re-assignment pass (design/fitting.py): the fit NLP re-built with each point's interval
    assigned from its fitted position, re-solved warm from the optimum, primal and dual
    (DesignNLP.run(warm=...)), converges at once to the same estimate. Iterations <= 5 (0 here;
    a cold re-solve from the same point, the code before the warm start, took 8); the estimate
    moves by < 1e-2 of its standard error (only points whose interval changed see another,
    equally accurate, collocation polynomial)."""
    m = 40
    rng = np.random.default_rng(5)
    P = truth_curve(np.linspace(0.05, 1.0, m)) + NOISE * rng.standard_normal((m, 2))
    write_points(tmp_path / "points.csv", P, sigma=NOISE)
    monkeypatch.setattr(fitting, "reduced_refusal", lambda *a: "the NLP route (a warm re-start of its NLP)")
    res = fit(strip(tmp_path))
    assert res.success, res.message
    dn = res.nlp
    off = dn.tr.nv + dn.nq + dn.ne
    sig = res.run.raw["x"][off:off + m]
    dn2 = DesignNLP(dn.problem, dn.spec, None, dn.cold_build, assign={"objective[0]": sig}, ipopt=FIT_IPOPT)
    again = dn2.run([res.values[n] for n in NAMES], warm=res.run.raw, verify=False)
    assert again.status == "success", again.message
    assert again.iterations <= 5, again.iterations
    moved = np.array([again.values[n] - res.values[n] for n in NAMES])
    assert np.all(np.abs(moved) < 1e-2 * res.se[:4]), moved / res.se[:4]


def test_the_held_stage_against_differences_and_the_two_nlp_fit(tmp_path, truth_curve, monkeypatch):
    """The first stage of an unknown-position fit (design/heldfit.py): its residuals' derivative
    along the equilibrium manifold against central differences of forward solves (h = 1e-6: the
    truncation error ~h^2 |r'''| and the forward solves' rounding / h leave ~1e-8 relative; 1e-5
    checks it), chi^2 lowered 100-fold, and the fit that follows (one NLP) at the estimate of the
    two-NLP fit (the fallback, held_applicable false: its first NLP holds the positions) to 0.05
    SE: both are IPOPT's optimum at tol 1e-8 on a flat objective (on the benchmark: chi^2 equal to 1e-8)."""
    m = 40
    noisy_points(truth_curve, tmp_path / "points.csv", m, 7)
    sc = strip(tmp_path)
    spec = parse_design(sc)
    _, prob, fail, _ = design_problem(sc, spec)
    sets = [read_term_data(at, t, prob, prob.spec.centrelines, (), fail) for at, t in spec.objective]
    slots = [(n, v, None, None) for v in spec.variables for n in v.names]
    v0 = np.array([1.0, 1.02, 1.04, 1.01])
    fwd = prob.solve(p=dict(zip(NAMES, v0)))
    stage = HeldStage(prob, spec.objective, sets, slots, fwd)
    r, J = stage.jacobian(v0, fwd)
    h = 1e-6
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        rp, rm = (stage.residual(prob.solve(p=dict(zip(NAMES, v0 + sgn * e)), guess=fwd))[0] for sgn in (1, -1))
        fd = (rp - rm) / (2 * h)
        assert np.max(np.abs(fd - J[:, j])) < 1e-5 * np.max(np.abs(J[:, j])), j
    _, _, history, _ = stage.run(v0, fwd)
    assert history[-1] < 1e-2 * history[0], history
    monkeypatch.setattr(fitting, "reduced_refusal", lambda *a: "the NLP route (its held stage and one NLP)")
    res = fit(sc)
    assert res.success, res.message
    assert [st["stage"] for st in res.cost["stages"]] == ["positions held (Gauss-Newton)",
                                                          "positions projected, then free"]
    monkeypatch.setattr(fitting, "held_applicable", lambda *a: False)
    two = fit(sc)
    assert two.success, two.message
    assert two.cost["stages"][0]["stage"] == "positions held"
    assert np.all(np.abs(res.estimate - two.estimate) < 0.05 * two.se), (res.estimate - two.estimate) / two.se


def test_the_reduced_route_reaches_the_nlp_optimum(tmp_path, truth_curve, monkeypatch):
    """The reduced route (design/reduced_fit.py: Levenberg-Marquardt on the design values, the
    positions projected; no NLP) against the NLP route (IPOPT on the fit NLP, monotone rows and all)
    on one unknown-position fit: the same optimum. The reduced route stops at a Gauss-Newton step
    below 1e-3 SE (STEP_SE), IPOPT at tol 1e-8 on chi^2 / n: here they were 2.5e-6 SE, 7e-8 in
    chi^2, 5e-10 in the relative SE and 4e-7 SE in the positions apart (on the 200-point benchmark
    1.5e-4 SE and 8.6e-5 in chi^2). Asserted: estimates within 1e-3 SE; chi^2 rises by d^2 for a
    shift of d SE, so |chi^2 difference| < 1e-4 (a 0.01 SE shift); the standard errors, the same J
    at the same point, to 1e-4 relative (a point on a mesh point sees another interval's polynomial
    in the NLP); positions within 1e-2 of their SE. At the reduced optimum every point's
    residual is normal to the curve (the projection: |t . r| <= 1e-8 |r|, rounding in sigma's
    Gauss-Newton), and the NLP's own data-term expressions (fit_report's residuals) give its chi^2
    (to 1e-10 relative: the same polynomials at the same positions)."""
    m = 40
    noisy_points(truth_curve, tmp_path / "points.csv", m, 11)
    sc = strip(tmp_path)
    red = fit(sc)
    assert red.success, red.message
    assert red.cost["route"] == "reduced" and red.cost["passes"] == 1 and red.cost["build_s"] == 0.0, red.cost
    lm = red.cost["stages"][-1]
    assert lm["status"] == "converged" and lm["step_se"] <= 1e-3 and lm["gauss_newton_steps"] <= 10, lm
    monkeypatch.setattr(fitting, "reduced_refusal", lambda *a: "the NLP route, for comparison")
    nlp = fit(sc)
    assert nlp.success, nlp.message
    assert nlp.cost["route"] == "nlp" and nlp.cost["route_reason"] == "the NLP route, for comparison"
    assert np.all(np.abs(red.estimate - nlp.estimate) < 1e-3 * nlp.se), (red.estimate - nlp.estimate) / nlp.se
    assert abs(red.chi2 - nlp.chi2) < 1e-4, (red.chi2, nlp.chi2)
    assert np.all(np.abs(red.se / nlp.se - 1) < 1e-4), red.se / nlp.se
    a, b = (np.array(r.positions["objective[0]"]["s"]) for r in (red, nlp))
    se = np.array(nlp.positions["objective[0]"]["standard_error"], float)
    assert np.all(np.abs(a - b) < 1e-2 * se), np.max(np.abs(a - b) / se)
    st = red.nlp.states(red.run.forward)[0]
    t = st.dc / np.linalg.norm(st.dc, axis=1, keepdims=True)
    inner = ~st.end
    assert np.all(np.abs((t * st.r).sum(1))[inner] <= 1e-8 * np.linalg.norm(st.r, axis=1)[inner])
    r = np.array(red.residuals.fn(red.run.raw["x"])[0]).ravel()
    assert abs(r @ r / red.chi2 - 1) < 1e-10


def test_the_route_recorded_and_the_fallback_at_an_active_bound(tmp_path, truth_curve):
    """The reduced route runs only where it is the NLP's optimum (module doc of reduced_fit.py):
    with the upper bound of the growth below the truth's 1.05 and 1.06, Levenberg-Marquardt ends on
    the bound, so the fit falls back to the NLP (its bound multipliers), records why, and reaches
    the same bound; a measured quantity (not the centreline's states) goes to the NLP at once."""
    sig = np.linspace(0.05, 1.0, 20)
    write_points(tmp_path / "points.csv", truth_curve(sig) + NOISE * np.random.default_rng(2).standard_normal((20, 2)),
                 s=sig, sigma=NOISE)
    res = fit(strip(tmp_path, SCENE.replace("upper: 1.25", "upper: 1.04")))
    assert res.success, res.message
    assert res.cost["route"] == "nlp" and "at its bound" in res.cost["route_reason"], res.cost
    assert [st["stage"] for st in res.cost["stages"]] == ["reduced (Levenberg-Marquardt)", "fit"]
    assert res.cost["stages"][0]["status"] == "fell back"
    assert max(res.values.values()) == pytest.approx(1.04, abs=1e-6)
    s = np.linspace(0.02, 0.98, 12)
    k = truth_curve(s, ("uhat2",))[:, 0]
    np.savetxt(tmp_path / "kappa.csv", np.c_[s, k, np.full(12, 1e-3)], delimiter=",", header="s,uhat2,sigma",
               comments="", fmt="%.17g")
    res = fit(strip(tmp_path, SCENE.replace("file: points.csv}", "file: kappa.csv, quantity: uhat2}")))
    assert res.success and res.cost["route"] == "nlp" and "measured quantity" in res.cost["route_reason"]


def test_non_monotone_projections_fall_back_to_the_nlp(tmp_path, truth_curve):
    """Two points swapped in the file (rows 11 and 12, 0.024 apart along the rod, 24 sigma): their
    projections run backwards, so the NLP's row sigma_12 >= sigma_11 would be active and the
    unconstrained optimum of the reduced route is not the fit's; it falls back to the NLP, which
    holds the two at one position (the row active, to IPOPT's tolerance)."""
    m = 40
    P = truth_curve(np.linspace(0.05, 1.0, m)) + NOISE * np.random.default_rng(4).standard_normal((m, 2))
    P[[10, 11]] = P[[11, 10]]
    write_points(tmp_path / "points.csv", P, sigma=NOISE)
    res = fit(strip(tmp_path))
    assert res.cost["route"] == "nlp" and "not monotone" in res.cost["route_reason"], res.cost
    assert [st["stage"] for st in res.cost["stages"]][:2] == ["positions held (Gauss-Newton)",
                                                              "reduced (Levenberg-Marquardt, positions projected)"]
    assert res.cost["stages"][1]["status"] == "fell back"
    assert res.run.raw is not None and res.success, res.message  # at the constrained optimum (the active row held)
    s = np.array(res.positions["objective[0]"]["s"])
    assert np.all(np.diff(s) >= -1e-8) and abs(s[11] - s[10]) < 1e-6, s[9:13]


def test_the_reduced_route_with_sigma_estimated_and_its_figures(tmp_path, truth_curve, monkeypatch):
    """`birod fit` on the reduced route with one sigma estimated (no sigma column, positions given):
    exit 0, fit.json says the route, and the figures are drawn from its data terms (fit_report
    reads them as of an NLP). The estimate is within 3 SE of the truth, sigma within 3 sd of the
    noise (RSS / dof: 36 dof, sd 24 %), and the NLP route's estimate within 1e-2 SE (measured 6e-5
    here): IPOPT stops at tol 1e-8 on chi^2 / n in units of the data's extent (~1e-6), which left
    it 0.009 SE short of the optimum on a 40-point unknown-position case (the reduced RSS lower)."""
    sig = np.linspace(0.05, 1.0, 20)
    P = truth_curve(sig) + NOISE * np.random.default_rng(9).standard_normal((20, 2))
    write_points(tmp_path / "points.csv", P, s=sig)
    (tmp_path / "strip.yaml").write_text(SCENE)
    out = tmp_path / "o"
    assert main(["fit", str(tmp_path / "strip.yaml"), "--out", str(out), "-q"]) == 0
    rec = json.loads((out / "fit.json").read_text())
    assert rec["cost"]["route"] == "reduced" and (out / "fit_shape.png").is_file() and (out / "fitted.yaml").is_file()
    res = fit(strip(tmp_path))
    assert res.success and res.cost["route"] == "reduced", res.message
    assert np.all(np.abs(res.estimate - TRUTH) < 3 * res.se), (res.estimate - TRUTH) / res.se
    assert not res.sigma["given"] and abs(res.sigma["estimate"] / NOISE - 1) < 3 * np.sqrt(2 / res.dof)
    monkeypatch.setattr(fitting, "reduced_refusal", lambda *a: "the NLP route, for comparison")
    nlp = fit(strip(tmp_path))
    assert nlp.success and nlp.cost["route"] == "nlp", nlp.message
    assert np.all(np.abs(res.estimate - nlp.estimate) < 1e-2 * nlp.se), (res.estimate - nlp.estimate) / nlp.se


def test_a_measured_curvature_profile(tmp_path, truth_curve):
    """A curvature-profile data term (quantity: uhat2, the reference curvature, against s): 12
    noisy values recover the four segments within 3 standard errors; the curvature of a segment
    is local in its growth (E.6), so the covariance is near diagonal."""
    s = np.linspace(0.02, 0.98, 12)
    k = truth_curve(s, ("uhat2",))[:, 0] + 1e-3 * np.random.default_rng(5).standard_normal(12)
    np.savetxt(tmp_path / "kappa.csv", np.c_[s, k, np.full(12, 1e-3)], delimiter=",", header="s,uhat2,sigma",
               comments="", fmt="%.17g")
    res = fit(strip(tmp_path, SCENE.replace("file: points.csv}", "file: kappa.csv, quantity: uhat2}")))
    assert res.success, res.message
    assert np.all(np.abs(res.estimate - TRUTH) < 3 * res.se), (res.estimate - TRUTH) / res.se
    off = res.correlation - np.diag(np.diag(res.correlation))
    assert np.abs(off).max() < 0.05


def test_non_identifiable_directions_are_named(tmp_path, truth_curve):
    """Two exact null directions. (a) the growth 1 + ga + gb: only ga + gb is seen; (b) points on
    the first half of a free, unloaded strip: segments 3 and 4 (the second half) do not move them
    (the shape is local in the growth: the stress resultants vanish with no load). The singular
    values are reported, the warnings name the variables, their SE is infinite."""
    text = SCENE.replace("growth.plus.stretch: {profile: constant, segments: 4, lower: 0.8, upper: 1.25, start: 1.0}",
                         "ga: {lower: -0.2, upper: 0.2, start: 0.0}\n    gb: {lower: -0.2, upper: 0.2, start: 0.01}")
    text = text.replace("design:", "parameters: {ga: 0.0, gb: 0.0}\ngrowth: {plus: {stretch: 1 + ga + gb}}\ndesign:")
    sig = np.linspace(0.1, 1.0, 10)
    write_points(tmp_path / "points.csv", truth_curve(sig), s=sig, sigma=NOISE)
    res = fit(strip(tmp_path, text))
    assert res.singular[-1] < 1e-6
    assert any("ga and gb are not separately identifiable" in w for w in res.warnings), res.warnings
    assert np.all(np.isinf(res.se[:2]))
    # no covariance either (review: fit.json gave them 0.047 while calling them non-identifiable)
    assert np.all(np.isnan(res.covariance[:2, :])) and np.all(np.isnan(res.covariance[:, :2]))
    half = np.linspace(0.05, 0.45, 12)
    write_points(tmp_path / "points.csv", truth_curve(half), s=half, sigma=NOISE)
    (tmp_path / "strip.yaml").write_text(SCENE)
    out = tmp_path / "o"
    assert main(["fit", str(tmp_path / "strip.yaml"), "--out", str(out), "--no-plots", "-q"]) == 0
    rec = json.loads((out / "fit.json").read_text())
    assert rec["warnings"] == [w for w in rec["warnings"] if w.startswith(
        "segments 3 and 4 of growth.plus.stretch are not identifiable from the data, neither alone nor in any "
        "combination")] and rec["warnings"], rec["warnings"]
    assert min(rec["singular_values"]) < 1e-6
    se = [p["standard_error"] for p in rec["parameters"]]
    assert se[2] is None and se[3] is None and se[0] is not None and se[1] is not None
    for f in ("fit.json", "fitted.yaml", "solution.npz"):
        assert (out / f).is_file()


BAD = {  # name: (file text, line, column, what the message says)
    "too_few": ("x,y,s,sigma\n0.1,0.0,0.1,0.001\n0.2,0.0,0.2,0.001\n", 3, 1, "more residuals than unknowns"),
    "nan_row": ("x,y,s\n0.1,0.0,0.1\nnan,0.0,0.2\n0.3,0.0,0.3\n", 3, 1, "finite number"),
    "columns": ("x,y,s\n0.1,0.0,0.1\n0.2,0.0\n0.3,0.0,0.3\n", 3, 3, "3 columns"),
    "monotone": ("# photograph 1\nx,y,s\n0.1,0.0,0.1\n0.2,0.0,0.3\n0.3,0.0,0.2\n", 5, 3, "increasing"),
    "sigma": ("x,y,s,sigma\n0.1,0.0,0.1,0.001\n0.2,0.0,0.2,0.0\n0.3,0.0,0.3,0.001\n", 3, 4, "> 0"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_data_exit_2_located_nothing_written(tmp_path, capsys, case):
    text, line, col, says = BAD[case]
    (tmp_path / "strip.yaml").write_text(SCENE)
    (tmp_path / "bad.csv").write_text(text)
    out = tmp_path / "out"
    code = main(["fit", str(tmp_path / "strip.yaml"), "--data", str(tmp_path / "bad.csv"), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists(), err
    assert f"bad.csv:{line}:{col}:" in err and says in err and "Traceback" not in err, err


def test_helix_growth_and_glue_angle_from_a_rotated_3d_photograph(tmp_path):
    """3D (the issue's second case): the minus rod of configs/design-helix-3d.yaml (free-free,
    rigid glue) at g = 1.4, theta = 0.5, sampled at 60 marked points, rotated by the rotation
    vector r = (0.2, -0.3, 0.1) and shifted: g, theta and the motion come back within 3 SE. The
    fitted motion maps the data back, R^T (p - t0): Cayley's w = -tan(|r|/2) r / |r|."""
    text = (ROOT / "configs" / "design-helix-3d.yaml").read_text()
    text = text.replace("- {term: helix, radius: 1.5, pitch: 5.0}", "- {term: data, file: h.csv, rigid: true}")
    text = text.replace("start: [1.5, 0.6], scale: log}", "start: 1.3, scale: log}")
    text = text.replace("tolerance: 1.0e-10}", "tolerance: 1.0e-10, stability: off}")
    (tmp_path / "h.yaml").write_text(text)
    sc = load_scenes(tmp_path / "h.yaml")[0]
    _, prob, _, _ = design_problem(sc, parse_design(sc))
    f = prob.solve(p={"growth.plus.stretch": 1.4, "attachment.glue.rigid.theta": 0.5})
    s = np.linspace(0.0, 1.0, 60)
    C = np.array([sample_outputs(prob.model, f, s)[c] for c in ("x_minus", "y_minus", "z_minus")]).T
    r = np.array([0.2, -0.3, 0.1])
    R = Rotation.from_rotvec(r).as_matrix()
    t0 = np.array([0.5, -0.2, 0.3])
    P = (C + NOISE * np.random.default_rng(1).standard_normal(C.shape)) @ R.T + t0
    np.savetxt(tmp_path / "h.csv", np.c_[P, 6.0 * s, np.full(60, NOISE)], delimiter=",", header="x,y,z,s,sigma",
               comments="", fmt="%.17g")
    res = fit(sc)
    assert res.success, res.message
    angle = np.linalg.norm(r)
    truth = [1.4, 0.5, *(-np.tan(angle / 2) * r / angle), *(-R.T @ t0)]
    assert np.all(np.abs(res.estimate - truth) < 3 * res.se), (res.estimate - truth) / res.se


def test_a_locked_out_and_a_bad_profile_name_exit_2_nothing_written(tmp_path, capsys):
    """The run's hold on --out (post/rundir.py) as every command's; --profile naming no design
    variable fails before the fit, at the argument."""
    (tmp_path / "strip.yaml").write_text(SCENE)
    write_points(tmp_path / "points.csv", np.c_[np.linspace(0.1, 1, 8), np.zeros(8)], s=np.linspace(0.1, 1, 8),
                 sigma=NOISE)
    out = tmp_path / "o"
    out.mkdir()
    fd = os.open(out / ".birod.lock", os.O_RDWR | os.O_CREAT)
    os.write(fd, b"4242\n")
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        assert main(["fit", str(tmp_path / "strip.yaml"), "--out", str(out)]) == 2
    finally:
        os.close(fd)
    assert "another birod run (pid 4242)" in capsys.readouterr().err and os.listdir(out) == [".birod.lock"]
    bad = tmp_path / "bad"
    assert main(["fit", str(tmp_path / "strip.yaml"), "--out", str(bad), "--profile", "bogus"]) == 2
    err = capsys.readouterr().err
    assert "profile: expected a design variable: d_growth_plus_stretch_0" in err and not bad.exists(), err
