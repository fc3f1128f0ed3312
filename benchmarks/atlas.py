#!/usr/bin/env python
"""Cost of a parameter atlas (issue 16), measured in one run. Not a test.

Run from anywhere: ``python benchmarks/atlas.py [--n 20] [--no-dask] [--out benchmarks/atlas.md]``.

Scene: configs/atlas-open-biring.yaml (the open inverted biring of Fig. 9B: uhat2 over the
modulus ratio Ep = E+/E-, 1e-3..1e3 log, and the glue distance a = 0.05..0.15), an n x n grid
(default 20 x 20 = 400 points). Both keys are NLP parameters. Measured:

  naive loop     the scene rebuilt per point (Scene.with_overrides + Problem + cold solve), what a
                 user's Python loop does; timed on every 10th point and scaled to the grid
  warm loop      one built Problem re-solved along the same chains, prob.solve(p, guess=previous)
                 in a plain loop: the floor an atlas can approach
  atlas cold     run_atlas(chain=False): one NLP, every point from the model's guess, serial
  atlas chained  run_atlas(): one NLP, warm starts along grid lines, serial
  2 processes    run_atlas(workers=2), spawn; wall time includes starting the workers
  Dask local     run_atlas(dask='local'), a LocalCluster of 2 processes x 1 thread (if installed)

and reports wall times, the ratios, NLPs built, median iterations, and the largest difference of
uhat2 between the engines' tables.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy

import numpy as np  # noqa: E402

from birod_ocp import Problem, load_scenes  # noqa: E402
from birod_ocp.atlas import atlas, run_atlas  # noqa: E402
from birod_ocp.colloc.transcription import Transcription  # noqa: E402
from birod_ocp.sweep.path import warm_guess  # noqa: E402

SCENE = ROOT / "configs" / "atlas-open-biring.yaml"
Q = ["reference_curvature_uhat2.mean"]
UHAT2 = Q[0]
K_STRETCH, K_BEND = 7.853981633974483e-3, 4.908738521234052e-6  # the plus rod's at Ep = 1


def naive(scene, points):
    t0 = time.perf_counter()
    n0 = Transcription.built
    for Ep, a in points:
        sc = scene.with_overrides([f"rods.plus.stiffness.stretch={K_STRETCH * Ep!r}",
                                   f"rods.plus.stiffness.bend={K_BEND * Ep!r}", f"attachment.distance={a!r}",
                                   "parameters=null"])
        res = Problem(sc).solve()
        assert res.success
    return time.perf_counter() - t0, Transcription.built - n0


def warm_loop(scene, plan):
    prob = Problem(scene, parameters=list(plan.param_keys))
    t0 = time.perf_counter()
    its = []
    for chain in plan.chains:
        prev = None
        for i in chain:
            p = dict(plan.points[i].values)
            res = prob.solve(p=p, guess=None if prev is None else warm_guess(prev.raw))
            its.append(res.iterations)
            prev = res if res.success else None
    return time.perf_counter() - t0, its


def solver_loop(scene, plan):
    """The same chains with the bare solver call (no re-validation of the values, no summary)."""
    prob = Problem(scene, parameters=list(plan.param_keys))
    t0 = time.perf_counter()
    for chain in plan.chains:
        prev = None
        for i in chain:
            pvec = prob.parameters(dict(plan.points[i].values))
            res = prob.solver.solve(pvec, prob.model.guess() if prev is None else warm_guess(prev.raw))
            prev = res if res.success else None
    return time.perf_counter() - t0


def cpu_seconds() -> float:
    """CPU time of this process and of its terminated children (the atlas' workers, once closed)."""
    import resource

    me, ch = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + ch.ru_utime + ch.ru_stime


def run(kind, scene, grid, **kw):
    c0, t0 = cpu_seconds(), time.perf_counter()
    res = run_atlas(scene, grid=grid, quantities=Q, **kw)
    wall = time.perf_counter() - t0
    CPU[kind] = cpu_seconds() - c0
    return wall, res


CPU = {}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20, help="grid points per key (n x n)")
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "atlas.md"))
    args = ap.parse_args()
    scene = load_scenes(SCENE)[0]
    n = args.n
    grid = [f"Ep=0.001:1000:{n}:log", f"attachment.distance=0.05:0.15:{n}"]
    load0 = os.getloadavg()
    plan = atlas(scene, grid=grid, quantities=Q).plan
    pts = [tuple(v for _, v in p.values) for p in plan.points]
    N = len(pts)

    t_naive, built_naive = naive(scene, pts[::10])
    t_naive *= N / len(pts[::10])
    t_warm, its_warm = warm_loop(scene, plan)
    t_solver = solver_loop(scene, plan)
    results = {}
    results["atlas cold"] = run("atlas cold", scene, grid, chain=False)
    results["atlas chained"] = run("atlas chained", scene, grid)
    results["2 processes"] = run("2 processes", scene, grid, workers=2)
    if not args.no_dask:
        try:
            import distributed  # noqa: F401
            results["Dask local (2 x 1)"] = run("Dask local (2 x 1)", scene, grid, dask="local")
        except ImportError:
            pass
    ref = results["atlas chained"][1]
    lines = [
        "# Atlas benchmark (issue 16)",
        "",
        f"Generated by `python benchmarks/atlas.py` ({time.strftime('%Y-%m-%d %H:%M')}); machine: {platform.machine()}, "
        f"nproc = {os.cpu_count()}, load average at start {load0[0]:.2f} / {load0[1]:.2f} / {load0[2]:.2f} "
        "(other jobs share the cores).",
        "",
        f"Scene `configs/atlas-open-biring.yaml` (planar open biring, Fig. 9B), grid {n} x {n} = {N} points: "
        "Ep = E+/E- = 1e-3..1e3 (log) x a = 0.05..0.15; both NLP parameters; quantity uhat2.",
        "",
        "| run | wall [s] | per point [ms] | CPU per point [ms] | NLPs built | median iterations | failed | max abs diff of uhat2 vs chained |",
        "|---|---|---|---|---|---|---|---|",
        f"| naive loop (rebuild + cold solve per point; every 10th point, scaled) | {t_naive:.2f} | "
        f"{1e3 * t_naive / N:.1f} | - | {N} ({built_naive} for {len(pts[::10])} points) | - | 0 | - |",
        f"| warm loop (one Problem, prob.solve(p, guess) along the chains) | {t_warm:.2f} | {1e3 * t_warm / N:.1f} | - | 1 | "
        f"{statistics.median(its_warm):g} | - | - |",
        f"| solver loop (the same, bare `prob.solver.solve`: no re-validation of the values, no summary) | "
        f"{t_solver:.2f} | {1e3 * t_solver / N:.1f} | - | 1 | - | - | - |",
    ]
    u_ref = ref.column(UHAT2)
    for name, (wall, res) in results.items():
        its = [r["iterations"] for r in res.rows if r["iterations"] is not None]
        diff = float(np.nanmax(np.abs(res.column(UHAT2) - u_ref)))
        lines.append(f"| {name} | {wall:.2f} | {1e3 * wall / N:.1f} | {1e3 * CPU[name] / N:.1f} | {res.stats['nlps_built']} | "
                     f"{statistics.median(its):g} | {res.stats['failed']} | {diff:.1e} |")
    w = {k: v[0] for k, v in results.items()}
    lines += [
        "",
        "Ratios (same run):",
        "",
        f"- naive loop / atlas chained: {t_naive / w['atlas chained']:.2f}",
        f"- atlas cold / atlas chained (serial): {w['atlas cold'] / w['atlas chained']:.2f}",
        f"- atlas chained per point / warm loop per point: {w['atlas chained'] / t_warm:.2f}",
        f"- speed-up, 2 processes vs serial chained: {w['atlas chained'] / w['2 processes']:.2f} (wall; "
        f"CPU per point {CPU['2 processes'] / CPU['atlas chained']:.2f}x serial's, worker start-up included: "
        f"on W idle cores the wall speed-up is about W / that)",
    ]
    if "Dask local (2 x 1)" in w:
        lines.append(f"- Dask local / 2 processes (wall): {w['Dask local (2 x 1)'] / w['2 processes']:.2f}")
    cold_its = [r["iterations"] for r in results["atlas cold"][1].rows]
    warm_its = [r["iterations"] for r in ref.rows if r["start"] == "warm"]
    lines += [f"- iterations per point: cold median {statistics.median(cold_its):g} (mean {np.mean(cold_its):.2f}), "
              f"warm median {statistics.median(warm_its):g} (mean {np.mean(warm_its):.2f})", ""]
    text = "\n".join(lines) + "\n"
    print(text)
    Path(args.out).write_text(text)


if __name__ == "__main__":
    main()
