"""Clamped-clamped buckling of a straight birod; both directions have the same energy (paper
Sec. 5.4, closing remark).

configs/buckling-clamped.yaml: two different sub-rods, g = 1, diagonal beta, so the birod is a
straight Kirchhoff rod with N3 = k (alpha - 1), M2 = K u2. The end is prescribed at [L - delta, 0]
(clamped, angle 0) for increasing delta; the compressive load is P = -n_x(0) (summary
start_force). The straight rod is an equilibrium for every delta; past the Euler load
4 pi^2 K/L^2 (K = stiffness_matrix[1][1]) it is unstable and the birod buckles. Each branch is
followed with an imperfection, the distributed load [0, 0.05 t] at t = +1 or -1 (warm starts
across the rebuilt problems), which is then removed (t = 0, warm start): the unloaded solutions
are the straight rod before buckling and the buckled rod, up or down, after it. Up and down are
not mirror images in terms of the sub-rods (the stiffer rod is on the inside in one, the outside
in the other) but the birod is symmetric, so their energies are equal.
The critical load is estimated from the post-buckled branch: P = P_c + c A^2 near onset (A the
amplitude), extrapolated to A = 0. For an extensible rod the bifurcation is at
P_c (1 - P_c/k) = 4 pi^2 K/L^2 (alpha_c = 1 - P_c/k), slightly above Euler's load.
Run: python examples/buckling_clamped.py [OUT_DIR]  (writes buckling_clamped.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from birod_ocp import Problem, load_scenes
from birod_ocp.colloc.bvp import Guess
from birod_ocp.post.plots import draw_shape, save_figure

ROOT = Path(__file__).resolve().parents[1]
DELTA_OVER_EULER = [0.5, 0.9, 0.97, 1.02, 1.05, 1.1, 1.3, 1.6, 2.0]  # delta / delta_E
BUCKLED = 1e-6  # |y|/L above which a solution counts as buckled (straight ones are ~1e-12)


def guess_from(result):
    """A (primal) initial guess from a result of another Problem with the same unknowns."""
    tr = result.trajectory
    return Guess(x=tr.x, z=tr.z, w=np.asarray(tr.w, float))


def checked(res, what):
    if not res.success:
        raise RuntimeError(f"{what}: {res.message}")
    return res


def branch(scene, L, deltas, sign):
    """Unloaded solutions along delta, following the imperfect branch of the given sign."""
    rows, loaded = [], None
    for delta in deltas:
        prob = Problem(scene.with_overrides([f"boundary.end.position=[{float(L - delta)!r}, 0.0]"]))
        loaded = checked(prob.solve(p={"t": sign}, guess=guess_from(loaded) if loaded else None),
                         f"delta = {delta:.3g}, imperfection {sign:+g}")
        res = checked(prob.solve(p={"t": 0.0}, guess=loaded), f"delta = {delta:.3g}, imperfection removed")
        d = prob.samples(res, 201)
        rows.append(dict(delta=delta, P=-res.summary["start_force"][0], y_mid=float(d["y"][np.argmax(np.abs(d["y"]))]),
                         energy=res.summary["elastic_energy"], data=d))
    return rows


def critical_load(rows, L):
    """P_c from the two least buckled solutions: P = P_c + c A^2, extrapolated to A = 0."""
    b = [r for r in rows if abs(r["y_mid"]) > BUCKLED * L][:2]
    (A1, P1), (A2, P2) = [(r["y_mid"] ** 2, r["P"]) for r in b]
    return P1 - (P2 - P1) / (A2 - A1) * A1


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "buckling-clamped.yaml")[0]
    ref = checked(Problem(scene).solve(p={"t": 0.0}), "reference")
    L = ref.summary["reference_length_L"]
    (k, _), (_, K) = ref.summary["stiffness_matrix"]
    P_euler = 4 * np.pi**2 * K / L**2
    P_ext = k / 2 * (1 - np.sqrt(1 - 4 * P_euler / k))  # P (1 - P/k) = P_euler
    deltas = np.array(DELTA_OVER_EULER) * P_euler * L / k  # straight rod: P = k delta/L
    up, down = branch(scene, L, deltas, +1.0), branch(scene, L, deltas, -1.0)
    P_c = critical_load(up, L)

    Lu, Fu = scene.data["units"]["length"], scene.data["units"]["force"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for rows, style, name in ((up, "o-", "up"), (down, "x--", "down")):
        axes[0].plot(deltas, [r["P"] for r in rows], style, mfc="none", label=name)
        axes[1].plot(deltas, [r["y_mid"] for r in rows], style, mfc="none", label=name)
    axes[0].axhline(P_euler, color="k", lw=0.8, label=r"Euler $4\pi^2K/L^2$")
    axes[0].set(xlabel=rf"end shortening $\delta$ [{Lu}]", ylabel=f"compressive load $P$ [{Fu}]",
                title="load vs end shortening")
    axes[1].set(xlabel=rf"end shortening $\delta$ [{Lu}]", ylabel=f"largest deflection $y$ [{Lu}]",
                title="buckling: deflection jumps from 0")
    for ax in axes[:2]:
        ax.legend()
    for rows, name in ((up, "up"), (down, "down")):
        draw_shape(axes[2], rows[-1]["data"], Lu, legend=name == "up")
    axes[2].set_title(rf"$\delta$ = {deltas[-1]:.2e}: energies {up[-1]['energy']:.10g}, {down[-1]['energy']:.10g}",
                      fontsize="medium")
    axes[2].set_aspect("auto")
    fig.suptitle("Clamped-clamped birod buckling (Sec. 5.4): both directions")
    path = save_figure(fig, out_dir / "buckling_clamped.png")
    out = dict(P_critical=P_c, P_euler=P_euler, P_extensible=P_ext, K=K, k=k, deltas=deltas,
               max_abs_y_up=[abs(r["y_mid"]) for r in up], max_abs_y_down=[abs(r["y_mid"]) for r in down],
               y_up=up[-1]["y_mid"], y_down=down[-1]["y_mid"],
               energy_up=up[-1]["energy"], energy_down=down[-1]["energy"])
    print(f"wrote {path}; critical load {P_c:.6g} vs Euler {P_euler:.6g} (extensible {P_ext:.6g}); "
          f"energies up {out['energy_up']:.12g}, down {out['energy_down']:.12g}")
    return path, out


if __name__ == "__main__":
    main(*sys.argv[1:])
