"""Locating an event between two accepted points: the root of a continuous test function along
the step (fold: tau_q = d lam/ds; branch point: the determinant), by the Illinois variant of
regula falsi, which keeps a sign-changing bracket like bisection but converges superlinearly
(about 6 solves to 1e-7 of the span instead of about 22 for bisection).
"""
from __future__ import annotations

import logging

__all__ = ["illinois"]
log = logging.getLogger(__name__)


def illinois(f, a: float, b: float, fa: float, fb: float, tol: float, max_eval: int = 40):
    """Root of f on [a, b] (fa fb < 0) to |bracket| <= tol, or |step| <= tol / 10. f(s) returns
    (value, data) or None when it cannot be evaluated (the search stops). Returns (s, data) of
    the last evaluated point nearest the root (data None if f was never evaluated)."""
    best = (0.5 * (a + b), None)
    side = 0
    for _ in range(max_eval):
        if abs(b - a) <= tol:
            break
        c = (a * fb - b * fa) / (fb - fa)
        lo, hi = min(a, b), max(a, b)
        if not lo + 0.01 * (hi - lo) <= c <= hi - 0.01 * (hi - lo):  # too close to an end: bisect
            c = 0.5 * (a + b)
        out = f(c)
        if out is None:
            log.warning("event location stopped at %.10g (the solve failed); bracket %.3g", c, abs(b - a))
            break
        fc, data = out
        step = min(abs(c - a), abs(c - b))
        best = (c, data)
        if fc == 0 or step <= 0.1 * tol:
            break
        if fc * fb < 0:  # root between c and b: c replaces a
            a, fa, b, fb = b, fb, c, fc
            side = 0
        else:            # root between a and c: c replaces b, halve fa if a is kept twice (Illinois)
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
    return best
