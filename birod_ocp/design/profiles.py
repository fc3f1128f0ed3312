"""Designed functions of arc length: a piecewise-constant profile on K equal segments of the
rod's own s0 in [0, L0], written into the scene as an expression of K named parameters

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

__all__ = ["profile_expression", "rewrite_document"]
DELTA = 1e-9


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


def rewrite_document(doc: dict, variables) -> dict:
    """A copy of the raw scene document with every profile variable written as its expression, its
    segment values as parameters: symbols (at their first start) and the mesh a multiple of the
    segment counts."""
    doc = copy.deepcopy(doc)
    lcm = 1
    for v in variables:
        if not v.segments:
            continue
        params = doc.setdefault("parameters", {}) or {}
        doc["parameters"] = params
        for name, start in zip(v.names, v.starts[0]):
            params[name] = float(start)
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
        n = int(solve.get("intervals", 40))
        solve["intervals"] = lcm * max(1, -(-n // lcm))
    return doc
