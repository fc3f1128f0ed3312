"""atlas.png: the atlas' quantities over its grid keys.

Two grid keys: a map per quantity (pcolormesh on the grid, log axes for log keys) with its zero
contour when it changes sign; failed points crossed out; with branches: all, the number of
converged branches per point as contours. One key (or a sample): curves / scatter of each
quantity against the first key. Up to four quantities (the atlas' `quantities`, in order).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..models.homogeneous import GROUND_KINDS
from ..post.plots import new_figure, save_figure

__all__ = ["plot_atlas"]


def _grid_of(rows, spec, q, count=False):
    a0, a1 = spec.axes[0], spec.axes[1]
    v0, v1 = a0.values(), a1.values()
    Z = np.full((len(v0), len(v1)), np.nan)
    ok = np.zeros_like(Z, bool)
    for r in rows:
        i, j = v0.index(r[a0.key]), v1.index(r[a1.key])
        if count:
            Z[i, j] = (0 if np.isnan(Z[i, j]) else Z[i, j]) + bool(r.get("success"))
            ok[i, j] = True
        elif r.get("branch") in (None, *GROUND_KINDS) and r.get("success") and r.get(q) is not None:
            if np.isnan(Z[i, j]):
                Z[i, j] = r[q]
            ok[i, j] = True
    return np.array(v0), np.array(v1), Z, ok


def plot_atlas(rows: list, spec, path: Path, quantities=None) -> Path | None:
    """Draw the map (two grid keys) or curves; None when there is nothing numeric to draw."""
    qs = [q for q in (quantities or spec.quantities or ()) if any(isinstance(r.get(q), float) for r in rows)][:4]
    branches = any("branch" in r for r in rows)
    if not qs and not branches:
        return None
    panels = qs + (["converged branches"] if branches else [])
    fig = new_figure((5.0 * len(panels), 4.2))  # Agg, no pyplot
    axes = fig.subplots(1, len(panels), squeeze=False)
    two = spec.sample is None and len(spec.axes) == 2
    for ax, q in zip(axes[0], panels):
        if two:
            x, y, Z, ok = _grid_of(rows, spec, q, count=q == "converged branches")
            X, Y = np.meshgrid(x, y, indexing="ij")
            m = ax.pcolormesh(X, Y, Z, shading="nearest", cmap="viridis")
            fig.colorbar(m, ax=ax, label=q)
            if np.nanmin(Z) < 0 < np.nanmax(Z) and q != "converged branches":
                ax.contour(X, Y, Z, levels=[0.0], colors="w", linewidths=1.5)
            bad = ~ok
            if bad.any():
                ax.plot(X[bad], Y[bad], "x", color="tab:red", ms=5, label="failed")
                ax.legend(fontsize=8, loc="best")
            ax.set_xlabel(spec.axes[0].key)
            ax.set_ylabel(spec.axes[1].key)
            if spec.axes[0].log:
                ax.set_xscale("log")
            if spec.axes[1].log:
                ax.set_yscale("log")
        else:
            key = spec.keys[0]
            if q == "converged branches":
                pts = {}
                for r in rows:
                    pts[r[key]] = pts.get(r[key], 0) + bool(r.get("success"))
                xs = sorted(pts)
                ax.step(xs, [pts[x] for x in xs], where="mid")
            else:
                good = [r for r in rows if r.get("success") and isinstance(r.get(q), float)]
                good.sort(key=lambda r: r[key])
                style = ".-" if spec.sample is None and len(spec.keys) == 1 else "."
                ax.plot([r[key] for r in good], [r[q] for r in good], style, ms=4)
                ax.axhline(0.0, color="0.6", lw=0.8)
            ax.set_xlabel(key)
            ax.set_ylabel(q)
            log = spec.axes[0].log if spec.sample is None else spec.sample.ranges[0][3]
            if log:
                ax.set_xscale("log")
            ax.grid(alpha=0.3)
        ax.set_title(q)
    return save_figure(fig, path)
