"""The even-crossing guard: branch points that a determinant sign test alone would miss.

sign det J (J = G_V, or the bordered matrix of arclength.py) changes once per simple eigenvalue
crossing zero, so two crossings inside one step leave it unchanged. The guard follows the signed
smallest singular value

    sigma(lam) = sign(det J) * sigma_min(J)        (linalg.smallest_singular, same LU)

which is continuous and, at a simple crossing, passes through zero linearly (sigma_min ~ |mu|,
and the sign flips with mu). After each step the secant slope of sigma is kept; a step whose end
has the same sign as its start although that secant, extended from the start, predicted a zero
inside it is a *near miss* (a masked pair of crossings, or a zero just beyond the step): the
step is rejected and halved, down to `guard_min` (relative to the span), so that a pair of
crossings farther apart than that is resolved into two detected, located branch points. A step
that reached the predicted zero with its sign unchanged at the floor is accepted. Limits: the
first step of a branch has no slope yet (no guard); two crossings closer than `guard_min`, or
hidden behind a smaller singular value that is not crossing, can still be missed.
"""
from __future__ import annotations

import logging

import numpy as np

from .linalg import Factor, smallest_singular

__all__ = ["signed_sigma", "secant_slope", "near_miss"]
log = logging.getLogger(__name__)


def signed_sigma(factor: Factor) -> float:
    """sign(det A) sigma_min(A) of a factorised square matrix (0 if A is singular)."""
    s = float(smallest_singular(factor, k=2, sweeps=4)[0])
    return float(factor.sign * s) if np.isfinite(s) else 0.0


def secant_slope(sigma0, sigma1, h: float):
    """d sigma / d(step length) over a step of length h > 0 (None without both values)."""
    if sigma0 is None or sigma1 is None or h <= 0:
        return None
    return (sigma1 - sigma0) / h


def near_miss(sigma0, slope0, h: float, sigma1) -> bool:
    """True when sigma kept its sign over a step of length h although the secant slope of the
    previous step, extended from sigma0, reaches zero within it (sigma0 + slope0 h has the other
    sign). False when any value is unknown or zero (a zero is a detected crossing)."""
    if sigma0 is None or slope0 is None or sigma1 is None or sigma0 == 0 or sigma1 == 0:
        return False
    return bool(np.sign(sigma1) == np.sign(sigma0) and np.sign(sigma0 + slope0 * h) != np.sign(sigma0))
