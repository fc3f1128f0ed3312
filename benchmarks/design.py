"""Design benchmark (issue 12): a piecewise-constant growth profile (K = 16 and 64 segments) for a
smooth target reference curvature uhat2(s0) = -1 - 0.5 sin(2 pi s0) of a free-end planar birod
(the scene of configs/design-growth-profile.yaml), solved

* all at once: `birod_ocp.design.design` (one IPOPT NLP over the equilibrium and the K values);
* black box, as a user would otherwise write it: scipy.optimize.minimize(SLSQP) over the K values,
  each objective evaluation a forward solve of the same built Problem (warm-started from the last
  one, Newton), gradients by scipy's 2-point finite differences, the same objective (the design's
  own term evaluated at the forward solution) and bounds, the same start.

Both reach the same optimum (the piecewise-constant best fit, J* > 0); "time to equal objective"
is the black box's wall time until its objective first reaches J* (1 + 1e-6). Ratios in one run,
like for like. Run: python benchmarks/design.py  (writes benchmarks/design.md)
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from birod_ocp import Problem, load_scenes
from birod_ocp.design import design, parse_design
from birod_ocp.design.nlp import DesignNLP
from birod_ocp.design.profiles import rewrite_document
from birod_ocp.scene.loader import build_scene

ROOT = Path(__file__).resolve().parents[1]
TARGET = "-1 - 0.5*sin(2*pi*s0)"


def scene_for(K: int):
    base = load_scenes(ROOT / "configs" / "design-growth-profile.yaml")[0]
    return base.with_overrides([f"solve.intervals={K}",
                                f"design.variables={{growth.plus.stretch: {{profile: constant, segments: {K}, "
                                "lower: 0.8, upper: 1.25, start: 1.0}}",
                                f"design.objective=[{{term: profile, quantity: uhat2, target: '{TARGET}'}}]",
                                "design.targets=best_fit"])  # a piecewise-constant best fit: J* > 0


def black_box(sc, J_star: float):
    """SLSQP over forward solves; returns (wall s to J <= J*(1+1e-6) or None, final J, solves, wall)."""
    spec = parse_design(sc)
    doc, local = rewrite_document(sc.raw, spec.variables, local=True)
    t0 = time.perf_counter()
    prob = Problem(build_scene(doc, sc.source), local=local)  # the same one-parameter-per-interval model
    dn = DesignNLP(prob, spec, None)  # only to evaluate the same objective at a forward solution
    names = spec.variables[0].names
    state = {"guess": None, "solves": 0, "hit": None}

    def J(v):
        res = prob.solve(p=dict(zip(names, v)), guess=state["guess"])
        state["solves"] += 1
        if not res.success:
            return 1e3
        state["guess"] = res
        x = np.concatenate([res.raw["x"], dn.to_scaled(v)])
        val = float(dn.fns(x)[0])
        if state["hit"] is None and val <= J_star * (1 + 1e-6):
            state["hit"] = time.perf_counter() - t0
        return val

    K = len(names)
    out = minimize(J, np.ones(K), method="SLSQP", bounds=[(0.8, 1.25)] * K,
                   options={"ftol": 1e-14, "maxiter": 500})
    return state["hit"], float(out.fun), state["solves"], time.perf_counter() - t0


def main():
    rows = []
    for K in (16, 64):
        sc = scene_for(K)
        t0 = time.perf_counter()
        res = design(sc)
        wall = time.perf_counter() - t0
        assert res.success, res.message
        b = res.best
        hit, J_bb, solves, wall_bb = black_box(sc, b.objective)
        fwd = Problem(res.problem.scene)
        t1 = time.perf_counter()
        fwd.solve()
        one = time.perf_counter() - t1
        rows.append({"K": K, "J*": b.objective, "ipopt_iter": b.iterations, "ipopt_s": b.solve_s,
                     "per_iter_ms": 1e3 * b.solve_s / max(b.iterations, 1), "design_wall_s": wall,
                     "bb_hit_s": hit, "bb_J": J_bb, "bb_solves": solves, "bb_wall_s": wall_bb,
                     "forward_s": one, "nlp": res.nlp})
        print(rows[-1], flush=True)
    load = os.getloadavg()
    lines = ["# Design benchmark (benchmarks/design.py)", "",
             f"Machine load (1/5/15 min): {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}; 2 cores.", "",
             "| K | J* | IPOPT iterations | IPOPT s | ms / iteration | design wall s | SLSQP to J* s "
             "| SLSQP forward solves | speed-up (to equal objective) | design / one forward solve |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ratio = (r["bb_hit_s"] / r["design_wall_s"]) if r["bb_hit_s"] else float("nan")
        hit = f"{r['bb_hit_s']:.2f}" if r["bb_hit_s"] else "not reached"
        lines.append(f"| {r['K']} | {r['J*']:.6g} | {r['ipopt_iter']} | {r['ipopt_s']:.3f} | {r['per_iter_ms']:.1f} | "
                     f"{r['design_wall_s']:.2f} | {hit} "
                     f"(final J {r['bb_J']:.3g}) | {r['bb_solves']} | {ratio:.1f}x | "
                     f"{r['design_wall_s'] / r['forward_s']:.1f} |")
    lines += ["", "Both sides start from the same design (all segments 1.0), use the same built model, bounds and "
              "objective; the black box's forward solves are warm-started Newton solves of one NLP (the "
              "growth values are NLP parameters). Design wall time includes building the design NLP."]
    (ROOT / "benchmarks" / "design.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
