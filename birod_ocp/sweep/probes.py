"""The cheap deflated search of every step of a deflated sweep (deflated.py): a few budgeted
deflated starts ("probes") per parameter value, taken in turn from a rotating list, so that a
routine step costs about what its continuations do (issue 22: <= 1.5 B undeflated steps).

The probes of a step are the next P = max(1, B // SHARE) entries of the list (B live branches), at
the sweep's running count `probed` (so every probe comes round within a few steps, and a resumed
sweep takes the ones an uninterrupted one would):

  * for each stable branch, for each of its solve.deflation.modes softest modes and each sign:
    its point + a v, a the amplitude of AMPLITUDES of smallest deflated residual (the starts of
    the full search, one a step: over the saddle the mode climbs lies a fold pair or a
    disconnected branch, e.g. the snap arch's inverted states);
  * for each branch, its point at the previous parameter value (defcon's initial guesses:
    what lay near the old branch and is not the continued one).

Each probe (and each start from a jumping continuation's point, deflated.py) is deflated Newton
(strategy/deflation.py's step: the Sherman-Morrison update of one sparse LU, a trust radius,
backtracking on the deflated residual) given up after PATIENCE iterations (4 along a mode, 6 from
a point) in which the deflated residual M max|g| did not halve (deflation.STALL = 8 in the full search), or at MAX_ITER.
"""
from __future__ import annotations

import numpy as np


__all__ = ["PATIENCE", "SHARE", "probe_count", "probe_list", "probe", "start"]

# a probe is given up after this many deflated Newton iterations without halving M max|g|: along
# a mode, and from a point (a previous point, a jump's). Measured (every start of the full search
# at every step of the column sweep c = 0.6 .. 4.6 and the snap arch t = 0 .. 1.8 of
# tests/test_deflated_sweep.py, 268 starts): the 7 discoveries from mode starts halved M max|g| at
# least every 4th iteration (at most 3 iterations between two halvings) and converged in 5 to 17
# iterations; of the 7 from points, 5 jumps' in 0 to 2, and a previous point's (the arch's
# index-2 state at t = 1.2, 13) and a jump's (10) with 5 iterations between two halvings. A failed mode
# probe climbs for 4 to 8 iterations before it stalls, a failed point probe mostly stalls at once,
# so each costs about 4 to 12 LUs, 0.4 to 1 undeflated step; with deflation.STALL = 8, about 1 to 2
PATIENCE = {"mode": 4, "point": 6}
# a probe's deflated Newton iterations at most: the measured discoveries converged in 5 to 17
MAX_ITER = 20
# live branches per probe and step: a failed probe costs 4 to 12 deflated Newton iterations of
# 2 to 4 ms (an LU each), 0.4 to 1 undeflated step (a warm solve and its stability assessment,
# ~25 to 45 ms; benchmarks/deflated_sweep.md), so one probe per SHARE branches keeps the search
# near 0.25 B on top of the step's B continuations (the goal: <= 1.5 B; with one per two branches
# it measured 1.2 to 2.2 B in wall time). At least one probe a step: else a step searches nothing
SHARE = 3
# a mode probe's amplitudes (max 1 over the states; the one of smallest deflated residual is
# tried): the middle of solve.deflation's grid, where the measured mode starts found their
# branches (0.75 on the arch, at t = 1 and 1.6), at 3 residuals instead of the grid's 8
AMPLITUDES = (0.5, 0.75, 1.0)


def probe_count(branches: int) -> int:
    """The probes of a step with `branches` live branches: one per SHARE of them, at least one."""
    return max(1, branches // SHARE)


def probe_list(tracks, modes: int) -> list[tuple]:
    """The rotating list over the live tracks: (track, j, sign) for mode j of a stable track,
    then (track, None, 0) for each track's previous point."""
    out = [(t, j, s) for j in range(modes) for s in (1, -1) for t in tracks if t.index == 0 and j < len(t.modes)]
    return out + [(t, None, 0) for t in tracks if t.prev_x is not None]


def probe(search, entry: tuple, settings) -> str:
    """Run one entry of probe_list on `search` (a deflation.Search at this parameter, every
    continued branch deflated): its outcome, recorded in search.report as its other starts."""
    t, j, sign = entry
    if j is None:
        return start(search, f"probe: branch {t.id} previous point", t.prev_x, settings, PATIENCE["point"])
    x, v = np.asarray(t.raw["x"], float), sign * t.modes[j]
    a = search.newton.amplitudes(x, v, search.defl, settings, AMPLITUDES)
    if not a:
        search.report.starts.append({"start": search.where + f"probe: branch {t.id} mode {j} x {sign:+d}",
                                     "outcome": "failed", "iterations": 0, "reason": "no amplitude of finite residual"})
        return "failed"
    return start(search, f"probe: branch {t.id} mode {j} x {sign * a[0]:+.3g}", x + a[0] * v, settings,
                 PATIENCE["mode"])


def start(search, name: str, x0, settings, patience: int = PATIENCE["point"]) -> str:
    """One budgeted deflated start from x0 on `search` (deflation.Search.start at a probe's budget:
    `patience` iterations without halving M max|g|, at most MAX_ITER), confirmed by the problem's
    own solver as deflation's starts are; its outcome, recorded in search.report."""
    return search.start(name, x0, patient=False, stall=patience, max_iter=min(MAX_ITER, settings.max_iter))
