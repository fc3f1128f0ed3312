"""The ``units``, ``loads``, ``boundary``, ``solve`` and ``outputs`` sections."""

from __future__ import annotations

import copy
import math

import numpy as np

from .. import threads
from ..errors import join_keypath
from ..expr import nominal
from ..models.registry import schema_rules
from .fields import (POSITIVE, REQUIRED, S0_T, Ctx, Field, Spec, as_number, boolean, check_keys, check_mapping,
                     check_on_rod, choice, did_you_mean, expression, integer, number,
                     require_mapping, string, string_list, vector)

UNITS = Spec({"length": Field(string, "m"), "force": Field(string, "N"),
              "temperature": Field(string, "K")})


def _components(n: int, item, what: str):
    return item if n == 1 else vector(item, n, what)


# ------------------------------------------------------------------ loads

def check_loads(ctx: Ctx, value, rods: dict, keypath: str = "loads") -> dict:
    """Declared, non-zero distributed loads (force, moment) as Expr or lists of Expr."""
    if value is None:
        return {}
    rules, expr = ctx.rules, expression(S0_T)
    fields = {"force": Field(_components(rules.dim, expr, "numbers or expressions"))}
    if rules.moment_dim:
        fields["moment"] = Field(_components(rules.moment_dim, expr, "numbers or expressions"))
    loads = check_mapping(ctx, value, keypath, Spec(fields))
    out = {}
    for key, load in loads.items():
        if load is None:
            continue
        items = load if isinstance(load, list) else [load]
        for i, e in enumerate(items):
            at = join_keypath(join_keypath(keypath, key), i) if isinstance(load, list) else \
                join_keypath(keypath, key)
            check_on_rod(ctx, e, at, rods["minus"]["length"], what="loads")
        if not all(e.is_constant and e.value == 0.0 for e in items):
            out[key] = load  # a declared zero load is no load
    return out


# ------------------------------------------------------------------ boundary

def _zero(n: int):
    return 0.0 if n == 1 else [0.0] * n


def _nullable(check):
    def inner(ctx, value, keypath):
        return None if value is None else check(ctx, value, keypath)
    return inner


FRAME_KEYS = ("rotation", "tangent", "chord", "twist", "hinge")  # a held frame (SchemaRules.end_frame)


def _end_spec(rules) -> Spec:
    n, m = rules.dim, rules.moment_dim
    num = number()
    held = number(fixed=FRAME_WHY)
    fields = {"position": Field(_nullable(_components(n, num, "numbers")),
                                doc="null means the reference position"),
              "force": Field(_components(n, num, "numbers"))}
    exclusive = [("position", "force")]
    if rules.end_angle:
        fields["angle"] = Field(_nullable(num), doc="tangent angle (radians)")
        exclusive.append(("angle", "moment"))
    if m:
        fields["moment"] = Field(_components(m, num, "numbers"))
    if rules.end_frame:
        fields["rotation"] = Field(_nullable(vector(held, 3, "numbers (a rotation vector)")),
                                   doc="rotation vector of the end's frame from the reference frame")
        fields["tangent"] = Field(vector(held, 3, "numbers"))
        fields["chord"] = Field(vector(held, 3, "numbers"))
        fields["twist"] = Field(num, doc="rotation of the frame about its tangent (radians)")
        fields["hinge"] = Field(vector(held, 3, "numbers"),
                                doc="a hinge: the frame held but free to turn about this axis (in the frame's "
                                    "own coordinates: [0, 1, 0] is d3 x d1), moment-free about it")
        fields["glue"] = Field(choice("free", "held"),
                               doc="the glue angle theta at a held frame: free (the plus rod may turn about the "
                                   "chord, Q = 0: the default) or held (theta = 0: both sub-rods' sections gripped)")
        fields["slide"] = Field(lambda c, v, k: check_mapping(c, v, k, SLIDE),
                                doc="the position is free along 'axis', where 'force' is applied")
        exclusive += [("rotation", "tangent"), ("rotation", "chord")] + [(k, "moment") for k in FRAME_KEYS]
        exclusive += [("slide", "force")]
    return Spec(fields, exclusive=tuple(exclusive))


FRAME_WHY = ("a held frame becomes a quaternion when the NLP is built; make the end's 'twist' (about its "
             "tangent) the parameter")
SLIDE = Spec({"axis": Field(vector(number(fixed=FRAME_WHY), 3, "numbers"), REQUIRED,
                            "the direction the end slides along"),
              "force": Field(number(), 0.0, "force applied on the birod along the axis")},
             what="a mapping {axis: [ax, ay, az], force: F}")


def _slide(ctx: Ctx, end: dict, value: dict, keypath: str) -> dict:
    """A sliding end: a position (its component along the axis is only the initial guess), a nonzero axis."""
    if "position" not in value or end["position"] is None:
        ctx.fail(join_keypath(keypath, "position"), "a position [x, y, z] with 'slide' (held across the axis)",
                 "none" if "position" not in value else "null")
    if not np.linalg.norm(np.asarray(nominal(end["slide"]["axis"]), float)) > 0:
        ctx.fail(join_keypath(keypath, "slide.axis"), "a nonzero vector", end["slide"]["axis"])
    return end["slide"]


def _frame(ctx: Ctx, end: dict, value: dict, keypath: str) -> dict:
    """A held frame: rotation vector or (tangent, chord) -- unit, orthogonal -- and a twist."""
    given = [k for k in ("tangent", "chord") if k in value]
    if len(given) == 1:
        other = "chord" if given[0] == "tangent" else "tangent"
        ctx.fail(keypath, "both 'tangent' and 'chord' (the frame from two vectors)", found=f"no {other!r}")
    if given:
        vecs = {}
        for k in ("tangent", "chord"):
            v = np.asarray(nominal(end[k]), float)
            if not np.linalg.norm(v) > 0:
                ctx.fail(join_keypath(keypath, k), "a nonzero vector", end[k])
            vecs[k] = v / np.linalg.norm(v)
        if abs(vecs["tangent"] @ vecs["chord"]) > 1e-9:
            ctx.fail(join_keypath(keypath, "chord"), "a chord orthogonal to the tangent (|cos| <= 1e-9)",
                     f"{end['chord']} at cos = {vecs['tangent'] @ vecs['chord']:.3g} to the tangent")
    hinge = end.get("hinge")
    if hinge is not None and not np.linalg.norm(np.asarray(nominal(hinge), float)) > 0:
        ctx.fail(join_keypath(keypath, "hinge"), "a nonzero axis", hinge)
    return {"rotation": end["rotation"], "tangent": end["tangent"], "chord": end["chord"],
            "twist": end["twist"] if end["twist"] is not None else 0.0, "hinge": hinge}


def check_end(ctx: Ctx, value, keypath: str) -> dict:
    """An end as the model declares its kinds and keys (SchemaRules: end_kinds, end_angle,
    end_frame, end_requires_one); a missing pair defaults to zero force / moment, unless the end
    holds its frame (then end['frame'] says how, and the moment is a reaction)."""
    rules = ctx.rules
    kinds = rules.end_kinds
    if isinstance(value, str):
        if value not in kinds:
            ctx.fail(keypath, " | ".join(kinds) + " or a mapping", value,
                     hint=did_you_mean(value, kinds))
        return {"kind": value, **copy.deepcopy(kinds[value])}
    value = require_mapping(ctx, value, keypath, " | ".join(kinds) + " or a mapping")
    spec = _end_spec(rules)
    end = check_mapping(ctx, value, keypath, spec)
    out = {"kind": "custom"}
    held_frame = rules.end_frame and any(k in value for k in FRAME_KEYS)
    for pair in [("position", "force")] + ([("angle", "moment")] if rules.end_angle else []):
        given = [k for k in pair if k in value]
        if given:
            out[given[0]] = end[given[0]]
        elif rules.end_requires_one:
            ctx.fail(keypath, "one of 'position', 'force'", found="neither")
        else:
            out[pair[1]] = _zero(rules.dim if pair[1] == "force" else rules.moment_dim)
    if rules.end_frame and "slide" in value:
        out["slide"] = _slide(ctx, end, value, keypath)
    if held_frame:
        out["frame"] = _frame(ctx, end, value, keypath)
    elif rules.moment_dim and not rules.end_angle:  # a moment of its own, not paired with an angle
        out.setdefault("moment", end["moment"] if end["moment"] is not None else _zero(rules.moment_dim))
    if rules.end_frame and "glue" in value:
        if not held_frame:
            ctx.fail(join_keypath(keypath, "glue"), "a held frame beside it (rotation, tangent and chord, or "
                     "twist): the glue angle is held only where the end's frame is", end["glue"])
        out["glue"] = end["glue"]
    return out


def _turns(ctx: Ctx, value, keypath: str):
    if value == "auto":
        return "auto"
    n = integer()(ctx, value, keypath)
    if n == 0:
        ctx.fail(keypath, "a nonzero integer (1: counter-clockwise, -1: clockwise) or 'auto'", 0)
    return n


RING = Spec({"turns": Field(_turns, 1, "full turns of the tangent along the ring (sign = direction), or 'auto'"),
             "twists": Field(integer(), 0, "turns of the chord about the tangent along the ring (spatial)")},
            what="a mapping {turns: n | auto}")


def check_boundary(ctx: Ctx, value, keypath: str = "boundary") -> dict:
    if value is None:
        ctx.fail("", "a key 'boundary' (start and end conditions)", found="no 'boundary'")
    ring = value == "closed" or (isinstance(value, dict) and "closed" in value)
    if ring:
        if not ctx.rules.closed_ring:
            ctx.fail(keypath, f"start and end conditions (model {ctx.model!r})",
                     found=f"'closed', which is only used by model {_ring_models(ctx)}")
        turns, twists = 1, 0
        if value != "closed":  # {closed: {turns: n}}: theta(L) = theta(0) + 2 pi n
            check_keys(ctx, value, keypath, ("closed",))
            at = join_keypath(keypath, "closed")
            ring_spec = check_mapping(ctx, {} if value["closed"] is None else value["closed"], at, RING)
            turns, twists = ring_spec["turns"], ring_spec["twists"]
            if twists and not ctx.rules.end_frame:
                ctx.fail(join_keypath(at, "twists"), "no 'twists' (a planar ring has no twist)", twists)
        out = {"closed": True, "turns": turns, "start": None, "end": None}
        if ctx.rules.end_frame:
            out["twists"] = twists
        return out
    what = "a mapping with 'start' and 'end'" + (" or 'closed'" if ctx.rules.closed_ring else "")
    value = require_mapping(ctx, value, keypath, what)
    check_keys(ctx, value, keypath, ("start", "end"))
    ends = {k: check_end(ctx, value[k], join_keypath(keypath, k)) for k in ("start", "end")
            if k in value}
    for key in ("start", "end"):
        if key not in ends:
            ctx.fail(keypath, f"a key {key!r}", found=f"no {key!r}")
    return {"closed": False, **ends}


def _ring_models(ctx: Ctx) -> str:
    return " or ".join(repr(n) for n, r in schema_rules().items() if r.closed_ring)


# ------------------------------------------------------------------ solve, outputs

def _ipopt(ctx: Ctx, value, keypath: str) -> dict:
    value = require_mapping(ctx, value, keypath, "a mapping of IPOPT option names to values")
    for key, v in value.items():
        at = join_keypath(keypath, key)
        if not isinstance(v, (str, int, float, bool)) or (isinstance(v, float) and not math.isfinite(v)):
            ctx.fail(at, "a string, integer, number or boolean", v)
    from ..colloc.ipopt_options import check_ipopt_options  # issue 17: names, values, crashes

    check_ipopt_options(ctx, value, keypath)
    return dict(value)


def _mesh(ctx: Ctx, value, keypath: str) -> list[float]:
    if not isinstance(value, list) or len(value) < 2:
        ctx.fail(keypath, "a list of at least 2 mesh points from 0 to 1", value)
    pts = [number()(ctx, v, join_keypath(keypath, i)) for i, v in enumerate(value)]
    if pts[0] != 0.0 or pts[-1] != 1.0:
        bad = 0 if pts[0] != 0.0 else len(pts) - 1
        ctx.fail(join_keypath(keypath, bad), "a mesh starting at 0 and ending at 1", pts[bad])
    for i in range(1, len(pts)):
        if pts[i] <= pts[i - 1]:
            ctx.fail(join_keypath(keypath, i), f"a strictly increasing mesh (> {pts[i-1]:g})", pts[i])
    return pts


def _threads(ctx: Ctx, value, keypath: str):
    """``auto`` | an integer in [1, threads.MAX_THREADS] (birod_ocp.threads: the thread policy)."""
    try:
        return threads.parse(value, keypath)
    except threads.ThreadsError:
        ctx.fail(keypath, f"auto or an integer in [1, {threads.MAX_THREADS}]", value)


HOMOTOPY_MODES = ("auto", "off")
HOMOTOPY = Spec({
    "mode": Field(choice(*HOMOTOPY_MODES), "auto", "auto: continue from an easier scene when a cold solve fails"),
    "max_steps": Field(integer(1), 24, "at most this many solves on the way"),
    "min_step": Field(number(0, 1, lo_open=True, hi_open=True), 1.0 / 64, "smallest step in lambda"),
}, what="auto | off or a mapping {mode, max_steps, min_step}")


def _homotopy(ctx: Ctx, value, keypath: str) -> dict:
    """``auto`` | ``off`` | ``{mode, max_steps, min_step}`` -> the full mapping."""
    if isinstance(value, str):
        if value not in HOMOTOPY_MODES:
            ctx.fail(keypath, "auto | off (or a mapping {mode, max_steps, min_step})", value,
                     hint=did_you_mean(value, HOMOTOPY_MODES))
        value = {"mode": value}
    return check_mapping(ctx, value, keypath, HOMOTOPY)


# solve.deflation (strategy/deflation.py): a budget is a count below DEFLATION_BUDGET (a search
# of 10^4 deflated solves is no setting but a mistake: at ~0.1-1 s per solve, hours to days)
def _deflation_starts(ctx: Ctx, value, keypath: str) -> list:
    """A list of starts: a number > 0 (an amplitude along each equilibrium's modes, beside the
    search's own) or a guess.npz file (post/guessfile.py; relative to the scene file)."""
    if not isinstance(value, list):
        ctx.fail(keypath, "a list of amplitudes (numbers > 0) and guess.npz files", value)
    out = []
    for i, v in enumerate(value):
        at = join_keypath(keypath, i)
        if isinstance(v, str) and v.strip() and as_number(v) is None:
            out.append(v.strip())
        else:
            out.append(number(0, lo_open=True, fixed="a setting of the search")(ctx, v, at))
    return out


DEFLATION_BUDGET = 10_000
DEFLATION = Spec({
    "max_branches": Field(integer(1, DEFLATION_BUDGET - 1), 16, "stop after this many equilibria"),
    "max_starts": Field(integer(1, DEFLATION_BUDGET - 1), 48, "deflated solves at most"),
    "power": Field(number(0, lo_open=True), 2.0, "p of the deflation factor ||x - x_i||^-p + shift"),
    "shift": Field(number(0), 1.0, "the shift sigma >= 0 of the deflation factor"),
    "load_steps": Field(integer(0, 1000), 8, "loads of the load path (0: no load path)"),
    "modes": Field(integer(0, 50), 1, "stable modes perturbed along per equilibrium"),
    "starts": Field(_deflation_starts, list, "the user's starts: amplitudes along the modes, guess.npz files"),
}, what="a mapping {max_branches, max_starts, power, shift, load_steps, modes, starts}")


def _deflation(ctx: Ctx, value, keypath: str) -> dict:
    """The deflated search's budgets and operator (strategy/deflation.py DeflationSettings)."""
    return check_mapping(ctx, {} if value is None else value, keypath, DEFLATION)


# sizes refused before anything is allocated (issue 17). Measured: the README planar scene at
# 20,000 intervals (degree 4; 1.0e6 unknowns, halving solve at 40,000) peaked at 6.0 GB RSS in
# 41 s, and 1e6 intervals was killed by the OOM killer; 3D has ~2x the unknowns per interval.
# 8,192 (the halving estimate doubles it) keeps a solve within ~2.5 GB (planar) / ~5 GB (3D);
# the paper's figures need <= 4,096.
MAX_INTERVALS, MAX_SAMPLES = 8192, 1_000_000
SOLVE = Spec({
    "scheme": Field(choice("legendre", "radau"), "legendre"),
    "degree": Field(integer(1, 9), 4),
    "intervals": Field(integer(1, MAX_INTERVALS), 40),
    "mesh": Field(_mesh),
    "tolerance": Field(POSITIVE, 1e-9),
    "max_iter": Field(integer(1), 500),
    "target_error": Field(POSITIVE),
    "max_intervals": Field(integer(1, MAX_INTERVALS), 4096),
    "estimate": Field(choice("halving", "defect"), "halving"),
    "method": Field(choice("auto", "newton", "ipopt"), "auto"),
    "branches": Field(choice("one", "all"), "one"),
    "deflation": Field(_deflation, {}),  # solve.branches: all by deflation (strategy/deflation.py)
    # solve.branches: all on a birod the analytic V(theta) covers: deflation too, the two sets matched
    # (strategy/branches.py cross_check). Off by default: measured 10-20x the enumeration's time (the
    # helix template: 3.2 s -> 46 s at 40 intervals; Fig. 15 at 60: 3.0 s -> 37 s CPU; docs/guide/branches-all.md)
    "branches_cross_check": Field(boolean, False, "branches: all on a homogeneous 3D birod: deflation too, "
                                  "matched with the analytic V(theta) (each branch's route, the count confirmed)"),
    "ipopt": Field(_ipopt, dict),
    "homotopy": Field(_homotopy, "auto"),
    "guess": Field(string),  # a guess.npz to start from (post/guessfile.py), relative to the scene file
    "stability": Field(choice("on", "off"), "on"),
    "descend": Field(boolean, False),  # stability.descend.descend_result: leave an unstable result
    "threads": Field(_threads, threads.DEFAULT),  # BLAS threads (birod_ocp.threads; BIROD_THREADS wins)
})

OUTPUTS = Spec({
    "samples": Field(integer(2, MAX_SAMPLES), 201),
    "plots": Field(boolean, True),
    "figures": Field(string_list, list),
})


def check_solve(ctx: Ctx, value, keypath: str = "solve") -> dict:
    solve = check_mapping(ctx, {} if value is None else value, keypath, SOLVE)
    if solve["mesh"] is not None:
        solve["intervals"] = len(solve["mesh"]) - 1  # an explicit mesh overrides intervals
    return solve


def check_outputs(ctx: Ctx, value, keypath: str = "outputs") -> dict:
    return check_mapping(ctx, {} if value is None else value, keypath, OUTPUTS)
