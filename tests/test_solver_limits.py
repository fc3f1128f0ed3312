"""Solver limits (issue 6, item 12): IPOPT's own 'converged' is trusted only when the unscaled
residual check passes; max_iter is reported as such."""
import numpy as np
import pytest

from birod_ocp.problem import Problem
from birod_ocp.result import classify
from birod_ocp.scene import load_scene_text

TOL = 1e-10  # the scene's solve.tolerance


def loaded_cantilever(ipopt="{}", extra=""):
    """A ~60 degree tip-loaded planar cantilever (tests/test_planar.py, vs scipy there), solved by
    IPOPT (solve.method ipopt): these tests are about IPOPT's statuses (Newton's: test_newton.py)."""
    return load_scene_text(f"""
model: planar
rods:
  minus: {{length: 1.0, stiffness: {{stretch: 10.0, bend: 0.01}}}}
  plus: {{length: 1.0, stiffness: {{stretch: 20.0, bend: 0.03}}}}
attachment: {{distance: 0.1}}
boundary: {{start: clamped, end: {{force: [0.0, -0.3]}}}}
solve: {{degree: 4, intervals: 40, tolerance: {TOL}, homotopy: off, method: ipopt, ipopt: {ipopt}{extra}}}
""")[0]


def test_acceptable_level_with_small_residuals_is_success():
    """tol = 1e-30 cannot be met; after one acceptable iterate (acceptable_tol = the scene's
    tolerance, set by the solver) IPOPT stops 'acceptable': Newton has converged by then, so
    the residual check passes and the result is trusted."""
    res = Problem(loaded_cantilever("{tol: 1.0e-30, acceptable_iter: 1}")).solve()
    assert res.ipopt_status == "Solved_To_Acceptable_Level"
    assert res.success and res.status == "success" and res.max_residual <= TOL
    assert "acceptable" in res.message
    ref = Problem(loaded_cantilever()).solve()  # the same state as a full convergence
    assert ref.ipopt_status == "Solve_Succeeded"
    assert np.allclose(res.summary["end_position"], ref.summary["end_position"], atol=1e-9)


def test_acceptable_level_with_large_residuals_is_not_success():
    """A loose acceptable level (1e-2 / 1e-1) makes IPOPT stop after a couple of iterations and
    call it 'acceptable'; our unscaled residuals are ~1e-3 there: not success, and the status
    says the residual is too large."""
    res = Problem(loaded_cantilever("{tol: 1.0e-30, acceptable_iter: 1, acceptable_tol: 1.0e-2, "
                                    "acceptable_constr_viol_tol: 1.0e-1}")).solve()
    assert res.ipopt_status == "Solved_To_Acceptable_Level"
    assert res.max_residual > TOL
    assert not res.success and res.status == "residual_too_large"
    assert "exceeds the tolerance" in res.message and "not trusted" in res.message


def test_succeeded_with_loose_ipopt_tol_is_not_success():
    """Even 'Solve_Succeeded' is not trusted when the user loosened IPOPT's tol below our check."""
    res = Problem(loaded_cantilever("{tol: 1.0e-2, constr_viol_tol: 1.0e-2}")).solve()
    assert res.ipopt_status == "Solve_Succeeded" and res.max_residual > TOL
    assert not res.success and res.status == "residual_too_large"


def test_feasible_point_found_is_judged_by_the_residual_check():
    """IPOPT returns Feasible_Point_Found only for a square problem finished in its restoration
    phase; we could not force that on our collocation NLPs (start_with_resto and
    expect_infeasible_problem end Solve_Succeeded), so `classify` -- the one place success is
    decided for every solve -- is tested directly."""
    ok = classify("Feasible_Point_Found", 3e-12, TOL)
    assert ok[0] == "success" and ok[2] is True and "feasible point" in ok[1]
    for r in (2e-10, np.inf, np.nan):  # just above the tolerance, overflowed, NaN
        status, msg, success = classify("Feasible_Point_Found", r, TOL)
        assert status == "residual_too_large" and success is False and "not trusted" in msg
    assert classify("Feasible_Point_Found", TOL, TOL)[2] is True  # <= tolerance is the rule
    for r in (2e-10, np.nan):
        assert classify("Solved_To_Acceptable_Level", r, TOL)[:3:2] == ("residual_too_large", False)


@pytest.mark.parametrize("homotopy", ["off", "auto"])
def test_max_iter_is_reported_as_such(homotopy):
    """max_iter = 2 from the straight guess: status max_iter with the remedy, IPOPT's status and
    iteration count, never success — also when the homotopy retries (its solves share max_iter)."""
    sc = loaded_cantilever().with_overrides(["solve.max_iter=2", f"solve.homotopy={homotopy}"])
    res = Problem(sc).solve()
    assert res.ipopt_status == "Maximum_Iterations_Exceeded" and res.iterations == 2
    assert not res.success and res.status == "max_iter" and "solve.max_iter" in res.message
    assert (res.homotopy is None) == (homotopy == "off")
