"""Paper Fig. 14 (Sec. 7.4): unloaded birods with hill-shaped V(theta), each with its single
equilibrium, and the reference shapes of the unglued sub-rods.

Scenes configs/fig14-hill-shapes.yaml (identical inextensible isotropic rods, Gamma = 2/3, free
glue, a = 1, L0 = 18): Example 1 (g = 1, Uhat2 = Uhat3 = 0), Example 2 (g = 5/4), Example 3
(g = 1, Uhat3 = 1/5), each with (Uhat0, Uhat1) = (0, 0), (1/2, 0), (0, 1/2) (the chord components
of the reference curvatures (6.45); the config's header gives the map to u1+-). Each is solved
once from the straight, untwisted guess: with a hill-shaped V there is one equilibrium (Sec. 7.3),
theta sits on the maximum of V if Uhat0 = 0 and goes over it, between equal heights of V, if
Uhat0 != 0 (theta'(0) = theta'(L) = Uhat0/a, (6.56)); Uhat1 bends the birod about the chord
(U = Uhat1/(2a) at g = 1, (6.54)). The extra scene fig14-ex3-1-polar carries Example 3's twist in
the polar angles; its helix must be the same.
Run: python examples/fig14_hill_shapes.py [OUT_DIR]   (writes fig14_hill_shapes.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fig12_18_common import Potential, reference_rod  # noqa: E402

from birod_ocp import Problem, load_scenes  # noqa: E402
from birod_ocp.models.homogeneous import classify_potential  # noqa: E402
from birod_ocp.post.plots import draw_shape3d, save_figure  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = {1: dict(g=1.0, U2=0.0, U3=0.0), 2: dict(g=1.25, U2=0.0, U3=0.0), 3: dict(g=1.0, U2=0.0, U3=0.2)}
COLUMNS = {1: (0.0, 0.0), 2: (0.5, 0.0), 3: (0.0, 0.5)}  # (Uhat0, Uhat1)
MESH_SAMPLES = 31  # intervals + 1: the mesh points, where Gauss collocation is superconvergent


def _uhat(scene, rod):
    return [scene.data["rods"][rod]["intrinsic"][n].value for n in ("u1", "u2", "u3")]


def _draw(ax, d, scene, g):
    """The birod (both rods, spokes) and, beside it, the unglued sub-rods' reference shapes."""
    draw_shape3d(ax, d, "-", spokes=36)
    pts = np.vstack([np.concatenate([d[f"{c}_minus"], d[f"{c}_plus"]]) for c in "xyz"])
    shift = np.array([pts[0].max() - pts[0].min() + 3.0, 0.0, 0.0])
    allp = [pts]
    for rod, style, L in (("minus", dict(color="b", ls=":"), 18.0), ("plus", dict(color="r", ls=":"), 18.0 * g)):
        r = reference_rod(_uhat(scene, rod), L) + (shift + np.array([pts[0].max(), 0, 0]) if rod == "plus"
                                                   else shift + np.array([pts[0].max() - 1.5, 0, 0]))[:, None]
        ax.plot(*r, lw=0.8, **style)
        allp.append(r)
    allp = np.hstack(allp)
    c, h = allp.mean(axis=1), 0.5 * np.ptp(allp, axis=1).max()
    ax.set_xlim(c[0] - h, c[0] + h), ax.set_ylim(c[1] - h, c[1] + h), ax.set_zlim(c[2] - h, c[2] + h)
    ax.get_legend().remove()


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scenes = {sc.name: sc for sc in load_scenes(ROOT / "configs" / "fig14-hill-shapes.yaml")}
    th = np.linspace(-np.pi / 2, np.pi / 2, 361)
    fig = plt.figure(figsize=(17, 13))
    cases = {}
    for i, (ex, par) in enumerate(EXAMPLES.items()):
        axV = fig.add_subplot(3, 4, 4 * i + 1)
        for j, (col, (U0, U1)) in enumerate(COLUMNS.items()):
            name = f"fig14-ex{ex}-{col}"
            prob = Problem(scenes[name])
            res = prob.solve()
            d = prob.samples(res, 401)
            dm = prob.samples(res, MESH_SAMPLES)
            P = Potential(prob.model, g=par["g"])
            Vmesh = P.model_units(dm["theta"])
            H = 0.5 * P.m * dm["omega"] ** 2 + Vmesh  # the sliding ball's energy (7.2), s0 units
            cases[name] = {"example": ex, "U0": U0, "U1": U1, **par, "success": res.success, "status": res.status,
                           "iterations": res.iterations, "solve_s": res.timing["solve_s"],
                           "energy": res.summary["elastic_energy"],
                           "shape": classify_potential(prob.model)["shape"] if j == 0 else None,
                           "mesh": {k: dm[k] for k in ("s0", "theta", "omega", "U")}, "V_ends": Vmesh[[0, -1]],
                           "H_ptp": float(np.ptp(H)), "helix": res.summary.get("helix_minus")}
            if j == 0:
                axV.plot(th, P.paper_units(th), "b-", lw=1)
            lab = rf"$\hat{{\mathcal{{U}}}}_0$={U0:g}, $\hat{{\mathcal{{U}}}}_1$={U1:g}"
            if np.ptp(d["theta"]) > 1e-6:  # over the hill: the trajectory
                axV.plot(d["theta"], P.paper_units(d["theta"]), "-", lw=4, alpha=0.6, label=lab)
            else:  # on the maximum
                axV.plot(d["theta"][:1], P.paper_units(d["theta"][:1]), "o", ms=12 - 4 * j, label=lab)
            ax = fig.add_subplot(3, 4, 4 * i + 2 + j, projection="3d")
            _draw(ax, d, scenes[name], par["g"])
            ax.set_title(rf"Ex. {ex}: $\hat{{\mathcal{{U}}}}_0$={U0:g}, $\hat{{\mathcal{{U}}}}_1$={U1:g}; "
                         rf"$\theta\in$[{d['theta'].min():.3f}, {d['theta'].max():.3f}]", fontsize=9)
        axV.set_xlabel(r"$\theta$")
        axV.set_ylabel("V (units of (7.6))")
        axV.set_title(rf"Ex. {ex}: g = {par['g']:g}, $\hat{{\mathcal{{U}}}}_3$ = {par['U3']:g}, "
                      + cases[f"fig14-ex{ex}-1"]["shape"], fontsize=10)
        axV.legend(fontsize="x-small")
    fig.suptitle("Fig. 14: hill-shaped V - the single unloaded equilibrium (solid: minus blue, plus red, "
                 "spokes grey); dotted, beside it: the sub-rods' reference shapes")
    fig.subplots_adjust(left=0.04, right=0.98, bottom=0.04, top=0.93, wspace=0.15, hspace=0.25)
    path = save_figure(fig, out_dir / "fig14_hill_shapes.png", dpi=90, tight=False)
    # Example 3 with twisted polar angles instead of intrinsic twist
    prob = Problem(scenes["fig14-ex3-1-polar"])
    res = prob.solve()
    cases["fig14-ex3-1-polar"] = {"success": res.success, "status": res.status,
                                  "theta": prob.samples(res, MESH_SAMPLES)["theta"],
                                  "energy": res.summary["elastic_energy"], "helix": res.summary.get("helix_minus")}
    print(f"wrote {path}")
    for name, c in cases.items():
        th_ = c["mesh"]["theta"] if "mesh" in c else c["theta"]
        print(f"{name:18s} {c['status']:8s} theta in [{th_.min():+.6f}, {th_.max():+.6f}]  energy {c['energy']:.6f}")
    return path, cases


if __name__ == "__main__":
    main(*sys.argv[1:])
