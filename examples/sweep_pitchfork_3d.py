"""The pitchfork of a growing homogeneous 3D birod (paper Sec. 7.3, issue 7): identical
inextensible rods, U2 = 0, Gamma = 2/3, free glue and ends, differential growth g = t from 1 to 5
(configs/sweep-pitchfork-3d.yaml).

The straight state is the only one while V(theta) is hill shaped; at the hill/M boundary (7.9),
g* = 2 + sqrt(3) (errata E9), two helical branches are born. The sweep detects the branch point
(det G_V changes sign), locates it, and follows both new branches by pseudo-arclength: on them
theta is uniform, theta = +-theta*(g) with cos theta* = B/A, the extremum of the corrected
V(theta) = B cos theta - (A/4) cos 2 theta (E9: A = (1 - Gamma)(g^2 + 1/g), B = 1 + g for
identical rods with U2 = 0), drawn dashed for comparison. The left panel is the bifurcation
diagram (mean theta vs g, every branch), the right one the helix at the end of branch 1.
Run: python examples/sweep_pitchfork_3d.py [OUT_DIR]   (writes sweep_pitchfork_3d.png and
OUT_DIR/sweep-pitchfork-3d/)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy

from birod_ocp import load_scenes  # noqa: E402
from birod_ocp.post.plots import draw_shape3d, save_figure  # noqa: E402
from birod_ocp.sweep import run_sweep  # noqa: E402

GAMMA = 2 / 3


def theta_star(g):
    """Helix angle of identical rods with U2 = 0 from the corrected (7.5) (E9): cos theta = B/A;
    0 while V is hill shaped (B >= A)."""
    g = np.asarray(g, float)
    A, B = (1 - GAMMA) * (g**2 + 1 / g), 1 + g
    return np.arccos(np.minimum(1.0, B / A))


def main(out_dir=ROOT / "examples" / "out", overrides=()):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "sweep-pitchfork-3d.yaml", overrides=list(overrides))[0]
    res = run_sweep(scene, checkpoint=out_dir / "sweep-pitchfork-3d")
    if not res.success:
        raise RuntimeError(f"sweep failed: {res.message}")
    bps = [e["parameter"] for e in res.events if e["type"] == "branch_point"]

    fig = plt.figure(figsize=(11.5, 4.6))
    a1 = fig.add_subplot(1, 2, 1)
    g = res.column("parameter")
    for b in sorted({s.branch for s in res.steps}):
        on = res.column("branch") == b
        a1.plot(g[on], res.column("theta.mean")[on], ".-", ms=4, lw=1,
                label="straight (branch 0)" if b == 0 else f"helical branch {b}")
    gg = np.linspace(2 + np.sqrt(3), g.max(), 200)
    for sign in (1, -1):
        a1.plot(gg, sign * theta_star(gg), "k--", lw=0.8, label=r"$\pm\theta^*(g)$, $\cos\theta^* = B/A$ (E9)"
                if sign > 0 else None)
    a1.plot(bps, np.zeros(len(bps)), "ko", mfc="none", ms=8, mew=1.5, label="detected branch points")
    a1.axvline(2 + np.sqrt(3), color="0.6", lw=0.8, ls=":")
    a1.set_xlabel("growth ratio $g = t$")
    a1.set_ylabel(r"mean $\theta$ [rad]")
    a1.set_title(f"pitchfork at g = {bps[0]:.7f} (2 + sqrt 3 = {2 + np.sqrt(3):.7f})" if bps else "no branch point")
    a1.legend(fontsize=7)
    helix = [s for s in res.steps if s.branch == 1]
    if helix:
        with np.load(out_dir / "sweep-pitchfork-3d" / "steps.npz") as z:
            data = {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith(f"{helix[-1].index}/")}
        a2 = fig.add_subplot(1, 2, 2, projection="3d")
        draw_shape3d(a2, data, scene.data["units"]["length"])
        a2.set_title(f"branch 1 at g = {helix[-1].parameter:g}", fontsize=9)
    path = save_figure(fig, out_dir / "sweep_pitchfork_3d.png", dpi=110)
    print(f"wrote {path}; branch points at g = " + ", ".join(f"{p:.7f}" for p in bps))
    return path, res, bps


if __name__ == "__main__":
    main(*sys.argv[1:])
