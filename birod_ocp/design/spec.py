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
        - {term: data, file: points.csv, rod: birod, positions: auto, rigid: false}  # measured (fit)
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

from dataclasses import dataclass

from ..errors import did_you_mean
from ..scene.fields import (REQUIRED, Ctx, Field, Spec, check_mapping, choice, integer, nonblank, plain,
                            require_mapping, to_number)
from ..scene.magnitudes import MAX_MAGNITUDE, MIN_MAGNITUDE
from ..scene.parameters import canonical, promotable

__all__ = ["DesignSpec", "Variable", "parse_design", "TERMS", "DESIGN", "VARIABLE", "TERM_SPECS", "CONSTRAINT"]

PROFILES = ("constant", "linear")
TERMS = ("profile", "at", "points", "curve", "max", "energy", "growth", "regularisation", "helix", "data")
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
    symbols. The defaults are VARIABLE's field declarations."""
    key: str
    lower: float
    upper: float
    starts: tuple
    scale: str                     # linear | log (the optimiser moves log(value))
    segments: int                  # 0: a scalar
    max_jump: float | None         # profiles: |c_k+1 - c_k| <= max_jump
    smoothness: float              # profiles: weight of sum (c_k+1 - c_k)^2 in the objective
    names: tuple                   # the NLP parameter names (one, one per segment, or one per node)
    profile: str                   # constant | linear

    @property
    def size(self) -> int:
        return len(self.names) if self.names else max(1, self.segments)


@dataclass(frozen=True)
class DesignSpec:
    """A validated design: block (the defaults are DESIGN's field declarations)."""
    variables: tuple
    objective: tuple     # ((key path, term mapping with every key of its TERM_SPECS entry), ...)
    constraints: tuple   # ((key path, CONSTRAINT mapping), ...)
    starts: int
    seed: int
    hessian: str
    target_tolerance: float
    kkt_tolerance: float
    targets: str
    raw: dict


def value(what: str = "a number", lo: float | None = None):
    """A finite number a scene could hold (0 or a magnitude in [1e-100, 1e100], as the physics
    values of scene/magnitudes.py: a design variable is one, and its bounds scale the optimiser),
    >= ``lo`` if given."""
    def check(ctx: Ctx, v, keypath: str) -> float:
        x = to_number(ctx, v, keypath, what)
        if x != 0 and not MIN_MAGNITUDE <= abs(x) <= MAX_MAGNITUDE:
            ctx.fail(keypath, f"{what} of magnitude {MIN_MAGNITUDE:g}..{MAX_MAGNITUDE:g} (or 0)", v)
        if lo is not None and x < lo:
            ctx.fail(keypath, f"a number >= {lo:g}", v)
        return x
    return check


def _positive(ctx: Ctx, v, keypath: str) -> float:
    x = value()(ctx, v, keypath)
    if x <= 0:
        ctx.fail(keypath, "a number > 0", v)
    return x


def _boolean(ctx: Ctx, v, keypath: str) -> bool:
    if not isinstance(v, bool):
        ctx.fail(keypath, "true or false", v)
    return v


def _profile(ctx: Ctx, v, keypath: str) -> str:
    if v not in PROFILES:
        ctx.fail(keypath, "constant (piecewise-constant segments) | linear (continuous, piecewise linear: "
                 "segments + 1 node values)", v, hint=did_you_mean(v, PROFILES) if isinstance(v, str) else None)
    return v


# one design variable {lower, upper, start, ...}; start is checked against the bounds and the
# profile's size by _variable
VARIABLE = Spec({
    "lower": Field(value(), REQUIRED, "every design variable is bounded"),
    "upper": Field(value(), REQUIRED, "every design variable is bounded"),
    "start": Field(plain, REQUIRED, "a number, or a list of starts for multistart"),
    "scale": Field(choice("linear", "log"), "linear"),
    "profile": Field(_profile),  # absent: a scalar
    "segments": Field(integer(1, 256)),
    "max_jump": Field(_positive),
    "smoothness": Field(value(lo=0.0), 0.0),
}, what="a mapping {lower, upper, start[, scale, profile, segments, max_jump, smoothness]}")

# objective terms: every term has `term` and `weight`; the values the model decides (a quantity
# among its outputs, a target's shape) are checked by design/terms.py when the NLP is built
_QUANTITY = Field(nonblank("an output of the model (a key of solution.npz, e.g. uhat2)"), REQUIRED,
                  "an output of the model")
_TARGET = Field(plain, REQUIRED, "the target")
_SCALE = Field(value(), doc="the target's scale c (default max |target|, or 1)")
_ROD = Field(choice("birod", "minus", "plus"), "birod")
_COMMON = {"term": Field(choice(*TERMS), REQUIRED), "weight": Field(value(), 1.0)}
TERM_SPECS = {kind: Spec({**_COMMON, **extra}, what=f"a mapping (a {kind} term)") for kind, extra in {
    "profile": {"quantity": _QUANTITY, "target": Field(plain, 0.0), "scale": _SCALE},
    "at": {"quantity": _QUANTITY, "at": Field(plain), "target": _TARGET, "scale": _SCALE},  # at: default [1.0]
    "points": {"rod": _ROD, "at": Field(plain), "target": _TARGET, "scale": _SCALE},     # at: the points' sigmas
    "curve": {"rod": _ROD, "target": _TARGET, "scale": _SCALE},
    "max": {"quantity": _QUANTITY},
    "energy": {"which": Field(choice("elastic", "total"), "elastic")},
    "growth": {},
    "regularisation": {},
    "helix": {"radius": Field(value(), REQUIRED, "R*"), "pitch": Field(value(), REQUIRED, "pitch*")},
    # measured data (design/dataterm.py, design/data.py): points of a centreline, or a quantity against s
    "data": {"file": Field(nonblank("a CSV file of measured data (relative to the scene file)"), REQUIRED,
                           "the measured data's CSV file"),
             "rod": _ROD, "quantity": Field(nonblank("an output of the model (a key of solution.npz)")),
             "positions": Field(choice("auto", "given", "unknown"), "auto"),  # auto: given if the file has s
             "rigid": Field(_boolean, False)},
}.items()}
CONSTRAINT = Spec({
    "quantity": _QUANTITY,
    "lower": Field(plain), "upper": Field(plain), "equals": Field(plain),  # a number or one per point
    "at": Field(plain),  # absent: every collocation point
}, exclusive=(("equals", "lower"), ("equals", "upper")), what="a mapping {quantity, lower | upper | equals[, at]}")


def _items(what: str, check):
    """A non-empty list of mappings, each checked by ``check(ctx, item, keypath)``."""
    def items(ctx: Ctx, v, keypath: str) -> tuple:
        if not isinstance(v, list) or not v:
            ctx.fail(keypath, f"a non-empty list of {what}", v)
        return tuple((f"{keypath}[{i}]", check(ctx, t, f"{keypath}[{i}]")) for i, t in enumerate(v))
    return items


def _term(ctx: Ctx, t, keypath: str) -> dict:
    t = require_mapping(ctx, t, keypath, "a mapping (objective terms {term: ...})")
    kind = choice(*TERMS)(ctx, t.get("term"), f"{keypath}.term")
    return check_mapping(ctx, t, keypath, TERM_SPECS[kind])


def _constraint(ctx: Ctx, c, keypath: str) -> dict:
    c = check_mapping(ctx, c, keypath, CONSTRAINT)
    if all(c[k] is None for k in ("lower", "upper", "equals")):
        ctx.fail(keypath, "a key lower, upper or equals", found="none")
    return c


def _variables(ctx: Ctx, v, keypath: str) -> dict:
    if not isinstance(v, dict) or not v:
        ctx.fail(keypath, "a mapping of design variables {key: {lower, upper, start}}", v)
    return {str(k): check_mapping(ctx, x, f"{keypath}.{k}", VARIABLE) for k, x in v.items()}


# the design: block, its checks and defaults
DESIGN = Spec({
    "variables": Field(_variables, REQUIRED, "the design variables {key: {lower, upper, start}}"),
    "objective": Field(_items("objective terms {term: ...}", _term), REQUIRED, "a list of objective terms"),
    "constraints": Field(_items("constraints {quantity, ...}", _constraint), tuple),
    "starts": Field(integer(1, MAX_STARTS)),  # default: as many as the variable with the most starts lists
    "seed": Field(integer(0), 0),
    "hessian": Field(choice("exact", "lbfgs"), "exact"),
    "target_tolerance": Field(_positive, 1e-6),
    "kkt_tolerance": Field(_positive, 1e-6),
    "targets": Field(choice("required", "best_fit"), "required"),
}, what="a design: block with variables and an objective (docs: guide/design.md)")


def profile_symbol(key: str, k: int) -> str:
    """The parameters: symbol of segment k of a designed profile at `key`."""
    return "d_" + key.replace(".", "_") + f"_{k}"


def _variable(ctx: Ctx, key: str, d: dict, raw: dict, scene) -> Variable:
    """A Variable from its checked mapping ``d`` (raw: as written): what relates its keys, and
    whether the scene can make ``key`` an NLP parameter."""
    at = f"variables.{key}"
    lo, hi = d["lower"], d["upper"]
    if not lo < hi:
        ctx.fail(f"{at}.upper", f"a number > lower ({lo:g})", raw["upper"])
    if d["scale"] == "log" and lo <= 0:
        ctx.fail(f"{at}.lower", "a number > 0 (scale: log)", raw["lower"])
    profile, segments = d["profile"], 0
    if profile is not None:
        if key not in PROFILE_KEYS:
            ctx.fail(at, "a key that can be a profile: " + ", ".join(PROFILE_KEYS), found=repr(key))
        segments = d["segments"]
        if segments is None:
            ctx.fail(f"{at}.segments", "an integer in [1, 256]", None)
    else:
        for k in ("segments", "max_jump"):
            if d[k] is not None:
                ctx.fail(f"{at}.{k}", "no such key without profile: constant", raw[k])
        if "smoothness" in raw:
            ctx.fail(f"{at}.smoothness", "no such key without profile: constant", raw["smoothness"])
        name = canonical(key)
        why = promotable(name, scene)
        if name != "t" and name not in scene.data["parameters"]["symbols"] and why is not None:
            ctx.fail(at, "a parameters: symbol or a key path that can be an NLP parameter (docs: guide/parameters.md)",
                     found=f"{key!r}: {why}")
    n = (segments + 1 if profile == "linear" else segments) if segments else 1
    return Variable(key, lo, hi, _starts(ctx, f"{at}.start", raw["start"], lo, hi, n, bool(segments)), d["scale"],
                    segments, d["max_jump"], d["smoothness"],
                    tuple(profile_symbol(key, k) for k in range(n)) if segments else (canonical(key),),
                    profile or "constant")


def _starts(ctx: Ctx, at: str, start, lo: float, hi: float, n: int, profile: bool) -> tuple:
    """The starts (each a tuple of n values in [lo, hi]) from a number, a list of numbers, or (a
    profile) a list whose items are numbers or lists of n numbers."""
    many = isinstance(start, list)
    starts = []
    for i, s in enumerate(start if many else [start]):
        where = f"{at}[{i}]" if many else at
        if profile and isinstance(s, list):  # a profile start given per segment
            if len(s) != n:
                ctx.fail(where, f"a number or a list of {n} numbers", s)
            vals = tuple(value()(ctx, x, where) for x in s)
        else:
            vals = (value()(ctx, s, where),) * n
        if not all(lo <= x <= hi for x in vals):
            ctx.fail(at, f"starts in [{lo:g}, {hi:g}]", start)
        starts.append(vals)
    return tuple(starts)


def parse_design(scene, overrides: dict | None = None) -> DesignSpec:
    """Validate ``scene``'s design block (updated by `overrides`, e.g. {'starts': 4}, the keywords
    of design()); located SceneErrors at design.<key> (or at the keyword)."""
    block, ctx = scene.keyword_block("design", overrides or {}, source="<design() arguments>")
    block = {k: v for k, v in block.items() if v is not None}  # null = absent, as in sweep: and atlas:
    if not block:
        ctx.fail("", "a design: block with variables and an objective (docs: guide/design.md)", found="no design block")
    d = check_mapping(ctx, block, "", DESIGN)
    named = {}
    for k in d["variables"]:  # 't' and 'growth.time' (or any alias) are one parameter: name it once
        name = canonical(k)
        if name in named:
            ctx.fail(f"variables.{k}", "each design variable once",
                     found=f"{k!r} and {named[name]!r} name the same parameter {name!r}")
        named[name] = k
    variables = tuple(_variable(ctx, k, v, block["variables"][k], scene) for k, v in d["variables"].items())
    starts = d["starts"] if d["starts"] is not None else max(len(v.starts) for v in variables)
    return DesignSpec(variables, d["objective"], d["constraints"], starts, d["seed"], d["hessian"],
                      d["target_tolerance"], d["kkt_tolerance"], d["targets"], block)
