"""Closed birings (paper Sec. 5.4.2 "Closed biring", (5.45), App. C; Sec. 5.4.1 (5.42)).

1. The inverted biring of Fig. 9 (configs/closed-biring.yaml, scene 1: R+ = 1, R- = 0.9, a = 0.1,
   E- = 1) closed into a ring (`boundary: closed`) for several E+. App. C: closing a rod with
   constant reference curvature and linear, diagonal laws does not stretch it, alpha = 1, so the
   ring radius is r_ring = L/(2 pi) with L the open biring's reference length, and (5.45)
   L = 2 pi R-/g-, 1/g- = 1 + beta (g - 1), beta = kappa/(g + kappa), kappa = k+/k- = E+/E-,
   g = R+/R-. The radius is measured on the solved shape (mean distance of the centreline to its
   centroid) and from the curvature alpha/u2.
2. The trivially fitting biring R- = R+ + a (scene 2): the sub-rods fit in their reference
   state, so the closed biring is stress free (elastic energy 0) and the sub-rod radii are R-+
   (5.43).
Run: python examples/closed_biring.py [OUT_DIR]  (writes closed_biring.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from birod_ocp import Problem, load_scenes
from birod_ocp.post.plots import draw_shape, save_figure

ROOT = Path(__file__).resolve().parents[1]
E_PLUS = [1e-2, 1e-1, 1.0, 10.0, 100.0]
A_DIST = 0.1


def stiffnesses(E, radius=A_DIST / 2):
    """(5.44): stretch k = E pi r^2 and bend K = E pi r^4 / 4 of a circular section of radius r."""
    return E * np.pi * radius**2, E * np.pi * radius**4 / 4


def solved(scene):
    prob = Problem(scene)
    res = prob.solve()
    if not res.success:
        raise RuntimeError(f"{scene.name}: {res.message}")
    return res, prob.samples(res, 201)


def ring_radius(x, y):
    """Mean distance of closed-curve samples (first point repeated last) to their centroid."""
    xc, yc = x[:-1].mean(), y[:-1].mean()
    return float(np.hypot(x - xc, y - yc).mean())


def radius_5_45(R_minus, R_plus, E_minus, E_plus):
    """(5.45): r_ring = L/(2 pi) = R- (1 + beta (g - 1)), beta = kappa/(g + kappa) (equal sections)."""
    g, kappa = R_plus / R_minus, E_plus / E_minus
    return R_minus * (1 + kappa / (g + kappa) * (g - 1))


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    inverted, fitting = load_scenes(ROOT / "configs" / "closed-biring.yaml")
    rods = inverted.data["rods"]
    R_minus, R_plus = 1 / rods["minus"]["intrinsic"]["u2"].value, 1 / rods["plus"]["intrinsic"]["u2"].value
    rows, shapes = [], {}
    for Ep in E_PLUS:
        k, K = stiffnesses(Ep)
        res, d = solved(inverted.with_overrides([f"rods.plus.stiffness.stretch={float(k)!r}",
                                                 f"rods.plus.stiffness.bend={float(K)!r}"]))
        rows.append(dict(E_plus=Ep, radius_shape=ring_radius(d["x"], d["y"]),
                         radius_curvature=float(np.mean(d["alpha"] / d["u2"])),
                         L_over_2pi=res.summary["reference_length_L"] / (2 * np.pi),
                         radius_5_45=radius_5_45(R_minus, R_plus, 1.0, Ep),
                         max_abs_alpha_minus_1=float(np.abs(d["alpha"] - 1).max()),
                         elastic_energy=res.summary["elastic_energy"]))
        if Ep == 1.0:
            shapes[rf"inverted, $E^+ = 1$, $r$ = {rows[-1]['radius_shape']:.4f}"] = d
    res_f, d_f = solved(fitting)
    fit = dict(elastic_energy=res_f.summary["elastic_energy"],
               radius_minus=ring_radius(d_f["x_minus"], d_f["y_minus"]),
               radius_plus=ring_radius(d_f["x_plus"], d_f["y_plus"]),
               R_minus=1 / fitting.data["rods"]["minus"]["intrinsic"]["u2"].value,
               R_plus=1 / fitting.data["rods"]["plus"]["intrinsic"]["u2"].value,
               max_abs_stress=float(max(np.abs(d_f[n]).max() for n in ("n3_minus", "n3_plus", "m2_minus", "m2_plus"))))
    shapes[rf"fitting (5.42), energy {fit['elastic_energy']:.1e}"] = d_f

    Lu = inverted.data["units"]["length"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    E = np.array(E_PLUS)
    Ef = np.logspace(np.log10(E[0]), np.log10(E[-1]), 200)
    axes[0].semilogx(Ef, radius_5_45(R_minus, R_plus, 1.0, Ef), "k-", label="(5.45)")
    axes[0].semilogx(E, [r["radius_shape"] for r in rows], "o", mfc="none", label="closed ring (shape)")
    axes[0].semilogx(E, [r["L_over_2pi"] for r in rows], "x", label=r"$L/2\pi$ (open biring)")
    axes[0].set_xlabel(r"$E^+$ ($E^- = 1$)")
    axes[0].set_ylabel(f"ring radius [{Lu}]")
    axes[0].set_title(r"inverted closed biring, $R^- = 0.9$, $R^+ = 1$")
    axes[0].legend()
    for ax, (title, d) in zip(axes[1:], shapes.items()):
        draw_shape(ax, d, Lu, legend=ax is axes[1])
        ax.set_title(title)
    path = save_figure(fig, out_dir / "closed_biring.png")
    worst = max(abs(r["radius_shape"] / r["radius_5_45"] - 1) for r in rows)
    print(f"wrote {path}; ring radius vs (5.45): max relative deviation {worst:.1e}; max |alpha - 1| "
          f"{max(r['max_abs_alpha_minus_1'] for r in rows):.1e}; fitting biring energy {fit['elastic_energy']:.1e}")
    return path, rows, fit


if __name__ == "__main__":
    main(*sys.argv[1:])
