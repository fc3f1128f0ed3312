"""Paper Figs 15-16 (Sec. 7.4): every unloaded equilibrium of a birod with an M-shaped V(theta)
from a large reference curvature: L+ = L- = 18, g = 1, Uhat2 = g a u2 = 9/10, Uhat0 = Uhat1 =
Uhat3 = 0, identical inextensible isotropic rods (Gamma = 2/3), free glue
(configs/fig15-16-large-u2.yaml).

`enumerate_branches` solves, by collocation, one state per extremum of the model's V (the two
helices at the maxima, theta < 0 right-handed and theta > 0 left-handed, and the planar state at
the minimum theta = 0) and the k-oscillating states about the minimum, k = 1..floor(kappa L/pi)
with kappa the small-oscillation wavenumber, each seeded from the first integral (7.2).
Fig. 15 (fig15_16_constant.png): per constant branch, V/(E+E-) with the state's dot, theta(S-)
and the 3D shape with spokes. Fig. 16 (fig15_16_oscillating.png): k = 1, 2, 3, 5 with the k times
covered trajectory on V/(E+E-) and the shapes.
Run: python examples/fig15_16_large_u2.py [OUT_DIR]
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fig12_18_common import run_branches  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main(out_dir=ROOT / "examples" / "out"):
    return run_branches(ROOT / "configs" / "fig15-16-large-u2.yaml", out_dir, "fig15_16", ks=(1, 2, 3, 5),
                        const_order=("right", "left", "planar"),
                        title=r"Figs 15-16: L = 18, g = 1, Uhat2 = 0.9")


if __name__ == "__main__":
    main(*sys.argv[1:])
