"""Linear extensible-inextensible birod (paper Sec. 5.2.3, (5.31)-(5.34)).

configs/extensible-inextensible.yaml: the minus rod is inextensible, so the centreline sits on it
(beta = 0, g- = 1, alpha = 1) and the birod is an inextensible rod with M2 = K (u2 - uhat2) (5.33),

    K = (K+ + g K- + a^2 k+)/g,
    uhat2 = (g (K+ uhat2+ + K- uhat2-) + a k+ (1 - g))/(K+ + g K- + a^2 k+)      (5.34)

(uhat2-+ per unit reference length of each rod; (5.32) prints K-(u2+ - uhat2+) for the minus
moment, read K-(u2- - uhat2-)). The plus rod's growth stretch is t, so g = t; one Problem is
built and g is swept with warm starts. The model's summary uhat2 and stiffness_matrix[0][0]
(dM2/du2, the only entry for an inextensible birod) are compared with (5.34). A loaded check:
an end moment M on the cantilever makes M2 = M uniform, so u2 = uhat2 + M/K along the rod.
Run: python examples/extensible_inextensible.py [OUT_DIR]  (writes extensible_inextensible.png)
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
G_SWEEP = np.linspace(0.8, 1.25, 10)
END_MOMENT = 0.01


def law_5_34(g, K_minus, K_plus, k_plus, u_minus, u_plus, a):
    """(5.34): bending stiffness K and reference curvature uhat2 of the birod."""
    D = K_plus + g * K_minus + a**2 * k_plus
    return D / g, (g * (K_plus * u_plus + K_minus * u_minus) + a * k_plus * (1 - g)) / D


def rod_constants(scene):
    d = scene.data
    rods, num = d["rods"], lambda e: float(e.value)
    return dict(K_minus=num(rods["minus"]["stiffness"]["bend"]), K_plus=num(rods["plus"]["stiffness"]["bend"]),
                k_plus=num(rods["plus"]["stiffness"]["stretch"]), u_minus=num(rods["minus"]["intrinsic"]["u2"]),
                u_plus=num(rods["plus"]["intrinsic"]["u2"]), a=num(d["attachment"]["distance"]))


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "extensible-inextensible.yaml")[0]
    c = rod_constants(scene)
    prob = Problem(scene)
    uhat, K, res = [], [], None
    for g in G_SWEEP:
        res = prob.solve(p={"t": g}, guess=res)
        if not res.success:
            raise RuntimeError(f"g = {g}: {res.message}")
        uhat.append(res.summary["reference_curvature_uhat2"]["mean"])
        K.append(res.summary["stiffness_matrix"][0][0])
    K_ref, u_ref = law_5_34(G_SWEEP, **c)

    g_scene = scene.data["growth"]["time"]
    loaded = Problem(scene.with_overrides([f"boundary.end={{moment: {END_MOMENT!r}}}"]))
    res_m = loaded.solve()
    if not res_m.success:
        raise RuntimeError(f"end moment: {res_m.message}")
    u2 = loaded.samples(res_m, 101)["u2"]
    K_s, u_s = law_5_34(g_scene, **c)

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    a1.plot(G_SWEEP, u_ref, "k-", label="(5.34)")
    a1.plot(G_SWEEP, uhat, "o", mfc="none", label="birod_ocp")
    a1.set(xlabel="differential growth $g$", ylabel=r"reference curvature $\hat u_2$", title=r"$\hat u_2$ (5.34)")
    a2.plot(G_SWEEP, K_ref, "k-", label="(5.34)")
    a2.plot(G_SWEEP, K, "o", mfc="none", label=r"birod_ocp $\partial M_2/\partial u_2$")
    a2.set(xlabel="differential growth $g$", ylabel="bending stiffness $K$", title="$K$ (5.34)")
    for ax in (a1, a2):
        ax.legend()
    fig.suptitle("Extensible-inextensible birod (Sec. 5.2.3): minus rod inextensible")
    path = save_figure(fig, out_dir / "extensible_inextensible.png")
    out = dict(g=G_SWEEP, uhat2=np.array(uhat), uhat2_5_34=u_ref, K=np.array(K), K_5_34=K_ref,
               beta=res.summary["beta"], u2_loaded=u2, u2_loaded_expected=u_s + END_MOMENT / K_s)
    err = max(np.max(np.abs(out["uhat2"] / u_ref - 1)), np.max(np.abs(out["K"] / K_ref - 1)))
    print(f"wrote {path}; max relative deviation from (5.34): {err:.1e}; beta = {out['beta']:g}")
    return path, out


if __name__ == "__main__":
    main(*sys.argv[1:])
