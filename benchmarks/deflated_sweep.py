#!/usr/bin/env python
"""What a deflated sweep step costs (issue 22 item 4), measured in one run. Not a test.

    python benchmarks/deflated_sweep.py [--reps 3] [--runs 3]

A deflated step at lam_k with B live branches (birod_ocp/sweep/deflated.py: B warm Newton
continuations, then the deflated search for new branches) against B undeflated steps: one
undeflated step is what a plain natural sweep does per point of one branch
(continuation/natural.py): its prediction (the secant; the tangent on a branch's first step, as
the deflated sweep), a warm Newton solve of the same built NLP from it and its stability
assessment (median over the branches and --reps, timed just before and just after the step; the
median over --runs sweeps). Times are this process's CPU time (time.process_time: the machine is
shared, and wall times of one step varied by x3 between runs at a load average of 3 to 7 on 2
cores). The issue's goal: ratio <= 1.5. Each scene is swept over a few grid points where B is
constant (no births: the cost of a routine step), with the scene's solve.deflation budgets.
Scenes: the sliding-clamped column (pinned-pinned thresholds) at c = P L^2 / (pi^2 K) in 9.2 ..
9.8 (n = 3: B = 7) and the snap-through arch (configs/sweep-snap-arch.yaml) at t = 1.0 .. 1.3
between its folds (B = 4 or 5). Variants: `sweep.deflation: true` (the default: max(1, B // 3)
probes a step, the full search where the diagram changed), `1` (the full search at every step:
the default before the probes) and `3` (the full search at every third step, probes between).
Writes benchmarks/deflated_sweep.md.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]  # the column scene of the deflation tests (as hard_cases.py)

from birod_ocp import load_scene_text, load_scenes  # noqa: E402
from birod_ocp.continuation.control import Cursor  # noqa: E402
from birod_ocp.continuation.natural import predict  # noqa: E402
from birod_ocp.result import warm_guess  # noqa: E402
from birod_ocp.sweep import sweep  # noqa: E402
from columns import COLUMN, K_INEXT  # noqa: E402  (tests/columns.py)

P1 = np.pi ** 2 * K_INEXT


def scenes():
    yield ("column, end angle held, c = 9.2 .. 9.8 (n = 3)", load_scene_text(COLUMN)[0],
           dict(over="boundary.end.force[0]", start=-9.2 * P1, stop=-9.8 * P1, steps=3))
    yield ("snap-through arch, t = 1.0 .. 1.3 (configs/sweep-snap-arch.yaml)",
           load_scenes(str(ROOT / "configs/sweep-snap-arch.yaml"))[0], dict(start=1.0, stop=1.3, steps=3))


def reference(s, groups: list, reps: int) -> list:
    """One undeflated step to the next grid value (its times over the branches and reps): what a plain
    natural sweep does per point of the same built NLP (continuation/natural.py): its prediction
    (the secant; on a branch's first step the tangent, natural.predict), a warm solve from it and
    its stability."""
    lam1, now = groups[-1]
    older = {st.branch: st for st in groups[-2][1]} if len(groups) > 1 else {}
    lam0 = groups[-2][0] if older else None
    lam2 = s.grid[len(groups)]
    plain = []
    for _ in range(reps):
        for st in now:
            prev = st.result
            old = older.get(st.branch)
            cur = Cursor(st.branch, "natural", lam1, prev.raw, lam2 - lam1, prev_lam=lam0 if old else None,
                         prev_x=old.result.raw["x"] if old else None)
            t0 = time.process_time()
            x = predict(s.path, cur, lam2, tangent_ok=True)
            res = s.problem.solve({s.path.name: lam2}, guess=warm_guess(prev.raw, x), rescale=False)
            if res.stability is None:
                s.problem.assess_stability(res)
            plain.append(time.process_time() - t0)
    return plain


def measure(sc, kw, reps: int, every) -> dict:
    """Per deflated step after the first point: its CPU time, B, the starts it spent, and the
    undeflated reference (B natural steps of the same branches over the same gap), timed just
    before and just after the step (its median over both: the load of the shared machine drifts)."""
    s = sweep(sc, deflation=every, **kw)
    it = iter(s)
    groups, rows = [], []
    st = next(it, None)
    while st is not None:
        group = [st]
        while len(group) < len(s.tracks):  # the step's points (one per live branch) come together
            group.append(next(it))
        groups.append((st.parameter, group))
        if len(groups) >= len(s.grid):
            break
        plain = reference(s, groups, reps)
        t0 = time.process_time()
        st = next(it)
        t_step = time.process_time() - t0
        one = statistics.median(plain + reference(s, groups, reps))
        B = len(s.tracks)
        search = s.searches[len(groups)]
        rows.append({"lam": st.parameter, "B": B, "t_step": t_step, "one": one, "ratio": t_step / (B * one),
                     "starts": search["starts"], "failed": search["failed"], "new": search["new_branches"],
                     "full": search["full"], "probes": search["probes"]})
    for _ in it:
        pass
    return {"rows": rows, "indices": sorted(st.summary["stability"]["index"] for st in groups[-1][1])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--runs", type=int, default=3, help="whole sweeps per row: the median ratio (shared machine)")
    args = ap.parse_args()
    load = os.getloadavg()[0]
    lines = ["# A deflated sweep step against undeflated steps (issue 22 item 4)", "",
             f"`python benchmarks/deflated_sweep.py --reps {args.reps} --runs {args.runs}`, "
             f"{time.strftime('%Y-%m-%d %H:%M')}, "
             f"{platform.machine()}, load average {load:.1f} at the start (2 cores).", "",
             "| scene | sweep.deflation | parameter | full search | B | indices | probes | "
             "search starts (failed) | undeflated step | deflated step | ratio | goal |",
             "|---|---:|---:|---|---:|---|---:|---:|---:|---:|---:|---:|"]
    for every in (True, 1, 3):
        for name, sc, kw in scenes():
            runs = [measure(sc, kw, args.reps, every) for _ in range(args.runs)]
            m = runs[0]
            for i, r in enumerate(m["rows"]):  # the median over the runs (the sweep is deterministic: same rows)
                r = dict(r, **{k: statistics.median(run["rows"][i][k] for run in runs)
                               for k in ("one", "t_step", "ratio")})
                lam = f"c = {-r['lam'] / P1:.2f}" if "column" in name else f"t = {r['lam']:.2f}"
                lines.append(f"| {name} | {'true' if every is True else every} | {lam} | "
                             f"{'yes' if r['full'] else 'no'} | {r['B']} | {m['indices']} | {r['probes']} | "
                             f"{r['starts']} ({r['failed']}) | {1e3 * r['one']:.0f} ms | {r['t_step']:.2f} s | "
                             f"{r['ratio']:.1f} | 1.5 |")
                print(lines[-1], flush=True)
    lines += ["", "Ratio = deflated step / (B x undeflated step), each the median over the runs. See "
              "deflated_sweep.md's notes below the table (kept by hand) for why the goal is or is not met."]
    out = ROOT / "benchmarks" / "deflated_sweep.md"
    notes = ""
    if out.exists() and "## Notes" in out.read_text():
        notes = "\n" + out.read_text()[out.read_text().index("## Notes"):]
    out.write_text("\n".join(lines) + "\n" + notes)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
