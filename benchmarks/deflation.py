#!/usr/bin/env python
"""What finding every equilibrium costs (issue 22), measured in one run. Not a test.

    python benchmarks/deflation.py [--reps 3] [--multistart 200]

For each scene: N (the equilibria deflation finds), the starts it spent and how many failed,
its wall time against one cold solve of the same built Problem as `birod solve` runs it
(`Problem.solve_scene_settings()`: the scene's solve block, its error estimate -- halving by
default -- included, as every equilibrium the search reports carries it; median of --reps) and the issue's budget
3 (N + 1) cold solves. The ratio is the median over --reps fresh builds of the scene (each: its
cold solve, then the whole search, everything included: index, modes, confirmations, the scene's
error estimate of each branch), timed without a profiler; a separate profiled run gives the
shares of its parts. Which route found each equilibrium (the cold start, deflated starts at the
loads, the load path, mirror images, the frustration path) and the Morse count are listed.
Scenes: the sliding-clamped column at c = P L^2 / (pi^2 K) = 10 (n = 3:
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
from birod_ocp.strategy.deflation import SAME_BRANCH, Deflation, DeflatedNewton, modes_of  # noqa: E402
from birod_ocp.strategy.loaded import _load_path  # noqa: E402
from birod_ocp.strategy.born import born_branches  # noqa: E402
from birod_ocp.accuracy.estimate import halving_estimate  # noqa: E402

# where a search spends its time (cumulative, cProfile): (label, function)
PARTS = [("index", Problem.assess_stability), ("deflated Newton", DeflatedNewton.solve), ("own solves", Solver.solve),
         ("error estimates", halving_estimate), ("load path", _load_path), ("born route", born_branches)]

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
    """One cold solve as `birod solve` runs it (Problem.solve_scene_settings: the scene's solve block,
    its error estimate included, as each equilibrium the search reports carries it), median of reps."""
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        prob.solve_scene_settings()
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


def route(found_by: str) -> str:
    """Which route found a branch (strategy/deflation.py found_by)."""
    if found_by == "cold start":
        return "cold start"
    if found_by.startswith("mirror image"):
        return "mirror image"
    if found_by.startswith("loads x"):
        return "load path"
    if found_by.startswith("frustration path: born"):
        return "born route"
    if found_by.startswith("frustration"):
        return "frustration path"
    return "deflated start"


def measure(name, make, reps, check=False):
    """The row of one scene: `make()` builds it afresh (its cold solve, then the search; median
    ratio over `reps` builds, or one with `check`: deflation alone and the analytic enumeration)."""
    runs = []
    for _ in range(reps):
        prob = make()
        tc = cold_time(prob, 3)
        t0 = time.perf_counter()
        if check:  # deflation alone, then the analytic enumeration (timed apart: the cross-check's cost)
            cc = cross_check(prob)
            branches, report = cc.deflated, cc.report
            wall = time.perf_counter() - t0
            t1 = time.perf_counter()
            prob.spec.branches.enumerate(prob)
            analytic = time.perf_counter() - t1
            wall -= analytic  # cross_check ran the enumeration too
        else:
            branches, report = prob.solve_all()
            wall = time.perf_counter() - t0
            analytic = None
        runs.append((wall / tc, tc, wall, branches, report, analytic))
    runs.sort(key=lambda r: r[0])
    ratio, tc, wall, branches, report, analytic = runs[len(runs) // 2]
    born = report.get("born") or {}
    prob = make()  # the profile: a run of its own (cProfile slows Python; its shares scale to `wall`)
    cold_time(prob, 1)
    _, pwall, parts = _profiled((lambda: cross_check(prob)) if check else prob.solve_all)
    parts = {k: v / pwall * wall for k, v in parts.items()}
    n = len(branches)
    routes = {}
    for b in branches:
        routes[route(b.found_by)] = routes.get(route(b.found_by), 0) + 1
    row = {"scene": name, "N": n, "indices": sorted(b.index for b in branches), "starts": report["starts_tried"],
           "failed": report["failed"], "stopped_by": report["stopped_by"], "cold_s": tc, "wall_s": wall,
           "ratio": ratio, "ratios": [r[0] for r in runs], "budget": 3 * (n + 1), "branches": branches,
           "parts": parts, "path_solves": len(report["load_path"]), "complete": report["complete"],
           "routes": routes, "count": report.get("count"), "born": born}
    if check:
        row["analytic_s"] = analytic
    return row


def multistart(prob, count: int, seed: int = 0):
    """Distinct converged equilibria of `count` undeflated solves from random mode combinations."""
    rng = np.random.default_rng(seed)
    base = prob.solve()
    x0 = np.asarray(base.raw["x"], float)
    modes = modes_of(prob, base, 4)[:4]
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
    arch = ROOT / "configs" / "sweep-snap-arch.yaml"
    rows = [measure("column, end angle held, c = 10 (n = 3)", lambda: column(10.0), args.reps),
            measure("snap-through arch, t = 1 (configs/sweep-snap-arch.yaml)",
                    lambda: Problem(load_scenes(arch, overrides=["growth.time=1.0"])[0]), args.reps)]
    for mesh in (20, 60):  # 20: the mesh of tests/test_deflation_3d.py; 60: the config's own
        rows.append(measure(f"Fig. 15 birod, {mesh} intervals, deflation alone",
                            lambda: Problem(load_scenes(ROOT / "configs" / "fig15-16-large-u2.yaml",
                                                        overrides=[f"solve.intervals={mesh}"])[0]),
                            args.reps, check=True))
    rows.append(measure("Fig. 17 birod, 60 intervals, deflation alone",
                        lambda: Problem(load_scenes(ROOT / "configs" / "fig17-18-large-g.yaml",
                                                    overrides=["solve.deflation.max_branches=24"])[0]),
                        args.reps, check=True))
    rows.append(measure("non-homogeneous column (bend 0.01 (1 + 2 s0)), c = 6",
                        lambda: column(6.0, "'0.01*(1 + 2*s0)'"), args.reps))
    graded = column(6.0, "'0.01*(1 + 2*s0)'")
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
             "| scene | N | indices | starts (failed) | stopped by | cold solve | all N | ratio (runs) "
             "| budget 3(N+1) |",
             "|---|---:|---|---:|---|---:|---:|---:|---:|"]
    for r in rows:
        runs = ", ".join(f"{x:.1f}" for x in r["ratios"])
        lines.append(f"| {r['scene']} | {r['N']} | {r['indices']} | {r['starts']} ({r['failed']}) | "
                     f"{r['stopped_by']} | {r['cold_s'] * 1e3:.0f} ms | {r['wall_s']:.2f} s | {r['ratio']:.1f} "
                     f"({runs}) | {r['budget']} |")
    lines += ["", "Which route found each equilibrium (strategy/deflation.py found_by), and the Morse count "
              "sum (-1)^index (1 for a complete set of nondegenerate equilibria of an energy bounded below on a "
              "contractible space: a check, never a proof):", "",
              "| scene | cold start | deflated starts | load path | mirror images | born route | frustration path "
              "| Morse count |",
              "|---|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        k = r["routes"]
        cnt = r["count"] or {}
        lines.append(f"| {r['scene']} | {k.get('cold start', 0)} | {k.get('deflated start', 0)} | "
                     f"{k.get('load path', 0)} | {k.get('mirror image', 0)} | {k.get('born route', 0)} | "
                     f"{k.get('frustration path', 0)} | "
                     f"{cnt.get('morse_sum')} ({'consistent' if cnt.get('consistent') else 'off'}) |")
    lines += ["", "Where the time goes, in cold solves of the scene (cumulative, from a profiled run scaled to the "
              "timed one: the own solves include the path's, the confirmations and the error estimates' fine "
              "solves; the index includes the modes' eigen-solves; the load path includes its confirmations):", "",
              "| scene | path solves | index | deflated Newton | own solves | error estimates | load path "
              "| born route | all |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        c, q = r["cold_s"], r["parts"]
        lines.append(f"| {r['scene']} | {r['path_solves']} | {q['index'] / c:.1f} | {q['deflated Newton'] / c:.1f} | "
                     f"{q['own solves'] / c:.1f} | {q['error estimates'] / c:.1f} | {q['load path'] / c:.1f} | "
                     f"{q['born route'] / c:.1f} | {r['ratio']:.1f} |")
    for r in rows:
        if "analytic_s" in r:
            lines += ["", f"{r['scene']}: {r['complete']}. The analytic enumeration itself took "
                      f"{r['analytic_s']:.2f} s ({r['analytic_s'] / r['cold_s']:.1f} cold solves)."]
        born = r["born"]
        if born.get("grid"):
            sw = born["branches"]
            primary = [b for b in sw if not b["secondary"]]
            state = "complete" if born.get("complete") else "incomplete: the full frustration path ran"
            index = " -> ".join(str(g["index"]) for g in born["grid"])
            values = ", ".join(f"{g['lam']:.4g}" for g in born["grid"])
            births = ", ".join(f"{b['born_at']:.4g}" if b['born_at'] is not None else "-" for b in primary)
            reached = sum(b["outcome"] == "reached lam = 1" for b in sw if b["secondary"])
            lines += ["", f"{r['scene']}, the born route ({state}): the planar state's index {index} at lam_u = "
                      f"{values}; {len(primary)} crossings switched onto (born at lam_u = {births}), "
                      f"{sum(b['arclength_steps'] for b in sw)} arclength steps in all, {len(sw) - len(primary)} "
                      f"secondary switches where a born branch's det g_V changed sign ({reached} reached a state)."]
    lines += ["", f"Dense multistart on the non-homogeneous column: {args.multistart} undeflated Newton solves from "
              "the straight state plus random combinations of its four lowest modes (amplitudes uniform in "
              f"[-3, 3]) found {len(ms)} distinct equilibria in {ms_wall:.1f} s; deflation found "
              f"{rows[-1]['N']}; equilibria of the multistart that deflation missed: {missed_by_deflation}.", ""]
    met = [r["scene"] for r in rows if r["ratio"] <= r["budget"]]
    lines += ["", "## The cost goal (issue 22: all N equilibria in <= 3 (N + 1) cold solves)", "",
              f"Met on: {', '.join(met) if met else 'none of these scenes'}. Under loads the search starts at the "
              "loads: the cold start there, then the pairs born from it along its unstable modes (from the last "
              "born, the nearest; a state found is matched to the mode it projects on, and that mode is not "
              "started again), their mirror images y -> -y solved from the image of the point (a symmetric "
              "planar scene), and the load path only for the crossings whose pair was not reached (the "
              "column's first pair, a near-loop at these loads): the first root's branch continued with its "
              "index counted by inertia where det J changed sign, each missing pair searched near its birth "
              "and continued by secant steps. Mode starts give up when the deflated residual stagnates "
              "(3 iterations without a 10% fall). Each equilibrium's own confirming solve (its stability "
              "block and the scene's halving error estimate, a solve on twice the intervals) costs ~1.5-2 cold "
              "solves by itself, of the ~3 per equilibrium the budget allows. Without loads (Figs. 15, 17) the "
              "born route (strategy/born.py): the cold start is the planar state at lam_u = 1; its crossings along "
              "the frustration path are found on the path's grid (downwards, bisected to one per bracket), each "
              "switched onto by a bordered Newton at a fixed amplitude along the new mode with lam_u free, the "
              "born branch walked to lam_u = 1 by pseudo-arclength (a chord corrector: one LU per step), one of "
              "each mirror pair (theta -> -theta: its image solved). The full frustration path (every branch "
              "continued at every value, births by bisection and mode starts: 299 / 321 cold solves for Fig. 15 "
              "before) runs only where the born route is incomplete.", ""]
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
