#!/usr/bin/env python
"""Figures for the issue-7 note (growth-time sweeps), measured in one run. Not a test.

Run from anywhere: ``python benchmarks/sweep_cost.py [--reps 3] [--skip-3d]``. Prints:

1. the detected bifurcation values: the 3D pitchfork sweep (configs/sweep-pitchfork-3d.yaml,
   g = 1..5, both helical branches) against g* = 2 + sqrt(3) (7.9)/E9, and the planar sweeps
   (sweep-buckling: branch point vs t* = 4 pi^2 K / (k c); sweep-snap-arch: folds);
2. the median solver iterations per warm-started step of every sweep (steps after the first);
3. the wall time of the 100-step bimetal sweep (configs/sweep-bimetal.yaml, dT = 0..200)
   relative to one cold solve of the same scene: Problem built from scratch and solved from the
   default guess (best of --reps), both at the scene's start (dT = 0) and at its end (dT = 200);
4. the cost of one step of that sweep against its Newton solve (issue 15 item 2: goal <= 2x),
   with solve.stability off and on, in fresh subprocesses interleaved over --reps, for this tree
   and every --tree (e.g. an export of main), and where a step's time goes (cProfile, off).

5. (``--jacobians``) the continuation kernels' Jacobians (continuation/path.py jacobians: G_V and
   dg/dlam) in a natural and an arclength sweep of a planar and a 3D scene, in fresh subprocesses
   interleaved over --reps, for this tree and every --tree: wall time per step and in total, the
   time inside path.jacobians, and whether the points and branch events are the same; 5b. one
   path.jacobians call against the DM route it replaced on the 3D scene at 20 .. 800 intervals.

``--only-steps`` runs section 4 alone, ``--only-jacobians`` section 5 alone. Results:
benchmarks/sweep_cost.md (this run's output).
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import logging
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, os.environ.get("BIROD_TREE", str(ROOT)))  # the working tree (or section 4's --tree)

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


STEP_PARTS = {  # where a sweep step's time goes: cumulative cProfile time of these functions
    "Newton solve (colloc Solver.solve, incl. result)": "colloc/solve.py:Solver.solve",
    "  Newton's iterations (NewtonSystem.solve)": "colloc/newton.py:NewtonSystem.solve",
    "  result checks (make_result: residuals, error estimate, the probes' samples)":
        "colloc/solve.py:Solver.make_result",
    "    the one evaluation (Solver.evaluate; the summary's and balance's samples included)":
        "colloc/solve.py:Solver.evaluate",
    "model summary": "summary",
    "balance check (models/balance.physical_check)": "models/balance.py:physical_check",
    "stability index (Problem.assess_stability)": "problem.py:Problem.assess_stability",
    "re-validation (Problem.check_values)": "problem.py:Problem.check_values",
    "determinant test (continuation/natural.det_test)": "continuation/natural.py:det_test",
}


def step_cost_child(stability: str, profile: bool) -> dict:
    """In this process (the tree on sys.path): the 100-step bimetal sweep after a warm-up run; wall
    time per step and the Newton time per step (SolveResult.timing solve_s of the steps)."""
    sc = scene("sweep-bimetal", f"solve.stability={stability}")
    run_sweep(sc)  # warm: CasADi Functions, caches, imports
    t0 = time.perf_counter()
    res = run_sweep(sc)
    wall = time.perf_counter() - t0
    steps = [s for s in res.steps[1:] if s.result is not None]
    newton = float(np.mean([s.result.timing["solve_s"] for s in steps]))
    out = {"wall_per_step": wall / len(res.steps), "newton_per_step": newton, "steps": len(res.steps)}
    if profile:
        import cProfile
        import pstats

        pr = cProfile.Profile()
        pr.enable()
        run_sweep(sc)
        pr.disable()
        st = pstats.Stats(pr).stats  # (file, line, function) -> (cc, nc, tottime, cumtime, callers)

        def cum(where):
            path, _, fn = where.rpartition(":")
            fn = fn.split(".")[-1]
            return sum(v[3] for k, v in st.items()
                       if k[2] == fn and (k[0].endswith(path) if path else "/models/" in k[0]))

        total = cum("sweep/api.py:run_sweep")
        parts = {label: cum(where) / total for label, where in STEP_PARTS.items()}
        out["parts"] = parts
    return out


JAC_SWEEPS = {  # section 5: label -> (config, run_sweep overrides)
    "planar natural (sweep-buckling)": ("sweep-buckling", {}),
    "planar arclength (sweep-snap-arch)": ("sweep-snap-arch", {}),
    "3D natural (sweep-pitchfork-3d)": ("sweep-pitchfork-3d", {}),
    "3D arclength (sweep-pitchfork-3d, method arclength)": ("sweep-pitchfork-3d",
                                                            {"method": "arclength", "switch_branches": False}),
}


def jacobian_child(label: str, points: str) -> dict:
    """In this process: one sweep of JAC_SWEEPS[label] (the first in the process: every Function
    built on first use is built in it), its points' x saved to `points` (.npz); wall time, steps,
    events and the time inside ParameterPath.jacobians (wrapped here)."""
    from birod_ocp.continuation.path import ParameterPath

    name, kw = JAC_SWEEPS[label]
    inner = ParameterPath.jacobians
    spent = [0.0, 0]

    def timed(self, x, lam):
        t0 = time.perf_counter()
        try:
            return inner(self, x, lam)
        finally:
            spent[0] += time.perf_counter() - t0
            spent[1] += 1

    ParameterPath.jacobians = timed
    sc = scene(name)
    t0 = time.perf_counter()
    res = run_sweep(sc, **kw)
    wall = time.perf_counter() - t0
    np.savez(points, *[np.asarray(s.result.raw["x"], float) for s in res.steps])
    return {"wall": wall, "steps": len(res.steps), "status": res.status, "jac_s": spent[0], "jac_calls": spent[1],
            "points": [(s.branch, s.parameter) for s in res.steps],
            "events": [(e["type"], e["parameter"]) for e in res.events if "parameter" in e]}


def same_sweep(a: dict, b: dict, rtol: float = 1e-8) -> bool:
    """The same (branch, parameter) of every point and the same events (types; parameters to rtol)."""
    pa, pb, ea, eb = a["points"], b["points"], a["events"], b["events"]
    return (len(pa) == len(pb) and [p[0] for p in pa] == [p[0] for p in pb]
            and np.allclose([p[1] for p in pa], [p[1] for p in pb], rtol=rtol, atol=0)
            and [e[0] for e in ea] == [e[0] for e in eb]
            and np.allclose([e[1] for e in ea], [e[1] for e in eb], rtol=rtol, atol=0))


def _child(tree, call: str) -> dict:
    """The JSON `call` (an expression of this module, as b) prints, run in a fresh interpreter on
    `tree`'s birod_ocp (checked: the child imports that tree's, not the editable install)."""
    code = (f"import sys, json; sys.path.insert(0, {str(ROOT / 'benchmarks')!r}); "
            f"import sweep_cost as b; import birod_ocp; assert birod_ocp.__file__.startswith({str(tree)!r}); "
            f"print(json.dumps({call}))")
    env = {**os.environ, "PYTHONPATH": str(tree), "BIROD_TREE": str(tree)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True,
                         cwd=tempfile.gettempdir()).stdout.strip().splitlines()[-1]
    return json.loads(out)


def jacobian_costs(trees, reps):
    """Section 5: the sweeps of JAC_SWEEPS per tree, interleaved subprocesses."""
    runs = {(t, lab): [] for t in trees for lab in JAC_SWEEPS}
    pts = {}
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(reps):
            for lab in JAC_SWEEPS:
                for i, t in enumerate(trees):
                    npz = str(Path(tmp) / f"{i}-{list(JAC_SWEEPS).index(lab)}.npz")
                    runs[t, lab].append(_child(t, f"b.jacobian_child({lab!r}, {npz!r})"))
                    with np.load(npz) as z:
                        pts[t, lab] = [z[f"arr_{k}"] for k in range(len(z.files))]
    print(f"5. path.jacobians in natural and arclength sweeps ({reps} interleaved fresh subprocesses per tree; "
          f"load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after; medians)")
    print("   | sweep | tree | steps | wall s | ms per step | in path.jacobians: calls, ms | same points "
          "and events as this tree (max abs dx) |")
    print("   |---|---|---|---|---|---|---|")
    for lab in JAC_SWEEPS:
        ref = runs[ROOT, lab][0]
        for t in trees:
            r = runs[t, lab]
            wall = np.median([x["wall"] for x in r])
            jac = np.median([x["jac_s"] for x in r])
            n = r[0]["steps"]
            same = "-"
            if t != ROOT:
                a, b = pts[ROOT, lab], pts[t, lab]
                dx = (max((float(np.abs(u - v).max()) for u, v in zip(a, b)), default=0.0)
                      if len(a) == len(b) else np.inf)
                same = f"{'yes' if same_sweep(r[0], ref) else 'NO'} ({dx:.1e})"
            print(f"   | {lab} | {'this tree' if t == ROOT else t} | {n} | {wall:.2f} | {1e3 * wall / n:.1f} | "
                  f"{r[0]['jac_calls']}, {1e3 * jac:.0f} | {same} |")
    for t in trees[1:]:
        for lab in JAC_SWEEPS:
            a, b = ({k: np.median([x[k] for x in runs[tt, lab]]) for k in ("wall", "jac_s")} for tt in (ROOT, t))
            print(f"   {lab}: this tree / {t}: wall {a['wall'] / b['wall']:.2f}, "
                  f"in path.jacobians {a['jac_s'] / max(b['jac_s'], 1e-12):.2f}")


def jacobian_calls(reps: int, intervals=(20, 200, 800)):
    """Section 5b, in this process: one path.jacobians call against the DM route it replaced
    (equality_jacobian's DMs converted as the kernels did: to_matrix, np.array(GP.full())) on the
    3D pitchfork scene at a few meshes, best of `reps`; the first call (its Functions built) apart."""
    from birod_ocp.continuation.linalg import to_matrix
    from birod_ocp.continuation.path import ParameterPath

    print("5b. one path.jacobians call on the 3D pitchfork scene (sweep-pitchfork-3d at g = 1, its solution): "
          f"best of {reps}, ms")
    print("   | intervals | unknowns | DM route: build + first call | later call | new: first call | later call |")
    print("   |---|---|---|---|---|---|")
    for n in intervals:
        prob = Problem(scene("sweep-pitchfork-3d", f"solve.intervals={n}"))
        x = prob.solve().raw["x"]
        path = ParameterPath(prob, "t")
        p = path.p_vector(1.0)

        def dm():
            GV, GP = prob.solver.tr.equality_jacobian()(x, p)
            return to_matrix(GV), np.array(GP.full(), float)[:, path.index]

        def best(f):
            out = []
            for _ in range(reps):
                t0 = time.perf_counter()
                f()
                out.append(time.perf_counter() - t0)
            return 1e3 * min(out)

        t0 = time.perf_counter()
        dm()
        dm_first = 1e3 * (time.perf_counter() - t0)
        t0 = time.perf_counter()
        path.jacobians(x, 1.0)
        new_first = 1e3 * (time.perf_counter() - t0)
        print(f"   | {n} | {prob.solver.tr.nv} | {dm_first:.1f} | {best(dm):.1f} | {new_first:.1f} | "
              f"{best(lambda: path.jacobians(x, 1.0)):.2f} |")


def step_costs(trees, reps):
    """Section 4: per-step cost, interleaved subprocesses per tree and stability setting."""
    runs = {(t, st): [] for t in trees for st in ("off", "on")}
    load0 = os.getloadavg()[0]
    for rep in range(reps):
        for t in trees:
            for st in ("off", "on"):
                runs[t, st].append(_child(t, f"b.step_cost_child({st!r}, {rep == 0 and st == 'off'!r})"))
    print(f"4. one step of the 100-step bimetal sweep vs its Newton solve ({reps} interleaved subprocess runs; "
          f"load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after)")
    print("   | tree | solve.stability | ms per step | Newton ms per step | step / Newton |")
    print("   |---|---|---|---|---|")
    for t in trees:
        for st in ("off", "on"):
            r = runs[t, st]
            w = np.median([x["wall_per_step"] for x in r])
            n = np.median([x["newton_per_step"] for x in r])
            ratio = np.median([x["wall_per_step"] / x["newton_per_step"] for x in r])
            print(f"   | {'this tree' if t == ROOT else t} | {st} | {1e3 * w:.1f} | {1e3 * n:.2f} | {ratio:.1f} |")
    for t in trees:
        parts = runs[t, "off"][0].get("parts")
        if parts:
            print(f"   where a step goes ({'this tree' if t == ROOT else t}, stability off, cProfile cumulative "
                  "shares of the sweep; profiling inflates the Python-heavy parts):")
            for label, share in parts.items():
                print(f"     {label}: {100 * share:.0f} %")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3, help="repetitions of the cold solves (best of) and of section 4")
    ap.add_argument("--skip-3d", action="store_true", help="skip the 3D pitchfork sweep (about a minute)")
    ap.add_argument("--only-steps", action="store_true", help="section 4 only")
    ap.add_argument("--jacobians", action="store_true", help="also section 5 (path.jacobians in sweeps)")
    ap.add_argument("--only-jacobians", action="store_true", help="section 5 only")
    ap.add_argument("--tree", action="append", default=[], help="another source tree for section 4 (repeatable)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "sweep_cost.md"))
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    buf = io.StringIO()

    class Tee(io.TextIOBase):
        def write(self, s):
            sys.__stdout__.write(s)
            return buf.write(s)

    with contextlib.redirect_stdout(Tee()):
        print("# Sweep cost (benchmarks/sweep_cost.py)\n\n```")
        trees = [ROOT] + [Path(t).resolve() for t in args.tree]
        if not (args.only_steps or args.only_jacobians):
            sections(args)
        if not args.only_jacobians:
            step_costs(trees, args.reps)
        if args.jacobians or args.only_jacobians:
            jacobian_costs(trees, args.reps)
            jacobian_calls(args.reps)
        print("```")
    Path(args.out).write_text(buf.getvalue())


def sections(args):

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
