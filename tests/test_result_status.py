"""The status authority (result.classify) and immutable results (issue 11, item 6).

A small NLP with an objective and an inequality row, solved by IPOPT through the collocation
solver: x' = w, x(0) = 0 (so x = w s), minimise int_0^1 (x - 2 s)^2 ds = (w - 2)^2 / 3 subject
to w <= 1.5: the optimum is w* = 1.5 on the bound (closed form), with an active multiplier.
"""
import dataclasses

import casadi as ca
import numpy as np
import pytest

from birod_ocp.colloc.bvp import BVP, Guess
from birod_ocp.colloc.scheme import make_scheme
from birod_ocp.colloc.solve import Solver
from birod_ocp.result import SolveResult, classify

TOL = 1e-9  # the solve tolerance: IPOPT runs to 0.1 TOL (tol, constr_viol_tol)


def bound_problem(weight: float = 1.0) -> Solver:
    s, x, w = ca.SX.sym("s"), ca.SX.sym("x"), ca.SX.sym("w")
    xa, xb = ca.SX.sym("xa"), ca.SX.sym("xb")
    bvp = BVP(s=s, x=x, z=ca.SX(0, 1), w=w, p=ca.SX(0, 1), f=w, h=ca.SX(0, 1), xa=xa, xb=xb, r=xa,
              x_names=("x",), w_names=("w",), quad=weight * (x - 2 * s) ** 2, c=w, c_ub=[1.5])
    return Solver(bvp, make_scheme("legendre", 3), np.linspace(0.0, 1.0, 5), tolerance=TOL)


def point(solver: Solver, w: float) -> np.ndarray:
    """The exact collocation solution x = w s with the constant w (residuals ~ round-off)."""
    xs, _ = solver.tr.node_points()
    return solver.tr.pack(w * xs[None, :], np.zeros((0, xs.size)), np.array([w]), np.array([w]))


def test_ipopt_optimum_passes_the_kkt_and_inequality_checks():
    solver = bound_problem()
    res = solver.solve(guess=Guess(x=lambda s: s[None, :], w=1.0))
    assert res.method == "ipopt" and res.success, res.message
    # the quadrature of a degree-2 integrand is exact (Gauss-Legendre, d = 3): w* is the closed form
    # to IPOPT's tolerance; the bound is met to its constraint tolerance
    assert res.trajectory.w[0] == pytest.approx(1.5, abs=10 * TOL)
    assert res.inequality_violation is not None and res.inequality_violation <= TOL
    assert res.kkt_residual is not None and res.kkt_residual <= TOL
    assert res.to_dict()["kkt_residual"] == res.kkt_residual


@pytest.mark.parametrize("weight", [1.0, 1e-12])  # a tiny objective must not hide a wrong point
def test_a_point_that_is_not_stationary_fails(weight):
    solver = bound_problem(weight)
    V = point(solver, 1.0)  # feasible (w <= 1.5), equations exact, but not the optimum
    stats = {"return_status": "Solve_Succeeded", "iter_count": 3}
    res = solver.make_result(np.zeros(0), V, np.zeros(solver.tr.nv), np.zeros(solver.tr.ng), 0.0, stats, 0.0)
    assert res.max_residual <= TOL and res.inequality_violation == 0.0
    # the objective's gradient is unbalanced by any multiplier term: relative residual exactly 1
    assert res.kkt_residual == pytest.approx(1.0, rel=1e-12)
    assert (res.status, res.success) == ("not_stationary", False)


def test_ipopt_stopping_on_a_tiny_objective_is_not_trusted():
    """With the objective scaled by 1e-12 IPOPT's absolute dual infeasibility is below its tol
    almost anywhere: it reports Solve_Succeeded at an interior w (measured 0.963) held by the
    barrier multiplier of the inactive bound. The KKT check drops that multiplier (inactive row:
    complementarity) and finds the objective's gradient unbalanced: relative residual O(1)."""
    solver = bound_problem(1e-12)
    res = solver.solve(guess=Guess(x=lambda s: s[None, :], w=1.0))
    assert res.ipopt_status == "Solve_Succeeded" and res.max_residual <= TOL
    assert abs(res.trajectory.w[0] - 1.5) > 0.1  # really not the optimum (closed form 1.5)
    assert res.kkt_residual > 0.1
    assert (res.status, res.success) == ("not_stationary", False)


def test_wrong_multipliers_at_the_optimum_fail():
    solver = bound_problem()
    good = solver.solve(guess=Guess(x=lambda s: s[None, :], w=1.0))
    raw = good.raw
    stats = {"return_status": "Solve_Succeeded", "iter_count": good.iterations}
    bad = solver.make_result(np.zeros(0), raw["x"], raw["lam_x"], 0.5 * raw["lam_g"], raw["f"], stats, 0.0)
    # half the multipliers: the residual is half the largest term (grad f), not hidden by the scaling
    assert bad.kkt_residual == pytest.approx(0.5, rel=1e-6)
    assert bad.status == "not_stationary" and not bad.success


def test_a_violated_inequality_fails():
    solver = bound_problem()
    V = point(solver, 2.0)  # the unconstrained optimum, beyond the bound w <= 1.5
    stats = {"return_status": "Solve_Succeeded", "iter_count": 3}
    res = solver.make_result(np.zeros(0), V, np.zeros(solver.tr.nv), np.zeros(solver.tr.ng), 0.0, stats, 0.0)
    assert res.inequality_violation == pytest.approx(0.5, rel=1e-12)
    assert (res.status, res.success) == ("inequality_violated", False)


def test_classify_order_and_messages():
    assert classify("Solve_Succeeded", 1e-12, TOL) == ("success", classify("Solve_Succeeded", 1e-12, TOL)[1], True)
    assert classify("Solve_Succeeded", 1e-6, TOL, inequality=1.0, kkt=1.0)[0] == "residual_too_large"
    assert classify("Solve_Succeeded", 1e-12, TOL, inequality=1.0, kkt=1.0)[0] == "inequality_violated"
    assert classify("Solve_Succeeded", 1e-12, TOL, inequality=0.0, kkt=float("nan"))[0] == "not_stationary"
    assert classify("Maximum_Iterations_Exceeded", 1e-12, TOL, kkt=0.0)[:3:2] == ("max_iter", False)
    status, message, ok = classify("Solve_Succeeded", 1e-12, TOL, inequality=0.0, kkt=1e-11)
    assert ok and "KKT residual 1.00e-11" in message


def test_results_are_frozen_and_derived_by_replace():
    res = SolveResult.failed("invalid_guess", "bad", {}, 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.status = "success"
    new = res.replace(message="other")
    assert (new.message, res.message, new.status) == ("other", "bad", "invalid_guess")
