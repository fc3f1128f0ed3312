"""The writer interface: what an output writer declares and the three things one can write.

    SolutionData   one solve's samples (Problem.samples: {key: array (m,)}) and its scene
    SweepData      a sweep's accepted steps (Step records) and each one's samples (steps.npz)
    TableData      an atlas table: rows (dicts), column order, provenance metadata

A writer is a `Writer` subclass with `name` (its --format name), `suffixes` (the file suffixes it
writes) and `kinds` (a subset of KINDS), and one method per kind: write_solution(data, out),
write_sweep(data, out), write_table(data, out), each returning the paths it wrote below `out`
(an empty list: nothing to write, e.g. Parquet without pyarrow). Every file is written
atomically (post/safewrite.atomic_write, or a kernel doing the same) and only below `out`; a
solution's files directly in `out` (write_outputs' temporary directory, each file then moved
into the output directory under its name).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

__all__ = ["KINDS", "Writer", "SolutionData", "SweepData", "TableData", "scene_beta"]

KINDS = ("solution", "sweep", "atlas")
_METHOD = {"solution": "write_solution", "sweep": "write_sweep", "atlas": "write_table"}


@dataclass(frozen=True)
class SolutionData:
    """scene: the solved Scene (model, units, attachment); data: {key: array (m,)}; result: the
    SolveResult (None when a caller has samples only)."""
    kind: ClassVar[str] = "solution"
    scene: Any
    data: dict
    result: Any = None
    stem: str = "solution"


@dataclass(frozen=True)
class SweepData:
    """steps: the sweep's Step records (index, branch, parameter), in order; data: {step index:
    {key: array (m,)}} from steps.npz (the steps without samples are absent)."""
    kind: ClassVar[str] = "sweep"
    scene: Any
    steps: list
    data: dict = field(default_factory=dict)


@dataclass(frozen=True)
class TableData:
    """rows: the atlas' tidy rows; columns: their order (atlas/table.columns); meta: provenance."""
    kind: ClassVar[str] = "atlas"
    rows: list
    columns: list
    meta: dict
    stem: str = "atlas"


class Writer:
    """Base of every writer (see the module docstring); `write(data, out)` calls the method of
    data.kind. A subclass declares name, suffixes, kinds and defines the method of each kind."""
    name: ClassVar[str] = ""
    suffixes: ClassVar[tuple[str, ...]] = ()
    kinds: ClassVar[frozenset[str]] = frozenset()

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if not cls.name or not cls.kinds or not set(cls.kinds) <= set(KINDS):
            raise TypeError(f"writer {cls.__name__}: a name and kinds, a non-empty subset of {KINDS}")
        if not cls.suffixes or not all(s.startswith(".") for s in cls.suffixes):
            raise TypeError(f"writer {cls.__name__}: suffixes such as ('.csv',)")
        for kind in cls.kinds:
            if getattr(cls, _METHOD[kind]) is getattr(Writer, _METHOD[kind]):
                raise TypeError(f"writer {cls.__name__}: kind {kind!r} needs {_METHOD[kind]}(data, out)")

    def can_write(self, kind: str) -> bool:
        return kind in self.kinds

    def write(self, data: SolutionData | SweepData | TableData, out: Path) -> list[Path]:
        if data.kind not in self.kinds:
            raise ValueError(f"the {self.name} writer cannot write a {data.kind} (it writes: "
                             f"{', '.join(sorted(self.kinds))})")
        return getattr(self, _METHOD[data.kind])(data, Path(out))

    def write_solution(self, data: SolutionData, out: Path) -> list[Path]:
        raise NotImplementedError

    def write_sweep(self, data: SweepData, out: Path) -> list[Path]:
        raise NotImplementedError

    def write_table(self, data: TableData, out: Path) -> list[Path]:
        raise NotImplementedError


def scene_beta(scene) -> float:
    """beta of the centreline drawn in the VTK file: attachment.centreline when it is a number,
    else 0.5 (a spatial birod has no 'diagonal' beta; planar samples carry their own x, y)."""
    b = (scene.data.get("attachment") or {}).get("centreline")
    try:
        return float(b)
    except (TypeError, ValueError):
        return 0.5
