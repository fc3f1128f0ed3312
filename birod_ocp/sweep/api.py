"""The Python API of sweeps.

    from birod_ocp.sweep import sweep, run_sweep
    for step in sweep(scene, over="growth.time", start=0, stop=5, steps=50):   # Step records
        print(step.parameter, step.summary["end_angle"], step.events)
    result = run_sweep(scene, over="t", start=0, stop=5, method="arclength", checkpoint="out/")
    result.table, result.events, result.status, result.message

Keywords override the scene's `sweep:` block (spec.py); errors name the keyword (source
'<sweep() arguments>') or the scene key path (sweep.steps, ...).
"""
from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from ..problem import Problem
from .deflated import DeflatedSweep
from .driver import Sweep
from .records import Step, SweepResult
from ..scene.parameters import get_value, is_time
from .spec import parse_spec

if TYPE_CHECKING:
    from ..scene.loader import Scene

__all__ = ["sweep", "run_sweep"]
API_NAMES = {"from": "start", "to": "stop"}


def sweep(target: Scene | Problem, *, callback: Callable[[Step], object] | None = None,
          checkpoint: str | os.PathLike | None = None, resume: bool = False, detect: bool = True,
          samples: int | None = None, max_steps: int = 1000, control: Mapping[str, float] | None = None,
          **keys: Any) -> Sweep:
    """An iterable of `Step` records (see module doc). keys: over, start, stop, steps, milestones,
    method, quantity, max_step, min_step, switch_branches, frames, deflation (override the scene's sweep
    block; deflation=True: every branch, deflated.py).
    control: dict of StepControl fields (grow_iter, max_change, min_cos, locate_tol, guard_min, ...)."""
    problem = target if isinstance(target, Problem) else None
    scene: Scene = target.scene if isinstance(target, Problem) else target
    named = {{"start": "from", "stop": "to"}.get(k, k): v for k, v in keys.items() if v is not None}
    if "milestones" in named:
        named["milestones"] = list(named["milestones"])
    block, ctx = scene.keyword_block("sweep", named, exclusive=(("steps", "milestones"),),
                                     source="<sweep() arguments>", names=API_NAMES)

    def default_start(over: str) -> float | None:
        if is_time(over):
            return float(scene.data["growth"]["time"])
        if over in scene.parameters:  # a symbol of the parameters: block, or a promoted key
            return float(scene.parameters[over])
        v = get_value(scene.raw, over)
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None

    spec = parse_spec(block, ctx, default_start)
    driver = DeflatedSweep if spec.deflation else Sweep  # deflated continuation: every branch (deflated.py)
    return driver(scene, problem, spec, ctx.report, callback=callback, checkpoint=checkpoint, resume=resume,
                 detect=detect, samples=samples, max_steps=max_steps, control=control or {})


def run_sweep(target: Scene | Problem, **kw: Any) -> SweepResult:
    """Run a sweep to the end and return its SweepResult (table, events, status)."""
    s = sweep(target, **kw)
    for _ in s:
        pass
    return s.result
