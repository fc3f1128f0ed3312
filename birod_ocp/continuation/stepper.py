"""One interface for continuation steppers (issue 29): a `Stepper` takes one accepted step of a
`Walk` from a `Cursor`; the registry (continuation/registry.py) names them.

A walk is what every step of one continuation shares: the path (continuation/path.py: how a
point at lam is solved), the step control in parameter units, the milestones to land on, the
direction, whether events are detected and whether the natural tangent is available. The
pseudo-arclength system of the path (continuation/arclength.py) is built the first time a
stepper asks for it. The sweep driver, the homotopy's walk and the deflation of the deflation
issue all step through this one signature:

    stepper = registry.stepper(name)
    cursor = stepper.begin(walk, result)      # the first cursor at a solved start point
    outcome = stepper.step(walk, cursor)      # one accepted step (continuation/control.Outcome)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

from .arclength import ArclengthSystem
from .control import Cursor, Outcome, StepControl

if TYPE_CHECKING:
    from ..result import SolveResult

__all__ = ["Walk", "Stepper"]


@dataclass(eq=False)
class Walk:
    """One continuation: path (ParameterPath / ScenePath or any object with their methods),
    control (parameter units), targets (milestones, in walking order, the last one the end),
    direction (+1 / -1), detect (branch points and index crossings), tangent_ok (the natural
    tangent -G_V^-1 g_lam exists: square system, lam an NLP parameter), start (the parameter
    at the walk's start: the arclength system's reference), ends (the parameter range)."""

    path: Any
    control: StepControl
    targets: tuple
    direction: float = 1.0
    detect: bool = False
    tangent_ok: bool = False
    start: float = 0.0
    ends: tuple = (float("-inf"), float("inf"))

    _system: ArclengthSystem | None = field(default=None, init=False, repr=False)

    @property
    def system(self) -> ArclengthSystem:
        """The path's pseudo-arclength system (built once, the first time a step needs it)."""
        if self._system is None:
            self._system = ArclengthSystem(self.path, self.start, self.control.span)
        return self._system

    @cached_property
    def arc_control(self) -> StepControl:
        """The step control in arclength units (the parameter in units of the span)."""
        return self.control.scaled()

    @property
    def has_system(self) -> bool:
        return self._system is not None


@runtime_checkable
class Stepper(Protocol):
    """A continuation method. name: its `sweep.method` value; needs_parameter: it varies an NLP
    parameter of one built NLP (no rebuild per value); needs_square: it needs the square
    equilibrium system (its Jacobian G_V)."""

    name: ClassVar[str]
    needs_parameter: ClassVar[bool]
    needs_square: ClassVar[bool]

    def begin(self, walk: Walk, res: "SolveResult") -> Cursor:
        """The first cursor (branch 0) at the solved start point `res` (parameter walk.start)."""
        ...

    def step(self, walk: Walk, cur: Cursor) -> Outcome:
        """One accepted step from `cur` towards its next target (or the failure)."""
        ...
