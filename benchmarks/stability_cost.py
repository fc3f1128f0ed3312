#!/usr/bin/env python
"""Figures for the issue-13 note (stability of equilibria), measured in one run. Not a test.

Run from anywhere: ``python benchmarks/stability_cost.py [--reps 3]``. Prints:

1. the cost of the stability assessment (birod_ocp.stability) of the large-deflection cantilever
   (configs/cantilever-large-deflection.yaml, Legendre 4) at N = 50, 100, 200 intervals (8,206
   NLP unknowns at N = 200) against its Newton solve from the default guess: the one-off build of
   the energy formulation's Functions (gradient, Jacobian, Lagrangian Hessian), and the per-call
   time (best of --reps) with its parts;
2. the wall time of the planar buckling sweep (configs/sweep-buckling.yaml, 12 steps, natural,
   with branch switching) with solve.stability on and off.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy

from birod_ocp import Problem, load_scenes  # noqa: E402
from birod_ocp.stability import formulation  # noqa: E402
from birod_ocp.stability.index import second_variation  # noqa: E402
from birod_ocp.sweep import run_sweep  # noqa: E402


def best(fn, reps):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def cantilever(reps):
    print("N     unknowns  newton_solve_s  build_s  stability_s  index  lowest eigenvalue")
    for N in (50, 100, 200):
        sc = load_scenes(str(ROOT / "configs/cantilever-large-deflection.yaml"),
                         overrides=[f"solve.intervals={N}", "solve.stability=off"])[0]
        prob = Problem(sc)
        t_solve, res = best(lambda: prob.solver.solve(prob.parameters(), prob.model.guess()), reps)
        t0 = time.perf_counter()
        form = formulation(prob.solver.tr)
        t_build = time.perf_counter() - t0
        t_st, st = best(lambda: second_variation(form, res.raw["x"], res.p), reps)
        print(f"{N:<5d} {res.nlp['variables']:<9d} {t_solve:<15.3f} {t_build:<8.2f} {t_st:<12.3f} "
              f"{st['index']:<6d} {st['lowest_eigenvalues'][0]:.6g}")


def sweep_cost():
    for mode in ("off", "on"):
        sc = load_scenes(str(ROOT / "configs/sweep-buckling.yaml"), overrides=[f"solve.stability={mode}"])[0]
        t0 = time.perf_counter()
        out = run_sweep(sc)
        wall = time.perf_counter() - t0
        idx = [s.summary.get("stability", {}).get("index") for s in out.steps]
        print(f"sweep-buckling, stability {mode}: {len(out.steps)} steps, {wall:.2f} s; indices {idx}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    args = ap.parse_args()
    cantilever(args.reps)
    sweep_cost()
