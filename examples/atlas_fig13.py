"""Paper Fig. 13 (Sec. 7.3) computed from the model as an atlas: the number of constant-theta
equilibria of the homogeneous 3D birod over (Uhat2, g), and the hill/M boundary located by
bisection on the same atlas, against the corrected (7.9) (errata E9).

configs/atlas-fig13.yaml: identical inextensible sub-rods, Gamma = 2/3, free glue, a = 1, free
ends, g and Uhat2 = g a u2 named symbols. The atlas runs with `branches: all`: at every point the
model enumerates its unloaded branches (models/homogeneous.py: every extremum of its reduced
potential V(theta) = -L(theta, 0) in (-pi, pi), each solved by collocation), a row per branch;
the birod is short enough that no k-oscillating branch exists, so the rows of a point are its
constant-theta equilibria (planar theta = 0 and the helices theta = +-theta*). Their number is
1 (hill: V has one maximum in (-pi, pi)) or 3 (two helices born at theta = 0).

The boundary: along every grid line of fixed g, the neighbouring points where the count goes
1 -> 3 bracket it (`atlas.refine.crossings`); it is then bisected with the atlas' own job
(`atlas.refine.bisect`, midpoints solved by `Atlas.evaluate`: the same worker task, NLP and rows)
to a bracket of XTOL. Reference, derived in docs/errata.md E9 from the sub-rods' energy: for
identical rods V = (EI/a^2)(1+g)/g [(g - Uhat2) cos theta - (A/4) cos 2 theta], A = (1 - Gamma)
(1 - g + g^2); helices at cos theta* = (g - Uhat2)/A, so the count is 3 iff |g - Uhat2| < A and
the hill/M boundary (7.9) is Uhat2 = g - (1 - Gamma)(1 - g + g^2). The other edge of the
3-region, Uhat2 = g + A, is where the helices reach theta = +-pi; the enumeration searches
|theta| <= pi - 1e-3, which moves that edge by A (1 - cos 1e-3) ~ 5e-7 A (printed, not claimed).
Run: python examples/atlas_fig13.py [OUT_DIR]   (writes atlas_fig13.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np

from birod_ocp import load_scenes
from birod_ocp.atlas import atlas
from birod_ocp.atlas.refine import bisect, crossings

ROOT = Path(__file__).resolve().parents[1]
GAMMA = 2 / 3
XTOL = 1e-8  # bisection bracket on Uhat2 (the count changes exactly where V''(0) = 0)


def parabola(g, Gamma=GAMMA):
    """(7.9): the hill/M boundary Uhat2(g)."""
    return g - (1 - Gamma) * (1 - g + g**2)


def count_closed_form(g, U2, Gamma=GAMMA):
    """Constant-theta equilibria in (-pi, pi) from E9's V: 3 if |g - Uhat2| < A, else 1."""
    return 3 if abs(g - U2) < (1 - Gamma) * (1 - g + g * g) else 1


def constant_theta(rows):
    return [r for r in rows if r.get("k") == 0]


def m_side(rows):
    """True where the point has the two helices (3 constant-theta equilibria), None if a branch
    failed to converge (bisection then stops and says so)."""
    const = constant_theta(rows)
    if not const or not all(r["success"] for r in const):
        return None
    return len(const) >= 3


def counts(rows, spec):
    """(g values, Uhat2 values, count array [g, Uhat2]) of the atlas' constant-theta rows."""
    gs, us = spec.axes[0].values(), spec.axes[1].values()
    C = np.zeros((len(gs), len(us)), int)
    for r in rows:
        if r.get("k") == 0 and r["success"]:
            C[gs.index(r["g"]), us.index(r["U2"])] += 1
    return np.array(gs), np.array(us), C


def main(out_dir=ROOT / "examples" / "out", grid=("g=0.33:4.9:9", "U2=-1.9:1.45:10"), xtol=XTOL):
    import matplotlib.pyplot as plt

    from birod_ocp.post.plots import save_figure

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "atlas-fig13.yaml")[0]
    at = atlas(scene, grid=list(grid), branches="all", quantities=["elastic_energy"], out=out_dir / "atlas_fig13")
    res = at.run()
    gs, us, C = counts(res.rows, at.spec)
    brackets = crossings(res.rows, at.spec, "U2", m_side)
    hill_m = [b for b in brackets if b.lo < b.hi]   # count 1 below, 3 above: the hill/M boundary
    far = [b for b in brackets if b.lo > b.hi]      # the helices reach +-pi (Uhat2 = g + A)
    bisect(at, brackets, "U2", m_side, xtol=xtol)
    boundary = np.array([[b.fixed["g"], b.mid] for b in sorted(hill_m, key=lambda b: b.fixed["g"])])

    fig, ax = plt.subplots(figsize=(7, 5.5))
    cmap = matplotlib.colors.ListedColormap(["#fff2a8", "#f4a582"])
    ax.pcolormesh(us, gs, (C == 3).astype(int), shading="nearest", cmap=cmap, vmin=-0.5, vmax=1.5, alpha=0.85)
    for i, g in enumerate(gs):
        for j, u in enumerate(us):
            ax.annotate(str(C[i, j]), (u, g), ha="center", va="center", fontsize=7, color="0.3")
    gg = np.linspace(0.05, 5.0, 300)
    ax.plot(parabola(gg), gg, "b-", lw=1.8, label=r"(7.9): $\hat{\mathcal{U}}_2 = g - (1-\Gamma)(1-g+g^2)$")
    ax.plot(gg + (1 - GAMMA) * (1 - gg + gg**2), gg, "k--", lw=1,
            label=r"$\hat{\mathcal{U}}_2 = g + A$ (helices at $\pm\pi$)")
    if boundary.size:
        ax.plot(boundary[:, 1], boundary[:, 0], "bo", ms=6, mfc="none", label="bisected on the atlas (count 1 | 3)")
    ax.set_xlim(us[0] - 0.2, us[-1] + 0.2)
    ax.set_ylim(0, gs[-1] + 0.2)
    ax.set_xlabel(r"$\hat{\mathcal{U}}_2 = g\,a\,\hat u_2$")
    ax.set_ylabel("$g$")
    ax.set_title(f"Fig. 13 as an atlas ({len(us)} x {len(gs)} points, branches: all): number of constant-"
                 r"$\theta$ equilibria" "\n(light: 1, hill-shaped V; dark: 3, planar + two helices)", fontsize=9)
    ax.legend(fontsize="small", loc="lower left")
    path = save_figure(fig, out_dir / "atlas_fig13.png", dpi=110)
    diffs = boundary[:, 1] - parabola(boundary[:, 0]) if boundary.size else np.array([])
    print(f"wrote {path}; {len(res.rows)} rows at {res.stats['points']} points, "
          f"{sum(len(b.evaluated) for b in brackets)} bisection solves")
    for (g, u), d in zip(boundary, diffs):
        print(f"g = {g:.4f}: hill/M boundary Uhat2 = {u:.10f}, (7.9) {parabola(g):.10f}, diff {d:.1e}")
    for b in far:
        g = b.fixed["g"]
        print(f"g = {g:.4f}: helices reach +-pi at Uhat2 = {b.mid:.8f}; g + A = "
              f"{g + (1 - GAMMA) * (1 - g + g * g):.8f} (the search's |theta| <= pi - 1e-3)")
    return {"path": path, "result": res, "spec": at.spec, "counts": (gs, us, C), "hill_m": hill_m, "far": far,
            "boundary": boundary, "diffs": diffs}


if __name__ == "__main__":
    main(*sys.argv[1:])
