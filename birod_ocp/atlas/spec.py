"""What an atlas asks for: the `atlas:` block of a scene, CLI flags or `run_atlas` keywords, validated.

    atlas:
      grid: [Ep=0.01:100:21:log, attachment.distance=0.05:0.15:11]   # key=start:stop:n[:log] ...
      # or, instead of grid:
      sample: [lhs:200, Ep=0.01:100:log, attachment.distance=0.05:0.15]  # lhs:N, then key=lo:hi[:log]
      seed: 0                  # the sample's random seed
      quantities: [reference_curvature_uhat2.mean]   # summary columns (flattened keys); default: all
      chain: true              # warm-start each point from its neighbour along a grid line
      time_limit: 60           # seconds per point (processes: the worker is killed and replaced)
      workers: 2               # local worker processes (0 or absent: serial, in this process)
      dask: local              # or a scheduler address tcp://host:8786 (instead of workers)
      start_method: spawn      # spawn | forkserver (local processes)
      branches: one            # one | all (every unloaded branch, models that can enumerate them)
      stability: false         # true: a stability index per row (solve.stability on; about 2x the cost)
      out: atlas-out           # output directory (CLI: --out wins)
      max_points: 100000       # the size limit of the grid or sample (raise it explicitly)
      force_workers: false     # true: start `workers` processes even beyond the cores and the chains
      dask_timeout: 10         # seconds to wait for a Dask scheduler to answer

Keys are any numeric scene values: NLP parameters (named symbols, `growth.time` = `t`, the
promotable key paths of scene/parameters.py) are re-solved in one built NLP; any other numeric
value (a rod `length`, `solve.intervals`) is a *rebuild key*: the points are grouped by their
rebuild values and each group is one NLP per worker (see plan.py, worker.py).

The keys, their checks and defaults are the field declarations of ATLAS (scene/fields.py);
errors read as the scene's: file:line: atlas.<key> (or the flag, the keyword): expected ...,
found ... (located by Scene.keyword_block's BlockCtx).
"""
from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass

import numpy as np

from ..scene.fields import BlockCtx, Ctx, Field, Spec, boolean, check_mapping, choice, integer, nonblank, number

__all__ = ["Axis", "Sample", "AtlasSpec", "ATLAS", "KEYS", "parse_spec", "parse_axis", "parse_sample"]

# (issue 32) checked before anything is allocated: 1e5 points are ~25 min of 2 cores at 30 ms a point;
# --max-points raises the limit up to MAX_POINTS_CEILING (the plan holds ~500 B per point and takes
# ~0.1 ms per point to make: measured, 1e5 points, 50 MB and 15 s on a loaded 2-core machine)
MAX_POINTS, MAX_POINTS_CEILING = 100_000, 1_000_000
DASK_TIMEOUT = 10.0  # s: a scheduler that does not answer within it is reported (exit 2), nothing written
# a scheduler address: [protocol://]host:port (host a name, an IPv4 address or [IPv6])
_ADDRESS = re.compile(r"(?:(?:tcp|tls|ws|wss|ucx)://)?(?:[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?|\[[0-9A-Fa-f:.]+\])"
                      r":(\d{1,5})")
START_METHODS = ("spawn", "forkserver")
_KEY = r"[A-Za-z_][\w.\[\]]*"


@dataclass(frozen=True)
class Axis:
    """One grid key: n values from start to stop (log: geometric spacing, both ends > 0)."""
    key: str
    start: float
    stop: float
    n: int
    log: bool = False

    def values(self) -> list:
        if self.n == 1:
            return [self.start]
        if self.log:
            v = np.geomspace(self.start, self.stop, self.n)
        else:
            v = np.linspace(self.start, self.stop, self.n)
        v[0], v[-1] = self.start, self.stop  # exactly the ends asked for
        return [float(x) for x in v]


@dataclass(frozen=True)
class Sample:
    """A Latin-hypercube sample of n points over the key ranges (lo, hi, log)."""
    method: str
    n: int
    ranges: tuple  # ((key, lo, hi, log), ...)


@dataclass(frozen=True)
class AtlasSpec:
    """A validated atlas: block (the defaults are ATLAS's field declarations)."""
    axes: tuple                 # Axis per grid key (grid atlases; () for a sample)
    sample: Sample | None
    seed: int
    quantities: tuple | None
    chain: bool
    time_limit: float | None
    workers: int
    dask: str | None
    start_method: str
    branches: str
    out: str | None
    stability: bool             # a stability index per row (solve.stability: on for the points)
    max_points: int
    force_workers: bool         # start `workers` processes even beyond the cores and the chains
    dask_timeout: float

    @property
    def keys(self) -> tuple:
        if self.sample is not None:
            return tuple(r[0] for r in self.sample.ranges)
        return tuple(a.key for a in self.axes)

    def fingerprint(self) -> dict:
        """What decides the computed table (not the engine, the output directory or the limit)."""
        d = asdict(self)
        for k in ("workers", "dask", "start_method", "out", "time_limit", "max_points", "force_workers",
                  "dask_timeout"):
            d.pop(k)
        return d


def _num(text):
    try:
        x = float(text)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def parse_axis(text, ctx: Ctx, at: str) -> Axis:
    """'key=start:stop:n[:log]' -> Axis."""
    form = "key=start:stop:n[:log], e.g. attachment.distance=0.05:0.15:11 or Ep=0.01:100:21:log"
    if not isinstance(text, str) or "=" not in text:
        ctx.fail(at, form, text)
    key, _, rng = text.partition("=")
    key = key.strip()
    parts = [p.strip() for p in rng.split(":")]
    if not re.fullmatch(_KEY, key):
        ctx.fail(at, form + " (a dotted scene key path or a symbol before '=')", text)
    log = len(parts) == 4 and parts[3] == "log"
    if len(parts) not in (3, 4) or (len(parts) == 4 and not log):
        ctx.fail(at, form, text)
    a, b = _num(parts[0]), _num(parts[1])
    if a is None or b is None:
        ctx.fail(at, form + " (start and stop finite numbers)", text)
    try:
        n = int(parts[2])
    except ValueError:
        n = 0
    if n < 1 or str(n) != parts[2].lstrip("+"):
        ctx.fail(at, form + " (n an integer >= 1)", text)
    if n > 1 and a == b:
        ctx.fail(at, form + " (start != stop when n > 1)", text)
    if log and (a <= 0 or b <= 0):
        ctx.fail(at, form + " (log spacing needs start, stop > 0)", text)
    return Axis(key, a, b, n, log)


def parse_range(text, ctx: Ctx, at: str) -> tuple:
    """'key=lo:hi[:log]' -> (key, lo, hi, log)."""
    form = "key=lo:hi[:log], e.g. attachment.distance=0.05:0.15"
    if not isinstance(text, str) or "=" not in text:
        ctx.fail(at, form, text)
    key, _, rng = text.partition("=")
    key, parts = key.strip(), [p.strip() for p in rng.split(":")]
    log = len(parts) == 3 and parts[2] == "log"
    if not re.fullmatch(_KEY, key) or len(parts) not in (2, 3) or (len(parts) == 3 and not log):
        ctx.fail(at, form, text)
    lo, hi = _num(parts[0]), _num(parts[1])
    if lo is None or hi is None or not lo < hi:
        ctx.fail(at, form + " (lo < hi, finite numbers)", text)
    if log and lo <= 0:
        ctx.fail(at, form + " (log needs lo > 0)", text)
    return key, lo, hi, log


def parse_sample(tokens, ctx: Ctx, at: str = "sample") -> Sample:
    """['lhs:N', 'key=lo:hi', ...] -> Sample."""
    if isinstance(tokens, str):
        tokens = tokens.split()
    if not isinstance(tokens, (list, tuple)) or not tokens:
        ctx.fail(at, "lhs:N followed by key=lo:hi ranges, e.g. lhs:200 attachment.distance=0.05:0.15", tokens)
    head = tokens[0]
    m = re.fullmatch(r"lhs:(\d+)", head) if isinstance(head, str) else None
    if m is None or int(m.group(1)) < 1:
        ctx.fail(f"{at}[0]", "lhs:N with N >= 1 (Latin hypercube sampling)", head)
    if len(tokens) < 2:
        ctx.fail(at, "at least one key=lo:hi range after lhs:N", list(tokens))
    ranges = tuple(parse_range(t, ctx, f"{at}[{i}]") for i, t in enumerate(tokens[1:], 1))
    _unique([r[0] for r in ranges], ctx, at)
    return Sample("lhs", int(m.group(1)), ranges)


def _unique(keys, ctx: Ctx, at: str) -> None:
    seen = set()
    for i, k in enumerate(keys):
        if k in seen:
            ctx.fail(f"{at}[{i}]", "each key once", found=f"{k!r} twice")
        seen.add(k)


def _grid(ctx: Ctx, value, keypath: str) -> tuple:
    """key=start:stop:n[:log] ... (a list, one string, or a mapping {key: start:stop:n[:log]}) -> Axes."""
    grid = value.split() if isinstance(value, str) else value
    if isinstance(grid, dict):
        grid = [f"{k}={v}" for k, v in grid.items()]
    if not isinstance(grid, list) or not grid:
        ctx.fail(keypath, "a list of key=start:stop:n[:log]", value)
    axes = tuple(parse_axis(t, ctx, f"{keypath}[{i}]") for i, t in enumerate(grid))
    _unique([a.key for a in axes], ctx, keypath)
    return axes


def _quantities(ctx: Ctx, value, keypath: str) -> tuple | None:
    q = [s for s in re.split(r"[,\s]+", value) if s] if isinstance(value, str) else value
    if not isinstance(q, list) or not all(isinstance(s, str) and s for s in q):
        ctx.fail(keypath, "a list of summary keys (dotted for nested, e.g. reference_curvature_uhat2.mean)", q)
    return tuple(q) or None


def _dask(ctx: Ctx, value, keypath: str) -> str:
    form = "'local' (a LocalCluster) or a scheduler address [tcp://]host:port such as tcp://10.0.0.5:8786"
    address = nonblank(form)(ctx, value, keypath)
    if address != "local":
        m = _ADDRESS.fullmatch(address)
        if m is None or not 1 <= int(m.group(1)) <= 65535:
            ctx.fail(keypath, form, value)
    return address


# the atlas: block, its checks and defaults (null = absent, so a flag can replace a key)
ATLAS = Spec({
    "grid": Field(_grid, doc="key=start:stop:n[:log] ..."),  # exactly one of grid, sample (parse_spec)
    "sample": Field(lambda c, v, k: parse_sample(v, c, k), doc="lhs:N key=lo:hi[:log] ..."),
    "seed": Field(integer(0), 0),
    "quantities": Field(_quantities),  # default: every summary column
    "chain": Field(boolean, True),
    "time_limit": Field(number(0, lo_open=True, what="a number of seconds")),
    "workers": Field(integer(0, note="0: serial, in this process"), 0),
    "dask": Field(_dask),
    "start_method": Field(choice(*START_METHODS), "spawn"),
    "branches": Field(choice("one", "all"), "one"),
    "stability": Field(boolean, False),
    "out": Field(nonblank("an output directory")),
    "max_points": Field(integer(1, MAX_POINTS_CEILING), MAX_POINTS),
    "force_workers": Field(boolean, False),
    "dask_timeout": Field(number(0, 3600, lo_open=True, what="a number of seconds"), DASK_TIMEOUT),
}, exclusive=(("grid", "sample"),), what="a mapping (the atlas: block)")
KEYS = tuple(ATLAS.fields)


def parse_spec(block: dict, ctx: BlockCtx) -> AtlasSpec:
    """Validate an atlas mapping against ATLAS, then what relates its keys; `ctx` locates the errors."""
    if isinstance(block, dict):
        block = {k: v for k, v in block.items() if v is not None}  # null = absent (lets flags replace keys)
    d = check_mapping(ctx, block, "", ATLAS)
    if d["grid"] is None and d["sample"] is None:
        ctx.fail("grid", "exactly one of grid (key=start:stop:n ...) and sample (lhs:N key=lo:hi ...)",
                 found="neither")
    axes = d["grid"] or ()
    _size(ctx, d["max_points"], axes, d["sample"])
    if d["dask"] is not None and d["dask"] != "local" and d["workers"]:
        ctx.fail("workers", "no --workers with a Dask scheduler address (the cluster has its workers)",
                 d["workers"])
    return AtlasSpec(axes=axes, sample=d["sample"], seed=d["seed"], quantities=d["quantities"], chain=d["chain"],
                     time_limit=d["time_limit"], workers=d["workers"], dask=d["dask"],
                     start_method=d["start_method"], branches=d["branches"], out=d["out"],
                     stability=d["stability"], max_points=d["max_points"], force_workers=d["force_workers"],
                     dask_timeout=d["dask_timeout"])


def _size(ctx: Ctx, cap: int, axes: tuple, sample: Sample | None) -> None:
    """The point limit `cap`, checked against the grid's or sample's size before anything is
    allocated; then a grid axis' values must be distinct in double precision."""
    n = math.prod(a.n for a in axes) if sample is None else sample.n
    if n > cap:
        where, what = ("grid", "the product of the axes' n") if sample is None else ("sample[0]", "lhs:N")
        ctx.fail(where, f"at most {cap} points ({what}; raise the limit with --max-points or max_points, "
                 f"up to {MAX_POINTS_CEILING})", found=f"{n} points")
    for i, a in enumerate(axes):
        vals = a.values()
        if len(set(vals)) < a.n:
            ctx.fail(f"grid[{i}]", f"{a.n} distinct values from {a.start!r} to {a.stop!r}",
                     found="values that coincide in double precision (start and stop too close for n points): "
                     "fewer points, or a wider range")
    for i, (key, lo, hi, log) in enumerate(sample.ranges if sample is not None else (), 1):
        edges = np.geomspace(lo, hi, sample.n + 1) if log else np.linspace(lo, hi, sample.n + 1)
        if not np.all(np.diff(edges) > 0):
            ctx.fail(f"sample[{i}]", f"a range {lo!r}:{hi!r} wide enough for {sample.n} distinct strata in double "
                     "precision", f"{key}={lo!r}:{hi!r}")
