"""The atlas driver: plan the points, hand them to an engine chain by chain, record every point
as it finishes, resume from the records.

Scheduling: each chain (plan.py) is a sequence of points in which a point is submitted when its
predecessor has finished, with the predecessor's primal-dual point as its warm start (none after
a failure: the next point starts cold). At most `engine.slots` points are in flight, one per
chain, so W workers keep busy as long as there are W chains left; chains of one rebuild group
are consecutive and a local engine hands a point to a worker that already built its NLP.
Because every chain is computed by the same sequence of solves from the same starts, serial,
local-process and Dask runs give the same table (the engine only changes `worker`, `solve_s`).
"""
from __future__ import annotations

import hashlib
import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .checkpoint import AtlasStore
from .engines import registry as engines
from .engines.base import worker_cap
from .plan import make_plan
from .table import columns
from .worker import Job, Task
from ..post import dataframes
from ..post.notebook import atlas_html
from ..post.writers import registry as writers
from ..post.writers.base import TableData
from ..version import package_version

__all__ = ["Atlas", "AtlasResult", "digest", "provenance"]
log = logging.getLogger(__name__)


@dataclass
class AtlasResult:
    """rows: the tidy table (list of dicts, point order); stats: computed, skipped, nlps_built,
    tasks (engine submissions: a point each, or a chain each on a batched engine), wall_s, engine,
    workers, failed, time_limit; scene: the atlas' scene and keys: its keys (their units, for
    to_pandas and the HTML summary)."""
    rows: list[dict]
    columns: list[str]
    out_dir: Path | None
    stats: dict[str, Any]
    scene: Any = field(default=None, repr=False)
    keys: tuple[str, ...] = ()

    @property
    def success(self) -> bool:
        return all(r.get("success") for r in self.rows)

    def column(self, key: str) -> np.ndarray:
        return np.array([np.nan if r.get(key) is None else r.get(key) for r in self.rows], float)

    def to_pandas(self) -> Any:
        """The table (atlas.csv's: one row per point and branch, in the column order of
        atlas/table.columns; failed points are rows too) as a pandas DataFrame; df.attrs["units"] =
        {column: unit}, df.attrs["keys"] the atlas keys. Needs pandas (pip install "birod_ocp[notebook]")."""
        units = dataframes.atlas_units(self.columns, self.keys, self.scene)
        meta = {"keys": list(self.keys), "scene": self.scene.name if self.scene is not None else ""}
        return dataframes.table_frame(self.rows, self.columns, units, meta)

    def _repr_html_(self) -> str:
        """A short HTML summary for notebooks (post/notebook.atlas_html)."""
        return atlas_html(self)


class _NullStore:
    """No output directory (Python API without out=): nothing written, nothing resumed."""
    dir = None

    def load(self):
        return {}

    def __getattr__(self, name):
        return lambda *a, **k: None


def digest(scene, spec) -> str:
    raw = scene.raw
    for k in ("atlas", "outputs", "sweep"):
        raw.pop(k, None)
    text = json.dumps({"format": 1, "scene": raw, "spec": spec.fingerprint()}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def provenance(scene, spec, dig) -> dict:
    import platform
    from importlib import metadata

    def version(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return None

    return {"birod_ocp": package_version(), "casadi": version("casadi"), "numpy": np.__version__,
            "python": platform.python_version(), "dask": version("distributed"), "pyarrow": version("pyarrow"),
            "scene": scene.name, "source": scene.source, "scene_hash": dig, "options": spec.fingerprint(),
            "engine": {"workers": spec.workers, "dask": spec.dask, "start_method": spec.start_method,
                       "time_limit": spec.time_limit}}


class Atlas:
    def __init__(self, scene, spec, param_keys, rebuild_keys, out=None, resume=False, retry_failed=False,
                 hook=None, progress=None, engine: str | None = None):
        """engine: the name of the engine that solves the points (atlas/engines/registry.py; None:
        the one the spec's keys ask for, registry.name_for: dask, processes or serial)."""
        if not spec.stability and scene.data["solve"]["stability"] != "off":
            # the stability index is asked for (atlas `stability: true`), not paid for by default: it
            # doubled the cost of a point (measured: 14 of 28 ms per open-biring point)
            scene = scene.with_overrides(["solve.stability=off"])
        self.plan = make_plan(spec, param_keys, rebuild_keys)
        self.scene, self.spec = scene, worker_cap(spec, len(self.plan.chains))
        self.digest = digest(scene, spec)
        self.job = Job(self.digest, scene, param_keys, rebuild_keys, spec.quantities, spec.branches, hook)
        self.store = AtlasStore(out, self.digest) if out is not None else _NullStore()
        self.resume, self.retry_failed, self.progress = resume, retry_failed, progress
        self.engine_name = engines.spec(engine or engines.name_for(self.spec)).name  # unknown: UnknownEngine

    def run(self) -> AtlasResult:
        t0 = time.perf_counter()
        store, plan, spec = self.store, self.plan, self.spec
        engines.spec(self.engine_name).check(spec)  # before anything is written (issue 32: a scheduler away)
        if self.resume:
            store.check()
        else:
            store.clear()
        done = store.load() if self.resume else {}
        if self.retry_failed:
            done = {k: r for k, r in done.items() if all(row.get("success") for row in r["rows"])}
        done = self._trusted(done)
        meta = provenance(self.scene, spec, self.digest)
        store.write_manifest({"points": len(plan.points), "keys": list(plan.keys), "parameters": list(plan.param_keys),
                              "rebuild": list(plan.rebuild_keys), "provenance": meta, "finished": False})
        todo: list[tuple[int, list[int]]] = []  # (chain, positions left)
        for c, chain in enumerate(plan.chains):
            left = [pos for pos, i in enumerate(chain) if plan.points[i].id not in done]
            if left:
                todo.append((c, left))
        skipped = len(plan.points) - sum(len(t) for _, t in todo)
        records = dict(done)
        stats: dict[str, Any] = {"points": len(plan.points), "skipped": skipped, "computed": 0, "nlps_built": 0,
                                 "chains": len(plan.chains), "tasks": 0,
                                 "records_failed": (store.failed + len(store.bad_states))
                                 if isinstance(store, AtlasStore) else 0}
        states: dict[tuple[int, int], Any] = {}  # (chain, position): warm-start state
        engine = engines.make(self.engine_name, spec)
        engine.start(self.job)
        inflight: dict[int, tuple[int, int, list[int]]] = {}  # point index: (chain, position, left)
        finished = skipped
        if self.progress:
            self.progress(finished, len(plan.points))
        try:
            while todo or inflight:
                while todo and len({v[0] for v in inflight.values()}) < engine.slots:  # chains in flight
                    c, left = todo.pop(0)
                    pos = left.pop(0)
                    point = plan.points[plan.chains[c][pos]]
                    guess = None
                    if spec.chain and pos > 0:
                        guess = states.get((c, pos - 1)) or store.state(c, pos - 1)
                    task = Task(point.index, point.values, point.group, guess, spec.time_limit)
                    stats["tasks"] += 1
                    if not engine.batch:
                        engine.submit(task)
                        inflight[point.index] = (c, pos, left)
                        continue
                    # the chain's next consecutive points as one task (worker.run_chain: warm-started
                    # in the worker exactly as here, so the same rows; one engine round trip per chain)
                    run = [pos]
                    cap = engine.batch_max or len(left) + 1  # Dask: the whole run
                    while left and left[0] == run[-1] + 1 and len(run) < cap:
                        run.append(left.pop(0))
                    batch = [task] + [Task(p.index, p.values, p.group, None, spec.time_limit)
                                      for p in (plan.points[plan.chains[c][q]] for q in run[1:])]
                    engine.submit(batch)
                    for q, t in zip(run, batch):
                        inflight[t.index] = (c, q, left if q == run[-1] else [])
                for out in engine.wait(timeout=0.5):
                    c, pos, left = inflight.pop(out["index"])
                    point = plan.points[out["index"]]
                    if out["state"] is not None and spec.chain and pos + 1 < len(plan.chains[c]):
                        store.save_state(c, pos, out["state"])  # before its line: see checkpoint.py
                        states[(c, pos)] = out["state"]
                    rec = {"id": point.id, "index": point.index, "rows": [self._row(point, r) for r in out["rows"]]}
                    store.append(rec)
                    records[point.id] = rec
                    states.pop((c, pos - 1), None)
                    store.drop_state(c, pos - 1)
                    stats["computed"] += 1
                    stats["nlps_built"] += out["built"]
                    finished += 1
                    if self.progress:
                        self.progress(finished, len(plan.points), rec["rows"][0])
                    if left:
                        todo.insert(0, (c, left))  # continue this chain next (its worker has its NLP)
        finally:
            engine.close()
        stats.update(wall_s=time.perf_counter() - t0, engine=engine.name, workers=list(engine.workers),
                     worker_blas_threads=engine.threads)
        rows = [r for rec in sorted(records.values(), key=lambda r: r["index"]) for r in rec["rows"]]
        stats["failed"] = sum(not r.get("success") for r in rows)
        stats["time_limit"] = sum(r.get("status") == "time_limit" for r in rows)
        cols = columns(rows, plan.keys)
        if store.dir is not None:
            table = TableData(rows, cols, meta)
            tables = {w.name: w.write(table, store.dir) for w in writers.chosen("atlas")}  # csv, parquet, ...
            stats["parquet"] = bool(tables.get("parquet"))  # False: pyarrow is not installed
            store.written |= {p for paths in tables.values() for p in paths}
            store.write_manifest({"points": len(plan.points), "keys": list(plan.keys),
                                  "parameters": list(plan.param_keys), "rebuild": list(plan.rebuild_keys),
                                  "provenance": meta, "finished": True, "stats": stats})
        return AtlasResult(rows, cols, store.dir, stats, self.scene, tuple(plan.keys))

    def _trusted(self, done: dict) -> dict:
        """The finished points a resumed chain may build on. A chain whose next point lacks the
        warm-start state of its successful predecessor (deleted, or failing its checksum), or
        that has a hole after a lost record, is recomputed from its start: each of its points
        then gets the warm start an uninterrupted run gave it (a cold start would change rows)."""
        store, plan = self.store, self.plan
        if not self.spec.chain or self.spec.branches == "all" or not isinstance(store, AtlasStore):
            return done  # no warm starts (branches: all enumerates from cold starts)
        lost = store.failed > 0
        keep = dict(done)
        for c, chain in enumerate(plan.chains):
            ids = [plan.points[i].id for i in chain]
            have = [i in done for i in ids]
            if not any(have) or all(have):
                continue
            first = have.index(False)
            redo = lost and any(have[first:])
            if first > 0 and have[first - 1]:
                ok = all(r.get("success") for r in done[ids[first - 1]]["rows"])
                state = store.state(c, first - 1)
                if ok and state is None:
                    store.bad_states.add(c)  # a lost record: reported with the failed ones
                redo = redo or c in store.bad_states
            if redo:
                log.warning("atlas: chain %d is recomputed from its start (a checkpoint record was lost)", c)
                for i in ids:
                    keep.pop(i, None)
        return keep

    def evaluate(self, points: list, engine=None) -> list:
        """Solve extra points of this atlas -- [{key: value} over the atlas' keys, ...] -- with its
        job (the same worker task, NLP and row format as the table's points), each from a cold
        start, none recorded in the output directory: [[row, ...] per point] (a row per branch
        with branches: all). For refinements such as bisection (refine.py); `engine` (started
        with this atlas' job) lets a caller keep one engine across calls, else a serial one is
        used, which keeps its built NLPs between calls in this process (worker._CACHE)."""
        from .plan import Point, point_id

        keys = self.plan.keys
        tasks = []
        for i, vals in enumerate(points):
            if set(vals) != set(keys):
                raise ValueError(f"evaluate: points need the atlas keys {list(keys)}, got {sorted(vals)}")
            values = tuple((k, float(vals[k])) for k in keys)
            group = tuple(float(vals[k]) for k in self.plan.rebuild_keys)
            pt = Point(i, point_id(values), values, group)
            tasks.append((pt, Task(i, values, group, None, self.spec.time_limit)))
        own = engine is None
        if own:
            engine = engines.make("serial", self.spec)
            engine.start(self.job)
        out = {}
        try:
            pending = list(tasks)
            inflight = 0
            while pending or inflight:
                while pending and inflight < engine.slots:
                    engine.submit(pending.pop(0)[1])
                    inflight += 1
                for o in engine.wait(timeout=0.5):
                    out[o["index"]] = o
                    inflight -= 1
        finally:
            if own:
                engine.close()
        return [[self._row(pt, r) for r in out[pt.index]["rows"]] for pt, _ in tasks]

    @staticmethod
    def _row(point, r) -> dict:
        row = {"point": point.index, "id": point.id, **dict(point.values)}
        row.update({k: v for k, v in r.items() if not k.startswith("_")})
        for k, v in row.items():
            if isinstance(v, (np.floating, np.integer)):
                row[k] = v.item()
        return row
