"""Animation of a sweep: the shape at every accepted step of one branch as a GIF (matplotlib's
PillowWriter; Pillow is a matplotlib dependency), both sub-rods, the parameter value in the title.

    animate_sweep(out_dir, scene, steps, path=out_dir/'sweep.gif', branch=0, fps=8)

Reads the samples from out_dir/steps.npz (what the sweep wrote), so it also works on a finished
sweep. The axes are fixed over the whole animation (the union of every frame's extent), so the
motion is what changes.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["animate_sweep", "animated"]


def animated(scene) -> bool:
    """Does the scene's model have a shape to animate (a sweep frame figure, ModelSpec.frame)?"""
    from ..models import registry

    return registry.spec(scene.model).frame is not None


def _three_d(scene) -> bool:
    from ..models import registry

    return len(registry.spec(scene.model).centrelines.get("minus", ())) == 3


def _load(out_dir: Path) -> dict:
    with np.load(out_dir / "steps.npz") as z:
        data = {}
        for key in z.files:
            i, name = key.split("/", 1)
            data.setdefault(int(i), {})[name] = np.array(z[key])
    return data


def animate_sweep(out_dir, scene, steps: list, path=None, branch: int = 0, fps: int = 8,
                  label: str | None = None) -> Path | None:
    """Write the GIF; None if the model has no shape to draw or the branch has no step."""
    if not animated(scene):
        return None
    from matplotlib.animation import FuncAnimation, PillowWriter

    from .plots import draw_shape, draw_shape3d, plt

    out_dir = Path(out_dir)
    path = Path(path) if path is not None else out_dir / "sweep.gif"
    data = _load(out_dir)
    pts = [s for s in steps if s.branch == branch and s.index in data]
    if not pts:
        return None
    unit = scene.data["units"]["length"]
    label = label or "parameter"
    three_d = _three_d(scene)
    coords = "xyz" if three_d else "xy"
    allp = np.array([np.concatenate([data[s.index][f"{c}_{r}"] for s in pts for r in ("minus", "plus")])
                     for c in coords])
    lo, hi = allp.min(axis=1), allp.max(axis=1)
    pad = 0.05 * max(float(np.max(hi - lo)), 1e-12)
    if three_d:
        fig = plt.figure(figsize=(5.5, 5.5))
        ax = fig.add_subplot(projection="3d")
    else:
        fig, ax = plt.subplots(figsize=(6, 4.5))

    def frame(j):
        st = pts[j]
        ax.clear()
        if three_d:
            draw_shape3d(ax, data[st.index], unit)
            mid, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + pad
            ax.set_xlim(mid[0] - half, mid[0] + half)
            ax.set_ylim(mid[1] - half, mid[1] + half)
            ax.set_zlim(mid[2] - half, mid[2] + half)
        else:
            draw_shape(ax, data[st.index], unit)
            ax.set_xlim(lo[0] - pad, hi[0] + pad)
            ax.set_ylim(lo[1] - pad, hi[1] + pad)
            ax.legend(fontsize="small", loc="upper left")
        ax.set_title(f"{scene.name}: {label} = {st.parameter:.6g} (step {st.index})", fontsize=9)
        return []

    anim = FuncAnimation(fig, frame, frames=len(pts), blit=False)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    anim.save(tmp, writer=PillowWriter(fps=fps), dpi=80)
    plt.close(fig)
    tmp.replace(path)
    return path
