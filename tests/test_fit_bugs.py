"""Three bugs of `birod fit` / fit() and the design engine (issue 24), each test failing on the
code before its fix:

1. plus-rod data with a gluing map that is not proportional: a point at the plus rod's s is
   the model's point at sigma = G0^-1(s) / L0- (was s / L0+);
2. a start whose forward solve fails: a failed FitResult / DesignResult (status start_failed,
   the reason), `birod fit` / `birod design` exit 1 with the reason and only the report written
   (was a RuntimeError traceback);
3. DesignNLP keeps no bounds between runs: each run's KKT check is its own (run.bounds);
4. the NLP a reduced fit falls back to scales its objective by the last Levenberg-Marquardt
   chi^2 (was the held stage's, at the chord's positions, before the reduced route's steps);
5. the optimum check at an active ordering row (two points held at one position) takes the step
   the row allows (was the unconstrained one: 4.1 SE across the row, a false optimum_not_reached).
"""
import json
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats
from test_fit import NAMES, NOISE, SCENE, TRUTH, strip, true_equilibrium, write_points

from birod_ocp import fit, load_scenes
from birod_ocp.cli import main
from birod_ocp.design import fitting
from birod_ocp.design.assigned import STEP_SE, gauss_newton_se
from birod_ocp.design.dataterm import read_term_data, reference_sigma
from birod_ocp.design.fitting import FIT_IPOPT
from birod_ocp.design.nlp import DesignNLP
from birod_ocp.design.run import design, design_problem
from birod_ocp.design.spec import parse_design
from birod_ocp.models.base import sample_outputs

GLUING = "s0 + 0.3*s0*(1 - s0)"     # G0(0) = 0, G0(1) = 1 = L0+, G0' in [0.7, 1.3]: far from proportional
GLUED = SCENE.replace("attachment: {distance: 0.05, centreline: 0.5}",
                      f"attachment: {{distance: 0.05, centreline: 0.5, gluing: {GLUING}}}") \
    .replace("file: points.csv}", "file: points.csv, rod: plus}")
# a start that cannot solve: IPOPT alone (no Newton, no homotopy) allowed one iteration from the straight
# guess at a 20 % growth
FAILING = SCENE.replace("stability: off}", "stability: off, max_iter: 1, homotopy: off, method: ipopt}") \
    .replace("start: 1.0}", "start: 1.2}")
SAYS = "the forward solve at the start did not succeed"


def cli(*args):
    """`birod ARGS` in a child process (a traceback is seen as such)."""
    return subprocess.run([sys.executable, "-m", "birod_ocp.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=600)


def scene(tmp_path, text):
    (tmp_path / "strip.yaml").write_text(text)
    return load_scenes(tmp_path / "strip.yaml")[0]


# -- 1. plus-rod data and the gluing map -------------------------------------------------------------------
@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    """(directory, the design Problem, the true equilibrium) of the strip glued by GLUING."""
    d = tmp_path_factory.mktemp("glued")
    sc = scene(d, GLUED)
    _, prob, _, _ = design_problem(sc, parse_design(sc))
    res = prob.solve(p=dict(zip(NAMES, TRUTH)))
    assert res.success, res.message
    return d, prob, res


def test_plus_rod_points_with_a_gluing_map_recover_the_truth(glued):
    """Data made by the forward map: the plus rod's point paired with the minus rod's sigma is its
    material point s = G0(L0- sigma). Placed by the inverse, the fit recovers the growth within 3
    SE, and the weighted residuals at the truth are the noise: their sum of squares a chi^2 with 40
    degrees of freedom, within its 0.1 % and 99.9 % quantiles (17.9, 73.4). The old code compared
    the plus rod's point at sigma = s / L0+: 0.07 of the rod off mid-way, ~40 sigma per point."""
    d, prob, res = glued
    sig = np.linspace(0.05, 1.0, 20)
    out = sample_outputs(prob.model, res, sig)
    P = np.c_[out["x_plus"], out["y_plus"]] + NOISE * np.random.default_rng(0).standard_normal((20, 2))
    write_points(d / "points.csv", P, s=sig + 0.3 * sig * (1 - sig), sigma=NOISE)
    r = fit(load_scenes(d / "strip.yaml")[0])
    assert r.success, r.message
    assert np.all(np.abs(r.estimate - TRUTH) < 3 * r.se), (r.estimate - TRUTH) / r.se
    chi2 = float(np.sum(r.residuals.at(TRUTH, []) ** 2))
    assert stats.chi2.ppf(0.001, 40) < chi2 < stats.chi2.ppf(0.999, 40), chi2


def test_unknown_plus_rod_positions_are_reported_in_the_datas_arc_length(glued, tmp_path):
    """Unknown positions on the plus rod glued by GLUING: fit.json's positions are the plus rod's arc
    lengths s = G0(L0- sigma) of the points, within 4 of their SE of the s the data were made at
    (40 positions: the largest of 40 |z| stays below 4 with probability 0.997), and their SE is
    sigma's scaled by dG0/ds0. Was: s = sigma L0+, off by up to 0.075 (~0.3 sigma (1 - sigma)), far
    beyond the SE."""
    d, prob, res = glued
    sig = np.linspace(0.05, 1.0, 20)
    out = sample_outputs(prob.model, res, sig)
    P = np.c_[out["x_plus"], out["y_plus"]] + NOISE * np.random.default_rng(2).standard_normal((20, 2))
    write_points(tmp_path / "points.csv", P, sigma=NOISE)
    (tmp_path / "strip.yaml").write_text(GLUED)
    r = fit(load_scenes(tmp_path / "strip.yaml")[0])
    assert r.success, r.message
    pos = next(iter(r.to_dict()["positions"].values()))
    s, se = np.array(pos["s"]), np.array([np.nan if v is None else v for v in pos["standard_error"]])
    truth = sig + 0.3 * sig * (1 - sig)
    ok = np.isfinite(se) & (se > 0)
    assert ok.sum() >= 15 and np.all(np.abs(s[ok] - truth[ok]) < 4 * se[ok]), (s - truth) / se


def test_reference_sigma_inverts_the_gluing_map(glued, tmp_path):
    """sigma of a plus-rod s: G0(L0- sigma) = s to rounding (bisection to 2^-60 of a grid cell;
    1e-13 leaves rounding room); minus rod and birod s / L0-; proportional gluing with L0+ = 1.5
    L0-: s / L0+, the old formula, where it was right."""
    d, prob, _ = glued
    sig = np.concatenate([[0.0], np.sort(np.random.default_rng(1).uniform(size=50)), [1.0]])
    s = sig + 0.3 * sig * (1 - sig)
    write_points(tmp_path / "p.csv", np.zeros((52, 2)), s=s)
    spec = parse_design(load_scenes(d / "strip.yaml")[0])
    at, t = spec.objective[0]
    data = read_term_data(at, {**t, "file": str(tmp_path / "p.csv")}, prob, prob.spec.centrelines, (), None)
    assert np.abs(reference_sigma(prob, "plus", data) - sig).max() < 1e-13
    assert np.array_equal(reference_sigma(prob, "minus", data), s)
    long = SCENE.replace("plus: {length: 1.0", "plus: {length: 1.5")
    sc = scene(tmp_path, long)
    _, prob2, _, _ = design_problem(sc, parse_design(sc))
    write_points(tmp_path / "p.csv", np.zeros((52, 2)), s=1.5 * sig)
    data = read_term_data(at, {**t, "file": str(tmp_path / "p.csv")}, prob2, prob2.spec.centrelines, (), None)
    assert np.abs(reference_sigma(prob2, "plus", data) - sig).max() < 1e-13


def test_a_gluing_map_that_jumps_over_a_data_point_exit_2_located(tmp_path, capsys):
    """G0 = 0.8 s0 + 0.2 step(s0 - 0.5) is increasing (the scene accepts it) but reaches no s in
    (0.4, 0.6]: a plus-rod point at s = 0.5 has no material point; exit 2 at its line, nothing written."""
    text = GLUED.replace(GLUING, "0.8*s0 + 0.2*step(s0 - 0.5)")
    (tmp_path / "strip.yaml").write_text(text)
    s = np.array([0.1, 0.3, 0.5, 0.7, 0.9])
    write_points(tmp_path / "points.csv", np.c_[s, np.zeros(5)], s=s, sigma=NOISE)
    out = tmp_path / "out"
    assert main(["fit", str(tmp_path / "strip.yaml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "points.csv:4:" in err and "s: expected an arc length the gluing map G0" in err, err
    assert not out.exists()


# -- 2. a start that does not solve ---------------------------------------------------------------------
ROUTES = {  # the fit's two first stages: Gauss-Newton at held positions (heldfit.py), an NLP (rigid motion)
    "held": FAILING,
    "nlp": FAILING.replace("file: points.csv}", "file: points.csv, rigid: true}"),
}


def _points(tmp_path, s=False):
    sig = np.linspace(0.05, 1.0, 20)
    write_points(tmp_path / "points.csv", np.c_[sig, 0.01 * sig ** 2], s=sig if s else None, sigma=NOISE)


@pytest.mark.parametrize("route", sorted(ROUTES))
def test_fit_with_a_failing_start_is_a_failed_result(tmp_path, route):
    """fit(): a FitResult, status start_failed with the forward solve's reason, no values."""
    _points(tmp_path)
    res = fit(scene(tmp_path, ROUTES[route]))
    assert (res.status, res.success, res.values) == ("start_failed", False, {})
    assert SAYS in res.message and "(max_iter)" in res.message, res.message


@pytest.mark.parametrize("route", sorted(ROUTES))
def test_birod_fit_with_a_failing_start_exit_1_report_only(tmp_path, route):
    """`birod fit`: exit 1, the reason on stderr, no traceback; written: fit.json (the failure) and
    the manifest, as `birod design` writes its design.json on failure; no fitted scene or solution."""
    _points(tmp_path)
    (tmp_path / "strip.yaml").write_text(ROUTES[route])
    out = tmp_path / "out"
    p = cli("fit", tmp_path / "strip.yaml", "--out", out)
    assert p.returncode == 1, p.stderr
    assert "Traceback" not in p.stderr and f"fit failed: {SAYS}" in p.stderr, p.stderr
    assert sorted(f.name for f in out.iterdir()) == ["fit.json", "manifest.json"]
    rec = json.loads((out / "fit.json").read_text())
    assert rec["status"] == "start_failed" and not rec["success"] and SAYS in rec["message"]


def test_birod_design_with_a_failing_start_exit_1(tmp_path):
    """`birod design` had the same hole (a data term with unknown positions: DesignNLP solved the
    start to place them and raised): exit 1 with the reason, design.json says start_failed; the
    Python API's DesignResult likewise."""
    _points(tmp_path)
    (tmp_path / "strip.yaml").write_text(ROUTES["nlp"])
    out = tmp_path / "out"
    p = cli("design", tmp_path / "strip.yaml", "--out", out, "--no-plots")
    assert p.returncode == 1, p.stderr
    assert "Traceback" not in p.stderr and f"design failed: {SAYS}" in p.stderr, p.stderr
    assert json.loads((out / "design.json").read_text())["status"] == "start_failed"
    assert not (out / "designed.yaml").exists()  # nothing was designed: no scene "with the design values"
    res = design(load_scenes(tmp_path / "strip.yaml")[0])
    assert (res.status, res.success) == ("start_failed", False) and SAYS in res.message


# -- 3. each run's own bounds ---------------------------------------------------------------------------
def test_two_runs_with_different_bounds_each_their_own_kkt_check(tmp_path):
    """A profile point (segment 1 held 0.01 off its estimate, ~20 SE) then a free run of the same
    DesignNLP: each run carries the bounds it was solved with; re-checked (kkt_of) after the other
    run, each KKT residual is its own. The check needs the right bounds: the held run's point under
    the free run's bounds leaves segment 1's multiplier inadmissible (an inactive bound), a
    residual O(1) where its own is at IPOPT's tolerance."""
    sig = np.linspace(0.05, 1.0, 20)
    sc = scene(tmp_path, SCENE)
    _, prob, fail, cold = design_problem(sc, parse_design(sc))
    f = prob.solve(p=dict(zip(NAMES, TRUTH)))
    write_points(tmp_path / "points.csv", np.array([sample_outputs(prob.model, f, sig)[c] for c in ("x", "y")]).T,
                 s=sig, sigma=NOISE)
    spec = parse_design(sc)
    dn = DesignNLP(prob, spec, fail, cold, ipopt=FIT_IPOPT)
    held = dn.run([TRUTH[0] + 0.01, *TRUTH[1:]], fixed=(0,), verify=False)
    free = dn.run(list(TRUTH), verify=False)
    assert held.status == free.status == "success", (held.message, free.message)
    assert held.bounds[0][dn.tr.nv] == held.bounds[1][dn.tr.nv] and free.bounds[0][dn.tr.nv] < free.bounds[1][dn.tr.nv]
    assert dn.kkt_of(held) == held.kkt_residual <= spec.kkt_tolerance
    assert dn.kkt_of(free) == free.kkt_residual <= spec.kkt_tolerance
    x, lg, lx = held.raw["x"], held.raw["lam_g"], held.raw["lam_x"]
    assert dn._kkt(x, lg, lx, free.bounds, held.grad_scale) > 1e3 * spec.kkt_tolerance


SWAPPED_POINTS = 40


def swapped_points(tmp_path, sigma=None):
    """(problem, true equilibrium): SWAPPED_POINTS noisy points of the true shape with points 10 and 11 swapped
    (their unknown positions would run backwards), written to tmp_path/points.csv."""
    (tmp_path / "truth").mkdir()
    prob, truth = true_equilibrium(tmp_path / "truth")
    m = SWAPPED_POINTS
    P = np.array([sample_outputs(prob.model, truth, np.linspace(0.05, 1.0, m))[c] for c in ("x", "y")]).T
    P = P + NOISE * np.random.default_rng(4).standard_normal((m, 2))
    P[[10, 11]] = P[[11, 10]]
    write_points(tmp_path / "points.csv", P, sigma=sigma)
    return prob, truth


def test_the_fallback_nlp_is_scaled_by_the_last_levenberg_marquardt_chi2(tmp_path, monkeypatch):
    """Two points swapped in the file (test_fit's non-monotone case), sigma estimated: the reduced
    route's projections run backwards, it falls back to the NLP, whose objective chi^2 / n (in units
    of the data's extent, ~1e-6) IPOPT sees scaled by 1 / (chi^2 / n) at the NLP's start (fitting.py's
    FIT_IPOPT note). That start is the reduced route's last iterate: its scale is the last
    Levenberg-Marquardt chi^2 (measured here 2.7e-4 of the held stage's, whose points sat at the chord's
    positions); the factor is compared to rounding (1e-12 relative: the same floats). Scaled by the held
    stage's, the NLP took 12 IPOPT iterations to the same optimum, 8 here."""
    prob, res = swapped_points(tmp_path)
    seen = []

    class Recorded(DesignNLP):
        def __init__(self, *a, **kw):
            seen.append(kw.get("ipopt"))
            super().__init__(*a, **kw)

    monkeypatch.setattr(fitting, "DesignNLP", Recorded)
    fitted = fit(strip(tmp_path))
    held, lm = fitted.cost["stages"][:2]
    assert fitted.cost["route"] == "nlp" and "not monotone" in fitted.cost["route_reason"], fitted.cost
    assert lm["status"] == "fell back" and not fitted.sigma["given"], lm
    scale = seen[0]["obj_scaling_factor"]
    assert abs(scale * lm["chi2"][-1] / fitted.n_residuals - 1) < 1e-12, (scale, lm["chi2"], held["chi2"])
    assert fitted.success, fitted.message   # at its constrained optimum (the active row's step: bug 5)


def test_the_optimum_check_respects_an_active_ordering_row(tmp_path):
    """Two points swapped in the file (test_fit's non-monotone case, sigma given): the NLP holds
    them at one position (sigma_12 >= sigma_11 active) and is at the constrained optimum, which the
    optimum check (design/assigned.py gauss_newton_se) now confirms: success (it reported a
    4.1 SE Gauss-Newton step across the row, optimum_not_reached). Independently, chi^2 by forward
    solves (Residuals.at) around the estimate: along each design variable and the pair moved
    together (the directions the row allows both ways, the others held) the minimum of the
    parabola through +-1 SE is within 1e-2 SE of the estimate (measured <= 1e-3: the cubic term over
    +-1 SE; IPOPT's stop ~1e-5 SE, fitting.py's FIT_IPOPT note); parting the pair (the one way the
    row allows) raises chi^2 at first order: more than 0.1 at 0.1 SE (measured 3.7; at an optimum
    the row does not hold it would fall, or rise by its curvature only, ~0.01). The error bars are
    the fit's with the row held (the pair's one shared position: 1 / sqrt 2 of a lone point's; they
    were the unconstrained fit's, as if free)."""
    prob, truth = swapped_points(tmp_path, sigma=NOISE)
    m = SWAPPED_POINTS
    res = fit(strip(tmp_path))
    assert res.cost["route"] == "nlp" and "not monotone" in res.cost["route_reason"], res.cost
    assert res.success and res.status == "success", res.message
    assert res.step_se <= STEP_SE, res.step_se
    dn = res.nlp
    sig = res.run.raw["x"][dn.tr.nv + dn.nq + dn.ne:]
    assert abs(sig[11] - sig[10]) < 1e-6, sig[9:13]                  # the row active
    vals = np.array([res.run.values[n] for n, *_ in dn.slots])

    def chi2(dv, ds):
        r = res.residuals.at(vals + dv, sig + ds)
        return float(r @ r)

    c0 = chi2(0.0, 0.0)
    se_pair = np.hypot(*res.full_se[dn.nq + 10:dn.nq + 12]) / np.sqrt(2)
    steps = [(np.eye(dn.nq)[j] * res.se[j], 0.0) for j in range(dn.nq)]
    steps.append((0.0, se_pair * (np.arange(m) == 10) + se_pair * (np.arange(m) == 11)))
    for dv, ds in steps:
        up, down = chi2(dv, ds), chi2(-dv, -ds)
        curv = up - 2 * c0 + down                                    # chi^2'' h^2
        offset = (down - up) / (2 * curv)                             # the parabola's minimum, in units of h
        assert curv > 0 and abs(offset) * np.sqrt(curv / 2) < 1e-2, (up, c0, down)
    part = 0.1 * se_pair * ((np.arange(m) == 11).astype(float) - (np.arange(m) == 10))
    assert chi2(0.0, part) - c0 > 0.1, chi2(0.0, part) - c0
    # the error bars are the fit's with the row held: the pair's one shared position (its two columns
    # summed; sigma given, Cov = (J^T J)^-1), to rounding (1e-8 relative: one inverse of a 43-column J);
    # said in a warning naming the two points
    J = res.jacobian.copy()
    a, b = dn.nq + 10, dn.nq + 11
    J[:, a] += J[:, b]
    Jm = np.delete(J, b, axis=1)
    ref = np.sqrt(np.diag(np.linalg.inv(Jm.T @ Jm)))
    assert np.allclose(res.full_se[[a, b]], ref[a], rtol=1e-8), (res.full_se[[a, b]], ref[a])
    assert np.allclose(res.se, ref[:dn.nq], rtol=1e-8), (res.se, ref[:dn.nq])
    assert any("point 11 " in w and "point 12 " in w and "held by 1 active" in w for w in res.warnings), res.warnings


def test_the_constrained_step_and_a_wrongly_active_row():
    """gauss_newton_se on chi^2 = |r + d|^2 (J = I, s2 = 1: the step -r, SE 1 in each unknown) with
    the row d_0 >= 0 given as active, by hand: r = (1, 0) wants d_0 = -1, across the row: it holds
    (multiplier +1), the constrained step 0; r = (-1, 0) wants d_0 = +1, into its feasible side (the
    multiplier -1): the row is released and the step is 1 SE. Exact in floating point (2 x 2)."""
    J, row, free = np.eye(2), np.array([[1.0, 0.0]]), np.ones(2, bool)
    step, held = gauss_newton_se(np.array([1.0, 0.0]), J, 1.0, free, row)
    assert step == pytest.approx(0.0, abs=1e-15) and held.tolist() == [True]
    step, held = gauss_newton_se(np.array([-1.0, 0.0]), J, 1.0, free, row)
    assert step == pytest.approx(1.0, rel=1e-15) and held.tolist() == [False]
    step, held = gauss_newton_se(np.array([-1.0, 0.0]), J, 1.0, free, row, equal=np.array([True]))
    assert step == pytest.approx(0.0, abs=1e-15) and held.tolist() == [True]   # an equality is never released
