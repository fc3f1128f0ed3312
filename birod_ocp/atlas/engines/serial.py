"""serial: the points solved in this process, one at a time (the soft time limit: an alarm,
which interrupts Python code but not a hung C call). Its built NLPs stay in this process between
calls (worker._CACHE), which Atlas.evaluate (bisection) relies on."""
from __future__ import annotations

from ..worker import Task, run_task, worker_name
from .base import Engine

__all__ = ["ENGINE", "SerialEngine"]


class SerialEngine(Engine):
    name = "serial"
    slots = 1
    batch = False

    def __init__(self, time_limit=None):
        self.time_limit = time_limit
        self.queue = []

    @classmethod
    def from_spec(cls, spec) -> "SerialEngine":
        return cls(spec.time_limit)

    def start(self, job):
        self.job = job
        self.workers = [worker_name()]

    def submit(self, task: Task):
        self.queue.append(task)

    def wait(self, timeout=None):
        out = [run_task(self.job, t) for t in self.queue]
        self.queue = []
        return out

    def close(self):
        pass


ENGINE = SerialEngine
