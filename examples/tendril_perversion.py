"""Tendril perversion in a growing birod held at both ends (issue 14; configs/tendril-perversion.yaml).

Two identical sub-rods, the plus one growing (g = 1 + t), clamped at both ends with no end rotation
at their initial distance. The growth-time sweep follows the straight birod to its first branch
point and switches to both new branches: mirror images, each two helical segments of opposite
handedness joined by a perversion at mid-length (theta, and the torsion of the centreline, odd
about S = L/2). Branch 1 is then grown on by natural continuation (warm-started solves of the one
NLP, t its parameter) to t_end; finally the end clamp is released (boundary.end = free) and the
same birod, solved from a uniform-theta guess, is a single helix. Figures: theta and the minus
rod's torsion along S, and 3D views of both sub-rods (perversion, released helix).
Run: python examples/tendril_perversion.py [OUT_DIR]   (writes tendril_perversion.png)
"""
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy

from birod_ocp import Problem, load_scenes  # noqa: E402
from birod_ocp.post.plots import draw_shape3d, save_figure  # noqa: E402
from birod_ocp.sweep import run_sweep  # noqa: E402

T_END, DT = 1.2, 0.05  # grow branch 1 on to g = 2.2 (the free birod is helical for g > 1.77)


def torsion_zeros(s, tor):
    """Sign changes of the torsion (linear interpolation between samples; exact zeros count once)."""
    sg = np.sign(tor)
    nz = np.flatnonzero(sg)
    out = []
    for i, j in zip(nz[:-1], nz[1:]):
        if sg[i] != sg[j]:
            out.append(s[i] - tor[i] * (s[j] - s[i]) / (tor[j] - tor[i]))
    return np.array(out)


def main(out_dir=ROOT / "examples" / "out", overrides=(), t_end=T_END, dt=DT):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "tendril-perversion.yaml", overrides=list(overrides))[0]
    t0 = time.perf_counter()
    sw = run_sweep(scene, checkpoint=out_dir / "tendril-perversion")
    if not sw.success:
        raise RuntimeError(f"sweep failed: {sw.message}")
    bps = [e["parameter"] for e in sw.events if e["type"] == "branch_point"]
    ends = {b: [s for s in sw.steps if s.branch == b][-1] for b in (1, 2)}
    prob = Problem(scene)
    n = prob.bvp.nx  # noqa: F841 (NLP size reported below)
    res, t, iters = ends[1].result, ends[1].parameter, []
    while t < t_end - 1e-12:  # natural continuation of branch 1 in the growth time
        t = min(t + dt, t_end)
        res = prob.solve(p={"t": t}, guess=res)
        if not res.success:
            raise RuntimeError(f"branch 1 failed at t = {t}: {res.message}")
        iters.append(res.iterations)
    clamped = prob.samples(res, 161)
    # the end clamp released: the same birod at t_end from a uniform-theta guess (the perversion's
    # first helix) -> a single helix
    free_scene = load_scenes(ROOT / "configs" / "tendril-perversion.yaml",
                             overrides=list(overrides) + ["boundary.end=free", f"growth.time={t_end}"])[0]
    fprob = Problem(free_scene)
    th_helix = float(np.median(clamped["theta"][:40]))
    fres = fprob.solve(guess=fprob.model.guess().with_state(fprob.bvp.x_names.index("theta"), th_helix))
    if not fres.success:
        raise RuntimeError(f"released birod failed: {fres.message}")
    free = fprob.samples(fres, 161)
    wall = time.perf_counter() - t0

    fig = plt.figure(figsize=(13, 4.4))
    a1 = fig.add_subplot(1, 3, 1)
    S = clamped["s0"]
    a1.plot(S, clamped["theta"], label=r"$\theta$ clamped (perversion)")
    a1.plot(S, clamped["torsion_minus"] / np.abs(clamped["torsion_minus"]).max(), label="torsion (normalised)")
    a1.plot(free["s0"], free["theta"], "--", label=r"$\theta$ released (helix)")
    a1.axhline(0, color="0.6", lw=0.6)
    a1.axvline(0.5 * S[-1], color="0.6", lw=0.6, ls=":")
    a1.set_xlabel("$s_0$")
    a1.set_title(f"g = {1 + t_end:g}; branch point at t = {bps[0]:.5f}", fontsize=9)
    a1.legend(fontsize=7)
    for j, (d, title) in enumerate(((clamped, "clamped at both ends: perversion"),
                                    (free, "end released: one helix")), start=2):
        ax = fig.add_subplot(1, 3, j, projection="3d")
        draw_shape3d(ax, d, scene.data["units"]["length"])
        ax.set_title(title, fontsize=9)
    path = save_figure(fig, out_dir / "tendril_perversion.png", dpi=110)
    info = {"branch_points": bps, "branch_ends": {b: s.parameter for b, s in ends.items()},
            "continuation_iterations": iters, "nlp": dict(prob.solver.size), "free_iterations": fres.iterations,
            "wall_s": wall, "sweep_steps": len(sw.steps)}
    print(f"wrote {path}; branch point t = {bps[0]:.6f}; torsion zeros (clamped) at "
          f"{torsion_zeros(S, clamped['torsion_minus'])}; released: {fres.summary.get('helix_minus', {})}")
    return path, {"clamped": clamped, "free": free, "sweep": sw, "branch2": ends[2], "problem": prob,
                  "result": res, "free_result": fres, **info}


if __name__ == "__main__":
    main(*sys.argv[1:])
