"""The NLP route of a fit with unknown positions and a rigid motion (issue 24) answers for the
model: its points on the fitted curve, its chi^2 the curve's, its estimate at the optimum.

The case: tests/test_fit.py's strip (4 plus-rod segments, 16 intervals of degree 3), 40 points of
its true centreline with noise 1e-3, photographed rotated by 0.3 rad and shifted (rigid: true, so
the NLP route: the reduced route refuses a rigid motion). References computed here, apart from the
fit: the fitted values solved again from a cold start, each data point (moved by the fitted rigid
motion) projected orthogonally on that curve (densely, then refined by a bounded scalar search).
"""
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from birod_ocp import fit, load_scenes
from birod_ocp.design import fitting
from birod_ocp.models.base import sample_outputs

from test_fit import NAMES, NOISE, SCENE, true_equilibrium, write_points

RIGID = SCENE.replace("file: points.csv}", "file: points.csv, rigid: true}")
M, THETA, SHIFT = 40, 0.3, np.array([0.2, -0.1])
DENSE = 20001
# a point on its own interval's polynomial is on the curve: its residual is the curve's to the equilibrium's
# continuity (solve.tolerance 1e-10 of the length = 1e-7 noise units) and the re-solve's difference (the same);
# a point on an extrapolated polynomial 0.005 h off its interval was off by ~0.03 noise units
RESIDUAL_TOL = 1e-5
# chi^2 on the projections: each projection refined to 1e-10 in sigma (xatol), its squared distance then exact
# to ~1e-12 (stationary in sigma); the NLP's positions are stationary too (its KKT residual ~1e-10):
# 1e-6 relative separates that from the 0.5 % the extrapolated polynomials cost
CHI2_TOL = 1e-6
POSITION_TOL = 1e-6   # sigma: the refined projection (1e-10) and the NLP's own stationarity (~1e-9); was 3e-4
STEP_SE = 1e-3        # the bar: the Gauss-Newton step from the optimum below 1e-3 standard errors


def _rotation(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """{sigma given / estimated: (FitResult, the fitted curve(sigma) -> (m, 2), the points in the data frame)}."""
    d = tmp_path_factory.mktemp("rigid")
    prob, tr = true_equilibrium(d)
    P = np.array([sample_outputs(prob.model, tr, np.linspace(0.05, 1.0, M))[c] for c in ("x", "y")]).T
    P = P + NOISE * np.random.default_rng(3).standard_normal((M, 2))
    pts = P @ _rotation(THETA).T + SHIFT
    out = {}
    for given in (True, False):
        write_points(d / "points.csv", pts, sigma=NOISE if given else None)
        (d / "strip.yaml").write_text(RIGID)
        res = fit(load_scenes(d / "strip.yaml")[0])
        assert res.success, res.message
        fwd = prob.solve(p={n: res.values[n] for n in NAMES})   # the fitted curve, solved cold apart from the fit
        assert fwd.success, fwd.message
        rows = [tuple(prob.model.bvp_cached.x_names).index(c) for c in ("x", "y")]
        out[given] = (res, lambda s, f=fwd: np.asarray(f.trajectory.x(np.atleast_1d(s)), float)[rows].T, pts)
    return out


def _model_frame(res, pts):
    i = res.names.index("objective[0].rigid.angle")
    a, t = res.estimate[i], res.estimate[i + 1:i + 3]
    return pts @ _rotation(a).T + t


def _weight(res, given):
    return NOISE if given else res.nlp.data[0].scale


def _projections(curve, q):
    """sigma (m,) of each point q (m, 2) projected orthogonally on curve: dense, then refined."""
    dense = np.linspace(0.0, 1.0, DENSE)
    cd = curve(dense)
    h = dense[1]
    out = []
    for p in q:
        k = int(np.argmin(((cd - p) ** 2).sum(1)))
        f = lambda s: float(((curve(s)[0] - p) ** 2).sum())
        out.append(minimize_scalar(f, bounds=(max(0.0, dense[k] - h), min(1.0, dense[k] + h)), method="bounded",
                                   options={"xatol": 1e-10}).x)
    return np.array(out)


@pytest.mark.parametrize("given", [True, False])
def test_every_point_is_evaluated_on_the_curve(case, given):
    """Each point's residual in the NLP is its residual on the fitted curve at its fitted position:
    every point lies in (or on the edge of) the interval whose polynomial carries it."""
    res, curve, pts = case[given]
    sig = np.array(res.positions["objective[0]"]["s"])        # L0- = 1: s = sigma
    r_nlp = np.array(res.residuals.fn(res.run.raw["x"])[0]).ravel().reshape(M, 2)
    r_curve = (curve(sig) - _model_frame(res, pts)) / _weight(res, given)
    assert np.max(np.abs(r_nlp - r_curve)) < RESIDUAL_TOL, np.max(np.abs(r_nlp - r_curve))


@pytest.mark.parametrize("given", [True, False])
def test_the_chi2_is_the_dense_projections(case, given):
    """The fit's chi^2 and positions are the orthogonal projections' on the fitted curve."""
    res, curve, pts = case[given]
    q = _model_frame(res, pts)
    proj = _projections(curve, q)
    chi2 = float((((curve(proj) - q) / _weight(res, given)) ** 2).sum())
    r = np.array(res.residuals.fn(res.run.raw["x"])[0]).ravel()
    assert abs(float(r @ r) - chi2) < CHI2_TOL * chi2, (float(r @ r), chi2)
    sig = np.array(res.positions["objective[0]"]["s"])
    assert np.max(np.abs(sig - proj)) < POSITION_TOL, np.max(np.abs(sig - proj))


def test_the_estimate_is_at_the_optimum(case):
    """The Gauss-Newton step from the returned estimate (the reduced Jacobian J along the
    equilibrium manifold, over every fitted unknown) is below 1e-3 of each one's standard error,
    sigma given and estimated: the reduced gradient J^T r vanishes in SE units (with sigma
    estimated, IPOPT's tol on the unscaled chi^2 / n ~ 1e-6 had stopped 0.24 SE short)."""
    for given in (True, False):
        res, _, _ = case[given]
        r, J = res.residuals.reduced_jacobian(res.run.raw["x"])
        n, p = J.shape
        s2 = 1.0 if given else float(r @ r) / (n - p)
        A = np.linalg.inv(J.T @ J)
        step = -A @ (J.T @ r)
        ratio = np.abs(step) / np.sqrt(s2 * np.diag(A))
        assert ratio.max() < STEP_SE, (given, ratio.max())
    for given in (True, False):   # fit.json's record of the checks (cost)
        c = case[given][0].cost
        assert c["step_se"] < STEP_SE and c["chi2_curve"] == pytest.approx(c["chi2_nlp"], rel=CHI2_TOL), c


def test_an_unsettled_or_unreproduced_fit_is_not_a_success(case, tmp_path, monkeypatch):
    """The checks behind the three tests above: with no re-assignment pass allowed (MAX_PASSES 2:
    the held NLP and the first free one) the points still outside make the fit
    `assignment_unsettled`; with the re-assignment skipped (as before it existed) the chi^2 on the
    extrapolated polynomials is not the curve's: `curve_mismatch`. Neither reports a success."""
    res, _, pts = case[True]
    write_points(tmp_path / "points.csv", pts, sigma=NOISE)
    (tmp_path / "strip.yaml").write_text(RIGID)
    sc = load_scenes(tmp_path / "strip.yaml")[0]
    monkeypatch.setattr(fitting, "MAX_PASSES", 2)
    short = fit(sc)
    assert short.status == "assignment_unsettled" and not short.success, short.message
    monkeypatch.setattr(fitting, "MAX_PASSES", 8)
    monkeypatch.setattr(fitting, "reassign", lambda *a: ({}, 0))
    skipped = fit(sc)
    assert skipped.status == "curve_mismatch" and not skipped.success, skipped.message
    c = skipped.cost
    assert abs(c["chi2_curve"] - c["chi2_nlp"]) > 100 * CHI2_TOL * c["chi2_nlp"], c
