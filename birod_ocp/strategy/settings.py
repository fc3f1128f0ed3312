"""Solve as the scene's solve block asks: from solve.guess (a guess.npz) if given, refined to
solve.target_error if given, with the estimate of solve.estimate, and, with solve.descend (or
`birod solve --descend`), an unstable result left for a stable neighbour (stability/descend.py).
`birod solve` and the Python API (`birod_ocp.solve_scene`) both solve through here."""
from __future__ import annotations

from ..post.guessfile import read_guess
from ..stability.descend import descend_result
from .refine import solve_to_target

__all__ = ["solve_as_asked"]


def solve_as_asked(problem, guess=None, descend: bool = False):
    """`problem` solved as its scene's solve block asks (module doc); guess: a result or Guess
    that replaces solve.guess; descend: as solve.descend true."""
    opts = problem.scene.data["solve"]
    if guess is None:
        guess = read_guess(problem.scene, problem)  # None without solve.guess
    if opts["target_error"] is not None:
        res = solve_to_target(problem, opts["target_error"], guess=guess, max_intervals=opts["max_intervals"])
    else:
        res = problem.solve(guess=guess, estimate=opts["estimate"])
    return descend_result(problem, res) if descend or opts["descend"] else res
