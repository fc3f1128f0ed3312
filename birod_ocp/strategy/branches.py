"""Branch listing (solve.branches: all). Two routes:

* analytic: every unloaded equilibrium branch of a homogeneous 3D birod from the model's own
  enumeration (ModelSpec.branches, Sec. 7.3: the analytic V(theta)), where the scene is one it
  covers (models/homogeneous.check_enumerable);
* deflation: every other scene of any model (strategy/deflation.py: deflated Newton on the
  scene's own NLP, with the load path under loads).

`all_branches(problem)` picks the route; `branch_guess` gives one analytic branch's trajectory as
the guess of an accuracy study (`birod accuracy --branch K`).

Where both routes apply (a homogeneous scene the enumeration covers) and the scene asks for it
(solve.branches_cross_check: true), `cross_check(problem)` runs deflation alone (the analytic
route switched off: it knows nothing of V(theta)) and compares the two sets: each analytic branch
is matched by a deflated equilibrium that is it (the same NLP point, SAME_BRANCH) or its mirror
image theta -> -theta (equal energy, theta(sigma) negated: the enumeration lists one oscillating
state per k, Sec. 7.3, where the equations have both), with the same stability index. Every row
of the table then says which route produced it (ANALYTIC, DEFLATION or BOTH), and the verdict
(`completeness`) says whether the analytic count confirms the list, or which states only one
route found."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..accuracy.estimate import trajectory_guess
from .deflation import SAME_BRANCH, Deflation, DeflationSettings, sign_mask
from .equilibria import solve_all

__all__ = ["list_branches", "branch_guess", "route", "all_branches", "cross_check", "completeness",
           "no_enumeration", "CrossCheck",
           "Checked", "ANALYTIC", "DEFLATION", "BOTH"]
# the route of a branch (the table's `route` column) and of a listing (result.json branches_route)
ANALYTIC, DEFLATION, BOTH = "analytic", "deflation", "both"
# a mirror image theta -> -theta of a branch: energies equal to the solver's tolerance (1e-10, relative
# energy error ~1e-10 cond) and theta(sigma) negated to within MIRROR_THETA_ABS; the same state where
# theta(sigma) is equal to within it. Two solves of one state agree in theta to ~1e-8 at 60 intervals,
# degree 4, but for a near-neutral one: Fig. 17's 1-oscillating state (a domain wall between the two
# helices, its translation eigenvalue ~1e-8) lands 3.7e-4 rad apart from two starts (measured at 60
# intervals: energies equal to 1e-15, the points 7e-4 apart, beyond SAME_BRANCH). The states of equal
# energy of Figs. 15 and 17 (mirror pairs, the two helices) differ by >= 0.5 rad, 50x this tolerance
MIRROR_ENERGY_RTOL = 1e-8
MIRROR_THETA_ABS = 1e-2
MIRRORED = {"left": "right", "right": "left"}  # a handedness under theta -> -theta (planar, mixed: itself)


def route(problem) -> str:
    """ANALYTIC where the model enumerates its branches and the scene is one it covers, else DEFLATION."""
    return DEFLATION if no_enumeration(problem) else ANALYTIC


def no_enumeration(problem) -> str | None:
    """Why the analytic enumeration does not cover the problem's scene, or None where it does."""
    caps = problem.spec.branches
    if caps is None:
        return (f"the {problem.scene.model} model has no analytic enumeration (only homogeneous 3D birods with "
                "free unloaded ends have one, Sec. 7.3)")
    try:
        caps.check(problem.model)
    except ValueError as exc:  # outside the enumeration's assumptions (loads, clamped ends, non-uniform...)
        return f"the analytic enumeration does not cover this scene ({exc})"
    return None


def all_branches(problem, progress=None, cross: bool | None = None) -> tuple[str, dict | None, list, dict | None]:
    """(route, the potential's shape or None, the branches, the deflated search's report or None).
    Where the analytic route applies the branches are Checked (one per models/homogeneous.Branch,
    its row with its route and its distance to the others), else strategy/deflation.Branch; both
    have result, row(), energy, index, kind, k and handedness. cross (None: the scene's
    solve.branches_cross_check): where the analytic route applies, deflation runs too
    (cross_check), the route is BOTH and each row says what deflation found of it (the deflated
    mirror images are rows of their own); the report is then the deflated search's, its
    'complete' the cross-check's verdict and 'cross_check' its details (CrossCheck.to_dict)."""
    if route(problem) == ANALYTIC:
        if cross is None:
            cross = problem.scene.data["solve"]["branches_cross_check"]
        if cross:
            cc = cross_check(problem, progress)
            return BOTH, cc.shape, cc.rows, {**cc.report, "cross_check": cc.to_dict()}
        shape, analytic = list_branches(problem, progress)
        rows = [Checked(a, searched=False) for a in analytic]
        _distances(problem, rows, Deflation(1.0, 0.0, sign_mask(problem)))  # its distance only (no p, sigma)
        return ANALYTIC, shape, rows, None
    if problem.solver.newton is None:
        raise problem.scene.error("solve.branches", "one here: deflation runs Newton on the square equilibrium "
                                  "system (solve.method auto or newton, no design objective)", "all")
    settings = DeflationSettings.of(problem)
    branches, report = solve_all(problem, settings=settings, progress=progress)
    report = report.to_dict(settings)
    if cross or (cross is None and problem.scene.data["solve"]["branches_cross_check"]):
        report["cross_check"] = {"skipped": f"{no_enumeration(problem)}: nothing to cross-check"}
    return DEFLATION, None, branches, report


def completeness(how: str, branches: list, report: dict | None) -> str:
    """What the listing of all_branches proves: the deflated search's or the cross-check's
    verdict (report['complete']), or for the analytic route alone that it was not cross-checked."""
    if report is not None:
        skipped = report.get("cross_check", {}).get("skipped")
        return report["complete"] + (f"; solve.branches_cross_check: {skipped}" if skipped else "")
    n = sum(b.result is not None and b.result.success for b in branches)
    return (f"not cross-checked: the analytic enumeration (Sec. 7.3) solved {n} of its {len(branches)} branches "
            "(each k-oscillating one also has its mirror image theta -> -theta, not listed); "
            "solve.branches_cross_check: true runs deflation too and matches the two lists")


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


def _label(a) -> str:
    """An analytic branch as the table names it, a helix with its handedness."""
    name = a.row()["branch"]
    return f"{name} ({a.handedness})" if a.kind == "helix" and a.handedness else name


@dataclass(eq=False)  # one row each: compared by identity, never by its results
class Checked:
    """One equilibrium of a cross-checked scene, a row of its table: the analytic branch it is
    (or None), the deflated equilibria that are it or its mirror image ([(branch, 'same' |
    'mirror' | 'deflation only')]), for a deflated mirror image the analytic branch it mirrors,
    its theta range and its distance to the nearest other equilibrium of the table."""

    analytic: object | None        # models/homogeneous.Branch
    deflated: list = field(default_factory=list)  # [(strategy/deflation.Branch, how)]
    mirror_of: object | None = None  # a row of its own for a mirror image: the analytic branch mirrored
    theta_range: tuple = (float("nan"), float("nan"))  # (min, max) of its theta(sigma)
    nearest: float = float("inf")   # Deflation.distance to the nearest other row's equilibrium
    searched: bool = True           # False: the analytic route alone (deflation did not run)

    @property
    def source(self):
        """The branch whose result this is: the analytic one, else the deflated one."""
        return self.analytic if self.analytic is not None else self.deflated[0][0]

    result = property(lambda self: self.source.result)
    index = property(lambda self: self.source.index)
    status = property(lambda self: self.source.status)

    @property
    def twin(self):
        """The deflated equilibrium that is this analytic branch (the same NLP point), or None."""
        return next((d for d, how in self.deflated if how == "same"), None) if self.analytic is not None else None

    @property
    def energy(self) -> float:
        """The elastic energy, as the enumeration's (the deflated search ranks by the total energy)."""
        if self.analytic is not None:
            return self.analytic.energy
        return float(self.result.summary.get("elastic_energy", self.source.energy))

    @property
    def kind(self) -> str:
        return (self.analytic or self.mirror_of or self.source).kind

    @property
    def k(self) -> int:
        return (self.analytic or self.mirror_of or self.source).k

    @property
    def handedness(self) -> str:
        if self.analytic is not None:
            return self.analytic.handedness
        return MIRRORED.get(self.mirror_of.handedness, self.mirror_of.handedness) if self.mirror_of else ""

    @property
    def theta_min(self) -> float:
        return self.analytic.theta_min if self.analytic is not None else self.theta_range[0]

    @property
    def theta_max(self) -> float:
        return self.analytic.theta_max if self.analytic is not None else self.theta_range[1]

    @property
    def stem(self) -> str | None:
        """Its directory's name (post/branches.branch_names) where <kind>-<k> would be another's."""
        return f"{self.kind}-{self.k}-mirror" if self.mirror_of is not None else None

    @property
    def route(self) -> str:
        if self.analytic is None:
            return DEFLATION
        return BOTH if self.twin is not None else ANALYTIC

    def _found(self) -> str:
        """What deflation found of it (the table's `deflation` column)."""
        if self.mirror_of is not None:
            return f"mirror image of {_label(self.mirror_of)}"
        if self.analytic is None:
            return "matches no analytic branch"
        if not self.searched:
            return "not run"
        hows = {how for _, how in self.deflated}
        text = {frozenset(): "not found", frozenset({"same"}): "itself", frozenset({"mirror"}): "its mirror image only",
                frozenset({"same", "mirror"}): "itself and its mirror image"}[frozenset(hows)]
        off = sorted({d.index for d, _ in self.deflated if d.index != self.analytic.index}, key=str)
        return text + (f"; index {', '.join(map(str, off))} there" if off else "")

    def row(self) -> dict:
        d = self.twin if self.analytic is not None else self.source  # the deflated equilibrium it is
        if self.analytic is not None:
            name = self.analytic.row()["branch"]
        else:
            name = f"{self.mirror_of.row()['branch']} mirror" if self.mirror_of else self.source.row()["branch"]
        return {"branch": name, "k": self.k, "theta_min": self.theta_min, "theta_max": self.theta_max,
                "energy": self.energy,
                "handedness": self.handedness, "index": self.index, "route": self.route,
                "found_by": None if d is None else d.found_by, "deflations": None if d is None else d.deflations,
                "nearest_branch": self.nearest, "deflation": self._found(), "status": self.status}


@dataclass
class CrossCheck:
    """The two routes on one scene: the potential's shape, the analytic branches (each a Checked),
    the deflated ones, the deflated ones matching no analytic branch, whether the sets agree (with
    the indices), the deflated search's report (its 'complete' the verdict) and the table's rows
    (the analytic branches, then the deflated mirror images, then the unmatched)."""

    shape: dict
    checked: list
    deflated: list
    unmatched: list
    report: dict
    agree: bool
    rows: list

    def to_dict(self) -> dict:
        ok = [c for c in self.checked if _converged(c.analytic)]
        return {"agree": self.agree, "analytic": sum(c.analytic is not None for c in self.checked),
                "implied": len(ok) + sum(1 for c in ok if c.analytic.k), "deflated": len(self.deflated),
                "analytic_only": [_label(c.analytic) for c in ok if c.twin is None],
                "mirror_images_not_found": [_label(c.analytic) for c in ok if c.analytic.k
                                            and not any(how == "mirror" for _, how in c.deflated)],
                "deflated_unmatched": [b.row() for b in self.unmatched],
                "index_mismatches": [c.row() for c in self.checked if any(b.index != c.analytic.index
                                                                         for b, _ in c.deflated)],
                "complete": self.report["complete"]}


def _converged(b) -> bool:
    return b.result is not None and b.result.success


def _theta(problem, res) -> np.ndarray:
    return np.asarray(problem.samples(res, 201)["theta"], float)


def _match(a, d, defl: Deflation, theta) -> str | None:
    """'same' when the deflated d is the analytic a, 'mirror' when it is a's mirror image theta ->
    -theta, else None. The same NLP point (SAME_BRANCH) is the same; so is a point of the same energy
    (MIRROR_ENERGY_RTOL) whose theta(sigma) is a's to within the larger of MIRROR_THETA_ABS and the
    two solutions' error estimates: near the separatrix (a k-oscillating state dwelling at the
    helices) the turn's position is an almost free direction, and two converged solves of one state
    differ by up to the solution's own error (measured: the helix template's 1-oscillating state at
    40 intervals, 5.9e-6 rad and 1.1e-5 in the NLP's scaled unknowns, against an estimate of 9.4e-6;
    tests/test_results_cli.py compares re-solved branches so). theta(res): its samples."""
    if defl.distance(d.result.raw["x"], a.result.raw["x"]) <= SAME_BRANCH:
        return "same"
    ea, ed = a.result.summary.get("total_energy", np.nan), d.energy
    if not abs(ea - ed) <= MIRROR_ENERGY_RTOL * max(abs(ea), 1.0):
        return None
    tol = max(MIRROR_THETA_ABS, *(r.error_estimate for r in (a.result, d.result) if np.isfinite(r.error_estimate)))
    ta, td = theta(a.result), theta(d.result)
    if np.abs(ta - td).max() <= tol:
        return "same"
    return "mirror" if np.abs(ta + td).max() <= tol else None


def cross_check(problem, progress=None, settings: DeflationSettings | None = None) -> CrossCheck:
    """Deflation alone against the analytic enumeration on a scene both cover (module doc); raises
    ValueError where the enumeration does not apply. progress(branch) as each is found or solved."""
    if route(problem) != ANALYTIC:
        raise ValueError("the cross-check needs a scene the analytic enumeration covers (homogeneous 3D birod, "
                         "free unloaded ends: models/homogeneous.check_enumerable)")
    settings = settings or DeflationSettings.of(problem)
    deflated, report = solve_all(problem, settings=settings, progress=progress)
    report = report.to_dict(settings)
    shape, analytic = list_branches(problem, progress)
    defl = Deflation(settings.power, settings.shift, sign_mask(problem))
    checked = [Checked(a) for a in analytic]
    ok = [c for c in checked if _converged(c.analytic)]
    samples: dict = {}  # theta(sigma) of each result, sampled once

    def theta(res):
        return samples.setdefault(id(res), _theta(problem, res))

    match = {(id(c), id(d)): _match(c.analytic, d, defl, theta) for c in ok for d in deflated}
    # each deflated equilibrium is one analytic branch or one's mirror image (the helices are each other's:
    # matched as themselves first); an analytic branch has one of each at most (a second is "deflation only")
    used = set()
    for c in ok:
        for d in deflated:
            if id(d) not in used and c.twin is None and match[id(c), id(d)] == "same":
                c.deflated.append((d, "same"))
                used.add(id(d))
    mirrors = []
    for c in ok:
        for d in deflated:
            if id(d) not in used and match[id(c), id(d)] == "mirror" and not any(h == "mirror" for _, h in c.deflated):
                c.deflated.append((d, "mirror"))
                used.add(id(d))
                mirrors.append(Checked(None, [(d, "mirror")], mirror_of=c.analytic))
    unmatched = [d for d in deflated if id(d) not in used]
    rows = checked + mirrors + [Checked(None, [(d, "deflation only")]) for d in unmatched]
    _distances(problem, rows, defl)
    # the count the enumeration implies: each branch itself, and each oscillating one's mirror image too
    agree = bool(ok) and len(ok) == len(checked) and not unmatched and all(
        {how for _, how in c.deflated} == ({"same"} if not c.analytic.k else {"same", "mirror"})
        and all(d.index == c.analytic.index for d, _ in c.deflated) for c in ok)
    report["complete"] = _verdict(checked, deflated, unmatched, agree)
    report["route"] = DEFLATION
    return CrossCheck(shape, checked, deflated, unmatched, report, agree, rows)


def _distances(problem, rows: list, defl: Deflation) -> None:
    """Each row's theta range (the deflated rows') and its distance to the nearest other row's
    equilibrium (RMS over the scaled unknowns modulo the gauges, as the deflation measures it)."""
    xs = [np.asarray(r.result.raw["x"], float) if _converged(r) else None for r in rows]
    for i, r in enumerate(rows):
        if r.analytic is None:
            th = _theta(problem, r.result)
            r.theta_range = (float(th.min()), float(th.max()))
        if xs[i] is not None:
            r.nearest = min((defl.distance(xs[i], x) for j, x in enumerate(xs) if j != i and x is not None),
                            default=float("inf"))


def _names(branches: list) -> list[str]:
    """Analytic branches named briefly: 'helix (left)', 'planar', 'k-oscillating for k = 1, 2, 5'."""
    ks = [b.k for b in branches if b.k]
    osc = [f"k-oscillating for k = {', '.join(map(str, ks))}"] if ks else []
    return [_label(b) for b in branches if not b.k] + osc


def _verdict(checked: list, deflated: list, unmatched: list, agree: bool) -> str:
    """'confirmed by the analytic count: ...' where the sets agree, else 'not confirmed: ...' with
    the states only one route found (and the indices that differ)."""
    ok = [c for c in checked if _converged(c.analytic)]
    mirrors = sum(how == "mirror" for c in checked for _, how in c.deflated)
    osc = sum(1 for c in ok if c.analytic.k)
    if agree:
        return (f"confirmed by the analytic count: the {len(ok)} branches of V(theta) (Sec. 7.3) and {mirrors} "
                f"mirror images theta -> -theta are the {len(deflated)} equilibria deflation found, with the same "
                "stability indices")
    found = sum(c.twin is not None for c in ok) + mirrors
    only_a = _names([c.analytic for c in ok if c.twin is None])
    lost = [c.analytic for c in ok if c.analytic.k and not any(how == "mirror" for _, how in c.deflated)]
    only_a += [f"the mirror images of {' and '.join(_names(lost))}"] if lost else []
    parts = [f"not confirmed: deflation found {found} of the {len(ok) + osc} equilibria the analytic count implies "
             f"({len(ok)} branches of V(theta), Sec. 7.3, and {osc} mirror images theta -> -theta)"]
    if len(ok) < len(checked):
        parts.append(f"the enumeration solved {len(ok)} of its {len(checked)} branches")
    parts.append(f"found by the analytic route only: {' and '.join(only_a) or 'none'}")
    parts.append("found by deflation only: " + (", ".join(f"an equilibrium of energy {d.energy:.6g}, index {d.index}"
                                                          for d in unmatched) or "none"))
    off = [_label(c.analytic) for c in ok if any(d.index != c.analytic.index for d, _ in c.deflated)]
    if off:
        parts.append(f"stability index differs: {', '.join(off)}")
    return "; ".join(parts)
