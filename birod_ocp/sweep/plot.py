"""bifurcation.png: the chosen summary quantity against the sweep parameter, one line per
branch (solid where stable, dashed where unstable, from the index of every step: styles.py),
folds and branch points marked."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..post.plots import new_figure, save_figure
from ..post.units import axis_label, default_sweep_quantity, parameter_unit, quantity_unit
from .records import flatten, quantity_value
from .styles import stability_pieces, step_index

__all__ = ["plot_bifurcation"]
MARKERS = {"fold": ("x", "tab:red", "fold"), "branch_point": ("o", "k", "branch point")}


def plot_bifurcation(steps: list, events: list, spec, path: Path, scene=None) -> Path:
    """scene (optional): the default quantity of its model (ModelSpec.sweep_quantity,
    when spec.quantity is unset), units on both axes and its name in the title."""
    q = spec.quantity or (default_sweep_quantity(scene) if scene is not None else None) or "solution_norm"
    if scene is not None and q != "solution_norm" and steps and q not in flatten(steps[0].summary):
        q = "solution_norm"  # the model's default is not in this summary
    fig = new_figure((6.4, 4.4), dpi=110)  # Agg, no pyplot
    ax = fig.subplots()
    styled = False
    for b in sorted({s.branch for s in steps}):
        pts = [s for s in steps if s.branch == b]
        lam = np.array([s.parameter for s in pts])
        val = np.array([quantity_value(s.summary, q, s.solution_norm) for s in pts])
        idx = [step_index(s) for s in pts]
        if all(i is None for i in idx):
            ax.plot(lam, val, ".-", ms=3, lw=1, label=f"branch {b}")
        else:  # solid: stable (index 0), dashed: unstable (styles.py)
            pos = {s.index: i for i, s in enumerate(pts)}
            cuts = {pos[e["step"]] - 1: (e["parameter"], quantity_value(e["summary"], q, np.nan))
                    for e in events if e.get("branch") == b and "summary" in e and pos.get(e.get("step"), 0) > 0
                    and e["type"] in MARKERS}
            color = None
            for x, y, stable in stability_pieces(lam, val, idx, cuts):
                line, = ax.plot(x, y, "-" if stable is not False else "--", lw=1.2, color=color,
                                label=None if color else f"branch {b}")
                color = line.get_color()
            ax.plot(lam, val, ".", ms=3, color=color)
            styled = True
        mil = np.array([s.milestone for s in pts])
        if mil.any():
            ax.plot(lam[mil], val[mil], "s", ms=3, mfc="none", color="0.4")
    shown = set()
    for ev in events:
        if ev["type"] not in MARKERS or "summary" not in ev:
            continue
        marker, color, label = MARKERS[ev["type"]]
        at = [s for s in steps if s.index == ev.get("step")]
        norm = at[0].solution_norm if at else np.nan
        v = quantity_value(ev["summary"], q, norm)
        ax.plot([ev["parameter"]], [v], marker, color=color, ms=9, mfc="none", mew=2,
                label=None if label in shown else label)
        shown.add(label)
    if scene is not None:
        u = scene.data["units"]
        ax.set_xlabel(axis_label(spec.over, parameter_unit(spec.over, scene)))
        ax.set_ylabel(axis_label(q, "- (RMS of the scaled unknowns)" if q == "solution_norm"
                                 else quantity_unit(q, u["length"], u["force"])))
        ax.set_title(f"{scene.name}: sweep over {spec.over} ({spec.method})")
    else:
        ax.set_xlabel(spec.over)
        ax.set_ylabel(q)
        ax.set_title(f"sweep over {spec.over} ({spec.method})")
    ax.grid(alpha=0.3)
    if styled:
        ax.plot([], [], "-", color="0.3", label="stable (index 0)")
        ax.plot([], [], "--", color="0.3", label="unstable (index > 0)")
    ax.legend(fontsize=8)
    save_figure(fig, path, dpi=110)  # tight_layout there
    return path
