"""What a sweep asks for: the `sweep:` block of a scene, CLI flags or Python keywords, validated.

    sweep:
      over: growth.time        # an NLP parameter ('t'; 'growth.time' -> 't') or any numeric scene value
      from: 0.0                # default: the scene's current value of `over`
      to: 5.0                  # required
      steps: 50                # equal steps, each end a milestone ...
      milestones: [1, 2.5, 5]  # ... or explicit milestones (at most one of steps, milestones)
      method: natural          # natural | arclength (arclength needs an NLP parameter)
      quantity: end_angle      # summary key for the diagram, dotted for nested (g.mean, end_position.1)
      max_step: 0.5            # bounds of the step in the parameter (arclength: ds times |to - from|)
      min_step: 1.0e-6
      switch_branches: false   # follow both new branches at each branch point of the first branch
                               # (true), at its first N branch points only (an integer N >= 1), or not
      frames: DIR              # write one PNG of the shape per accepted step into DIR (optional)
      deflation: false         # deflated continuation (deflated.py): every branch continued, budgeted
                               # deflated probes for new ones at every step, and the full search where
                               # the diagram changes (true) or at every N-th step (N; 1: every step)

The keys, their checks and defaults are the field declarations of SWEEP (scene/fields.py), so
errors read as the scene's: file:line: sweep.<key> (or the keyword, the flag, <--set>): expected
..., found ... (located by Scene.keyword_block).
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

from ..continuation import registry as steppers
from ..scene.fields import (POSITIVE, REQUIRED, BlockCtx, Ctx, Field, Spec, check_mapping, choice, integer,
                            nonblank, number)
from ..scene.parameters import TIME_KEY

__all__ = ["SweepSpec", "SWEEP", "KEYS", "parse_spec"]

MAX_STEPS = 100_000  # (issue 17) a list of 1e9 milestones would exhaust memory before the first solve


def _numbers(ctx: Ctx, value, keypath: str) -> tuple:
    if not isinstance(value, list):
        ctx.fail(keypath, "a list of numbers", value)
    return tuple(number()(ctx, v, f"{keypath}[{i}]") for i, v in enumerate(value))


def _method(ctx: Ctx, value, keypath: str) -> str:
    """A continuation method: a name of the steppers' registry (continuation/registry.py)."""
    return choice(*steppers.names())(ctx, value, keypath)


def _deflation(ctx: Ctx, value, keypath: str):
    if not (isinstance(value, bool) or (isinstance(value, int) and 1 <= value <= MAX_STEPS)):
        ctx.fail(keypath, "true, false or the number N >= 1 of steps between full deflated searches", value)
    return value


def _switch(ctx: Ctx, value, keypath: str):
    if not (isinstance(value, bool) or (isinstance(value, int) and value >= 1)):
        ctx.fail(keypath, "true, false or the number N >= 1 of branch points to switch at", value)
    return value


# the sweep: block, its checks and defaults (null = absent, so a flag can replace a key)
SWEEP = Spec({
    "over": Field(nonblank("a parameter name or a dotted scene key path such as growth.time"), TIME_KEY),
    "from": Field(number(), doc="default: the scene's current value of `over`"),
    "to": Field(number(), REQUIRED, "the final parameter value: sweep.to in the scene, --to, or stop="),
    "steps": Field(integer(1, MAX_STEPS)),  # refused before any allocation
    "milestones": Field(_numbers, list),
    "method": Field(_method, "natural"),
    "quantity": Field(nonblank("a summary key, dotted for nested values (e.g. reference_curvature_uhat2.mean)")),
    "max_step": Field(POSITIVE),
    "min_step": Field(POSITIVE),
    "switch_branches": Field(_switch, False),
    "frames": Field(nonblank("a directory for the shape frames (PNG per step)")),
    "deflation": Field(_deflation, False, "deflated continuation: every branch, probes every step, the full search "
                       "where the diagram changes (true) or every N steps"),
}, exclusive=(("steps", "milestones"),), what="a mapping (the sweep: block)")
KEYS = tuple(SWEEP.fields)


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: block (the defaults are SWEEP's field declarations)."""
    over: str
    start: float
    stop: float
    steps: int | None
    milestones: tuple
    method: str
    quantity: str | None
    max_step: float | None
    min_step: float | None
    switch_branches: bool | int
    frames: str | None
    deflation: bool | int = False

    def search_every(self) -> int:
        """Steps between the full deflated searches of a deflated sweep (0: no deflation)."""
        return 1 if self.deflation is True else int(self.deflation or 0)

    def switch_limit(self) -> int:
        """How many branch points of branch 0 to switch at (0: none)."""
        if self.switch_branches is True:
            return 1 << 30
        return int(self.switch_branches or 0)

    @property
    def span(self) -> float:
        return abs(self.stop - self.start)

    @property
    def direction(self) -> float:
        return 1.0 if self.stop > self.start else -1.0

    def targets(self) -> list:
        """Parameter values to land on exactly, in sweep order, ending with `stop`."""
        if self.steps:
            vals = [self.start + (self.stop - self.start) * k / self.steps for k in range(1, self.steps)]
        else:
            vals = list(self.milestones)
        vals = sorted({v for v in vals if v != self.start and v != self.stop}, key=lambda v: self.direction * v)
        return vals + [self.stop]

    def first_step(self) -> float:
        h = self.span / self.steps if self.steps else self.span / 10
        return min(h, self.max_step) if self.max_step else h

    def fingerprint(self) -> dict:
        """Everything that decides the computed path (not `quantity`, which only selects a column)."""
        d = asdict(self)
        d.pop("quantity")
        d.pop("frames")  # pictures of the steps, not the steps
        d["milestones"] = list(d["milestones"])
        if not d["deflation"]:
            d.pop("deflation")  # a plain sweep's hash as before the key existed (its checkpoints resume)
        return d


def parse_spec(block: dict, ctx: BlockCtx, default_start=None) -> SweepSpec:
    """Validate a sweep mapping against SWEEP, then what relates its keys; `ctx` locates the
    errors (Scene.keyword_block: key paths without the 'sweep.' prefix, list items as
    'milestones[2]'); `default_start(over)` gives the current value of `over` when 'from' is
    absent (or None)."""
    if isinstance(block, dict):
        block = {k: v for k, v in block.items() if v is not None}  # null = absent (lets flags replace keys)
    d = check_mapping(ctx, block, "", SWEEP)
    start, stop = d["from"], d["to"]
    if start is None:
        start = default_start(d["over"]) if default_start else None
        if start is None:
            ctx.fail("from", "the initial parameter value (a number)",
                     found=f"no 'from' and no numeric value at {d['over']}")
    if start == stop:
        ctx.fail("to", f"a value different from 'from' ({start:g})", block["to"])
    lo, hi = min(start, stop), max(start, stop)
    for i, x in enumerate(d["milestones"]):
        if not lo <= x <= hi:
            ctx.fail(f"milestones[{i}]", f"a number in [{lo:g}, {hi:g}] (between 'from' and 'to')",
                     block["milestones"][i])
    if d["max_step"] is not None and d["min_step"] is not None and d["min_step"] >= d["max_step"]:
        ctx.fail("min_step", f"a number < max_step ({d['max_step']:g})", block["min_step"])
    return SweepSpec(over=d["over"], start=start, stop=stop, steps=d["steps"], milestones=d["milestones"],
                     method=d["method"], quantity=d["quantity"], max_step=d["max_step"], min_step=d["min_step"],
                     switch_branches=d["switch_branches"], frames=d["frames"],
                     deflation=d["deflation"])


def digest(scene, spec: SweepSpec, samples: int) -> str:
    """Hash of what a checkpoint depends on: the scene (without its sweep block) and the sweep."""
    raw = scene.raw
    raw.pop("sweep", None)
    raw.pop("outputs", None)  # plots on/off does not change the path; the sample count is below
    text = json.dumps({"format": 1, "scene": raw, "spec": spec.fingerprint(), "samples": samples},
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
