"""The 12 hard cases of issue 6, one representative solve each (scenes from the tests), as a
markdown table: case, model, status, solver iterations, max residual, build / solve seconds, NLP
size. Not a test: run by hand from the repository root,

    python benchmarks/hard_cases.py          # prints the table, writes benchmarks/hard_cases.md
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from birod_ocp.colloc.bvp import Guess  # noqa: E402
from birod_ocp.models.homogeneous import enumerate_branches  # noqa: E402
from birod_ocp.problem import Problem  # noqa: E402
from birod_ocp.scene import load_scene_text  # noqa: E402

import test_hard_cases as H  # noqa: E402
import test_homotopy as HO  # noqa: E402
import test_solver_limits as SL  # noqa: E402
import test_spatial as SP  # noqa: E402

ROWS = []


def add(case, model, res, note=""):
    n = res.nlp
    ROWS.append([case, model, res.status + (f" ({note})" if note else ""), str(res.iterations),
                 f"{res.max_residual:.1e}", f"{res.timing['build_s']:.2f}", f"{res.timing['solve_s']:.2f}",
                 f"{n['variables']} x {n['constraints']}"])


def add_many(case, model, results, note):
    ok = [r for r in results if r is not None and r.success]
    ROWS.append([case, model, f"{len(ok)}/{len(results)} success ({note})",
                 str(sum(r.iterations for r in results if r is not None)),
                 f"{max(r.max_residual for r in ok):.1e}" if ok else "-",
                 f"{results[0].timing['build_s']:.2f}", f"{sum(r.timing['solve_s'] for r in results if r):.2f}",
                 f"{results[0].nlp['variables']} x {results[0].nlp['constraints']}"])


def solve(text_or_scene, guess=None):
    sc = load_scene_text(text_or_scene)[0] if isinstance(text_or_scene, str) else text_or_scene
    prob = Problem(sc)
    return prob, prob.solve(guess=guess)


def main():
    t0 = time.perf_counter()
    # 1 theta = 0 exactly (planar scene as 3D) and a 1e-8 theta guess
    _, r = solve(SP.SPATIAL % "free")
    add("1 3D, theta = 0 exactly", "spatial", r)
    prob = Problem(load_scene_text(SP.SPATIAL % "free")[0])
    seed = prob.model.guess().with_state(prob.bvp.x_names.index("theta"), 1e-8)
    add("1 3D, theta guess 1e-8", "spatial", prob.solve(guess=seed))
    # 2 strongly differential growth, homogeneous, all branches
    for g, L in ((5.0, 6.0), (0.2, 18.0)):
        prob = Problem(load_scene_text(H.SPATIAL_G.format(L=L, Lp=g * L))[0])
        br = enumerate_branches(prob)
        add_many(f"2 g = {g:g}, all branches", "spatial", [b.result for b in br],
                 f"{sum(1 for b in br if b.status.startswith('unresolved'))} unresolved")
    # 3 and 11: Fig. 15 (L = 18) branches on N = 40 and 80 intervals; k = 1 is nearest the separatrix
    counts = {}
    for N in (40, 80):
        G, u, L = 2 / 3, 0.9, 18.0
        prob = Problem(load_scene_text(SP.HELIX.format(G=G, u=u, up=u, Lp=L, N=N))[0])
        br = enumerate_branches(prob)
        counts[N] = [b for b in br if b.status == "success"]
        if N == 80:
            k1 = next(b for b in br if b.k == 1)
            add("3 Fig. 15 k = 1 oscillating", "spatial", k1.result,
                f"theta in [{k1.theta_min:.3f}, {k1.theta_max:.3f}]")
    add_many("11 branches N = 40 / 80", "spatial", [b.result for b in counts[80]],
             f"{len(counts[40])} vs {len(counts[80])} branches")
    # 4 stiffness contrast: planar 1e6 with a large load (homotopy), spatial 1e-6 and 1e6
    for c in (1e6, 1e-6):
        P = 30 * max(1e-3, 1e-3 * c)
        _, direct = solve(HO.cantilever(c, P, homotopy="off"))
        add(f"4 E+/E- = {c:g}, PL^2/K = 30, direct", "planar", direct)
        _, r = solve(HO.cantilever(c, P))
        add(f"4 E+/E- = {c:g}, PL^2/K = 30, auto", "planar", r,
            f"homotopy: {r.homotopy['steps']} solves, {r.homotopy['iterations']} it., {r.homotopy['time_s']:.2f} s"
            if r.homotopy else "")
    for c in (1e-6, 1e6):
        P = 1e-3 * max(1.0, c)
        kw = dict(s=3.0 * c, b1=0.04 * c, b2=0.01 * c, tw=0.02 * c, F2=[0.0, -P], F3=[-P, 0.0, 0.0])
        add(f"4 E+/E- = {c:g}, 3D", "spatial", solve(H.CONTRAST_SPATIAL.format(**kw))[1])
    # 5 Fung skin, nu = 10, mu+/mu- = 0.01 (line and planar)
    add("5 Fung nu = 10, mu+/mu- = 0.01", "line", solve(H.line_scene(
        "tension_law: {neo_hookean: {mu: 1.0}}", "tension_law: {fung: {mu: 0.01, nu: 10.0}}", L0p=0.7,
        end="{force: 0.0}"))[1])
    add("5 Fung nu = 10, mu+/mu- = 0.01", "planar", solve(H.planar(
        "tension_law: {neo_hookean: {mu: 1.0}}, stiffness: {bend: 0.01}",
        "tension_law: {fung: {mu: 0.01, nu: 10.0}}, stiffness: {bend: 0.01}", L0p=0.9, a=0.1).with_overrides(
        ["attachment.centreline=0.5"]))[1])
    # 6 thin, thick, long, large mesh
    for a, L, name in ((1e-4, 1.0, "thin a/L = 1e-4"), (0.5, 1.0, "thick a/L = 0.5"), (1.0, 1000.0, "long L/a = 1e3")):
        add(f"6 {name}", "planar", solve(H.planar("stiffness: {stretch: 1.0, bend: 0.01}",
                                                  "stiffness: {stretch: 2.0, bend: 0.02}", a=a, L0m=L,
                                                  L0p=1.1 * L, intervals=40))[1])
    add("6 large mesh, 2000 intervals", "planar", solve(H.planar(
        "stiffness: {stretch: 10.0, bend: 0.01}", "stiffness: {stretch: 20.0, bend: 0.03}",
        end="{force: [0.0, -0.3]}", intervals=2000))[1])
    # 7 initial guesses: all-zero, NaN
    sc = H.planar("stiffness: {stretch: 10.0, bend: 0.01}, intrinsic: {u2: 3.0}",
                  "stiffness: {stretch: 10.0, bend: 0.01}, intrinsic: {u2: 3.0}", end="{force: [0.0, -0.01]}")
    prob = Problem(sc)
    add("7 all-zero guess, curled state", "planar", prob.solve(guess=Guess(x=0.0, z=0.0, w=np.zeros(prob.bvp.nw))))
    add("7 NaN guess", "planar", prob.solve(guess=Guess(x=np.nan)))
    # 8 infeasible geometry
    add("8 inextensible, ends 1.5 L apart", "planar", solve(H.planar(
        "inextensible: true, stiffness: {bend: 0.01}", "stiffness: {stretch: 10.0, bend: 0.01}",
        end="{position: [1.5, 0.0], angle: 0.0}"))[1])
    # 9 unit rescaling (mm, mN)
    add("9 m, N", "planar", solve(H.planar("stiffness: {stretch: 10.0, bend: 0.01}",
                                           "stiffness: {stretch: 20.0, bend: 0.03}", end="{force: [0.0, -0.3]}"))[1])
    add("9 mm, mN", "planar", solve(H.planar("stiffness: {stretch: 10000.0, bend: 1.0e+7}",
                                             "stiffness: {stretch: 20000.0, bend: 3.0e+7}", a=100.0, L0m=1000.0,
                                             L0p=1000.0, end="{force: [0.0, -300.0]}"))[1])
    # 10 warm restart
    prob, r1 = solve(H.planar("stiffness: {stretch: 10.0, bend: 0.01}", "stiffness: {stretch: 20.0, bend: 0.03}",
                              end="{force: [0.0, -0.3]}"))
    add("10 warm restart", "planar", prob.solve(guess=r1))
    # 12 solver limits
    add("12 max_iter = 2", "planar", solve(SL.loaded_cantilever().with_overrides(["solve.max_iter=2"]))[1])
    add("12 acceptable, residual ok", "planar", solve(SL.loaded_cantilever("{tol: 1.0e-30, acceptable_iter: 1}"))[1],
        "IPOPT Solved_To_Acceptable_Level")
    add("12 acceptable, residual large", "planar", solve(SL.loaded_cantilever(
        "{tol: 1.0e-30, acceptable_iter: 1, acceptable_tol: 1.0e-2, acceptable_constr_viol_tol: 1.0e-1}"))[1],
        "IPOPT Solved_To_Acceptable_Level")

    ROWS.sort(key=lambda r: int(r[0].split()[0]))  # stable: by case number
    head = ["case", "model", "status", "iterations", "max residual", "build [s]", "solve [s]",
            "NLP (variables x constraints)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in ROWS]
    table = "\n".join(lines)
    text = (f"# Hard cases (issue 6): one representative solve each\n\n{table}\n\n"
            f"Generated by `python benchmarks/hard_cases.py` in {time.perf_counter() - t0:.0f} s "
            "(2 shared cores). Iterations of a multi-solve row are summed, residuals the worst success.\n")
    (ROOT / "benchmarks" / "hard_cases.md").write_text(text)
    print(table)


if __name__ == "__main__":
    main()
