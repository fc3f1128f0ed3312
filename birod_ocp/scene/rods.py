"""The ``rods`` section: the two sub-rods, their stiffnesses, tension laws and intrinsic curvature.

Stiffnesses come either from ``stiffness`` (numbers or expressions in s0, t) or from a
``section`` and a ``material``; both are resolved to the four Exprs the models read:
``stretch`` (EA), ``bend`` ((EI) in-plane for planar, (EI)1 for spatial), ``bend2`` ((EI)2)
and ``twist`` (muJ).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import join_keypath
from ..expr import Expr, constant
from . import rules
from .fields import (POSITIVE, REQUIRED, S0_T, Ctx, Field, Spec, boolean,
                     check_mapping, check_on_rod, choice, expression, number, require_mapping,
                     check_keys, did_you_mean, vector)

_EXPR = expression(S0_T)
MODULI = ("stretch", "bend", "bend2", "twist")   # the normalised stiffnesses of a rod (one vocabulary)
_STIFFNESS_KEYS = MODULI + ("coupling",)

STIFFNESS = Spec({
    "stretch": Field(_EXPR, doc="EA"),
    "bend": Field(_EXPR, doc="(EI), or (EI)1 for spatial"),
    "bend_ratio": Field(_EXPR, doc="b = (EI)2/(EI)1"),
    "bend2": Field(_EXPR, doc="(EI)2"),
    "twist_ratio": Field(_EXPR, doc="Gamma = muJ/(EI)1"),
    "twist": Field(_EXPR, doc="muJ"),
    "coupling": Field(_EXPR, doc="C: stretch-bending coupling (planar): n3 += C (u2 - uhat2), m2 += C (alpha - 1)"),
}, exclusive=(("bend_ratio", "bend2"), ("twist_ratio", "twist")))

SECTION_WHY = ("section dimensions select the formulas of A, I and J (min/max of width and thickness); "
               "make the stiffness a parameter")
_DIM = number(0, lo_open=True, fixed=SECTION_WHY)
SECTIONS = {
    "rectangle": Spec({"shape": Field(choice("rectangle")),
                       "width": Field(_DIM, REQUIRED, "w"),
                       "thickness": Field(_DIM, REQUIRED, "h, in the plane of bending")}),
    "circle": Spec({"shape": Field(choice("circle")), "radius": Field(_DIM, REQUIRED, "R")}),
    "annulus": Spec({"shape": Field(choice("annulus")), "inner": Field(number(0, fixed=SECTION_WHY), REQUIRED, "Ri"),
                     "outer": Field(_DIM, REQUIRED, "Ro > Ri")}),
}

MATERIAL = Spec({
    "youngs_modulus": Field(POSITIVE, REQUIRED, "E > 0"),
    "poisson_ratio": Field(number(-1, 0.5, lo_open=True), doc="nu in (-1, 0.5]"),
    "shear_modulus": Field(POSITIVE, doc="G > 0"),
}, exclusive=(("poisson_ratio", "shear_modulus"),))

INTRINSIC = Spec({k: Field(_EXPR, 0.0) for k in ("u1", "u2", "u3")})

LAWS = {
    "linear": Spec({}),
    "neo_hookean": Spec({"mu": Field(_EXPR, doc="mu > 0")}),
    "fung": Spec({"mu": Field(_EXPR, doc="mu > 0"), "nu": Field(_EXPR, REQUIRED, "nu >= 0")}),
}


def _section(ctx: Ctx, value, keypath: str) -> dict:
    value = require_mapping(ctx, value, keypath, "a section mapping with a 'shape'")
    if "shape" not in value:
        ctx.fail(keypath, f"a key 'shape' ({' | '.join(SECTIONS)})", found="no 'shape'")
    shape = choice(*SECTIONS)(ctx, value["shape"], join_keypath(keypath, "shape"))
    sec = check_mapping(ctx, value, keypath, SECTIONS[shape])
    if shape == "annulus" and sec["inner"] >= sec["outer"]:
        ctx.fail(join_keypath(keypath, "inner"), f"inner < outer = {sec['outer']:g}", sec["inner"])
    return sec


def _tension_law(ctx: Ctx, value, keypath: str) -> dict:
    """``linear`` | ``neo_hookean`` | ``fung`` or ``{kind: {mu, nu}}``, as ``{kind, mu, nu}``."""
    if isinstance(value, str):
        kind, params, sub = choice(*LAWS)(ctx, value, keypath), {}, keypath
    else:
        value = require_mapping(ctx, value, keypath, f"one of {' | '.join(LAWS)} or {{kind: {{...}}}}")
        if len(value) != 1:
            ctx.fail(keypath, "a mapping with exactly one law: " + " | ".join(LAWS), value)
        (kind, params), = value.items()
        check_keys(ctx, value, keypath, LAWS)
        sub = join_keypath(keypath, kind)
        params = {} if params is None else params
    law = check_mapping(ctx, params, sub, LAWS[kind])
    return {"kind": kind, "mu": law.get("mu"), "nu": law.get("nu"), "keypath": sub}


INERTIA_WHY = "inertia enters the vibration modes only (birod modes), not the equilibrium's NLP"
_INERTIA = number(0, fixed=INERTIA_WHY)


def _rotary(ctx: Ctx, value, keypath: str) -> list:
    """Rotary inertia per unit length (mass x length): one number (about each axis of an isotropic
    section: [i, i, 2 i]) or [i1, i2, i3] about d1, d2, d3 (spatial; planar reads i2, about e_z)."""
    if isinstance(value, list):
        return vector(_INERTIA, 3, "numbers >= 0 (about d1, d2, d3)")(ctx, value, keypath)
    i = _INERTIA(ctx, value, keypath)
    return [i, i, 2.0 * i]


ROD = Spec({
    "length": Field(number(0, lo_open=True, fixed="a rod length fixes s0 = L0- sigma, the gluing map and the "
                                                  "scales"), REQUIRED, "initial reference length L0 > 0"),
    "inextensible": Field(boolean, False),
    "stiffness": Field(lambda c, v, k: check_mapping(c, v, k, STIFFNESS)),
    "section": Field(_section),
    "material": Field(lambda c, v, k: check_mapping(c, v, k, MATERIAL)),
    "tension_law": Field(_tension_law, lambda: {"kind": "linear", "mu": None, "nu": None,
                                                 "keypath": ""}),
    "intrinsic": Field(lambda c, v, k: check_mapping(c, v, k, INTRINSIC)),
    # inertia (birod modes, stability/modes.py): not NLP parameters, the equilibrium never reads them
    "density": Field(number(0, lo_open=True, fixed=INERTIA_WHY), doc="rho, mass per volume (needs a section)"),
    "line_density": Field(number(0, lo_open=True, fixed=INERTIA_WHY), doc="rho A, mass per length"),
    "rotary_inertia": Field(_rotary),
}, exclusive=(("stiffness", "section"), ("stiffness", "material"), ("density", "line_density")),
    what="a rod mapping")


# ------------------------------------------------------------------ section properties

def section_properties(sec: dict) -> dict:
    """Area A, second moments I1 (about d1), I2 (about d2) and torsion constant J (floats;
    inf on overflow)."""
    with np.errstate(all="ignore"):
        return {k: float(v) for k, v in _section_properties(sec).items()}


def _section_properties(sec: dict) -> dict:
    shape = sec["shape"]
    if shape == "rectangle":
        w, h = np.float64(sec["width"]), np.float64(sec["thickness"])
        a, b = max(w, h), min(w, h)
        j = a * b**3 * (1 / 3 - 0.21 * (b / a) * (1 - b**4 / (12 * a**4)))
        return {"A": w * h, "I1": h * w**3 / 12, "I2": w * h**3 / 12, "J": j}
    ri, ro = (np.float64(0.0), np.float64(sec["radius"])) if shape == "circle" else \
        (np.float64(sec["inner"]), np.float64(sec["outer"]))
    i = math.pi * (ro**4 - ri**4) / 4
    return {"A": math.pi * (ro**2 - ri**2), "I1": i, "I2": i, "J": 2 * i}


def _from_section(sec: dict, mat: dict, rules) -> dict:
    """Stiffnesses of a section and material: stretch E A, the model's bending stiffnesses E I
    (SchemaRules.section_moments: which second moment each uses) and twist G J if it reads one.
    The moduli may be NLP parameters (Exprs); the section stays numeric."""
    p = {k: np.float64(v) for k, v in section_properties(sec).items()}
    e = _modulus(mat["youngs_modulus"])
    nu = 0.5 if mat["poisson_ratio"] is None else _modulus(mat["poisson_ratio"])
    g = _modulus(mat["shear_modulus"]) if mat["shear_modulus"] is not None else e / (2 * (1 + nu))
    out = dict.fromkeys(_STIFFNESS_KEYS)
    out["stretch"] = e * float(p["A"])
    for key, moment in rules.section_moments.items():
        out[key] = e * float(p[moment])
    if "twist" in rules.stiffness_keys:
        out["twist"] = g * float(p["J"])
    return out


def _modulus(v) -> Expr:
    """A modulus as an Expr: a constant, or the NLP parameter it was promoted to."""
    return v if isinstance(v, Expr) else constant(np.float64(v))


def _from_stiffness(st: dict, rules) -> dict:
    """The stiffnesses the model reads (SchemaRules.stiffness_keys); (EI)2 and muJ from the
    ratios to (EI)1 when the model reads them and they are not given."""
    keys = rules.stiffness_keys
    out = {k: (st.get(k) if k in keys else None) for k in _STIFFNESS_KEYS}
    bend = out["bend"]
    if bend is not None and "bend2" in keys and st["bend2"] is None:
        out["bend2"] = _times(bend, st["bend_ratio"] if st["bend_ratio"] is not None else 1.0)
    if bend is not None and "twist" in keys and st["twist"] is None and st["twist_ratio"] is not None:
        out["twist"] = _times(bend, st["twist_ratio"])
    return out


def _check_coupling(ctx: Ctx, st: dict, keypath: str, length: float) -> None:
    """A coupled law derives from a convex energy only if C^2 < EA EI everywhere on the rod."""
    C = st.get("coupling")
    if C is None:
        return
    if st["stretch"] is None or st["bend"] is None:
        ctx.fail(keypath, "a coupling together with stiffness.stretch and stiffness.bend",
                 found="a coupling without both")
    s0 = np.linspace(0.0, length, 257)
    with np.errstate(all="ignore"):
        c, ea, ei = (np.broadcast_to(e.evaluate(s0=s0, t=ctx.time), s0.shape)
                     for e in (C, st["stretch"], st["bend"]))
    if not np.all(c**2 < ea * ei):
        ctx.fail(keypath, "|coupling| < sqrt(stretch * bend) on the whole rod (a convex energy)",
                 found=f"max |C|/sqrt(EA EI) = {np.max(np.abs(c) / np.sqrt(ea * ei)):.3g}")


def _times(a: Expr, b) -> Expr:
    """``a*b``, simplified to ``a`` when ``b`` is exactly 1."""
    one = b.is_constant and b.value == 1.0 if isinstance(b, Expr) else b == 1.0
    return a if one else a * b


# ------------------------------------------------------------------ one rod

def check_rod(ctx: Ctx, value, keypath: str) -> dict:
    """Validate and normalize one sub-rod (see the ``rods`` table in schema.py)."""
    rod = check_mapping(ctx, value, keypath, ROD)
    length = rod["length"]
    if rod["material"] is not None and rod["section"] is None:
        ctx.fail(keypath, "a key 'section' together with 'material'", found="no 'section'")
    if rod["stiffness"] is not None:
        for key, expr in rod["stiffness"].items():
            if expr is not None:
                check_on_rod(ctx, expr, join_keypath(keypath, f"stiffness.{key}"), length,
                             bound=None if key == "coupling" else "positive")
        stiffness = _from_stiffness(rod["stiffness"], ctx.rules)
        _check_coupling(ctx, stiffness, join_keypath(keypath, "stiffness.coupling"), length)
    elif rod["section"] is not None and rod["material"] is not None:
        with np.errstate(all="ignore"):
            stiffness = _from_section(rod["section"], rod["material"], ctx.rules)
        for key, expr in stiffness.items():
            v = expr.evaluate() if expr is not None else None  # nominal value of a parameter
            if expr is not None and not (math.isfinite(v) and v > 0):
                ctx.fail(join_keypath(keypath, "section"), f"a section giving a finite, positive "
                         f"{key} stiffness", found=f"{key} = {v}")
    else:
        stiffness = dict.fromkeys(_STIFFNESS_KEYS)
    law = _check_law(ctx, rod["tension_law"], stiffness["stretch"], length)
    intrinsic = rod["intrinsic"] or {k: constant(0.0) for k in ("u1", "u2", "u3")}
    for key, expr in intrinsic.items():
        check_on_rod(ctx, expr, join_keypath(keypath, f"intrinsic.{key}"), length, bound=None)
    out = {"length": length, "inextensible": rod["inextensible"], "stiffness": stiffness,
           "tension_law": law, "intrinsic": intrinsic,
           "section_area": section_properties(rod["section"])["A"] if rod["section"] else None,
           "inertia": _inertia(ctx, rod, keypath)}
    hint = "add a 'material' to derive stiffnesses from the section" \
        if rod["section"] is not None and rod["material"] is None else None
    rules.check_stiffness(ctx, out, keypath, ctx.model, hint)
    return out


def _inertia(ctx: Ctx, rod: dict, keypath: str) -> dict | None:
    """{'line_density': rho A, 'rotary': [i1, i2, i3] per unit length, 'keypath'} or None: from
    ``density`` and the section (rho A, rho [I1, I2, I1 + I2]) or ``line_density`` (rotary 0 unless
    given: a line of point masses, the Euler-Bernoulli limit); ``rotary_inertia`` wins if given."""
    rho, lin, rot = rod["density"], rod["line_density"], rod["rotary_inertia"]
    if rho is None and lin is None:
        if rot is not None:
            ctx.fail(join_keypath(keypath, "rotary_inertia"), "a 'density' or 'line_density' beside it",
                     found="rotary inertia without a mass")
        return None
    if rho is not None:
        if rod["section"] is None:
            ctx.fail(join_keypath(keypath, "density"), "a 'section' beside a density (or give 'line_density', "
                     "the mass per length)", found="no 'section'")
        sec = section_properties(rod["section"])
        lin = rho * sec["A"]
        rot = rot if rot is not None else [rho * sec["I1"], rho * sec["I2"], rho * (sec["I1"] + sec["I2"])]
        key = join_keypath(keypath, "density")
    else:
        key = join_keypath(keypath, "line_density")
    return {"line_density": float(lin), "rotary": [float(v) for v in (rot or [0.0, 0.0, 0.0])], "keypath": key}


def _check_law(ctx: Ctx, law, stretch: Expr | None, length: float) -> dict:
    kind, mu, nu, keypath = law["kind"], law["mu"], law["nu"], law["keypath"]
    if kind != "linear":
        if mu is None and stretch is None:
            ctx.fail(keypath, "a 'mu' (or a stretch stiffness, giving mu = stretch/3)",
                     found="neither")
        if mu is None:
            mu = stretch / 3.0  # small-strain modulus of (4.11) matches EA
        check_on_rod(ctx, mu, join_keypath(keypath, "mu"), length, bound="positive")
    if nu is not None:
        check_on_rod(ctx, nu, join_keypath(keypath, "nu"), length, bound="nonnegative")
    return {"kind": kind, "mu": mu, "nu": nu}


def check_rods(ctx: Ctx, value, keypath: str = "rods") -> dict:
    if value is None:
        ctx.fail("", "a key 'rods' (the 'minus' and 'plus' sub-rods)", found="no 'rods'")
    value = require_mapping(ctx, value, keypath, "a mapping with 'minus' and 'plus' rods")
    for key in value:
        if key not in ("minus", "plus"):
            ctx.fail(join_keypath(keypath, key), "exactly the rods 'minus' and 'plus'",
                     found=f"unknown key {key!r}", hint=did_you_mean(key, ("minus", "plus")))
    rods = {key: check_rod(ctx, value[key], join_keypath(keypath, key))
            for key in ("minus", "plus") if key in value}
    for key in ("minus", "plus"):
        if key not in rods:
            ctx.fail(keypath, f"a key {key!r} (the {key} sub-rod)", found=f"no {key!r}")
    return rods
