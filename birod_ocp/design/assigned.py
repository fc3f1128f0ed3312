"""The NLP route's answer as the model's (issue 24): a fit with unknown positions evaluates each
point on the collocation polynomial of the interval it was assigned at build time (design/dataterm.py),
so its chi^2 is the model's only where every point ends in (or on the edge of) that interval.

* `reassign`: after a solve, each point outside its interval (by more than EDGE of its length) is
  re-assigned to the interval that holds it, and the NLP re-built and re-solved warm
  (design/fitting.py, at most MAX_PASSES passes), pinned to it (its window the interval itself):
  a point just past a node is often carried back across it by the other polynomial (both
  polynomials carry it past the node where the curve has a kink, at a growth segment's end), and
  pinned it settles on the node, where the two agree (on the 200-point rigid benchmark, 4 of the
  91 re-assigned points came back; windowed, they took a second pass). A pinned point on an edge
  towards an interval it has not had is moved there.
* `curve_chi2`: chi^2 with every point on the polynomial of the interval that holds it (the
  curve's, design/dataterm.lagrange_weights): a fit whose chi^2 does not reproduce on the curve
  to CURVE_CHI2 is not a success.
* `gauss_newton_se`: the Gauss-Newton step from the optimum, |step| / SE (reduced_fit.py's
  step_se, the same measure): the optimum is reached when it is <= STEP_SE. At an active row (two
  points held at one position by sigma_{i+1} >= sigma_i) the step is the one the row allows: that
  of the least-squares problem with the active rows as equalities (a row whose multiplier says
  chi^2 falls into its feasible side is released: the step then leaves it).
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.linalg import null_space

from .dataterm import EXTEND, Assignment, intervals_of, lagrange_weights, rotation, weights
from .uncertainty import IDENTIFIABLE

__all__ = ["reassign", "curve_chi2", "gauss_newton_se", "EDGE", "CURVE_CHI2", "STEP_SE", "MAX_PASSES"]
EDGE = 1e-6        # a position within EDGE h of its interval's edge is on it: the polynomial's value there is the
                   # neighbour's to ~EDGE h |jump of dc/dsigma| ~1e-12 of the length, far below any point's sigma
MAX_PASSES = 8     # NLP solves with unknown positions: the first, then re-assignments (a pinned point moves by one
                   # interval per pass; the rigid benchmark settles after one re-assignment)
CURVE_CHI2 = 1e-6  # |chi^2 on the curve - the NLP's| / max(chi^2, 1): with every point in its interval or on its
                   # edge the two differ by the states' continuity (the equilibrium's residual, ~1e-12) and the
                   # EDGE slack; a point on an extrapolated polynomial shifted chi^2 by 0.5 % (the rigid benchmark)
# the optimum (both routes): the Gauss-Newton step below 1e-3 standard errors in every identifiable direction
# (its effect on chi^2 ~1e-6: far below the estimate's own error, 1 SE)
STEP_SE = 1e-3


def _position_slices(dn):
    """(data term, slice of x) of each unknown-position term's positions."""
    off = dn.tr.nv + dn.nq + dn.ne
    for d in dn.data:
        if d.unknown:
            yield d, slice(off, off + d.data.m)
        off += d.extra.numel()


def reassign(dn, x: np.ndarray, tried: dict) -> tuple[dict, int]:
    """({data term key path: Assignment} for a re-build, points moved) at the NLP point x of `dn`;
    tried: {key path: (m, N) bool} the intervals each point has had, updated here. ({}, 0): settled."""
    mesh = dn.tr.mesh
    N = len(mesh) - 1
    out, moved = {}, 0
    for d, sl in _position_slices(dn):
        key = d.label.split(":")[0]
        sig, iv, window = x[sl], d.intervals, d.window
        had = tried.setdefault(key, np.zeros((d.data.m, N), bool))
        rows = np.arange(d.data.m)
        had[rows, iv] = True
        h = np.diff(mesh)[iv]
        lo, hi = mesh[iv] - EDGE * h, mesh[iv + 1] + EDGE * h
        target = np.where((sig < lo) | (sig > hi), intervals_of(mesh, sig), iv)
        pinned = window == 0
        at_lo = pinned & (sig <= mesh[iv] + EDGE * h) & (iv > 0)
        at_hi = pinned & (sig >= mesh[iv + 1] - EDGE * h) & (iv < N - 1)
        target = np.where(at_lo & ~had[rows, np.maximum(iv - 1, 0)], iv - 1, target)
        target = np.where(at_hi & ~had[rows, np.minimum(iv + 1, N - 1)], iv + 1, target)
        change = target != iv
        moved += int(change.sum())
        new_window = np.where(pinned | change, 0.0, EXTEND)
        out[key] = Assignment(0.5 * (mesh[target] + mesh[target + 1]), new_window)
    return (out, moved) if moved else ({}, 0)


def curve_chi2(dn, x: np.ndarray) -> tuple[float, float]:
    """(chi^2 of the NLP at x, chi^2 with every unknown position on the interval holding it): the
    weighted residuals' sums of squares (the covariance's r)."""
    nlp = curve = 0.0
    a0 = dn.tr.nv + dn.nq + dn.ne
    off = a0
    for d in dn.data:
        fn = ca.Function("term", [dn.nlp["x"]], [d.residual] + ([d.nodes] if d.unknown else []))
        out = fn(x)
        r = np.array(out[0]).ravel()
        nlp += float(r @ r)
        if not d.unknown:
            curve += float(r @ r)
        else:
            m, k = d.data.m, len(d.comps)
            sig, params = x[off:off + m], x[off + m:off + d.extra.numel()]
            C = np.array(out[1]) @ lagrange_weights(dn.sampler, sig).toarray()       # (k, m)
            pts = d.data.values.T
            if d.rigid:
                pts = np.array(ca.DM(rotation(ca.DM(params), k))) @ pts + params[-k:, None]
            w = weights(d.data)[0]
            curve += float((((C - pts) / w) ** 2).sum())
        off += d.extra.numel()
    return nlp, curve


def gauss_newton_se(r: np.ndarray, J: np.ndarray, s2: float, free: np.ndarray, rows=None, equal=None) -> tuple:
    """(max |step_j| / se_j, held (k,) bool: the rows kept active) of the Gauss-Newton step over the
    columns `free` (n, p) (the unknowns off their bounds), solved in the columns' own scale over the identifiable
    directions; se from s2 (J^T J)^-1 there. rows (k, p): the active rows' reduced Jacobian, each
    oriented so that its feasible side is rows @ d >= 0 (equal (k,) bool: an equality, either
    side); the step is then that of the equality-constrained problem (its null space), se that
    of the constrained fit. A row whose multiplier has the wrong sign (chi^2 falls into its
    feasible side) is not active: it is released (the step taken without it; held False)."""
    norms = np.linalg.norm(J[:, free], axis=0)
    seen = norms > 0
    if not seen.any():
        return 0.0, np.ones(0 if rows is None else len(rows), bool)
    Jd = J[:, free][:, seen] / norms[seen]
    A = np.zeros((0, Jd.shape[1])) if rows is None else np.asarray(rows, float)[:, free][:, seen] / norms[seen]
    eq = np.zeros(len(A), bool) if equal is None else np.asarray(equal, bool)
    on = np.ones(len(A), bool)
    while True:
        N = null_space(A[on]) if on.any() else np.eye(Jd.shape[1])
        if N.shape[1] == 0:
            return 0.0, on
        U, S, Vt = np.linalg.svd(Jd @ N, full_matrices=False)
        keep = S > IDENTIFIABLE * S[0] if S.size and S[0] > 0 else np.zeros(S.size, bool)
        W = N @ Vt[keep].T                                   # the identifiable feasible directions
        step = -W @ ((U[:, keep].T @ r) / S[keep])
        if not on.any():
            break
        grad = Jd.T @ (r + Jd @ step)                        # = A_on^T mu at the constrained step
        mu = np.linalg.lstsq(A[on].T, grad, rcond=None)[0]
        wrong = np.where(eq[on], 0.0, np.minimum(mu, 0.0))
        if not (wrong < -1e-12 * max(np.abs(grad).max(), np.abs(Jd.T @ r).max(), 1e-300)).any():
            break
        on[np.flatnonzero(on)[np.argmin(wrong)]] = False
    se = np.sqrt(s2 * ((W / S[keep]) ** 2).sum(1))
    return float(np.max(np.abs(step) / np.maximum(se, 1e-300), initial=0.0)), on
