"""Fit benchmark (issue 24): what a fit and its covariance cost, in forward solves.

The strip of tests/test_fit.py (free-end planar birod, plus-rod growth on K equal segments, the
mesh 2K intervals of degree 3), grown by gamma+ = 1.03 + 0.05 sin(2 pi s0) (piecewise constant),
its centreline sampled at 200 points with Gaussian noise sigma = 1e-3 (0.1 % of the length):

* given positions (the file has s), unknown positions (an orthogonal-distance fit), and unknown
  positions with a rigid motion of the data (rotated by 0.3 rad, shifted);
* the unit: one forward solve of the same built Problem at the true growth, from its own cold
  start (COLD_REPEATS: the median of 15, pooled over the 16-segment cases), and the same
  warm-started from the truth's own solution;
* the covariance: the residuals' derivative Function built once, then the reduced Jacobian (one
  sparse LU of the equilibrium Jacobian and K solves) and the SVD.

And the statistics of the 4-segment test over 40 noise seeds: each variable's coverage of its
95 % interval and its standard error against the spread of the estimates.
Run: python benchmarks/fit.py [--baseline TREE [--label TEXT]] [--runs N]  (writes benchmarks/fit.md); TREE: a
source tree of an earlier birod_ocp (e.g. `git archive <commit> | tar -x -C TREE`) whose fits are timed in the same run,
each case right after this tree's, in a subprocess with PYTHONPATH=TREE (before/after, like for like); N: the
issue's case (16 segments, unknown positions) timed N times in all, each with its baseline.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from birod_ocp import fit, load_scenes
from birod_ocp.design.fitting import Residuals
from birod_ocp.design.run import design_problem
from birod_ocp.design.spec import parse_design
from birod_ocp.design.uncertainty import uncertainty
from birod_ocp.models.base import sample_outputs

ROOT = Path(__file__).resolve().parents[1]
SCENE = (ROOT / "tests" / "test_fit.py").read_text().split('SCENE = """')[1].split('"""')[0]
NOISE, M = 1e-3, 200
# one cold forward solve takes 0.008-0.025 s on a shared machine (the same solve, minutes apart): the unit is
# the median of COLD_REPEATS, and every 16-segment case (the same scene and equilibrium) is divided by the
# median over all three cases' solves; a fit's wall time is the median of FIT_REPEATS fits
COLD_REPEATS, FIT_REPEATS = 15, 3


def strip(d: Path, K: int, rigid: bool = False):
    text = SCENE.replace("segments: 4", f"segments: {K}").replace("intervals: 16", f"intervals: {2 * K}")
    if rigid:
        text = text.replace("file: points.csv}", "file: points.csv, rigid: true}")
    (d / "strip.yaml").write_text(text)
    return load_scenes(d / "strip.yaml")[0]


def truth(K: int) -> np.ndarray:
    s0 = (np.arange(K) + 0.5) / K
    return 1.03 + 0.05 * np.sin(2 * np.pi * s0)


def timed(f, n=1, samples=None):
    """(f's value, the median of n timed calls); samples: a list the n times are appended to."""
    out, ts = None, []
    for _ in range(n):
        t0 = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t0)
    if samples is not None:
        samples += ts
    return out, statistics.median(ts)


def cost_case(d: Path, K: int, mode: str) -> dict:
    sc = strip(d, K, rigid=mode == "rigid")
    (_, prob, _, _), built = timed(lambda: design_problem(sc, parse_design(sc)))
    p = {f"d_growth_plus_stretch_{k}": v for k, v in enumerate(truth(K))}
    cold_samples = []
    fwd, cold = timed(lambda: prob.solve(p=p), COLD_REPEATS, cold_samples)
    _, warm = timed(lambda: prob.solve(p=p, guess=fwd), 5)
    sig = np.linspace(0.02, 1.0, M)
    P = np.array([sample_outputs(prob.model, fwd, sig)[c] for c in ("x", "y")]).T
    P = P + NOISE * np.random.default_rng(0).standard_normal(P.shape)
    cols, head = [P, np.full(M, NOISE)], "x,y,sigma"
    if mode == "given":
        cols, head = [P, sig, np.full(M, NOISE)], "x,y,s,sigma"
    elif mode == "rigid":
        th = 0.3
        R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        cols[0] = P @ R.T + [0.2, -0.1]
    np.savetxt(d / "points.csv", np.column_stack(cols), delimiter=",", header=head, comments="", fmt="%.17g")
    fits = []
    for _ in range(FIT_REPEATS):  # the median fit: its wall time and its stages' times (one fit's breakdown)
        t0 = time.perf_counter()
        res = fit(sc)
        fits.append((time.perf_counter() - t0, res))
    wall, res = sorted(fits, key=lambda f: f[0])[FIT_REPEATS // 2]
    z = np.abs((res.estimate[:K] - truth(K)) / res.se[:K])
    if res.cost.get("route") == "reduced":  # its Jacobian at the fit: one LU, K solves, the points projected
        build = 0.0
        vals = [res.values[n] for n, *_ in res.nlp.slots]
        (r, J), jac = timed(lambda: res.nlp.full_jacobian(vals, res.run.forward), 3)
    else:
        resid, build = timed(lambda: Residuals(res.nlp))
        (r, J), jac = timed(lambda: resid.reduced_jacobian(res.run.raw["x"]), 3)
    _, svd = timed(lambda: uncertainty(J), 3)
    return {"K": K, "mode": mode, "status": res.status, "cold": cold, "cold_samples": cold_samples, "problem": built,
            "stages": stages_text(res.cost), "route": res.cost.get("route", "nlp"), "warm": warm, "wall": wall,
            "held": sum(st.get("s", 0.0) for st in res.cost["stages"]),
            "passes": res.cost["passes"], "iterations": res.run.iterations, "build": res.cost["build_s"],
            "ipopt": res.cost["ipopt_s"], "max_z": float(z.max()), "cov_build": build, "cov_jac": jac,
            "cov_svd": svd, "unknowns": J.shape[1]}


def stages_text(cost: dict) -> str:
    """'held 1 + LM 5' (Gauss-Newton steps at held positions, Levenberg-Marquardt steps of the reduced
    route), '8' (IPOPT iterations), per stage."""
    out = []
    for st in cost["stages"]:
        if "gauss_newton_steps" not in st:
            out.append(str(st["iterations"]))
        elif st["stage"].startswith("reduced"):
            out.append(f"LM {st['gauss_newton_steps']}" + ("" if st["status"] == "converged" else " (fell back)"))
        else:
            out.append(f"held {st['gauss_newton_steps']}")
    return " + ".join(out)


def seeds_case(d: Path, n: int = 40) -> dict:
    sc = strip(d, 4)
    _, prob, _, _ = design_problem(sc, parse_design(sc))
    tr = [1.02, 1.05, 1.03, 1.06]
    fwd = prob.solve(p={f"d_growth_plus_stretch_{k}": v for k, v in enumerate(tr)})
    sig = np.linspace(0.05, 1.0, 20)
    C = np.array([sample_outputs(prob.model, fwd, sig)[c] for c in ("x", "y")]).T
    hits, est, se, t0 = np.zeros(4), [], None, time.perf_counter()
    for seed in range(n):
        P = C + NOISE * np.random.default_rng(100 + seed).standard_normal(C.shape)
        np.savetxt(d / "points.csv", np.c_[P, sig, np.full(20, NOISE)], delimiter=",", header="x,y,s,sigma",
                   comments="", fmt="%.17g")
        res = fit(sc)
        hits += (res.intervals[:, 0] <= tr) & (tr <= res.intervals[:, 1])
        est.append(res.estimate)
        se = res.se
    mc = np.std(est, axis=0, ddof=1)
    return {"coverage": hits / n, "ratio": mc / se, "per_fit": (time.perf_counter() - t0) / n}


def baseline_case(tree: Path, K: int, mode: str) -> dict:
    """cost_case of the source tree `tree` (its own benchmarks/fit.py), in a subprocess."""
    code = ("import json, sys, tempfile; from pathlib import Path; sys.path.insert(0, sys.argv[1] + '/benchmarks'); "
            "import fit; d = Path(tempfile.mkdtemp()); rs = [fit.cost_case(d, int(sys.argv[2]), sys.argv[3]) "
            f"for _ in range({FIT_REPEATS})]; "
            "print(json.dumps(dict({k: rs[0][k] for k in ('status', 'stages', 'passes')}, "
            "wall=sorted(r['wall'] for r in rs)[len(rs) // 2])))")
    env = dict(os.environ, PYTHONPATH=str(tree), MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-c", code, str(tree), str(K), mode], env=env, capture_output=True,
                         text=True, check=True, cwd=tree)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    tree = Path(sys.argv[sys.argv.index("--baseline") + 1]).resolve() if "--baseline" in sys.argv else None
    label = sys.argv[sys.argv.index("--label") + 1] if "--label" in sys.argv else "the tree given"
    runs = int(sys.argv[sys.argv.index("--runs") + 1]) if "--runs" in sys.argv else 1
    rows, base, again = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for K, mode in ((4, "given"), (16, "given"), (16, "unknown"), (16, "rigid")):
            rows.append(cost_case(d, K, mode))
            print(rows[-1], flush=True)
            if tree is not None:
                base.append(baseline_case(tree, K, mode))
                print("baseline", base[-1], flush=True)
        for _ in range(runs - 1):  # the case again, each with its baseline right after
            a = cost_case(d, 16, "unknown")
            b = baseline_case(tree, 16, "unknown") if tree is not None else None
            again.append((a, b, os.getloadavg()[0]))
            print("again", a["wall"] / a["cold"], b, flush=True)
        st = seeds_case(d)
    unit = statistics.median(t for r in rows if r["K"] == 16 for t in r["cold_samples"])
    for r in rows:  # the 16-segment cases share one unit (COLD_REPEATS)
        r["cold"] = unit if r["K"] == 16 else r["cold"]
    for r, b in zip(rows, base):
        b["cold"] = r["cold"]  # the same forward solve (the solver is not what changed)
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    lines = ["# Fit benchmark (benchmarks/fit.py)", "",
             f"Machine load (1/5/15 min): {load}; {os.cpu_count()} cores. 200 points, noise 1e-3, K segments on "
             "2K intervals (degree 3).", "",
             "| K | positions | route | status | fit wall s | passes | stages | NLP builds s | max \\|z\\| | "
             "forward cold s | forward warm s | fit / cold forward | fit / warm forward | fit / (Problem build + cold "
             "forward) |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['K']} | {r['mode']} | {r['route']} | {r['status']} | {r['wall']:.2f} | {r['passes']} | "
                     f"{r['stages']} | {r['build']:.2f} | {r['max_z']:.2f} | {r['cold']:.3f} | {r['warm']:.3f} | "
                     f"{r['wall'] / r['cold']:.1f} | {r['wall'] / r['warm']:.0f} | "
                     f"{r['wall'] / (r['problem'] + r['cold']):.1f} |")
    lines += ["", "route: reduced (Levenberg-Marquardt on the design values, the equilibrium by the forward Newton, "
              "unknown positions by orthogonal projection: design/reduced_fit.py, no NLP) or nlp (IPOPT on the fit "
              "NLP: a rigid motion of the data is not in the reduced route). stages: held k (Gauss-Newton steps "
              "with the positions held at the chord length, design/heldfit.py), LM k (the reduced route's steps), "
              "a number (IPOPT iterations of one NLP). max |z|: the largest |estimate - truth| / SE over the K "
              "segments. The fit's wall time includes building its Problem, the NLP(s) if any, the verification "
              "(fitted.yaml built and solved cold) and the covariance; a forward solve is one solve of the built "
              "Problem (cold: from its own start; warm: from the solution). The issue's target: a 200-point "
              "16-segment fit with unknown positions in <= 30 forward solves."]
    lines += ["", "Where a fit's time goes, in cold forward solves (the same runs): building the Problem (the scene's "
              "equilibrium NLP; timed apart, the same build as the fit's own), the fit NLP(s) (CasADi nlpsol and "
              "the terms' expressions), IPOPT's iterations, the Gauss-Newton / Levenberg-Marquardt stages on the "
              "forward problem (warm forward solves, one sparse LU and K solves per step, the projections) and the "
              "rest (the start's cold forward solve, the verification's cold build and solve of fitted.yaml, the "
              "data terms' expressions at the fitted positions (fit_report's residuals), the covariance):", "",
              "| K | positions | Problem build | NLP builds | IPOPT | held + LM stages | rest | total |",
              "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        rest = r["wall"] - r["problem"] - r["build"] - r["ipopt"] - r["held"]
        lines.append(f"| {r['K']} | {r['mode']} | {r['problem'] / r['cold']:.1f} | {r['build'] / r['cold']:.1f} | "
                     f"{r['ipopt'] / r['cold']:.1f} | {r['held'] / r['cold']:.1f} | {rest / r['cold']:.1f} | "
                     f"{r['wall'] / r['cold']:.1f} |")
    u = next(r for r in rows if r["mode"] == "unknown")
    met = "met" if u["wall"] <= 30 * u["cold"] else "not met"
    lines += ["", f"The target (unknown positions, <= 30 cold forward solves) is {met}: {u['wall'] / u['cold']:.1f} "
              f"({u['route']} route, stages {u['stages']})."]
    if base:
        lines += ["", f"Before and after, the same run (each baseline case timed right after this tree's, in a "
                  f"subprocess, the median of {FIT_REPEATS} fits, divided by the same unit): the baseline is "
                  f"{label}.", "",
                  "| K | positions | before: stages | before: fit / cold forward | after: stages | "
                  "after: fit / cold forward |", "|---|---|---|---|---|---|"]
        for r, b in zip(rows, base):
            lines.append(f"| {r['K']} | {r['mode']} | {b['stages']} | {b['wall'] / b['cold']:.1f} | {r['stages']} | "
                         f"{r['wall'] / r['cold']:.1f} |")
    if again:
        lines += ["", f"The issue's case (16 segments, unknown positions) in {runs} runs, each with its own unit "
                  "(the median of its cold solves) and, if given, the baseline right after:", "",
                  "| run | load (1 min) | unit ms | after: stages | after: fit / cold forward | before: fit / cold "
                  "forward |", "|---|---|---|---|---|---|"]
        first = [(u, base[2] if base else None, None)] + again
        for k, (a, b, ld) in enumerate(first):
            bb = f"{b['wall'] / a['cold']:.1f}" if b else "-"
            lines.append(f"| {k + 1} | {'(above)' if ld is None else f'{ld:.2f}'} | {1e3 * a['cold']:.1f} | "
                         f"{a['stages']} | {a['wall'] / a['cold']:.1f} | {bb} |")
    lines += ["", "The covariance (same runs): on the nlp route the residuals' derivative Function built once, then "
              "the reduced Jacobian (one sparse LU of the equilibrium Jacobian, K solves); on the reduced route the "
              "Jacobian of its last step (timed here again: the projection, one LU, K solves, the positions' "
              "columns); then the SVD:", "",
              "| K | positions | unknowns | build s | reduced Jacobian s | SVD s | (Jacobian + SVD) / cold forward |",
              "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['K']} | {r['mode']} | {r['unknowns']} | {r['cov_build']:.3f} | {r['cov_jac']:.4f} | "
                     f"{r['cov_svd']:.4f} | {(r['cov_jac'] + r['cov_svd']) / r['cold']:.2f} |")
    lines += ["", "40 noise seeds, the 4-segment strip of tests/test_fit.py (20 points, s given): coverage of "
              "each variable's 95 % interval and (SD of the 40 estimates) / (reported standard error):", "",
              "| variable | coverage | MC SD / SE |", "|---|---|---|"]
    for k in range(4):
        lines.append(f"| segment {k + 1} | {st['coverage'][k]:.3f} | {st['ratio'][k]:.3f} |")
    lines += ["", f"{st['per_fit']:.2f} s per fit (build, solve, verification, covariance)."]
    (ROOT / "benchmarks" / "fit.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
