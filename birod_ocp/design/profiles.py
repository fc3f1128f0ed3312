"""Designed functions of arc length: a piecewise-constant profile on K equal segments of the
rod's own s0 in [0, L0]. In the design NLP it is one *local* parameter d_<key> (colloc/bvp.py:
piecewise constant in sigma, taking the value of segment parameter d_<key>_k on segment k), so
each interval's equations depend on one segment value -- not on all K (K = 64: the design NLP's
build and IPOPT iterations got ~30x cheaper). Exact for the minus rod's keys and, under
proportional gluing (s0+ = (L0+/L0-) s0), for the plus rod's; otherwise, and in designed.yaml
(which must solve without the design), the profile is written as an expression of the K
named parameters

    q(s0) = c_0 + sum_{k=1}^{K-1} (c_k - c_(k-1)) step(s0 - s_k - delta),   s_k = k L0 / K,

with step(x) = 1 for x > 0 (birod_ocp.expr). delta = 1e-9 L0 puts a segment boundary, which is a
mesh point (the mesh is made a multiple of K intervals), on the left segment's side, where a Radau
collocation point at the interval's right end belongs; Gauss-Legendre points are interior, at
least h tau_1 >> delta from it. The profile is exact on the mesh for the minus rod, and for the
plus rod with proportional gluing (its s0 is then L0+/L0- times the minus rod's).
"""
from __future__ import annotations

import copy
import math

from ..scene.attachment import ATTACHMENT
from ..scene.sections import SOLVE

__all__ = ["profile_expression", "rewrite_document", "local_symbol"]
DELTA = 1e-9


def linear_expression(names, length: float) -> str:
    """The continuous piecewise-linear profile through node values c_0..c_K at s0 = k L0/K:
    c_0 + m_0 x + sum_k (m_k - m_k-1) max(x - k, 0), x = K s0 / L0, m_k = c_k+1 - c_k."""
    K = len(names) - 1
    x = f"({K}*s0/{length!r})"
    m = [f"({names[k + 1]} - {names[k]})" for k in range(K)]
    parts = [names[0], f"{m[0]}*{x}"]
    for k in range(1, K):
        parts.append(f"({m[k]} - {m[k - 1]})*max({x} - {k}, 0)")
    return " + ".join(parts)


def profile_expression(names, length: float) -> str:
    K = len(names)
    parts = [names[0]]
    for k in range(1, K):
        s_k = k * length / K + DELTA * length
        parts.append(f"({names[k]} - {names[k - 1]})*step(s0 - {s_k!r})")
    return " + ".join(parts)


def _rod_length(doc, key: str) -> float:
    rod = "minus" if ".minus." in f".{key}." or key.endswith(".minus") else "plus"
    return float(doc["rods"][rod]["length"])


def _set(doc, key: str, value):
    node = doc
    *path, last = key.split(".")
    for p in path:
        if not isinstance(node.get(p), dict):
            node[p] = {}
        node = node[p]
    node[last] = value


def local_symbol(key: str) -> str:
    """The local (piecewise-constant) parameter of a profile at `key` in the design NLP."""
    return "d_" + key.replace(".", "_")


def _proportional(doc) -> bool:
    """Whether the raw document glues proportionally (its gluing, else the schema's default)."""
    g = (doc.get("attachment") or {}).get("gluing")
    return (ATTACHMENT.fields["gluing"].default if g is None else g) == "proportional"


def rewrite_document(doc: dict, variables, local: bool = False) -> tuple[dict, dict]:
    """(document, local): a copy of the raw scene document with every profile variable written
    in, its segment values as parameters: symbols (at their first start), the mesh a multiple of
    the segment counts. local=True: a profile is the local parameter d_<key> where that is exact
    (see the module doc); `local` maps it to its segment parameters (for Problem(local=...))."""
    doc = copy.deepcopy(doc)
    lcm, locals_ = 1, {}
    for v in variables:
        if not v.segments:
            continue
        params = doc.setdefault("parameters", {}) or {}
        doc["parameters"] = params
        for name, start in zip(v.names, v.starts[0]):
            params[name] = float(start)
        exact_local = ".minus." in f".{v.key}." or v.key.endswith(".minus") or _proportional(doc)
        if local and exact_local and v.profile == "linear":
            # on segment k: c_k + (c_k+1 - c_k) (K s0/L0 - k), with three local parameters
            base, K = local_symbol(v.key), v.segments
            left, right, start = f"{base}_L", f"{base}_R", f"{base}_A"
            params.update({left: float(v.starts[0][0]), right: float(v.starts[0][1]), start: 0.0})
            marks = [f"{base}_a{k}" for k in range(K)]
            params.update({mk: float(k) for k, mk in enumerate(marks)})
            locals_.update({left: tuple(v.names[:K]), right: tuple(v.names[1:]), start: tuple(marks)})
            expr = f"{left} + ({right} - {left})*({K}*s0/{_rod_length(doc, v.key)!r} - {start})"
        elif local and exact_local:
            sym = local_symbol(v.key)
            params[sym] = float(v.starts[0][0])
            locals_[sym] = tuple(v.names)
            expr = sym
        elif v.profile == "linear":
            expr = linear_expression(v.names, _rod_length(doc, v.key))
        else:
            expr = profile_expression(v.names, _rod_length(doc, v.key))
        if v.key.startswith("growth."):
            rod = v.key.split(".")[1]
            doc.setdefault("growth", {})
            doc["growth"][rod] = {"stretch": expr}
        else:
            _set(doc, v.key, expr)
        lcm = lcm * v.segments // math.gcd(lcm, v.segments)
    if lcm > 1:
        solve = doc.setdefault("solve", {})
        solve.pop("mesh", None)
        n = int(solve.get("intervals", SOLVE.fields["intervals"].default))  # absent: the schema's default
        solve["intervals"] = lcm * max(1, -(-n // lcm))
    return doc, locals_
