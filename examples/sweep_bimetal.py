"""A thick, soft bilayer heated from dT = 0 to 200 K by a growth-time sweep (paper Sec. 3.1.3
ex. 1 and Sec. 5.3), against Timoshenko's linear law (5.37)

    u = 6 (c+ - c-) dT (1 + m)^2 / (h (3 (1 + m)^2 + (1 + m n)(m^2 + 1/(m n)))),
    h = h- + h+,  m = h-/h+,  n = E-/E+.

configs/sweep-bimetal.yaml is built once and t = dT is swept by natural continuation with warm
starts (100 steps, every one a milestone). The free strip's curvature is its reference curvature
|uhat2| (no load). At small dT the two agree to first order in c dT (Sec. 5.3 recovers (5.37));
at large dT the plus strip is 40 % longer and the birod, which keeps the exact dependence on g
(5.39), bends less than the linear law: they part.
Run: python examples/sweep_bimetal.py [OUT_DIR]   (writes sweep_bimetal.png and OUT_DIR/sweep-bimetal/)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import yaml

from birod_ocp import load_scenes
from birod_ocp.sweep import run_sweep
from birod_ocp.post.plots import save_figure

ROOT = Path(__file__).resolve().parents[1]


def timoshenko_curvature(dT, h_minus, h_plus, E_minus, E_plus, c_minus, c_plus):
    """(5.37), with h = h- + h+ the total thickness (2a in the paper's notation)."""
    m, n, h = h_minus / h_plus, E_minus / E_plus, h_minus + h_plus
    return 6 * (c_plus - c_minus) * dT * (1 + m) ** 2 / (h * (3 * (1 + m) ** 2 + (1 + m * n) * (m**2 + 1 / (m * n))))


def strip_data(scene) -> dict:
    doc = yaml.safe_load(scene.to_yaml())
    get = lambda k: (float(doc["rods"][k]["section"]["thickness"]), float(doc["rods"][k]["material"]["youngs_modulus"]),
                     float(doc["growth"][k]["thermal"]))
    (hm, Em, cm), (hp, Ep, cp) = get("minus"), get("plus")
    return dict(h_minus=hm, h_plus=hp, E_minus=Em, E_plus=Ep, c_minus=cm, c_plus=cp)


def main(out_dir=ROOT / "examples" / "out", steps=None, overrides=()):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "sweep-bimetal.yaml", overrides=list(overrides))[0]
    res = run_sweep(scene, checkpoint=out_dir / "sweep-bimetal", **({"steps": steps} if steps else {}))
    if not res.success:
        raise RuntimeError(f"sweep failed: {res.message}")
    dT = res.column("parameter")
    u_birod = np.abs(res.column("reference_curvature_uhat2.mean"))
    u_timo = timoshenko_curvature(dT, **strip_data(scene))
    ratio = np.divide(u_birod, u_timo, out=np.ones_like(u_birod), where=u_timo > 0)
    units = scene.data["units"]

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(15, 4.2))
    a1.plot(dT, u_birod, "-", label="birod |uhat2| (sweep)")
    a1.plot(dT, u_timo, "--", label="Timoshenko (5.37)")
    a1.set_xlabel(f"dT [{units['temperature']}]")
    a1.set_ylabel(f"curvature [1/{units['length']}]")
    a1.legend()
    a2.plot(dT[1:], ratio[1:], "o-", ms=2)
    a2.axhline(1.0, color="k", lw=0.8)
    a2.set_xlabel(f"dT [{units['temperature']}]")
    a2.set_ylabel("|uhat2| / u_Timo")
    with np.load(out_dir / "sweep-bimetal" / "steps.npz") as z:
        for k in np.linspace(0, len(res.steps) - 1, 6).astype(int):
            a3.plot(z[f"{k}/x"], z[f"{k}/y"], label=f"dT = {dT[k]:g}")
    a3.set_aspect("equal")
    a3.legend(fontsize=7)
    a3.set_title("strip shapes (clamped at the origin)")
    fig.suptitle("Heated bilayer: birod vs Timoshenko's linear law")
    path = save_figure(fig, out_dir / "sweep_bimetal.png", dpi=110)
    print(f"wrote {path}; |uhat2|/u_Timo = {ratio[1]:.5f} at dT = {dT[1]:g}, {ratio[-1]:.4f} at dT = {dT[-1]:g}")
    return path, dT, u_birod, u_timo, res


if __name__ == "__main__":
    main(*sys.argv[1:])
