"""Issue 14 (3D birods held at both ends): NLP sizes, iterations and times of one representative
solve per end condition and of the two examples. Not a test: run by hand from the repository root,

    python benchmarks/ends3d.py            # prints the table, writes benchmarks/ends3d.md

(the examples take a few minutes; --quick skips them).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "examples")]

from birod_ocp.problem import Problem  # noqa: E402
from birod_ocp.scene import load_scene_text  # noqa: E402

import test_spatial_ends as T  # noqa: E402

ROWS = []


def row(case, text):
    t0 = time.perf_counter()
    prob = Problem(load_scene_text(text)[0])
    res = prob.solve()
    ROWS.append((case, res.status, res.method, res.iterations, prob.solver.size["variables"],
                 f"{res.timing['build_s']:.3f}", f"{res.timing['solve_s']:.3f}", f"{time.perf_counter() - t0:.2f}",
                 ", ".join(e for e in res.effects if ":" in e or e in ("rotation_gauge", "slide"))))


def main(quick=False):
    for case, (_, _, ss, se, _) in T.CASES.items():
        row(f"planar posed in 3D: {case}", T.SPATIAL.format(start=ss, end=se))
    row("small twist (phi = 1e-4), free glue", T.TWIST.format(tm=0.015, tp=0.01, a=0.1, glue="free", phi=1e-4))
    row("full turn (phi = 2 pi)", T.TWIST.format(tm=0.015, tp=0.01, a=0.01, glue="free", phi=6.283185307179586))
    lines = ["| case | status | method | iterations | NLP unknowns (= equations) | build [s] | solve [s] | wall [s] "
             "| end effects |",
             "|---|---|---|---|---|---|---|---|---|"]
    lines += ["| " + " | ".join(str(v) for v in r) + " |" for r in ROWS]
    if not quick:
        import tendril_perversion
        import twist_clamped
        import tempfile
        out = Path(tempfile.mkdtemp(prefix="ends3d-"))  # the examples' files: not kept
        for N in (40, 80):
            _, info = tendril_perversion.main(out / f"tendril{N}", overrides=[f"solve.intervals={N}"])
            lines.append(f"\ntendril perversion, {N} intervals: NLP {info['nlp']['variables']} unknowns; sweep "
                         f"{info['sweep_steps']} steps (branch point t = {info['branch_points'][0]:.7f}, both branches "
                         f"to t = {info['branch_ends'][1]:g}); branch 1 grown to t = {tendril_perversion.T_END} in "
                         f"{len(info['continuation_iterations'])} solves, Newton iterations "
                         f"{info['continuation_iterations']}; released helix {info['free_iterations']} iterations; "
                         f"wall {info['wall_s']:.1f} s")
        t0 = time.perf_counter()
        _, res, Kt, events = twist_clamped.main(out / "twist")
        lines.append(f"\ntwisting (natural continuation over boundary.end.twist, {res.nlps_built} NLP): "
                     f"{len(res.steps)} steps, iterations {sum(s.result.iterations for s in res.steps)} in all, "
                     f"events {[(e['type'], round(e['parameter'], 6)) for e in events]}, "
                     f"wall {time.perf_counter() - t0:.1f} s")
    text = "\n".join(lines) + "\n"
    print(text)
    (ROOT / "benchmarks" / "ends3d.md").write_text(
        "# 3D ends (issue 14): `python benchmarks/ends3d.py`\n\n"
        "2-core machine shared with other jobs: times are indicative.\n\n" + text)


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
