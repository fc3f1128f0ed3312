"""Design: a piecewise-constant growth of the plus rod (4 segments) for a target reference
curvature profile of a free-end planar birod (configs/design-growth-profile.yaml).

The four segments' growth stretches are NLP unknowns of one IPOPT problem together with the
equilibrium; the reference state is local, so each segment's growth is that of a uniform birod with
the segment's target curvature (checked in tests/test_design.py by a root-finder). The figure: the
target and the designed uhat2(s0), and the designed growth profile.
Run: python examples/design_growth_profile.py [OUT_DIR]  (writes design_growth_profile.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from birod_ocp import load_scenes
from birod_ocp.design import design
from birod_ocp.post.plots import save_figure

ROOT = Path(__file__).resolve().parents[1]
TARGET = (-0.5, -1.0, -1.5, -0.75)  # uhat2 on the four quarters of s0 (the scene's target expression)


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "design-growth-profile.yaml")[0]
    res = design(scene)
    data = res.problem.samples(res.best.forward, 401)
    growth = [res.values[f"d_growth_plus_stretch_{k}"] for k in range(4)]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    a1.stairs(TARGET, np.linspace(0, 1, 5), color="r", lw=3, alpha=0.4, label="target")
    a1.plot(data["s0"], data["uhat2"], "k-", lw=1.2, label="designed birod")
    a1.set_xlabel("$s_0$")
    a1.set_ylabel(r"reference curvature $\hat u_2$")
    a1.legend(fontsize=8)
    a2.stairs(growth, np.linspace(0, 1, 5), color="C0", lw=2, label=r"designed $\gamma^+$")
    a2.axhline(1.0, color="0.7", lw=0.8)
    a2.set_xlabel("$s_0^+$")
    a2.set_ylabel(r"growth stretch $\gamma^+$")
    a2.legend(fontsize=8)
    fig.suptitle("design-growth-profile: 4 growth segments for a curvature profile")
    seg = np.minimum((4 * data["s0"]).astype(int), 3)   # the quarter of each sample (s0 in [0, 1])
    inside = np.abs(4 * data["s0"] - np.round(4 * data["s0"])) > 1e-9  # not on a segment end
    mismatch = float(np.max(np.abs(np.asarray(TARGET)[seg] - data["uhat2"])[inside]))
    path = save_figure(fig, out_dir / "design_growth_profile.png")
    return path, growth, mismatch, res


if __name__ == "__main__":
    main(*sys.argv[1:2])
