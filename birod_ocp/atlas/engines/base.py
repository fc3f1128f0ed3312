"""The engine interface: where atlas points are solved (atlas/driver.py hands them over).

    Engine.from_spec(spec)      # the engine an AtlasSpec asks for (workers, time limit, chain, ...)
    Engine.check(spec)          # before anything is written: raise if it cannot run (a scheduler away)
    engine.start(job)           # the Job (scene, keys) once per atlas
    engine.slots                # how many points (batched engines: chains) may be in flight at once
    engine.batch                # True: submit() takes a list of Tasks, a chain's remaining points
    engine.batch_max            # at most this many points per batch (None: a chain's whole run)
    engine.submit(task)         # a Task (one point, its warm start), or [Task, ...] when batch
    engine.wait(timeout)        # -> [outcome, ...]: finished points (possibly none)
    engine.close()
    engine.workers, .threads    # names of the workers that started, their BLAS threads (stats)

Outcomes are dicts {'index', 'rows', 'state', 'built', 'worker'} (worker.run_task). Every engine
computes each chain by the same sequence of solves from the same starts, so every engine gives
the same table (only `worker` and `solve_s` differ).
"""
from __future__ import annotations

import logging
import os
from abc import ABC, abstractmethod
from dataclasses import replace
from typing import ClassVar

from ..worker import Task, time_limit_row

__all__ = ["Engine", "GRACE", "timed_out", "cores", "worker_cap"]
log = logging.getLogger(__name__)
GRACE = 1.0  # s beyond the soft limit before a local worker is killed


class Engine(ABC):
    """Base of every engine (the module docstring); a subclass sets `name` and defines
    from_spec, start, submit, wait and close (check when it has something to check)."""
    name: ClassVar[str] = ""
    slots: int = 1
    batch: bool = False
    batch_max: int | None = None
    chain: bool = True
    workers: tuple | list = ()
    threads: list | None = None

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if not cls.name:
            raise TypeError(f"engine {cls.__name__}: a name (its registry key)")

    @classmethod
    @abstractmethod
    def from_spec(cls, spec) -> "Engine":
        """The engine the AtlasSpec asks for (not started)."""

    @classmethod
    def check(cls, spec) -> None:
        """Raise before anything is written when this engine cannot run `spec` (default: nothing)."""

    @abstractmethod
    def start(self, job) -> None: ...

    @abstractmethod
    def submit(self, task) -> None: ...

    @abstractmethod
    def wait(self, timeout=None) -> list: ...

    @abstractmethod
    def close(self) -> None: ...


def timed_out(task: Task, limit: float, how: str, worker: str) -> dict:
    """The outcome of a point stopped at its time limit (a row with status time_limit)."""
    row = {**time_limit_row(limit, how), "solve_s": limit, "worker": worker, "_values": dict(task.values)}
    return {"index": task.index, "rows": [row], "state": None, "built": 0, "worker": worker}


def cores() -> int:
    """The cores this process may run on (its CPU affinity, e.g. a container's share)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def worker_cap(spec, chains: int):
    """spec with `workers` capped at the cores and at the chains (at most one point of a chain is
    in flight, so more workers than chains idle), unless spec.force_workers; a warning says so."""
    cap = max(1, min(cores(), chains))
    if spec.workers <= cap or spec.force_workers:
        return spec
    log.warning("atlas: workers %d capped at %d (%d cores; %d chain(s) of points, one point of a chain at a "
                "time); --force-workers (force_workers: true) starts %d", spec.workers, cap, cores(), chains,
                spec.workers)
    return replace(spec, workers=cap)


