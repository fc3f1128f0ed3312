"""eigenmodes.png: the lowest eigenmodes of the second variation (birod_ocp.stability) of an
unstable or marginal equilibrium, as the variations of the configuration states along the rod.

Written by write_outputs(eigenmodes=True) (`birod solve`; branch tables do not ask) only when the
result's stability block says index > 0 or marginal (a stable result has no mode worth drawing,
and the modes cost one extra Lanczos run with Ritz vectors, ~10x the eigenvalues alone: index.py).
Each panel is one state of the configuration (planar x, y, theta; spatial r-, the quaternion,
theta; ...) against sigma = S/L, one line per mode, labelled with its eigenvalue; the mode's sign
is arbitrary and its scale is the scaled unknowns' (normalised to max |mode| = 1 over the states).
A state the modes leave unchanged (round-off, ~1e-20) is drawn flat at 0 +- 0.1 of that scale
(post/plots.physical_ylim), not stretched over its axis.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from .plots import new_figure, physical_ylim, save_figure

__all__ = ["wants_eigenmodes", "plot_eigenmodes", "eigenmodes_figure", "MAX_MODES", "MAX_PANELS"]
log = logging.getLogger(__name__)
MAX_MODES = 3    # the unstable ones first, then the lowest stable ones, at most this many
MAX_PANELS = 6   # configuration states drawn (the first ones of the model's order)


def wants_eigenmodes(result) -> bool:
    st = getattr(result, "stability", None) or {}
    return bool(st.get("index") is not None and (st["index"] > 0 or st.get("marginal")))


def plot_eigenmodes(problem, result, out_dir: Path, title: str | None = None) -> list[str]:
    """['eigenmodes.png'] if the result is unstable or marginal (see module doc), else []."""
    fig = eigenmodes_figure(problem, result, title) if wants_eigenmodes(result) else None
    if fig is None:
        return []
    save_figure(fig, Path(out_dir) / "eigenmodes.png", dpi=100)
    return ["eigenmodes.png"]


def eigenmodes_figure(problem, result, title: str | None = None):
    """The figure of eigenmodes.png (a matplotlib Figure), None when there is no mode to draw."""
    from ..stability import formulation

    st = problem.assess_stability(result, keep_modes=True).stability
    modes, vals = st.get("modes"), st.get("lowest_eigenvalues") or []
    if modes is None or not len(vals):
        return None
    form = formulation(problem.solver.tr)
    states = [n for n in dict.fromkeys(form.names) if n in problem.bvp.x_names][:MAX_PANELS]
    k = min(MAX_MODES, modes.shape[1], max(1, st["index"] + (1 if st.get("marginal") else 0)))
    cols = min(3, len(states))
    rows = int(np.ceil(len(states) / cols))
    fig = new_figure((3.6 * cols, 2.6 * rows), dpi=100)  # Agg, no pyplot
    axes = fig.subplots(rows, cols, squeeze=False)
    sel = np.isin(form.names, problem.bvp.x_names)
    drawn = {name: [] for name in states}
    for j in range(k):
        vec = modes[:, j] / max(np.abs(modes[sel, j]).max(), 1e-300)
        fields = form.mode_fields(vec)
        for ax, name in zip(axes.flat, states):
            s, v = fields[name]
            drawn[name].append(v)
            ax.plot(s, v, lw=1.2, ls="--" if vals[j] < 0 else "-", label=f"mode {j + 1}: λ = {vals[j]:.3g}")
    for ax, name in zip(axes.flat, states):
        ax.set_title(f"δ{name}", fontsize=9)
        physical_ylim(ax, drawn[name], scale=1.0)  # round-off (1e-20) drawn flat; 1: the modes' normalisation
        ax.set_xlabel("σ = S/L")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(states):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    name = title or problem.scene.name
    fig.suptitle(f"{name}: lowest eigenmodes (index {st['index']}{', marginal' if st.get('marginal') else ''}; "
                 "dashed: unstable)", fontsize=10)
    return fig
