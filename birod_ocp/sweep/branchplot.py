"""bifurcation.png of a deflated sweep (deflated.py): every branch, one colour each, solid where
stable (index 0) and dashed where unstable (styles.py, from each point's index); a branch's
birth is an open circle, its end (a failed continuation, a merge) a cross. Values decades apart
(the far-off states a deflated search finds beside a small S-curve) get a symmetric-log axis."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..post.plots import new_figure, save_figure
from ..post.units import default_sweep_quantity
from .records import flatten, quantity_value
from .styles import label_axes, stability_pieces, step_index

__all__ = ["plot_branches", "branch_quantity"]
SPAN = 1e3  # values more than this many times their median apart: a symmetric-log axis


def branch_quantity(steps: list, spec, scene=None) -> str:
    """The plotted summary key: the sweep's quantity, else the model's default, else the norm."""
    q = spec.quantity or (default_sweep_quantity(scene) if scene is not None else None) or "solution_norm"
    if q != "solution_norm" and steps and q not in flatten(steps[0].summary):
        q = "solution_norm"  # the model's default is not in this summary
    return q


def plot_branches(steps: list, events: list, spec, path: Path, scene=None) -> Path:
    q = branch_quantity(steps, spec, scene)
    fig = new_figure((6.4, 4.6), dpi=110)  # Agg, no pyplot
    ax = fig.subplots()
    ended = {e["branch"] for e in events if e["type"] in ("branch_ended", "branch_merged")}
    drawn = []
    for b in sorted({s.branch for s in steps}):
        pts = [s for s in steps if s.branch == b]
        lam = np.array([s.parameter for s in pts])
        val = np.array([quantity_value(s.summary, q, s.solution_norm) for s in pts])
        color = None
        for x, y, stable in stability_pieces(lam, val, [step_index(s) for s in pts]):
            line, = ax.plot(x, y, "-" if stable is not False else "--", lw=1.2, color=color,
                            label=None if color else f"branch {b}")
            color = line.get_color()
        ax.plot(lam, val, ".", ms=3, color=color)
        drawn.append(val)
        if lam[0] != spec.start:
            ax.plot(lam[:1], val[:1], "o", ms=6, mfc="none", color=color)
        if b in ended:
            ax.plot(lam[-1:], val[-1:], "x", ms=6, color=color)
    label_axes(ax, spec, q, scene, f"deflated sweep over {spec.over}")
    mag = np.abs(np.concatenate(drawn)) if drawn else np.array([])
    mag = mag[np.isfinite(mag) & (mag > 0)]
    if mag.size and mag.max() > SPAN * np.median(mag):  # branches decades apart (a deflated search finds
        ax.set_yscale("symlog", linthresh=float(np.quantile(mag, 0.1)))  # far-off states): each one readable
    ax.grid(alpha=0.3)
    ax.plot([], [], "-", color="0.3", label="stable (index 0)")
    ax.plot([], [], "--", color="0.3", label="unstable (index > 0)")
    ax.plot([], [], "o", mfc="none", color="0.3", label="born")
    ax.plot([], [], "x", color="0.3", label="ended")
    ax.legend(fontsize=7, ncol=2)
    save_figure(fig, path, dpi=110)  # tight_layout there
    return path
