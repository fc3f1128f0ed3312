"""Paper Fig. 12 (Sec. 7.3): the potential V(theta) of (7.1) for identical inextensible sub-rods
with free glue, Gamma = 2/3, several g: (a) Uhat2 = 0, phi = 0; (b) Uhat2 = 1/2, phi = 0;
(c) Uhat2 = 0, phi = pi/24.

V is the model's (`birod_ocp.models.homogeneous.potential`: minus the sub-rods' energy per unit s0
at theta' = 0, U eliminated), not the printed formula; it is drawn in the units of (7.6),
V_model a^2 g / ((1 + g) EI), with (7.6) on top as dots. The paper's parameters are realised as in
examples/fig12_18_common.py: Uhat2 = g a u2 and Uhat3 = g Gamma a u3 (errata E9); the phase
phi = arctan(Uhat3/(g - Uhat2)) of (7.7) comes from the sub-rods' intrinsic twist u3, and the same
V comes from twisted polar angles phi+-(s0) with dphi+-/dS+- = u3 (the reference twist of
(6.45)), checked here at several points along the rod. phi > 0 moves the hill's maximum to
theta < 0 (right-handed helices, Sec. 7.3).
Run: python examples/fig12_potential.py [OUT_DIR]   (writes fig12_potential.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import casadi as ca
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fig12_18_common import GAMMA, overrides, v76, v_paper  # noqa: E402

from birod_ocp import load_scenes  # noqa: E402
from birod_ocp.models.homogeneous import classify_potential, energy_per_s0  # noqa: E402
from birod_ocp.models.spatial import SpatialModel  # noqa: E402
from birod_ocp.post.plots import save_figure  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
GS = (0.75, 1.0, 2.0, 3.0, 4.0, 5.0)
PANELS = {"a": (0.0, 0.0), "b": (0.5, 0.0), "c": (0.0, np.pi / 24)}  # (Uhat2, phi)


def potential_at(model, thetas, sigma):
    """V(theta) from the model's energy density at one point sigma of the rod, shifted to min 0.
    `potential` rejects scenes whose energy depends on s0 symbolically, as twisted polar angles
    make it even when (b = 1) the energy does not; evaluating at several sigma shows it does not."""
    b = model.B
    names = {n: v for n, v in b.x + b.z}
    e = ca.substitute(energy_per_s0(model), b.s, sigma)  # the model's energy functional's integrand
    th, om, q1 = names["theta"], names["omega"], names["q1"]
    q1_star = -ca.substitute(ca.jacobian(e, q1), q1, 0) / ca.substitute(ca.hessian(e, q1)[0], q1, 0)
    L = ca.substitute(ca.substitute(e, q1, q1_star), om, 0)
    others = [v for n, v in b.x + b.z if n not in ("theta", "omega", "q1")]
    L = ca.substitute(L, ca.vertcat(*others), ca.DM.zeros(len(others)))
    V = -np.array(ca.Function("L", [th], [L]).map(len(thetas))(np.asarray(thetas, float))).ravel()
    return V - V.min()


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base = load_scenes(ROOT / "configs" / "fig12-13-potential.yaml")[0]
    th = np.linspace(-np.pi, np.pi, 721)
    plot = np.abs(th) <= np.pi / 2 + 1e-12
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    out = {"g": GS, "theta": th, "panels": {}}
    for ax, (name, (U2, phi)) in zip(axes, PANELS.items()):
        rows = []
        for g in GS:
            U3 = (g - U2) * np.tan(phi)
            model = SpatialModel(base.with_overrides(overrides(g=g, U2=U2, U3=U3)))
            V = v_paper(model, th, g)
            ref = v76(th, g, U2, U3)
            ref = ref - ref.min()
            cls = classify_potential(model)
            central = [e for e in cls["extrema"] if abs(e["theta"]) < np.pi / 2]
            rows.append({"g": g, "U3": U3, "max_abs_err": float(np.abs(V - ref).max()), "shape": cls["shape"],
                         "extrema": central, "V": V})
            line, = ax.plot(th[plot], V[plot], label=f"g = {g:g} ({cls['shape']})")
            ax.plot(th[plot][::15], ref[plot][::15], "o", ms=3, color=line.get_color())
        ax.set_xlabel(r"$\theta$")
        ax.set_ylabel(r"$V$ (units of (7.6), min 0)")
        ax.set_title(rf"({name}) $\hat{{\mathcal{{U}}}}_2$ = {U2:g}, $\phi$ = " + ("0" if phi == 0 else r"$\pi/24$"))
        ax.legend(fontsize="small")
        out["panels"][name] = {"U2": U2, "phi": phi, "rows": rows}
    fig.suptitle(r"Fig. 12: V($\theta$) from the sub-rods' energy (lines) and (7.6) (dots), $\Gamma$ = 2/3")
    path = save_figure(fig, out_dir / "fig12_potential.png", dpi=110)
    # panel (c) with the twist carried by the polar angles instead of u3: phi+- = w s0 with
    # dphi-/dS- = w and dphi+/dS+ = w/g (S+ = g s0), the same as u3-+ = w
    w = float(np.tan(PANELS["c"][1]) / GAMMA)  # a = 1: u3 = Uhat3/(g Gamma) = tan(phi)/Gamma
    polar = []
    for g in (1.0, 2.0):
        ref = SpatialModel(base.with_overrides(overrides(g=g, U3=g * np.tan(PANELS["c"][1]))))
        tw = SpatialModel(base.with_overrides(overrides(g=g) + [f"attachment.polar_angle.minus={w!r}*s0",
                                                                  f"attachment.polar_angle.plus={w * g!r}*s0"]))
        Vr = potential_at(ref, th, 0.5)
        polar.append(max(float(np.abs(potential_at(tw, th, s) - Vr).max()) for s in (0.0, 0.3, 0.77, 1.0)))
    out["polar_angle_max_abs_diff"] = max(polar)
    print(f"wrote {path}")
    for name, p in out["panels"].items():
        print(f"({name}) max |V_model - V_(7.6)| = {max(r['max_abs_err'] for r in p['rows']):.2e}; shapes "
              + ", ".join(f"g={r['g']:g}: {r['shape']}" for r in p["rows"]))
    print(f"twisted polar angles vs intrinsic twist: max |dV| = {out['polar_angle_max_abs_diff']:.2e}")
    out["path"] = path
    return out


if __name__ == "__main__":
    main(*sys.argv[1:])
