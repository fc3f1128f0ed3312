"""Paper Figs 17-18 (Sec. 7.4): every unloaded equilibrium of a birod with an M-shaped V(theta)
from a large differential growth: L- = 6.08, g = 5 (the plus rod grown five-fold, L+ = 30.4),
Uhat0 = Uhat1 = Uhat2 = Uhat3 = 0, identical inextensible isotropic rods (Gamma = 2/3), free glue
(configs/fig17-18-large-g.yaml).

As for Figs 15-16 (examples/fig15_16_large_u2.py): helices at the maxima of V (theta > 0
left-handed, theta < 0 right-handed), the planar ring at theta = 0 (multiply covered: its
curvature is (1 - g)/a), and the k-oscillating states about theta = 0. Fig. 17
(fig17_18_constant.png): left helix, right helix, planar; Fig. 18 (fig17_18_oscillating.png):
k = 1, 2, 3, 5. As the paper notes, the oscillating states at g >> 1 make the spokes
interpenetrate (the model has no contact).
Run: python examples/fig17_18_large_g.py [OUT_DIR]
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fig12_18_common import run_branches  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main(out_dir=ROOT / "examples" / "out"):
    return run_branches(ROOT / "configs" / "fig17-18-large-g.yaml", out_dir, "fig17_18", ks=(1, 2, 3, 5),
                        const_order=("left", "right", "planar"),
                        title=r"Figs 17-18: L- = 6.08, g = 5, Uhat2 = 0")


if __name__ == "__main__":
    main(*sys.argv[1:])
