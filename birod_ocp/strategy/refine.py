"""Refinement to a target error (solve.target_error): the mesh is refined until the halved-mesh
error estimate meets the target (accuracy/refine.py); the refined solver becomes the problem's."""
from __future__ import annotations

from collections.abc import Mapping

from ..accuracy.estimate import trajectory_guess
from ..accuracy.refine import refine_to_target

__all__ = ["solve_to_target"]


def solve_to_target(problem, target: float, p: Mapping[str, float] | None = None, guess=None,
                    max_intervals: int = 4096):
    """Refine `problem`'s mesh until the halved-mesh error estimate is <= target; the refined
    solver replaces the problem's (Problem.adopt). Non-success 'target_not_reached' when the
    interval limit stops the refinement. Without a guess, the problem's cold start comes first
    (load continuation / homotopy, strategy/cold.py)."""
    homotopy = None
    if guess is None:
        start = problem.start.solve(p)
        homotopy = start.homotopy
        guess = trajectory_guess(start) if start.success else \
            problem.model.guess(dict(zip(problem.bvp.p_names, problem.parameters(p))))
    res, solver, ref = refine_to_target(problem.solver, guess, problem.parameters(p), target,
                                        max_intervals=max_intervals)
    problem.adopt(solver)
    res = res.replace(homotopy=res.homotopy or homotopy, error_estimate_method="halving",
                      refinement=ref.to_dict())
    return problem.finish(res)
