"""The ``attachment`` and ``growth`` sections: how the sub-rods are glued and how they grow."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..errors import join_keypath
from ..expr import Expr, constant, parse
from .fields import (POSITIVE, S0_ONLY, S0_T, T_ONLY, Ctx, Field, Spec, check_keys,
                     check_mapping, check_on_rod, expression, number, require_mapping,
                     sample, to_number, did_you_mean)

GLUING_TOL = 1e-9  # relative tolerance on G0(0) = 0 and G0(L0-) = L0+

GLUES = {
    "rigid": Spec({"theta": Field(expression(S0_T), 0.0, "glue angle theta(s0, t)")}),
    "elastic": Spec({"stiffness": Field(POSITIVE, doc="k > 0"),
                     "potential": Field(expression(frozenset({"theta", "s0", "t"}), fixed=(
                         "a glue potential is a function of theta: write a named symbol in it")),
                                        doc="V(theta, s0, t)")},
                    exclusive=(("stiffness", "potential"),)),
}


def _gluing(ctx: Ctx, value, keypath: str):
    if value == "proportional":
        return "proportional"
    if isinstance(value, str) and value.strip().isidentifier() and value.strip() != "s0":
        ctx.fail(keypath, "proportional or an expression in s0", value,
                 hint=did_you_mean(value, ["proportional"]))
    return expression(S0_ONLY, fixed="the gluing map pairs the rods' material points when the NLP is built; "
                      "write a named symbol in it")(ctx, value, keypath)


def _centreline(ctx: Ctx, value, keypath: str):
    if value == "diagonal":
        return "diagonal"
    if isinstance(value, str) and not value.strip()[:1].isdigit() and value.strip()[:1] != ".":
        ctx.fail(keypath, "a number beta in [0, 1] or 'diagonal'", value,
                 hint=did_you_mean(value, ["diagonal"]))
    return number(0, 1)(ctx, value, keypath)


def _glue(ctx: Ctx, value, keypath: str) -> dict:
    out = {"kind": "free", "theta": None, "stiffness": None, "potential": None}
    if value in ("free", "rigid"):
        out["kind"] = value
        out["theta"] = constant(0.0) if value == "rigid" else None
        return out
    if isinstance(value, str):
        ctx.fail(keypath, "free | rigid | {rigid: {theta: ...}} | {elastic: {...}}", value,
                 hint=did_you_mean(value, ["free", "rigid", "elastic"]))
    value = require_mapping(ctx, value, keypath, "free | {rigid: {...}} | {elastic: {...}}")
    check_keys(ctx, value, keypath, GLUES)
    if len(value) != 1:
        ctx.fail(keypath, "exactly one of rigid, elastic", value)
    (kind, params), = value.items()
    sub = join_keypath(keypath, kind)
    glue = check_mapping(ctx, {} if params is None else params, sub, GLUES[kind])
    if kind == "elastic" and glue["stiffness"] is None and glue["potential"] is None:
        ctx.fail(sub, "one of 'stiffness', 'potential'", found="neither")
    out.update(kind=kind, **glue)
    return out


ATTACHMENT = Spec({
    "distance": Field(expression(T_ONLY), doc="a(t) > 0"),
    "gluing": Field(_gluing, "proportional"),
    "centreline": Field(_centreline),
    "polar_angle": Field(lambda c, v, k: check_mapping(c, v, k, POLAR)),
    "glue": Field(_glue),
})
POLAR = Spec({"minus": Field(expression(S0_T), 0.0), "plus": Field(expression(S0_T), 0.0)})


def check_attachment(ctx: Ctx, value, rods: dict, keypath: str = "attachment") -> dict:
    """Validate and normalize ``attachment``; the model's declared defaults (SchemaRules
    attachment_defaults, e.g. the planar polar angles and glue) are validated as if given."""
    defaults = ctx.rules.attachment_defaults
    if value is None:
        value = dict(defaults)
    elif isinstance(value, Mapping):
        value = {**defaults, **value}
    att = check_mapping(ctx, value, keypath, ATTACHMENT)
    l_minus, l_plus = rods["minus"]["length"], rods["plus"]["length"]
    if att["distance"] is not None:
        a = att["distance"].evaluate(t=ctx.time)
        if not (math.isfinite(a) and a > 0):
            ctx.fail(join_keypath(keypath, "distance"), f"a distance a > 0 at t = {ctx.time:g}",
                     found=f"{a:g}" if att["distance"].is_constant
                     else f"{att['distance'].text!r} = {a:g}")
    gluing = _check_gluing(ctx, att["gluing"], l_minus, l_plus, join_keypath(keypath, "gluing"))
    polar = att["polar_angle"] or {"minus": constant(0.0), "plus": constant(0.0)}
    for side in ("minus", "plus"):
        check_on_rod(ctx, polar[side], f"{keypath}.polar_angle.{side}", rods[side]["length"])
    glue = att["glue"] or _glue(ctx, "free", keypath)
    if glue["theta"] is not None:
        check_on_rod(ctx, glue["theta"], f"{keypath}.glue.rigid.theta", l_minus)
    return {"distance": att["distance"], "gluing": gluing, "centreline": att["centreline"],
            "polar_angle": polar, "glue": glue}


def _check_gluing(ctx: Ctx, gluing, l_minus: float, l_plus: float, keypath: str) -> dict:
    """G0 strictly increasing on [0, L0-], G0(0) = 0 and G0(L0-) = L0+."""
    if gluing == "proportional":
        return {"kind": "proportional", "map": parse(f"({l_plus!r}/{l_minus!r})*s0", S0_ONLY)}
    s0, g = sample(gluing, l_minus, ctx.time)
    text = gluing.text
    if not np.isfinite(g).all():
        i = int(np.argmax(~np.isfinite(g)))
        ctx.fail(keypath, f"a finite gluing map G0 on [0, {l_minus:g}]",
                 found=f"G0({s0[i]:g}) = {g[i]} for {text!r}")
    tol = GLUING_TOL * l_plus
    if abs(g[0]) > tol:
        ctx.fail(keypath, "a gluing map with G0(0) = 0", found=f"G0(0) = {g[0]:g} for {text!r}")
    if abs(g[-1] - l_plus) > tol:
        ctx.fail(keypath, f"a gluing map with G0(L0-) = L0+, i.e. G0({l_minus:g}) = {l_plus:g}",
                 found=f"G0({l_minus:g}) = {g[-1]:g} for {text!r}")
    steps = np.diff(g)
    if (steps <= 0).any():
        i = int(np.argmin(steps))
        ctx.fail(keypath, f"a strictly increasing gluing map on [0, {l_minus:g}]",
                 found=f"G0 decreasing near s0 = {s0[i]:g} for {text!r}")
    return {"kind": "expression", "map": gluing}


# ------------------------------------------------------------------ growth

ROD_GROWTH = Spec({
    "stretch": Field(expression(S0_T), doc="gamma(s0, t) > 0"),
    "thermal": Field(number(), doc="c, gamma = 1 + c t"),
}, exclusive=(("stretch", "thermal"),), what="{stretch: gamma} or {thermal: c}")

GROWTH = Spec({
    "time": Field(lambda c, v, k: to_number(c, v, k), 0.0, "growth time t"),
    "minus": Field(lambda c, v, k: check_mapping(c, v, k, ROD_GROWTH)),
    "plus": Field(lambda c, v, k: check_mapping(c, v, k, ROD_GROWTH)),
})


def growth_time(ctx: Ctx, value, keypath: str = "growth") -> float:
    """The growth time alone (needed early to sample expressions at t)."""
    if value is None:
        return 0.0
    value = require_mapping(ctx, value, keypath)
    check_keys(ctx, value, keypath, GROWTH.fields)
    return to_number(ctx, value["time"], f"{keypath}.time") if "time" in value else 0.0


def check_growth(ctx: Ctx, value, rods: dict, keypath: str = "growth") -> dict:
    """``{time, minus: {stretch, form, coefficient}, plus: {...}}``; gamma > 0 on each rod."""
    growth = check_mapping(ctx, {} if value is None else value, keypath, GROWTH)
    out = {"time": growth["time"]}
    for side in ("minus", "plus"):
        sub = join_keypath(keypath, side)
        spec = growth[side]
        if spec is None:
            out[side] = {"stretch": constant(1.0), "form": "default", "coefficient": None}
            continue
        if spec["stretch"] is not None:
            gamma, form, coef, at = spec["stretch"], "stretch", None, f"{sub}.stretch"
        elif spec["thermal"] is not None:
            coef = spec["thermal"]
            gamma = (1 + coef * parse("t", S0_T)) if isinstance(coef, Expr) else parse(f"1 + ({coef!r})*t", S0_T)
            form, at = "thermal", f"{sub}.thermal"
        else:
            ctx.fail(sub, "one of 'stretch', 'thermal'", found="neither")
        check_on_rod(ctx, gamma, at, rods[side]["length"], bound="positive",
                     what="growth stretch")
        out[side] = {"stretch": gamma, "form": form, "coefficient": coef}
    return out
