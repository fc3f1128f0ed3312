"""Exports (issue 18): solution.csv and solution.vtu hold exactly the numbers of solution.npz;
the VTK geometry is the birod's (spokes of length a); sweeps write one .vtu per accepted step
and a ParaView .pvd whose timesteps are the parameter values of sweep.csv.

Tolerances: the CSV writes repr() of float64 (17 significant digits, round-trips exactly) and
the VTU stores float64 (meshio, binary), so both compare with `==`. The spoke length |r+ - r-|
= a holds to rounding of the positions (|r| ~ L, so atol 1e-12 L).
"""
import csv
import json
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

from birod_ocp import Problem, load_scene_text
from birod_ocp.cli import main
from birod_ocp.post.export import curves, parse_formats, read_csv
from birod_ocp.post.output import write_outputs
from birod_ocp.templates import template_text


def _solve(model, example=None):
    sc = load_scene_text(template_text(model, example), source=f"<{model}>")[0]
    prob = Problem(sc)
    res = prob.solve()
    assert res.success, res.message
    return prob, res


@pytest.fixture(scope="module", params=[("line", "strip"), ("planar", "bimetal"), ("spatial", "cantilever")])
def written(request, tmp_path_factory):
    model, ex = request.param
    prob, res = _solve(model, ex)
    out = tmp_path_factory.mktemp(model)
    paths = write_outputs(prob, res, out, samples=41, plots=False)
    return prob, out, {p.name for p in paths}


def test_csv_reads_back_to_the_npz_numbers(written):
    prob, out, names = written
    assert {"solution.npz", "solution.csv", "solution.vtu", "result.json", "scene.yaml"} <= names
    npz = dict(np.load(out / "solution.npz"))
    table = read_csv(out / "solution.csv")
    assert list(table) == list(npz)  # every sampled array, same order
    for k, v in npz.items():
        assert np.array_equal(table[k], v), k
    # numpy reads it too (what a user would do), header = key [unit]
    raw = np.genfromtxt(out / "solution.csv", delimiter=",", skip_header=1)
    assert raw.shape == (41, len(npz))
    with open(out / "solution.csv") as fh:
        header = next(csv.reader(fh))
    L, F = prob.scene.data["units"]["length"], prob.scene.data["units"]["force"]
    assert "?" not in " ".join(header)
    assert f"s0 [{L}]" in header and f"n3_minus [{F}]" in header and "sigma [-]" in header
    if prob.scene.model == "planar":
        assert f"m [{F} {L}]" in header and f"u2 [1/{L}]" in header and "theta [rad]" in header


def test_vtu_reads_back_to_the_npz_numbers(written):
    prob, out, _ = written
    npz = dict(np.load(out / "solution.npz"))
    mesh = meshio.read(out / "solution.vtu")
    m = len(npz["sigma"])
    part = mesh.point_data["part"]
    assert mesh.points.shape == (3 * m, 3) and np.array_equal(np.bincount(part), [m, m, m])
    beta = prob.scene.data["attachment"]["centreline"] if prob.scene.model == "spatial" else 0.5
    for j, ref in enumerate(curves(prob.scene.model, npz, beta)):
        assert np.array_equal(mesh.points[part == j], ref)
        for k, v in npz.items():  # every array on every curve, at the point's sample
            assert np.array_equal(mesh.point_data[k][part == j], v), k
    own = {0: "n3_minus", 1: "n3_plus", 2: "N3"}
    for j, k in own.items():  # a spatial birod has no single tension N3: NaN on its centreline
        ref = npz[k] if k in npz else np.full(m, np.nan)
        assert np.array_equal(mesh.point_data["tension"][part == j], ref, equal_nan=True)
    assert ("N3" in npz) == (prob.scene.model != "spatial")
    lines = mesh.cells_dict["line"]
    cpart = mesh.cell_data_dict["part"]["line"]
    for j in range(3):  # each curve a polyline through its own points, in order
        seg = lines[cpart == j]
        assert np.array_equal(seg, np.column_stack([np.arange(m - 1), np.arange(1, m)]) + j * m)
    if prob.scene.model == "line":
        assert not np.any(cpart == 3)
        assert np.array_equal(mesh.points[:m, 0], npz["r"])
    else:  # spokes r^- -> r^+ at every sample: length a, the attachment distance (3.x)
        spokes = lines[cpart == 3]
        assert np.array_equal(spokes, np.column_stack([np.arange(m), np.arange(m) + m]))
        a = float(prob.scene.raw["attachment"]["distance"])  # a constant in these templates
        length = np.linalg.norm(mesh.points[spokes[:, 1]] - mesh.points[spokes[:, 0]], axis=1)
        L0 = prob.scene.data["rods"]["minus"]["length"]
        np.testing.assert_allclose(length, a, rtol=0, atol=1e-12 * L0)


def test_formats_choose_the_files(tmp_path):
    prob, res = _solve("line", "strip")
    paths = write_outputs(prob, res, tmp_path, samples=11, plots=False, formats=("csv",))
    assert {p.name for p in paths} == {"result.json", "solution.csv", "scene.yaml"}
    assert parse_formats("all") == ("npz", "csv", "vtk") and parse_formats("vtk, npz") == ("vtk", "npz")
    with pytest.raises(ValueError, match="'npz,png'"):
        parse_formats("npz,png")


def test_cli_format_error_names_the_option(tmp_path, capsys):
    assert main(["solve", "--out", str(tmp_path / "o"), "--format", "npz,png"]) == 2
    assert "argument --format" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_sweep_writes_a_vtu_per_step_and_a_pvd(tmp_path, capsys):
    out = tmp_path / "sw"
    assert main(["sweep", "configs/sweep-bimetal.yaml", "--out", str(out), "--steps", "2", "--to", "50",
                 "--animate"]) == 0
    text = capsys.readouterr().out
    with open(out / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    pvd = ET.parse(out / "sweep.pvd").getroot()
    sets = pvd.find("Collection").findall("DataSet")
    assert len(sets) == len(rows) >= 3
    steps = np.load(out / "steps.npz")
    listed = json.loads((out / "manifest.json").read_text())["files"]  # every file; stdout summarises them
    for ds, row in zip(sets, rows):  # one branch, parameter increasing: timestep = parameter
        assert float(ds.get("timestep")) == float(row["parameter"])
        mesh = meshio.read(out / ds.get("file"))
        i = int(row["step"])
        part = mesh.point_data["part"]
        assert np.array_equal(mesh.points[part == 0][:, 0], steps[f"{i}/x_minus"])
        assert np.array_equal(mesh.point_data["theta"][part == 2], steps[f"{i}/theta"])
        assert f"vtk/step-{i:05d}.vtu" in listed
    assert f"{len(rows)} .vtu in vtk/" in text and "sweep.pvd" in text and "manifest.json" in text
    from PIL import Image  # a matplotlib dependency

    with Image.open(out / "sweep.gif") as gif:  # one frame per accepted step of branch 0
        assert gif.n_frames == len(rows)


def test_exaggerate_scales_the_drawn_separation():
    """--exaggerate K: the drawn sub-rods sit K times farther from the centreline; K = 1 draws
    the sample positions themselves."""
    import matplotlib.pyplot as plt

    from birod_ocp.post.plots import draw_shape

    prob, res = _solve("planar", "bimetal")
    d = prob.samples(res, 21)
    for K in (1.0, 25.0):
        fig, ax = plt.subplots()
        draw_shape(ax, d, "mm", exaggerate=K)
        xm, ym = ax.lines[1].get_data()
        np.testing.assert_allclose(np.hypot(xm - d["x"], ym - d["y"]),
                                   K * np.hypot(d["x_minus"] - d["x"], d["y_minus"] - d["y"]), rtol=1e-12)
        assert ("separation x25" in ax.lines[1].get_label()) == (K == 25.0)
        plt.close(fig)
