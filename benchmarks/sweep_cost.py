#!/usr/bin/env python
"""Figures for the issue-7 note (growth-time sweeps), measured in one run. Not a test.

Run from anywhere: ``python benchmarks/sweep_cost.py [--reps 3] [--skip-3d]``. Prints:

1. the detected bifurcation values: the 3D pitchfork sweep (configs/sweep-pitchfork-3d.yaml,
   g = 1..5, both helical branches) against g* = 2 + sqrt(3) (7.9)/E9, and the planar sweeps
   (sweep-buckling: branch point vs t* = 4 pi^2 K / (k c); sweep-snap-arch: folds);
2. the median solver iterations per warm-started step of every sweep (steps after the first);
3. the wall time of the 100-step bimetal sweep (configs/sweep-bimetal.yaml, dT = 0..200)
   relative to one cold solve of the same scene: Problem built from scratch and solved from the
   default guess (best of --reps), both at the scene's start (dT = 0) and at its end (dT = 200).
"""
from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy

from birod_ocp import Problem, load_scenes  # noqa: E402
from birod_ocp.sweep import run_sweep  # noqa: E402


def scene(name, *overrides):
    return load_scenes(ROOT / "configs" / f"{name}.yaml", overrides=list(overrides))[0]


def events(res, kind):
    return [e["parameter"] for e in res.events if e["type"] == kind]


def warm_iterations(res):
    it = [s.iterations for s in res.steps[1:]]
    return float(np.median(it)) if it else float("nan"), len(it)


def timed_sweep(name, *overrides, **kw):
    t0 = time.perf_counter()
    res = run_sweep(scene(name, *overrides), **kw)
    wall = time.perf_counter() - t0
    med, n = warm_iterations(res)
    print(f"  {name}: {res.status}, {len(res.steps)} steps in {wall:.1f} s; median solver iterations per "
          f"warm-started step {med:g} (over {n})")
    return res, wall


def cold_solve(sc, reps):
    """Best wall times of (building the Problem + solving it from the default guess) and of the
    solve alone on the built Problem; solver iterations (Newton or IPOPT)."""
    best, solve, it = np.inf, np.inf, None
    for _ in range(reps):
        t0 = time.perf_counter()
        prob = Problem(sc)
        t1 = time.perf_counter()
        res = prob.solve()
        t2 = time.perf_counter()
        best, solve = min(best, t2 - t0), min(solve, t2 - t1)
        assert res.success, res.message
        it = res.iterations
    return best, solve, it


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3, help="repetitions of the cold solves (best of)")
    ap.add_argument("--skip-3d", action="store_true", help="skip the 3D pitchfork sweep (about a minute)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)

    print("1. detected bifurcation values")
    if not args.skip_3d:
        res, _ = timed_sweep("sweep-pitchfork-3d")
        bps = events(res, "branch_point")
        g_star = 2 + np.sqrt(3)
        print(f"  3D pitchfork, branch points at g = {', '.join(f'{p:.10g}' for p in bps)}")
        print(f"    first vs g* = 2 + sqrt 3 = {g_star:.10g}: relative difference {abs(bps[0] / g_star - 1):.2e}; "
              f"branches followed: {sorted({s.branch for s in res.steps})}")
    res, _ = timed_sweep("sweep-buckling", stop=4.5, steps=9)
    sc = scene("sweep-buckling")
    K = Problem(sc).solve().summary["stiffness_matrix"]
    t_star = 4 * np.pi**2 * K[1][1] / (K[0][0] * sc.data["growth"]["plus"]["coefficient"])
    bp = events(res, "branch_point")
    print(f"  planar buckling, branch points at t = {', '.join(f'{p:.10g}' for p in bp)} "
          f"(closed form t* = {t_star:.10g}, relative difference {abs(bp[0] / t_star - 1):.1e})")
    res, _ = timed_sweep("sweep-snap-arch")
    print(f"  planar snap arch (arclength), folds at t = {', '.join(f'{p:.10g}' for p in events(res, 'fold'))}")

    print("2./3. the 100-step bimetal sweep vs one cold solve")
    sc = scene("sweep-bimetal")
    res, wall = timed_sweep("sweep-bimetal")  # its sweep block: dT = 0..200 in 100 steps, natural
    assert res.success and len(res.steps) == 101, res.message
    for label, s in (("start dT = 0", sc), ("end dT = 200", sc.with_overrides(["growth.time=200.0"]))):
        cold, solve, it = cold_solve(s, args.reps)
        print(f"  cold solve at the {label}: build + solve {cold:.3f} s, solve alone {solve:.3f} s ({it} IPOPT "
              f"iterations); 100-step sweep / cold solve = {wall / cold:.1f} (build + solve), {wall / solve:.1f} "
              "(solve alone)")
    med, n = warm_iterations(res)
    print(f"  bimetal: median solver iterations per warm-started step {med:g} over {n} steps; "
          f"sweep wall {wall:.2f} s = {wall / n * 1e3:.0f} ms per step")


if __name__ == "__main__":
    main()
