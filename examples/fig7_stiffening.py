"""Paper Fig. 7: the stiffness mu of a neo-Hookean line birod grows with differential growth g.

The scene configs/fig7-neo-hookean-stiffening.yaml is built once; the growth time t (= g) is
swept with warm starts. The birod's mu is dN3/dalpha(1)/3 from the solved reference state,
compared with the closed form (4.14). Run: python examples/fig7_stiffening.py [OUT_DIR]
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


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "fig7-neo-hookean-stiffening.yaml")[0]
    prob = Problem(scene)
    gs = np.logspace(-1, 1, 41)
    res = None
    order = np.argsort(np.abs(np.log(gs)))  # start at g = 1 and continue outwards
    vals = np.empty_like(gs)
    for i in order:
        prev = res if res is not None and abs(np.log(gs[i])) > 0 else None
        res = prob.solve(p={"t": gs[i]}, guess=prev)
        if not res.success:
            raise RuntimeError(f"g = {gs[i]}: {res.message}")
        vals[i] = res.summary["birod_stiffness_dN3_dalpha"] / 3.0
    r = 1.0  # mu+/mu-
    closed = (1 + r / gs**2) ** (1 / 3) * (1 + gs * r) ** (2 / 3)  # (4.14), mu- = 1
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.semilogx(gs, closed, "k-", label="(4.14)")
    ax.semilogx(gs, vals, "o", mfc="none", label="birod_ocp (collocation + IPOPT)")
    ax.set_xlabel("differential growth $g = L^+/L^-$")
    ax.set_ylabel(r"birod stiffness $\mu/\mu^-$")
    ax.set_title(r"Fig. 7: neo-Hookean birod, $\mu^+/\mu^- = 1$")
    ax.legend()
    path = save_figure(fig, out_dir / "fig7_stiffening.png")
    err = float(np.max(np.abs(vals / closed - 1)))
    print(f"wrote {path}; max relative deviation from (4.14): {err:.1e}")
    return path, err


if __name__ == "__main__":
    main(*sys.argv[1:])
