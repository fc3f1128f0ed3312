"""What a design asks for: the scene's ``design:`` block, validated with located errors.

    design:
      variables:                       # what the optimiser may change
        Eplus: {lower: 1.0e-3, upper: 1.0e3, start: [0.05, 10.0], scale: log}   # a parameters: symbol
        growth.time: {lower: 0, upper: 300, start: 100}                        # any promotable key path
        growth.plus.stretch: {profile: constant, segments: 4, lower: 0.8, upper: 1.5, start: 1.0,
                              max_jump: 0.2, smoothness: 1.0e-3}               # a function of s0
        rods.plus.intrinsic.u2: {profile: linear, segments: 4, lower: -2, upper: 2, start: 0.0}
                                       # continuous, piecewise linear: segments + 1 node values
      objective:                       # a weighted sum of terms (each: weight, default 1)
        - {term: profile, quantity: uhat2, target: 0.5}   # int_0^1 (q - target(s0))^2 dsigma
        - {term: at, quantity: theta, at: 1.0, target: 1.2}        # (q(sigma) - target)^2
        - {term: points, rod: birod, at: [0.5, 1.0], target: [[0.4, 0.2], [0.6, 0.5]]}
        - {term: max, quantity: n3_plus}                            # max |q| (epigraph)
        - {term: regularisation}                                    # sum ((v - start) / scale)^2
      constraints:                     # at every collocation point, or at the given sigma
        - {quantity: n3_minus, lower: -1.0, upper: 1.0}
        - {quantity: y, at: 1.0, equals: 0.3}
      starts: 1                        # multistart: the given start(s), then seeded random ones
      seed: 0
      hessian: exact                   # exact | lbfgs
      targets: required                # required: a pure target design succeeds only if every target's
                                       # relative RMS error sqrt(J) (design/terms.py) is below
      target_tolerance: 1.0e-6         # target_tolerance; best_fit: the closest design is the answer
      kkt_tolerance: 1.0e-6            # stationarity of the Lagrangian, relative (see nlp.py)

`quantity` names any output of the model (the keys of solution.npz: planar `x`, `y`, `theta`,
`uhat2`, `u2`, `n3_minus`, `m2_plus`, ...; spatial `theta`, `curvature_minus`, `torsion_minus`,
...). `rod` of a points term: birod (planar x, y; line r; spatial the minus rod, x_minus...),
minus, plus. Errors are SceneErrors at ``design.<key>``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import describe
from ..scene.fields import as_number as _num
from ..scene.magnitudes import MAX_MAGNITUDE, MIN_MAGNITUDE
from ..scene.parameters import canonical

__all__ = ["DesignSpec", "Variable", "parse_design", "TERMS"]

TERMS = ("profile", "at", "points", "curve", "max", "energy", "growth", "regularisation", "helix")
MAX_STARTS = 1000  # (issue 32) each start is a full IPOPT solve (~0.1-10 s): 1e9 ran until killed
PROFILE_KEYS = ("growth.minus.stretch", "growth.plus.stretch", "rods.minus.intrinsic.u1",
                "rods.minus.intrinsic.u2", "rods.minus.intrinsic.u3", "rods.plus.intrinsic.u1",
                "rods.plus.intrinsic.u2", "rods.plus.intrinsic.u3", "attachment.polar_angle.minus",
                "attachment.polar_angle.plus")


@dataclass(frozen=True)
class Variable:
    """One design variable: a scalar (a parameters: symbol or a key path) or a profile on
    `segments` equal segments of the rod's own s0: piecewise constant (one value per segment) or
    continuous piecewise linear (`profile: linear`: segments + 1 node values); `names` are its
    symbols."""
    key: str
    lower: float
    upper: float
    starts: tuple
    scale: str = "linear"          # linear | log (the optimiser moves log(value))
    segments: int = 0              # 0: a scalar
    max_jump: float | None = None  # profiles: |c_k+1 - c_k| <= max_jump
    smoothness: float = 0.0        # profiles: weight of sum (c_k+1 - c_k)^2 in the objective
    names: tuple = ()              # the NLP parameter names (one, one per segment, or one per node)
    profile: str = "constant"      # constant | linear

    @property
    def size(self) -> int:
        return len(self.names) if self.names else max(1, self.segments)


@dataclass(frozen=True)
class DesignSpec:
    variables: tuple
    objective: tuple
    constraints: tuple = ()
    starts: int = 1
    seed: int = 0
    hessian: str = "exact"
    target_tolerance: float = 1e-6
    kkt_tolerance: float = 1e-6
    targets: str = "required"
    raw: dict = field(default_factory=dict, repr=False)


def _number(fail, key, v, what="a number"):
    """A finite number a scene could hold (0 or a magnitude in [1e-100, 1e100], as the physics
    values of scene/magnitudes.py: a design variable is one, and its bounds scale the optimiser)."""
    x = _num(v)
    if x is None:
        fail(key, what, describe(v))
    if x != 0 and not MIN_MAGNITUDE <= abs(x) <= MAX_MAGNITUDE:
        fail(key, f"{what} of magnitude {MIN_MAGNITUDE:g}..{MAX_MAGNITUDE:g} (or 0)", describe(v))
    return x


def profile_symbol(key: str, k: int) -> str:
    """The parameters: symbol of segment k of a designed profile at `key`."""
    return "d_" + key.replace(".", "_") + f"_{k}"


def _variable(fail, key, v, scene) -> Variable:
    from ..scene.parameters import promotable

    at = f"variables.{key}"
    if not isinstance(v, dict):
        fail(at, "a mapping {lower, upper, start[, scale, profile, segments, max_jump, smoothness]}", describe(v))
    allowed = {"lower", "upper", "start", "scale", "profile", "segments", "max_jump", "smoothness"}
    for k in v:
        if k not in allowed:
            fail(f"{at}.{k}", "one of " + ", ".join(sorted(allowed)), f"unknown key {k!r}")
    for k in ("lower", "upper"):
        if k not in v:
            fail(at, f"a key {k!r} (every design variable is bounded)", f"no {k!r}")
    lo, hi = _number(fail, f"{at}.lower", v["lower"]), _number(fail, f"{at}.upper", v["upper"])
    if not lo < hi:
        fail(f"{at}.upper", f"a number > lower ({lo:g})", describe(v["upper"]))
    scale = v.get("scale", "linear")
    if scale not in ("linear", "log"):
        fail(f"{at}.scale", "linear | log", describe(scale))
    if scale == "log" and lo <= 0:
        fail(f"{at}.lower", "a number > 0 (scale: log)", describe(v["lower"]))
    profile = v.get("profile")
    segments = 0
    if profile is not None:
        if profile not in ("constant", "linear"):
            fail(f"{at}.profile", "constant (piecewise-constant segments) | linear (continuous, piecewise "
                 "linear: segments + 1 node values)", describe(profile))
        if key not in PROFILE_KEYS:
            fail(at, "a key that can be a profile: " + ", ".join(PROFILE_KEYS), repr(key))
        segments = v.get("segments")
        if isinstance(segments, bool) or not isinstance(segments, int) or not 1 <= segments <= 256:
            fail(f"{at}.segments", "an integer in 1..256", describe(segments))
    else:
        for k in ("segments", "max_jump", "smoothness"):
            if k in v:
                fail(f"{at}.{k}", "no such key without profile: constant", describe(v[k]))
        name = canonical(key)
        if name != "t" and name not in scene.data["parameters"]["symbols"] and promotable(name, scene) is not None:
            fail(at, "a parameters: symbol or a key path that can be an NLP parameter (README: Parameters)",
                 f"{key!r}: {promotable(name, scene)}")
    n = (segments + 1 if profile == "linear" else segments) if segments else 1
    if "start" not in v:
        fail(at, "a key 'start' (a number, or a list of starts for multistart)", "no 'start'")
    raw_starts = v["start"] if isinstance(v["start"], list) else [v["start"]]
    starts = []
    for i, s in enumerate(raw_starts):
        if segments and isinstance(s, list):  # a profile start given per segment
            if len(s) != n:
                fail(f"{at}.start[{i}]", f"a number or a list of {n} numbers", describe(s))
            vals = tuple(_number(fail, f"{at}.start[{i}]", x) for x in s)
        else:
            vals = (_number(fail, f"{at}.start" + (f"[{i}]" if isinstance(v["start"], list) else ""), s),) * n
        for x in vals:
            if not lo <= x <= hi:
                fail(f"{at}.start", f"starts in [{lo:g}, {hi:g}]", describe(v["start"]))
        starts.append(vals)
    max_jump = None
    if "max_jump" in v:
        max_jump = _number(fail, f"{at}.max_jump", v["max_jump"])
        if max_jump <= 0:
            fail(f"{at}.max_jump", "a number > 0", describe(v["max_jump"]))
    smooth = _number(fail, f"{at}.smoothness", v.get("smoothness", 0.0))
    if smooth < 0:
        fail(f"{at}.smoothness", "a number >= 0", describe(v["smoothness"]))
    names = tuple(profile_symbol(key, k) for k in range(n)) if segments else (canonical(key),)
    return Variable(key, lo, hi, tuple(starts), scale, segments, max_jump, smooth, names,
                    profile or "constant")


def _terms(fail, items, key: str, allowed: tuple, what: str) -> tuple:
    if not isinstance(items, list) or not items:
        fail(key, f"a non-empty list of {what}", describe(items))
    out = []
    for i, t in enumerate(items):
        at = f"{key}[{i}]"
        if not isinstance(t, dict):
            fail(at, f"a mapping ({what})", describe(t))
        if allowed:
            kind = t.get("term")
            if kind not in allowed:
                fail(f"{at}.term", " | ".join(allowed), describe(kind))
        out.append((at, dict(t)))
    return tuple(out)


def parse_design(scene, overrides: dict | None = None) -> DesignSpec:
    """Validate ``scene``'s design block (updated by `overrides`, e.g. {'starts': 4}); located
    SceneErrors at design.<key>."""
    block = dict(scene.data.get("design") or {})
    block.update({k: v for k, v in (overrides or {}).items() if v is not None})

    def fail(key, expected, found, hint=None):
        raise scene.error(f"design.{key}" if key else "design", expected, found, hint)

    if not block:
        fail("", "a design: block with variables and an objective (README: Design)", "no design block")
    allowed = {"variables", "objective", "constraints", "starts", "seed", "hessian", "target_tolerance",
               "kkt_tolerance", "targets"}
    for k in block:
        if k not in allowed:
            fail(str(k), "one of " + ", ".join(sorted(allowed)), f"unknown key {k!r}")
    vars_ = block.get("variables")
    if not isinstance(vars_, dict) or not vars_:
        fail("variables", "a mapping of design variables {key: {lower, upper, start}}", describe(vars_))
    named = {}
    for k in vars_:  # 't' and 'growth.time' (or any alias) are one parameter: name it once
        name = canonical(str(k))
        if name in named:
            fail(f"variables.{k}", "each design variable once", f"{k!r} and {named[name]!r} name the same "
                 f"parameter {name!r}")
        named[name] = k
    variables = tuple(_variable(fail, k, v, scene) for k, v in vars_.items())
    objective = _terms(fail, block.get("objective"), "objective", TERMS, "objective terms {term: ...}")
    constraints = _terms(fail, block["constraints"], "constraints", (), "constraints {quantity, ...}") \
        if block.get("constraints") is not None else ()
    starts = block.get("starts", max(len(v.starts) for v in variables))
    if isinstance(starts, bool) or not isinstance(starts, int) or not 1 <= starts <= MAX_STARTS:
        fail("starts", f"an integer in [1, {MAX_STARTS}]", describe(starts))
    seed = block.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        fail("seed", "an integer >= 0", describe(seed))
    hessian = block.get("hessian", "exact")
    if hessian not in ("exact", "lbfgs"):
        fail("hessian", "exact | lbfgs", describe(hessian))
    tt = _number(fail, "target_tolerance", block.get("target_tolerance", 1e-6))
    kt = _number(fail, "kkt_tolerance", block.get("kkt_tolerance", 1e-6))
    if tt <= 0 or kt <= 0:
        fail("target_tolerance" if tt <= 0 else "kkt_tolerance", "a number > 0", describe(min(tt, kt)))
    targets = block.get("targets", "required")
    if targets not in ("required", "best_fit"):
        fail("targets", "required | best_fit", describe(targets))
    return DesignSpec(variables, objective, constraints, starts, seed, hessian, tt, kt, targets, block)
