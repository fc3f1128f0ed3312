"""Step records and the sweep result: what a sweep yields and returns, and the table rows; in a
notebook the result shows an HTML summary and converts to a DataFrame (post/notebook.py,
post/dataframes.py)."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from ..post import dataframes
from ..post.notebook import sweep_html

if TYPE_CHECKING:
    from ..problem import Problem
    from ..result import SolveResult
    from ..scene.loader import Scene
    from .spec import SweepSpec

__all__ = ["Step", "SweepResult", "flatten", "quantity_value", "BASE_COLUMNS"]

BASE_COLUMNS = ["step", "branch", "parameter", "milestone"]
TAIL_COLUMNS = ["solution_norm", "iterations", "max_residual", "status", "events"]


def flatten(summary: dict | list | tuple, prefix: str = "") -> dict[str, float]:
    """Numeric leaves of a (nested) summary with dotted keys: {'g': {'mean': 1.5}} -> {'g.mean': 1.5};
    list items by index ('end_position.1'); a count stays an int ('stability.index': 1, not 1.0)."""
    out: dict[str, float] = {}
    items = summary.items() if isinstance(summary, dict) else enumerate(summary)
    for k, v in items:
        key = f"{prefix}{k}"
        if isinstance(v, (dict, list, tuple)):
            out.update(flatten(v, key + "."))
        elif isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool):
            out[key] = int(v) if isinstance(v, (int, np.integer)) else float(v)
    return out


def quantity_value(summary: dict, quantity: str | None, norm: float) -> float:
    if quantity in (None, "solution_norm"):
        return norm
    return flatten(summary).get(quantity, float("nan"))


def format_events(events: list) -> str:
    """'type@value' per event; a multiple crossing (continuation/crossings.py) as 'type*n@value'."""
    return ";".join(f"{e['type']}{'*%d' % e['multiplicity'] if e.get('multiplicity', 1) > 1 else ''}"
                    f"@{e['parameter']:.10g}" for e in events)


@dataclass
class Step:
    """One accepted step. `result` (SolveResult) and `problem` are None for steps restored from a
    checkpoint; `summary`, `events` and the table row are always there."""
    index: int
    branch: int
    parameter: float
    milestone: bool
    status: str
    success: bool
    iterations: int
    max_residual: float
    solution_norm: float
    summary: dict
    events: list[dict] = field(default_factory=list)
    result: SolveResult | None = None
    problem: Problem | None = None
    restored: bool = False

    def meta(self) -> dict:
        return {"step": self.index, "branch": self.branch, "parameter": self.parameter,
                "milestone": self.milestone, "status": self.status, "success": self.success,
                "iterations": self.iterations, "max_residual": self.max_residual,
                "solution_norm": self.solution_norm, "summary": self.summary, "events": self.events}

    @classmethod
    def from_meta(cls, m: dict) -> "Step":
        return cls(index=m["step"], branch=m["branch"], parameter=m["parameter"], milestone=m["milestone"],
                   status=m["status"], success=m["success"], iterations=m["iterations"],
                   max_residual=m["max_residual"], solution_norm=m["solution_norm"], summary=m["summary"],
                   events=m["events"], restored=True)

    @cached_property
    def flat_summary(self) -> dict[str, float]:
        """flatten(summary), once: a step's summary never changes."""
        return flatten(self.summary)

    def row(self) -> dict:
        r: dict[str, Any] = {"step": self.index, "branch": self.branch, "parameter": self.parameter,
                             "milestone": int(self.milestone)}
        r.update(self.flat_summary)
        r.update(solution_norm=self.solution_norm, iterations=self.iterations, max_residual=self.max_residual,
                 status=self.status, events=format_events(self.events))
        return r


def columns(rows: list) -> list:
    """Table columns: base, every summary leaf (in first-seen order), tail."""
    seen: dict[str, None] = {}  # an ordered set
    for r in rows:
        for k in r:
            if k not in BASE_COLUMNS and k not in TAIL_COLUMNS:
                seen.setdefault(k, None)
    return BASE_COLUMNS + list(seen) + TAIL_COLUMNS


@dataclass
class SweepResult:
    """status 'success' | 'step_failed' | 'start_failed' | 'max_steps'; `message` says what to try."""
    status: str
    message: str
    steps: list[Step]
    events: list[dict]
    spec: SweepSpec
    out_dir: str | os.PathLike | None = None
    wall_s: float = 0.0
    nlps_built: int = 0  # NLP transcriptions the sweep built (1 when `over` is an NLP parameter)
    scene: Scene | None = field(default=None, repr=False)  # the swept scene (its units, for to_pandas)

    @property
    def success(self) -> bool:
        return self.status == "success"

    @property
    def table(self) -> list[dict]:
        return [s.row() for s in self.steps]

    def column(self, key: str) -> np.ndarray:
        return np.array([s.row().get(key, np.nan) for s in self.steps], float)

    def to_pandas(self) -> Any:
        """The table (sweep.csv's: one row per accepted step and branch, columns step, branch,
        parameter, milestone, the summary leaves, solution_norm, iterations, max_residual, status,
        events) as a pandas DataFrame; df.attrs["units"] = {column: unit} (`parameter` in the unit
        of `over`), df.attrs also holds over, status. Needs pandas (pip install "birod_ocp[notebook]")."""
        rows = self.table
        cols = columns(rows)
        meta = {"over": self.spec.over, "status": self.status, "scene": self.scene.name if self.scene else ""}
        return dataframes.table_frame(rows, cols, dataframes.sweep_units(cols, self.spec.over, self.scene), meta)

    def _repr_html_(self) -> str:
        """A short HTML summary for notebooks (post/notebook.sweep_html)."""
        return sweep_html(self)
