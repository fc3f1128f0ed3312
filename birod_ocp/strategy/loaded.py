"""Every equilibrium under loads (strategy/deflation.py's module doc, starts 1-4): the cold start
at the target load first, the pairs born from it along its unstable modes, mirror images solved,
the load path only for the crossings whose pair was not reached, a fold partner while the Morse
count is off (search_loaded)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..continuation.linalg import Factor
from ..post.guessfile import read_guess
from ..result import primal_guess
from .cold import ColdStart
from .deflation import SAME_BRANCH, Branch, DeflationSettings, Search, SearchReport, morse_count, path_index
from .homotopy import LAMBDA, homotopy_problem

__all__ = ["search_loaded"]


def _load_path(problem, p, settings: DeflationSettings, report: SearchReport, search: Search, first: Branch,
               only: set | None = None, path=None, walked: "_Walked | None" = None) -> tuple[dict, "_Walked"]:
    """The branches born along the first root's load path (the loads times lam_f of the homotopy
    NLP, strategy/homotopy.py, at settings.load_steps values below 1), added to `search` at the
    scene's loads. Run where the first root (the cold start at the loads) has index k > 0: its
    branch, stable when unloaded, has had k eigenvalues cross zero on the way, and at each crossing
    (a Z2 pitchfork under a symmetric load) a pair was born (the 2k states a trivial state of index
    k has born from it), possibly far from it at the loads (the column's first pair: theta up to
    3.09 at c = 10, beyond Newton from any mode start of the straight state, measured).
    The first root's branch is continued (warm solves) and its index counted by the inertia alone
    (path_index) at each value; where it rose, the pairs born are searched for there (Search.
    pitchfork: along the modes that became unstable, small amplitudes reach them near their
    birth), and each born branch is continued from value to value (one of a mirror pair: the
    other is its image) and at the loads re-solved on the scene's NLP, its image solved there
    (Search.mirror). only: the crossings (its j-th eigenvalue's) whose births are searched (None:
    all). walked: an earlier run's _Walked on this path (path is then its): its points of the first
    root's branch are reused, not solved again, and the branches it found born deflated where this
    run searches (a second run for the crossings the first did not search). Returns ({id(branch):
    its index at its birth: the modes searched}, the _Walked of the runs so far)."""
    if walked is None:
        walked = _Walked(path if path is not None else _homotopy_path(problem, p))
    if walked.path is None or settings.load_steps < 1 or not first.index:
        return {}, walked
    hprob, name, held, label = walked.path
    earlier = list(walked.born)  # the branches born on the runs before, at each value their points
    base, index, born, lo = None, 0, [], 0.0  # born: _Born each; lo: the last value below the births there
    counted, last_sign = 0, 0  # the last inertia count, the last sign of det J
    for k, lam in enumerate(np.linspace(0.0, 1.0, settings.load_steps + 1)[1:-1]):
        lam = float(lam)
        at = Search(hprob, {**held, name: lam}, settings, report, f"{label} x {lam:.3g}: ", validated=False,
                    patience=settings.patience, raw=True)
        if only is not None and index > max(only, default=-1):  # past the crossings searched: the born ones alone
            for item in born:
                item.branch = _continued(at, item, report, lam, base)
            born = [item for item in born if item.branch is not None]
            continue
        res = walked.point(k, at, base, report)
        if not res.success:  # the first root's branch lost: the births past here are searched at the loads
            break
        for item in born:  # every born branch continued to lam
            item.branch = _continued(at, item, report, lam, res)
        born = [item for item in born if item.branch is not None]
        # its index by the inertia (path_index) at the first value, where det J changed sign since the
        # last (an odd number of eigenvalues crossed zero: a birth; an even number keeps it, and those
        # births are searched at the loads), and while a birth found no pair yet
        sign = getattr(res, "det_sign", 0)
        if base is None or not sign or sign != last_sign or counted > index or label == "frustration":
            now = counted = walked.count(k, res)
        else:
            now = index
        base, last_sign = res, sign
        if now is None or now <= index:
            index, lo = (index, lo) if now is None else (now, lam)
            continue
        res = walked.result(k, at, res)  # a result of the NLP there (its modes' input)
        if res is None:  # no equilibrium there to take modes from: searched at the next value
            continue
        at.defl.add(res.raw["x"])
        for item in born:  # the branches born before are known here, with their images
            at.defl.add(item.branch.result.raw["x"])
            if item.mirrored:
                at.defl.add(at.signs * np.asarray(item.branch.result.raw["x"], float))
        for x in (x for item in earlier for x in item.points_at(lam, at.signs)):  # and those of the runs before
            at.defl.add(x)
        which = [j for j in range(index, now) if only is None or j in only]
        found = at.pitchfork(Branch(res, f"{label} path: cold start", 0, now), which,
                             f"index {index} -> {now} on the cold start's branch:") if which else []
        for b in found:
            x = np.asarray(b.result.raw["x"], float)
            born.append(_Born(b, b.index, at.mirror_point(x) is not None, lam, lo, res, trail={lam: x}))
            walked.born.append(born[-1])
        if found or not which:  # else (a value right at the branch point: the pair not yet apart) again at the next
            index, lo = now, lam
        if not search.budget_left():
            break
    searched = {}
    ptr = problem.solver.tr
    for item in born:  # at the scene's loads, on its own NLP
        if not search.budget_left():
            break
        b = item.branch
        res = search.solve(primal_guess(item.predicted(1.0, first.result), ptr.nv, ptr.ng))
        out = search.accept(res, b.found_by, b.deflations)
        report.load_path.append({"path": "loads", "load": 1.0, "start": f"continue {b.found_by}",
                                 "outcome": "continued" if out == "new branch" else "lost",
                                 "iterations": res.iterations, "reason": out})
        if out == "new branch":
            searched[id(search.branches[-1])] = item.birth if item.birth is not None else 0
            if item.mirrored:
                search.mirror(search.branches[-1], searched)
    return searched, walked


def _homotopy_path(problem, p):
    """(NLP, its load factor's name, the parameters held, label) of the load path: the homotopy NLP
    (strategy/homotopy.py) at the scene's stiffnesses; None without loads."""
    hprob, phases = problem.start.homotopy if isinstance(problem.start, ColdStart) else homotopy_problem(problem)
    if hprob is None or "loads" not in phases:
        return None
    held = dict(zip(problem.bvp.p_names, problem.parameters(p)))
    if LAMBDA["stiffness"] in hprob.parameter_names:
        held[LAMBDA["stiffness"]] = 1.0  # the scene's own stiffnesses
    return hprob, LAMBDA["loads"], held, "loads"


@dataclass(frozen=True)
class _Point:
    """A warm Newton solve's point on a path (_warm): what the path reads of a result, no more."""

    raw: dict
    p: np.ndarray
    success: bool
    iterations: int
    status: str
    det_sign: int = 0  # the sign of det J at the point (0: not computed)


@dataclass
class _Walked:
    """The first root's load path as the _load_path runs walked it: its point at each value solved
    once (a second run, for the crossings the first did not search, reuses the first's), and the
    branches born on it, each with its points (where a later run searches, they are deflated)."""

    path: tuple | None  # _homotopy_path's (NLP, its load factor's name, the parameters held, label); None: no loads
    points: dict = field(default_factory=dict)   # step k -> the first root's point there (a lost one too)
    counts: dict = field(default_factory=dict)   # k -> its index by the inertia (path_index)
    results: dict = field(default_factory=dict)  # k -> its result of the NLP where its index rose (None: failed)
    born: list = field(default_factory=list)     # the _Born of every run

    def point(self, k: int, at: "Search", base, report: SearchReport):
        """The first root's point at step k (at: the search there): the NLP's cold solve at the first
        (base None), else a warm solve from base, its point before; recorded in the report once."""
        if k not in self.points:
            res = at.solve() if base is None else _warm(at, base.raw["x"], sign=True)
            report.load_path.append({"path": self.path[3], "load": at.p[self.path[1]],
                                     "start": "cold start" if base is None else "continue cold start",
                                     "outcome": "continued" if res.success else "lost", "iterations": res.iterations})
            self.points[k] = res
        return self.points[k]

    def count(self, k: int, res) -> int | None:
        """path_index of the point res at step k, counted once."""
        if k not in self.counts:
            self.counts[k] = path_index(self.path[0], res)
        return self.counts[k]

    def result(self, k: int, at: "Search", res):
        """The NLP's result at the point res of step k (res itself where it is one), solved once; None
        where that solve fails."""
        if not isinstance(res, _Point):
            return res
        if k not in self.results:
            tr = self.path[0].solver.tr
            full = at.solve(primal_guess(res.raw["x"], tr.nv, tr.ng))
            self.results[k] = full if full is not None and full.success else None
        return self.results[k]


def _warm(at: "Search", x0, sign: bool = False) -> _Point:
    """A warm Newton solve of `at`'s NLP from the point x0: the solver's own Newton (its tolerance
    and iteration cap, Solver.solve) without the result it makes (its outputs, energy and error
    estimate: ~3 ms, half a path step) and without the IPOPT fallback (where it fails the branch
    is lost there, and recorded so). sign: with the sign of det J at the point, from the LU that
    Newton's convergence test made there (else one more)."""
    solver = at.problem.solver
    pvec = np.atleast_1d(np.asarray(at.problem.parameters(at.p), float))
    x0 = np.clip(np.asarray(x0, float), solver.tr.lbx, solver.tr.ubx)
    V, st = solver.newton.solve(x0, pvec, ftol=0.1 * solver.tolerance, max_iter=min(solver.max_iter, 30),
                                floor_tol=solver.tolerance, keep_factor=sign)
    det = 0
    if sign and st.success:
        kept = solver.newton.factor_at(V, pvec)
        try:
            det = (Factor(*kept) if kept is not None else Factor(solver.newton.jacobian(V, pvec)[0], natural=True)).sign
        except (RuntimeError, ValueError):  # singular: no sign (the index is counted instead)
            det = 0
    return _Point({"x": V}, pvec, st.success, st.iterations, st.status.value, det)


@dataclass
class _Born:
    """A branch born on the load path: its last point, its index at its birth, whether its mirror
    image is a root (then not continued: at the loads it is the image of this one's point), and
    what predicts its next point: at its first step the pitchfork's growth from the branch it was
    born from (born at lam* in (lo, lam], it leaves it as sqrt(lam - lam*) along the mode), then
    the secant through its last two points."""

    branch: Branch
    birth: int | None
    mirrored: bool
    lam: float                  # its last point's value
    lo: float                   # the value below its birth
    parent: object              # the branch it was born from, at its birth (a result)
    previous: tuple | None = None  # (value, point) before the last
    trail: dict = field(default_factory=dict)  # value -> its point there, from its birth on

    def points_at(self, lam: float, signs) -> list:
        """Its point at lam and, where mirrored, its mirror image signs * x ([] where it was not there)."""
        x = self.trail.get(lam)
        if x is None:
            return []
        return [x, signs * x] if self.mirrored else [x]

    def predicted(self, lam: float, parent) -> np.ndarray:
        """Its point predicted at lam (parent: the branch it was born from, at lam; None: unknown)."""
        x = np.asarray(self.branch.result.raw["x"], float)
        if self.previous is not None:
            lam0, x0 = self.previous
            return x + (x - x0) * (lam - self.lam) / (self.lam - lam0)
        if parent is None:
            return x
        grow = np.sqrt((lam - self.lo) / (self.lam - self.lo))
        return np.asarray(parent.raw["x"], float) + grow * (x - np.asarray(self.parent.raw["x"], float))


def _continued(at: "Search", item: _Born, report: SearchReport, lam: float, parent) -> Branch | None:
    """The born branch continued to `at`'s parameters lam (a warm solve from its predicted point,
    else from its last one), or None where it is lost (recorded); item's points move on."""
    b = item.branch
    res = _warm(at, item.predicted(lam, parent))
    if not res.success:
        res = _warm(at, b.result.raw["x"])
    report.load_path.append({"path": "loads", "load": lam, "start": f"continue {b.found_by}",
                             "outcome": "continued" if res.success else "lost", "iterations": res.iterations})
    if not res.success:
        return None
    item.previous, item.lam = (item.lam, np.asarray(b.result.raw["x"], float)), lam
    item.trail[lam] = np.asarray(res.raw["x"], float)
    return Branch(res, b.found_by, b.deflations, b.index)


def search_loaded(problem, p, settings: DeflationSettings, report: SearchReport, progress, path=None) -> list:
    """The search under loads, at the loads first (the cold start), then where the first root's
    index says states were born along its load path, there (_load_path); then each root's modes
    not searched yet (module doc), and while the Morse count is off each saddle's fold partner
    (_fold_partner). Every solve at the loads has the scene's own error estimate."""
    estimate = problem.scene.data["solve"]["estimate"]
    search = Search(problem, p, settings, report, progress=progress, patience=settings.patience, estimate=estimate)
    first = problem.solve(p, estimate=estimate, rescale=False)
    outcome = search.accept(first, "cold start", 0)
    report.first = {"start": "cold start", "outcome": outcome, "iterations": first.iterations, "reason": first.status}
    _guesses(problem, p, settings, search)
    searched: dict = {}
    if search.branches:
        root = search.branches[0]
        missing = _births_at_loads(search, root, searched)
        if missing:  # the pairs not reached at the loads: where they were born, on the load path
            found, walked = _load_path(problem, p, settings, report, search, root, missing, path)
            searched.update(found)
            if not morse_count(search.branches)["consistent"] and len(missing) < (root.index or 0):
                # the count says something is missing: the births judged found at the loads too, on the
                # path the first run walked (its points reused)
                rest = set(range(root.index)) - missing
                searched.update(_load_path(problem, p, settings, report, search, root, rest, walked=walked)[0])
        searched[id(root)] = root.index or 0
    born = set(searched) - {id(b) for b in search.branches[:1]}  # the states born at pitchforks (and images)
    done = 0
    while done < len(search.branches) and search.budget_left():  # each root's modes, in the order found
        b = search.branches[done]
        done += 1
        lo = searched.get(id(b), 0)
        if b.index:  # its unstable modes not searched yet (on the path: those that became unstable past its birth)
            which = range(lo, b.index)
        elif id(b) in born and morse_count(search.branches)["consistent"]:
            continue  # stable, born at a pitchfork, and the count consistent: over its softest saddle lies its pair's
        else:  # stable: its softest settings.modes modes (over the saddle they climb towards lies its neighbour)
            which = range(0, settings.modes)
        search.pitchfork(b, which, f"branch {done - 1}", searched, born=False)  # their modes: all still to search
        if b.index and search.budget_left() and not morse_count(search.branches)["consistent"]:
            _fold_partner(search, b, searched, f"branch {done - 1}")
    report.count = morse_count(search.branches)
    return search.branches


def _fold_partner(search: "Search", b: Branch, searched: dict, label: str) -> None:
    """The saddle b's fold partner, searched for along b's softest stable mode (index b.index in
    modes_of' list) where the Morse count says a state is missing. A fold (limit point) of a load
    path bears a pair of indices k and k + 1 that share every mode but the one whose eigenvalue
    crossed zero there: the saddle's softest stable mode points to its partner (the snap-through
    arch at t = 1: its asymmetric index-1 state's partner of index 2, -0.00348 against -0.00398,
    4 starts measured; no mode start of the other states reaches it). The partner's other unstable
    modes are b's, searched from b: they are not started again."""
    modes = b.mode_vectors(search.problem)
    if len(modes) <= b.index:
        return
    x = np.asarray(b.result.raw["x"], float)
    for sign in (1, -1):  # without the patience: the partner's start climbs for ~10 iterations first (measured)
        hit = search.along(x, modes[b.index], f"{label} its fold partner: mode {b.index}", sign, patient=False)
        if hit:
            searched[id(search.branches[-1])] = search.branches[-1].index or 0
        if hit is not False:  # found, or the budget spent
            return


def _births_at_loads(search: "Search", root: Branch, searched: dict) -> set:
    """The pairs born from the first root, searched for at the loads (pitchfork along each of its
    unstable modes j, from the lowest): a branch found is the pair of the mode its displacement
    from the root projects on most (the k-th buckled column is the k-th mode's shape, however
    large), and a mode whose pair is found so is not started. The modes whose pair was not found
    (their pairs far from the root at the loads: the load path finds them near their births)."""
    if not root.index:
        return set()
    x0 = np.asarray(root.result.raw["x"], float)
    modes = root.mode_vectors(search.problem)[: root.index]
    if not modes:
        return set()
    unit = [v / np.linalg.norm(v) for v in modes]
    matched: set = set()
    for j in reversed(range(len(modes))):  # from the last born (nearest the root at the loads)
        if j in matched or not search.budget_left():
            continue
        for b in search.pitchfork(root, [j], f"index {root.index} at the cold start:", searched):
            d = np.asarray(b.result.raw["x"], float) - x0
            matched.add(int(np.argmax([abs(float(d @ u)) for u in unit])))
    return set(range(root.index)) - matched


def _guesses(problem, p, settings: DeflationSettings, search: "Search") -> None:
    """The model's guess (unless it lies on a known root: nothing to deflate from) and the user's
    guess files (solve.deflation.starts; amplitudes joined the grid), each a deflated start."""
    vals = dict(zip(problem.bvp.p_names, problem.parameters(p)))
    guess = problem.solver.initial_vector(problem.model.guess(vals))
    if search.budget_left() and search.defl.nearest(guess)[1] > SAME_BRANCH:
        search.start("model guess", guess)
    for i, start in enumerate(settings.starts):  # (the patience was measured on the search's own starts, not these)
        if isinstance(start, str) and search.budget_left():
            guess = read_guess(problem.scene, problem, start, f"solve.deflation.starts[{i}]")
            search.start(f"solve.deflation.starts[{i}] ({start})", problem.solver.initial_vector(guess), patient=False)
