"""The task every engine runs: solve one atlas point in a worker.

A worker (this process for the serial engine, a spawned process, a Dask worker) builds the
Problem once per atlas and per NLP signature (the values of the rebuild keys) and keeps it in
`_CACHE`; every point re-solves it with its NLP-parameter values, warm-started from the chain
neighbour's primal-dual point when there is one. A warm solve that fails is retried cold (the
model's guess, with the cold start's homotopy), so a chain that breaks restarts by itself.

Nothing here raises for a bad point: a failed solve, an invalid value, an exception or a time
limit is a row with its status. `Job` and `Task` are plain picklable data; the Problem is never
pickled (CasADi Functions do not pickle).

Hooks: `job.hook(values)` runs before each solve (instrumentation; `Delay` makes chosen points
slow, to test time limits); stability columns come from the model's `stability` capability when
a model declares one (`ModelSpec.stability(problem, result) -> {column: value}`; not built yet).
"""
from __future__ import annotations

import os
import signal
import socket
import threading
import time
from dataclasses import dataclass

from ..colloc.transcription import Transcription
from ..errors import SceneError
from ..problem import Problem
from ..result import warm_guess
from ..scene.parameters import TIME, is_time
from ..strategy.branches import DEFLATION, route
from ..sweep.records import flatten

__all__ = ["Job", "Task", "run_task", "run_chain", "Delay", "PointTimeout", "worker_name"]

_CACHE: dict = {}
_CACHE_SIZE = 8


class PointTimeout(Exception):
    """The point's time limit passed (raised by the soft limit's alarm)."""


@dataclass(frozen=True)
class Job:
    """What every worker needs once per atlas (picklable)."""
    digest: str
    scene: object
    param_keys: tuple
    rebuild_keys: tuple
    quantities: tuple | None = None
    branches: str = "one"
    hook: object = None


@dataclass(frozen=True)
class Task:
    index: int
    values: tuple               # ((key, value), ...)
    group: tuple
    guess: dict | None = None   # {'x', 'lam_x', 'lam_g'} of the chain neighbour
    soft_limit: float | None = None  # seconds; SIGALRM in the main thread (serial / local processes)


@dataclass
class Delay:
    """Instrumentation hook: sleep `seconds` before solving points where `key` == `value`
    (deterministic stand-in for a hung solve in tests and demonstrations). uninterruptible:
    SIGALRM is blocked meanwhile, like a solver stuck in C code that no alarm can stop."""
    key: str
    value: float
    seconds: float
    uninterruptible: bool = False

    def __call__(self, values: dict):
        if abs(values.get(self.key, float("nan")) - self.value) > 1e-12 * max(1.0, abs(self.value)):
            return
        if not self.uninterruptible:
            time.sleep(self.seconds)
            return
        signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGALRM])
        try:
            time.sleep(self.seconds)
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGALRM])


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _problem(job: Job, group: tuple):
    """The worker's Problem for this atlas and NLP signature, built on first use."""
    key = (job.digest, group)
    if key in _CACHE:
        _CACHE[key] = _CACHE.pop(key)  # most recently used last
        return _CACHE[key], 0
    n0 = Transcription.built
    scene = job.scene
    if job.rebuild_keys:
        scene = scene.with_values(dict(zip(job.rebuild_keys, group)))  # numbers, no text
    prob = Problem(scene, parameters=job.param_keys)
    while len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = prob
    return prob, Transcription.built - n0


def _alarm(limit):
    """A context manager raising PointTimeout after `limit` s in the main thread (else no-op)."""
    class _A:
        def __enter__(self):
            self.on = (bool(limit) and threading.current_thread() is threading.main_thread()
                       and hasattr(signal, "setitimer"))
            if self.on:
                def handler(signum, frame):
                    raise PointTimeout()
                self.old = signal.signal(signal.SIGALRM, handler)
                signal.setitimer(signal.ITIMER_REAL, float(limit))

        def __exit__(self, *exc):
            if self.on:
                signal.setitimer(signal.ITIMER_REAL, 0.0)
                signal.signal(signal.SIGALRM, self.old)
            return False
    return _A()


def time_limit_row(limit: float, how: str) -> dict:
    return {"status": "time_limit", "success": False, "method": None, "start": None, "iterations": None,
            "max_residual": None,
            "message": f"the point took longer than the time limit of {limit:g} s and was stopped ({how}); "
                       "the next point of its chain starts cold. Raise --time-limit, or check this point alone "
                       "with birod solve --set."}


def run_task(job: Job, task: Task, on_start=None) -> dict:
    """Solve one point: {'index', 'rows': [row, ...], 'state': warm-start arrays or None,
    'built': NLPs built for it, 'worker'}. Never raises for a bad point."""
    values = dict(task.values)
    out = {"index": task.index, "state": None, "built": 0, "worker": worker_name()}
    n0 = Transcription.built
    try:
        prob, _ = _problem(job, task.group)
    except SceneError as exc:
        out["rows"] = [_row(values, {"status": "invalid_scene", "success": False, "message": str(exc)}, 0.0)]
        return out
    except Exception as exc:  # a model that cannot be built here: a row, not a crash
        out["rows"] = [_row(values, {"status": "error", "success": False, "message": f"build: {exc!r}"}, 0.0)]
        return out
    if on_start is not None:
        on_start()
    t0 = time.perf_counter()
    try:
        with _alarm(task.soft_limit):
            if job.hook is not None:
                job.hook(values)
            if job.branches == "all":
                rows = _branches(prob, values, job)
            else:
                res, start = _solve(prob, job, values, task.guess)
                row = {"status": res.status, "success": bool(res.success), "method": res.method, "start": start,
                       "iterations": res.iterations, "max_residual": res.max_residual, "message": res.message}
                # a failed solve's iterate is not an equilibrium: its summary columns stay empty
                row.update(_quantities(flatten(res.summary or {}) if res.success else {}, job.quantities,
                                       missing=None if not res.success else float("nan")))
                row.update(_stability(prob, res))
                rows = [row]
                if res.success and res.raw is not None:
                    out["state"] = {k: res.raw[k] for k in ("x", "lam_x", "lam_g", "scales") if k in res.raw}
    except PointTimeout:
        rows = [time_limit_row(task.soft_limit, "by the worker's alarm")]
        _CACHE.pop((job.digest, task.group), None)  # interrupted anywhere: rebuild, never reuse
    except SceneError as exc:  # a value inside the range outside the scene format's domain
        rows = [{"status": "invalid_scene", "success": False, "message": str(exc)}]
    except Exception as exc:
        rows = [{"status": "error", "success": False, "message": repr(exc)}]
    dt = time.perf_counter() - t0
    out["rows"] = [_row(values, r, dt) for r in rows]
    out["built"] = Transcription.built - n0
    return out


def run_chain(job: Job, tasks: list, chain: bool = True) -> list:
    """Solve consecutive points of one continuation chain in this worker, in order: [outcome of
    run_task, ...]. The first task carries its warm start (or none); each next one is warm-started
    from its predecessor's state when `chain` and that point succeeded, else cold -- exactly what
    the driver does when it hands the points over one at a time, so a batched chain gives the
    same rows. One task per chain instead of one per point: an engine's per-task cost (a Dask
    task costs milliseconds of scheduling and transfer) is paid once per chain. The last
    outcome's state is kept (the driver saves it for a resumed chain); the others are dropped,
    since the next point of the chain already used them here."""
    outs, guess = [], None
    for k, task in enumerate(tasks):
        if k:
            task = Task(task.index, task.values, task.group, guess, task.soft_limit)
        out = run_task(job, task)
        guess = out["state"] if chain else None
        outs.append(out)
    for out in outs[:-1]:
        out["state"] = None
    return outs


def _row(values, r, dt):
    return {**r, "solve_s": dt, "worker": worker_name(), "_values": values}


def _point_parameters(prob, job, values) -> dict:
    """The point's values of this NLP's parameters (the growth time only where the physics reads it)."""
    p = {k: v for k, v in values.items() if k in job.param_keys}
    if TIME not in prob.parameter_names:  # physics that does not depend on the growth time
        p = {k: v for k, v in p.items() if not is_time(k)}
    return p


def _solve(prob, job, values, guess):
    p = _point_parameters(prob, job, values)
    if guess is not None:
        res = prob.solve(p=p, guess=warm_guess(guess))
        if res.success:
            return res, "warm"
        return prob.solve(p=p), "warm,cold"
    return prob.solve(p=p), "cold"


def _deflated_rows(prob, values, job) -> list:
    branches, report = prob.solve_all(_point_parameters(prob, job, values))
    rows = []
    for b in branches:
        res, r = b.result, b.row()
        row = {"branch": r["branch"], "k": b.k, "status": res.status, "success": bool(res.success),
               "method": res.method, "start": r["found_by"], "iterations": res.iterations,
               "max_residual": res.max_residual, "message": f"deflation: {report['stopped_by']}",
               "energy": r["energy"], "index": b.index, "nearest_branch": r["nearest_branch"]}
        row.update(_quantities(flatten(res.summary or {}), job.quantities))
        row.update(_stability(prob, res))
        rows.append(row)
    return rows or [{"status": "no_branch", "success": False,
                     "message": f"deflation found no equilibrium ({report['stopped_by']})"}]


def _quantities(flat: dict, wanted, missing=float("nan")):
    """The wanted summary columns of a flattened summary; a non-scalar quantity (`end_position`,
    `g`) is expanded into its components (`end_position.0`, `end_position.1`; `g.mean`, ...)."""
    if wanted is None:
        return flat
    out = {}
    for q in wanted:
        parts = {k: v for k, v in flat.items() if k.startswith(q + ".")} if q not in flat else {}
        out.update(parts or {q: flat.get(q, missing)})
    return out


def _stability(prob, res) -> dict:
    """Hook: stability columns (e.g. 'stability_index') from the model's capability, when one is
    declared; none today (being built separately), so no columns."""
    fn = getattr(prob.spec, "stability", None)
    if fn is None or not res.success:
        return {}
    return dict(fn(prob, res))


def _branches(prob, values, job) -> list:
    """branches: all -- one row per branch: the analytic enumeration of a model that has one (the
    values rebuilt into the scene), else every equilibrium deflation finds at the point's values on
    this one NLP (strategy/deflation.py; no rebuild per point)."""
    if route(prob) == DEFLATION:  # the one decision of the route (strategy/branches.py)
        return _deflated_rows(prob, values, job)
    rows = []
    for b in prob.spec.branches.enumerate(prob):
        r = b.row()
        res = b.result
        row = {"branch": r["branch"], "k": r["k"], "status": res.status if res is not None else r["status"],
               "success": bool(res is not None and res.success), "method": getattr(res, "method", None),
               "start": "branch", "iterations": getattr(res, "iterations", None),
               "max_residual": getattr(res, "max_residual", None), "message": r["status"],
               "theta_min": r["theta_min"], "theta_max": r["theta_max"], "energy": r["energy"],
               "handedness": r["handedness"]}
        if res is not None and res.success:
            row.update(_quantities(flatten(res.summary or {}), job.quantities))
            row.update(_stability(prob, res))
        rows.append(row)
    return rows
