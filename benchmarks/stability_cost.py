#!/usr/bin/env python
"""Cost figures for the issue-13 note (stability of equilibria), measured in one run. Not a test.

Run from anywhere: ``python benchmarks/stability_cost.py [--reps 5]``. It rewrites the part of
benchmarks/stability.md between the markers ``<!-- stability_cost.py: begin -->`` and
``<!-- stability_cost.py: end -->`` (and prints the same):

1. the cost of the stability assessment (birod_ocp.stability.second_variation) of the
   large-deflection cantilever (configs/cantilever-large-deflection.yaml, Legendre 4) at N = 50 ..
   800 intervals (8,206 NLP unknowns at N = 200) against its Newton solve from the default guess:
   the one-off build of the energy formulation's Functions, and the per-call times (median of
   --reps, the solve and the assessment interleaved, so machine load hits both alike) with the
   assessment's parts;
2. the wall time of the planar buckling sweep (configs/sweep-buckling.yaml, natural + branch
   switching, 39 accepted steps) with solve.stability on and off, interleaved, median of --reps;
3. the same for the 3D pitchfork sweep (configs/sweep-pitchfork-3d.yaml, 20 steps, no
   switching), where the index also subdivides the steps (continuation/crossings.py);
4. issue 26: the formulation's build before (the whole-graph symbolic route, the module
   birod_ocp/stability/formulation.py as of commit BEFORE, read with `git show`) and after (assembled
   per interval), interleaved on the same transcription, with the first assessment after each build
   and the largest difference of their eigenvalues (--build-only: this table alone, in its own markers).
The load average is printed with the results: on a shared machine only the ratios mean much.
"""
from __future__ import annotations

import argparse
import gc
import importlib.util
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy

from birod_ocp import Problem, load_scenes  # noqa: E402
from birod_ocp.stability import formulation  # noqa: E402
from birod_ocp.stability.formulation import EnergyFormulation  # noqa: E402
from birod_ocp.stability.index import _RHO, lowest_eigenpairs, penalty_index, second_variation  # noqa: E402
from birod_ocp.sweep import run_sweep  # noqa: E402

NOTE = ROOT / "benchmarks" / "stability.md"
BEGIN, END = "<!-- stability_cost.py: begin -->", "<!-- stability_cost.py: end -->"
BUILD_BEGIN, BUILD_END = "<!-- stability_cost.py build: begin -->", "<!-- stability_cost.py build: end -->"
BEFORE = "b868463"  # the last commit of the whole-graph formulation (issue 26 replaced it)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def solved_cantilever(N: int):
    """(Problem, its solve from the model's guess) of the large-deflection cantilever at N intervals,
    stability off (the formulation is timed by the caller)."""
    sc = load_scenes(str(ROOT / "configs/cantilever-large-deflection.yaml"),
                     overrides=[f"solve.intervals={N}", "solve.stability=off"])[0]
    prob = Problem(sc)
    return prob, prob.solver.solve(prob.parameters(), prob.model.guess())


def cantilever(reps, sizes):
    rows = ["| N | unknowns | Newton solve s | build s (once) | stability s | ratio | parts: J / multipliers / H / "
            "LDL^T / eigenvalues s | index | lowest eigenvalue |", "|---|---:|---:|---:|---:|---:|---|---:|---:|"]
    for N in sizes:
        prob, res = solved_cantilever(N)
        t_build, form = timed(lambda: formulation(prob.solver.tr))
        V, p = res.raw["x"], res.p
        ts, tst, parts = [], [], []
        for _ in range(reps):
            ts.append(timed(lambda: prob.solver.solve(prob.parameters(), prob.model.guess()))[0])
            t, st = timed(lambda: second_variation(form, V, p))
            tst.append(t)
            tj, J = timed(lambda: form.jacobian(V, p))
            tm, (lam, _) = timed(lambda: form.multipliers(V, p, J=J))
            th, H = timed(lambda: form.hessian(V, p, lam))
            tl, (idx, _) = timed(lambda: penalty_index(H, J, rhos=_RHO[:1]))
            te, _ = timed(lambda: lowest_eigenpairs(H, J, form.metric, 4 + idx, idx, modes=False))
            parts.append((tj, tm, th, tl, te))
        s, a = np.median(ts), np.median(tst)
        pm = np.median(np.array(parts), axis=0)
        rows.append(f"| {N} | {res.nlp['variables']:,} | {s:.3f} | {t_build:.2f} | {a:.3f} | {a / s:.2f} | "
                    + " / ".join(f"{v:.3f}" for v in pm)
                    + f" | {st['index']} | {st['lowest_eigenvalues'][0]:.10g} |")
    return rows


def before_formulation():
    """EnergyFormulation of birod_ocp/stability/formulation.py at commit BEFORE, or None without git."""
    try:
        src = subprocess.run(["git", "-C", str(ROOT), "show", f"{BEFORE}:birod_ocp/stability/formulation.py"],
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    name = "birod_ocp.stability._formulation_before"
    mod = importlib.util.module_from_spec(importlib.util.spec_from_loader(name, loader=None))
    mod.__package__ = "birod_ocp.stability"  # its relative imports resolve in the working tree
    exec(compile(src, f"{BEFORE}:formulation.py", "exec"), mod.__dict__)
    return mod.EnergyFormulation


def build_comparison(reps, sizes):
    """Issue 26: build, and build + first assessment, before / after, interleaved."""
    old_cls = before_formulation()
    if old_cls is None:
        return [f"(commit {BEFORE} not readable with git: no before / after comparison)"]
    rows = ["| N | unknowns | build s before | after | ratio | build + first assessment s before | after | "
            "ratio | max abs eigenvalue difference |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for N in sizes:
        prob, res = solved_cantilever(N)
        tr, V, p = prob.solver.tr, res.raw["x"], res.p
        t = {k: [] for k in ("old", "new", "old1", "new1")}
        diff = 0.0
        for _ in range(reps):
            for key, cls in (("old", old_cls), ("new", EnergyFormulation)):
                form = None
                gc.collect()  # the previous build's garbage (the old route's MX graphs) is not charged to this one
                tb, form = timed(lambda: cls(tr))
                ta, st = timed(lambda: second_variation(form, V, p))
                t[key].append(tb)
                t[key + "1"].append(tb + ta)
                lam = np.array(st["lowest_eigenvalues"])
                if key == "old":
                    ref = lam
                else:
                    diff = max(diff, float(np.abs(lam - ref).max()))
        m = {k: float(np.median(v)) for k, v in t.items()}
        rows.append(f"| {N} | {tr.nv:,} | {m['old']:.3f} | {m['new']:.4f} | {m['old'] / m['new']:.1f} | "
                    f"{m['old1']:.3f} | {m['new1']:.3f} | {m['old1'] / m['new1']:.1f} | {diff:.1e} |")
    return rows


def replace_block(text, begin, end):
    old = NOTE.read_text()
    if begin in old and end in old:
        new = re.sub(re.escape(begin) + ".*?" + re.escape(end), lambda _: text, old, flags=re.S)
    else:
        new = old.rstrip() + "\n\n" + text + "\n"
    NOTE.write_text(new)


def sweep_ratio(config, reps, overrides=(), **kw):
    walls = {"off": [], "on": []}
    steps = {}
    for _ in range(reps):
        for mode in ("off", "on"):
            sc = load_scenes(str(ROOT / config), overrides=[f"solve.stability={mode}", *overrides])[0]
            t, out = timed(lambda: run_sweep(sc, **kw))
            walls[mode].append(t)
            steps[mode] = (len(out.steps), sum(e["type"] == "branch_point" for e in out.events))
    off, on = np.median(walls["off"]), np.median(walls["on"])
    return (f"| {config} | {steps['off'][0]} / {steps['on'][0]} | {steps['off'][1]} / {steps['on'][1]} | "
            f"{off:.2f} | {on:.2f} | {on / off:.2f} | {on / steps['on'][0] / (off / steps['off'][0]):.2f} |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--sizes", default="50,100,200,400,800")
    ap.add_argument("--build-sizes", default="200,800")
    ap.add_argument("--build-only", action="store_true", help="only the issue-26 before / after table")
    args = ap.parse_args()
    load0 = os.getloadavg()
    stamp = (f"({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; load average before {load0[0]:.2f}, "
             "after LOAD_AFTER; medians of interleaved repetitions)")
    command = " ".join(["python benchmarks/stability_cost.py", *sys.argv[1:]])
    build = [BUILD_BEGIN, "", f"Generated by `{command}` " + stamp + ".", "",
             ("Issue 26: the formulation's build on the cantilever (Legendre 4), before (whole-graph "
              f"symbolic route, commit {BEFORE}) and after (assembled per interval), the same transcription:"), ""]
    build += build_comparison(args.reps, [int(v) for v in args.build_sizes.split(",")])
    build += ["", BUILD_END]
    text = "\n".join(build).replace("LOAD_AFTER", f"{os.getloadavg()[0]:.2f}")
    print(text)
    replace_block(text, BUILD_BEGIN, BUILD_END)
    if args.build_only:
        return
    lines = [BEGIN, "", f"Generated by `{command}` " + stamp + ".", "",
             "Assessment of the cantilever (Legendre 4) against its Newton solve from the default guess:", ""]
    lines += cantilever(args.reps, [int(v) for v in args.sizes.split(",")])
    lines += ["", "Sweeps, `solve.stability` off vs on (steps and branch points off / on; wall s; ratio of the "
              "walls; ratio per accepted step):", "",
              "| sweep | steps | branch points | off s | on s | ratio | per step |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    lines.append(sweep_ratio("configs/sweep-buckling.yaml", args.reps))
    lines.append(sweep_ratio("configs/sweep-pitchfork-3d.yaml", max(1, args.reps // 2),
                             overrides=["sweep.switch_branches=false"], steps=20))
    lines += ["", END]
    text = "\n".join(lines).replace("LOAD_AFTER", f"{os.getloadavg()[0]:.2f}")
    print(text)
    replace_block(text, BEGIN, END)


if __name__ == "__main__":
    main()
