"""Figures for solved scenes (headless: the Agg backend).

`FIGURES[name](problem, result, data, out_dir, opts)` writes one figure from the sampled
solution `data` (`Problem.samples`) and returns its file names; a model declares the figures it
offers (ModelSpec.figures, models/registry.py). `draw_shape` is shared with the examples, which
compose their own figures from it.

Cost (issues 15, 26): this module is the figures' importer of matplotlib, and it is imported only
where a figure is drawn (post/output.py with figures on, the figure modules of sweeps, atlases,
eigenmodes, studies), so `birod validate` and `solve --no-plots` load no matplotlib. The CLI's
figures are `matplotlib.figure.Figure`s on an Agg canvas (no pyplot, no backend selection) at
their output dpi, laid out by fixed margins (`LAYOUTS`) instead of `tight_layout` (a second
text-layout pass, ~0.1 s per figure), with plain-text (Unicode) symbols: mathtext's parser costs
~0.1 s on its first label, so it is kept only for a glyph the default font lacks (the
calligraphic U of theta.png). `plt` (pyplot with the Agg backend) is importable from here for the
examples and the sweep frames.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .safewrite import save_figure as atomic_figure

__all__ = ["plot_result", "auto_exaggeration", "draw_shape", "draw_shape3d", "plot_branches", "new_figure",
           "save_figure"]

DPI = 120  # the figures' output resolution (the figure is created at it: no dpi switch in savefig)

# fixed margins per figure shape (fractions of the figure), from tight_layout's choice on the
# model figures (left 0.079-0.131, bottom 0.117-0.236, top 0.82-0.92) with room for wider tick
# labels; the legends sit below the axes (legend_below), inside `bottom`
LAYOUTS = {
    "pair": dict(left=0.08, right=0.985, bottom=0.24, top=0.82, wspace=0.24),  # 10 x 4, two panels
    "shape": dict(left=0.14, right=0.975, bottom=0.11, top=0.9),  # 6 x 5, equal aspect
    "shape3d": dict(left=0.02, right=0.95, bottom=0.03, top=0.92),  # 6 x 6, 3D axes
    "branches": dict(left=0.07, right=0.8, bottom=0.12, top=0.84, wspace=0.3),  # 11 x 4.5, legend right
}


def __getattr__(name):
    """`plt`: pyplot on the Agg backend, imported on first use (PEP 562)."""
    if name == "plt":
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        return plt
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def new_figure(figsize, layout: str | None = None, dpi: int = DPI):
    """A matplotlib Figure on an Agg canvas (not registered with pyplot: nothing to close) with
    the fixed margins LAYOUTS[layout]."""
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    if layout is not None:
        fig.subplots_adjust(**LAYOUTS[layout])
    return fig

# one style per curve family, shared by every figure: birod, minus rod, plus rod
BIROD, MINUS, PLUS = dict(color="k", ls="-"), dict(color="b", ls="--"), dict(color="r", ls="-.")
INTRINSIC = dict(color="g", ls=":", lw=2.0)  # a reference (intrinsic) quantity against its actual one


def plot_result(problem, result, data: dict, out_dir: Path, title: str | None = None,
                exaggerate: float | None = None) -> list[str]:
    """title: the scene label of the figures (default the scene name); exaggerate: the sub-rods'
    distance from the centreline drawn K times larger in shape figures (K = 1: true geometry;
    None: chosen by shape.png when the true separation is below what the figure can show)."""
    opts = PlotOptions(title or problem.scene.name, None if exaggerate is None else float(exaggerate))
    return [f for name in problem.spec.figures for f in FIGURES[name](problem, result, data, Path(out_dir), opts)]


@dataclass(frozen=True)
class PlotOptions:
    """name: the scene label in titles (a branch: 'scene, helix-0-left'); exaggerate: K of
    draw_shape / draw_shape3d (None: automatic in shape.png, auto_exaggeration; 1 elsewhere)."""
    name: str
    exaggerate: float | None = None


# -- shared helpers ------------------------------------------------------------------------------
def _units(problem) -> tuple[str, str]:
    """(length, force) labels of the scene."""
    u = problem.scene.data["units"]
    return u["length"], u["force"]


def _curves(ax, x, curves, xlabel: str, ylabel: str, title: str, scale: float = 1.0) -> None:
    """Plot (y, style, label) curves against x on ax, with labels, title and a legend below the
    axes (clear of the data); y-limits from the physical `scale` when the curves are constant."""
    for y, style, label in curves:
        ax.plot(x, y, label=label, **style)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, y=1.0)  # where matplotlib's auto placement puts it (no axis on top), without its pass
    physical_ylim(ax, [y for y, _, _ in curves], scale)
    legend_below(ax, len(curves))


def legend_below(ax, n: int, fontsize="small") -> None:
    """The legend under the axes, one row (it never covers a curve)."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=min(max(n, 1), 4), fontsize=fontsize,
              frameon=False)


def physical_ylim(ax, ys, scale: float = 1.0, rel: float = 1e-9) -> tuple | None:
    """Constant or zero signals shown as constant: when the curves' spread is below rel x their
    magnitude (round-off, e.g. theta = 1.266103673 +- 1e-16), the y-limits are the mean +- 10 % of
    the physical scale max(|mean|, scale) (scale: the quantity's physical magnitude, e.g. 1 rad,
    the loads), and matplotlib's offset notation is off. Returns the limits set (or None)."""
    import numpy as np

    y = np.concatenate([np.ravel(np.asarray(v, float)) for v in ys])
    y = y[np.isfinite(y)]
    ax.ticklabel_format(axis="y", useOffset=False)
    if y.size == 0:
        return None
    mag = max(float(np.abs(y).max()), float(scale))
    if np.ptp(y) > rel * mag:
        return None
    mid = float(np.mean(y))
    half = 0.1 * max(abs(mid), float(scale))
    ax.set_ylim(mid - half, mid + half)
    return mid - half, mid + half


def save_figure(fig, path, dpi: int = DPI, tight: bool = True) -> Path:
    """Lay out (tight=False: keep the figure's own subplots_adjust), write and close a figure (the
    CLI's plots and the examples); returns the path. A figure of pyplot is closed there."""
    import sys

    if tight:
        fig.tight_layout()
    atomic_figure(fig, path, dpi="figure" if fig.dpi == dpi else dpi)  # post/safewrite.py
    plt = sys.modules.get("matplotlib.pyplot")  # a pyplot figure is registered: release it
    if plt is not None and getattr(fig.canvas, "manager", None) is not None:
        plt.close(fig)
    return Path(path)


def _save(fig, out_dir: Path, name: str, title: str) -> list[str]:
    """The CLI's figures: suptitle, fixed layout (new_figure), written at the figure's dpi."""
    fig.suptitle(title)
    save_figure(fig, Path(out_dir) / name, tight=False)
    return [name]


def _scale(problem, name: str, default: float = 1.0) -> float:
    """The model's physical scale of state `name` (its NLP scaling), else `default`."""
    names, sc = problem.bvp.x_names, problem.bvp.x_scale
    return float(sc[names.index(name)]) if sc is not None and name in names else default


def _separated(data: dict, rod: str, centre: tuple, k: float, coords="xy"):
    """A sub-rod's coordinates with its offset from the centreline drawn k times larger."""
    return [centre[i] + k * (data[f"{c}_{rod}"] - centre[i]) for i, c in enumerate(coords)]


def draw_shape(ax, data: dict, length_unit: str, label: str = "", legend: bool = True,
               exaggerate: float | None = None) -> None:
    """The birod centreline and both sub-rod centrelines r -+ (3.16) on ax, equal aspect.

    data: samples with x, y, x_minus, y_minus, x_plus, y_plus (arrays (m,)); the start is
    marked with a dot. `label` prefixes the legend entries (e.g. the value of a swept parameter).
    exaggerate K: the sub-rods drawn at K times their distance from the centreline (a << L).
    """
    k = 1.0 if exaggerate is None else float(exaggerate)
    pre = f"{label}: " if label else ""
    sep = f" (separation x{k:g})" if k != 1 else ""
    ax.plot(data["x"], data["y"], label=f"{pre}birod centreline", **BIROD)
    xm, ym = _separated(data, "minus", (data["x"], data["y"]), k)
    xp, yp = _separated(data, "plus", (data["x"], data["y"]), k)
    ax.plot(xm, ym, label=f"{pre}minus rod{sep}", lw=0.9, **MINUS)
    ax.plot(xp, yp, label=f"{pre}plus rod{sep}", lw=0.9, **PLUS)
    ax.plot(data["x"][:1], data["y"][:1], "ko", ms=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x [{length_unit}]")
    ax.set_ylabel(f"y [{length_unit}]")
    if legend:
        ax.legend(fontsize="small")


# -- models --------------------------------------------------------------------------------------
def _tensions(problem, result, data, out_dir, opts):
    """line.png: tensions (4.4) and stretches (4.2) of the birod and both sub-rods along S0-."""
    Lu, Fu = _units(problem)
    fig = new_figure((10, 4), "pair")
    a1, a2 = fig.subplots(1, 2)
    xlabel = f"initial arc length S₀⁻ [{Lu}]"
    _curves(a1, data["s0"], [(data["N3"], BIROD, "birod N₃"), (data["n3_minus"], MINUS, "minus rod n₃⁻"),
                             (data["n3_plus"], PLUS, "plus rod n₃⁺")],
            xlabel, f"tension [{Fu}]", "Tensions (4.4)", scale=_scale(problem, "N3"))
    _curves(a2, data["s0"], [(data["alpha"], BIROD, "birod α"), (data["alpha_minus"], MINUS, "α⁻"),
                             (data["alpha_plus"], PLUS, "α⁺")],
            xlabel, "elastic stretch [-]", "Stretches (4.2)", scale=1.0)
    return _save(fig, out_dir, "line.png", f"{opts.name}: line birod, status {result.status}")


MIN_SEPARATION_PX = 6.0  # two sub-rod lines (0.9 pt = 1.5 px wide at DPI) closer than this read as one
_NICE = (1.0, 2.0, 5.0)


def auto_exaggeration(data: dict, axes_px: tuple[float, float]) -> tuple[float, float]:
    """(K, separation in pixels at K = 1): the smallest K of 1, 2, 5, 10, 20, ... that draws the
    sub-rods at least MIN_SEPARATION_PX apart on equal-aspect axes of axes_px (width, height)
    pixels showing the shape (with matplotlib's 5 % margins); K = 1 when they already are.

    data: samples with x, y, x_minus, y_minus, x_plus, y_plus (arrays (m,)); the separation is
    the median distance |r+ - r-| (the attachment distance a when the glue is rigid)."""
    import numpy as np

    sep = float(np.median(np.hypot(data["x_plus"] - data["x_minus"], data["y_plus"] - data["y_minus"])))
    xs = np.concatenate([data[k] for k in ("x", "x_minus", "x_plus")])
    ys = np.concatenate([data[k] for k in ("y", "y_minus", "y_plus")])
    per_px = max(1.1 * np.ptp(xs) / axes_px[0], 1.1 * np.ptp(ys) / axes_px[1], 1e-300)  # data units per pixel
    px = sep / per_px
    if px >= MIN_SEPARATION_PX or sep <= 0.0:
        return 1.0, px
    need = MIN_SEPARATION_PX / px
    decade = 10.0 ** np.floor(np.log10(need))
    return float(next(n * decade for n in (*_NICE, 10.0) if n * decade >= need)), px


def _shape(problem, result, data, out_dir, opts):
    """shape.png: the planar centrelines (3.16); the sub-rods' separation exaggerated (and said so
    above the axes) when the true one is below the figure's resolution, unless K was given."""
    Lu, _ = _units(problem)
    fig = new_figure((6, 5), "shape")
    ax = fig.subplots()
    k = opts.exaggerate
    if k is None:
        box = ax.get_position()
        k, px = auto_exaggeration(data, (box.width * fig.bbox.width, box.height * fig.bbox.height))
        if k != 1.0:
            ax.set_title(f"sub-rods drawn ×{k:g} farther apart (auto: true gap {px:.1f} px)", fontsize="small")
    elif k != 1.0:
        ax.set_title(f"sub-rods drawn ×{k:g} farther apart (--exaggerate {k:g})", fontsize="small")
    draw_shape(ax, data, Lu, exaggerate=k)
    return _save(fig, out_dir, "shape.png", f"{opts.name}: planar birod, status {result.status}")


def _stresses(problem, result, data, out_dir, opts):
    """stresses.png: the stress resultants, tensions (3.26) and moments (3.27), vs S (forces and
    moments over the cross-section: N and N mm in mm/N units, not stresses)."""
    Lu, Fu = _units(problem)
    name = opts.name
    fig = new_figure((10, 4), "pair")
    a1, a2 = fig.subplots(1, 2)
    xlabel = f"birod reference arc length S [{Lu}]"
    _curves(a1, data["S"], [(data["N3"], BIROD, "birod N₃"), (data["n3_minus"], MINUS, "minus rod n₃⁻"),
                            (data["n3_plus"], PLUS, "plus rod n₃⁺")],
            xlabel, f"tension resultant [{Fu}]", "Tension resultants, N₃ = n₃⁺ + n₃⁻ (3.26)",
            scale=_scale(problem, "nx"))
    _curves(a2, data["S"], [(data["m"], BIROD, "birod M₂"), (data["m2_minus"], MINUS, "minus rod m₂⁻"),
                            (data["m2_plus"], PLUS, "plus rod m₂⁺")],
            xlabel, f"bending moment resultant [{Fu} {Lu}]", "Moment resultants (3.27)", scale=_scale(problem, "m"))
    return _save(fig, out_dir, "stresses.png", f"{name}: stress resultants (force, moment), status {result.status}")


def _curvature(problem, result, data, out_dir, opts):
    """curvature.png: the birod's actual curvature u2 against its intrinsic (reference) curvature
    û2 along S, and the elastic part u2 - û2 (what the bending moment resists)."""
    Lu, _ = _units(problem)
    fig = new_figure((10, 4), "pair")
    a1, a2 = fig.subplots(1, 2)
    xlabel = f"birod reference arc length S [{Lu}]"
    scale = 1.0 / float(problem.scene.data["rods"]["minus"]["length"])  # one turn per length: 1/L0
    _curves(a1, data["S"], [(data["u2"], BIROD, "actual u₂"), (data["uhat2"], INTRINSIC, "intrinsic û₂")],
            xlabel, f"curvature [1/{Lu}]", "Actual and intrinsic curvature (birod)", scale=scale)
    _curves(a2, data["S"], [(data["u2"] - data["uhat2"], BIROD, "u₂ − û₂")], xlabel, f"curvature [1/{Lu}]",
            "Elastic bending, u₂ − û₂", scale=scale)
    for ax in (a1, a2):  # curvatures in 1/mm are small: 1e-3 at the axis' top, short tick labels
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3), useOffset=False)
    return _save(fig, out_dir, "curvature.png", f"{opts.name}: curvature, status {result.status}")


def draw_shape3d(ax, data: dict, length_unit: str, spokes: int = 24, exaggerate: float | None = None) -> None:
    """Both sub-rod centrelines in 3D with `spokes` chords r^- -> r^+ (as in Figs 17-18);
    exaggerate K: both rods drawn K times farther from their midline (r^- + r^+)/2."""
    import numpy as np

    k = 1.0 if exaggerate is None else float(exaggerate)
    mid = tuple(0.5 * (np.asarray(data[f"{c}_minus"]) + np.asarray(data[f"{c}_plus"])) for c in "xyz")
    rm, rp = _separated(data, "minus", mid, k, "xyz"), _separated(data, "plus", mid, k, "xyz")
    sep = f" (separation x{k:g})" if k != 1 else ""
    ax.plot(*rm, label=f"minus rod{sep}", **MINUS)
    ax.plot(*rp, label=f"plus rod{sep}", **PLUS)
    m = len(data["x_minus"])
    for i in range(0, m, max(1, m // max(spokes, 1))):
        ax.plot([rm[0][i], rp[0][i]], [rm[1][i], rp[1][i]], [rm[2][i], rp[2][i]], color="0.6", lw=0.6)

    P = np.array([np.concatenate([a, b]) for a, b in zip(rm, rp)])
    mid, half = 0.5 * (P.max(axis=1) + P.min(axis=1)), 0.5 * np.ptp(P, axis=1).max()
    for (lo, hi), f in zip(zip(mid - half, mid + half), (ax.set_xlim, ax.set_ylim, ax.set_zlim)):
        f(lo, hi)  # one scale on every axis, centred on the shape
    for c, f in zip("xyz", (ax.set_xlabel, ax.set_ylabel, ax.set_zlabel)):
        f(f"{c} [{length_unit}]")
    ax.legend(fontsize="small")


def _shape3d(problem, result, data, out_dir, opts):
    """shape3d.png: both sub-rods and spokes."""
    Lu, _ = _units(problem)
    fig = new_figure((6, 6), "shape3d")
    draw_shape3d(fig.add_subplot(projection="3d"), data, Lu, exaggerate=opts.exaggerate)
    return _save(fig, out_dir, "shape3d.png", f"{opts.name}: 3D birod, status {result.status}")


def _theta(problem, result, data, out_dir, opts):
    """theta.png: theta and U along s0."""
    Lu, _ = _units(problem)
    name = opts.name
    fig = new_figure((10, 4), "pair")
    a1, a2 = fig.subplots(1, 2)
    xlabel = f"initial arc length S₀⁻ [{Lu}]"
    _curves(a1, data["s0"], [(data["theta"], BIROD, "θ")], xlabel, "θ [rad]",
            r"Angle between the sub-rods' tangents (3.19)", scale=1.0)  # 1 rad
    L0 = float(problem.scene.data["rods"]["minus"]["length"])
    _curves(a2, data["s0"], [(data["U"], BIROD, r"$\mathcal{U}$")], xlabel, rf"$\mathcal{{U}}$ [1/{Lu}]",
            "Bending about the chord (6.28)", scale=1.0 / L0)  # one turn per length: 1/L0
    return _save(fig, out_dir, "theta.png", f"{name}: theta, U, status {result.status}")


def plot_branches(problem, branches, out_dir: Path) -> list[str]:
    """branches.png: V(theta) (7.1) with each branch's theta range, and theta(s0) per branch."""
    import numpy as np

    th = np.linspace(-np.pi, np.pi, 721)
    V = problem.spec.branches.potential(problem.model, th)
    fig = new_figure((11, 4.5), "branches")
    a1, a2 = fig.subplots(1, 2)
    a1.plot(th, V, "k-")
    a1.set_xlabel("θ [rad]")
    Lu, Fu = _units(problem)
    a1.set_ylabel(f"V(θ) [{Fu}] (energy per unit length, min 0)")
    a1.set_title("Potential (7.1) from the sub-rods' energy", y=1.0)  # as _curves
    for i, b in enumerate(branches):
        if b.result is None or not b.result.success:
            continue
        d = problem.samples(b.result, 201)
        label = b.row()["branch"] + ("" if b.k else f" ({b.handedness})")
        a2.plot(d["s0"], d["theta"], label=label)
        a1.plot([b.theta_min, b.theta_max], [V.max() * (0.05 + 0.9 * i / max(len(branches), 1))] * 2, lw=3)
    a2.set_xlabel(f"initial arc length S₀⁻ [{Lu}]")
    a2.set_ylabel("θ [rad]")
    a2.set_title("Unloaded branches", y=1.0)
    a2.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return _save(fig, out_dir, "branches.png", f"{problem.scene.name}: all unloaded branches")


# the figures a model may declare (ModelSpec.figures), by name
FIGURES = {"tensions": _tensions, "shape": _shape, "stresses": _stresses, "curvature": _curvature,
           "shape3d": _shape3d, "theta": _theta}
