#!/usr/bin/env python
"""What finding every equilibrium costs (issue 22), measured in one run. Not a test.

    python benchmarks/deflation.py [--reps 3] [--multistart 200]

For each scene: N (the equilibria deflation finds), the starts it spent and how many failed,
its wall time against one cold solve of the same built Problem (`Problem.solve()` without a
guess: the cold start a user's `birod solve` runs, median of --reps) and the issue's budget
3 (N + 1) cold solves. Scenes: the sliding-clamped column at c = P L^2 / (pi^2 K) = 10 (n = 3:
7 equilibria, tests/test_deflation.py), the snap-through arch at t = 1 between its folds, and a
non-homogeneous column (bending stiffness growing 3x along the rod) for which no closed form
exists: there the deflated set is compared with a dense multistart (--multistart undeflated
Newton solves from the straight state plus random combinations of its four lowest modes,
amplitudes uniform in [-3, 3]), the evidence the README cites; and the homogeneous 3D birod of
Fig. 15 (configs/fig15-16-large-u2.yaml) by deflation alone, cross-checked against the analytic
enumeration of Sec. 7.3 (strategy/branches.py cross_check). Each search is profiled (cProfile):
its time in the stability index, the deflated Newton, the problem's own solves and the final
error-estimate re-solves, in units of one cold solve. Writes benchmarks/deflation.md.
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from birod_ocp import Problem, load_scene_text, load_scenes  # noqa: E402
from birod_ocp.result import primal_guess  # noqa: E402
from birod_ocp.strategy.branches import cross_check  # noqa: E402
from birod_ocp.colloc.solve import Solver  # noqa: E402
from birod_ocp.strategy.deflation import SAME_BRANCH, Deflation, _DeflatedNewton, _modes  # noqa: E402

# where a search spends its time (cumulative, cProfile): (label, function)
PARTS = [("index", Problem.assess_stability), ("deflated Newton", _DeflatedNewton.solve), ("own solves", Solver.solve)]

COLUMN = """
name: column
model: planar
rods:
  minus: {length: 1.0, inextensible: true, stiffness: {bend: BEND}}
  plus: {length: 1.0, stiffness: {stretch: 1000.0, bend: 0.02}}
attachment: {distance: 0.01}
boundary: {start: clamped, end: {force: [FORCE, 0.0], angle: 0.0}}
solve: {degree: 3, intervals: 30, tolerance: 1.0e-10, homotopy: off}
outputs: {plots: false}
"""


def column(c: float, bend: str = "0.01") -> Problem:
    P = c * np.pi ** 2 * 0.13
    return Problem(load_scene_text(COLUMN.replace("BEND", bend).replace("FORCE", repr(-P)))[0])


def cold_time(prob, reps: int) -> float:
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        prob.solve()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _profiled(fn):
    """(fn()'s value, wall time, {part: cumulative seconds}) under cProfile (PARTS)."""
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    out = prof.runcall(fn)
    wall = time.perf_counter() - t0
    stats = pstats.Stats(prof).stats
    parts = {}
    for label, fn in PARTS:
        code = fn.__code__
        parts[label] = stats.get((code.co_filename, code.co_firstlineno, code.co_name), (0, 0, 0, 0.0))[3]
    return out, wall, parts


def measure(name, prob, reps, check=False):
    tc = cold_time(prob, reps)
    if check:  # deflation alone, then the analytic enumeration (timed apart: the cross-check's cost)
        cc, wall, parts = _profiled(lambda: cross_check(prob))
        branches, report = cc.deflated, cc.report
        t0 = time.perf_counter()
        prob.spec.branches.enumerate(prob)
        analytic = time.perf_counter() - t0
        wall -= analytic
    else:
        (branches, report), wall, parts = _profiled(prob.solve_all)
    n = len(branches)
    row = {"scene": name, "N": n, "indices": sorted(b.index for b in branches), "starts": report["starts_tried"],
           "failed": report["failed"], "stopped_by": report["stopped_by"], "cold_s": tc, "wall_s": wall,
           "ratio": wall / tc, "budget": 3 * (n + 1), "branches": branches, "parts": parts,
           "path_solves": len(report["load_path"]), "complete": report["complete"]}
    if check:
        row["analytic_s"] = analytic
    return row


def multistart(prob, count: int, seed: int = 0):
    """Distinct converged equilibria of `count` undeflated solves from random mode combinations."""
    rng = np.random.default_rng(seed)
    base = prob.solve()
    x0 = np.asarray(base.raw["x"], float)
    modes = _modes(prob, base, 4)[:4]
    found = Deflation(2.0, 1.0)
    results = [base]
    found.add(x0)
    for _ in range(count):
        x = x0 + sum(rng.uniform(-3, 3) * v for v in modes)
        res = prob.solve(guess=primal_guess(x, x.size, prob.solver.tr.ng))
        if res.success and found.nearest(res.raw["x"])[1] > SAME_BRANCH:
            found.add(res.raw["x"])
            results.append(res)
    return results


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--multistart", type=int, default=200)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "deflation.md"))
    args = ap.parse_args()
    load = os.getloadavg()[0]
    rows = [measure("column, end angle held, c = 10 (n = 3)", column(10.0), args.reps),
            measure("snap-through arch, t = 1 (configs/sweep-snap-arch.yaml)",
                    Problem(load_scenes(ROOT / "configs" / "sweep-snap-arch.yaml", overrides=["growth.time=1.0"])[0]),
                    args.reps)]
    for mesh in (20, 60):  # 20: the mesh of tests/test_deflation_3d.py; 60: the config's own
        fig15 = Problem(load_scenes(ROOT / "configs" / "fig15-16-large-u2.yaml",
                                    overrides=[f"solve.intervals={mesh}"])[0])
        rows.append(measure(f"Fig. 15 birod, {mesh} intervals, deflation alone", fig15, args.reps, check=True))
    graded = column(6.0, "'0.01*(1 + 2*s0)'")
    rows.append(measure("non-homogeneous column (bend 0.01 (1 + 2 s0)), c = 6", graded, args.reps))
    t0 = time.perf_counter()
    ms = multistart(graded, args.multistart)
    ms_wall = time.perf_counter() - t0
    defl = Deflation(2.0, 1.0)
    for b in rows[-1]["branches"]:
        defl.add(b.result.raw["x"])
    missed_by_deflation = sum(defl.nearest(r.raw["x"])[1] > SAME_BRANCH for r in ms)
    lines = ["# Finding every equilibrium: deflation (issue 22)", "",
             f"`python benchmarks/deflation.py --reps {args.reps} --multistart {args.multistart}`, "
             f"{time.strftime('%Y-%m-%d %H:%M')}, {platform.processor() or platform.machine()}, "
             f"load average {load:.1f} at the start (2 cores).", "",
             "| scene | N | indices | starts (failed) | stopped by | cold solve | all N | ratio | budget 3(N+1) |",
             "|---|---:|---|---:|---|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['N']} | {r['indices']} | {r['starts']} ({r['failed']}) | "
                     f"{r['stopped_by']} | {r['cold_s'] * 1e3:.0f} ms | {r['wall_s']:.2f} s | {r['ratio']:.1f} | "
                     f"{r['budget']} |")
    lines += ["", "Where the time goes, in cold solves of the scene (cumulative: the own solves include the path's "
              "and the confirmations; the index includes the modes' eigen-solves):", "",
              "| scene | path solves | index | deflated Newton | own solves | all |", "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        c = r["cold_s"]
        lines.append(f"| {r['scene']} | {r['path_solves']} | {r['parts']['index'] / c:.1f} | "
                     f"{r['parts']['deflated Newton'] / c:.1f} | {r['parts']['own solves'] / c:.1f} | "
                     f"{r['ratio']:.1f} |")
    for r in rows:
        if "analytic_s" in r:
            lines += ["", f"{r['scene']}: {r['complete']}. The analytic enumeration itself took "
                      f"{r['analytic_s']:.2f} s ({r['analytic_s'] / r['cold_s']:.1f} cold solves)."]
    lines += ["", f"Dense multistart on the non-homogeneous column: {args.multistart} undeflated Newton solves from "
              "the straight state plus random combinations of its four lowest modes (amplitudes uniform in "
              f"[-3, 3]) found {len(ms)} distinct equilibria in {ms_wall:.1f} s; deflation found "
              f"{rows[-1]['N']}; equilibria of the multistart that deflation missed: {missed_by_deflation}.", ""]
    met = [r["scene"] for r in rows if r["ratio"] <= r["budget"]]
    lines += ["", "## The cost goal (issue 22: all N equilibria in <= 3 (N + 1) cold solves)", "",
              f"Met on: {', '.join(met) if met else 'none of these scenes'}. Where it is not, the profile above "
              "says why. The path (load or frustration) continues every branch at every value and counts "
              "its index there; the index on a path is an inertia count alone (one sparse LDL^T, "
              "strategy/deflation.py _path_index), the eigen-solves are left to the branches whose modes "
              "are perturbed along and to the final branches. Each failed deflated start costs ~10 "
              "deflated Newton iterations (a sparse LU each, ~1-2 cold solves). On the 3D birod the "
              "frustration path also locates each birth (6 bisections, a warm solve and an inertia count "
              "each) and walks born states in sub-steps. The analytic route of Sec. 7.3 stays far cheaper "
              "on the scenes it covers.", ""]
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
