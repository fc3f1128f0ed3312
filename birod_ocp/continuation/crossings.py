"""Counting eigenvalue crossings between two accepted points from the stability index (issue 13,
item 4), and locating a crossing on an eigenvalue when the determinant cannot see it.

The index i(lam) (birod_ocp.stability: the number of negative eigenvalues of the second variation
of the energy on the constraint manifold) changes by one each time a simple eigenvalue crosses
zero, so between two accepted points

    n = |i1 - i0|                                                          (X1)

crossings happened at least (exactly, unless a pair went down and up again, which leaves the index
unchanged: the guard of guard.py still watches for that). A branch point or fold of the
equilibrium system G(V, lam) = 0 is exactly such a crossing (the KKT matrix of the energy
formulation has inertia (n - m - i + ..., m + i, 0) and G_V is that matrix transcribed, so sign
det G_V = (-1)^i up to a sign fixed along the path): the determinant test changes sign iff n is
odd. A natural step is therefore subdivided (halved, each sub-point a real solve) while

    n > 1   or   n mod 2 != [sign det G_V changed]                         (X2)

so that every crossing ends up alone in one accepted step, where det G_V changes sign and
locate.py finds it. Two exceptions end the subdivision:
  * a *multiple* eigenvalue (e.g. from a symmetry, two equal bending directions): the n crossing
    eigenvalues are equal at both ends of the step (relative spread <= DEGENERATE_RTOL), so no
    subdivision can separate them; the step is accepted and one event of multiplicity n is located
    on the crossing eigenvalue itself (det G_V keeps its sign at an even multiplicity);
  * the floor `index_min` (relative to the span): crossings closer than that are reported as one
    event of multiplicity n, located on the lowest crossing eigenvalue, with a note.
Pseudo-arclength steps use (X2) with the fold test added: a fold (tau_q changes sign) is a simple
crossing too, so n mod 2 must equal [bordered det changed] + [tau_q changed] (mod 2).
"""
from __future__ import annotations

import numpy as np

__all__ = ["stability_of", "crossing_check", "degenerate", "DEGENERATE_RTOL"]

# Eigenvalues from shift-invert Lanczos (index.py, tol 1e-10) carry a relative error ~1e-10; the
# members of a symmetric multiple eigenvalue agree to that. 1e-6 is four orders above it, and two
# distinct eigenvalues that close cross zero within ~1e-6 |lam| / |d lam / d par| of each other:
# reported as one event of multiplicity 2 they are located as accurately as the event itself.
DEGENERATE_RTOL = 1e-6


def stability_of(res) -> tuple:
    """(index, lowest eigenvalues) of a result with a stability block, else (None, None)."""
    st = getattr(res, "stability", None)
    if not st or st.get("index") is None:
        return None, None
    return int(st["index"]), [float(v) for v in st.get("lowest_eigenvalues") or []]


def crossing_check(i0, i1, flips: int) -> tuple[int | None, bool]:
    """(n, consistent) for the indices i0, i1 at the ends of a step and the number of sign
    changes `flips` of the determinant tests over it (natural: det G_V; arclength: bordered det
    plus tau_q): consistent when n <= 1 and n = flips mod 2 (X2). (None, True) without indices."""
    if i0 is None or i1 is None:
        return None, True
    n = abs(int(i1) - int(i0))
    return n, n <= 1 and n % 2 == flips % 2


def degenerate(i0, vals0, i1, vals1) -> bool:
    """True when the n = |i1 - i0| >= 2 eigenvalues crossing between the two points (those of
    order lo .. hi - 1 in the sorted lists, lo = min(i0, i1)) coincide at both ends to
    DEGENERATE_RTOL: a multiple eigenvalue that subdivision cannot separate."""
    lo, hi = sorted((int(i0), int(i1)))
    if hi - lo < 2:
        return False
    for vals in (vals0, vals1):
        if vals is None or len(vals) < hi:
            return False
        group = np.asarray(vals[lo:hi], float)
        if np.ptp(group) > DEGENERATE_RTOL * max(np.abs(group).max(), 1e-300):
            return False
    return True


def crossing_eigenvalue(i0, i1) -> int:
    """Position (0-based, sorted ascending) of the eigenvalue that changes sign between indices
    i0 and i1: the lowest of the crossing group, positive at the smaller index, negative at the
    larger one."""
    return min(int(i0), int(i1))
