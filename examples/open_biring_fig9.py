"""Open biring, paper Fig. 9B/C (Sec. 5.4.2): reference curvature uhat2 against E+.

The inverted biring R- = R+ - a (R+ = 1, R- = 0.9, a = 0.1, E- = 1, circular sections of radius
a/2, (5.44)) of configs/open-biring.yaml. Sign convention: d1 points from the minus to the plus
rod, so on a counter-clockwise arc (uhat2 > 0) the minus rod is outside, as in Sec. 5.4.1; both
sub-rods curve the same way (u2-+ = +1/R-+) and the outside one is the shorter (g = R+/R- > 1).
Stiffnesses are not NLP parameters: each E+ is a rebuilt Problem (0.1 s) with the plus rod's
stretch and bend overridden. uhat2 is a constant of the uniform reference state (E.6), exact on
any mesh, so the sweep and the bisections use a 4-interval mesh; the shapes use the scene's.
Fig. 9B: uhat2 goes from uhat2- (E+ -> 0) to uhat2+ (E+ -> oo), through zero twice, negative in
between (the birod bends against both sub-rods). The two flat birings (uhat2 = 0) are found by
bisection in log E+ on the model. Fig. 9C: the reference shapes at four points I-IV.
Run: python examples/open_biring_fig9.py [OUT_DIR]  (writes open_biring_fig9b.png, open_biring_fig9c.png)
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
A_DIST = 0.1                       # a; section radius a/2
E_SWEEP = np.logspace(-3, 3, 25)
SHAPES = {"I": 1e-3, "II": 2e-2, "III": 1.0, "IV": 1e3}  # E+ -> 0, before the first flat point, negative, large
FLAT_RTOL = 1e-8                   # bisection stops when the bracket is this narrow (relative, in E+)


def stiffnesses(E, radius=A_DIST / 2):
    """(5.44): stretch k = E pi r^2 and bend K = E pi r^4 / 4 of a circular section of radius r."""
    return E * np.pi * radius**2, E * np.pi * radius**4 / 4


def with_plus_modulus(scene, E_plus, extra=()):
    k, K = stiffnesses(E_plus)
    return scene.with_overrides([f"rods.plus.stiffness.stretch={float(k)!r}",
                                f"rods.plus.stiffness.bend={float(K)!r}", *extra])


def solve(scene, E_plus, extra=()):
    prob = Problem(with_plus_modulus(scene, E_plus, extra))
    res = prob.solve()
    if not res.success:
        raise RuntimeError(f"E+ = {E_plus:g}: {res.message}")
    return prob, res


def uhat2(scene, E_plus):
    """Reference curvature of the birod with plus modulus E_plus (4-interval mesh: exact, see above)."""
    return solve(scene, E_plus, ["solve.intervals=4"])[1].summary["reference_curvature_uhat2"]["mean"]


def bisect_log(f, lo, hi, rtol=FLAT_RTOL):
    """A root of f in [lo, hi] (f(lo) f(hi) < 0) by bisection in log E+."""
    flo = f(lo)
    while hi / lo - 1 > rtol:
        mid = np.sqrt(lo * hi)
        fm = f(mid)
        if np.sign(fm) == np.sign(flo):
            lo, flo = mid, fm
        else:
            hi = mid
    return np.sqrt(lo * hi)


def plot_curve(out_dir, E, u, flat, marks, scene):
    u_minus = scene.data["rods"]["minus"]["intrinsic"]["u2"].value
    u_plus = scene.data["rods"]["plus"]["intrinsic"]["u2"].value
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(E, u, "k.-", label="birod_ocp")
    ax.axhline(u_minus, color="b", ls="--", lw=0.8, label=r"$\hat u_2^- = 1/R^-$")
    ax.axhline(u_plus, color="r", ls="-.", lw=0.8, label=r"$\hat u_2^+ = 1/R^+$")
    ax.axhline(0.0, color="gray", lw=0.5)
    ax.plot(flat, [0, 0], "gs", mfc="none", label="flat biring (bisection)")
    for name, (Ep, up) in marks.items():
        ax.annotate(name, (Ep, up), textcoords="offset points", xytext=(4, 6))
        ax.plot(Ep, up, "ko", mfc="none")
    ax.set_xlabel(r"Young's modulus of the plus rod $E^+$ ($E^- = 1$)")
    ax.set_ylabel(rf"reference curvature $\hat u_2$ [1/{scene.data['units']['length']}]")
    ax.set_title(r"Fig. 9B: open biring, $R^+ = 1$, $R^- = 0.9$, $a = 0.1$")
    ax.legend(fontsize="small")
    path = save_figure(fig, out_dir / "open_biring_fig9b.png")
    return path


def plot_shapes(out_dir, shapes, Lu):
    fig, axes = plt.subplots(2, 2, figsize=(9, 8))
    for ax, (name, (Ep, up, data)) in zip(axes.ravel(), shapes.items()):
        draw_shape(ax, data, Lu, legend=name == "I")
        ax.set_title(rf"{name}: $E^+$ = {Ep:g}, $\hat u_2$ = {up:.3f}")
    fig.suptitle("Fig. 9C: reference open birings (clamped at the dot)")
    path = save_figure(fig, out_dir / "open_biring_fig9c.png")
    return path


def main(out_dir=ROOT / "examples" / "out"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "open-biring.yaml")[0]
    u = np.array([uhat2(scene, E) for E in E_SWEEP])
    brackets = np.flatnonzero(np.sign(u[:-1]) != np.sign(u[1:]))
    flat = [bisect_log(lambda E: uhat2(scene, E), E_SWEEP[i], E_SWEEP[i + 1]) for i in brackets]
    shapes = {}
    for name, Ep in SHAPES.items():
        prob, res = solve(scene, Ep)
        shapes[name] = (Ep, res.summary["reference_curvature_uhat2"]["mean"], prob.samples(res, 201))
    paths = [plot_curve(out_dir, E_SWEEP, u, flat, {n: s[:2] for n, s in shapes.items()}, scene),
             plot_shapes(out_dir, shapes, scene.data["units"]["length"])]
    print(f"wrote {', '.join(map(str, paths))}; uhat2 = 0 (flat biring) at E+ = "
          f"{', '.join(f'{E:.8g}' for E in flat)}")
    return paths, E_SWEEP, u, flat


if __name__ == "__main__":
    main(*sys.argv[1:])
