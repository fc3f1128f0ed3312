"""A zoom inset where a diagram's event markers crowd (issue 23): branch points 0.04 apart on a
sweep of length 4 draw as one blot of overlapping circles. `crowded` finds the largest group of
markers closer than a marker's size to each other; `zoom_inset` draws the diagram again in an
inset over that group, in the corner of the axes the data leave most free, with the zoomed
region outlined on the main axes."""
from __future__ import annotations

import numpy as np

__all__ = ["crowded", "free_corner", "zoom_inset", "CROWD"]

CROWD = 0.02  # markers closer than this fraction of the axis span overlap (9 pt circles on a 5 in axis: ~2.5 %)
SIZE = 0.3    # the inset's width and height, fractions of the axes


def crowded(points, xlim, ylim, frac: float = CROWD) -> list:
    """The largest group (>= 2) of markers (x, y) chained by neighbours within `frac` of the
    axis spans on both axes (a list of the points), [] when no two markers overlap."""
    pts = sorted((float(x), float(y)) for x, y in points if np.isfinite(x) and np.isfinite(y))
    dx, dy = frac * (xlim[1] - xlim[0]), frac * (ylim[1] - ylim[0])
    groups, cur = [], pts[:1]
    for p in pts[1:]:
        if any(abs(p[0] - c[0]) <= dx and abs(p[1] - c[1]) <= dy for c in cur):
            cur.append(p)
        else:
            groups.append(cur)
            cur = [p]
    groups.append(cur)
    best = max(groups, key=len, default=[])
    return best if len(best) >= 2 else []


def free_corner(xy, xlim, ylim, avoid) -> tuple[float, float]:
    """The lower-left corner (axes fractions) of the SIZE x SIZE inset in the corner of the axes
    holding the fewest data points `xy` (n, 2) and not containing the zoomed points `avoid`."""
    span = np.array([xlim[1] - xlim[0], ylim[1] - ylim[0]])
    u = (np.asarray(xy, float).reshape(-1, 2) - [xlim[0], ylim[0]]) / span
    a = (np.asarray(avoid, float).reshape(-1, 2) - [xlim[0], ylim[0]]) / span
    best, score = None, None
    for x0 in (0.12, 0.97 - SIZE):  # room for the inset's own tick labels (left, below) and title (above)
        for y0 in (0.9 - SIZE, 0.1):  # upper corners first on a tie
            # the inset with its tick labels (0.09 left, 0.08 below) and title (0.06 above)
            inside = lambda p: ((p[:, 0] >= x0 - 0.09) & (p[:, 0] <= x0 + SIZE) & (p[:, 1] >= y0 - 0.08)
                                & (p[:, 1] <= y0 + SIZE + 0.06))
            s = (int(inside(a).any()), int(inside(u).sum()))
            if score is None or s < score:
                best, score = (x0, y0), s
    return best


def zoom_inset(ax, markers, data_xy, draw):
    """If `markers` crowd (crowded), an inset axes over their group drawn by draw(inset_ax),
    outlined on `ax`; returns the inset (None when nothing crowds). data_xy: the diagram's
    points (n, 2), to place the inset where they are fewest."""
    xlim, ylim = ax.get_xlim(), ax.get_ylim()
    group = crowded(markers, xlim, ylim)
    if not group:
        return None
    g = np.array(group)
    half_x = max(0.5 * np.ptp(g[:, 0]), 0.005 * (xlim[1] - xlim[0]))
    half_y = max(0.5 * np.ptp(g[:, 1]), 0.02 * (ylim[1] - ylim[0]))
    cx, cy = g[:, 0].mean(), g[:, 1].mean()
    x0, y0 = free_corner(data_xy, xlim, ylim, g)
    inset = ax.inset_axes([x0, y0, SIZE, SIZE])
    draw(inset)
    inset.set_xlim(cx - 1.6 * half_x, cx + 1.6 * half_x)
    inset.set_ylim(cy - 1.6 * half_y, cy + 1.6 * half_y)
    inset.tick_params(labelsize=6)
    inset.set_title(f"zoom: {len(group)} events", fontsize=7, pad=2)
    ax.indicate_inset_zoom(inset, edgecolor="0.4")
    return inset
