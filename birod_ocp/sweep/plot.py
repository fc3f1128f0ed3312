"""bifurcation.png: the chosen summary quantity against the sweep parameter, one line per
branch (solid where stable, dashed where unstable, from the index of every step: styles.py),
a dot per computed step, folds and branch points marked, every mark named in the legend; a zoom
inset where event markers crowd (inset.py). The steps that landed on requested values
(milestones) are not marked: at every step of a natural sweep their squares hid the dashed
branches (sweep.csv has a milestone column)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..post.plots import new_figure, save_figure
from ..post.units import default_sweep_quantity
from .records import flatten, quantity_value
from .inset import zoom_inset
from .styles import label_axes, stability_pieces, step_index

__all__ = ["plot_bifurcation"]
MARKERS = {"fold": ("x", "tab:red", "fold"), "branch_point": ("o", "k", "branch point")}


def _draw(ax, steps, events, q, legend: bool):
    """The branches and event markers of the diagram on ax (the main axes, legend labels on, or
    the zoom inset); (styled: some branch has stability indices, the markers' (x, y), every
    step's (x, y))."""
    styled, markers, points = False, [], []
    label = (lambda text: text) if legend else (lambda text: None)
    for b in sorted({s.branch for s in steps}):
        pts = [s for s in steps if s.branch == b]
        lam = np.array([s.parameter for s in pts])
        val = np.array([quantity_value(s.summary, q, s.solution_norm) for s in pts])
        points += list(zip(lam, val))
        idx = [step_index(s) for s in pts]
        if all(i is None for i in idx):
            ax.plot(lam, val, ".-", ms=3, lw=1, label=label(f"branch {b}"))
            continue
        # solid: stable (index 0), dashed: unstable (styles.py)
        pos = {s.index: i for i, s in enumerate(pts)}
        cuts = {pos[e["step"]] - 1: (e["parameter"], quantity_value(e["summary"], q, np.nan))
                for e in events if e.get("branch") == b and "summary" in e and pos.get(e.get("step"), 0) > 0
                and e["type"] in MARKERS}
        color = None
        for x, y, stable in stability_pieces(lam, val, idx, cuts):
            line, = ax.plot(x, y, "-" if stable is not False else "--", lw=1.2, color=color,
                            label=None if color else label(f"branch {b}"))
            color = line.get_color()
        ax.plot(lam, val, ".", ms=3, color=color)
        styled = True
    shown = set()
    for ev in events:
        if ev["type"] not in MARKERS or "summary" not in ev:
            continue
        marker, color, name = MARKERS[ev["type"]]
        at = [s for s in steps if s.index == ev.get("step")]
        v = quantity_value(ev["summary"], q, at[0].solution_norm if at else np.nan)
        ax.plot([ev["parameter"]], [v], marker, color=color, ms=9, mfc="none", mew=2,
                label=None if name in shown else label(name))
        markers.append((ev["parameter"], v))
        shown.add(name)
    return styled, markers, points


def plot_bifurcation(steps: list, events: list, spec, path: Path, scene=None) -> Path:
    """scene (optional): the default quantity of its model (ModelSpec.sweep_quantity,
    when spec.quantity is unset), units on both axes and its name in the title."""
    q = spec.quantity or (default_sweep_quantity(scene) if scene is not None else None) or "solution_norm"
    if scene is not None and q != "solution_norm" and steps and q not in flatten(steps[0].summary):
        q = "solution_norm"  # the model's default is not in this summary
    fig = new_figure((8.2, 4.4), dpi=110)  # Agg, no pyplot; the legend right of the axes
    ax = fig.subplots()
    styled, markers, points = _draw(ax, steps, events, q, legend=True)
    label_axes(ax, spec, q, scene, f"sweep over {spec.over} ({spec.method})")
    ax.grid(alpha=0.3)
    ax.plot([], [], ".", ms=3, color="0.3", label="computed steps")
    if styled:
        ax.plot([], [], "-", color="0.3", label="stable (index 0)")
        ax.plot([], [], "--", color="0.3", label="unstable (index > 0)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # never over a branch or the inset
    zoom_inset(ax, markers, points, lambda a: _draw(a, steps, events, q, legend=False))
    save_figure(fig, path, dpi=110)  # tight_layout there
    return path
