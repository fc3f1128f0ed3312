"""Atlas of the open biring (paper Fig. 9B, Sec. 5.4.2): the reference curvature uhat2 over the
plus modulus Ep = E+/E- and the glue distance a, and the flat birings (uhat2 = 0) on it.

configs/atlas-open-biring.yaml: the inverted biring of configs/open-biring.yaml (R+ = 1,
R- = 0.9, sections of radius 0.05, E- = 1) with Ep scaling both plus stiffnesses and a an NLP
parameter; the sections (A, I) stay those of a = 0.1 while a varies. One NLP is re-solved at every
point (`birod_ocp.atlas.run_atlas`, chained warm starts along a). Each grid line at fixed a has
two sign changes of uhat2 in Ep; they bracket the flat birings, which are then located on the
same built NLP (Illinois regula falsi in log Ep, warm re-solves) and compared with the closed
form: uhat2 = 0 <=> ah- = g ah+ (E.6), n3+ + n3- = 0 gives ah- - 1 = k+ (g - 1)/(k+ + g k-), and
M2 = 0 gives a k- (ah- - 1) = K+ u+ + K- u-; with k = EA, K = EI, x = Ep:
    I u+ x^2 + (I (g u+ + u-) - a A (g - 1)) x + I g u- = 0
(the quadratic of tests/test_planar_examples.py, with a free and A, I fixed).
`curve()`: Fig. 9B itself, uhat2 against Ep at a = 0.1, as a one-key atlas with its zeros bisected.
Run: python examples/atlas_open_biring.py [OUT_DIR]   (writes atlas_open_biring.png, atlas_fig9b.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np

from birod_ocp import Problem, load_scenes
from birod_ocp.atlas import atlas
from birod_ocp.atlas.plot import plot_atlas
from birod_ocp.roots import bracketed_root
from birod_ocp.result import warm_guess

ROOT = Path(__file__).resolve().parents[1]
Q = "reference_curvature_uhat2.mean"
A_SEC, I_SEC = np.pi * 0.05**2, np.pi * 0.05**4 / 4   # the sections (radius 0.05), (5.44)
RP, RM = 1.0, 0.9


def flat_closed_form(a):
    g, up, um = RP / RM, 1 / RP, 1 / RM
    return np.sort(np.roots([I_SEC * up, I_SEC * (g * up + um) - a * A_SEC * (g - 1), I_SEC * g * um]).real)


def plot_map(res, spec, found, path):
    import matplotlib.pyplot as plt

    from birod_ocp.post.plots import save_figure

    E, A = np.array(spec.axes[0].values()), np.array(spec.axes[1].values())
    Z = np.array([[next(r[Q] for r in res.rows if r["Ep"] == e and r["attachment.distance"] == a) for a in A]
                  for e in E])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    m = ax.pcolormesh(E, A, Z.T, shading="nearest", cmap="RdBu_r", vmin=-np.abs(Z).max(), vmax=np.abs(Z).max())
    fig.colorbar(m, ax=ax, label=r"reference curvature $\hat u_2$")
    aa = np.linspace(A[0], A[-1], 101)
    curves = np.array([flat_closed_form(a) for a in aa])
    ax.plot(curves[:, 0], aa, "k--", lw=1, label="flat biring, closed form")
    ax.plot(curves[:, 1], aa, "k--", lw=1)
    for a, roots in zip(A, found):
        ax.plot(roots, [a] * len(roots), "ko", mfc="none", ms=6)
    ax.plot([], [], "ko", mfc="none", label="flat biring, located on the atlas' NLP")
    ax.set_xscale("log")
    ax.set_xlabel(r"$E^+/E^-$")
    ax.set_ylabel("glue distance a")
    ax.set_title(f"open biring atlas ({len(res.rows)} points, one NLP)")
    ax.legend(fontsize=8, loc="lower center")
    return save_figure(fig, path)


def main(out_dir=ROOT / "examples" / "out", n_E=20, n_a=5, workers=0):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "atlas-open-biring.yaml")[0]
    at = atlas(scene, grid=[f"Ep=0.001:1000:{n_E}:log", f"attachment.distance=0.05:0.15:{n_a}"],
               quantities=[Q], workers=workers, out=out_dir / "atlas_open_biring")
    res = at.run()
    plot_atlas(res.rows, at.spec, out_dir / "atlas_open_biring" / "atlas.png", scene=scene)  # as birod atlas
    prob = Problem(scene, parameters=list(at.plan.param_keys))    # the atlas' NLP, for the roots
    E = np.array(at.spec.axes[0].values())
    found, exact = [], []
    for a in at.spec.axes[1].values():
        line = sorted((r for r in res.rows if r["attachment.distance"] == a), key=lambda r: r["Ep"])
        u = np.array([r[Q] for r in line])
        state = {}

        def uhat2(logE):
            r = prob.solve(p={"Ep": float(np.exp(logE)), "attachment.distance": a}, guess=state.get("g"))
            assert r.success, r.message
            state["g"] = warm_guess(r.raw)
            return r.summary["reference_curvature_uhat2"]["mean"]

        roots = []
        for i in np.flatnonzero(np.sign(u[:-1]) != np.sign(u[1:])):
            state.clear()
            roots.append(float(np.exp(bracketed_root(uhat2, np.log(E[i]), np.log(E[i + 1]), xtol=1e-13))))
        found.append(roots)
        exact.append(list(flat_closed_form(a)))
    path = plot_map(res, at.spec, found, out_dir / "atlas_open_biring.png")
    for a, f, x in zip(at.spec.axes[1].values(), found, exact):
        print(f"a = {a:.4f}: flat at Ep = {', '.join(f'{v:.10g}' for v in f)}  (closed form "
              f"{', '.join(f'{v:.10g}' for v in x)})")
    print(f"wrote {path}; {res.stats['points']} points, {res.stats['nlps_built']} NLPs built, "
          f"{res.stats['failed']} failed")
    return path, res, found, exact


def curve(out_dir=ROOT / "examples" / "out", n_E=41, xtol=1e-11):
    """Fig. 9B itself as a one-key atlas: uhat2 against Ep at the scene's a = 0.1 (one chain on
    one NLP; `birod atlas` draws one key as curves), its zeros bracketed by the sign changes on
    the grid and bisected with the atlas' own job (atlas.refine: midpoints solved by
    Atlas.evaluate), against the closed-form quadratic. Writes atlas_fig9b/atlas.png and
    atlas_fig9b.png."""
    import matplotlib.pyplot as plt

    from birod_ocp.atlas.refine import bisect, crossings
    from birod_ocp.post.plots import save_figure

    out_dir = Path(out_dir)
    scene = load_scenes(ROOT / "configs" / "atlas-open-biring.yaml")[0]
    a = float(scene.data["attachment"]["distance"].value)
    at = atlas(scene, grid=[f"Ep=0.001:1000:{n_E}:log"], quantities=[Q], out=out_dir / "atlas_fig9b")
    res = at.run()
    plot_atlas(res.rows, at.spec, out_dir / "atlas_fig9b" / "atlas.png", scene=scene)

    def positive(rows):
        return None if not rows[0]["success"] else rows[0][Q] > 0

    brackets = bisect(at, crossings(res.rows, at.spec, "Ep", positive), "Ep", positive, xtol=xtol)
    zeros = sorted(b.mid for b in brackets)
    exact = list(flat_closed_form(a))
    E = res.column("Ep")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(E, res.column(Q), "o-", ms=3, label=f"atlas, {len(res.rows)} points (a = {a:g})")
    ax.axhline(0.0, color="k", lw=0.6)
    for x in exact:
        ax.axvline(x, color="0.5", ls="--", lw=0.8)
    ax.plot(zeros, [0.0] * len(zeros), "ko", mfc="none", ms=8, label="zeros bisected on the atlas")
    ax.set_xlabel(r"$E^+/E^-$")
    ax.set_ylabel(r"$\hat u_2$")
    ax.set_title("Fig. 9B: reference curvature of the open biring (dashed: closed form)")
    ax.legend(fontsize=8)
    path = save_figure(fig, out_dir / "atlas_fig9b.png")
    print(f"wrote {path}; flat birings at Ep = {', '.join(f'{z:.10g}' for z in zeros)} (closed form "
          f"{', '.join(f'{x:.10g}' for x in exact)}), {sum(len(b.evaluated) for b in brackets)} bisection solves")
    return path, res, zeros, exact


if __name__ == "__main__":
    main(*sys.argv[1:])
    curve(*sys.argv[1:])
