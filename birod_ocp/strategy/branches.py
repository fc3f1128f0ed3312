"""Branch listing (solve.branches: all). Two routes:

* analytic: every unloaded equilibrium branch of a homogeneous 3D birod from the model's own
  enumeration (ModelSpec.branches, Sec. 7.3: the analytic V(theta)), where the scene is one it
  covers (models/homogeneous.check_enumerable);
* deflation: every other scene of any model (strategy/deflation.py: deflated Newton on the
  scene's own NLP, with the load path under loads).

`all_branches(problem)` picks the route; `branch_guess` gives one analytic branch's trajectory as
the guess of an accuracy study (`birod accuracy --branch K`).

Where both routes apply (a homogeneous scene the enumeration covers), `cross_check(problem)` runs
deflation alone (the analytic route switched off: it knows nothing of V(theta)) and compares the
two sets: each analytic branch is matched by a deflated equilibrium that is it (the same NLP
point, SAME_BRANCH) or its mirror image theta -> -theta (equal energy, theta(sigma) negated: the
enumeration lists one oscillating state per k, Sec. 7.3, where the equations have both), with the
same stability index. Every branch then says which route produced it, and where the sets agree the
deflated search's completeness statement says "confirmed by the analytic count"."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..accuracy.estimate import trajectory_guess
from .deflation import SAME_BRANCH, Deflation, DeflationSettings, solve_all

__all__ = ["list_branches", "branch_guess", "route", "all_branches", "cross_check", "CrossCheck", "ANALYTIC",
           "DEFLATION", "BOTH"]
ANALYTIC, DEFLATION = "analytic V(theta) (Sec. 7.3)", "deflation"
BOTH = f"{ANALYTIC} and {DEFLATION}"
# a mirror image theta -> -theta of a branch: energies equal to the solver's tolerance (1e-10, relative
# energy error ~1e-10 cond) and theta(sigma) negated to within MIRROR_THETA_ABS; the same state where
# theta(sigma) is equal to within it. Two solves of one state agree in theta to ~1e-8 at 60 intervals,
# degree 4, but for a near-neutral one: Fig. 17's 1-oscillating state (a domain wall between the two
# helices, its translation eigenvalue ~1e-8) lands 3.7e-4 rad apart from two starts (measured at 60
# intervals: energies equal to 1e-15, the points 7e-4 apart, beyond SAME_BRANCH). The states of equal
# energy of Figs. 15 and 17 (mirror pairs, the two helices) differ by >= 0.5 rad, 50x this tolerance
MIRROR_ENERGY_RTOL = 1e-8
MIRROR_THETA_ABS = 1e-2


def route(problem) -> str:
    """ANALYTIC where the model enumerates its branches and the scene is one it covers, else DEFLATION."""
    caps = problem.spec.branches
    if caps is None:
        return DEFLATION
    try:
        caps.check(problem.model)
    except ValueError:  # outside the enumeration's assumptions (loads, clamped ends, non-uniform...)
        return DEFLATION
    return ANALYTIC


def all_branches(problem, progress=None, cross: bool = False) -> tuple[str, dict | None, list, dict | None]:
    """(route, the potential's shape or None, the branches, the deflated search's report or None).
    Analytic branches are models/homogeneous.Branch, deflated ones strategy/deflation.Branch;
    both have result, row(), energy, index, kind, k and handedness. cross: where the analytic route
    applies, deflation runs too (cross_check) and the branches are Checked (each row says its
    route and what deflation found of it; the deflated mirror images are rows of their own); the
    report is then the cross-check's (cross_check.to_dict under 'cross_check')."""
    if route(problem) == ANALYTIC:
        if cross:
            shape = problem.spec.branches.classify(problem.model)
            cc = cross_check(problem, progress)
            extra = [Checked(None, [(d, "mirror")]) for c in cc.checked for d, how in c.deflated if how == "mirror"]
            rest = [Checked(None, [(d, "deflation only")]) for d in cc.unmatched]
            return ANALYTIC, shape, cc.checked + extra + rest, {**cc.report, "cross_check": cc.to_dict()}
        shape, branches = list_branches(problem, progress)
        return ANALYTIC, shape, branches, None
    if problem.solver.newton is None:
        raise problem.scene.error("solve.branches", "one here: deflation runs Newton on the square equilibrium "
                                  "system (solve.method auto or newton, no design objective)", "all")
    settings = DeflationSettings.of(problem)
    branches, report = solve_all(problem, settings=settings, progress=progress)
    return DEFLATION, None, branches, report.to_dict(settings)


def list_branches(problem, progress=None) -> tuple[dict, list]:
    """(the potential's shape, every branch) of `problem` (its model must offer an enumeration:
    what it does not cover was refused when the problem was built, ModelSpec.built_checks);
    progress(branch) is called as each branch is solved."""
    shape = problem.spec.branches.classify(problem.model)
    return shape, problem.spec.branches.enumerate(problem, progress=progress)


def branch_guess(problem, k: int):
    """The trajectory of the converged k-oscillating branch (k = 0: the lowest-energy helix /
    planar state) of lowest energy, as a guess; LookupError naming the converged k if there is
    none, ValueError if the scene is not one the enumeration covers."""
    branches = problem.spec.branches.enumerate(problem)
    ok = [b for b in branches if b.k == k and b.result is not None and b.result.success]
    if not ok:
        have = sorted({b.k for b in branches if b.result is not None and b.result.success})
        raise LookupError(f"no converged {k}-oscillating branch (converged: k = {have})")
    best = min(ok, key=lambda b: b.energy if np.isfinite(b.energy) else np.inf)
    return trajectory_guess(best.result)


@dataclass
class Checked:
    """One equilibrium of a cross-checked scene: the route(s) that produced it, the analytic
    branch it is (or None) and the deflated equilibria that are it or its mirror image."""

    analytic: object | None        # models/homogeneous.Branch
    deflated: list = field(default_factory=list)  # strategy/deflation.Branch: [(branch, 'same' | 'mirror')]

    @property
    def source(self):
        """The branch whose result this is: the analytic one, else the deflated one."""
        return self.analytic if self.analytic is not None else self.deflated[0][0]

    result = property(lambda self: self.source.result)
    energy = property(lambda self: self.source.energy)
    index = property(lambda self: self.source.index)
    kind = property(lambda self: self.source.kind)
    k = property(lambda self: self.source.k)
    handedness = property(lambda self: self.source.handedness)
    status = property(lambda self: self.source.status)

    @property
    def route(self) -> str:
        same = any(how == "same" for _, how in self.deflated)
        if self.analytic is None:
            return DEFLATION
        return BOTH if same else ANALYTIC

    def row(self) -> dict:
        found = ", ".join(f"equilibrium-{b.k} ({how})" for b, how in self.deflated) or "not found"
        return {**self.source.row(), "route": self.route, "deflation": found}


@dataclass
class CrossCheck:
    """The two routes on one scene: the analytic branches (each a Checked), the deflated ones, the
    deflated ones matching no analytic branch, and whether the sets agree (with the indices)."""

    checked: list
    deflated: list
    unmatched: list
    report: dict
    agree: bool

    def to_dict(self) -> dict:
        return {"agree": self.agree, "analytic": sum(c.analytic is not None for c in self.checked),
                "deflated": len(self.deflated), "deflated_unmatched": [b.row() for b in self.unmatched],
                "index_mismatches": [c.row() for c in self.checked if any(b.index != c.analytic.index
                                                                         for b, _ in c.deflated)],
                "complete": self.report["complete"]}


def _theta(problem, res) -> np.ndarray:
    return np.asarray(problem.samples(res, 201)["theta"], float)


def _match(problem, a, d, defl: Deflation) -> str | None:
    """'same' when the deflated d is the analytic a (one NLP point, or equal energy and theta(sigma):
    a near-neutral state), 'mirror' when it is a's mirror image theta -> -theta, else None."""
    if defl.distance(d.result.raw["x"], a.result.raw["x"]) <= SAME_BRANCH:
        return "same"
    ea, ed = a.result.summary.get("total_energy", np.nan), d.energy
    if not abs(ea - ed) <= MIRROR_ENERGY_RTOL * max(abs(ea), 1.0):
        return None
    ta, td = _theta(problem, a.result), _theta(problem, d.result)
    if np.abs(ta - td).max() <= MIRROR_THETA_ABS:
        return "same"
    return "mirror" if np.abs(ta + td).max() <= MIRROR_THETA_ABS else None


def cross_check(problem, progress=None, settings: DeflationSettings | None = None) -> CrossCheck:
    """Deflation alone against the analytic enumeration on a scene both cover (module doc); raises
    ValueError where the enumeration does not apply."""
    if route(problem) != ANALYTIC:
        raise ValueError("the cross-check needs a scene the analytic enumeration covers (homogeneous 3D birod, "
                         "free unloaded ends: models/homogeneous.check_enumerable)")
    settings = settings or DeflationSettings.of(problem)
    deflated, report = solve_all(problem, settings=settings, progress=progress)
    report = report.to_dict(settings)
    _, analytic = list_branches(problem)
    defl = Deflation(settings.power, settings.shift)
    checked = [Checked(a) for a in analytic]
    ok = [c for c in checked if c.analytic.result is not None and c.analytic.result.success]
    same = {}  # a deflated equilibrium that is an analytic branch is no other's mirror (the helices are each other's)
    for c in ok:
        for d in deflated:
            if id(d) not in same and _match(problem, c.analytic, d, defl) == "same":
                c.deflated.append((d, "same"))
                same[id(d)] = c
    used = set(same)
    for c in ok:
        for d in deflated:
            if id(d) not in same and _match(problem, c.analytic, d, defl) == "mirror":
                c.deflated.append((d, "mirror"))
                used.add(id(d))
    unmatched = [d for d in deflated if id(d) not in used]
    # the count the enumeration implies: each branch itself, and each oscillating one's mirror image too
    agree = bool(ok) and len(ok) == len(checked) and not unmatched and all(
        {how for _, how in c.deflated} == ({"same"} if not c.analytic.k else {"same", "mirror"})
        and all(d.index == c.analytic.index for d, _ in c.deflated) for c in ok)
    mirrors = sum(how == "mirror" for c in checked for _, how in c.deflated)
    if agree:
        report["complete"] = (f"confirmed by the analytic count: the {len(ok)} branches of V(theta) (Sec. 7.3) "
                              f"and {mirrors} mirror images theta -> -theta are the {len(deflated)} equilibria "
                              "deflation found, with the same stability indices")
    else:
        implied = len(ok) + sum(1 for c in ok if c.analytic.k)
        report["complete"] = (f"not confirmed: the analytic enumeration implies {implied} equilibria ({len(ok)} "
                              f"branches and the oscillating ones' mirror images); deflation found {len(deflated)}, "
                              f"{sum(any(h == 'same' for _, h in c.deflated) for c in ok)} of the branches themselves, "
                              f"{mirrors} mirror images, {len(unmatched)} matching none (see cross_check)")
    report["route"] = DEFLATION
    return CrossCheck(checked, deflated, unmatched, report, agree)
