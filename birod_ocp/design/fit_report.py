"""Fit outputs (issue 24): fit.json, fitted.yaml (the scene with the fitted values, re-solvable),
the fitted equilibrium's result files, and figures: fit_shape.png (the data over the fitted
shape, and the weighted residuals), fit_corner.png (the 1- and 2-sigma covariance ellipses of
every pair of fitted variables, corner-style), fit_profile.png (the profile likelihood)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..post.output import write_outputs
from ..post.safewrite import atomic_write
from .dataterm import arc_length, moved, rigid_count

__all__ = ["write_fit"]
MAX_CORNER = 8       # fit_corner.png: at most this many variables (the first ones)


def _text(path: Path, text: str) -> Path:
    atomic_write(path, lambda f: f.write(text.encode()))
    return path


def write_fit(res, out: Path, plots: bool = True, formats=None) -> list:
    """Write everything of a FitResult `res` into `out`; returns the paths written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    run = res.run
    prob = res.nlp.problem
    if run is not None and run.forward is not None:
        paths += write_outputs(prob, run.forward, out, plots=False, formats=formats,
                               samples=prob.scene.data["outputs"]["samples"])
    paths.append(_text(out / "fit.json", json.dumps(res.to_dict(), indent=2) + "\n"))
    if res.values:
        paths.append(_text(out / "fitted.yaml", "# written by birod fit: the scene with the fitted values\n"
                           + res.fitted_yaml()))
    if plots and run is not None and run.forward is not None:
        paths += _figures(res, out)
    return paths


def model_frame(res, d) -> np.ndarray:
    """The data term d's points moved into the model's frame by the fitted rigid motion (m, k)."""
    pts = d.data.values
    if not d.rigid:
        return pts
    k = pts.shape[1]
    names = res.full_names
    at = d.label.split(":")[0]
    i = names.index(f"{at}.rigid.angle" if k == 2 else f"{at}.rigid.w1")
    return moved(pts, res.full_estimate[i:i + rigid_count(k)])


def _figures(res, out: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..post.plots import save_figure

    prob, run = res.nlp.problem, res.run
    name = prob.scene.name
    paths = []
    after = prob.samples(run.forward, 401)
    r = res.residuals.fn(run.raw["x"])[0]
    r = np.array(r).ravel()
    off = 0
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(6, 7), gridspec_kw={"height_ratios": [3, 1.2]})
    for j, d in enumerate(res.nlp.data):
        n = d.residual.numel()
        rk = r[off:off + n].reshape(-1, len(d.comps)) if d.data.kind == "points" else r[off:off + n, None]
        off += n
        if d.data.kind == "points":
            x, y = d.comps[0], d.comps[-1]
            ax.plot(after[x], after[y], f"C{j}-", lw=1.8, label=f"fitted {d.label.split(':')[0]} ({x}, {y})")
            pts = model_frame(res, d)
            ax.plot(pts[:, 0], pts[:, -1], "k.", ms=4, label="data" + (" (moved by the fitted rigid motion)"
                                                                      if d.rigid else ""))
        else:
            q = d.comps[0]
            ax.plot(arc_length(prob, d.rod, after["sigma"]), after[q], f"C{j}-", lw=1.8, label=f"fitted {q}")
            ax.plot(d.data.s, d.data.values[:, 0], "k.", ms=4, label=f"measured {q}")
        axr.plot(np.arange(1, rk.shape[0] + 1), np.linalg.norm(rk, axis=1), f"C{j}.", ms=4)
    if all(d.data.kind == "points" for d in res.nlp.data):
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{name}: data over the fitted shape")
    ax.legend(loc="best", fontsize=7)
    axr.axhline(1.0, color="0.6", lw=0.8, ls="--")
    axr.set_xlabel("data row")
    axr.set_ylabel("|residual| / w" if res.sigma.get("given") else "|residual| / scale")
    paths.append(save_figure(fig, out / "fit_shape.png"))
    finite = [i for i in range(len(res.names)) if np.isfinite(res.se[i]) and res.se[i] > 0][:MAX_CORNER]
    if len(finite) >= 2:
        paths.append(_corner(plt, save_figure, res, finite, out / "fit_corner.png", name))
    if res.profile is not None:
        p = res.profile
        fig, ax = plt.subplots(figsize=(6, 3.8))
        d = np.array([np.nan if v is None else v for v in p["delta_chi2"]], float)
        ax.plot(p["values"], d, "C0.-", label="profile (others re-optimised)")
        se = (p["wald_95"][1] - p["wald_95"][0]) / (2 * 1.959964)
        v = np.linspace(min(p["values"]), max(p["values"]), 201)
        ax.plot(v, ((v - p["estimate"]) / se) ** 2 if se > 0 else 0 * v, "C7--", lw=1, label="quadratic (covariance)")
        ax.axhline(p["threshold"], color="C3", lw=0.8, label="95 % threshold")
        ax.set_xlabel(p["variable"])
        ax.set_ylabel("delta chi^2")
        ax.set_title(f"{name}: profile likelihood")
        ax.legend(loc="best", fontsize=8)
        paths.append(save_figure(fig, out / "fit_profile.png"))
    return paths


def _corner(plt, save_figure, res, idx, path, name):
    """1- and 2-sigma ellipses of every pair of the variables idx (corner layout)."""
    n = len(idx)
    fig, axes = plt.subplots(n - 1, n - 1, figsize=(2.2 * (n - 1) + 1, 2.2 * (n - 1) + 1), squeeze=False)
    t = np.linspace(0, 2 * np.pi, 121)
    circle = np.stack([np.cos(t), np.sin(t)])
    for a in range(1, n):
        for b in range(n - 1):
            ax = axes[a - 1, b]
            if b >= a:
                ax.axis("off")
                continue
            i, j = idx[b], idx[a]
            C = res.covariance[np.ix_([i, j], [i, j])]
            w, V = np.linalg.eigh(C)
            L = V @ np.diag(np.sqrt(np.maximum(w, 0.0)))
            for k, ls in ((1.0, "-"), (2.0, "--")):
                e = k * L @ circle
                ax.plot(res.estimate[i] + e[0], res.estimate[j] + e[1], "C0", ls=ls, lw=1)
            ax.plot(res.estimate[i], res.estimate[j], "C3+")
            if a == n - 1:
                ax.set_xlabel(res.names[i], fontsize=7)
            if b == 0:
                ax.set_ylabel(res.names[j], fontsize=7)
            ax.tick_params(labelsize=6)
    fig.suptitle(f"{name}: covariance ellipses (1 and 2 standard deviations)", fontsize=9)
    return save_figure(fig, path)
