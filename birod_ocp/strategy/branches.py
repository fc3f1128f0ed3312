"""Branch listing (solve.branches: all). Two routes:

* analytic: every unloaded equilibrium branch of a homogeneous 3D birod from the model's own
  enumeration (ModelSpec.branches, Sec. 7.3: the analytic V(theta)), where the scene is one it
  covers (models/homogeneous.check_enumerable);
* deflation: every other scene of any model (strategy/deflation.py: deflated Newton on the
  scene's own NLP, with the load path under loads).

`all_branches(problem)` picks the route; `branch_guess` gives one analytic branch's trajectory as
the guess of an accuracy study (`birod accuracy --branch K`)."""
from __future__ import annotations

import numpy as np

from ..accuracy.estimate import trajectory_guess
from .deflation import DeflationSettings, solve_all

__all__ = ["list_branches", "branch_guess", "route", "all_branches", "ANALYTIC", "DEFLATION"]
ANALYTIC, DEFLATION = "analytic V(theta) (Sec. 7.3)", "deflation"


def route(problem) -> str:
    """ANALYTIC where the model enumerates its branches and the scene is one it covers, else DEFLATION."""
    caps = problem.spec.branches
    if caps is None:
        return DEFLATION
    try:
        caps.check(problem.model)
    except ValueError:  # outside the enumeration's assumptions (loads, clamped ends, non-uniform...)
        return DEFLATION
    return ANALYTIC


def all_branches(problem, progress=None) -> tuple[str, dict | None, list, dict | None]:
    """(route, the potential's shape or None, the branches, the deflated search's report or None).
    Analytic branches are models/homogeneous.Branch, deflated ones strategy/deflation.Branch;
    both have result, row(), energy, index, kind, k and handedness."""
    if route(problem) == ANALYTIC:
        shape, branches = list_branches(problem, progress)
        return ANALYTIC, shape, branches, None
    if problem.solver.newton is None:
        raise problem.scene.error("solve.branches", "one here: deflation runs Newton on the square equilibrium "
                                  "system (solve.method auto or newton, no design objective)", "all")
    settings = DeflationSettings.of(problem)
    branches, report = solve_all(problem, settings=settings, progress=progress)
    return DEFLATION, None, branches, report.to_dict(settings)


def list_branches(problem, progress=None) -> tuple[dict, list]:
    """(the potential's shape, every branch) of `problem` (its model must offer an enumeration:
    what it does not cover was refused when the problem was built, ModelSpec.built_checks);
    progress(branch) is called as each branch is solved."""
    shape = problem.spec.branches.classify(problem.model)
    return shape, problem.spec.branches.enumerate(problem, progress=progress)


def branch_guess(problem, k: int):
    """The trajectory of the converged k-oscillating branch (k = 0: the lowest-energy helix /
    planar state) of lowest energy, as a guess; LookupError naming the converged k if there is
    none, ValueError if the scene is not one the enumeration covers."""
    branches = problem.spec.branches.enumerate(problem)
    ok = [b for b in branches if b.k == k and b.result is not None and b.result.success]
    if not ok:
        have = sorted({b.k for b in branches if b.result is not None and b.result.success})
        raise LookupError(f"no converged {k}-oscillating branch (converged: k = {have})")
    best = min(ok, key=lambda b: b.energy if np.isfinite(b.energy) else np.inf)
    return trajectory_guess(best.result)
