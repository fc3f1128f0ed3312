"""Natural-parameter continuation: lam is fixed per solve, the step lands exactly on milestones.

Predictor: the secant through the last two accepted points; for the first step the tangent
dV/dlam = -G_V^{-1} dg/dlam when the NLP is square and lam is an NLP parameter (else the last
point). Branch points show as a sign change of det G_V between accepted points and are located
on the parameter by Illinois regula falsi on det G_V (locate.py). With the stability index at
every point (solve.stability on), a step whose index changed by more than one, or by a parity
det G_V disagrees with, is subdivided until each crossing is alone in a step (crossings.py); a
multiple eigenvalue is one event of that multiplicity, located on the eigenvalue. A step that
masks an even number of crossings the index cannot see is refined by the guard of guard.py. A
fold cannot be passed here: the step shrinks to `min_step` and the failure message points to
method arclength.
"""
from __future__ import annotations

import logging

import numpy as np

from .control import Accepted, Cursor, Outcome, corrector_ratio
from .crossings import crossing_check, crossing_eigenvalue, degenerate, stability_of
from .guard import near_miss, secant_slope, signed_sigma
from .linalg import Factor
from .locate import illinois
from ..result import warm_guess
from ..words import plural

__all__ = ["natural_step", "det_test", "locate_natural", "NaturalStepper", "STEPPER"]
log = logging.getLogger(__name__)


def det_test(path, x, lam) -> tuple:
    """(sign det G_V, signed smallest singular value of G_V (guard.py)) of the square equality
    system at the scaled point x, from Newton's LU of x when its solve kept it (path.factor);
    (0, 0.0) if G_V is singular to machine precision."""
    try:
        # Newton's LU at its converged point when the solve kept it (paths without a Newton
        # system, e.g. the tests' synthetic ones, have no `factor`: a new LU of their G_V)
        fac = path.factor(x, lam) if hasattr(path, "factor") else Factor(path.jacobians(x, lam)[0])
    except (RuntimeError, ValueError) as exc:
        log.debug("det G_V failed at %g: %s", lam, exc)
        return 0, 0.0
    return fac.sign, signed_sigma(fac)


def predict(path, cur: Cursor, lam: float, tangent_ok: bool, secant: bool = True) -> np.ndarray:
    """Secant through the last two accepted points (if `secant`), else the tangent
    dV/dlam = -G_V^{-1} dg/dlam (if `tangent_ok`), else the last point."""
    x = cur.raw["x"]
    if secant and cur.prev_x is not None and cur.prev_lam != cur.lam:
        x = x + (lam - cur.lam) / (cur.lam - cur.prev_lam) * (x - cur.prev_x)
    elif tangent_ok:
        GV, Gl = path.jacobians(x, cur.lam)
        try:
            dx = -Factor(GV).solve(Gl)
        except (RuntimeError, ValueError):  # G_V singular (e.g. at a fold): no tangent
            dx = np.full(np.shape(x), np.nan)
        if np.all(np.isfinite(dx)):
            x = x + (lam - cur.lam) * dx
    return path.clip(x)


def natural_step(path, cur: Cursor, ctl, targets: list, direction: float, detect: bool, tangent_ok: bool) -> Outcome:
    """One accepted step from `cur` towards the next target (cur.target indexes `targets`)."""
    target = targets[cur.target]
    h = cur.h
    secant, statuses = True, []
    while True:
        lam = cur.lam + direction * h
        landed = direction * (lam - target) >= -1e-12 * ctl.span
        if landed:
            lam = target
        x_pred = predict(path, cur, lam, tangent_ok, secant)
        res, prob = path.solve(lam, warm_guess(cur.raw, x_pred))
        statuses.append(res.status)
        if res.raw is None:
            change = np.inf
        elif not np.isfinite(ctl.max_change):  # no corrector test (max_change inf: the homotopy's walk)
            change = 0.0
        elif x_pred is cur.raw["x"] or np.array_equal(x_pred, cur.raw["x"]):  # no prediction: the move
            # accepted when it moved at most 1/max_change times the last step's rate over this step
            change = ctl.max_change ** 2 * move_ratio(res.raw["x"], cur, lam)
        else:
            change = corrector_ratio(res.raw["x"], x_pred, cur.raw["x"])
        if res.success and change <= ctl.max_change:
            test = det_test(path, res.raw["x"], lam) if detect else (None, None)
            taken = abs(lam - cur.lam)
            stab = stability_of(res) if detect else (None, None)
            flips = int(bool(cur.test and test[0] and test[0] != cur.test))
            n, consistent = crossing_check(cur.index, stab[0], flips)
            if not consistent and taken > ctl.index_floor() and not degenerate(cur.index, cur.eigs, *stab):
                why = (f"the stability index changed {cur.index} -> {stab[0]} ({plural(n, 'crossing')}) and det G_V "
                       f"{'changed' if flips else 'kept'} its sign: subdividing until each crossing is alone")
            elif not (test[0] == cur.test and taken > ctl.guard_floor()
                      and near_miss(cur.sigma, cur.sigma_slope, taken, test[1])):
                break
            else:
                why = "even-crossing guard: the smallest singular value was heading through zero, det G_V kept its sign"
        else:
            why = (f"the corrector moved the solution {change:.2g} times the predicted step > max_change "
                   f"{ctl.max_change:g}"
                   if res.success else f"{res.status}: {res.message}")
        log.info("step %s -> %.6g rejected (%s); halving", cur.lam, lam, why)
        h = 0.5 * abs(lam - cur.lam)
        secant = False  # the secant over the last (large) step failed: its slope error does not
        # shrink with h (|x' H - dx| / |dx|, H the last step), so retry with the tangent / no predictor
        if h < ctl.min_step:
            return Outcome(cur, failure=step_failure(path, cur, lam, ctl, why, statuses, detect, tangent_ok))
    new = Cursor(cur.branch, cur.method, lam, res.raw, ctl.adapt(h, res.iterations), cur.lam, cur.raw["x"],
                 target=cur.target + (1 if landed else 0), done=landed and cur.target + 1 == len(targets))
    out = Outcome(new, [Accepted(lam, res, prob, milestone=landed)])
    if detect:
        new.test, new.sigma = test
        new.index, new.eigs = stab
        new.sigma_slope = secant_slope(cur.sigma, new.sigma, abs(lam - cur.lam))
        if n is not None and (n >= 2 or (n == 1 and not flips)):
            # a multiple eigenvalue, crossings closer than the floor, or a crossing det G_V missed:
            # located on the crossing eigenvalue itself (crossings.py); no branch switching (the
            # null space is not one direction, or det G_V does not confirm it)
            lam_bp, summary = locate_eigenvalue(path, cur, new, ctl)
            ev = {"type": "branch_point", "parameter": lam_bp, "branch": cur.branch, "summary": summary,
                  "multiplicity": n, "located_by": "eigenvalue",
                  "note": ("a multiple eigenvalue (equal at both ends of the step)"
                           if degenerate(cur.index, cur.eigs, *stab)
                           else f"crossings not separated down to {ctl.index_floor():.3g}" if n >= 2
                           else "det G_V kept its sign")}
            out.events.append(ev)
            log.info("branch point of multiplicity %d at %s = %.10g (index %s -> %s)", n, path.label, lam_bp,
                     cur.index, new.index)
        elif cur.test and new.test and new.test != cur.test:
            lam_bp, lo, summary = locate_natural(path, cur, new, ctl, res.summary)
            ev = {"type": "branch_point", "parameter": lam_bp, "branch": cur.branch, "summary": summary,
                  **({"multiplicity": 1} if n is not None else {})}
            out.events.append(ev)
            out.branch_points.append({"lam": lo[0], "raw": lo[1],
                                      "secant": ((cur.lam, cur.raw["x"]), (lam, res.raw["x"]))})
            log.info("branch point at %s = %.10g (det G_V changed sign)", path.label, lam_bp)
    return out


def secant_solve(path, cur: Cursor, new: Cursor, ctl, lam: float):
    """(result, problem) of a solve at lam between two accepted points, predicted on their secant
    (no summary: event location); (None, None) if it fails or its corrector moved the point more
    than max_change times the prediction (it jumped to another branch)."""
    x0 = cur.raw["x"] + (lam - cur.lam) / (new.lam - cur.lam) * (new.raw["x"] - cur.raw["x"])
    res, prob = path.solve(lam, warm_guess(cur.raw, x0), finish=False)
    if not res.success or corrector_ratio(res.raw["x"], x0, cur.raw["x"]) > ctl.max_change:
        return None, None
    return res, prob


def locate_natural(path, cur: Cursor, new: Cursor, ctl, summary: dict):
    """Root of det G_V (scaled by its value at `cur`) in lam between two accepted points where its
    sign differs (Illinois regula falsi, locate.py). Returns the located parameter value, the
    solved point (lam, raw) there and its summary."""
    ref = Factor(path.jacobians(cur.raw["x"], cur.lam)[0]).logabsdet

    def f(lam):
        res, _ = secant_solve(path, cur, new, ctl, lam)
        if res is None:
            return None
        return Factor(path.jacobians(res.raw["x"], lam)[0]).det_relative(ref), (lam, res)

    end = Factor(path.jacobians(new.raw["x"], new.lam)[0]).det_relative(ref)
    _, data = illinois(f, cur.lam, new.lam, float(cur.test), end, ctl.locate_tol * ctl.span)
    if data is None:
        return new.lam, (new.lam, new.raw), summary
    lam, res = data
    res, prob = path.solve(lam, warm_guess(res.raw))  # the summary at the located point
    return lam, (lam, res.raw), res.summary


def locate_eigenvalue(path, cur: Cursor, new: Cursor, ctl):
    """Root in lam of the eigenvalue that changes sign between two accepted points (crossings.py:
    the lowest of the crossing group, of order min(index) in the sorted spectrum), by Illinois
    regula falsi on real solves along the secant. Returns the located value and the summary there
    (the step's end if the eigenvalue could not be followed)."""
    pos = crossing_eigenvalue(cur.index, new.index)

    def f(lam):
        res, prob = secant_solve(path, cur, new, ctl, lam)
        if res is None:
            return None
        _, vals = stability_of(prob.assess_stability(res))
        return (vals[pos], (lam, res)) if vals is not None and len(vals) > pos else None

    if cur.eigs is None or new.eigs is None or len(cur.eigs) <= pos or len(new.eigs) <= pos:
        return new.lam, {}
    _, data = illinois(f, cur.lam, new.lam, cur.eigs[pos], new.eigs[pos], ctl.locate_tol * ctl.span)
    if data is None:
        return new.lam, {}
    lam, res = data
    res, _ = path.solve(lam, warm_guess(res.raw))
    return lam, res.summary


def move_ratio(x_new, cur: Cursor, lam: float) -> float:
    """Without a predictor: how far the solution moved, relative to the last accepted step's rate
    extended to this step, |x_new - x| / (|lam - lam_c| |x - x_prev| / |lam_c - lam_prev|); a jump
    to another branch moves O(1) however small the step, so this grows like 1/h. 0 without a
    previous step (nothing to compare with)."""
    if cur.prev_x is None or cur.prev_lam == cur.lam:
        return 0.0
    rate = np.max(np.abs(cur.raw["x"] - cur.prev_x)) / abs(cur.lam - cur.prev_lam)
    move = np.max(np.abs(np.asarray(x_new) - cur.raw["x"]))
    expected = rate * abs(lam - cur.lam)
    return float(move / expected) if expected > 0 else (0.0 if move == 0 else np.inf)


# A fold is claimed only with evidence (issue 17): G_V nearly singular at the last point, the
# smallest singular value heading through zero within the next step, the natural tangent
# |dV/dlam| much steeper than the secant over the last step, or singular trial solves.
FOLD_SIGMA_REL = 1e-12    # sigma_min(G_V) / max |G_V| below this: singular to ~1e4 ulps (measured
# on regular points of the configs: 1e-9 .. 1e-3, so only the trend and slope tests judge those)
FOLD_SLOPE_GROWTH = 10.0  # |tangent| / |secant slope| above this: the path is turning vertical
FOLD_STEPS = 2.0          # sigma^2 extrapolated to 0 within this many last steps: a fold ahead


def fold_evidence(path, cur: Cursor, statuses, detect: bool, tangent_ok: bool) -> str | None:
    """What suggests a fold (d lam / ds -> 0) at `cur`, or None if nothing does."""
    if any(st in ("singular",) for st in statuses):
        return "the Jacobian was singular at the trial points"
    try:
        fac = Factor(path.jacobians(cur.raw["x"], cur.lam)[0])
    except (RuntimeError, ValueError):
        return "the Jacobian G_V could not be factorised at the last point"
    size = float(np.max(np.abs(fac.A.data))) if hasattr(fac.A, "data") else float(np.max(np.abs(fac.A)))
    sigma = abs(signed_sigma(fac))
    if size > 0 and sigma / size < FOLD_SIGMA_REL:
        return f"G_V is nearly singular at the last point (sigma_min / max|G_V| = {sigma / size:.1e})"
    if detect and cur.sigma and cur.sigma_slope and cur.prev_lam is not None:
        # at a fold sigma_min ~ sqrt|lam_f - lam|: sigma^2 is linear in lam; extrapolate it
        H = abs(cur.lam - cur.prev_lam)
        s1, s0 = cur.sigma ** 2, (cur.sigma - cur.sigma_slope * H) ** 2
        if s0 > s1:
            dist = s1 * H / (s0 - s1)
            if dist <= FOLD_STEPS * H:
                lam_f = cur.lam + np.sign(cur.lam - cur.prev_lam) * dist
                return (f"the smallest singular value of G_V is falling like a fold's square root, "
                        f"extrapolated to 0 at {path.label} ~ {lam_f:.6g}")
    if tangent_ok and cur.prev_x is not None and cur.prev_lam != cur.lam:
        GV, Gl = path.jacobians(cur.raw["x"], cur.lam)
        tan = float(np.max(np.abs(fac.solve(Gl))))
        sec = float(np.max(np.abs(cur.raw["x"] - cur.prev_x))) / abs(cur.lam - cur.prev_lam)
        if sec > 0 and tan > FOLD_SLOPE_GROWTH * sec:
            return f"the path steepened: |dV/dlam| is {tan / sec:.3g} times the slope of the last step"
    return None


def step_failure(path, cur: Cursor, lam: float, ctl, why: str, statuses, detect: bool, tangent_ok: bool) -> str:
    head = (f"the step from {path.label} = {cur.lam:.8g} to {lam:.8g} failed even at the minimum step "
            f"{ctl.min_step:.3g} ({why})")
    ev = fold_evidence(path, cur, statuses, detect, tangent_ok)
    if ev is not None:
        return (f"{head}. Near a fold ({ev}) natural continuation cannot go on: try method arclength. "
                "Otherwise try a smaller min_step, a finer mesh (solve.intervals) or a larger solve.max_iter.")
    fix = ("the corrector kept moving the point farther than predicted: allow larger corrections "
           "(control max_change) or smaller steps (max_step)" if "max_change" in why else
           "try a larger solve.max_iter, a finer mesh (solve.intervals) or a smaller max_step")
    return (f"{head}. The corrector failed; nothing indicates a fold (G_V is regular and the path's slope "
            f"steady at {path.label} = {cur.lam:.8g}): {fix}.")


class NaturalStepper:
    """Natural-parameter continuation (this module): any path, square or not; the step lands
    on every milestone. The Stepper of continuation/stepper.py."""

    name = "natural"
    needs_parameter = False  # a scene value rebuilt per step will do
    needs_square = False     # without G_V: no tangent predictor, no determinant test

    def begin(self, walk, res) -> Cursor:
        test, sigma = det_test(walk.path, res.raw["x"], walk.start) if walk.detect else (None, None)
        return Cursor(0, self.name, walk.start, res.raw, walk.control.first, test=test, sigma=sigma)

    def step(self, walk, cur: Cursor) -> Outcome:
        return natural_step(walk.path, cur, walk.control, list(walk.targets), walk.direction, walk.detect,
                            walk.tangent_ok)


STEPPER = NaturalStepper()
