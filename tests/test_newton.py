"""The damped-Newton path for square equilibrium systems (colloc/newton.py, solve.method).

Checked by independent routes: its hand-assembled Jacobian against CasADi's automatic Jacobian of
the whole transcribed NLP; its solutions against IPOPT's on the same NLP; its fallback to IPOPT.
"""
from pathlib import Path

import numpy as np
import pytest

from birod_ocp.colloc.bvp import Guess
from birod_ocp.problem import Problem
from birod_ocp.scene import load_scene_text, load_scenes

ROOT = Path(__file__).resolve().parents[1]
SCENES = ["cantilever-large-deflection.yaml", "fig14-hill-shapes.yaml", "timoshenko-bimetal.yaml",
          "closed-biring.yaml", "extensible-inextensible.yaml"]


def scene(name, *overrides):
    return load_scenes(ROOT / "configs" / name, overrides=list(overrides))[0]


def line_scene(*overrides):
    return load_scene_text("""
model: line
rods: {minus: {length: 1.0, stiffness: {stretch: 1.0}}, plus: {length: 0.8, stiffness: {stretch: 3.0}}}
boundary: {start: {position: 0.0}, end: {force: 0.2}}
solve: {degree: 3, intervals: 6}
""", overrides=list(overrides))[0]


@pytest.mark.parametrize("name", SCENES + ["line"])
def test_assembled_jacobian_equals_automatic_jacobian(name):
    """J assembled from the one-interval Jacobian + the +-1 continuity/constant rows + the boundary
    rows == CasADi's jacobian(g, V) of the full NLP graph, at random points (exact up to rounding:
    both are exact derivatives of the same expressions, so 1e-12 relative)."""
    sc = line_scene("solve.intervals=5") if name == "line" else scene(name, "solve.intervals=5")
    prob = Problem(sc)
    tr, ns = prob.solver.tr, prob.solver.newton
    assert ns is not None, "a square equilibrium system must get the Newton path"
    rng = np.random.default_rng(3)
    p = prob.parameters()
    V0 = prob.solver.initial_vector(prob.model.guess())
    for _ in range(2):
        V = V0 + 0.05 * rng.standard_normal(V0.size)
        J_auto = np.array(tr.equality_jacobian()(V, p)[0])
        J_newton = np.array(ns.jacobian_fn(V, p))
        assert np.abs(J_newton - J_auto).max() <= 1e-12 * max(1.0, np.abs(J_auto).max())


@pytest.mark.parametrize("name", SCENES)
def test_newton_and_ipopt_find_the_same_solution(name):
    """Same NLP, two solvers: the solutions agree to the residual tolerance (1e-9 relative is ~10x
    the tolerance amplified by the condition of these small systems)."""
    rn = Problem(scene(name, "solve.method=newton")).solve()
    ri = Problem(scene(name, "solve.method=ipopt")).solve()
    assert rn.success and ri.success, (rn.message, ri.message)
    assert rn.method == "newton" and ri.method == "ipopt"
    assert np.abs(rn.raw["x"] - ri.raw["x"]).max() <= 1e-8 * max(1.0, np.abs(ri.raw["x"]).max())
    assert rn.summary.keys() == ri.summary.keys()


def test_auto_falls_back_to_ipopt_and_says_so():
    """An all-zero guess makes the planar Jacobian singular (zero stretches): Newton stops with
    Newton_Singular, IPOPT solves from the same start, the result records both."""
    sc = load_scenes(ROOT / "configs" / "cantilever-large-deflection.yaml")[0]
    prob = Problem(sc)
    ref = prob.solve()
    res = prob.solve(guess=Guess(x=0.0, z=0.0, w=0.0))
    assert res.success, res.message
    assert res.method == "ipopt" and res.fallback["status"].startswith("Newton_")
    assert "Newton ended with" in res.message
    assert res.to_dict()["fallback"]["status"] == res.fallback["status"]
    # both solves meet residuals <= 1e-12 (the scene tolerance) on the same NLP; 1e-9 leaves three
    # orders of magnitude for the conditioning of this small system
    assert res.summary["end_position"] == pytest.approx(ref.summary["end_position"], abs=1e-9)


def test_newton_only_reports_its_failure_honestly():
    sc = load_scenes(ROOT / "configs" / "cantilever-large-deflection.yaml", overrides=["solve.method=newton"])[0]
    res = Problem(sc).solve(guess=Guess(x=0.0, z=0.0, w=0.0))
    assert not res.success and res.method == "newton"
    assert res.ipopt_status.startswith("Newton_") and "Try" in res.message


def test_newton_max_iter_is_reported():
    sc = load_scenes(ROOT / "configs" / "cantilever-large-deflection.yaml",
                     overrides=["solve.method=newton", "solve.max_iter=1"])[0]
    res = Problem(sc).solve()
    assert not res.success and res.status == "max_iter" and res.iterations == 1


def test_warm_restart_takes_no_newton_step():
    """From a converged point the residual is already below the tolerance: 0 iterations."""
    prob = Problem(load_scenes(ROOT / "configs" / "cantilever-large-deflection.yaml")[0])
    res = prob.solve()
    again = prob.solve(guess=res)
    assert again.success and again.iterations == 0 and again.warm_started


def test_ipopt_is_built_only_when_needed():
    prob = Problem(load_scenes(ROOT / "configs" / "cantilever-large-deflection.yaml")[0])
    assert prob.solver._solvers == {}
    res = prob.solve()
    assert res.method == "newton" and prob.solver._solvers == {} and "ipopt_build_s" not in res.timing
    res = prob.solve(guess=Guess(x=0.0, z=0.0, w=0.0))       # fallback builds IPOPT now
    assert "cold" in prob.solver._solvers and res.timing["ipopt_build_s"] > 0


def test_bad_method_is_a_located_scene_error():
    from birod_ocp.scene import SceneError
    with pytest.raises(SceneError) as err:
        line_scene("solve.method=lu")
    assert "solve.method" in str(err.value) and "newton" in str(err.value)


def test_warm_start_from_another_mesh_is_an_invalid_guess_not_a_traceback():
    sc = load_scenes(ROOT / "configs" / "cantilever-large-deflection.yaml")[0]
    res = Problem(sc).solve()
    other = Problem(sc.with_overrides(["solve.intervals=7"]))
    bad = other.solve(guess=res)
    assert not bad.success and bad.status == "invalid_guess" and "trajectory_guess" in bad.message
    from birod_ocp.accuracy.estimate import trajectory_guess
    assert other.solve(guess=trajectory_guess(res)).success  # the remedy the message names


def test_sumsq_is_the_squared_norm():
    """The Armijo test's ||r||^2 (no BLAS: colloc/newton.py sumsq) equals the dot product r . r up
    to summation-order rounding (relative 1e-13 for 50,000 entries of mixed sign and size)."""
    from birod_ocp.colloc.newton import sumsq

    r = np.random.default_rng(7).standard_normal(50_000) * np.logspace(-6, 3, 50_000)
    assert abs(sumsq(r) - float(np.dot(r, r))) <= 1e-13 * float(np.dot(r, r))
    assert sumsq(np.zeros(0)) == 0.0


def test_superlu_takes_over_when_the_casadi_lu_step_fails():
    """A csparse step that fails the inexact-Newton test (here: corrupted on purpose, as csparse's
    unstable pivoting does on 3D Jacobians) is redone by SuperLU on the same Jacobian, not by QR;
    the root is the one the unperturbed solve finds (both converge to max |g| <= tol, the states
    then agree to the conditioning times that: 1e-8 relative is loose for this small system)."""
    sc = scene("cantilever-large-deflection.yaml", "solve.stability=off")
    ref = Problem(sc).solve()
    prob = Problem(sc)
    ns = prob.solver.newton
    lu = ns._step_lu

    def corrupted(V, p):
        dV, g, lin = (np.array(a).ravel() for a in lu(V, p))
        return 1.5 * dV, g, lin + 0.5 * g     # |J dV + g| = |g| / 2: far above the test (_kept)

    ns._step_lu = corrupted
    res = prob.solve()
    assert res.success, res.message
    assert ns.factorisations["lu"] == 0 and ns.factorisations["splu"] > 0 and ns.factorisations["qr"] == 0
    assert ns.route == "splu"  # the rule: after one failed csparse step, SuperLU directly
    ns.factorisations = dict.fromkeys(ns.factorisations, 0)
    again = prob.solve()
    assert again.success and ns.factorisations["lu"] == 0 and ns.factorisations["splu"] > 0
    assert np.abs(res.raw["x"] - ref.raw["x"]).max() <= 1e-8 * (1 + np.abs(ref.raw["x"]).max())


def test_superlu_jacobian_equals_the_casadi_jacobian():
    """The buffered nonzeros + the fixed CSC pattern (NewtonSystem.jacobian) == jacobian_fn's DM
    at a random point (the same Function's values: exact)."""
    prob = Problem(scene("fig14-hill-shapes.yaml", "solve.intervals=5"))
    ns, p = prob.solver.newton, prob.parameters()
    V = (prob.solver.initial_vector(prob.model.guess())
         + 0.05 * np.random.default_rng(5).standard_normal(prob.solver.tr.nv))
    A, g = ns.jacobian(V, p)
    assert np.array_equal(A.toarray(), np.array(ns.jacobian_fn(V, p)))
    assert np.array_equal(g, np.array(ns._g(V, p)).ravel())


def test_spatial_model_starts_on_superlu_planar_on_csparse():
    """The per-problem rule (BVP.lu): the spatial model's Newton steps start on SuperLU (csparse's
    pivoting fails the step test on 3D Jacobians), the planar model's on csparse, which keeps it
    for this scene (every step passes)."""
    sp_prob = Problem(scene("fig14-hill-shapes.yaml", "solve.stability=off"))
    res = sp_prob.solve()
    ns = sp_prob.solver.newton
    assert res.success and ns.route == "splu" and ns.factorisations["lu"] == 0 and ns.factorisations["splu"] > 0
    pl_prob = Problem(scene("cantilever-large-deflection.yaml", "solve.stability=off"))
    res = pl_prob.solve()
    ns = pl_prob.solver.newton
    assert res.success and ns.route == "csparse" and ns.factorisations["lu"] > 0 and ns.factorisations["splu"] == 0
