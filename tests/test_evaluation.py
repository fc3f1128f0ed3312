"""Issue 31 item 4: one evaluation per solution, and the sweep's determinant test on Newton's LU.

The solver's one CasADi call (colloc/evaluation.py) gives the residual check, the error estimate
and the samples the summary and the balance check read; each is compared here with the separate
route it replaced (numpy interpolation, models.base.sample_outputs, Transcription.residual_fn).
Tolerances: the same quantities through the same CasADi Functions, only the interpolation's
summation order can differ (a sparse product against numpy's einsum): a few ulps of the values,
1e-12 relative with an absolute floor of 1e-12 of the output's own scale is far above that and far
below any wrong point, name or row (O(1) of the scale). The error estimate of a well-resolved
solution is itself rounding noise (1e-14 .. 1e-12), where the summation order shows: compared to
1e-11 absolute, still 1e4 below the estimates of a coarse mesh it must rank (test_accuracy).
"""
from pathlib import Path

import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.colloc.evaluation import defect_points
from birod_ocp.models.base import sample_outputs
from birod_ocp.continuation.linalg import Factor
from birod_ocp.continuation.natural import det_test
from birod_ocp.continuation.path import ParameterPath
from birod_ocp.continuation.guard import signed_sigma

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SAMPLE_RTOL = 1e-12   # see the module docstring: a few ulps, summation order only
ESTIMATE_ATOL = 1e-11


def _close(a, b, rtol=SAMPLE_RTOL):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.abs(b).max(initial=0.0), 1.0)
    return np.abs(a - b).max(initial=0.0) <= rtol * scale


@pytest.mark.parametrize("name, overrides", [
    ("sweep-bimetal", ["growth.time=120.0"]),   # planar, two algebraic unknowns
    ("timoshenko-bimetal", []),                 # planar
    ("fig14-hill-shapes", []),                  # spatial
    (None, []),                                 # the line model's default scene
])
def test_one_evaluation_matches_the_separate_routes(name, overrides):
    if name is None:
        from birod_ocp.cli_common import default_scene_text
        from birod_ocp.scene.loader import load_scene_text

        sc = load_scene_text(default_scene_text())[0]
    else:
        sc = load_scenes(CONFIGS / f"{name}.yaml", overrides=["solve.stability=off", *overrides])[0]
    prob = Problem(sc)
    res = prob.solve(estimate="defect")
    assert res.success, res.message
    model, solver = prob.model, prob.solver
    # the probes the summary and the balance check read, against sample_outputs at their points
    assert set(res.samples) == {pr.name for pr in solver.probes} == {"summary", "balance"}
    for pr in solver.probes:
        sig = pr.points(res.trajectory.mesh) if callable(pr.points) else pr.points
        ref = sample_outputs(model, res, np.asarray(sig), tuple(k for k, _, _ in pr.layout))
        assert set(ref) == set(res.samples[pr.name])
        for k, v in ref.items():
            assert _close(res.samples[pr.name][k], v), (pr.name, k)
    # the residual blocks: Transcription.residual_fn at the same point
    blocks = solver.tr.residual_fn(V=res.raw["x"], P=res.p)
    assert list(res.residuals) == list(blocks)
    for k, v in blocks.items():
        assert res.residuals[k] == float(np.abs(np.array(v)).max(initial=0.0)), k
    # the error estimate: the defect of the numpy-interpolated polynomials (the former route)
    b, d, mesh, traj = solver.bvp, solver.scheme.degree, solver.tr.mesh, res.trajectory
    s = defect_points(mesh, d)
    f, _ = solver._fh.map(s.size)(traj.x(s), traj.z(s), np.tile(traj.w.reshape(-1, 1), (1, s.size)),
                                  b.p_at(res.p, s), s)
    delta = np.abs(traj.x(s, derivative=True) - np.array(f)) / b.x_scale[:, None]
    est = (delta.reshape(b.nx, -1, d + 1).max(axis=2) * np.diff(mesh)[None, :]).sum(axis=1).max()
    assert abs(res.error_estimate - est) <= ESTIMATE_ATOL
    # the trajectories: Transcription.unpack
    for a, ref in zip((traj.Xc, traj.Zc, traj.XN, traj.w), solver.tr.unpack(res.raw["x"])):
        assert np.array_equal(a, ref)
    # the summary read from the samples equals the one sampled afresh
    fresh = model.summary(res.replace(samples=None))
    assert fresh.keys() == res.summary.keys() - {"stability"}  # the stability block is Problem's
    for k in fresh:
        a, b = res.summary[k], fresh[k]
        assert _close(np.ravel(a) if not isinstance(a, dict) else list(a.values()),
                      np.ravel(b) if not isinstance(b, dict) else list(b.values())), k


def test_det_test_reads_newtons_factor_without_refactorising(monkeypatch):
    """A sweep step's solve keeps Newton's SuperLU of G_V at the converged point; det_test reads the
    sign and the signed smallest singular value from it (no new Jacobian, no new LU), equal to a
    fresh factorisation of the automatic Jacobian: the same sign, sigma to 1e-9 relative (two LUs
    of one matrix with different pivot orders; sigma_min ~ 1e-3 of max|G_V| here)."""
    sc = load_scenes(CONFIGS / "sweep-buckling.yaml", overrides=["solve.stability=off"])[0]
    prob = Problem(sc)
    path = ParameterPath(prob, "t")
    start, _ = path.solve(1.0)
    for lam in (3.0, 3.5):  # either side of the branch point t* = 3.257 (test_sweep)
        res, _ = path.solve(lam, start)
        assert res.success and res.method == "newton"
        x = res.raw["x"]
        fresh = Factor(path.jacobians(x, lam)[0])
        kept = prob.solver.newton.factor_at(x, path.p_vector(lam))
        assert kept is not None
        with monkeypatch.context() as m:
            m.setattr(path, "jacobians", lambda *a: pytest.fail("det_test built a new Jacobian"))
            sign, sigma = det_test(path, x, lam)
        assert sign == fresh.sign and abs(sigma - signed_sigma(fresh)) <= 1e-9 * abs(sigma)
        assert Factor(*kept).logabsdet == pytest.approx(fresh.logabsdet, rel=1e-12, abs=1e-9)
        start = res
    # det G_V changes sign across the branch point, as the fresh factorisations say
    s3, _ = det_test(path, path.solve(3.0, start)[0].raw["x"], 3.0)
    s35, _ = det_test(path, path.solve(3.5, start)[0].raw["x"], 3.5)
    assert s3 == -s35
    # another point than the one Newton converged to: no kept factor, a new one
    assert prob.solver.newton.factor_at(x + 1e-9, path.p_vector(3.5)) is None
