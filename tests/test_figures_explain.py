"""Issue 23, "figures that explain themselves": each figure is built through the code path the CLI
uses (the command in-process, or the figure function it calls) and read back from its matplotlib
axes: tick labels, axis labels, legend entries, line data, inset axes."""
import math
import warnings

import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.cli import main
from birod_ocp.post import plots
from birod_ocp.post.eigenmodes import plot_eigenmodes
from birod_ocp.sweep.plot import plot_bifurcation
from birod_ocp.sweep.records import Step

from examples_loader import ROOT

CFG = ROOT / "configs"


@pytest.fixture
def figures(monkeypatch):
    """{file name: Figure} of every figure written (post/plots.save_figure's atomic write)."""
    seen = {}
    real = plots.atomic_figure

    def capture(fig, path, **kw):
        seen[path.name] = fig
        return real(fig, path, **kw)

    monkeypatch.setattr(plots, "atomic_figure", capture)
    return seen


def _visible_ticks(fig, axis):
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    lo, hi = sorted(axis.axes.get_xlim() if axis is axis.axes.xaxis else axis.axes.get_ylim())
    ticks = [t for t in axis.get_major_ticks() if lo <= t.get_loc() <= hi and t.label1.get_text()]
    return [(t.get_loc(), t.label1.get_text(), t.label1.get_window_extent(r)) for t in ticks]


def _number(text: str) -> float:
    return float(text.replace("−", "-"))


def _assert_readable(fig, axis, power: int = 0):
    """Tick labels short (<= 6 characters), distinct, not overlapping, and each the number at its
    tick divided by 10^power (the factor written in the axis label)."""
    ticks = _visible_ticks(fig, axis)
    assert len(ticks) >= 2
    texts = [t for _, t, _ in ticks]
    assert len(set(texts)) == len(texts) and all(len(t) <= 6 for t in texts), texts
    boxes = [b for _, _, b in ticks]
    for a, b in zip(boxes, boxes[1:]):
        assert not a.overlaps(b), texts
    for loc, text, _ in ticks:
        assert _number(text) * 10.0 ** power == pytest.approx(loc, rel=1e-9, abs=1e-12 * 10.0 ** power)


# -- atlas.png ----------------------------------------------------------------------------------
def test_atlas_curves_have_readable_ticks_units_and_components(tmp_path, figures):
    """Was: x ticks '5000075000100000...' run together, labels without units, and
    `end_position` (a 2-vector) an empty all-NaN panel."""
    out = tmp_path / "a"
    assert main(["atlas", str(CFG / "atlas-bimetal.yaml"), "--grid", "growth.time=50000:200000:6", "--workers", "0",
                 "--quantities", "end_position,beta", "--out", str(out)]) == 0
    header = (out / "atlas.csv").read_text().splitlines()[0].split(",")
    assert "end_position.0" in header and "end_position.1" in header and "end_position" not in header
    fig = figures["atlas.png"]
    axes = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in axes] == ["end_position.0", "end_position.1", "beta"]
    for ax in axes:
        assert ax.get_xlabel() == "growth.time [×10³ K]"  # thermal growth: t is the temperature change
        _assert_readable(fig, ax.xaxis, power=3)
    assert [ax.get_ylabel() for ax in axes] == ["end_position.0 [mm]", "end_position.1 [mm]", "beta [-]"]
    # the components drawn are the end position of an independent solve at one grid value
    sc = load_scenes(str(CFG / "atlas-bimetal.yaml"), overrides=["growth.time=110000.0"])[0]
    end = Problem(sc).solve().summary["end_position"]
    for ax, ref in zip(axes, end):
        x, y = ax.lines[0].get_data()
        assert y[list(x).index(110000.0)] == pytest.approx(ref, rel=1e-6, abs=1e-9)  # same NLP, warm vs cold


def test_atlas_map_labels_every_axis_and_colourbar(tmp_path, figures):
    out = tmp_path / "m"
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # was: 'All-NaN slice' for a quantity without values
        assert main(["atlas", str(CFG / "atlas-bimetal.yaml"), "--grid", "r=0.2:5:3:log",
                     "growth.time=50000:200000:3", "--workers", "0", "--quantities",
                     "reference_curvature_uhat2.mean,bogus", "--out", str(out)]) == 0
    fig = figures["atlas.png"]
    ax, bar = fig.axes[0], fig.axes[1]
    assert ax.get_title() == "reference_curvature_uhat2.mean" and len(fig.axes) == 2  # 'bogus': no panel
    assert ax.get_xscale() == "log" and ax.get_xlabel() == "r"  # a named symbol: no unit known
    assert ax.get_ylabel() == "growth.time [×10³ K]"
    assert bar.get_ylabel() == "reference_curvature_uhat2.mean [1/mm]"
    _assert_readable(fig, ax.xaxis)
    _assert_readable(fig, ax.yaxis, power=3)


# -- eigenmodes.png -----------------------------------------------------------------------------
def test_eigenmodes_draw_round_off_flat(tmp_path, figures):
    """The clamped-clamped column beyond buckling: its lowest mode moves y and theta; x moves by
    round-off (~1e-19), which was stretched over the whole panel."""
    sc = load_scenes(str(CFG / "sweep-buckling.yaml"), overrides=["growth.time=4.0"])[0]
    prob = Problem(sc)
    res = prob.solve()
    assert res.stability["index"] == 1
    assert plot_eigenmodes(prob, res, tmp_path) == ["eigenmodes.png"]
    panels = {ax.get_title(): ax for ax in figures["eigenmodes.png"].axes if ax.get_visible()}
    dx = panels["δx"]
    assert np.abs(dx.lines[0].get_ydata()).max() < 1e-12
    assert dx.get_ylim() == pytest.approx((-0.1, 0.1))  # 0 +- 10 % of the modes' normalisation (max 1)
    lo, hi = panels["δtheta"].get_ylim()
    assert hi - lo > 1.0  # a real mode keeps its autoscaled range (normalised to max |mode| = 1)


# -- design figures -----------------------------------------------------------------------------
def test_design_figures_units_targets_and_profile_range(tmp_path, figures):
    out = tmp_path / "d"
    assert main(["design", str(CFG / "design-growth-profile.yaml"), "--out", str(out)]) == 0
    shape = figures["design_shape.png"].axes[0]
    assert shape.get_xlabel() == "x [m]" and shape.get_ylabel() == "y [m]"
    # the achieved uhat2 against the scene's target -0.5, -1.0, -1.5, -0.75 on the four quarters
    ax = figures["design_targets.png"].axes[0]
    assert ax.get_xlabel() == "initial arc length s0 [m]" and ax.get_ylabel() == "uhat2 [1/m]"
    lines = {line.get_label(): line for line in ax.lines}
    s0, target = lines["target"].get_data()
    ref = np.select([s0 < 0.25, s0 < 0.5, s0 < 0.75], [-0.5, -1.0, -1.5], -0.75)
    away = np.abs(((s0 + 0.125) % 0.25) - 0.125) > 0.01  # not at a jump
    assert np.abs(target - ref)[away].max() < 1e-12
    s0a, achieved = lines["achieved uhat2"].get_data()
    assert np.abs(achieved - ref)[away].max() < 1e-6  # objective ~1e-26: the target is met
    assert "start uhat2" in lines
    # profiles: a y label, and the range fitted to the designed values (steps of ~3 % visible)
    prof = figures["design_profiles.png"].axes[0]
    assert prof.get_ylabel() == "growth.plus.stretch [-]"
    designed = [p for p in prof.patches if p.get_label() == "growth.plus.stretch (designed)"][0]
    vals = designed.get_data().values
    lo, hi = prof.get_ylim()
    assert lo <= min(vals.min(), 1.0) and hi >= vals.max()  # the start (1.0) and the design in view
    assert np.abs(np.diff(vals)).min() / (hi - lo) > 0.1  # was 0-1.1: a 3 % step spanned 3 % of the axis


# -- bifurcation.png ----------------------------------------------------------------------------
def _step(i, branch, lam, val, index, milestone=True):
    return Step(index=i, branch=branch, parameter=lam, milestone=milestone, status="success", success=True,
                iterations=2, max_residual=1e-12, solution_norm=1.0,
                summary={"theta": {"mean": val}, "stability": {"index": index}})


def _pitchfork():
    """A straight branch 0 (theta 0) on [1, 5] losing stability at 3.73 and then at 7 more branch
    points within 1 % of the range (3.73 ... 3.77), two buckled branches; every step a milestone."""
    lam = np.linspace(1.0, 5.0, 41)
    steps = [_step(i, 0, float(x), 0.0, 0 if x < 3.73 else 1) for i, x in enumerate(lam)]
    n = len(steps)
    for b, sign in ((1, 1.0), (2, -1.0)):
        for j, x in enumerate(lam[lam > 3.73]):
            steps.append(_step(n, b, float(x), sign * 0.4 * math.sqrt(x - 3.73), 0, milestone=False))
            n += 1
    bps = np.linspace(3.73, 3.77, 8)
    at = [int(np.searchsorted(lam, p)) for p in bps]
    events = [{"type": "branch_point", "branch": 0, "step": a, "parameter": float(p),
               "summary": {"theta": {"mean": 0.0}}} for a, p in zip(at, bps)]
    return steps, events


class _Spec:
    over, method, quantity = "growth.time", "natural", "theta.mean"


def test_bifurcation_legend_explains_every_mark_and_crowded_events_get_an_inset(tmp_path, figures):
    steps, events = _pitchfork()
    plot_bifurcation(steps, events, _Spec(), tmp_path / "bifurcation.png")
    fig = figures["bifurcation.png"]
    ax = fig.axes[0]
    legend = {t.get_text(): h for t, h in zip(ax.get_legend().get_texts(), ax.get_legend().legend_handles)}
    named = {(h.get_marker(), h.get_linestyle()) for h in legend.values()}
    for line in ax.lines:  # every marker drawn has its entry in the legend (was: grey milestone squares)
        if line.get_marker() not in ("None", None, "") and len(line.get_xdata()):
            assert any(line.get_marker() == m for m, _ in named), line.get_marker()
    assert {"computed steps", "branch point", "unstable (index > 0)"} <= set(legend)
    dashed = [line for line in ax.lines if line.get_linestyle() == "--" and len(line.get_xdata()) > 1]
    assert dashed and min(line.get_xdata().min() for line in dashed) == pytest.approx(3.73, abs=0.1)
    # the 8 branch points (1 % of the range) in a zoom inset showing all of them, apart
    (inset,) = ax.child_axes
    lo, hi = inset.get_xlim()
    assert lo < 3.73 and hi > 3.77 and (hi - lo) < 0.05 * 4.0
    rings = [line for line in inset.lines if line.get_marker() == "o"]
    assert sorted(float(line.get_xdata()[0]) for line in rings) == pytest.approx(list(np.linspace(3.73, 3.77, 8)))
    box = ax.transAxes.inverted().transform(inset.get_window_extent().get_points())
    assert box[1, 0] <= 1.0 and box[1, 1] <= 1.0  # inside the main axes
    assert not ax.get_legend().get_window_extent().overlaps(inset.get_window_extent())


def test_bifurcation_without_crowding_has_no_inset(tmp_path, figures):
    steps, events = _pitchfork()
    plot_bifurcation(steps, events[:1], _Spec(), tmp_path / "bifurcation.png")
    assert figures["bifurcation.png"].axes[0].child_axes == []


# -- stresses.png, curvature.png, shape.png -----------------------------------------------------
def _planar(name, overrides=()):
    sc = load_scenes(str(CFG / name), overrides=list(overrides))[0]
    prob = Problem(sc)
    res = prob.solve()
    assert res.success
    return prob, res, prob.samples(res, 401)


def test_resultants_named_and_curvature_figure(tmp_path, figures):
    prob, res, data = _planar("cantilever-large-deflection.yaml")
    written = plots.plot_result(prob, res, data, tmp_path)
    assert "curvature.png" in written and (tmp_path / "curvature.png").is_file()
    a1, a2 = figures["stresses.png"].axes
    assert a1.get_title().startswith("Tension resultants") and a2.get_title().startswith("Moment resultants")
    assert a1.get_ylabel() == "tension resultant [N]" and a2.get_ylabel() == "bending moment resultant [N m]"
    c1, c2 = figures["curvature.png"].axes
    lines = {line.get_label(): line for line in c1.lines}
    assert set(lines) == {"actual u₂", "intrinsic û₂"} and c1.get_ylabel() == "curvature [1/m]"
    S, u2 = lines["actual u₂"].get_data()
    # u2 = d theta / dS, independently by second-order differences of the sampled theta (h = L/400:
    # error ~ h^2 |u2'''| / 6 < 1e-5 on this smooth cantilever, 2e-4 leaves room for the ends)
    assert np.abs(u2 - np.gradient(data["theta"], S, edge_order=2)).max() < 2e-4 * np.abs(u2).max()
    assert np.array_equal(lines["intrinsic û₂"].get_ydata(), data["uhat2"])
    assert np.allclose(c2.lines[0].get_ydata(), data["u2"] - data["uhat2"], rtol=0, atol=1e-15)


def _gap_px(ax, name_a, name_b):
    la, lb = ({line.get_label(): line for line in ax.lines}[n] for n in (name_a, name_b))
    pa = ax.transData.transform(np.column_stack(la.get_data()))
    pb = ax.transData.transform(np.column_stack(lb.get_data()))
    return np.median(np.hypot(*(pa - pb).T))


def test_shape_exaggerates_automatically_and_says_so(tmp_path, figures):
    """Timoshenko's strip: a = 0.4 mm on a 100 mm strip, 2 px on the figure: both layers drew as
    one line. Automatic: x5 (6 px at least), named in the title and legend; an explicit K is kept."""
    prob, res, data = _planar("timoshenko-bimetal.yaml")
    plots.plot_result(prob, res, data, tmp_path)  # exaggerate=None: automatic
    ax = figures["shape.png"].axes[0]
    figures["shape.png"].canvas.draw()
    assert "×5" in ax.get_title() and "auto" in ax.get_title()
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "plus rod (separation x5)" in legend
    assert _gap_px(ax, "minus rod (separation x5)", "plus rod (separation x5)") >= plots.MIN_SEPARATION_PX
    y_plus = [line for line in ax.lines if line.get_label().startswith("plus rod")][0].get_ydata()
    assert np.allclose(y_plus - data["y"], 5.0 * (data["y_plus"] - data["y"]), rtol=1e-12, atol=1e-12)
    figures.clear()
    plots.plot_result(prob, res, data, tmp_path, exaggerate=1.0)  # given: the true geometry, no note
    ax = figures["shape.png"].axes[0]
    assert ax.get_title() == "" and "plus rod" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_shape_of_a_visible_separation_is_not_exaggerated(tmp_path, figures):
    prob, res, data = _planar("cantilever-large-deflection.yaml")
    k, px = plots.auto_exaggeration(data, (600.0, 470.0))
    assert k == 1.0 and px >= plots.MIN_SEPARATION_PX
    plots.plot_result(prob, res, data, tmp_path)
    assert figures["shape.png"].axes[0].get_title() == ""
