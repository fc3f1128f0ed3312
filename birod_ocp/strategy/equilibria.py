"""solve_all: every equilibrium of a scene by deflation on its own NLP (strategy/deflation.py),
by the route its loads call for: under loads strategy/loaded.py, else the frustration path
(strategy/frustration_path.py)."""
from __future__ import annotations

import time

import numpy as np

from .deflation import Deflation, DeflationSettings, SearchReport, sign_mask
from .frustration_path import search_unloaded
from .homotopy import homotopy_scene
from .loaded import search_loaded

__all__ = ["solve_all"]


def solve_all(problem, p=None, settings: DeflationSettings | None = None, progress=None):
    """(branches, report): every equilibrium of `problem` at parameters p the deflated search
    reaches (strategy/deflation.py's module doc), each a finished result of the scene's own NLP, sorted by energy."""
    settings = settings or DeflationSettings.of(problem)
    t0 = time.perf_counter()
    problem = problem.build_for(p)  # one build for the whole search: its scales suit p
    report = SearchReport()
    with problem.solver.newton.route_kept():  # a later cold solve factorises as it did before
        branches = _search_all(problem, p, settings, report, progress)
    report.time_s = time.perf_counter() - t0
    return branches, report


def _loaded(problem) -> bool:
    """Whether the scene has loads (its homotopy has a load phase: strategy/homotopy.py)."""
    return "loads" in homotopy_scene(problem.scene)[1]


def _search_all(problem, p, settings: DeflationSettings, report: SearchReport, progress) -> list:
    if _loaded(problem):
        branches = search_loaded(problem, p, settings, report, progress)
    else:
        branches = search_unloaded(problem, p, settings, report, progress)
    search_defl = Deflation(settings.power, settings.shift, sign_mask(problem))
    for b in branches:
        others = [search_defl.distance(b.result.raw["x"], o.result.raw["x"]) for o in branches if o is not b]
        b.nearest = min(others) if others else float("inf")
    branches.sort(key=lambda b: b.energy if np.isfinite(b.energy) else np.inf)
    for k, b in enumerate(branches):
        b.k = k
    return branches
