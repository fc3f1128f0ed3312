"""Results people can use (issue 18): every branch saved and solvable back, `birod new`
templates that validate, --version, help for every option, progress lines off a terminal,
stale files removed, and figures that show constant signals as constant.

Tolerances: a branch re-solved from its guess.npz (its trajectory sampled at 2001 points,
linear interpolation error ~1e-7) converges by Newton to the same discrete equilibrium up to the
conditioning of the system: helices and the planar state within BRANCH_ATOL = 1e-8 rad; near
the separatrix (k-oscillating states dwelling at the helices) the position of the turn is an
almost free direction, so two converged solves differ by up to the solution's own error
estimate (measured: 5.9e-6 rad for k = 1 against an estimate of 1.25e-5); they are compared
within max(BRANCH_ATOL, error_estimate). A different branch differs by > 0.1 rad and has
another number of crossings of theta = 0, which is checked exactly.
"""
import csv
import io
import json

import numpy as np
import pytest

from birod_ocp import load_scene_text, load_scenes
from birod_ocp.cli import build_parser, main
from birod_ocp.templates import template_text, templates

TEMPLATES = templates()

BRANCH_ATOL = 1e-8
# k-oscillating states near the separatrix: the turn's position is an almost free direction, so two
# converged solves (different factorisations: QR before, sparse LU now) differ by up to ~6e-6 rad
# (measured) whatever the error estimate; 1e-5 rad is still 4 orders below another branch (O(0.1))
SEPARATRIX_ATOL = 1e-5


@pytest.fixture(scope="module")
def helix_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("helix")
    (d / "helix.yaml").write_text(template_text("spatial", "helix"))
    assert main(["solve", str(d / "helix.yaml"), "--out", str(d / "out"), "--format", "npz,csv", "--no-plots"]) == 0
    return d / "out"


def test_every_branch_has_a_directory_linked_from_the_table(helix_dir):
    with open(helix_dir / "branches.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 10  # 2 helices, planar, k = 1..7 (g = 5, L = 6.08: test_spatial_examples)
    dirs = [r["directory"] for r in rows]
    assert all(dirs) and len(set(dirs)) == len(dirs)
    for r in rows:
        d = helix_dir / r["directory"]
        for name in ("result.json", "solution.npz", "solution.csv", "scene.yaml", "guess.npz"):
            assert (d / name).is_file(), (d, name)
        rec = json.loads((d / "result.json").read_text())
        assert rec["success"] is True
        th = np.load(d / "solution.npz")["theta"]
        # the table's theta range is the directory's solution (201 vs 1601 samples: the extremes
        # of oscillations lie at the free ends, sampled by both)
        assert th.min() == pytest.approx(float(r["theta_min"]), abs=1e-9)
        assert th.max() == pytest.approx(float(r["theta_max"]), abs=1e-9)
    assert {"helix-0-left", "helix-0-right", "planar-0"} <= {d.split("/")[1] for d in dirs}


def test_every_branch_solves_back_from_its_scene(helix_dir, tmp_path):
    with open(helix_dir / "branches.csv") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        d = helix_dir / r["directory"]
        sc = load_scenes(d / "scene.yaml")[0]
        assert sc.data["solve"]["branches"] == "one" and sc.data["solve"]["guess"] == "guess.npz"
        out = tmp_path / r["directory"].replace("/", "_")
        assert main(["solve", str(d / "scene.yaml"), "--out", str(out), "--format", "npz", "--no-plots"]) == 0
        est = json.loads((out / "result.json").read_text())["error_estimate"]
        new, old = np.load(out / "solution.npz")["theta"], np.load(d / "solution.npz")["theta"]
        atol = max(BRANCH_ATOL, est) if int(r["k"]) == 0 else max(SEPARATRIX_ATOL, est)
        np.testing.assert_allclose(new, old, rtol=0, atol=atol, err_msg=r["directory"])
        cross = lambda th: int(np.sum(np.diff(np.sign(th[np.abs(th) > 1e-12])) != 0))
        assert cross(new) == cross(old) == int(r["k"])


def test_missing_guess_file_is_a_located_error(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(template_text("spatial", "cantilever") + "\n")
    code = main(["solve", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "o"), "--set", "solve.guess=nope.npz"])
    assert code == 2
    err = capsys.readouterr().err
    assert "solve.guess" in err and "nope.npz" in err


@pytest.mark.parametrize("model", list(TEMPLATES))
def test_birod_new_prints_a_template_that_validates(model, capsys, tmp_path):
    for example in (None,) + TEMPLATES[model]:
        argv = ["new", model] + (["--example", example] if example else [])
        assert main(argv) == 0
        text = capsys.readouterr().out
        assert text.lstrip().startswith("#")  # commented
        sc = load_scene_text(text, source="<new>")[0]
        assert sc.model == model
        (tmp_path / "t.yaml").write_text(text)
        assert main(["validate", str(tmp_path / "t.yaml")]) == 0
        capsys.readouterr()
    assert main(["new", model, "--example", "nope"]) == 2
    assert "--example" in capsys.readouterr().err


def test_templates_solve(tmp_path):
    """The cheap templates solve (the spatial helix one is solved by the branch tests)."""
    from birod_ocp import Problem

    for model, examples in TEMPLATES.items():
        for ex in examples:
            sc = load_scene_text(template_text(model, ex))[0]
            if sc.data["solve"]["branches"] == "all":
                continue
            assert Problem(sc).solve().success, (model, ex)


def test_version(capsys):
    assert main(["--version"]) == 0  # argparse's exit becomes main's return code
    from birod_ocp import __version__

    assert f"birod {__version__}" in capsys.readouterr().out


def test_every_option_has_help():
    import argparse

    ap = build_parser()
    subs = [a for a in ap._actions if isinstance(a, argparse._SubParsersAction)][0]
    missing = []
    for name, p in [("birod", ap)] + list(subs.choices.items()):
        for a in p._actions:
            if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)) and not a.help:
                missing.append(f"{name} {a.option_strings or a.dest}")
    assert not missing, missing


def test_argument_errors_name_their_option(tmp_path, capsys):
    for argv, opt in ((["solve", "--exaggerate", "-3"], "--exaggerate"),
                      (["accuracy", "x.yaml", "--schemes", "gauss"], "--schemes"),
                      (["accuracy", "x.yaml", "--intervals", "8,a"], "--intervals")):
        assert main(argv + ["--out", str(tmp_path / "o")]) == 2
        assert f"argument {opt}" in capsys.readouterr().err


def test_sweep_flag_errors_name_the_flag(tmp_path, capsys):
    for argv, flag in ((["--from", "abc"], "--from"), (["--max-step", "-1"], "--max-step"),
                       (["--quantity", "nope"], "--quantity")):
        assert main(["sweep", "configs/sweep-bimetal.yaml", "--out", str(tmp_path / "o")] + argv) == 2
        assert f"argument {flag}: sweep." in capsys.readouterr().err
    # the same bad value from --set is reported as an override, not as a flag
    assert main(["sweep", "configs/sweep-bimetal.yaml", "--out", str(tmp_path / "o"), "--set", "sweep.from=abc"]) == 2
    assert "<--set>: sweep.from" in capsys.readouterr().err


def test_progress_lines_off_a_terminal():
    from birod_ocp.progress import Progress

    buf = io.StringIO()
    p = Progress(3, "study", unit="point", every_s=1e9, stream=buf, tty=False)
    for i in range(3):
        p.update(f"item {i}")
    p.close()
    lines = buf.getvalue().splitlines()
    assert lines == [l for l in lines if l.startswith("birod: study: point ")]
    assert "point 1/3" in lines[0] and "point 3/3" in lines[-1] and len(lines) == 2


def test_stale_files_of_a_solve_are_removed(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "shape3d.png").write_bytes(b"old")  # a figure without a recorded hash: the user's (issue 32)
    (out / "notes.txt").write_text("mine")  # not a file birod writes: kept
    (tmp_path / "p.yaml").write_text(template_text("planar", "bimetal"))
    assert main(["solve", str(tmp_path / "p.yaml"), "--out", str(out), "--format", "npz"]) == 0
    text = capsys.readouterr().out
    assert (out / "shape3d.png").read_bytes() == b"old" and (out / "notes.txt").exists()
    man = json.loads((out / "manifest.json").read_text())
    assert set(man["files"]) == {"result.json", "solution.npz", "shape.png", "stresses.png", "curvature.png",
                                 "scene.yaml"}
    for f in man["files"]:
        assert f in text  # the final lines list every file written
    # a second run with fewer formats removes the files of the first it did not rewrite
    assert main(["solve", str(tmp_path / "p.yaml"), "--out", str(out), "--format", "csv", "--no-plots"]) == 0
    assert "removed stale" in capsys.readouterr().out
    assert not (out / "solution.npz").exists() and not (out / "shape.png").exists()
    assert (out / "solution.csv").exists()


def test_constant_theta_plot_has_a_physical_y_range(monkeypatch, tmp_path):
    """theta.png of a constant-theta helix: the y-limits come from the 1 rad scale of an angle
    (mean +- 0.1 max(|theta|, 1 rad)), not from the ~1e-15 round-off spread of the samples."""
    from birod_ocp import Problem
    from birod_ocp.models.homogeneous import enumerate_branches
    from birod_ocp.post import plots

    sc = load_scene_text(template_text("spatial", "helix"))[0]
    prob = Problem(sc)
    helix = [b for b in enumerate_branches(prob, max_k=0) if b.kind == "helix"][0]
    data = prob.samples(helix.result, 201)
    assert 0 < np.ptp(data["theta"]) < 1e-12  # constant up to round-off
    seen = {}

    def capture(fig, path, dpi=120, tight=True):
        seen[path.name] = [ax.get_ylim() for ax in fig.axes]
        plots.plt.close(fig)

    monkeypatch.setattr(plots, "save_figure", capture)
    plots.plot_result(prob, helix.result, data, tmp_path)
    lo, hi = seen["theta.png"][0]
    th = float(np.mean(data["theta"]))
    half = 0.1 * max(abs(th), 1.0)
    assert lo == pytest.approx(th - half, rel=1e-12) and hi == pytest.approx(th + half, rel=1e-12)
    assert hi - lo > 0.1  # a physical range (rad), ~1e14 times the round-off spread


def test_physical_ylim_leaves_varying_signals_alone():
    import matplotlib.pyplot as plt

    from birod_ocp.post.plots import physical_ylim

    fig, ax = plt.subplots()
    y = np.sin(np.linspace(0, 3, 50))
    ax.plot(y)
    assert physical_ylim(ax, [y], 1.0) is None
    zero = np.zeros(5)
    assert physical_ylim(ax, [zero], 2.0) == (-0.2, 0.2)  # zero: +- 10 % of the physical scale
    plt.close(fig)
