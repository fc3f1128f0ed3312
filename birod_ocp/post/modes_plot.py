"""modes.png (birod modes): omega_k against k, rigid modes marked, unstable ones (omega^2 < 0)
drawn at -sqrt(-omega^2); and the first MAX_SHAPES modes' sub-rod displacements along sigma (each
component of dr^-, solid, and dr^+, dashed, at unit amplitude)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .plots import new_figure, save_figure

__all__ = ["plot_modes", "MAX_SHAPES"]
MAX_SHAPES = 6


def plot_modes(problem, rep, sigma, dm, dp, path: Path) -> Path:
    n = min(MAX_SHAPES, rep.count)
    cols = 1 + min(3, n)
    rows = max(1, int(np.ceil(n / 3)))
    fig = new_figure((3.4 * cols, 2.7 * rows), dpi=100)
    axes = fig.subplots(rows, cols, squeeze=False)
    ax = axes[0, 0]
    k = np.arange(1, rep.count + 1)
    signed = np.sign(rep.omega2) * np.sqrt(np.abs(rep.omega2))
    ax.plot(k, signed, "o-", ms=4, lw=1)
    if rep.rigid.any():
        ax.plot(k[rep.rigid], signed[rep.rigid], "s", ms=7, mfc="none", label="rigid (ω = 0)")
        ax.legend(fontsize=7)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("mode k")
    ax.set_ylabel("ω (rad/s; < 0: -sqrt(-ω²), unstable)")
    ax.grid(alpha=0.3)
    for r in range(1, rows):
        axes[r, 0].set_visible(False)
    comps = "xyz"
    for j in range(rows * 3):
        a = axes[j // 3, 1 + j % 3] if 1 + j % 3 < cols else None
        if a is None:
            continue
        if j >= n:
            a.set_visible(False)
            continue
        for i in range(3):
            if np.abs(dm[j][i]).max() + np.abs(dp[j][i]).max() < 1e-9:
                continue
            line, = a.plot(sigma, dm[j][i], lw=1.2, label=f"δ{comps[i]}")
            a.plot(sigma, dp[j][i], lw=1.0, ls="--", color=line.get_color())
        w = rep.omega[j]
        a.set_title(f"mode {j + 1}: ω = {w:.5g}" if np.isfinite(w) else f"mode {j + 1}: ω² = {rep.omega2[j]:.4g}",
                    fontsize=9)
        a.set_xlabel("σ = S/L")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(f"{problem.scene.name}: {rep.count} lowest vibration modes (solid: minus rod, dashed: plus rod)",
                 fontsize=10)
    return save_figure(fig, Path(path), dpi=100)
