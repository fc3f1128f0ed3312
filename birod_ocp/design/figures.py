"""The design's figures (headless, Agg): design_history.png (IPOPT's convergence),
design_shape.png (start and designed centreline with the target points), design_targets.png
(each profile / at target against the achieved quantity along s0), design_profiles.png (the
designed profiles against their starts).

Units from the scene (post/units.py) on every axis; the profiles' y range is fitted to the
values drawn (no baseline at 0), so a designed step of 2 % spans a visible part of the axis.
The targets drawn are those the NLP compared with, as design/terms.py parsed them (res.targets).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..post.plots import new_figure, save_figure
from ..post.units import axis_label, parameter_unit, unit_of

__all__ = ["design_figures"]
SAMPLES = 201


def design_figures(res, out: Path) -> list:
    """Write the figures of a DesignResult `res` (best.forward solved) into `out`; the paths."""
    paths = []
    start = _start_solution(res)
    for name, draw in (("design_history.png", _history), ("design_shape.png", _shape),
                       ("design_targets.png", _targets), ("design_profiles.png", _profiles)):
        fig = draw(res, start)
        if fig is not None:
            paths.append(save_figure(fig, Path(out) / name))
    return paths


def _units(res) -> tuple[str, str]:
    u = res.problem.scene.data["units"]
    return u["length"], u["force"]


def _start_solution(res):
    """The samples of the equilibrium at the start values (None if it does not solve)."""
    prob, best = res.problem, res.best
    fwd0 = prob.solve(p=best.start) if best.start else None
    return prob.samples(fwd0, SAMPLES) if fwd0 is not None and fwd0.success else None


def _history(res, start):
    hist = res.best.history
    if not hist.get("obj"):
        return None
    fig = new_figure((6, 3.6))
    ax = fig.subplots()
    it = np.arange(len(hist["obj"]))
    ax.semilogy(it, np.maximum(np.abs(hist["obj"]), 1e-300), label="|objective|")
    ax.semilogy(it, np.maximum(hist["inf_pr"], 1e-300), label="primal infeasibility")
    ax.semilogy(it, np.maximum(hist["inf_du"], 1e-300), label="dual infeasibility")
    ax.set_xlabel("IPOPT iteration")
    ax.set_ylabel("objective, infeasibility [-]")  # the objective is scaled by the targets' squares
    ax.set_title(f"{res.problem.scene.name}: design convergence")
    ax.legend(loc="best", fontsize=8)
    return fig


def _shape(res, start):
    """Start and designed shape: the first and the last coordinate (planar x-y, spatial x-z)."""
    comps = res.problem.spec.centrelines.get("birod", ())
    if len(comps) < 2:
        return None
    L, F = _units(res)
    x, y = comps[0], comps[-1]
    fig = new_figure((5.5, 4.5))
    ax = fig.subplots()
    after = res.problem.samples(res.best.forward, SAMPLES)
    ax.plot(after[x], after[y], "C0-", lw=2, label="designed")
    if start is not None:
        ax.plot(start[x], start[y], "C7--", lw=1.2, label="start")
    for at, t in res.spec.objective:
        if t["term"] == "points":
            pts = res.targets[at]["points"]
            ax.plot(pts[:, 0], pts[:, -1], "rx", ms=8, label="targets")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(axis_label(x, unit_of(x, L, F)))
    ax.set_ylabel(axis_label(y, unit_of(y, L, F)))
    ax.set_title(f"{res.problem.scene.name}: start and designed shape")
    ax.legend(loc="best", fontsize=8)
    return fig


def _targets(res, start):
    """Each profile target (an expression in s0) and at target (values at sigma) with the
    achieved quantity (and the start's) along s0: one panel per term, None without such terms."""
    after = res.problem.samples(res.best.forward, SAMPLES)
    terms = [(at, t) for at, t in res.spec.objective if t["term"] in ("profile", "at") and t["quantity"] in after]
    if not terms:
        return None
    L, F = _units(res)
    s0 = after["s0"]
    L0 = float(s0[-1]) if s0[-1] > 0 else 1.0
    fig = new_figure((5.0 * len(terms), 3.8))
    for ax, (at, t) in zip(fig.subplots(1, len(terms), squeeze=False)[0], terms):
        q = t["quantity"]
        ax.plot(s0, after[q], "C0-", lw=2, label=f"achieved {q}")
        if start is not None and q in start:
            ax.plot(start["s0"], start[q], "C7--", lw=1.2, label=f"start {q}")
        target = res.targets[at]
        if t["term"] == "profile":  # the parsed target expression at the samples' s0
            tv = np.broadcast_to(np.asarray(target["expr"].evaluate(s0=s0), float), s0.shape)
            ax.plot(s0, tv, "r:", lw=2, label="target")
        else:
            ax.plot(target["sigma"] * L0, target["target"], "rx", ms=9, mew=2, label="target")
        ax.set_xlabel(axis_label("initial arc length s0", L))
        ax.set_ylabel(axis_label(q, unit_of(q, L, F)))
        ax.set_title(f"{q}: achieved and target ({at})", fontsize=10)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useOffset=False)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"{res.problem.scene.name}: design targets")
    return fig


def _profiles(res, start):
    profiles = [v for v in res.spec.variables if v.segments]
    if not profiles:
        return None
    scene = res.problem.scene
    fig = new_figure((6, 3.6))
    ax = fig.subplots()
    drawn = []
    for j, v in enumerate(profiles):
        edges = np.linspace(0.0, 1.0, v.segments + 1)
        vals, first = [res.best.values[n] for n in v.names], list(v.starts[0])
        drawn += vals + first
        if v.profile == "linear":
            ax.plot(edges, vals, f"C{j}-o", lw=2, label=f"{v.key} (designed)")
            ax.plot(edges, first, f"C{j}--", lw=1, label=f"{v.key} (start)")
        else:  # baseline None: steps only, no walls down to 0 (the range fits the values)
            ax.stairs(vals, edges, baseline=None, color=f"C{j}", lw=2, label=f"{v.key} (designed)")
            ax.stairs(first, edges, baseline=None, color=f"C{j}", ls="--", lw=1, label=f"{v.key} (start)")
    units = list(dict.fromkeys(parameter_unit(v.key, scene) for v in profiles))
    name = profiles[0].key if len(profiles) == 1 else "designed value"
    ax.set_ylabel(axis_label(name, units[0] if len(units) == 1 else ", ".join(u or "-" for u in units)))
    lo, hi = min(drawn), max(drawn)
    pad = 0.1 * (hi - lo) if hi > lo else 0.05 * max(abs(hi), 1e-12)
    ax.set_ylim(lo - pad, hi + pad)
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.set_xlabel("s0 / L0 of the rod [-]")
    ax.set_title(f"{scene.name}: design profiles")
    ax.legend(loc="best", fontsize=8)
    return fig
