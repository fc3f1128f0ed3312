"""Branch listing (solve.branches: all): every unloaded equilibrium branch of a homogeneous 3D
birod from the model's own enumeration (ModelSpec.branches, Sec. 7.3: the analytic V(theta)),
and one branch's trajectory as the guess of an accuracy study (`birod accuracy --branch K`)."""
from __future__ import annotations

import numpy as np

from ..accuracy.estimate import trajectory_guess

__all__ = ["list_branches", "branch_guess"]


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
