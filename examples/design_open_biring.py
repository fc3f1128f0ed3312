"""Design: the plus-rod modulus E+ that makes the open biring of Fig. 9 flat (paper Sec. 5.4.2).

configs/design-open-biring-flat.yaml: the inverted biring of configs/open-biring.yaml with the plus
stiffnesses written in a named parameter Eplus. `birod design` minimises int uhat2^2 over log E+
from two starts and finds both flat birings (the paper's E+ = 0.0797742 and 15.4758) as two local
optima, each verified by a forward Newton solve. The figure: uhat2(E+) by forward solves of the
same one NLP (Eplus is an NLP parameter: no rebuild per point), with the designed E+ marked.
Run: python examples/design_open_biring.py [OUT_DIR]  (writes design_open_biring.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from birod_ocp import Problem, load_scenes
from birod_ocp.design import design
from birod_ocp.post.plots import save_figure

ROOT = Path(__file__).resolve().parents[1]


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "design-open-biring-flat.yaml")[0]
    res = design(scene)
    roots = sorted(r.values["Eplus"] for r in res.optima)
    prob = Problem(scene)
    E = np.logspace(-3, 3, 49)
    u, prev = [], None
    for e in E:  # one NLP, the parameter Eplus moved, warm-started along the curve
        prev = prob.solve(p={"Eplus": float(e)}, guess=prev)
        u.append(prev.summary["reference_curvature_uhat2"]["mean"])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(E, u, "k-", label=r"$\hat u_2(E^+)$ (forward solves)")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.plot(roots, [0.0] * len(roots), "ro", label="designed flat birings")
    for r in roots:
        ax.annotate(f"{r:.6g}", (r, 0.0), textcoords="offset points", xytext=(4, 8), fontsize=8)
    ax.set_xlabel(r"$E^+/E^-$")
    ax.set_ylabel(r"reference curvature $\hat u_2$")
    ax.set_title("design-open-biring-flat: both roots of $\\hat u_2 = 0$ (Fig. 9B)")
    ax.legend(fontsize=8)
    path = save_figure(fig, out_dir / "design_open_biring.png")
    return path, roots, res


if __name__ == "__main__":
    main(*sys.argv[1:2])
