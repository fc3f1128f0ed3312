"""Natural-parameter continuation: lam is fixed per solve, the step lands exactly on milestones.

Predictor: the secant through the last two accepted points; for the first step the tangent
dV/dlam = -G_V^{-1} dg/dlam when the NLP is square and lam is an NLP parameter (else the last
point). Branch points show as a sign change of det G_V between accepted points and are located
on the parameter by Illinois regula falsi on det G_V (locate.py); a step that masks an even
number of crossings is refined by the guard of guard.py. A fold cannot be passed here: the step
shrinks to `min_step` and the failure message points to method arclength.
"""
from __future__ import annotations

import logging

import numpy as np

from .control import Accepted, Cursor, Outcome, corrector_ratio
from .guard import near_miss, secant_slope, signed_sigma
from .linalg import Factor
from .locate import illinois
from .path import warm_guess

__all__ = ["natural_step", "det_test", "locate_natural"]
log = logging.getLogger(__name__)


def det_test(path, x, lam) -> tuple:
    """(sign det G_V, signed smallest singular value of G_V (guard.py)) of the square equality
    system at the scaled point x; (0, 0.0) if G_V is singular to machine precision."""
    try:
        fac = Factor(path.jacobians(x, lam)[0])
    except (RuntimeError, ValueError) as exc:
        log.debug("det G_V failed at %g: %s", lam, exc)
        return 0, 0.0
    return fac.sign, signed_sigma(fac)


def predict(path, cur: Cursor, lam: float, tangent_ok: bool) -> np.ndarray:
    x = cur.raw["x"]
    if cur.prev_x is not None and cur.prev_lam != cur.lam:
        x = x + (lam - cur.lam) / (cur.lam - cur.prev_lam) * (x - cur.prev_x)
    elif tangent_ok:
        GV, Gl = path.jacobians(x, cur.lam)
        dx = -Factor(GV).solve(Gl)
        if np.all(np.isfinite(dx)):
            x = x + (lam - cur.lam) * dx
    return path.clip(x)


def natural_step(path, cur: Cursor, ctl, targets: list, direction: float, detect: bool, tangent_ok: bool) -> Outcome:
    """One accepted step from `cur` towards the next target (cur.target indexes `targets`)."""
    target = targets[cur.target]
    h = cur.h
    while True:
        lam = cur.lam + direction * h
        landed = direction * (lam - target) >= -1e-12 * ctl.span
        if landed:
            lam = target
        x_pred = predict(path, cur, lam, tangent_ok)
        res, prob = path.solve(lam, warm_guess(cur.raw, x_pred))
        change = corrector_ratio(res.raw["x"], x_pred, cur.raw["x"]) if res.raw is not None else np.inf
        if res.success and change <= ctl.max_change:
            test = det_test(path, res.raw["x"], lam) if detect else (None, None)
            taken = abs(lam - cur.lam)
            if not (test[0] == cur.test and taken > ctl.guard_floor()
                    and near_miss(cur.sigma, cur.sigma_slope, taken, test[1])):
                break
            why = "even-crossing guard: the smallest singular value was heading through zero, det G_V kept its sign"
        else:
            why = (f"the corrector moved the solution {change:.2g} times the predicted step > max_change "
                   f"{ctl.max_change:g}"
                   if res.success else f"{res.status}: {res.message}")
        log.info("step %s -> %.6g rejected (%s); halving", cur.lam, lam, why)
        h = 0.5 * abs(lam - cur.lam)
        if h < ctl.min_step:
            return Outcome(cur, failure=(
                f"the step from {path.label} = {cur.lam:.8g} to {lam:.8g} failed even at the minimum step "
                f"{ctl.min_step:.3g} ({why}). Near a fold (the branch turns back) natural continuation "
                "cannot go on: try method arclength. Otherwise try a smaller min_step, a finer mesh "
                "(solve.intervals) or a larger solve.max_iter."))
    new = Cursor(cur.branch, cur.method, lam, res.raw, ctl.adapt(h, res.iterations), cur.lam, cur.raw["x"],
                 target=cur.target + (1 if landed else 0), done=landed and cur.target + 1 == len(targets))
    out = Outcome(new, [Accepted(lam, res, prob, milestone=landed)])
    if detect:
        new.test, new.sigma = test
        new.sigma_slope = secant_slope(cur.sigma, new.sigma, abs(lam - cur.lam))
        if cur.test and new.test and new.test != cur.test:
            lam_bp, lo, summary = locate_natural(path, cur, new, ctl, res.summary)
            ev = {"type": "branch_point", "parameter": lam_bp, "branch": cur.branch, "summary": summary}
            out.events.append(ev)
            out.branch_points.append({"lam": lo[0], "raw": lo[1],
                                      "secant": ((cur.lam, cur.raw["x"]), (lam, res.raw["x"]))})
            log.info("branch point at %s = %.10g (det G_V changed sign)", path.label, lam_bp)
    return out


def locate_natural(path, cur: Cursor, new: Cursor, ctl, summary: dict):
    """Root of det G_V (scaled by its value at `cur`) in lam between two accepted points where its
    sign differs (Illinois regula falsi, locate.py). Returns the located parameter value, the
    solved point (lam, raw) there and its summary."""
    ref = Factor(path.jacobians(cur.raw["x"], cur.lam)[0]).logabsdet
    dx = new.raw["x"] - cur.raw["x"]

    def f(lam):
        x0 = cur.raw["x"] + (lam - cur.lam) / (new.lam - cur.lam) * dx
        res, _ = path.solve(lam, warm_guess(cur.raw, x0), finish=False)
        if not res.success or corrector_ratio(res.raw["x"], x0, cur.raw["x"]) > ctl.max_change:
            return None
        return Factor(path.jacobians(res.raw["x"], lam)[0]).det_relative(ref), (lam, res)

    end = Factor(path.jacobians(new.raw["x"], new.lam)[0]).det_relative(ref)
    _, data = illinois(f, cur.lam, new.lam, float(cur.test), end, ctl.locate_tol * ctl.span)
    if data is None:
        return new.lam, (new.lam, new.raw), summary
    lam, res = data
    res, prob = path.solve(lam, warm_guess(res.raw))  # the summary at the located point
    return lam, (lam, res.raw), res.summary
