"""Design outputs: design.json, designed.yaml, the designed equilibrium's result files, figures
(before/after shape with the targets, design profiles, convergence history)."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

__all__ = ["write_design"]


def _atomic_text(path: Path, text: str):
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_design(res, out: Path, plots: bool = True) -> list:
    """Write everything of a DesignResult `res` into `out`; returns the paths written."""
    from ..post.output import write_outputs

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    if res.best is not None and res.best.forward is not None:
        paths += write_outputs(res.problem, res.best.forward, out, plots=False,
                               samples=res.problem.scene.data["outputs"]["samples"])
    _atomic_text(out / "design.json", json.dumps(res.to_dict(), indent=2) + "\n")
    paths.append(out / "design.json")
    if res.best is not None:
        _atomic_text(out / "designed.yaml", "# written by birod design: the scene with the design values\n"
                     + res.designed_yaml())
        paths.append(out / "designed.yaml")
    if plots and res.best is not None and res.best.forward is not None:
        paths += _figures(res, out)
    return paths


def _figures(res, out: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..post.plots import save_figure

    paths = []
    name = res.problem.scene.name
    hist = res.best.history
    if hist.get("obj"):
        fig, ax = plt.subplots(figsize=(6, 3.6))
        it = np.arange(len(hist["obj"]))
        ax.semilogy(it, np.maximum(np.abs(hist["obj"]), 1e-300), label="|objective|")
        ax.semilogy(it, np.maximum(hist["inf_pr"], 1e-300), label="primal infeasibility")
        ax.semilogy(it, np.maximum(hist["inf_du"], 1e-300), label="dual infeasibility")
        ax.set_xlabel("IPOPT iteration")
        ax.set_title(f"{name}: design convergence")
        ax.legend(loc="best", fontsize=8)
        paths.append(save_figure(fig, out / "design_history.png"))
    comps = res.problem.spec.centrelines.get("birod", ())
    if len(comps) >= 2:  # a shape to draw: the first and the last coordinate (planar x-y, spatial x-z)
        prob, best = res.problem, res.best
        sig = np.linspace(0.0, 1.0, 201)
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        x, y = comps[0], comps[-1]
        after = prob.samples(best.forward, sig.size)
        ax.plot(after[x], after[y], "C0-", lw=2, label="designed")
        fwd0 = prob.solve(p=best.start) if best.start else None
        if fwd0 is not None and fwd0.success:
            before = prob.samples(fwd0, sig.size)
            ax.plot(before[x], before[y], "C7--", lw=1.2, label="start")
        for _, t in res.spec.objective:
            if t["term"] == "points":
                pts = np.array(t["target"], float)
                ax.plot(pts[:, 0], pts[:, -1], "rx", ms=8, label="targets")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.set_title(f"{name}: start and designed shape")
        ax.legend(loc="best", fontsize=8)
        paths.append(save_figure(fig, out / "design_shape.png"))
    profiles = [v for v in res.spec.variables if v.segments]
    if profiles:
        fig, ax = plt.subplots(figsize=(6, 3.6))
        for j, v in enumerate(profiles):
            K = v.segments
            edges = np.linspace(0.0, 1.0, K + 1)
            vals = [res.best.values[n] for n in v.names]
            if v.profile == "linear":
                ax.plot(edges, vals, f"C{j}-o", lw=2, label=f"{v.key} (designed)")
                ax.plot(edges, list(v.starts[0]), f"C{j}--", lw=1, label=f"{v.key} (start)")
            else:
                ax.stairs(vals, edges, color=f"C{j}", lw=2, label=f"{v.key} (designed)")
                ax.stairs(list(v.starts[0]), edges, color=f"C{j}", ls="--", lw=1, label=f"{v.key} (start)")
        ax.set_xlabel("s0 / L0 of the rod")
        ax.set_title(f"{name}: design profiles")
        ax.legend(loc="best", fontsize=8)
        paths.append(save_figure(fig, out / "design_profiles.png"))
    return paths
