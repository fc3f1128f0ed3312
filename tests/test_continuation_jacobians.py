"""The continuation kernels' Jacobians (continuation/path.py): G_V from the Newton system's
buffered Jacobian and G_lam from parameter_derivative are the transcription's equality_jacobian
(CasADi's own reverse/forward AD of the NLP graph, returned as DMs: the route they replace), and a
sweep walked with them visits the same points with the same events as one walked with the DMs."""
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sps

from birod_ocp import Problem, load_scenes
from birod_ocp.continuation import path as path_mod
from birod_ocp.continuation.linalg import Factor, bordered
from birod_ocp.continuation.path import ParameterPath, ScenePath
from birod_ocp.scene.parameters import TIME
from birod_ocp.sweep import run_sweep
from tolerances import CLOSED_FORM_RTOL

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
# the same derivatives of the same graph by two CasADi Functions (Newton's, assembled from the
# one-interval SX Jacobian, and ca.jacobian of the NLP's MX graph): equal to a few ulps of the
# largest entry (measured: bitwise equal on both scenes); 1e-10 leaves room for a reordered sum
JAC_RTOL = 1e-10
# two sweeps whose predictions agree to round-off, each point converged to SOLVE_TOL residuals:
# the points agree to ~cond(G_V) SOLVE_TOL (cond ~1e2 here), as CLOSED_FORM_RTOL argues
POINT_RTOL = CLOSED_FORM_RTOL


def scene(name, *overrides):
    return load_scenes(CONFIGS / f"{name}.yaml", overrides=list(overrides))[0]


def dm_jacobians(problem, index, x, p):
    """The replaced route: (dg/dV as scipy CSC, dg/dP[:, index]) from equality_jacobian's DMs."""
    GV, GP = problem.solver.tr.equality_jacobian()(x, p)
    return sps.csc_matrix(GV.sparse()), np.array(GP.full(), float)[:, index]


def relative(a, b) -> float:
    return float(abs(a - b).max() / abs(b).max())


@pytest.mark.parametrize("name, overrides, lam, bend", [  # lam: the scene's growth.time; bend: 1.1 rods.plus's
    ("sweep-buckling", (), 0.0, 0.022),                             # planar
    ("sweep-pitchfork-3d", ("solve.intervals=8",), 1.0, 1.1),       # spatial
    ("sweep-buckling", ("solve.method=ipopt",), 0.0, 0.022),        # no Newton system: the DM route
])
def test_path_jacobians_equal_the_dm_route(name, overrides, lam, bend):
    prob = Problem(scene(name, *overrides))
    res = prob.solve()
    assert res.success, res.message
    path = ParameterPath(prob, TIME)
    # a generic point near the solution (a straight rod's symmetry zeroes entries of both)
    x = res.raw["x"] + 0.01 * np.random.default_rng(0).standard_normal(res.raw["x"].size)
    p = path.p_vector(lam)
    GV, Gl = path.jacobians(x, lam)
    GV_ref, Gl_ref = dm_jacobians(prob, path.index, x, p)
    assert sps.issparse(GV) and GV.format == "csc" and GV.shape == GV_ref.shape == (prob.solver.tr.nv,) * 2
    assert (prob.solver.newton is None) == ("solve.method=ipopt" in overrides)
    assert np.abs(Gl_ref).max() > 0 and relative(GV, GV_ref) <= JAC_RTOL and relative(Gl, Gl_ref) <= JAC_RTOL
    # what the kernels make of them: the tangent, the bordered system's determinant sign
    tan, tan_ref = Factor(GV).solve(Gl), Factor(GV_ref).solve(Gl_ref)
    assert relative(tan, tan_ref) <= JAC_RTOL * 1e2  # cond(G_V) ~1e2 times the entries' difference
    b = np.r_[np.ones(GV.shape[0]), 1.0]
    assert Factor(bordered(GV, Gl, b[:-1], 1.0)).sign == Factor(bordered(GV_ref, Gl_ref, b[:-1], 1.0)).sign
    # the scene-value path: G_V of the problem built at its value
    sp = ScenePath(prob.scene, "rods.plus.stiffness.bend", Problem)
    sprob = sp.problem_at(bend)
    GVs, none = sp.jacobians(x, bend)
    assert none is None and relative(GVs, dm_jacobians(sprob, path.index, x, sprob.parameters())[0]) <= JAC_RTOL


def sweep_points(res):
    return [(s.parameter, s.branch, np.asarray(s.result.raw["x"], float)) for s in res.steps]


def old_route(monkeypatch):
    """path.jacobians and the factor's fallback as they were: the DMs of equality_jacobian."""
    monkeypatch.setattr(path_mod, "state_jacobian",
                        lambda problem, x, p: problem.solver.tr.equality_jacobian()(x, p)[0])
    monkeypatch.setattr(ParameterPath, "jacobians", lambda self, x, lam: dm_jacobians(
        self.problem, self.index, x, self.p_vector(lam)))


@pytest.mark.parametrize("name, kw", [
    ("sweep-snap-arch", {"stop": 1.2, "steps": 4}),                           # arclength: a tangent a step
    ("sweep-buckling", {"stop": 4.5, "steps": 9, "switch_branches": False}),  # natural, its branch point
])
def test_a_sweep_visits_the_same_points_as_on_the_dm_route(monkeypatch, name, kw):
    new = run_sweep(scene(name), **kw)
    with monkeypatch.context() as m:
        old_route(m)
        ref = run_sweep(scene(name), **kw)
    assert new.success and ref.success and len(new.steps) == len(ref.steps) >= 5
    scale = max(np.abs(x).max() for _, _, x in sweep_points(ref))
    for (lam, br, x), (lam_r, br_r, x_r) in zip(sweep_points(new), sweep_points(ref)):
        assert br == br_r and abs(lam - lam_r) <= POINT_RTOL * max(1.0, abs(lam_r))
        assert np.abs(x - x_r).max() <= POINT_RTOL * scale
    ev, ev_r = ([(e["type"], e["parameter"]) for e in r.events] for r in (new, ref))
    assert [t for t, _ in ev] == [t for t, _ in ev_r]
    assert all(abs(a - b) <= POINT_RTOL * max(1.0, abs(b)) for (_, a), (_, b) in zip(ev, ev_r))
