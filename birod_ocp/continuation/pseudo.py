"""Pseudo-arclength steps (the system of arclength.py): pass folds, detect and locate events,
land on milestones, leave a branch point along its null vector.

Events between two accepted points z0 -> z1 (tangents tau0, tau1):
    fold          sign(tau_q) changes (d lam / ds = 0)
    branch point  the bordered determinant's sign changes (sign det G_V sign tau_q)
Both are located on the arclength ds' in (0, ds) from z0 along tau0 (Illinois regula falsi on
tau_q, or on the bordered determinant, locate.py) to `locate_tol` (units: the parameter span);
at a fold lam(s) is stationary, so the located parameter value is accurate to O(locate_tol^2).
With the stability index at every point, a step whose index changed by more than one, or by a
parity the two sign tests disagree with, is halved until each crossing (fold or branch point) is
alone (crossings.py). A step that masks an even number of branch points (the bordered determinant
kept its sign while its signed smallest singular value was heading through zero) is halved by the
guard of guard.py.
Milestones crossed by a step are landed on exactly by a natural solve at that value, predicted by
interpolation between z0 and z1. A step that leaves [from, to] lands on that end and ends the branch.
"""
from __future__ import annotations

import logging

import numpy as np

from .control import Accepted, Cursor, Outcome, corrector_ratio
from .crossings import crossing_check, crossing_eigenvalue, degenerate, stability_of
from .guard import near_miss, secant_slope, signed_sigma
from .locate import illinois
from ..result import warm_guess
from ..words import plural

__all__ = ["initial_tangent", "arclength_step", "switch_branch", "ArclengthStepper", "STEPPER"]
log = logging.getLogger(__name__)


def initial_tangent(sys, x, lam: float, direction: float):
    """(unit tangent, sign of the bordered determinant, its signed smallest singular value)."""
    border = np.zeros(sys.nv + 1)
    border[-1] = direction
    tau, test, fac = sys.tangent(x, lam, border, factor=True)
    return tau, test, signed_sigma(fac)


def _sign(v) -> int:
    return int(np.sign(v))


def arclength_step(sys, cur: Cursor, ctl, ends: tuple, targets: list, detect: bool) -> Outcome:
    """One accepted arclength step from `cur` (ctl in arclength units, see StepControl.scaled)."""
    z0 = sys.z(cur.raw["x"], cur.lam)
    ds = cur.h
    while True:
        res, lam = sys.solve(z0, cur.tau, ds, cur.raw)
        why, tau1, test1, sigma1 = None, None, 0, None
        if res.success:
            tau1, test1, fac1 = sys.tangent(res.raw["x"], lam, cur.tau, factor=True)
            change = corrector_ratio(sys.z(res.raw["x"], lam), z0 + ds * cur.tau, z0, sys.norm)
            cos = sys.inner(tau1, cur.tau) if tau1 is not None else -1.0
            if change > ctl.max_change:
                why = f"the corrector moved the point {change:.2g} times the step > max_change {ctl.max_change:g}"
            elif cos < ctl.min_cos:
                why = f"the tangent turned too much (cos {cos:.3f} < {ctl.min_cos:g})"
            elif detect:
                sigma1 = signed_sigma(fac1)
                stab = stability_of(res)
                flips = (int(_sign(tau1[-1]) * _sign(cur.tau[-1]) < 0)
                         + int(bool(cur.test and test1 and test1 != cur.test)))
                n, consistent = crossing_check(cur.index, stab[0], flips)
                if not consistent and ds > ctl.index_floor() and not degenerate(cur.index, cur.eigs, *stab):
                    why = (f"the stability index changed {cur.index} -> {stab[0]} ({plural(n, 'crossing')}) against "
                           f"{plural(flips, 'sign change')} of tau_q and the bordered det: subdividing until each "
                           "crossing is alone")
                elif test1 == cur.test and ds > ctl.guard_floor() and near_miss(cur.sigma, cur.sigma_slope, ds, sigma1):
                    why = "even-crossing guard: the smallest singular value was heading through zero, det kept its sign"
        else:
            why = f"{res.status}: {res.message}"
        if why is None:
            break
        log.info("arclength step ds=%.3g from %s = %.6g rejected (%s); halving", ds, sys.path.label, cur.lam, why)
        ds *= 0.5
        if ds < ctl.min_step:
            return Outcome(cur, failure=(
                f"the arclength step from {sys.path.label} = {cur.lam:.8g} failed even at the minimum step "
                f"{ctl.min_step * sys.scale:.3g} ({why}). Try a smaller min_step, a finer mesh "
                "(solve.intervals) or a larger solve.max_iter."))
    stab = stability_of(res) if detect else (None, None)
    new = Cursor(cur.branch, "arclength", lam, res.raw, ctl.adapt(ds, res.iterations), cur.lam, cur.raw["x"],
                 tau1, test1, sigma=sigma1, sigma_slope=secant_slope(cur.sigma, sigma1, ds), index=stab[0],
                 eigs=stab[1])
    out = Outcome(new, [Accepted(lam, res, sys.path.problem)])
    n, _ = crossing_check(cur.index, stab[0], 0)
    fold = _sign(tau1[-1]) * _sign(cur.tau[-1]) < 0
    bp = bool(detect and cur.test and test1 and test1 != cur.test)
    if n is not None and (n >= 2 or (n == 1 and not fold and not bp)):
        # crossings the sign tests cannot separate (a multiple eigenvalue, or closer than the
        # floor): one event of multiplicity n, located on the crossing eigenvalue (crossings.py)
        lam_e, _, summ = locate(sys, cur, ds, "eigenvalue", ctl, pos=crossing_eigenvalue(cur.index, stab[0]),
                                ends=(cur.eigs, stab[1]))
        out.events.append({"type": "branch_point", "parameter": lam_e, "branch": cur.branch, "summary": summ,
                           "multiplicity": n, "located_by": "eigenvalue"})
        log.info("branch point of multiplicity %d at %s = %.10g (index %s -> %s)", n, sys.path.label, lam_e,
                 cur.index, stab[0])
        fold = bp = False
    if fold:
        lam_f, _, summ = locate(sys, cur, ds, "fold", ctl)
        out.events.append({"type": "fold", "parameter": lam_f, "branch": cur.branch, "summary": summ})
        log.info("fold at %s = %.10g", sys.path.label, lam_f)
    if bp:
        lam_b, lo, summ = locate(sys, cur, ds, "branch_point", ctl)
        out.events.append({"type": "branch_point", "parameter": lam_b, "branch": cur.branch, "summary": summ,
                           **({"multiplicity": 1} if n is not None else {})})
        out.branch_points.append({"lam": lo[0], "raw": lo[1], "tau_old": lo[2]})
        log.info("branch point at %s = %.10g", sys.path.label, lam_b)
    _milestones(sys, cur, out, ctl, ends, targets)
    return out


def locate(sys, cur: Cursor, ds_hi: float, kind: str, ctl, pos: int = 0, ends=None):
    """Root of the fold test tau_q, of the bordered determinant (border: cur.tau, the same for
    every point) or (kind 'eigenvalue') of the eigenvalue of order `pos` (ends: the spectra at
    both ends) over ds' in (0, ds_hi) from `cur` along cur.tau. Returns the parameter value at
    the located point, that point (lam, raw, tau) and its summary."""
    z0 = sys.z(cur.raw["x"], cur.lam)
    tau0, _, fac0 = sys.tangent(cur.raw["x"], cur.lam, cur.tau, factor=True)
    ref = fac0.logabsdet
    prob = sys.path.problem

    def value(tau, fac, res):
        if kind == "fold":
            return float(tau[-1])
        if kind == "eigenvalue":
            _, vals = stability_of(res if res.stability else prob.assess_stability(res))
            return vals[pos] if vals is not None and len(vals) > pos else None
        return fac.det_relative(ref)

    def f(m):
        res, lam = sys.solve(z0, cur.tau, m, cur.raw, finish=False)
        ok = res.success and corrector_ratio(sys.z(res.raw["x"], lam), z0 + m * cur.tau, z0, sys.norm) <= ctl.max_change
        if not ok:
            return None
        tau, _, fac = sys.tangent(res.raw["x"], lam, cur.tau, factor=True)
        v = value(tau, fac, res) if tau is not None else None
        return (v, (lam, res, tau)) if v is not None else None

    end = f(ds_hi)
    if end is None:
        return cur.lam, (cur.lam, cur.raw, cur.tau), {}
    start = ends[0][pos] if kind == "eigenvalue" else value(tau0, fac0, None)
    _, data = illinois(f, 0.0, ds_hi, start, end[0], ctl.locate_tol)
    lam, res, tau = data if data is not None else end[1]
    res = sys.path.problem.finish(res)
    return lam, (lam, res.raw, tau), res.summary


def _milestones(sys, cur: Cursor, out: Outcome, ctl, ends: tuple, targets: list):
    """Land exactly on every milestone the step crossed; end the branch when it left [from, to]."""
    new = out.cursor
    l0, l1 = cur.lam, new.lam
    lo, hi = ends
    leaving = not lo <= l1 <= hi
    vals = sorted({m for m in list(targets) + [lo, hi] if (m - l0) * (m - l1) < 0 or m == l1},
                  key=lambda m: abs(m - l0))
    landed = []
    for m in vals:
        if m == l1:
            out.accepted[0].milestone = True
            continue
        f = (m - l0) / (l1 - l0)
        x0 = cur.raw["x"] + f * (new.raw["x"] - cur.raw["x"])
        res, prob = sys.path.solve(m, warm_guess(cur.raw, x0))
        step = np.max(np.abs(new.raw["x"] - cur.raw["x"]))
        if res.success and np.max(np.abs(res.raw["x"] - x0)) <= ctl.max_change * step:  # same branch
            landed.append(Accepted(m, res, prob, milestone=True))
        else:
            log.warning("could not land on milestone %s = %g (%s); continuing", sys.path.label, m, res.status)
        if m in (lo, hi) and leaving:
            break
    if leaving:
        new.done = True
        out.accepted = landed  # the point beyond the range is not recorded, nor events beyond it
        out.events = [e for e in out.events if lo <= e["parameter"] <= hi]
        out.branch_points = [b for b in out.branch_points if lo <= b["lam"] <= hi]
    else:
        out.accepted = landed + out.accepted
    if not out.accepted:  # left the range without a landing: keep the events on nothing
        new.done = True


def switch_branch(sys, start, ctl, ends: tuple):
    """First point of a new branch at a branch point: arclength ds from the point along
    sign * (phi, 0), phi the null vector of G_V made orthogonal to the old tangent."""
    x, lam0 = start.raw["x"], start.lam
    d = start.sign * sys.null_direction(x, lam0, start.tau_old)
    z0 = sys.z(x, lam0)
    ds = ctl.switch_rms * sys.norm(d) / np.sqrt(np.mean(d[:-1] ** 2))  # the unknowns move by switch_rms (RMS)
    for _ in range(8):
        res, lam = sys.solve(z0, d, ds, start.raw)
        if res.success and corrector_ratio(sys.z(res.raw["x"], lam), z0 + ds * d, z0, sys.norm) <= ctl.max_change:
            tau, test, fac = sys.tangent(res.raw["x"], lam, d, factor=True)
            if tau is not None:
                break
        ds *= 0.5
    else:
        log.warning("branch switching at %s = %g (sign %+d) failed", sys.path.label, lam0, start.sign)
        return None
    idx, eigs = stability_of(res)
    cur = Cursor(start.branch, "arclength", lam, res.raw, ds, lam0, x, tau, test, sigma=signed_sigma(fac),
                 index=idx, eigs=eigs)
    cur.done = not ends[0] <= lam <= ends[1]
    return Outcome(cur, [] if cur.done else [Accepted(lam, res, sys.path.problem)])


class ArclengthStepper:
    """Pseudo-arclength continuation (this module): passes folds; needs lam to be an NLP parameter
    of one built NLP and the square equilibrium system. The Stepper of continuation/stepper.py."""

    name = "arclength"
    needs_parameter = True
    needs_square = True

    def begin(self, walk, res) -> Cursor:
        sys, x = walk.system, res.raw["x"]
        sys.balance(x, walk.start)  # the arclength weights from the first tangent (arclength.py)
        tau, test, sigma = initial_tangent(sys, x, walk.start, walk.direction)
        return Cursor(0, self.name, walk.start, res.raw, walk.arc_control.first, tau=tau, test=test,
                      sigma=sigma if walk.detect else None)

    def step(self, walk, cur: Cursor) -> Outcome:
        return arclength_step(walk.system, cur, walk.arc_control, walk.ends, list(walk.targets), walk.detect)


STEPPER = ArclengthStepper()
