"""The points of an atlas and the order they are solved in.

* `classify_keys`: which keys are NLP parameters (one built NLP re-solved, no rebuild) and which
  are *rebuild keys* (any other numeric scene value: the Problem is built per distinct value, and
  points are grouped by those values so a worker builds each group's NLP once).
* `grid_points` / `lhs_points`: the points, in a canonical order (grid: C order over the axes,
  the last axis fastest; sample: the sample's order) -- the table's order, whatever the engine.
* `chains`: continuation chains. On a grid, the lines along the last NLP-parameter axis: the first
  point of a line starts cold, each next one is warm-started from its neighbour. For a sample, a
  greedy nearest-neighbour tour (in coordinates scaled to [0, 1]) cut into chains of about sqrt(N)
  points. Chains never cross a rebuild group; chains of a group are consecutive.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError, describe
from ..scene.parameters import TIME, canonical, format_override, get_value, is_nlp_parameter

__all__ = ["Point", "Plan", "classify_keys", "make_plan", "point_id", "scene_override"]


@dataclass(frozen=True)
class Point:
    index: int        # position in the table
    id: str           # hash of its parameter values (resume key)
    values: tuple     # ((key, value), ...) in the atlas' key order
    group: tuple      # values of the rebuild keys (one NLP per group and worker)


@dataclass(frozen=True)
class Plan:
    keys: tuple
    param_keys: tuple
    rebuild_keys: tuple
    points: tuple     # Point, by index
    chains: tuple     # (point indices in solve order, ...)


def point_id(values) -> str:
    """Hash of the point's parameter values (keys and exact float reprs)."""
    text = json.dumps([[k, repr(float(v))] for k, v in values])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def scene_override(scene, key: str, value: float) -> str:
    """The --set text that puts `key` at `value` (for messages and records; the atlas itself
    passes numbers: Scene.with_values)."""
    return format_override(key, value, scene.data["parameters"]["symbols"])


def classify_keys(scene, keys, ends: dict, rebuild_all: bool, fail) -> tuple[tuple, tuple]:
    """(NLP-parameter keys, rebuild keys); rebuild_all: every key rebuilt (the analytic branch
    enumeration reads the model's numbers, not p). Every key is checked at the ends of its range (a
    located SceneError from the scene validator if a value is invalid, an unknown key or a value
    that is not a number); `fail(key, expected, found)` names the key of the atlas."""
    params, rebuild = [], []
    seen = {}
    for key in keys:
        name = canonical(key)
        if name in seen:  # 't' and 'growth.time', or one key twice: one parameter named twice
            fail(key, "each parameter once", f"{key!r} and {seen[name]!r} name the same parameter {name!r}")
        seen[name] = key
        is_param = is_nlp_parameter(scene, name)
        if not is_param:
            v = get_value(scene.raw, key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                fail(key, "a numeric scene value (an NLP parameter, or a number such as rods.minus.length "
                          "that is rebuilt per value)", f"{key} = {describe(v)}")
        for v in ends[key]:
            try:
                scene.with_values({key: v})
            except SceneError as exc:  # unknown key, value outside the scene format's domain
                fail(key, exc.expected, f"{exc.found} (at {exc.keypath} = {v:g})")
        (params if is_param and not rebuild_all else rebuild).append(key)
    if params:
        promote = [canonical(k) for k in params if canonical(k) != TIME and canonical(k) not in scene.parameters]
        scene.with_parameters(promote)  # a key that cannot be an NLP parameter here: located error
    return tuple(params), tuple(rebuild)


def _grid(axes) -> list:
    vals = [a.values() for a in axes]
    mesh = np.meshgrid(*[np.arange(len(v)) for v in vals], indexing="ij")
    idx = np.stack([m.ravel() for m in mesh], axis=1)  # C order: last axis fastest
    return [tuple(vals[j][i] for j, i in enumerate(row)) for row in idx]


def lhs(n: int, ranges, seed: int) -> np.ndarray:
    """Latin hypercube: (n, d) points, one in each of n equal strata per key, strata paired by
    independent random permutations; log ranges are stratified in log."""
    rng = np.random.default_rng(seed)
    d = len(ranges)
    u = (np.stack([rng.permutation(n) for _ in range(d)], axis=1) + rng.random((n, d))) / n
    out = np.empty((n, d))
    for j, (_, lo, hi, log) in enumerate(ranges):
        out[:, j] = np.exp(np.log(lo) + u[:, j] * (np.log(hi) - np.log(lo))) if log else lo + u[:, j] * (hi - lo)
    return out


def _tour(x: np.ndarray) -> list:
    """Greedy nearest-neighbour order of the rows of x (n, d), starting at the lowest corner."""
    n = len(x)
    left = np.ones(n, bool)
    cur = int(np.argmin(x.sum(axis=1)))
    order = [cur]
    left[cur] = False
    for _ in range(n - 1):
        d = ((x - x[cur]) ** 2).sum(axis=1)
        d[~left] = np.inf
        cur = int(np.argmin(d))
        order.append(cur)
        left[cur] = False
    return order


def make_plan(spec, param_keys, rebuild_keys) -> Plan:
    keys = spec.keys
    if spec.sample is None:
        rows = _grid(spec.axes)
        scaled = None
    else:
        X = lhs(spec.sample.n, spec.sample.ranges, spec.seed)
        rows = [tuple(float(v) for v in r) for r in X]
        scaled = np.empty_like(X)
        for j, (_, lo, hi, log) in enumerate(spec.sample.ranges):
            scaled[:, j] = (np.log(X[:, j] / lo) / np.log(hi / lo)) if log else (X[:, j] - lo) / (hi - lo)
    rpos = [keys.index(k) for k in rebuild_keys]
    points = []
    for i, r in enumerate(rows):
        values = tuple(zip(keys, r))
        points.append(Point(i, point_id(values), values, tuple(r[j] for j in rpos)))
    if len({p.id for p in points}) != len(points):
        raise SceneError("<atlas>", "sample" if spec.sample is not None else "grid",
                         "points with distinct values (their ids are the resume keys)",
                         "two points with equal values: a wider range or fewer points")
    groups = {}
    for p in points:
        groups.setdefault(p.group, []).append(p.index)
    chains = []
    for members in groups.values():  # groups in first-seen order, chains of a group together
        if not spec.chain:
            chains += [[i] for i in members]
        elif spec.sample is None:
            chains += _grid_lines(spec, members, points, param_keys)
        else:
            order = [members[j] for j in _tour(scaled[members])]
            size = max(1, math.ceil(math.sqrt(len(order))))
            chains += [order[k:k + size] for k in range(0, len(order), size)]
    return Plan(keys, tuple(param_keys), tuple(rebuild_keys), tuple(points), tuple(tuple(c) for c in chains))


def _grid_lines(spec, members, points, param_keys) -> list:
    """Lines of the grid along the last NLP-parameter axis (the last axis if none is one)."""
    keys = [a.key for a in spec.axes]
    along = max((j for j, k in enumerate(keys) if k in param_keys), default=len(keys) - 1)
    lines = {}
    for i in members:
        vals = [v for _, v in points[i].values]
        lines.setdefault(tuple(v for j, v in enumerate(vals) if j != along), []).append(i)
    return list(lines.values())  # members are in index order, so each line runs start -> stop
