"""Solve strategies: what is done with a built Problem beyond one Newton/IPOPT solve from a
guess. The cold start (cold.py: load continuation, the direct start, the homotopy of
homotopy.py, walked with the continuation steppers), refinement to a target error (refine.py),
the scene's solve settings with descend (settings.py) and branch listing (branches.py).

The layers: continuation/ (steppers) < strategy/ < problem.py < sweep/, atlas/, design/, cli.
A strategy receives a Problem instance and never imports the problem layer: a Problem owns its
cold start (Problem(scene, start=ColdStart)), the CLI and the Python API call the rest.
"""
from .branches import all_branches, branch_guess, list_branches
from .cold import ColdStart, DirectStart, Start
from .equilibria import solve_all
from .refine import solve_to_target
from .settings import solve_as_asked

__all__ = ["ColdStart", "DirectStart", "Start", "solve_to_target", "solve_as_asked", "list_branches",
           "branch_guess", "all_branches", "solve_all"]
