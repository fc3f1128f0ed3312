"""atlas.png: the atlas' quantities over its grid keys.

Two grid keys: a map per quantity (pcolormesh on the grid, log axes for log keys) with its zero
contour when it changes sign; failed points crossed out; with branches: all, the number of
converged branches per point as contours. One key (or a sample): curves / scatter of each
quantity against the first key. Up to four quantities (the atlas' `quantities`, in order); a
non-scalar quantity (`end_position`) is drawn as its components (`end_position.0`, ...), and a
quantity with no finite value is left out with a warning (no empty panel).

Every axis and colourbar carries its unit (post/units.py, in the scene's units when the scene
is given); linear axes use scientific notation beyond 10^4 (ticks 0.5 1.0 1.5 with the power
of ten at the axis' end), so that tick labels such as 50000 75000 100000 never run together.
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

from ..models.homogeneous import GROUND_KINDS
from ..post.plots import new_figure, save_figure
from ..post.units import axis_label, parameter_unit, quantity_unit

__all__ = ["plot_atlas", "panel_quantities"]
log = logging.getLogger(__name__)
COUNT = "converged branches"
MAX_PANELS = 4


def _finite(v) -> bool:
    return isinstance(v, float) and math.isfinite(v)


def panel_quantities(rows: list, wanted) -> list:
    """The quantities drawn, in order: each wanted key with a finite value in some row, a
    non-scalar key replaced by its components found in the rows, at most MAX_PANELS."""
    out = []
    for q in wanted:
        if any(_finite(r.get(q)) for r in rows):
            out.append(q)
            continue
        parts = [k for k in dict.fromkeys(k for r in rows for k in r) if k.startswith(q + ".")
                 and any(_finite(r.get(k)) for r in rows)]
        if not parts:
            log.warning("atlas.png: quantity %r has no finite value at any point; not drawn", q)
        out += parts
    return list(dict.fromkeys(out))[:MAX_PANELS]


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
        elif r.get("branch") in (None, *GROUND_KINDS) and r.get("success") and _finite(r.get(q)):
            if np.isnan(Z[i, j]):
                Z[i, j] = r[q]
            ok[i, j] = True
    return np.array(v0), np.array(v1), Z, ok


class _Labels:
    """The units of the axes, in the scene's (length, force); none but '-' without a scene
    (its units are unknown)."""

    def __init__(self, scene):
        self.scene = scene
        u = scene.data["units"] if scene is not None else {"length": None, "force": None}
        self.length, self.force = u["length"], u["force"]

    def key(self, key: str) -> str:
        """The unit of a grid key ('' where none is known, e.g. a named symbol)."""
        return parameter_unit(key, self.scene) if self.scene is not None else ""

    def quantity(self, q: str) -> str:
        if q == COUNT:
            return "-"
        if self.scene is None:
            return "-" if quantity_unit(q) == "-" else ""
        unit = quantity_unit(q, self.length, self.force)
        return "" if unit == "?" else unit


_SUPER = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def engineering_power(values) -> int:
    """The power of ten (a multiple of 3) the ticks of `values` are divided by: 0 for magnitudes
    in [1e-3, 1e4), else the engineering exponent of the largest magnitude (50000 -> 3)."""
    v = np.abs(np.asarray(values, float))
    v = v[np.isfinite(v) & (v > 0)]
    if not v.size or 1e-3 <= v.max() < 1e4:
        return 0
    return int(3 * math.floor(math.log10(v.max()) / 3))


def _engineering(axis, values, name: str, unit: str, set_label) -> None:
    """Tick labels divided by 10^p (engineering_power; at most 5 ticks) and the factor put into
    the axis label: 'growth.time [×10³ K]' over ticks 50 100 150 (short, never run together)."""
    p = engineering_power(values)
    axis.set_major_locator(MaxNLocator(nbins=5))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v / 10.0 ** p:.4g}".replace("-", "−")))
    factor = f"×10{str(p).translate(_SUPER)}" if p else ""
    set_label(axis_label(name, " ".join(t for t in (factor, unit) if t)))


def plot_atlas(rows: list, spec, path: Path, quantities=None, scene=None) -> Path | None:
    """Draw the map (two grid keys) or curves; None when there is nothing numeric to draw.
    scene (optional): units on the axes (the scene's units: block)."""
    qs = panel_quantities(rows, quantities or spec.quantities or ())
    branches = any("branch" in r for r in rows)
    if not qs and not branches:
        return None
    labels = _Labels(scene)
    panels = qs + ([COUNT] if branches else [])
    fig = new_figure((5.0 * len(panels), 4.2))  # Agg, no pyplot
    axes = fig.subplots(1, len(panels), squeeze=False)
    two = spec.sample is None and len(spec.axes) == 2
    for ax, q in zip(axes[0], panels):
        if two:
            _map(fig, ax, rows, spec, q, labels)
        else:
            _curve(ax, rows, spec, q, labels)
        ax.set_title(q)
    return save_figure(fig, path)


def _log_ticks(axis, values) -> None:
    """Ticks of a log axis at 1, 2, 5 x 10^k (only 10^k beyond three decades), labelled as plain
    numbers (0.2 0.5 1 2 5), no minor labels (they ran together within a decade)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v) & (v > 0)]
    decades = np.log10(v.max() / v.min()) if v.size else 0.0
    axis.set_major_locator(LogLocator(subs=(1.0,) if decades > 3 else (1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda t, _: f"{t:.3g}"))
    axis.set_minor_formatter(NullFormatter())


def _edges(v, log: bool):
    """Cell edges around grid values v (n,) -> (n + 1,): midpoints, geometric on a log axis (the
    cells of a log key never reach down to 0)."""
    w = np.log(v) if log else np.asarray(v, float)
    if w.size == 1:
        e = np.array([w[0] - 0.5, w[0] + 0.5]) if not log else w[0] + np.array([-0.5, 0.5]) * np.log(2.0)
    else:
        mid = 0.5 * (w[1:] + w[:-1])
        e = np.concatenate([[2 * w[0] - mid[0]], mid, [2 * w[-1] - mid[-1]]])
    return np.exp(e) if log else e


def _map(fig, ax, rows, spec, q, labels) -> None:
    a0, a1 = spec.axes[0], spec.axes[1]
    x, y, Z, ok = _grid_of(rows, spec, q, count=q == COUNT)
    X, Y = np.meshgrid(x, y, indexing="ij")
    m = ax.pcolormesh(_edges(x, a0.log), _edges(y, a1.log), Z.T, cmap="viridis")
    bar = fig.colorbar(m, ax=ax)
    finite = Z[np.isfinite(Z)]
    _engineering(bar.ax.yaxis, finite, q, labels.quantity(q), bar.set_label)
    if q != COUNT and finite.size and finite.min() < 0 < finite.max():
        ax.contour(X, Y, Z, levels=[0.0], colors="w", linewidths=1.5)
    bad = ~ok
    if bad.any():
        ax.plot(X[bad], Y[bad], "x", color="tab:red", ms=5, label="failed")
        ax.legend(fontsize=8, loc="best")
    if a0.log:
        ax.set_xscale("log")
        _log_ticks(ax.xaxis, x)
    else:
        _engineering(ax.xaxis, x, a0.key, labels.key(a0.key), ax.set_xlabel)
    if a1.log:
        ax.set_yscale("log")
        _log_ticks(ax.yaxis, y)
    else:
        _engineering(ax.yaxis, y, a1.key, labels.key(a1.key), ax.set_ylabel)
    for a, set_label in ((a0, ax.set_xlabel), (a1, ax.set_ylabel)):
        if a.log:
            set_label(axis_label(a.key, labels.key(a.key)))


def _curve(ax, rows, spec, q, labels) -> None:
    key = spec.keys[0]
    if q == COUNT:
        pts = {}
        for r in rows:
            pts[r[key]] = pts.get(r[key], 0) + bool(r.get("success"))
        xs = sorted(pts)
        ys = [pts[x] for x in xs]
        ax.step(xs, ys, where="mid")
    else:
        good = [r for r in rows if r.get("success") and _finite(r.get(q))]
        good.sort(key=lambda r: r[key])
        style = ".-" if spec.sample is None and len(spec.keys) == 1 else "."
        xs, ys = [r[key] for r in good], [r[q] for r in good]
        ax.plot(xs, ys, style, ms=4)
        ax.axhline(0.0, color="0.6", lw=0.8)
    _engineering(ax.yaxis, ys, q, labels.quantity(q), ax.set_ylabel)
    log_x = spec.axes[0].log if spec.sample is None else spec.sample.ranges[0][3]
    if log_x:
        ax.set_xscale("log")
        _log_ticks(ax.xaxis, [r[key] for r in rows])
        ax.set_xlabel(axis_label(key, labels.key(key)))
    else:
        _engineering(ax.xaxis, [r[key] for r in rows], key, labels.key(key), ax.set_xlabel)
    ax.grid(alpha=0.3)
