"""Snap-through of a shallow clamped-clamped birod arch: pseudo-arclength continuation passes the
folds that stop natural continuation (configs/sweep-snap-arch.yaml documents the arch).

The arch is the reference state of a bilayer whose plus rod grew 0.5 % (uhat2 = -0.48); both
ends are clamped at their reference positions and angles. A uniform dead load t, tilted 0.1 rad
from the chord normal, pushes it towards its chord. The load-deflection curve is an S: the limit
load (upper fold), the unstable branch back down to the lower fold, then the snapped, inverted
arch. The sweep detects each fold as a sign change of d t/ds and locates it by bisection on the
arclength step; natural continuation of the same scene fails at the upper fold (see
tests/test_sweep.py).
Run: python examples/sweep_snap_arch.py [OUT_DIR]   (writes sweep_snap_arch.png and OUT_DIR/sweep-snap-arch/)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from birod_ocp import load_scenes
from birod_ocp.sweep import run_sweep
from birod_ocp.post.plots import save_figure

ROOT = Path(__file__).resolve().parents[1]


def rise(samples) -> float:
    """Height of the mid-point above the chord of the clamped ends (positive: arch up)."""
    x, y = samples["x"], samples["y"]
    psi = np.arctan2(y[-1] - y[0], x[-1] - x[0])
    i = x.size // 2
    return float(-(x[i] - x[0]) * np.sin(psi) + (y[i] - y[0]) * np.cos(psi))


def main(out_dir=ROOT / "examples" / "out", overrides=()):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(ROOT / "configs" / "sweep-snap-arch.yaml", overrides=list(overrides))[0]
    res = run_sweep(scene, checkpoint=out_dir / "sweep-snap-arch")
    if not res.success:
        raise RuntimeError(f"sweep failed: {res.message}")
    load = res.column("parameter")
    with np.load(out_dir / "sweep-snap-arch" / "steps.npz") as z:
        shapes = [{k: z[f"{s.index}/{k}"] for k in ("x", "y")} for s in res.steps]
    h = np.array([rise(s) for s in shapes])
    folds = [e for e in res.events if e["type"] == "fold"]

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    a1.plot(h, load, ".-", ms=3)
    for e in folds:
        a1.axhline(e["parameter"], color="tab:red", ls=":", lw=1)
        a1.annotate(f"fold t = {e['parameter']:.5f}", (h.min(), e["parameter"]), fontsize=8, color="tab:red",
                    va="bottom")
    a1.set_xlabel("mid-span rise above the chord")
    a1.set_ylabel("load t (per unit reference length)")
    a1.set_title("load vs rise: both folds passed by arclength")
    first = int(np.argmax(load[: int(np.argmax(np.diff(load) < 0)) + 1])) if np.any(np.diff(load) < 0) else 0
    for k, label in ((0, "t = 0 (reference arch)"), (first, f"near the limit load t = {load[first]:.3f}"),
                     (len(shapes) - 1, f"snapped, t = {load[-1]:g}")):
        a2.plot(shapes[k]["x"], shapes[k]["y"], label=label)
    a2.set_aspect("equal")
    a2.legend(fontsize=8)
    a2.set_title("shapes (clamped at both ends)")
    path = save_figure(fig, out_dir / "sweep_snap_arch.png", dpi=110)
    print(f"wrote {path}; folds at t = " + ", ".join(f"{e['parameter']:.6f}" for e in folds))
    return path, folds, res, h


if __name__ == "__main__":
    main(*sys.argv[1:])
