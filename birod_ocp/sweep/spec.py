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

Errors name the key path, what was expected and what was found (SceneError through
`Scene.error`; `ValueError` with the keyword name from the Python API).
"""
from __future__ import annotations

import difflib
import hashlib
import json
from dataclasses import asdict, dataclass

from ..errors import describe
from ..scene.fields import as_number  # re-exported: sweep.spec.as_number
from ..scene.parameters import TIME_KEY

__all__ = ["SweepSpec", "KEYS", "parse_spec", "as_number"]

KEYS = ("over", "from", "to", "steps", "milestones", "method", "quantity", "max_step", "min_step",
        "switch_branches", "frames")
METHODS = ("natural", "arclength")


@dataclass(frozen=True)
class SweepSpec:
    over: str
    start: float
    stop: float
    steps: int | None = None
    milestones: tuple = ()
    method: str = "natural"
    quantity: str | None = None
    max_step: float | None = None
    min_step: float | None = None
    switch_branches: bool | int = False
    frames: str | None = None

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
        return d


MAX_STEPS = 100_000  # (issue 17) a list of 1e9 milestones would exhaust memory before the first solve


def parse_spec(block: dict, fail, default_start=None) -> SweepSpec:
    """Validate a sweep mapping. `fail(key, expected, found, hint=None)` raises the located error
    (key without the 'sweep.' prefix; list items as 'milestones[2]'); `default_start(over)` gives
    the current value of `over` when 'from' is absent (or None)."""
    if not isinstance(block, dict):
        fail("", "a mapping with keys " + ", ".join(KEYS), describe(block))
    block = {k: v for k, v in block.items() if v is not None}  # null = absent (lets flags replace keys)
    for k in block:
        if k not in KEYS:
            close = difflib.get_close_matches(str(k), KEYS, n=1, cutoff=0.6)
            fail(str(k), "one of the keys " + ", ".join(KEYS), f"unknown key {k!r}",
                 f"did you mean {close[0]!r}?" if close else None)
    over = block.get("over", TIME_KEY)
    if not isinstance(over, str) or not over.strip():
        fail("over", "a parameter name or a dotted scene key path such as growth.time", describe(over))
    over = over.strip()
    if "to" not in block:
        fail("to", "the final parameter value (sweep.to in the scene, --to, or stop=)", "no 'to'")
    stop = as_number(block["to"])
    if stop is None:
        fail("to", "a number", describe(block["to"]))
    if "from" in block:
        start = as_number(block["from"])
        if start is None:
            fail("from", "a number", describe(block["from"]))
    else:
        start = default_start(over) if default_start else None
        if start is None:
            fail("from", "the initial parameter value (a number)", f"no 'from' and no numeric value at {over}")
    if start == stop:
        fail("to", f"a value different from 'from' ({start:g})", describe(block["to"]))
    if "steps" in block and "milestones" in block:
        fail("milestones", "at most one of 'steps', 'milestones'", "'steps' and 'milestones'")
    steps = block.get("steps")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= MAX_STEPS):
        fail("steps", f"an integer in [1, {MAX_STEPS}]", describe(steps))  # refused before any allocation
    lo, hi = min(start, stop), max(start, stop)
    miles = block.get("milestones", [])
    if not isinstance(miles, list):
        fail("milestones", "a list of numbers", describe(miles))
    ms = []
    for i, v in enumerate(miles):
        x = as_number(v)
        if x is None or not lo <= x <= hi:
            fail(f"milestones[{i}]", f"a number in [{lo:g}, {hi:g}] (between 'from' and 'to')", describe(v))
        ms.append(x)
    method = block.get("method", "natural")
    if method not in METHODS:
        fail("method", "natural | arclength", describe(method))
    quantity = block.get("quantity")
    if quantity is not None and (not isinstance(quantity, str) or not quantity.strip()):
        fail("quantity", "a summary key, dotted for nested values (e.g. reference_curvature_uhat2.mean)",
             describe(quantity))
    steps_ = {}
    for key in ("max_step", "min_step"):
        if key in block:
            x = as_number(block[key])
            if x is None or x <= 0:
                fail(key, "a number > 0", describe(block[key]))
            steps_[key] = x
    if "max_step" in steps_ and "min_step" in steps_ and steps_["min_step"] >= steps_["max_step"]:
        fail("min_step", f"a number < max_step ({steps_['max_step']:g})", describe(block["min_step"]))
    switch = block.get("switch_branches", False)
    if not (isinstance(switch, bool) or (isinstance(switch, int) and switch >= 1)):
        fail("switch_branches", "true, false or the number N >= 1 of branch points to switch at", describe(switch))
    frames = block.get("frames")
    if frames is not None and (not isinstance(frames, str) or not frames.strip()):
        fail("frames", "a directory for the shape frames (PNG per step)", describe(frames))
    return SweepSpec(over=over, start=start, stop=stop, steps=steps, milestones=tuple(ms), method=method,
                     quantity=quantity.strip() if quantity else None, max_step=steps_.get("max_step"),
                     min_step=steps_.get("min_step"), switch_branches=switch,
                     frames=frames.strip() if frames else None)


def digest(scene, spec: SweepSpec, samples: int) -> str:
    """Hash of what a checkpoint depends on: the scene (without its sweep block) and the sweep."""
    raw = scene.raw
    raw.pop("sweep", None)
    raw.pop("outputs", None)  # plots on/off does not change the path; the sample count is below
    text = json.dumps({"format": 1, "scene": raw, "spec": spec.fingerprint(), "samples": samples},
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
