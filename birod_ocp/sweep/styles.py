"""Stable / unstable pieces of a branch for bifurcation diagrams (issue 13): solid where the
stability index is 0, dashed where it is positive, from the per-step index of the sweep
(`summary['stability']['index']`). A piece ends where the index changes; the point where it
changes is the event located inside that step (branch point or fold, with its summary value) when
there is one, else the step is drawn in the style of its unstable end (a change of stability
never looks like more stable ground than it is)."""
from __future__ import annotations

import numpy as np

from ..post.units import axis_label, parameter_unit, quantity_unit

__all__ = ["step_index", "stability_pieces"]


def step_index(step):
    st = (step.summary or {}).get("stability") or {}
    i = st.get("index")
    return None if i is None else int(i)


def stability_pieces(lam, val, idx, cuts=()) -> list:
    """[(x (k,), y (k,), stable: bool | None)] for one branch's points (lam, val, idx per point,
    in path order); cuts: {point position i: (lam_c, val_c)}, an event inside the step i -> i + 1
    where the index changes. None: index unknown (drawn as before)."""
    lam, val = np.asarray(lam, float), np.asarray(val, float)
    pieces = []
    if not len(lam):
        return pieces
    kind = lambda i: None if i is None else bool(i == 0)
    xs, ys, cur = [lam[0]], [val[0]], kind(idx[0])
    for i in range(len(lam) - 1):
        nxt = kind(idx[i + 1])
        if nxt == cur:
            xs.append(lam[i + 1]), ys.append(val[i + 1])
            continue
        if i in cuts and np.all(np.isfinite(cuts[i])):  # split at the located event
            lc, vc = cuts[i]
            xs.append(lc), ys.append(vc)
            pieces.append((np.array(xs), np.array(ys), cur))
            xs, ys = [lc, lam[i + 1]], [vc, val[i + 1]]
        elif cur is False or cur is None:  # the step drawn with its unstable (or unknown) start
            xs.append(lam[i + 1]), ys.append(val[i + 1])
            pieces.append((np.array(xs), np.array(ys), cur))
            xs, ys = [lam[i + 1]], [val[i + 1]]
        else:                               # stable -> unstable: the step is drawn unstable
            pieces.append((np.array(xs), np.array(ys), cur))
            xs, ys = [lam[i], lam[i + 1]], [val[i], val[i + 1]]
        cur = nxt
    pieces.append((np.array(xs), np.array(ys), cur))
    return pieces


def label_axes(ax, spec, q: str, scene, what: str) -> None:
    """A sweep figure's axis labels with units (the scene's; none without a scene) and its title
    `what`, after the scene's name (the plain and the deflated sweep's bifurcation figures)."""
    if scene is None:
        ax.set_xlabel(spec.over)
        ax.set_ylabel(q)
        ax.set_title(what)
        return
    u = scene.data["units"]
    ax.set_xlabel(axis_label(spec.over, parameter_unit(spec.over, scene)))
    ax.set_ylabel(axis_label(q, "- (RMS of the scaled unknowns)" if q == "solution_norm"
                             else quantity_unit(q, u["length"], u["force"])))
    ax.set_title(f"{scene.name}: {what}")
