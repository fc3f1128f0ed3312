#!/usr/bin/env python
"""Cost of a parameter atlas (issue 16), every target measured in one run (~4-6 min on 2 cores).
Not a test. Regenerates benchmarks/atlas.md.

Run from anywhere: ``python benchmarks/atlas.py [--quick] [--no-dask] [--out benchmarks/atlas.md]``
(--quick: 400 / 2,500 points instead of 1,000 / 10,000, for a smoke run; the targets need the
full sizes).

Scene: configs/atlas-open-biring.yaml (the open inverted biring of Fig. 9B, planar: uhat2 over the
modulus ratio Ep = E+/E-, 1e-3..1e3 log, and the glue distance a = 0.05..0.15); both keys are
NLP parameters; chains run along a. The machine may be shared, so the load average is printed
before and after each section, and compared runs are interleaved (A B A B) and the faster of
each pair kept (noise from other jobs only ever adds time).

Sections and the issue's targets:
  1. per point (400 points, serial): the chained atlas writing its table (out=DIR) against a plain
     loop re-solving one built Problem along the same chains, prob.solve(p, guess=previous), with
     the same solve options (stability off): target atlas <= 1.5x the loop. Also, for reference:
     the bare solver call, a loop rebuilding the scene per point (every 10th point, scaled) and
     the atlas with cold starts.
  2. speed-up (1,000 points): 2 local worker processes against serial, wall time with the workers'
     start-up: target >= 1.6x on 2 cores (0.8 W).
  3. Dask (1,000 points): a LocalCluster of 2 processes x 1 thread (`dask='local'`, its start-up
     included) against the 2-process pool: target within 20 %. Also: on an already running
     LocalCluster (its scheduler address; first use, so the workers import and build), which is
     how an HPC cluster is used.
  4. throughput (10,000 points, 2 local workers): target <= 2 minutes.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy

from birod_ocp import Problem, load_scenes  # noqa: E402
from birod_ocp.atlas import atlas, run_atlas  # noqa: E402
from birod_ocp.colloc.transcription import Transcription  # noqa: E402
from birod_ocp.result import warm_guess  # noqa: E402

SCENE = ROOT / "configs" / "atlas-open-biring.yaml"
Q = ["reference_curvature_uhat2.mean"]
UHAT2 = Q[0]
K_STRETCH, K_BEND = 7.853981633974483e-3, 4.908738521234052e-6  # the plus rod's at Ep = 1
LOG = []


def load() -> str:
    a = os.getloadavg()
    return f"{a[0]:.2f} / {a[1]:.2f} / {a[2]:.2f}"


def note(text):
    print(text, flush=True)
    LOG.append(text)


def grid(n_E, n_a):
    return [f"Ep=0.001:1000:{n_E}:log", f"attachment.distance=0.05:0.15:{n_a}"]


def naive(scene, points):
    t0 = time.perf_counter()
    n0 = Transcription.built
    for Ep, a in points:
        sc = scene.with_overrides([f"rods.plus.stiffness.stretch={K_STRETCH * Ep!r}",
                                   f"rods.plus.stiffness.bend={K_BEND * Ep!r}", f"attachment.distance={a!r}",
                                   "parameters=null", "solve.stability=off"])
        res = Problem(sc).solve()
        assert res.success
    return time.perf_counter() - t0, Transcription.built - n0


def warm_loop(prob, plan, bare=False):
    """One built Problem re-solved along the atlas' chains (bare: the solver call alone, no
    re-validation of the values and no summary)."""
    its = []
    t0 = time.perf_counter()
    for chain in plan.chains:
        prev = None
        for i in chain:
            p = dict(plan.points[i].values)
            guess = None if prev is None else warm_guess(prev.raw)
            if bare:
                res = prob.solver.solve(prob.parameters(p), prob.model.guess() if guess is None else guess)
            else:
                res = prob.solve(p=p, guess=guess)
                its.append(res.iterations)
            prev = res if res.success else None
    return time.perf_counter() - t0, its


def atlas_run(scene, g, **kw):
    """(wall s, AtlasResult) of run_atlas writing its table to a fresh directory."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        res = run_atlas(scene, grid=g, quantities=Q, out=d, **kw)
        return time.perf_counter() - t0, res


def pairs(a, b, reps=2):
    """Interleaved A B A B ...: ([wall A], [wall B], last result A, last result B)."""
    ta, tb, ra, rb = [], [], None, None
    for _ in range(reps):
        t, ra = a()
        ta.append(t)
        t, rb = b()
        tb.append(t)
    return ta, tb, ra, rb


def verdict(ok: bool) -> str:
    return "**met**" if ok else "**not met**"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller atlases (smoke run; targets need the full sizes)")
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "atlas.md"))
    args = ap.parse_args()
    scene = load_scenes(SCENE)[0]
    t_start = time.perf_counter()
    n1k = (20, 20) if args.quick else (40, 25)
    n10k = (50, 50) if args.quick else (100, 100)
    results, targets = [], []
    note(f"load average at start: {load()}")

    # 1. per point -------------------------------------------------------------------------
    g400 = grid(20, 20)
    at = atlas(scene, grid=g400, quantities=Q)
    plan, N = at.plan, len(at.plan.points)
    prob = Problem(at.scene, parameters=list(plan.param_keys))  # the atlas' scene: stability off
    prob.solve(p=dict(plan.points[0].values))  # first-call costs out of the loop
    t_naive, built = naive(scene, [tuple(v for _, v in p.values) for p in plan.points[::10]])
    t_naive *= N / len(plan.points[::10])
    t_bare, _ = warm_loop(prob, plan, bare=True)
    t_cold, r_cold = atlas_run(scene, g400, chain=False)
    ta, tw, r_at, its = pairs(lambda: atlas_run(scene, g400), lambda: warm_loop(prob, plan))
    t_at, t_warm = min(ta), min(tw)
    ratio = t_at / t_warm
    note(f"1. per point ({N} points): atlas {[round(t, 2) for t in ta]} s, warm loop {[round(t, 2) for t in tw]} s; "
         f"load {load()}")
    results += [
        ("warm loop: one Problem, prob.solve(p, guess) along the chains", t_warm, N, 1, statistics.median(its), "-"),
        ("bare solver loop: prob.solver.solve (no value re-validation, no summary)", t_bare, N, 1, "-", "-"),
        ("naive loop: scene rebuilt + cold solve per point (every 10th point, scaled)", t_naive, N,
         f"{N} ({built} for {len(plan.points[::10])})", "-", "-"),
        ("atlas, serial, cold starts (chain: false)", t_cold, N, r_cold.stats["nlps_built"],
         statistics.median(r["iterations"] for r in r_cold.rows), r_cold.stats["failed"]),
        ("atlas, serial, chained (writes its table)", t_at, N, r_at.stats["nlps_built"],
         statistics.median(r["iterations"] for r in r_at.rows), r_at.stats["failed"]),
    ]
    targets.append(("per-point cost <= 1.5x a warm re-solve of a built Problem",
                    f"{1e3 * t_at / N:.1f} ms vs {1e3 * t_warm / N:.1f} ms: {ratio:.2f}x", ratio <= 1.5))
    u_ref = {r["id"]: r[UHAT2] for r in r_at.rows}

    # 2. speed-up of 2 local processes on 1,000 points ----------------------------------------
    g1k = grid(*n1k)
    M = n1k[0] * n1k[1]
    ts, tp, r_s, r_p = pairs(lambda: atlas_run(scene, g1k), lambda: atlas_run(scene, g1k, workers=2))
    speed = min(ts) / min(tp)
    t_up, _ = atlas_run(scene, ["Ep=1:2:2", "attachment.distance=0.1:0.1:1"], workers=2)  # 2 workers, 1 point each
    speed_steady = min(ts) / max(min(tp) - t_up, 1e-9)
    note(f"2. speed-up ({M} points): serial {[round(t, 2) for t in ts]} s, 2 processes {[round(t, 2) for t in tp]} s; "
         f"load {load()}")
    results += [(f"atlas, serial, chained ({M} points)", min(ts), M, r_s.stats["nlps_built"],
                 statistics.median(r["iterations"] for r in r_s.rows), r_s.stats["failed"]),
                (f"atlas, 2 local processes ({M} points, start-up included)", min(tp), M, r_p.stats["nlps_built"],
                 statistics.median(r["iterations"] for r in r_p.rows), r_p.stats["failed"])]
    targets.append((f"speed-up of 2 local workers >= 1.6x on 2 cores ({M} points)",
                    f"{speed:.2f}x ({min(ts):.2f} s -> {min(tp):.2f} s, the workers' start-up included; without "
                    f"it, {t_up:.2f} s measured as a 2-point atlas on 2 workers: {speed_steady:.2f}x)", speed >= 1.6))
    same = max(abs(a[UHAT2] - b[UHAT2]) for a, b in zip(r_s.rows, r_p.rows))

    # 3. Dask ----------------------------------------------------------------------------------
    if not args.no_dask:
        try:
            import distributed  # noqa: F401
        except ImportError:
            note("3. Dask: not installed (pip install '.[dask]'), skipped")
        else:
            tq, td, r_q, r_d = pairs(lambda: atlas_run(scene, g1k, workers=2),
                                     lambda: atlas_run(scene, g1k, dask="local"))
            from distributed import LocalCluster

            from birod_ocp.threads import PINNED_ENV, pinned_env

            t0 = time.perf_counter()
            with pinned_env():
                cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                       env=dict(PINNED_ENV))
            t_cluster = time.perf_counter() - t0
            try:
                t_run, r_run = atlas_run(scene, g1k, dask=cluster.scheduler_address)
            finally:
                cluster.close()
            rel = min(td) / min(tq)
            note(f"3. Dask ({M} points): pool {[round(t, 2) for t in tq]} s, Dask local {[round(t, 2) for t in td]} s, "
                 f"running cluster {t_run:.2f} s (its start {t_cluster:.2f} s); load {load()}")
            results += [(f"atlas, Dask LocalCluster 2 x 1 ({M} points, cluster start-up included)", min(td), M,
                         r_d.stats["nlps_built"], statistics.median(r["iterations"] for r in r_d.rows),
                         r_d.stats["failed"]),
                        (f"atlas, Dask, an already running LocalCluster 2 x 1 ({M} points; its start {t_cluster:.1f} s "
                         "not included)", t_run, M, r_run.stats["nlps_built"],
                         statistics.median(r["iterations"] for r in r_run.rows), r_run.stats["failed"])]
            targets.append((f"Dask LocalCluster within 20 % of the local pool ({M} points)",
                            f"{rel:.2f}x the pool's wall time ({min(tq):.2f} s -> {min(td):.2f} s, cluster start-up "
                            f"included; on a running cluster {t_run / min(tq):.2f}x); {r_d.stats['tasks']} Dask tasks "
                            f"(a chain each)", rel <= 1.2))
            same = max(same, max(abs(a[UHAT2] - b[UHAT2]) for a, b in zip(r_s.rows, r_d.rows)))

    # 4. 10,000 points on 2 workers ------------------------------------------------------------
    g10k = grid(*n10k)
    K = n10k[0] * n10k[1]
    t10, r10 = atlas_run(scene, g10k, workers=2)
    note(f"4. throughput ({K} points, 2 processes): {t10:.1f} s; load {load()}")
    results.append((f"atlas, 2 local processes ({K} points)", t10, K, r10.stats["nlps_built"],
                    statistics.median(r["iterations"] for r in r10.rows), r10.stats["failed"]))
    targets.append((f"{K}-point planar atlas <= 2 minutes on 2 cores", f"{t10:.1f} s ({K / t10:.0f} points/s)",
                    t10 <= 120 and K >= 10000))

    total = time.perf_counter() - t_start
    lines = [
        "# Atlas benchmark (issue 16)",
        "",
        f"Generated by `python benchmarks/atlas.py{' --quick' if args.quick else ''}` "
        f"({time.strftime('%Y-%m-%d %H:%M')}, {total:.0f} s); machine: {platform.machine()}, nproc = {os.cpu_count()}. "
        "Load average (1 / 5 / 15 min) during the run:",
        "",
        *[f"- {t}" for t in LOG],
        "",
        "Scene `configs/atlas-open-biring.yaml` (planar open biring, Fig. 9B): Ep = E+/E- = 1e-3..1e3 (log) x "
        "a = 0.05..0.15, both NLP parameters, chains along a; quantity uhat2. Compared runs were interleaved "
        "(A B A B) and the faster of each kept; the atlases write their table (CSV, Parquet when installed, "
        "points.jsonl, chain states) to a temporary directory. NLPs built 0: the serial engine reused the NLP "
        "it built for the same atlas earlier in this process.",
        "",
        "## Targets",
        "",
        "| target | measured | |",
        "|---|---|---|",
        *[f"| {name} | {val} | {verdict(ok)} |" for name, val, ok in targets],
        "",
        "## Runs",
        "",
        "| run | wall [s] | points | per point [ms] | NLPs built | median Newton iterations | failed |",
        "|---|---|---|---|---|---|---|",
        *[f"| {name} | {wall:.2f} | {n} | {1e3 * wall / n:.2f} | {built} | {its} | {failed} |"
          for name, wall, n, built, its, failed in results],
        "",
        f"- chained vs cold starts (serial, {N} points): {t_cold / t_at:.2f}x faster; naive rebuild loop / chained: "
        f"{t_naive / t_at:.2f}x",
        f"- largest |uhat2| difference between the engines' tables: {same:.1e} (serial, processes, Dask)",
        f"- the 400-point serial atlas vs its own first pass: max |uhat2| difference "
        f"{max(abs(r[UHAT2] - u_ref[r['id']]) for r in r_at.rows):.1e}",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    Path(args.out).write_text(text)


if __name__ == "__main__":
    main()
