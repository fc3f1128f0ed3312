"""Figures for solved scenes (headless: the Agg backend).

`FIGURES[name](problem, result, data, out_dir)` writes one figure from the sampled solution
`data` (`Problem.samples`) and returns its file names; a model declares the figures it offers
(ModelSpec.figures, models/registry.py). `draw_shape` is shared with the examples, which compose
their own figures from it.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["plot_result", "draw_shape", "draw_shape3d", "plot_branches"]

# one style per curve family, shared by every figure: birod, minus rod, plus rod
BIROD, MINUS, PLUS = dict(color="k", ls="-"), dict(color="b", ls="--"), dict(color="r", ls="-.")


def plot_result(problem, result, data: dict, out_dir: Path) -> list[str]:
    """Every figure the problem's model declares (ModelSpec.figures)."""
    return [f for name in problem.spec.figures for f in FIGURES[name](problem, result, data, Path(out_dir))]


# -- shared helpers ------------------------------------------------------------------------------
def _units(problem) -> tuple[str, str]:
    """(length, force) labels of the scene."""
    u = problem.scene.data["units"]
    return u["length"], u["force"]


def _curves(ax, x, curves, xlabel: str, ylabel: str, title: str) -> None:
    """Plot (y, style, label) curves against x on ax, with labels, legend and title."""
    for y, style, label in curves:
        ax.plot(x, y, label=label, **style)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend()


def save_figure(fig, path, dpi: int = 120, tight: bool = True) -> Path:
    """Lay out (tight=False: keep the figure's own subplots_adjust), write and close a figure (the
    CLI's plots and the examples); returns the path."""
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


def _save(fig, out_dir: Path, name: str, title: str) -> list[str]:
    fig.suptitle(title)
    save_figure(fig, Path(out_dir) / name)
    return [name]


def draw_shape(ax, data: dict, length_unit: str, label: str = "", legend: bool = True) -> None:
    """The birod centreline and both sub-rod centrelines r -+ (3.16) on ax, equal aspect.

    data: samples with x, y, x_minus, y_minus, x_plus, y_plus (arrays (m,)); the start is
    marked with a dot. `label` prefixes the legend entries (e.g. the value of a swept parameter).
    """
    pre = f"{label}: " if label else ""
    ax.plot(data["x"], data["y"], label=f"{pre}birod centreline", **BIROD)
    ax.plot(data["x_minus"], data["y_minus"], label=f"{pre}minus rod", lw=0.9, **MINUS)
    ax.plot(data["x_plus"], data["y_plus"], label=f"{pre}plus rod", lw=0.9, **PLUS)
    ax.plot(data["x"][:1], data["y"][:1], "ko", ms=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"$x$ [{length_unit}]")
    ax.set_ylabel(f"$y$ [{length_unit}]")
    if legend:
        ax.legend(fontsize="small")


# -- models --------------------------------------------------------------------------------------
def _tensions(problem, result, data, out_dir):
    """line.png: tensions (4.4) and stretches (4.2) of the birod and both sub-rods along S0-."""
    Lu, Fu = _units(problem)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    xlabel = f"initial arc length $S_0^-$ [{Lu}]"
    _curves(a1, data["s0"], [(data["N3"], BIROD, "birod $N_3$"), (data["n3_minus"], MINUS, "minus rod $n_3^-$"),
                             (data["n3_plus"], PLUS, "plus rod $n_3^+$")],
            xlabel, f"tension [{Fu}]", "Tensions (4.4)")
    _curves(a2, data["s0"], [(data["alpha"], BIROD, r"birod $\alpha$"), (data["alpha_minus"], MINUS, r"$\alpha^-$"),
                             (data["alpha_plus"], PLUS, r"$\alpha^+$")],
            xlabel, "elastic stretch [-]", "Stretches (4.2)")
    return _save(fig, out_dir, "line.png", f"{problem.scene.name}: line birod, status {result.status}")


def _shape(problem, result, data, out_dir):
    """shape.png: the planar centrelines (3.16)."""
    Lu, _ = _units(problem)
    fig, ax = plt.subplots(figsize=(6, 5))
    draw_shape(ax, data, Lu)
    return _save(fig, out_dir, "shape.png", f"{problem.scene.name}: planar birod, status {result.status}")


def _stresses(problem, result, data, out_dir):
    """stresses.png: tensions (3.26) and moments (3.27) vs S."""
    Lu, Fu = _units(problem)
    name = problem.scene.name
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    xlabel = f"birod reference arc length $S$ [{Lu}]"
    _curves(a1, data["S"], [(data["N3"], BIROD, "birod $N_3$"), (data["n3_minus"], MINUS, "minus rod $n_3^-$"),
                            (data["n3_plus"], PLUS, "plus rod $n_3^+$")],
            xlabel, f"tension [{Fu}]", r"Tensions, $N_3 = n_3^+ + n_3^-$ (3.26)")
    _curves(a2, data["S"], [(data["m"], BIROD, "birod $M_2$"), (data["m2_minus"], MINUS, "minus rod $m_2^-$"),
                            (data["m2_plus"], PLUS, "plus rod $m_2^+$")],
            xlabel, f"bending moment [{Fu} {Lu}]", "Moments (3.27)")
    return _save(fig, out_dir, "stresses.png", f"{name}: stresses, status {result.status}")


def draw_shape3d(ax, data: dict, length_unit: str, spokes: int = 24) -> None:
    """Both sub-rod centrelines in 3D with `spokes` chords r^- -> r^+ (as in Figs 17-18)."""
    ax.plot(data["x_minus"], data["y_minus"], data["z_minus"], label="minus rod", **MINUS)
    ax.plot(data["x_plus"], data["y_plus"], data["z_plus"], label="plus rod", **PLUS)
    m = len(data["x_minus"])
    for i in range(0, m, max(1, m // max(spokes, 1))):
        ax.plot([data["x_minus"][i], data["x_plus"][i]], [data["y_minus"][i], data["y_plus"][i]],
                [data["z_minus"][i], data["z_plus"][i]], color="0.6", lw=0.6)
    import numpy as np

    P = np.array([np.concatenate([data[f"{c}_minus"], data[f"{c}_plus"]]) for c in "xyz"])
    mid, half = 0.5 * (P.max(axis=1) + P.min(axis=1)), 0.5 * np.ptp(P, axis=1).max()
    for (lo, hi), f in zip(zip(mid - half, mid + half), (ax.set_xlim, ax.set_ylim, ax.set_zlim)):
        f(lo, hi)  # one scale on every axis, centred on the shape
    for c, f in zip("xyz", (ax.set_xlabel, ax.set_ylabel, ax.set_zlabel)):
        f(f"${c}$ [{length_unit}]")
    ax.legend(fontsize="small")


def _shape3d(problem, result, data, out_dir):
    """shape3d.png: both sub-rods and spokes."""
    Lu, _ = _units(problem)
    fig = plt.figure(figsize=(6, 6))
    draw_shape3d(fig.add_subplot(projection="3d"), data, Lu)
    return _save(fig, out_dir, "shape3d.png", f"{problem.scene.name}: 3D birod, status {result.status}")


def _theta(problem, result, data, out_dir):
    """theta.png: theta and U along s0."""
    Lu, _ = _units(problem)
    name = problem.scene.name
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    xlabel = f"initial arc length $S_0^-$ [{Lu}]"
    _curves(a1, data["s0"], [(data["theta"], BIROD, r"$\theta$")], xlabel, r"$\theta$ [rad]",
            r"Angle between the sub-rods' tangents (3.19)")
    _curves(a2, data["s0"], [(data["U"], BIROD, r"$\mathcal{U}$")], xlabel, f"[1/{Lu}]",
            "Bending about the chord (6.28)")
    return _save(fig, out_dir, "theta.png", f"{name}: theta, U, status {result.status}")


def plot_branches(problem, branches, out_dir: Path) -> list[str]:
    """branches.png: V(theta) (7.1) with each branch's theta range, and theta(s0) per branch."""
    import numpy as np

    th = np.linspace(-np.pi, np.pi, 721)
    V = problem.spec.branches.potential(problem.model, th)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
    a1.plot(th, V, "k-")
    a1.set_xlabel(r"$\theta$ [rad]")
    a1.set_ylabel(r"$V(\theta)$ (shifted to min 0)")
    a1.set_title("Potential (7.1) from the sub-rods' energy")
    for i, b in enumerate(branches):
        if b.result is None or not b.result.success:
            continue
        d = problem.samples(b.result, 201)
        label = b.row()["branch"] + ("" if b.k else f" ({b.handedness})")
        a2.plot(d["s0"], d["theta"], label=label)
        a1.plot([b.theta_min, b.theta_max], [V.max() * (0.05 + 0.9 * i / max(len(branches), 1))] * 2, lw=3)
    Lu, _ = _units(problem)
    a2.set_xlabel(f"initial arc length $S_0^-$ [{Lu}]")
    a2.set_ylabel(r"$\theta$ [rad]")
    a2.set_title("Unloaded branches")
    a2.legend(fontsize="x-small", ncol=2)
    return _save(fig, out_dir, "branches.png", f"{problem.scene.name}: all unloaded branches")


# the figures a model may declare (ModelSpec.figures), by name
FIGURES = {"tensions": _tensions, "shape": _shape, "stresses": _stresses, "shape3d": _shape3d, "theta": _theta}
