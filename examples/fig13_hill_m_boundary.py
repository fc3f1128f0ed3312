"""Paper Fig. 13 (Sec. 7.3): the boundary between hill- and M-shaped V(theta) in the (Uhat2, g)
plane, twistless (phi = Uhat3 = 0), for Gamma = 2/3 and a few other Gamma.

Computed from the model only, two ways:
  boundary   for each g, Brent's method on u2 for V''(0) = -L_thth(0, 0) = 0, L the reduced
             Lagrangian of the model (`reduced_lagrangian`: exact second derivative by CasADi AD
             of the sub-rods' energy); Uhat2 = g a u2 (errata E9);
  regions    `classify_potential` of the model's V on a grid of (Uhat2, g) for Gamma = 2/3: 'hill'
             (one maximum in (-pi/2, pi/2)), 'M' (max, min, max) or 'other' (a minimum at 0 whose
             maxima have left (-pi/2, pi/2): Uhat2 >= g, i.e. g - Uhat2 <= 0 in (7.7)).
Both are compared with the parabola (7.9), Uhat2 = g - (1 - Gamma)(1 - g + g^2).
Run: python examples/fig13_hill_m_boundary.py [OUT_DIR]   (writes fig13_hill_m_boundary.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fig12_18_common import GAMMA, overrides  # noqa: E402

from birod_ocp import load_scenes  # noqa: E402
from birod_ocp.models.homogeneous import classify_potential, reduced_lagrangian  # noqa: E402
from birod_ocp.models.spatial import SpatialModel  # noqa: E402
from birod_ocp.post.plots import save_figure  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
GAMMAS = (0.5, GAMMA, 0.8, 1.0)
G_BOUNDARY = np.linspace(0.25, 5.0, 9)
GRID_U2 = np.linspace(-1.9, 1.45, 10)  # no grid point within 1e-3 of any parabola (7.9) or of Uhat2 = g
GRID_G = np.linspace(0.33, 4.9, 9)
XTOL = 1e-12  # Brent's bracket on a u2; Uhat2 = g a u2 is then known to g * XTOL <= 5e-12


def parabola(g, Gamma):
    """(7.9): the hill/M boundary Uhat2(g)."""
    return g - (1 - Gamma) * (1 - g + g**2)


def model_for(base, g, U2, Gamma):
    return SpatialModel(base.with_overrides(overrides(g=g, U2=U2, Gamma=Gamma)))


def curvature_at_zero(base, g, U2, Gamma):
    """V''(0) of the model's V (= -L_thth at theta = theta' = 0)."""
    return -float(reduced_lagrangian(model_for(base, g, U2, Gamma))(0.0, 0.0)[3])


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base = load_scenes(ROOT / "configs" / "fig12-13-potential.yaml")[0]
    out = {"boundary": {}, "grid": None}
    fig, ax = plt.subplots(figsize=(7, 5.5))
    # regions, Gamma = 2/3: the model's classification at every grid point
    shapes = np.empty((GRID_G.size, GRID_U2.size), dtype=object)
    for i, g in enumerate(GRID_G):
        for j, U2 in enumerate(GRID_U2):
            shapes[i, j] = classify_potential(model_for(base, g, U2, GAMMA))["shape"]
    code = np.vectorize({"hill": 0, "M": 1, "other": 2}.get)(shapes)
    ax.pcolormesh(GRID_U2, GRID_G, code, shading="nearest", cmap=matplotlib.colors.ListedColormap(
        ["#fff2a8", "#f4a582", "#d6604d"]), vmin=-0.5, vmax=2.5, alpha=0.8)
    out["grid"] = {"U2": GRID_U2, "g": GRID_G, "shapes": shapes}
    # boundaries: V''(0) = 0 by Brent's method on a u2 (V''(0) changes sign across it)
    for Gamma in GAMMAS:
        U2s = []
        for g in G_BOUNDARY:
            u = brentq(lambda u2: curvature_at_zero(base, g, g * u2, Gamma), -10.0, 10.0, xtol=XTOL, rtol=1e-15)
            U2s.append(g * u)
        U2s = np.array(U2s)
        ref = parabola(G_BOUNDARY, Gamma)
        out["boundary"][Gamma] = {"g": G_BOUNDARY, "U2": U2s, "parabola": ref,
                                  "max_abs_diff": float(np.abs(U2s - ref).max())}
        main_curve = Gamma == GAMMA
        gg = np.linspace(0.0, 5.0, 200)
        ax.plot(parabola(gg, Gamma), gg, "b-" if main_curve else "k--", lw=2 if main_curve else 1,
                label=r"(7.9), $\Gamma$ = 2/3" if main_curve else (r"(7.9), other $\Gamma$" if Gamma == GAMMAS[0]
                                                                    else None))
        ax.plot(U2s, G_BOUNDARY, "bo" if main_curve else "k.", ms=5 if main_curve else 4,
                label=r"model: $V''(0) = 0$" if main_curve else None)
        if not main_curve:  # label at the vertex g = 2 (Gamma = 1: the line Uhat2 = g, at g = 1.25)
            gl = 2.0 if Gamma < 1 else 1.25
            ax.annotate(rf"$\Gamma$={Gamma:.2g}", (parabola(gl, Gamma) + 0.03, gl), fontsize=8)
    ax.set_xlim(GRID_U2[0] - 0.15, GRID_U2[-1] + 0.15)
    ax.set_ylim(0, 5.1)
    ax.set_xlabel(r"$\hat{\mathcal{U}}_2 = g\,a\,\hat u_2$")
    ax.set_ylabel("$g$")
    ax.text(-1.6, 1.2, "hill", fontsize=12)
    ax.text(0.6, 4.3, "M", fontsize=12)
    ax.set_title("Fig. 13: hill (light) / M (dark; darkest: maxima beyond $\\pm\\pi/2$)\n"
                 "regions classified from the model's V; boundary $V''(0)=0$ vs (7.9)", fontsize=9)
    ax.legend(fontsize="small", loc="lower left")
    path = save_figure(fig, out_dir / "fig13_hill_m_boundary.png", dpi=110)
    print(f"wrote {path}")
    for Gamma, b in out["boundary"].items():
        print(f"Gamma = {Gamma:.4g}: max |Uhat2_model - (7.9)| = {b['max_abs_diff']:.2e} over {b['g'].size} g")
    print("grid shapes:", {s: int((shapes == s).sum()) for s in ("hill", "M", "other")})
    out["path"] = path
    return out


if __name__ == "__main__":
    main(*sys.argv[1:])
