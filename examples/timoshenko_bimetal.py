"""Timoshenko's bimetallic strip (paper Sec. 3.1.3 ex. 1 and Sec. 5.3, Timoshenko's (5.37)).

Two welded strips (h- = 0.3, E- = 2e5, c- = 1.2e-5; h+ = 0.5, E+ = 1e5, c+ = 1.9e-5; width 10,
length 100, a = 0.4) are heated by dT = t: gamma-+ = 1 + c-+ dT. The scene
configs/timoshenko-bimetal.yaml is built once and dT is swept with warm starts. The birod's
reference curvature |uhat2| is compared with Timoshenko's small-deflection result (5.37)

    u = 6 (c+ - c-) dT (1 + m)^2 / (h (3 (1 + m)^2 + (1 + m n)(m^2 + 1/(m n)))),

h = h- + h+, m = h-/h+, n = E-/E+. The ratio tends to 1 as dT -> 0 (Sec. 5.3 recovers (5.37) at
first order in c dT); the birod keeps the exact dependence on g (5.39).
Run: python examples/timoshenko_bimetal.py [OUT_DIR]  (writes timoshenko_bimetal.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import yaml

from birod_ocp import Problem, load_scenes
from birod_ocp.post.plots import draw_shape, save_figure

ROOT = Path(__file__).resolve().parents[1]
DELTA_T = [1, 2, 5, 10, 20, 50, 100, 200, 500]


def timoshenko_curvature(dT, h_minus, h_plus, E_minus, E_plus, c_minus, c_plus):
    """(5.37): curvature of a bimetallic strip heated by dT (small deflections)."""
    m, n, h = h_minus / h_plus, E_minus / E_plus, h_minus + h_plus
    return 6 * (c_plus - c_minus) * dT * (1 + m) ** 2 / (h * (3 * (1 + m) ** 2 + (1 + m * n) * (m**2 + 1 / (m * n))))


def strip_data(scene):
    """Thicknesses, moduli and expansion coefficients of the strips, read from the scene as written."""
    doc = yaml.safe_load(scene.to_yaml())
    rod = lambda k: (float(doc["rods"][k]["section"]["thickness"]),
                     float(doc["rods"][k]["material"]["youngs_modulus"]), float(doc["growth"][k]["thermal"]))
    (hm, Em, cm), (hp, Ep, cp) = rod("minus"), rod("plus")
    return dict(h_minus=hm, h_plus=hp, E_minus=Em, E_plus=Ep, c_minus=cm, c_plus=cp)


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "timoshenko-bimetal.yaml")[0]
    strips = strip_data(scene)
    prob = Problem(scene)
    dTs = np.array(DELTA_T, float)
    uhat, res = [], None
    for dT in dTs:
        res = prob.solve(p={"t": dT}, guess=res)
        if not res.success:
            raise RuntimeError(f"dT = {dT}: {res.message}")
        uhat.append(res.summary["reference_curvature_uhat2"]["mean"])
    ratios = np.abs(uhat) / timoshenko_curvature(dTs, **strips)
    Lu, Tu = scene.data["units"]["length"], scene.data["units"]["temperature"]

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    a1.semilogx(dTs, ratios, "o-", mfc="none")
    a1.axhline(1.0, color="k", lw=0.8)
    a1.set_xlabel(rf"temperature change $\Delta T$ [{Tu}]")
    a1.set_ylabel(r"$|\hat u_2|\, /\, \hat u_{\mathrm{Timo}}$ (5.37)")
    a1.set_title("birod reference curvature vs Timoshenko")
    draw_shape(a2, prob.samples(res, 201), Lu)
    a2.set_title(rf"strip at $\Delta T$ = {dTs[-1]:g} {Tu} (clamped at the dot)")
    fig.suptitle("Timoshenko's bimetallic strip (Sec. 5.3)")
    path = save_figure(fig, out_dir / "timoshenko_bimetal.png")
    print(f"wrote {path}; |uhat2|/u_Timo from {ratios[0]:.7f} (dT = {dTs[0]:g}) to {ratios[-1]:.5f} (dT = {dTs[-1]:g})")
    return path, dTs, ratios


if __name__ == "__main__":
    main(*sys.argv[1:])
