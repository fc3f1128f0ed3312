"""Every equilibrium of a frustrated birod without loads (strategy/deflation.py's module doc, start
3), by two routes on the frustration path (intrinsic curvatures and growth stretches times lam_u,
strategy/frustration.py):
  * the born route first (_born_route, strategy/born.py): the cold start at the scene is the
    trivial branch's point at lam_u = 1; the pairs born on that branch are switched onto at their
    crossings and walked to lam_u = 1, each solved on the scene's NLP, its mirror image solved. It is
    complete in its own terms where the trivial branch's index rose from 0, every born branch reached
    lam_u = 1 as a new equilibrium, and the Morse count is consistent;
  * else the full path (_path, the defcon idea): every branch continued at every value of lam_u,
    each birth located by bisection on the index and searched along its mode, born states walked to
    lam_u = 1 (search_unloaded after the born route).
"""
from __future__ import annotations

import logging

import numpy as np

from ..result import primal_guess
from ..stability.index import RHOS
from .born import LANDED_ON_KNOWN, SWITCH_FAILED, born_branches
from .deflation import Branch, DeflationSettings, Search, SearchReport, morse_count, path_index
from .frustration import FRUSTRATION, frustration_problem
from .loaded import _guesses

__all__ = ["near_at", "search_unloaded"]
log = logging.getLogger(__name__)


# the births' amplitudes along a mode (max 1 over the states), tried from the smallest: a branch
# born at a pitchfork lam* lies ~ c sqrt(lam - lam*) from the one it leaves along the mode that
# became unstable, with a c no one knows beforehand; a sign's starts end at the first new branch
# whose index is the born one's. Measured at 20, 40, 60 and 80 intervals: every birth of Figs. 15 and
# 17 found at the first, 0.05, a little past it (_past_birth); each amplitude tried where none is
# born (a secondary crossing whose pair has died) is a failed start, so the grid is coarse
BIRTH_AMPLITUDES = (0.05, 0.2, 0.7)
BIRTH_REFINE = 6     # bisections locating a birth (a warm solve and an inertia count each): within 1/64 of a step
# the born pair is searched for this many brackets past the bracket's start (then just past it):
# there the birth lam* is known to 1/16 of the distance from it (the pitchfork's prediction then
# holds to ~3%: _walk's first step) and the pair lies ~sqrt(8) times farther from b than just past
# it (measured, Fig. 15 at 60 intervals: just past, 12 starts failed at 0.748 where 2 found it at 0.75)
BIRTH_FURTHER = 8.0
# the frustration path's index: n-(H + rho J^T J) counted until two successive penalties agree,
# from the second (two LDL^T where it settles there). The first alone over-counts on fine meshes
# (the threshold of stability/index.py's (2) grows as the mesh refines; measured on Fig. 15 at 60
# intervals, lam_u = 0.748: 2 at rho 1e6 against the index 1 of the eigenvalues -0.251, +0.091),
# and every spurious rise is a birth searched for in vain (12 failed starts each: the budget spent)
SETTLED = RHOS[1:]


SUBSTEPS = 4  # a branch that a step lost is walked there again in this many warm solves


# a walk's step is kept where its corrector moved the point from the predictor by at most WALK_REL
# of the predicted move plus WALK_ABS (RMS over the scaled unknowns): a step that lands on another
# branch moves by their distance (>= 1e-2 for distinct states of the configs, SAME_BRANCH), not by a
# fraction of the step's own. Measured without it (Fig. 15, 60 intervals): the 1-oscillating pair
# born at lam_u = 0.75, carried to 0.875 in one step, landed on the 3-oscillating one
WALK_REL, WALK_ABS = 0.5, 1e-3
WALK_HALVINGS = 8    # a walk gives up where its step fell below 2^-8 of the span
# a branch's next walk starts at this many times the largest step its walk kept (not at the whole span):
# a step refused costs a warm solve that is thrown away (measured, Fig. 15 at 60 intervals: the born
# branches' walks from the birth to the next value, 13-15 warm solves each from the whole span)
WALK_RESUME = 4.0


def _frustration_path(problem, p, settings, report, fprob):
    """Branches of an unloaded scene followed from the unfrustrated birod (_path on lam_u of
    strategy/frustration.py's NLP `fprob`: intrinsic curvatures and growth stretches times lam_u),
    or None without one (no frustration, or no path: solve.deflation.load_steps 0)."""
    if fprob is None:
        return None
    held = dict(zip(problem.bvp.p_names, problem.parameters(p)))
    return _path(fprob, FRUSTRATION, held, settings, report, "frustration")


def _path(hprob, lam_name, held, settings, report, label):
    """Branches at lam = 1 of the NLP `hprob` followed from small lam (the defcon idea, Farrell,
    Beentjes & Birkisson 2016): at each of settings.load_steps values of lam every known branch
    is continued from its last point (a walk, _walk, then Search.follow, _substeps); where a
    branch's stability index (path_index at the SETTLED penalties) rose, the branches born there
    are searched for next to each birth (_births: the frustration path's births crowd -- six within
    0.21 of lam_u on Fig. 15 -- and its born states grow fast from their birth). (The load path
    under loads is strategy/loaded.py's.)
    Returns the branches at lam = 1 as points of `hprob` (the same unknowns as the scene's); every
    continuation is recorded in report.load_path ({path, load: lam, start, outcome, iterations})."""
    known: list[Branch] = []
    trail: dict[int, tuple] = {}  # a branch's id -> (lam, x): its point before its last (_walk's secant)
    lam_prev = 0.0
    for k, lam in enumerate(np.linspace(0.0, 1.0, settings.load_steps + 1)[1:]):
        lam = float(lam)
        search = Search(hprob, {**held, lam_name: lam}, settings, report, f"{label} x {lam:.3g}: ", validated=False,
                         index_rhos=SETTLED)
        if k == 0:
            first = search.solve()
            out = search.accept(first, f"{label} path: cold start", 0)
            report.load_path.append({"path": label, "load": lam, "start": "cold start", "outcome": out,
                                     "iterations": first.iterations})
        before: dict[int, Branch] = {}  # the new branch's id -> the branch it continues (its last point)
        for b in known:  # continue every branch from its last point
            n = len(search.branches)
            # a walk (_walk: the born states grow fast), then deflated continuation where it fails
            x = np.asarray(b.result.raw["x"], float)
            lam_p, x_p, h_p = trail.get(id(b), (None, None, None))
            res, kept = _walk(hprob, held, lam_name, b.result, lam_prev, lam,
                              None if lam_p is None else (lam_p, x_p), step=h_p)
            out = "not walked" if res is None else search.accept(res, b.found_by, b.deflations, origin=b.origin)
            if out != "new branch":
                closer = (lambda b=b: _substeps(hprob, held, lam_name, b.result, lam_prev, lam))
                out, res = search.follow(x, b.found_by, b.deflations, origin=b.origin, closer=closer)
            if len(search.branches) > n:
                walked = res is search.branches[-1].result  # by the walk (not by follow: no step known)
                trail[id(search.branches[-1])] = (lam_prev, x, kept if walked else None)
                before[id(search.branches[-1])] = b
            report.load_path.append({"path": label, "load": lam, "start": f"continue {b.found_by}",
                                     "outcome": "continued" if out in ("new branch", "known branch") else "lost",
                                     "iterations": res.iterations, "reason": out})
        for b in list(search.branches):  # where the index rose: the branches born there
            rose_from = b.origin if b.origin is not None else 0
            if b.index and b.index > rose_from and search.budget_left():
                _births(search, b, before.get(id(b)), rose_from, (lam_prev, lam), (hprob, held, lam_name), trail)
            b.origin = b.index
        known = search.branches
        for b in known:  # the branches born at this value: their births are still to come
            if b.origin is None:
                b.origin = b.index
        lam_prev = lam
    return known


def _birth_point(hprob, held, lam_name, j: int, points: list):
    """((lam_lo, result_lo), (lam_hi, result_hi)) bracketing the point where a branch's index passes
    j (its j-th eigenvalue crosses zero): index <= j at lam_lo, > j at lam_hi. `points` holds the
    branch's points [lam, result, index] known in the step (its ends first; a result None where
    not known): the tightest bracket among them, refined by bisection on the index (path_index,
    at most BIRTH_REFINE warm solves, each point added to `points`: the next crossing's bisection
    starts from them)."""
    for _ in range(BIRTH_REFINE + 1):
        lo = max((q for q in points if q[2] is not None and q[2] <= j), key=lambda q: q[0])
        hi = min((q for q in points if q[2] is not None and q[2] > j), key=lambda q: q[0])
        if lo[1] is None or hi[0] - lo[0] <= (points[1][0] - points[0][0]) * 2.0 ** -BIRTH_REFINE * 1.0001:
            break
        lam = 0.5 * (lo[0] + hi[0])
        res = near_at(hprob, held, lam_name, lam, lo[1])
        idx = path_index(hprob, res, SETTLED) if res.success else None
        if idx is None:
            break
        points.append([lam, res, idx])
    return (lo[0], lo[1]), (hi[0], hi[1])


def _past_birth(hprob, held, lam_name, j: int, points: list, bracket, lam: float):
    """The points (lam_b, result) of the branch where the pair born at its j-th crossing (in the
    bracket (lam_lo, lam_hi, result at lam_hi)) is searched for: BIRTH_FURTHER brackets past lam_lo
    (or 1/2, 1/4 .. as far) where the branch's index is j + 1 there (the next crossing not yet
    passed: its j-th mode is then the one that crossed, measured on Fig. 17 at 60 intervals: past the
    1-oscillating birth the helices' mode is the second), then lam_hi itself. Each point counted is
    added to `points`."""
    lam_lo, lam_hi, res_hi = bracket
    f = BIRTH_FURTHER
    while f > 1.0:
        far = min(lam, lam_lo + f * (lam_hi - lam_lo))
        f *= 0.5
        if far <= lam_hi:
            continue
        res = near_at(hprob, held, lam_name, far, res_hi)
        idx = path_index(hprob, res, SETTLED) if res.success else None
        if idx is not None:
            points.append([far, res, idx])
        if idx == j + 1:
            yield far, res
            break
    yield lam_hi, res_hi


def _births(search: "Search", b: Branch, prev: Branch | None, rose_from: int, span, nlp, trail: dict) -> None:
    """The branches born where b's index rose from `rose_from` between span[0] and span[1]: for
    each eigenvalue that crossed zero, the crossing is located along b (_birth_point) and the born
    pair searched for a little past it (BIRTH_FURTHER brackets where the index has risen by one only
    there, else just past it: _past_birth's first point), where it lies
    close to b along the mode that became unstable: deflated starts along that mode at small
    amplitudes (BIRTH_AMPLITUDES, _born) find them. Each is walked to span[1] (_walk, from the
    pitchfork's prediction) and added to `search` (the path's search there: Search.follow), its
    point at the birth kept in `trail` (the next step's secant)."""
    hprob, held, lam_name = nlp
    lam = span[1]
    points = [[span[0], prev.result if prev is not None else None, rose_from], [lam, b.result, b.index]]
    for j in range(rose_from, b.index):
        (lam_lo, res_lo), (lam_hi, res_hi) = _birth_point(hprob, held, lam_name, j, points)
        lam_star = 0.5 * (lam_lo + lam_hi)  # the birth, to within half the bracket
        near = None
        for lam_b, res in _past_birth(hprob, held, lam_name, j, points, (lam_lo, lam_hi, res_hi), lam):
            near = Search(hprob, {**held, lam_name: lam_b}, search.settings, search.report,
                           f"{search.where}born at {lam_name} = {lam_b:.4g}: ", validated=False,
                           index_rhos=search.index_rhos, patience=search.settings.patience)
            if near.accept(res, b.found_by, b.deflations) != "new branch":
                continue
            for other in search.branches:  # the branches known at lam are deflated at lam_b too
                if other is not b:
                    near.defl.add(other.result.raw["x"])
            _born(near, near.branches[0], j, f"index {rose_from} -> {b.index} at {b.found_by}:")
            # searched at one point: the far one where its index is j + 1, else just past. Measured (Figs. 15
            # and 17 at 60 intervals): every pair found at the first; where the far one found none (Fig. 15's
            # 1-oscillating states, index 0 -> 1 past 0.875: no pair there) just past found none either
            break
        if near is None or len(near.branches) < 2:
            continue
        base = np.asarray(near.branches[0].result.raw["x"], float)
        # b's own motion, by the secant through its points at lam_lo and lam_b (none where unknown)
        rate = (base - np.asarray(res_lo.raw["x"], float)) / (lam_b - lam_lo) if res_lo is not None else 0.0
        for born in near.branches[1:]:  # to lam, the branches there deflated (b's continuation among them)
            x = np.asarray(born.result.raw["x"], float)
            # a pitchfork's branch leaves the one it is born from as sqrt(lam - lam*)
            def pitchfork(at, x=x, base=base, rate=rate, lam_b=lam_b):
                return base + rate * (at - lam_b) + (x - base) * np.sqrt(max(at - lam_star, 0.0) / (lam_b - lam_star))
            walk = (lambda r=born.result, lo=lam_b: _substeps(hprob, held, lam_name, r, lo, lam))
            res, kept = _walk(hprob, held, lam_name, born.result, lam_b, lam, first=(pitchfork, lam_b - lam_star))
            n = len(search.branches)
            out = "not walked" if res is None else search.accept(res, born.found_by, born.deflations)
            if out != "new branch":
                out, res = search.follow(pitchfork(lam), born.found_by, born.deflations, closer=walk)
            if len(search.branches) > n:
                walked = res is search.branches[-1].result
                trail[id(search.branches[-1])] = (lam_b, x, kept if walked else None)
            search.report.load_path.append({"path": search.where.split(" x ")[0], "load": lam,
                                            "start": f"continue {born.found_by}",
                                            "outcome": "continued" if out in ("new branch", "known branch") else "lost",
                                            "iterations": res.iterations, "reason": out})


def _born(near: "Search", base: Branch, j: int, label: str) -> None:
    """Deflated starts from `base` along its j-th mode, both signs, at BIRTH_AMPLITUDES from the
    smallest, until a new branch of index j or j + 1 is found on that side (the pair born as the
    j-th eigenvalue crosses zero: a supercritical pitchfork gives index j, a subcritical one j + 1).
    Every new branch met on the way is kept: each is an equilibrium of the NLP."""
    modes = base.mode_vectors(near.problem)
    if j >= len(modes):
        return
    x = np.asarray(base.result.raw["x"], float)
    for sign in (1, -1):
        for a in BIRTH_AMPLITUDES:
            if not near.budget_left():
                return
            n = len(near.branches)
            near.start(f"{label} mode {j} x {sign * a:+.3g}", x + sign * a * modes[j])
            if len(near.branches) > n and near.branches[-1].index in (j, j + 1):
                break


def _substeps(hprob, held, lam_name, res, lo: float, hi: float):
    """The point of the branch through `res` (at lo) walked towards hi in SUBSTEPS - 1 warm solves,
    at hi - (hi - lo) / SUBSTEPS (the step's last solve is the caller's); None where one failed."""
    for t in np.arange(1, SUBSTEPS) / SUBSTEPS:
        res = near_at(hprob, held, lam_name, lo + t * (hi - lo), res)
        if not res.success:
            return None
    return np.asarray(res.raw["x"], float)


def _walk(hprob, held, lam_name, res, lo: float, hi: float, before=None, first=None, step=None):
    """(result at hi, the largest step kept) of the branch through `res` (at lo), walked there in warm
    solves whose steps double while they are kept and halve where not (WALK_REL, WALK_ABS); (None,
    None) where a step fell below 2^-WALK_HALVINGS of the span. Each step starts from a predictor: the
    secant through `before` = (lam_p, x_p), an earlier point of the branch; or, for the first step,
    first = (predict, step): predict(lam) the point at lam (a born branch: the pitchfork's sqrt) and
    the first step's length. Without either, from the last point, a step kept where it converges.
    step: the largest step the branch's previous walk kept (this one's first is WALK_RESUME times it)."""
    x = np.asarray(res.raw["x"], float)
    lam, span = lo, hi - lo
    if span <= 0.0:
        return res, None
    h = span if first is None else min(span, first[1])
    if step is not None:
        h = min(h, WALK_RESUME * step)
    if before is not None and before[0] >= lo:
        # no secant (a born branch whose point before is its birth search's, at lo itself): a drift test
        # against a zero predicted move refuses every step down to WALK_ABS (measured: 9 warm solves, then
        # lost); its steps are kept where they converge, as Search.follow's warm solve from x would be
        before = None
    kept = None
    while hi - lam > 1e-12 * max(1.0, abs(hi)):
        h = min(h, hi - lam)
        nxt = hi if hi - (lam + h) <= 1e-12 * max(1.0, abs(hi)) else lam + h
        if first is not None:
            pred = first[0](nxt)
        elif before is not None and lam > before[0]:
            pred = x + (x - before[1]) * ((nxt - lam) / (lam - before[0]))
        else:
            pred = x
        out = _solve_from(hprob, held, lam_name, nxt, pred)
        if out.success:
            xn = np.asarray(out.raw["x"], float)
            drift = np.sqrt(np.mean((xn - pred) ** 2))
            allowed = WALK_REL * np.sqrt(np.mean((pred - x) ** 2)) + WALK_ABS
            if (first is None and before is None) or drift <= allowed:
                before, first, kept = (lam, x), None, max(kept or 0.0, nxt - lam)
                lam, x, h, res = nxt, xn, 2.0 * h, out
                continue
            log.debug("walk %.6g -> %.6g: the corrector moved %.3g from the predictor (kept up to %.3g)",
                      lam, nxt, drift, allowed)
        else:
            log.debug("walk %.6g -> %.6g: %s", lam, nxt, out.status)
        h *= 0.5
        if h < span * 2.0 ** -WALK_HALVINGS:
            return None, None
    return res, kept


def _solve_from(hprob, held, lam_name, lam, x):
    """`hprob` solved at lam from the primal point x (a warm solve on the path; the result)."""
    pvec = hprob.parameters({**held, lam_name: float(lam)})
    tr = hprob.solver.tr
    return hprob.finish(hprob.solver.solve(pvec, primal_guess(x, tr.nv, tr.ng)))


def near_at(hprob, held, lam_name, lam, res):
    """`hprob` solved at lam from the result `res` (a warm solve on the path; the result)."""
    return _solve_from(hprob, held, lam_name, lam, res.raw["x"])


def _born_route(problem, p, settings: DeflationSettings, report: SearchReport, search: "Search", fprob) -> bool:
    """The frustrated birod's branches by the born route (strategy/born.py): the cold start at the
    scene (the trivial branch at lam_u = 1), the branches born on it switched onto and walked there,
    each solved on the scene's NLP (with the scene's error estimate) and its mirror image solved.
    Whether the route is complete in its own terms: the cold start's index rose along the path from 0
    by at most one per (refined) grid step, every crossing's branch reached lam_u = 1 as a new
    equilibrium, every secondary switch (where an eigenvalue of a born branch crossed zero) either
    met no pair or reached lam_u = 1, the user's starts found nothing else, and the Morse count is
    consistent; else the caller runs the full frustration path (_frustration_path). fprob: the
    frustration NLP (None: no route)."""
    if fprob is None:
        return False
    first = search.solve()  # cold, with the scene's error estimate (as every state the route reports)
    outcome = search.accept(first, "cold start", 0)
    report.first = {"start": "cold start", "outcome": outcome, "iterations": first.iterations,
                    "reason": first.status}
    if outcome != "new branch" or not search.branches[0].index:
        return False
    held = dict(zip(problem.bvp.p_names, problem.parameters(p)))
    born, grid = born_branches(fprob, held, FRUSTRATION, first.raw["x"], settings.load_steps, search.signs,
                               search.defl)
    report.born = {"grid": [{"lam": lam, "index": idx} for lam, idx in grid],
                   "branches": [b.row() for b in born], "complete": False}
    rises = [b[1] - a[1] for a, b in zip(grid, grid[1:])]
    complete = bool(grid) and grid[0][1] == 0 and grid[-1][1] == search.branches[0].index and \
        all(0 <= r <= 1 for r in rises)
    tr = problem.solver.tr
    for b in born:
        if not search.budget_left():  # max_branches (or max_starts) reached: reported (report.stopped_by)
            complete = False
            break
        born_at = f"born at {FRUSTRATION} = {b.lam_born:.4g}" if b.lam_born is not None else \
            f"a switch at {FRUSTRATION} = {b.lam_k:.4g}"
        where = "on a born branch" if b.depth else f"(mode {b.mode} at {b.lam_k:.3g})"
        name = f"frustration path: {born_at} {where}"
        if b.x is None:
            # where an eigenvalue of a born branch crossed zero with no pair born (Fig. 15's 1-oscillating
            # states' near lam_u = 0.9) a secondary switch meets nothing: searched, no pair; a pair met and
            # then lost on its walk (or a primary lost) leaves the route incomplete
            no_pair = b.depth > 0 and b.why in (SWITCH_FAILED, LANDED_ON_KNOWN)
            report.load_path.append({"path": "frustration", "load": 1.0, "start": name,
                                     "outcome": "no pair" if no_pair else "lost", "iterations": b.steps,
                                     "reason": b.why})
            complete = complete and no_pair
            continue
        res = search.solve(primal_guess(b.x, tr.nv, tr.ng))
        out = search.accept(res, name, 0)
        report.load_path.append({"path": "frustration", "load": 1.0, "start": name,
                                 "outcome": "continued" if out == "new branch" else "lost",
                                 "iterations": res.iterations, "reason": out})
        complete = complete and (out == "new branch" or b.depth > 0)
        if out == "new branch":  # its image (an odd mode's pair; a secondary's where the scene is symmetric)
            mirrored = search.mirror(search.branches[-1])
            if b.odd:
                complete = complete and mirrored == "new branch"
    n = len(search.branches)
    _guesses(problem, p, settings, search)  # the user's guess files (and the model's guess, off the roots)
    complete = complete and len(search.branches) == n  # a start found what the route missed: the full path
    return complete and bool(morse_count(search.branches)["consistent"])


def search_unloaded(problem, p, settings: DeflationSettings, report: SearchReport, progress) -> list:
    estimate = problem.scene.data["solve"]["estimate"]
    # the route's branches are announced (progress) once it is complete: where it is not, the full path finds
    # them again
    # one frustration NLP for both routes (a Problem build), none without a path to walk
    fprob = frustration_problem(problem) if settings.load_steps >= 1 else None
    search = Search(problem, p, settings, report, estimate=estimate)
    done = _born_route(problem, p, settings, report, search, fprob)
    if done or (report.born is not None and not search.budget_left()):  # (a budget reached: the path would too)
        if report.born is not None:
            report.born["complete"] = done
        for b in search.branches if progress is not None else ():
            progress(b)
        report.count = morse_count(search.branches)
        return search.branches
    if report.born is not None:  # the born route's own record, kept apart; its starts count against max_starts
        report.born.update(load_path=report.load_path, first=report.first)
        report.load_path = []
    report.first = None  # the full path's cold start is one of its starts
    # the route's cold start (solved, not searched: the full path's own cold start is that solve)
    cold = search.branches[0].result if search.branches and search.branches[0].found_by == "cold start" else None
    search = Search(problem, p, settings, report, progress=progress)  # the full path, from nothing
    path = _frustration_path(problem, p, settings, report, fprob)
    if path is not None:  # the branches followed from small loads, on the scene's own NLP
        for b in path:
            x = primal_guess(b.result.raw["x"], problem.solver.tr.nv, problem.solver.tr.ng)
            search.accept(problem.solve(p, guess=x, rescale=False), b.found_by, b.deflations)
    followed = len(search.branches)  # these came by the load path, which searched their unstable modes
    if search.budget_left():  # the cold start (load continuation, homotopy) counts as a start
        first = cold if cold is not None else problem.solve(p, rescale=False)
        outcome = search.accept(first, "cold start", 0)
        report.starts.append({"start": "cold start", "outcome": outcome, "iterations": first.iterations,
                              "reason": first.status})
    _guesses(problem, p, settings, search)  # the model's guess (unless on a known root), the user's files
    done = 0
    while done < len(search.branches) and search.budget_left():  # each root's modes, in the order found
        b = search.branches[done]
        # unstable modes (unless the load path searched them), and of a stable branch its softest
        # settings.modes modes: over the saddle they climb towards lies its neighbour
        first = (b.index or 0) if done < followed else 0
        last = b.index if b.index else settings.modes
        if done < followed and not b.index and morse_count(search.branches)["consistent"]:
            last = 0  # stable, followed along the path (which searched its births) and the count consistent
        search.perturb(b, range(first, last), f"branch {done}")
        done += 1
    estimate = problem.scene.data["solve"]["estimate"]
    for b in search.branches:  # each branch's result as a solve from it reports it (the scene's estimate)
        if estimate != "defect" and b.result.error_estimate_method != estimate:
            again = problem.solve(p, guess=b.result, estimate=estimate, rescale=False)
            if again.success:
                b.result = again if again.stability is not None else problem.assess_stability(again)
    report.count = morse_count(search.branches)
    return search.branches
