"""Validation machinery: a context that locates errors, declarative mapping specs, leaf checks.

A leaf check is ``check(ctx, value, keypath) -> normalized value`` and raises a located
:class:`~birod_ocp.errors.SceneError` through ``ctx.fail``.  A :class:`Spec` lists the keys of
one mapping (check, default, required) plus groups of mutually exclusive keys;
:func:`check_mapping` applies it: type, unknown keys (with did-you-mean), exclusions,
required keys, then each present key's check in spec order.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import NoReturn

import numpy as np

from ..errors import SceneError, describe, did_you_mean, join_keypath, parent_keypath, top_section
from ..expr import Expr, ExprError, parameter, parse, with_params

S0_T = frozenset({"s0", "t"})
T_ONLY = frozenset({"t"})
S0_ONLY = frozenset({"s0"})
N_SAMPLES = 257  # points s0 in [0, L0] at which expressions are checked

_NUMBER = re.compile(r"^[-+]?(?:\d[\d_]*\.?[\d_]*|\.\d[\d_]*)(?:[eE][-+]?\d+)?$")
REQUIRED = object()  # marker: no default, key must be given


@dataclass
class Ctx:
    """Where errors point: source name, ``{keypath: line}``, overridden key paths, model, time;
    and the model's schema rules while validating."""

    source: str
    lines: Mapping[str, int] = field(default_factory=dict)
    overridden: frozenset[str] = frozenset()
    model: str | None = None
    time: float = 0.0
    params: Mapping[str, float] = field(default_factory=dict)   # named symbols (parameters: block)
    promote: tuple[str, ...] = ()                                # key paths made NLP parameters
    promoted: set = field(default_factory=set)                   # ... those met during validation
    declared: tuple[str, ...] = ()                               # ... those of the parameters: block
    # every numeric leaf met: key path -> None (it can be an NLP parameter) or why it stays a number
    catalog: dict = field(default_factory=dict)
    # the smallest value on the rod of each quantity that must stay positive (check_on_rod): how
    # far a parameter's value is from the edge of the scene's domain (a sweep stops at the edge)
    margins: dict = field(default_factory=dict)
    rules: object = None  # the model's SchemaRules (models/spec.py), set by schema.validate

    def line(self, keypath: str) -> int | None:
        while True:
            if keypath in self.lines:
                return self.lines[keypath]
            if not keypath:
                return None
            keypath = parent_keypath(keypath)

    def from_override(self, keypath: str) -> bool:
        return any(keypath == p or keypath.startswith(p + ".") or keypath.startswith(p + "[")
                   for p in self.overridden)

    def error(self, keypath: str, expected: str, found: str, hint: str | None = None) -> SceneError:
        if self.from_override(keypath):
            return SceneError("<--set>", keypath, expected, found, None, hint)
        return SceneError(self.source, keypath, expected, found, self.line(keypath), hint)

    def fail(self, keypath: str, expected: str, value=None, *, found: str | None = None,
             hint: str | None = None):
        raise self.error(keypath, expected, describe(value) if found is None else found, hint)


class BlockCtx(Ctx):
    """The Ctx of a driver's block (``sweep:``, ``atlas:``, ``design:``): key paths relative to the
    block (``'grid[1]'``), located by ``locate(keypath, expected, found, hint) -> SceneError``
    (Scene.keyword_block: at the keyword or flag that set the key, else at ``<section>.<key>`` in
    the scene file with its line): one error format for the scene and its drivers."""

    def __init__(self, locate: Callable[..., SceneError]):
        super().__init__("<block>")
        self._locate = locate

    def error(self, keypath: str, expected: str, found: str, hint: str | None = None) -> SceneError:
        return self._locate(keypath, expected, found, hint)

    def report(self, keypath: str, expected: str, found: str, hint: str | None = None) -> NoReturn:
        """``fail(key, expected, found, hint=None)`` for the drivers: raise the located error."""
        raise self.error(keypath, expected, found, hint)


Check = Callable[[Ctx, object, str], object]


@dataclass(frozen=True)
class Field:
    """One key of a mapping: ``check`` for its value, ``default`` when absent (or REQUIRED).

    A plain default is a YAML value and goes through ``check``; a callable default is called.
    """

    check: Check
    default: object = None
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


@dataclass(frozen=True)
class Spec:
    """The keys of one mapping and groups of keys of which at most one may be given."""

    fields: Mapping[str, Field]
    exclusive: tuple[tuple[str, ...], ...] = ()
    what: str = "a mapping"


def require_mapping(ctx: Ctx, value, keypath: str, what: str = "a mapping") -> Mapping:
    if not isinstance(value, Mapping):
        ctx.fail(keypath, what, value)
    return value


def check_keys(ctx: Ctx, value: Mapping, keypath: str, allowed) -> None:
    """Unknown keys are errors, with a did-you-mean hint."""
    allowed = list(allowed)
    for key in value:
        if key not in allowed:
            ctx.fail(join_keypath(keypath, key), f"one of the keys {', '.join(allowed)}",
                     found=f"unknown key {key!r}", hint=did_you_mean(key, allowed))


def check_mapping(ctx: Ctx, value, keypath: str, spec: Spec) -> dict:
    """Validate a mapping against ``spec``; absent keys get their default (None if none).

    Order of errors: not a mapping, unknown keys, exclusive keys, the given values (in spec
    order), then missing required keys -- so what the user wrote is checked first.
    """
    value = require_mapping(ctx, value, keypath, spec.what)
    check_keys(ctx, value, keypath, spec.fields)
    for group in spec.exclusive:
        given = [k for k in group if k in value]
        if len(given) > 1:
            paths = [join_keypath(keypath, k) for k in given]
            late = [p for p in paths if ctx.from_override(p)] or paths[1:]
            ctx.fail(late[0],
                     "at most one of " + ", ".join(repr(k) for k in group),
                     found=" and ".join(repr(k) for k in given))
    out = {key: fld.check(ctx, value[key], join_keypath(keypath, key))
           for key, fld in spec.fields.items() if key in value}
    for key, fld in spec.fields.items():
        if key in value:
            continue
        if fld.required:
            ctx.fail(keypath, f"a key {key!r}" + (f" ({fld.doc})" if fld.doc else ""),
                     found=f"no {key!r}")
        elif callable(fld.default):
            out[key] = fld.default()
        elif fld.default is not None:  # defaults are written as YAML values: normalize them
            out[key] = fld.check(ctx, fld.default, join_keypath(keypath, key))
        else:
            out[key] = None
    return out


# ---------------------------------------------------------------- leaf checks

def to_number(ctx: Ctx, value, keypath: str, expected: str = "a number") -> float:
    """A finite float from an int, a float or a numeric string such as '1e-3' (YAML 1.1)."""
    if isinstance(value, str) and _NUMBER.match(value.strip()):
        value = float(value.strip().replace("_", ""))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        ctx.fail(keypath, expected, value)
    try:
        value = float(value)
    except OverflowError:
        value = math.inf
    if not math.isfinite(value):
        ctx.fail(keypath, f"{expected} (finite)", value)
    return value


def as_number(v):
    """A finite float from a number or a numeric string, else None (bools are not numbers)."""
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, float)) and math.isfinite(v):
        return float(v)
    if isinstance(v, str):
        try:
            x = float(v)
        except ValueError:
            return None
        return x if math.isfinite(x) else None
    return None


SETTING = "it is a setting, not physics"
SETTING_SECTIONS = ("solve", "outputs", "sweep", "units", "atlas", "design")


def record(ctx: Ctx, keypath: str, fixed: str | None) -> None:
    """Declare the numeric leaf ``keypath`` in ctx.catalog: promotable (fixed None) or why it stays
    a number (a leaf under a settings section always does); a promotion of it is refused here,
    with that reason, at the parameters: block's entry or at the driver's key path."""
    if fixed is None and top_section(keypath) in SETTING_SECTIONS:
        fixed = SETTING
    ctx.catalog[keypath] = fixed
    if fixed is not None and keypath in ctx.promote:
        at = join_keypath("parameters", keypath) if keypath in ctx.declared else keypath
        ctx.fail(at, "a key path of a numeric physics value (e.g. rods.plus.material.youngs_modulus, "
                 "boundary.end.force[1]) or a symbol name", found=f"{keypath!r}: {fixed}")


def promoted(ctx: Ctx, keypath: str, value, fixed: str | None = None):
    """``value`` (a checked number or constant Expr), or the NLP parameter ``keypath`` with
    that nominal value when the scene or a driver promoted this key (scene/parameters.py).
    ``fixed``: why this key stays a number (its declaration; record())."""
    record(ctx, keypath, fixed)
    if keypath not in ctx.promote:
        return value
    if isinstance(value, Expr):
        if not value.is_constant:
            ctx.fail(keypath, "a number (this key is an NLP parameter)", found=repr(value.text))
        value = value.value
    ctx.promoted.add(keypath)
    return parameter(keypath, float(value))


def number(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
           hi_open: bool = False, fixed: str | None = None, what: str = "a number", note: str = "") -> Check:
    """A finite number in an interval, e.g. ``number(0, lo_open=True)`` for a > 0 (an Expr
    parameter if the key is promoted; ``fixed``: why it cannot be one). The expected text is
    ``what`` + the interval + `` (note)``, e.g. 'a number of seconds > 0'."""
    expected = what + _interval(lo, hi, lo_open, hi_open) + (f" ({note})" if note else "")

    def check(ctx, value, keypath):
        x = to_number(ctx, value, keypath, expected)
        if (lo is not None and (x < lo or (lo_open and x == lo))) or \
           (hi is not None and (x > hi or (hi_open and x == hi))):
            ctx.fail(keypath, expected, x)
        return promoted(ctx, keypath, x, fixed)
    return check


def _interval(lo, hi, lo_open, hi_open) -> str:
    if lo is not None and hi is not None:
        return f" in {'(' if lo_open else '['}{_g(lo)}, {_g(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f" {'>' if lo_open else '>='} {_g(lo)}"
    if hi is not None:
        return f" {'<' if hi_open else '<='} {_g(hi)}"
    return ""


def _g(x) -> str:
    """A bound as written: an int in full (1000000, not 1e+06), a float in %g."""
    return str(x) if isinstance(x, int) else f"{x:g}"


POSITIVE = number(0, lo_open=True)
NONNEGATIVE = number(0)


def integer(lo: int | None = None, hi: int | None = None,
            fixed: str = "an integer (a count or a setting) selects the NLP's structure", note: str = "") -> Check:
    expected = "an integer" + _interval(lo, hi, False, False) + (f" ({note})" if note else "")

    def check(ctx, value, keypath):
        record(ctx, keypath, fixed)
        if isinstance(value, str) and _NUMBER.match(value.strip()):
            value = float(value)
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            ctx.fail(keypath, expected, value)
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            ctx.fail(keypath, expected, value)
        return value
    return check


def boolean(ctx: Ctx, value, keypath: str) -> bool:
    if not isinstance(value, bool):
        ctx.fail(keypath, "true or false", value,
                 hint="write true or false without quotes" if isinstance(value, str) else None)
    return value


def string(ctx: Ctx, value, keypath: str) -> str:
    if not isinstance(value, str):
        ctx.fail(keypath, "a string", value)
    return value


def nonblank(expected: str) -> Check:
    """A non-blank string, stripped (a name, a key path, a directory)."""
    def check(ctx, value, keypath):
        if not isinstance(value, str) or not value.strip():
            ctx.fail(keypath, expected, value)
        return value.strip()
    return check


def choice(*options: str) -> Check:
    expected = " | ".join(options)

    def check(ctx, value, keypath):
        if not isinstance(value, str) or value not in options:
            ctx.fail(keypath, expected, value,
                     hint=did_you_mean(value, options) if isinstance(value, str) else None)
        return value
    return check


def expression(symbols: frozenset[str], fixed: str | None = None) -> Check:
    """A number or an expression string in ``symbols``, as an :class:`Expr` (constant: finite);
    ``fixed``: why the key cannot be an NLP parameter (default: it can)."""
    def check(ctx, value, keypath):
        allowed = symbols | frozenset(ctx.params)  # + the scene's named parameters
        names = ", ".join(sorted(allowed))
        expected = f"a number or an expression in {names}" if allowed else "a number"
        if isinstance(value, str) and _NUMBER.match(value.strip()):
            value = float(value.strip().replace("_", ""))
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            ctx.fail(keypath, expected, value)
        try:
            expr = with_params(parse(value, allowed), ctx.params)
        except ExprError as exc:
            ctx.fail(keypath, expected, value, hint=str(exc))
        if expr.is_constant and not math.isfinite(expr.value):
            ctx.fail(keypath, f"{expected} (finite)", value, found=f"{value!r} = {expr.value}")
        return promoted(ctx, keypath, expr, fixed)
    return check


def vector(item: Check, n: int, what: str) -> Check:
    """A list of exactly ``n`` items, each checked by ``item``."""
    def check(ctx, value, keypath):
        if not isinstance(value, list) or len(value) != n:
            ctx.fail(keypath, f"a list of {n} {what}", value)
        return [item(ctx, v, join_keypath(keypath, i)) for i, v in enumerate(value)]
    return check


def string_list(ctx: Ctx, value, keypath: str) -> list[str]:
    if not isinstance(value, list):
        ctx.fail(keypath, "a list of strings", value)
    return [string(ctx, v, join_keypath(keypath, i)) for i, v in enumerate(value)]


def plain(ctx: Ctx, value, keypath: str):
    """Free-form YAML data, rejecting nan/inf anywhere."""
    if isinstance(value, float) and not math.isfinite(value):
        ctx.fail(keypath, "a finite number", value)
    if isinstance(value, Mapping):
        return {k: plain(ctx, v, join_keypath(keypath, k)) for k, v in value.items()}
    if isinstance(value, list):
        return [plain(ctx, v, join_keypath(keypath, i)) for i, v in enumerate(value)]
    return value


# ---------------------------------------------------------------- sampled checks

def sample(expr: Expr, length: float, time: float) -> tuple[np.ndarray, np.ndarray]:
    """``(s0, values)`` of ``expr`` on N_SAMPLES points s0 in [0, length] at time t."""
    s0 = np.linspace(0.0, length, N_SAMPLES)
    return s0, np.broadcast_to(expr.evaluate(s0=s0, t=time), s0.shape)


def check_on_rod(ctx: Ctx, expr: Expr, keypath: str, length: float, *,
                 bound: str | None = None, what: str = "values") -> None:
    """Finite, and ``bound`` ('positive' | 'nonnegative' | None), on s0 in [0, length] at ctx.time."""
    s0, vals = sample(expr, length, ctx.time)
    where = f"for all s0 in [0, {length:g}] at t = {ctx.time:g}"
    bad = ~np.isfinite(vals)
    if bad.any():
        i = int(np.argmax(bad))
        ctx.fail(keypath, f"finite {what} {where}",
                 found=f"{expr.text!r} = {vals[i]} at s0 = {s0[i]:g}")
    if bound is not None:
        ctx.margins[keypath] = float(np.min(vals))
    low = {"positive": vals <= 0, "nonnegative": vals < 0, None: np.zeros(1, bool)}[bound]
    if low.any():
        i = int(np.argmin(vals))
        ctx.fail(keypath, f"{bound} {what} {where}",
                 found=f"{expr.text!r} = {vals[i]:g} at s0 = {s0[i]:g}")
