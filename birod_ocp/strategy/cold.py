"""The cold start: how a `Problem` solves without a user guess (Problem.solve(p) with guess None).

Under large loads (the model's load number above LOAD_CONTINUATION, solve.homotopy auto) the
birod is loaded quasi-statically, so the answer is the equilibrium reached by loading; otherwise
a direct start from the model's guess at p, retried by homotopy from an easier scene when it
fails (strategy/homotopy.py), unless solve.homotopy is off. A Problem owns one ColdStart (made
by its constructor from the `start` class it is given); the homotopy NLP is built the first time
the homotopy is needed and kept by that ColdStart.
"""
from __future__ import annotations

from collections.abc import Mapping
from functools import cached_property
from typing import TYPE_CHECKING, Protocol

from .homotopy import LOAD_CONTINUATION, homotopy_problem, solve_by_homotopy, solve_by_load_continuation

if TYPE_CHECKING:
    from ..result import SolveResult

__all__ = ["Start", "ColdStart", "DirectStart"]


class Start(Protocol):
    """How a problem solves without a guess: made once per Problem (`Start(problem)`); solve(p)
    returns the solver's result at parameters p (not yet finished by Problem.finish)."""

    def __init__(self, problem) -> None: ...

    def solve(self, p: Mapping[str, float] | None) -> "SolveResult": ...


class DirectStart:
    """The model's guess at p, nothing else (no load continuation, no homotopy)."""

    def __init__(self, problem) -> None:
        self.problem = problem

    def solve(self, p: Mapping[str, float] | None) -> "SolveResult":
        prob = self.problem
        pvec = prob.parameters(p)
        return prob.solver.solve(pvec, prob.model.guess(dict(zip(prob.bvp.p_names, pvec))))


class ColdStart(DirectStart):
    """Load continuation under large loads, else the direct start retried by homotopy (module doc)."""

    @cached_property
    def homotopy(self) -> tuple:
        """(the homotopy Problem or None, its phases): built once, the first time it is needed."""
        return homotopy_problem(self.problem)

    def solve(self, p: Mapping[str, float] | None) -> "SolveResult":
        prob = self.problem
        auto = prob.scene.data["solve"]["homotopy"]["mode"] == "auto"
        vals = dict(zip(prob.bvp.p_names, prob.parameters(p)))
        load = prob.model.load_number(t=vals.get("t"), values=vals) if auto else 0.0
        res, record = None, None
        if load > LOAD_CONTINUATION:  # large loads: load it quasi-statically
            res, record = solve_by_load_continuation(prob, p, load, self.homotopy)
        if res is None:
            res = super().solve(p)  # the model's guess at p
            if record is not None:
                res = res.replace(homotopy=record, message=res.message + (
                    f" ({record['reason']}: this direct start may have found another equilibrium "
                    "than the one reached by loading; raise solve.homotopy.max_steps or sweep the load.)"))
            elif auto and not res.success and res.status != "invalid_guess":
                res = solve_by_homotopy(prob, p, res, self.homotopy)
        return res
