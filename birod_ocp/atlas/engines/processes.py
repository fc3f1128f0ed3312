"""processes: W local worker processes (spawn or forkserver; BLAS and OpenMP pinned to one
thread through the environment they start with, threads.PINNED_ENV: BIROD_THREADS=1 too, so the
run-time thread policy gives them one thread), each with its own pipe, so a point past its time
limit is stopped by killing *its* worker and starting a fresh one -- the atlas never hangs, and
the other workers keep their built NLPs. A worker's warnings travel to the parent over its pipe
(_PipeLog) and are logged there once per atlas run: a note every worker makes (the structure
cache's "could not write to ..." where its directory is read-only, one per worker and structure)
reaches the run's own handler (the CLI's Reporter, -q) once, not once per worker on its stderr."""
from __future__ import annotations

import logging
import multiprocessing as mp
import os
import time
from multiprocessing.connection import wait as conn_wait

from ...threads import pinned_env
from ..worker import run_chain, run_task, worker_name
from .base import GRACE, Engine, timed_out

__all__ = ["ENGINE", "ProcessEngine"]
log = logging.getLogger(__name__)


class _PipeLog(logging.Handler):
    """A worker's handler: each warning (and error) sent to the parent as ("log", logger name,
    level, message), which logs it once per run (ProcessEngine._log)."""

    def __init__(self, conn):
        super().__init__(logging.WARNING)
        self.conn = conn

    def emit(self, record):
        try:
            self.conn.send(("log", record.name, record.levelno, record.getMessage()))
        except (OSError, ValueError):  # the parent has gone: nobody to tell
            pass


def _pool_main(conn, job):
    """A local worker: solve the tasks it is sent until told to stop (or killed). A task is one
    point, or (no time limit) a run of consecutive points of one chain (worker.run_chain). Its
    warnings go to the parent (_PipeLog), not to its own stderr."""
    root = logging.getLogger()
    root.handlers[:] = [_PipeLog(conn)]
    root.setLevel(logging.WARNING)
    conn.send(("ready", worker_name(), os.environ.get("OMP_NUM_THREADS")))
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg[0] == "stop":
            return
        if msg[0] == "chain":
            conn.send(("done_many", run_chain(job, msg[1], msg[2])))
            continue
        task = msg[1]
        # "start" arms the parent's kill deadline; without a time limit it is one wake-up per point saved
        start = (lambda: conn.send(("start", task.index))) if task.soft_limit else None
        out = run_task(job, task, on_start=start)
        conn.send(("done", out))


class _Proc:
    def __init__(self, ctx, job, n):
        parent, child = ctx.Pipe()
        self.proc = ctx.Process(target=_pool_main, args=(child, job), name=f"birod-atlas-{n}", daemon=True)
        self.proc.start()
        child.close()
        self.conn, self.task, self.deadline, self.groups = parent, None, None, set()
        self.name, self.threads = f"pid {self.proc.pid}", None

    def kill(self):
        self.proc.kill()
        self.proc.join(5)
        self.conn.close()


class ProcessEngine(Engine):
    """Local worker processes. Without a time limit a message carries up to batch_max consecutive
    points of one chain (run_chain in the worker: the same warm starts, so the same rows), so the
    parent handles one message and no warm-start state per point; with a time limit, a point per
    message, since its kill-on-timeout is per point. Measured (1,000-point planar atlas, 2 cores):
    the per-point round trip cost the parent ~1 ms of CPU per point, which the two workers need."""
    name = "processes"
    batch_max = 16  # points per message: checkpoint and progress granularity vs the parent's share

    def __init__(self, workers: int, start_method: str = "spawn", time_limit=None, chain: bool = True):
        self.ctx = mp.get_context(start_method)
        self.n, self.time_limit, self.slots = workers, time_limit, workers
        self.procs, self.started = [], 0
        self.workers, self.threads = [], []
        self.batch = not time_limit  # chains per message; a per-point limit needs a point per message
        self.chain = chain  # a batch warm-starts each point from the one before (worker.run_chain)
        self.logged = set()  # the workers' warnings logged in this run: (logger, level, message)

    @classmethod
    def from_spec(cls, spec) -> "ProcessEngine":
        return cls(spec.workers, spec.start_method, spec.time_limit, spec.chain)

    def _spawn(self):
        with pinned_env():
            p = _Proc(self.ctx, self.job, self.started)
        self.started += 1
        return p

    def start(self, job):
        self.job, self.logged = job, set()
        self.procs = [self._spawn() for _ in range(self.n)]

    def submit(self, task):
        first = task[0] if isinstance(task, list) else task
        msg = ("chain", task, self.chain) if isinstance(task, list) else ("task", task)
        idle = [p for p in self.procs if p.task is None]
        p = next((q for q in idle if first.group in q.groups), idle[0])  # a worker that built this NLP
        try:
            p.conn.send(msg)
        except (BrokenPipeError, OSError):  # it died while idle: a fresh worker takes the point
            i = self.procs.index(p)
            self._replace(p)
            p = self.procs[i]
            p.conn.send(msg)
        p.task, p.deadline = task, None
        p.groups.add(first.group)

    def wait(self, timeout=None):
        busy = [p for p in self.procs if p.task is not None]
        if not busy:
            return []
        now = time.monotonic()
        dl = [p.deadline for p in busy if p.deadline is not None]
        t = None if timeout is None else timeout
        if dl:
            t = max(0.0, min(dl) - now) if t is None else max(0.0, min(t, min(dl) - now))
        ready = conn_wait([p.conn for p in busy], timeout=t)
        out = []
        for p in busy:
            if p.conn in ready:
                out += self._receive(p)
        now = time.monotonic()
        for p in list(self.procs):
            if p.task is not None and p.deadline is not None and now >= p.deadline:
                log.warning("point %d passed its time limit: killing worker %s", p.task.index, p.name)
                out.append(timed_out(p.task, self.time_limit, "its worker process was killed and replaced",
                                      p.name))
                self._replace(p)
        return out

    def _receive(self, p):
        out = []
        while p.task is not None and p.conn.poll():
            try:
                msg = p.conn.recv()
            except (EOFError, OSError):  # the worker died (a crash in C code): the points are rows
                for t in p.task if isinstance(p.task, list) else [p.task]:
                    row = {"status": "worker_died", "success": False, "method": None, "start": None,
                           "iterations": None, "max_residual": None, "solve_s": None, "worker": p.name,
                           "message": f"the worker process died (exit code {p.proc.exitcode}) solving this "
                                      "point or one before it in its chain; it was replaced",
                           "_values": dict(t.values)}
                    out.append({"index": t.index, "rows": [row], "state": None, "built": 0, "worker": p.name})
                self._replace(p)
                return out
            if msg[0] == "log":
                self._log(*msg[1:])
            elif msg[0] == "ready":
                p.name, p.threads = msg[1], msg[2]
                self.workers.append(msg[1])
                self.threads.append(msg[2])
            elif msg[0] == "start" and self.time_limit:
                p.deadline = time.monotonic() + self.time_limit + GRACE
            elif msg[0] == "done":
                p.task, p.deadline = None, None
                out.append(msg[1])
            elif msg[0] == "done_many":
                p.task, p.deadline = None, None
                out += msg[1]
        return out

    def _log(self, name: str, level: int, text: str) -> None:
        """A worker's warning, logged here under its logger's name the first time in this run (every
        worker makes a process's once-only notes: one line for the run, not one per worker)."""
        if (name, level, text) not in self.logged:
            self.logged.add((name, level, text))
            logging.getLogger(name).log(level, "%s", text)

    def _replace(self, p):
        p.kill()
        i = self.procs.index(p)
        self.procs[i] = self._spawn()

    def close(self):
        for p in self.procs:
            try:
                p.conn.send(("stop",))
            except (OSError, BrokenPipeError):
                pass
        for p in self.procs:
            p.proc.join(5)
            if p.proc.is_alive():
                p.proc.kill()
                p.proc.join(5)
        self.procs = []


ENGINE = ProcessEngine
