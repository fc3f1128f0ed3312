"""Paper Fig. 8b: effective Young's modulus of a rhubarb stalk vs differential growth g, several nu.

E = dN3/dalpha(1) / (A+ + A-) (the Fig. 8b definition) from the solved reference state of the
neo-Hookean pith + Fung skin birod; one Problem per nu (the Fung exponent nu is a scene value),
g swept through the growth time with warm starts. Run: python examples/fig8b_rhubarb.py [OUT_DIR]
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from birod_ocp import Problem, load_scenes
from birod_ocp.post.plots import save_figure

ROOT = Path(__file__).resolve().parents[1]
NUS = (0.0, 0.5, 1.0, 2.0)


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base = load_scenes(ROOT / "configs" / "fig8b-rhubarb.yaml")[0]
    gs = np.linspace(0.5, 1.5, 41)
    start = int(np.argmin(np.abs(gs - 1.0)))
    fig, ax = plt.subplots(figsize=(5, 4))
    curves = {}
    for nu in NUS:
        prob = Problem(base.with_overrides([f"rods.plus.tension_law.fung.nu={nu}"]))
        E = np.empty_like(gs)
        for idx in (range(start, gs.size), range(start - 1, -1, -1)):  # continue from g = 1 outwards
            res = None
            for i in idx:
                res = prob.solve(p={"t": gs[i]}, guess=res)
                if not res.success:
                    raise RuntimeError(f"nu = {nu}, g = {gs[i]}: {res.message}")
                E[i] = res.summary["youngs_modulus_effective"]
        curves[nu] = E
        ax.plot(gs, E, label=rf"$\nu = {nu:g}$")
    ax.set_xlabel("differential growth $g = L^+/L^-$")
    ax.set_ylabel(r"effective Young's modulus $E$")
    ax.set_yscale("log")
    ax.set_title(r"Fig. 8b: rhubarb stalk, $\mu^+/\mu^- = 0.01$, $\mathcal{A}^+ + \mathcal{A}^- = 1$")
    ax.legend()
    path = save_figure(fig, out_dir / "fig8b_rhubarb.png")
    print(f"wrote {path}")
    return path, gs, curves


if __name__ == "__main__":
    main(*sys.argv[1:])
