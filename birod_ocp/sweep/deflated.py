"""Deflated continuation across a sweep (issue 22 item 4; `sweep.deflation: true`, `birod sweep
--deflation`): every branch over one NLP parameter, those born at folds, at branch points or
disconnected from the start included. The defcon idea (Farrell, Beentjes & Birkisson, *The
computation of disconnected bifurcation diagrams*, arXiv:1603.00809, 2016; defcon's
ContinuationTask and DeflationTask), on the ONE NLP built at the sweep's start (nothing rebuilt).

The parameter walks a fixed grid lam_0, lam_1, ... (the sweep's steps or milestones, each gap at
most max_step; 10 steps without either). At lam_0 the search of strategy/deflation.solve_all
(its starts, its budgets, the load path under loads) gives the branches present at the start.
At each later lam_k:

  1. continuation: every live branch is solved at lam_k by one warm Newton of the scene's NLP
     from its secant prediction (the tangent -G_V^-1 g_lam on its first step); a step that fails
     or jumps (the corrector moved the prediction by more than max_change times the predicted
     step, control.py) is bisected up to SUBSTEPS times, the points between not recorded. A
     branch that still fails is ended (its last parameter and why: a fold, the domain's edge...);
     one that lands within SAME_BRANCH of another at lam_k is merged into it (reported).
  2. the deflated search, every continued branch deflated (deflation.Search: its Newton, its
     budgets: solve.deflation.max_starts per step, max_branches live), from the starts:
       - where a branch's stability index rose in the step, +- its newly unstable modes (the
         branches born at its branch point, as deflation's load path);
       - a point a jumping continuation converged to (an equilibrium, maybe a new branch; a
         budgeted start, as a probe);
       - the probes (probes.py), at every step: max(1, B // 3) budgeted deflated starts taken in
         turn from a rotating list of each stable branch's softest modes (+-) and each branch's
         previous point (defcon's initial guesses), each given up after probes.PATIENCE (4
         along a mode, 6 from a point) iterations without progress: the births no index shows
         (folds, disconnected branches) at about 0.25 B undeflated steps a step;
       - the full search, where the diagram changed at this step (`deflation: true`: a branch
         ended, merged or was found, or an index changed; at the first point solve_all's), or
         at every N-th step (`deflation: N`; 1: every step): each stable branch's softest
         solve.deflation.modes modes on the whole amplitude grid (over the saddle they climb
         lies a neighbour), each continued branch's previous point and the model's guess, at
         deflation.STALL;
       - each branch found new at lam_k: its unstable modes and, stable, its softest
         solve.deflation.modes (as solve_all for each root: the other half of a fold pair).
     A branch found is born at lam_k: "branch point of branch j" (along j's newly unstable
     modes), "fold with branch m" (two born in one step whose indices differ by one, the halves
     of a fold), else "disconnected". Births at branch points are found at the first step past
     them; births no index shows, at the first probe or full search that reaches them.

sweep.method and switch_branches are not used (each branch is continued by natural steps; the
search finds what branch switching would). Every point is a Step (records.py) with its branch
id; one checkpoint chunk per lam_k holds the steps, every live branch's state (tracks.py: its
probe directions too) and the probes' position, so a resumed sweep computes what an
uninterrupted one does (each step on the LU route the sweep started with).
"""
from __future__ import annotations

import logging
import time

import numpy as np
from scipy.sparse.linalg import splu

from ..continuation.control import STEP_FLOOR, corrector_ratio
from ..result import warm_guess
from ..errors import did_you_mean
from ..strategy.deflation import SAME_BRANCH, DeflationSettings, Search, SearchReport
from ..strategy.equilibria import solve_all
from .branchplot import plot_branches
from .probes import probe, probe_count, probe_list, start
from .driver import Sweep
from .records import Step, flatten
from .tracks import RAW, Track

__all__ = ["DeflatedSweep", "SUBSTEPS", "grid"]
log = logging.getLogger(__name__)
SUBSTEPS = 3  # bisections of a failed continuation step (1/8 of the gap): past them the branch ends


def grid(spec) -> list[float]:
    """lam_0 = from, then the milestones (or equal steps; 10 without either) to `to`, each gap
    split into equal parts of at most max_step."""
    pts = [spec.start] + (spec.targets() if spec.steps or spec.milestones
                          else [spec.start + (spec.stop - spec.start) * k / 10 for k in range(1, 11)])
    out = [pts[0]]
    for a, b in zip(pts, pts[1:]):
        n = int(np.ceil(abs(b - a) / spec.max_step - 1e-9)) if spec.max_step else 1
        out += [a + (b - a) * j / max(n, 1) for j in range(1, max(n, 1))] + [b]
    return [float(v) for v in out]


class DeflatedSweep(Sweep):
    """A Sweep (driver.py: its checks, checkpoint Store, frames and finishing) whose steps are
    those of the module doc."""

    def __init__(self, scene, problem, spec, fail, **kw):
        super().__init__(scene, problem, spec, fail, **kw)
        if self.path.rebuilds:
            fail("deflation", f"a sweep over an NLP parameter (deflated continuation solves one NLP; '{spec.over}' "
                 "is a scene value, rebuilt per step: list it in the scene's parameters: block)", repr(spec.deflation))
        if self.path.problem.solver.newton is None:
            fail("deflation", "a scene whose equilibrium system is square (solve.method auto or newton, no "
                 "design objective or inequality rows: deflation runs Newton on it)", repr(spec.deflation))
        if spec.method != "natural" or spec.switch_branches:
            log.info("deflated sweep: each branch is continued by natural steps and deflation finds the branches "
                     "branch switching would; sweep.method %s and switch_branches %s are not used",
                     spec.method, spec.switch_branches)
        self.problem = self.path.problem
        self.settings = DeflationSettings.of(self.problem)
        self.grid = grid(spec)
        self.every = spec.search_every()
        self.control = self.walk.control
        self.tracks: list[Track] = []
        self.ended: list[dict] = []     # the ended branches (Track.summary with where and why)
        self.searches: list[dict] = []  # per parameter: starts tried, failed, new branches, stopped by
        self.next_id, self.k = 0, 0
        self.probed = 0  # probes run so far: the position in the rotating list (probes.py)

    # -- checkpoint state -------------------------------------------------------------------------
    def _state(self):
        arrays, tracks = {}, []
        for t in self.tracks:
            m, a = t.to_state(f"track{t.id}.")
            tracks.append(m)
            arrays.update(a)
        return {"next_index": len(self.steps), "next_k": self.k + 1, "next_id": self.next_id, "tracks": tracks,
                "probed": self.probed,
                "ended": self.ended, "searches": self.searches,
                "events": [e for e in self.events if "tried" in e]}, arrays  # the ends and merges (no row's)

    def _restore(self, state, arrays):
        self.tracks = [Track.from_state(m, arrays, f"track{m['id']}.") for m in state["tracks"]]
        self.k, self.next_id, self.probed = state["next_k"] - 1, state["next_id"], state.get("probed", 0)
        self.ended, self.searches = list(state["ended"]), list(state["searches"])
        # the uninterrupted run's order: per parameter, the ends and merges, then the steps' events
        self.events = sorted(self.events + state["events"], key=lambda e: (e["k"], "tried" not in e))

    def _finished_state(self, state, arrays):
        self._restore(state, arrays)  # the branches and searches of its sweep.json

    # -- one parameter value ----------------------------------------------------------------------
    def _p(self, lam: float) -> dict:
        return {self.path.name: float(lam)}

    def _assessed(self, res):
        return res if res.stability is not None else self.problem.assess_stability(res)

    def _first(self):
        """lam_0: the branches solve_all finds there (lowest energy first: ids 0, 1, ...)."""
        lam = self.grid[0]
        branches, report = solve_all(self.problem, self._p(lam), self.settings)
        self._record_search(lam, report, len(branches))
        born = []
        for b in branches:
            res = self._assessed(b.result)
            t = Track(self.next_id, lam, {k: res.raw[k] for k in RAW}, b.index,
                      f"present at the start ({b.found_by})", lam, searched=b.index or 0, result=res,
                      modes=self._softest(b, compute=True))
            self.next_id += 1
            born.append(t)
        return born

    def _record_search(self, lam, report: SearchReport, new: int, full: bool = True, why: str = "the first point",
                       probes: int = 0, jumps: int = 0):
        self.searches.append({"parameter": lam, "full": full, "full_search": why if full else None,
                              "probes": probes, "jumps": jumps, "starts": len(report.starts),
                              "failed": len(report.failed),
                              "new_branches": new, "stopped_by": report.stopped_by})

    def _softest(self, b, compute: bool = False) -> list:
        """b's solve.deflation.modes softest stable modes (probes.py's directions): from its modes
        computed by the search (Branch.mode_vectors), computed here only with `compute`; [] when
        neither."""
        if b.mode_cache is None and not compute:
            return []
        lo = b.index or 0
        return [np.asarray(v, float) for v in b.mode_vectors(self.problem)[lo:lo + self.settings.modes]]

    def _predict(self, t: Track, lam: float) -> tuple[np.ndarray, bool]:
        """(predicted point, whether it is a prediction: the secant, else the tangent -G_V^-1 g_lam).
        The tangent (a branch's first step) takes G_V and g_lam from path.jacobians (the Newton
        system's buffer and parameter_derivative: ~1.3 ms a branch, about the Newton iteration it
        saves; through CasADi DMs, as before, 2.5 ms a branch and 13-19 ms to build at the sweep's
        first step: 0.25 to 0.4 B, what made that step cost 1.5 to 1.7 B)."""
        x = np.asarray(t.raw["x"], float)
        if t.prev_x is not None and t.prev_lam != t.lam:
            return self.path.clip(x + (lam - t.lam) / (t.lam - t.prev_lam) * (x - t.prev_x)), True
        try:
            GV, g_lam = self.path.jacobians(x, t.lam)
            dx = -splu(GV, permc_spec="NATURAL").solve(g_lam)  # probes' order
        except (RuntimeError, ValueError):  # G_V singular (at a fold or branch point): the last point
            return x, False
        return (self.path.clip(x + (lam - t.lam) * dx), True) if np.all(np.isfinite(dx)) else (x, False)

    def _attempt(self, t: Track, lam: float, jumps: list) -> str | None:
        """One warm Newton of t to lam; None (t advanced) or why not."""
        x_old = np.asarray(t.raw["x"], float)
        x_pred, predicted = self._predict(t, lam)
        res, _ = self.path.solve(lam, warm_guess(t.raw, x_pred))
        if not res.success:
            return f"{res.status}: {res.message.split('.')[0]}"
        ratio = corrector_ratio(res.raw["x"], x_pred, x_old)
        if predicted and ratio > self.control.max_change and np.max(np.abs(x_pred - x_old)) > STEP_FLOOR:
            jumps.append(res)  # an equilibrium, maybe of a branch not yet known: the search tries it
            return (f"jumped: the corrector moved the prediction {ratio:.3g} times the predicted step "
                    f"(max_change {self.control.max_change:g})")
        t.advance(lam, self._assessed(res))
        return None

    def _advance(self, t: Track, lam: float, jumps: list, depth: int = 0) -> str | None:
        """t to lam, bisecting a failed step up to SUBSTEPS times; None or why it failed."""
        why = self._attempt(t, lam, jumps)
        if why is None or depth >= SUBSTEPS:
            return why
        mid = 0.5 * (t.lam + lam)
        return self._advance(t, mid, jumps, depth + 1) or self._advance(t, lam, jumps, depth + 1)

    def _step_at(self, lam: float, k: int) -> tuple[list[Track], dict]:
        """Steps 1 and 2 of the module doc at lam: (the live tracks there, born ones included;
        {track id: its events at lam})."""
        report = SearchReport()
        search = Search(self.problem, self._p(lam), self.settings, report, f"{self.spec.over} = {lam:.8g}: ")
        jumps, live, prev, events, changed = [], [], {}, {}, []
        for t in self.tracks:
            prev[t.id], before = np.asarray(t.raw["x"], float), t.index
            why = self._advance(t, lam, jumps)
            if why is not None:
                self._end(t, lam, k, why)
                changed.append(f"branch {t.id} ended")
                continue
            if search.accept(t.result, f"branch {t.id}", 0) != "new branch":
                j, dist = search.defl.nearest(t.result.raw["x"])
                into = live[j].id
                self._end(t, lam, k, f"merged into branch {into} (within {dist:.2g} of it at {lam:.8g}, "
                          f"below SAME_BRANCH = {SAME_BRANCH:g})", "branch_merged", into=into)
                changed.append(f"branch {t.id} merged")
                continue
            t.index = search.branches[-1].index
            if t.index != before:
                events[t.id] = [{"type": "index_change", "branch": t.id, "parameter": lam, "from": before,
                                 "to": t.index}]
                changed.append(f"branch {t.id} index {before} -> {t.index}")
            live.append(t)
        cont = list(search.branches)  # the continued branches, in live's order
        births = self._branch_points(search, live, cont)
        for j, res in enumerate(jumps):  # budgeted as a probe from a point (probes.PATIENCE["point"])
            if search.budget_left():
                start(search, f"jump {j}", np.asarray(res.raw["x"], float), self.settings)
        probes = self._probes(search, live)
        if len(search.branches) > len(cont):
            changed.append("a branch found")
        full = bool(changed) if self.spec.deflation is True else k % self.every == 0
        if full:  # the full search (module doc)
            self._full_search(search, live, cont, prev, lam)
        done = len(cont)
        while done < len(search.branches) and search.budget_left():  # the new branches' neighbours
            b = search.branches[done]
            search.perturb(b, range(0, b.index if b.index else self.settings.modes), f"new branch {done - len(cont)}")
            done += 1
        for t, b in zip(live, cont):  # directions the search computed at lam (else the last ones)
            t.modes = self._softest(b) or t.modes
        new = search.branches[len(cont):]
        why = ", ".join(changed) if self.spec.deflation is True else f"every {self.every} steps"
        self._record_search(lam, report, len(new), full, why, probes, len(jumps))
        born = self._born(new, births, lam, search.defl)
        for t, b in zip(born, new):
            events[t.id] = [{"type": "branch_born", "branch": t.id, "parameter": lam, "how": t.born,
                             "start": b.found_by}]
        return live + born, events

    def _branch_points(self, search, live: list, cont: list) -> dict:
        """Where a branch's index rose: the branches born at its branch point, along its newly
        unstable modes; {id(Branch): how it was born}."""
        births = {}
        for t, b in zip(live, cont):
            if b.index and b.index > t.searched and search.budget_left():
                n0 = len(search.branches)
                search.perturb(b, range(t.searched, b.index), f"branch {t.id} index {t.searched} -> {b.index}:")
                births.update({id(nb): f"branch point of branch {t.id}" for nb in search.branches[n0:]})
                if len(search.branches) > n0:  # else (a step right at the branch point) again at the next
                    t.searched = b.index
            elif b.index is not None and b.index < t.searched:
                t.searched = b.index
        return births

    def _probes(self, search, live: list) -> int:
        """probe_count(B) probes (probes.py), the next ones of the rotating list; how many ran."""
        entries = probe_list(live, self.settings.modes)
        n = min(probe_count(len(live)), len(entries))
        ran = 0
        for i in range(n):
            if not search.budget_left():
                break
            probe(search, entries[(self.probed + i) % len(entries)], self.settings)
            ran += 1
        self.probed += n
        return ran

    def _full_search(self, search, live: list, cont: list, prev: dict, lam: float) -> None:
        """The starts of the module doc that look for births no index shows (folds, disconnected)."""
        for t, b in zip(live, cont):  # a stable branch's softest modes: over the saddle lies its neighbour
            if b.index == 0 and search.budget_left():
                search.perturb(b, range(0, self.settings.modes), f"branch {t.id}")
        for t in live:  # defcon's initial guesses: the branches' previous points
            if search.budget_left():
                search.start(f"branch {t.id} previous point", prev[t.id])
        vals = dict(zip(self.problem.bvp.p_names, self.problem.parameters(self._p(lam))))
        if search.budget_left():
            search.start("model guess", self.problem.solver.initial_vector(self.problem.model.guess(vals)))

    def _born(self, new: list, births: dict, lam: float, defl) -> list[Track]:
        """Tracks of the branches found new at lam, with how each was born (module doc)."""
        tracks = [Track(self.next_id + i, lam, {k: b.result.raw[k] for k in RAW}, b.index, births.get(id(b), ""), lam,
                        searched=b.index or 0, result=self._assessed(b.result), modes=self._softest(b, compute=True))
                  for i, b in enumerate(new)]
        self.next_id += len(new)
        for i, t in enumerate(tracks):  # fold pairs: two born in one step, indices differing by one
            if t.born:
                continue
            mates = [m for m in tracks[i + 1:] if not m.born and t.index is not None and m.index is not None
                     and abs(m.index - t.index) == 1]
            if mates:
                m = min(mates, key=lambda m: defl.distance(t.raw["x"], m.raw["x"]))
                t.born, m.born = f"fold with branch {m.id}", f"fold with branch {t.id}"
            else:
                t.born = "disconnected"
        return tracks

    def _end(self, t: Track, lam: float, k: int, reason: str, kind: str = "branch_ended", **extra):
        """End t (its last point in the table grid[k - 1]; lam the value it did not reach) with why."""
        last = self.grid[k - 1]
        if t.lam not in (last, lam):
            reason += f" (its bisected steps reached {self.spec.over} = {t.lam:.8g})"
        row = next((st.index for st in reversed(self.steps) if st.branch == t.id), None)  # its last row
        self.events.append({"type": kind, "branch": t.id, "parameter": last, "tried": lam, "reason": reason,
                            "k": k, "step": row, **extra})
        self.ended.append(t.summary({"parameter": last, "reason": reason}))
        log.info("branch %d ended after %s = %.8g: %s", t.id, self.spec.over, last, reason)

    # -- the run ----------------------------------------------------------------------------------
    def _run(self):
        t0 = time.perf_counter()
        opened = yield from self._open(t0)
        if opened == "done":
            return
        route = self.problem.solver.newton.route_kept  # every parameter value from the sweep's LU route
        if opened == "fresh":
            self.k = 0
            with route():
                self.tracks = self._first()
            if not self.tracks:
                self.status = "start_failed"
                self.message = f"no equilibrium found at the first point {self.spec.over} = {self.grid[0]:g}"
                self._finish(t0)
                return
            self._check_quantity(self.tracks[0].result)
            born = {t.id: [{"type": "branch_born", "branch": t.id, "parameter": t.lam, "how": t.born}]
                    for t in self.tracks}
            yield from self._emit_at(0, born)
        while True:
            if self.k + 1 >= len(self.grid):
                self.status, self.message = "success", f"reached {self.spec.over} = {self.spec.stop:g}"
                break
            if len(self.steps) >= self.max_steps:
                self.status, self.message = "max_steps", (
                    f"stopped after max_steps = {self.max_steps} points at {self.spec.over} = "
                    f"{self.grid[self.k]:.8g}; raise max_steps")
                break
            self.k += 1
            lam = self.grid[self.k]
            with route():
                self.tracks, events = self._step_at(lam, self.k)
            if not self.tracks:
                self.status, self.message = "step_failed", (
                    f"every branch ended before {self.spec.over} = {lam:.8g} and the deflated search found none "
                    "there" + self._domain_note(lam))
                break
            yield from self._emit_at(self.k, events)
            edge = self._domain_note(lam)
            if edge:
                self.status, self.message = "domain_edge", edge.strip()
                break
        self._finish(t0)

    def _check_quantity(self, res):
        q = self.spec.quantity
        if q not in (None, "solution_norm") and q not in flatten(res.summary):
            keys = sorted(flatten(res.summary)) + ["solution_norm"]
            self.fail("quantity", "a summary key (" + ", ".join(keys) + ")", repr(q), did_you_mean(q, keys))

    def _emit_at(self, k: int, events: dict):
        """The live tracks' points at grid[k] as Steps: numbered, persisted (one chunk), reported."""
        lam, new = self.grid[k], []
        for t in self.tracks:
            res = t.result
            evs = events.get(t.id, [])
            st = Step(len(self.steps) + len(new), t.id, lam, lam in self.milestones, res.status, res.success,
                      res.iterations, float(res.max_residual), float(np.sqrt(np.mean(res.raw["x"] ** 2))),
                      res.summary, evs, res, self.problem)
            for ev in evs:
                ev.update(step=st.index, k=k)
            t.points += 1
            new.append(st)
        self.steps += new
        self.events += [ev for st in new for ev in st.events]
        log.info("%s = %.8g: %d branches (%s)", self.spec.over, lam, len(new),
                 ", ".join(f"{t.id}: index {t.index}" for t in self.tracks))
        yield from self._record(new)

    @property
    def milestones(self) -> set:
        return {self.spec.start, *self.spec.targets()}

    def _draw(self, path):
        plot_branches(self.steps, self.events, self.spec, path, self.scene)

    def _report(self) -> dict:
        live = [t.summary() for t in self.tracks]
        return {"method": "deflated continuation (natural steps per branch, deflated search per parameter)",
                "branches": sorted(self.ended + live, key=lambda b: b["branch"]), "searches": self.searches,
                "deflation": {"max_branches": self.settings.max_branches, "max_starts": self.settings.max_starts,
                              "power": self.settings.power, "shift": self.settings.shift,
                              "complete": "not proven: deflation finds the branches its starts reach"}}
