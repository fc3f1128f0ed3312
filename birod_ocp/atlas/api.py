"""The Python API of atlases.

    from birod_ocp.atlas import run_atlas
    res = run_atlas(scene, grid=["Ep=0.01:100:21:log", "attachment.distance=0.05:0.15:11"],
                    workers=2, out="atlas-out", resume=True)
    res.rows, res.columns, res.stats, res.column("reference_curvature_uhat2.mean")

Keywords override the scene's `atlas:` block (spec.py); errors name the keyword (source
'<run_atlas() arguments>', or the CLI's flags) or the scene key path (atlas.grid[1], ...).
"""
from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from .driver import Atlas, AtlasResult
from .plan import classify_keys
from ..models import registry
from .spec import AtlasSpec, parse_spec

if TYPE_CHECKING:
    from ..scene.loader import Scene

__all__ = ["run_atlas", "atlas", "resolve"]


def resolve(scene: Scene, named: Mapping[str, Any], source: str = "<run_atlas() arguments>",
            names: Mapping[str, str] | None = None) -> tuple[AtlasSpec, tuple, tuple]:
    """(AtlasSpec, NLP-parameter keys, rebuild keys) from the scene's atlas block updated by
    `named` (keywords or flags); errors name `names[key]` (e.g. '--grid') for a named key."""
    block, ctx = scene.keyword_block("atlas", named, exclusive=(("grid", "sample"),), source=source, names=names)
    spec, fail = parse_spec(block, ctx), ctx.report
    # branches: all -- the analytic enumeration where the model has one (it reads the model's
    # numbers: every key rebuilt), else deflation on one NLP (strategy/deflation.py: keys stay parameters)
    analytic = spec.branches == "all" and registry.spec(scene.model).branches is not None
    if spec.sample is None:
        ends = {a.key: (a.start, a.stop) for a in spec.axes}
        where = {a.key: f"grid[{i}]" for i, a in enumerate(spec.axes)}
    else:
        ends = {k: (lo, hi) for k, lo, hi, _ in spec.sample.ranges}
        where = {r[0]: f"sample[{i}]" for i, r in enumerate(spec.sample.ranges, 1)}

    def fail_key(key: str, expected: str, found: str) -> None:
        fail(where[key], expected, found)

    params, rebuild = classify_keys(scene, spec.keys, ends, analytic, fail_key)
    return spec, params, rebuild


def atlas(scene: Scene | str | os.PathLike, *, out: str | os.PathLike | None = None, resume: bool = False,
          retry_failed: bool = False, hook: Callable[[dict], object] | None = None,
          progress: Callable[..., object] | None = None, engine: str | None = None, **keys: Any) -> Atlas:
    """An Atlas ready to run (see run_atlas)."""
    if isinstance(scene, (str, bytes)) or hasattr(scene, "__fspath__"):
        from ..scene import load_scenes

        scene = load_scenes(scene)[0]
    spec, params, rebuild = resolve(scene, keys)  # the block's `out` is the CLI's default only
    return Atlas(scene, spec, params, rebuild, out=out, resume=resume, retry_failed=retry_failed, hook=hook,
                 progress=progress, engine=engine)


def run_atlas(scene: Scene | str | os.PathLike, *, out: str | os.PathLike | None = None, resume: bool = False,
              retry_failed: bool = False, hook: Callable[[dict], object] | None = None,
              progress: Callable[..., object] | None = None, engine: str | None = None,
              **keys: Any) -> AtlasResult:
    """Solve the scene at every point of a grid or sample and return the table (AtlasResult).

    keys (override the scene's atlas: block): grid=['key=start:stop:n[:log]', ...] or
    sample=['lhs:N', 'key=lo:hi[:log]', ...], seed, quantities=[summary keys], chain (warm starts
    along grid lines), time_limit (s per point), workers (local processes; 0 = serial), dask
    ('local' or a scheduler address), start_method ('spawn' | 'forkserver'), branches ('one' | 'all').
    out: directory for atlas.csv / atlas.parquet / atlas.json / points.jsonl (None: nothing
    written, whatever the block's `out`, which is the CLI's default); resume: skip the points
    already in out; retry_failed: recompute failed ones;
    hook(values): called in the worker before each solve (picklable); progress(done, total, row);
    engine: an engine's name (atlas/engines/registry.py; None: the one `workers` / `dask` ask for)."""
    return atlas(scene, out=out, resume=resume, retry_failed=retry_failed, hook=hook, progress=progress,
                 engine=engine, **keys).run()
