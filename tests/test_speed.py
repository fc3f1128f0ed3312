"""Issue 15 cost behaviour (not timings): matplotlib is imported only when a figure is drawn, the
CLI's fixed-margin figures keep every label inside the canvas, and post-processing / re-validation
reuse what they built (counted, not timed)."""
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from birod_ocp import Problem
from birod_ocp.cli_common import default_scene_text
from birod_ocp.scene.loader import load_scene_text
from birod_ocp.templates import template_text


def _modules_after(code: str) -> set:
    """The top-level modules imported by `code` run in a fresh interpreter."""
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys\nprint(' '.join(sorted(sys.modules)))"],
                         capture_output=True, text=True, check=True)
    return set(out.stdout.strip().splitlines()[-1].split())


@pytest.mark.parametrize("code", [
    "import birod_ocp",
    "from birod_ocp.post import output",  # the writer imports the figure module (post/plots.py) only for figures
    "from birod_ocp.cli import main\nfrom birod_ocp.templates import template_text\n"
    "import pathlib, tempfile\nf = pathlib.Path(tempfile.mkdtemp()) / 's.yaml'\n"
    "f.write_text(template_text('planar', 'bimetal'))\nassert main(['validate', str(f)]) == 0",
])
def test_matplotlib_not_imported_without_figures(code):
    mods = _modules_after(code)
    assert "birod_ocp" in mods  # the probe ran
    assert not any(m == "matplotlib" or m.startswith("matplotlib.") for m in mods)


def test_no_plots_solve_does_not_import_matplotlib(tmp_path):
    mods = _modules_after(f"from birod_ocp.cli import main\nassert main(['solve', '--no-plots', '--out', "
                          f"{str(tmp_path / 'o')!r}]) == 0")
    assert "matplotlib" not in mods and (tmp_path / "o" / "result.json").exists()


def _captured_figures(monkeypatch, prob, res, tmp_path):
    from birod_ocp.post import plots

    seen = {}
    real = plots.save_figure

    def capture(fig, path, dpi=plots.DPI, tight=True):
        seen[path.name] = fig
        return real(fig, path, dpi=dpi, tight=tight)

    monkeypatch.setattr(plots, "save_figure", capture)
    written = plots.plot_result(prob, res, prob.samples(res, 201), tmp_path)
    assert sorted(written) == sorted(seen)
    return seen


@pytest.mark.parametrize("text", [default_scene_text(), template_text("planar", "bimetal")], ids=["line", "planar"])
def test_fixed_layout_keeps_every_text_on_the_canvas(monkeypatch, tmp_path, text):
    """The fixed margins (plots.LAYOUTS) replace tight_layout: every visible text (titles, axis
    and tick labels, legends) lies inside the figure, the panels do not overlap each other's
    labels, and the PNG has the figure's size x 120 dpi."""
    from PIL import Image

    prob = Problem(load_scene_text(text)[0])
    res = prob.solve()
    for name, fig in _captured_figures(monkeypatch, prob, res, tmp_path).items():
        r = fig.canvas.get_renderer()
        W, H = fig.bbox.width, fig.bbox.height
        assert Image.open(tmp_path / name).size == (round(fig.get_figwidth() * 120), round(fig.get_figheight() * 120))
        boxes = []
        for ax in fig.axes:
            bb = ax.get_tightbbox(r)  # axes + ticks + labels + title + legend
            assert bb.x0 >= -0.5 and bb.y0 >= -0.5 and bb.x1 <= W + 0.5 and bb.y1 <= H + 0.5, (name, bb)
            boxes.append(ax.get_tightbbox(r, for_layout_only=True))
        for i in range(len(boxes)):  # two panels side by side: their label boxes are disjoint
            for j in range(i + 1, len(boxes)):
                assert boxes[i].x1 <= boxes[j].x0 or boxes[j].x1 <= boxes[i].x0, (name, boxes)
        title = fig._suptitle.get_window_extent(r)
        assert title.y1 <= H and all(title.y0 >= ax.get_position().y1 * H for ax in fig.axes)


def test_figures_content(monkeypatch, tmp_path):
    """line.png draws the birod and both sub-rods' tensions (4.4) and stretches (4.2) with their
    legends (the figure content the fixed layout must not change)."""
    prob = Problem(load_scene_text(default_scene_text())[0])
    res = prob.solve()
    fig = _captured_figures(monkeypatch, prob, res, tmp_path)["line.png"]
    a1, a2 = fig.axes
    assert a1.get_title() == "Tensions (4.4)" and a2.get_title() == "Stretches (4.2)"
    legend = [t.get_text() for t in a1.get_legend().get_texts()]
    assert legend == ["birod N₃", "minus rod n₃⁻", "plus rod n₃⁺"]
    assert a1.get_xlabel() == "initial arc length S₀⁻ [m]" and a1.get_ylabel() == "tension [N]"
    texts = [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]
    assert texts and not any("$" in t for t in texts)  # plain text: no mathtext parse (issue 26)
    data = prob.samples(res, 201)
    assert np.array_equal(a1.lines[0].get_ydata(), data["N3"])
    assert np.array_equal(a2.lines[2].get_ydata(), data["alpha_plus"])


PLANAR = template_text("planar", "bimetal")


def test_qr_fallback_built_only_when_lu_fails(monkeypatch):
    """The QR step (Newton's fallback) is not set up for a solve whose LU steps pass their residual
    check; when LU is refused (_kept False: every LU and SuperLU step fails the check) QR solves the same
    system to the same root (both converge to max |g| <= 0.1 tol, so the states agree to the
    conditioning times that: 1e-8 relative is loose). Without the structure cache: each problem
    builds its own Newton Functions (else an earlier test's QR step of the same structure is shared)."""
    monkeypatch.setenv("BIROD_CACHE", "off")
    sc = load_scene_text(PLANAR)[0]
    prob = Problem(sc)
    res = prob.solve()
    nw = prob.solver.newton
    assert res.success and nw.factorisations["lu"] > 0 and nw.factorisations["qr"] == 0
    assert "step_qr" not in nw.parts.__dict__  # the cached_property not evaluated
    prob2 = Problem(sc)
    prob2.solver.newton._kept = lambda *a: False
    res2 = prob2.solve()
    nw2 = prob2.solver.newton
    assert res2.success and nw2.factorisations["qr"] > 0 and "step_qr" in nw2.parts.__dict__
    x, x2 = res.raw["x"], res2.raw["x"]
    assert np.abs(x - x2).max() <= 1e-8 * (1 + np.abs(x).max())


def test_post_processing_functions_built_once():
    """Summaries and guesses of repeated solves (a sweep's steps) reuse the model's CasADi
    Functions: counted by Model.functions_built and the output stack cache."""
    prob = Problem(load_scene_text(PLANAR)[0])
    res = prob.solve()
    built = dict(prob.model.functions_built)
    stacks = set(prob.model.B._out_stacks)
    for _ in range(3):
        prob.model.summary(res)
        prob.model.guess()
        prob.solve(guess=res)
    assert prob.model.functions_built == built and set(prob.model.B._out_stacks) == stacks
    assert {"stiffness_matrix", "reference_E6", "reference_profiles"} <= set(built)
    assert all(n == 1 for n in built.values())


def _error(fn):
    from birod_ocp.errors import SceneError

    try:
        fn()
    except SceneError as exc:
        return str(exc)
    return None


CANTILEVER = (Path(__file__).resolve().parents[1] / "configs" / "cantilever-large-deflection.yaml").read_text()
NAMED = re.sub(r"growth:\n(  .*\n)+", "parameters: {dT: 2.0}\ngrowth: {plus: {stretch: 1 + 0.01*dT}}\n", PLANAR)


@pytest.mark.parametrize("text, params, name, values", [
    (PLANAR, ["attachment.distance"], "attachment.distance", [0.5, -0.1, 0.0, 2.0]),
    (CANTILEVER, ["boundary.end.force[1]"], "boundary.end.force[1]", [0.1, -3.0, 1e300]),
    (CANTILEVER, ["rods.plus.stiffness.bend"], "rods.plus.stiffness.bend", [0.1, -3.0, 0.0]),
    (PLANAR, [], "t", [0.0, 1.0, -1e5, -5.0]),
    (NAMED, [], "dT", [1.0, -200.0, 50.0, -100.0]),
], ids=["distance", "end-force", "stiffness", "time", "named-symbol"])
def test_partial_revalidation_matches_the_full_one(text, params, name, values):
    """Problem.check_values re-validates only the sections that read the changed value; it
    raises exactly the located SceneError (same text) the full re-validation raises, and nothing
    when that passes."""
    prob = Problem(load_scene_text(text)[0], parameters=params)

    import copy

    document = copy.deepcopy(prob.scene._document)
    seen = set()
    for v in values:
        full = _error(lambda: prob.scene.with_values({name: v}))  # the full re-validation, same numbers
        part = _error(lambda: prob.check_values({name: v}))
        assert part == full, (name, v)
        seen.add(full is None)
    assert seen == {True, False}  # both valid and invalid values were exercised
    assert prob.scene._document == document  # the overrides were applied to copies (deep=False)
