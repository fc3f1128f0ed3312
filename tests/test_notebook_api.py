"""Issue 23, *Notebooks*: results, sweeps and atlases as pandas DataFrames with units in
df.attrs["units"], a solution as an xarray Dataset on s0, the HTML summaries (_repr_html_) of
Problem, SolveResult, sweep, atlas and design results, and load_scenes(path, overrides=...) with
None, a mapping or strings. pandas and xarray are the `notebook` extra (a dependency of `test`)."""
import dataclasses
import pickle
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from birod_ocp import Problem
from birod_ocp.atlas import run_atlas
from birod_ocp.cli_common import default_scene_text
from birod_ocp.design import design
from birod_ocp.errors import SceneError
from birod_ocp.post.dataframes import EXTRA
from birod_ocp.post.units import unit_of
from birod_ocp.post.writers.csv import write_csv
from birod_ocp.result import SolveResult
from birod_ocp.scene import load_scene_text, load_scenes
from birod_ocp.sweep import run_sweep
from birod_ocp.sweep.records import columns as sweep_columns
from tolerances import CLOSED_FORM_RTOL

ROOT = Path(__file__).resolve().parents[1]
BIMETAL = ROOT / "configs" / "timoshenko-bimetal.yaml"  # planar, units mm and N, thermal growth (t in K)
FORCE = 0.01  # the default scene's end force [N] (birod_ocp/data/default.yaml)


def _line(**overrides):
    return load_scene_text(default_scene_text(), "<default scene>", overrides=overrides or None)[0]


@pytest.fixture(scope="module")
def line():
    prob = Problem(_line())
    return prob, prob.solve()


@pytest.fixture(scope="module")
def planar():
    prob = Problem(load_scenes(BIMETAL)[0])
    return prob, prob.solve()


# ------------------------------------------------------------------ a solution as a DataFrame

def test_a_solution_frame_is_the_samples_along_the_rod_with_the_csv_units(line, tmp_path):
    prob, res = line
    df = res.to_pandas(samples=11)
    data = prob.samples(res, 11)
    assert isinstance(df, pd.DataFrame) and len(df) == 11 and list(df.columns) == list(data)
    for k, v in data.items():
        np.testing.assert_array_equal(df[k].to_numpy(), v)
    # a uniform line birod pulled at its end only: the tension is the end force all along (closed form)
    np.testing.assert_allclose(df["N3"], FORCE, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(df["s0"], np.linspace(0.0, 1.0, 11), rtol=0, atol=1e-15)  # L0- = 1 m
    # the units are solution.csv's header, in the scene's units
    header = write_csv(tmp_path / "s.csv", data, prob.scene.data["units"]).read_text().splitlines()[0]
    assert [f"{k} [{u}]" for k, u in df.attrs["units"].items()] == header.split(",")
    assert df.attrs["scene"] == "rhubarb-stalk" and df.attrs["status"] == "success" and df.attrs["success"] is True
    assert len(res.to_pandas()) == prob.scene.data["outputs"]["samples"] == 201  # the default: outputs.samples


def test_a_result_pickles_and_still_converts(planar):
    """Was: pickling a SolveResult failed (its view held the Problem, whose CasADi objects do not
    pickle). Its view now travels as the ProblemSpec and builds the Problem again on first use: the
    unpickled result's table equals the original's to the last bit (the same scene, mesh and
    trajectory sampled by the same model)."""
    prob, res = planar
    back = pickle.loads(pickle.dumps(res))
    assert back.status == res.status and back.view.problem is not prob
    pd.testing.assert_frame_equal(back.to_pandas(samples=9), res.to_pandas(samples=9))
    assert back._repr_html_() == res._repr_html_()


def test_units_follow_the_scenes_units(planar):
    _, res = planar
    units = res.to_pandas(samples=5).attrs["units"]
    assert (units["x_minus"], units["m2_plus"], units["u2"], units["n3_minus"]) == ("mm", "N mm", "1/mm", "N")
    assert (units["theta"], units["sigma"], units["s0"]) == ("rad", "-", "mm")


# ------------------------------------------------------------------ a solution as an xarray Dataset

def test_a_solution_dataset_has_s0_as_its_coordinate_and_every_field_a_variable_with_units(planar):
    prob, res = planar
    ds = res.to_xarray(samples=21)
    data = prob.samples(res, 21)
    assert isinstance(ds, xr.Dataset) and dict(ds.sizes) == {"s0": 21}
    assert list(ds.indexes) == ["s0"] and ds["s0"].attrs["units"] == "mm"
    L0 = prob.scene.data["rods"]["minus"]["length"]
    np.testing.assert_allclose(ds["s0"], np.linspace(0.0, L0, 21), rtol=1e-12)  # s0 = sigma L0- (100 mm)
    np.testing.assert_array_equal(ds["sigma"], np.linspace(0.0, 1.0, 21))
    assert set(ds.data_vars) | set(ds.coords) == set(data)
    for k, v in data.items():
        np.testing.assert_array_equal(ds[k].to_numpy(), v)
        assert ds[k].attrs["units"] == unit_of(k, "mm", "N"), k
    # sub-rods' fields say which rod they belong to
    assert ds["x_minus"].attrs["rod"] == "minus" and ds["n3_plus"].attrs["rod"] == "plus"
    assert ds["x_minus"].attrs["long_name"] == "centreline x of the minus sub-rod"
    assert ds["n3_plus"].attrs["long_name"] == "tension n3 of the plus sub-rod"
    assert ds["N3"].attrs["rod"] == "birod"
    assert ds.attrs["scene"] == "timoshenko-bimetal" and ds.attrs["parameter t"] == pytest.approx(1.0)


def test_a_result_without_a_solution_says_so(line):
    _, res = line
    with pytest.raises(ValueError, match="no solution to sample"):
        res.replace(trajectory=None).to_pandas()
    with pytest.raises(ValueError, match="not finished by a Problem"):
        SolveResult.failed("guess", "a warm start point", {}, 0.0).to_xarray()
    with pytest.raises(ValueError, match="at least 2 points"):
        res.to_pandas(samples=1)


def test_without_pandas_the_error_names_the_extra(line, monkeypatch):
    _, res = line
    monkeypatch.setitem(sys.modules, "pandas", None)  # `import pandas` raises ImportError
    monkeypatch.setitem(sys.modules, "xarray", None)
    assert EXTRA == 'pip install "birod_ocp[notebook]"'
    with pytest.raises(ImportError, match="pandas is needed .*" + re.escape(EXTRA)):
        res.to_pandas()
    with pytest.raises(ImportError, match="xarray is needed .*" + re.escape(EXTRA)):
        res.to_xarray()


# ------------------------------------------------------------------ sweeps and atlases as tables

@pytest.fixture(scope="module")
def force_sweep():
    return run_sweep(_line(), over="boundary.end.force", start=0.01, stop=0.05, steps=4)


def test_a_sweep_frame_has_a_row_per_step_and_the_tables_columns(force_sweep):
    sw = force_sweep
    assert sw.success
    df = sw.to_pandas()
    assert list(df.columns) == sweep_columns(sw.table) and len(df) == len(sw.steps) == 5
    np.testing.assert_allclose(df["parameter"], np.linspace(0.01, 0.05, 5), rtol=1e-12)
    # the end tension is the end force at every step (equilibrium of the free end)
    np.testing.assert_allclose(df["N3_end"], df["parameter"], rtol=CLOSED_FORM_RTOL)
    units = df.attrs["units"]
    assert (units["parameter"], units["N3_end"], units["position_end"], units["step"]) == ("N", "N", "m", "-")
    assert units["status"] == "" and df.attrs["over"] == "boundary.end.force"
    # every number has its unit (was '?' for total_energy, energy_components.*, the stability columns)
    assert (units["total_energy"], units["energy_components.rods"]) == ("N m", "N m")
    assert [c for c, u in units.items() if u == "?"] == []
    assert df["status"].tolist() == ["success"] * 5


def test_a_thermal_growth_time_is_in_the_temperature_unit():
    sw = run_sweep(load_scenes(BIMETAL)[0], over="growth.time", start=0.0, stop=20.0, steps=2)
    units = sw.to_pandas().attrs["units"]
    assert units["parameter"] == "K" and units["reference_curvature_uhat2.mean"] == "1/mm"


@pytest.fixture(scope="module")
def force_atlas():
    return run_atlas(_line(), grid=["boundary.end.force=0.01:0.03:3", "rods.plus.length=0.8:0.9:2"], workers=0)


def test_an_atlas_frame_has_a_row_per_point(force_atlas):
    at = force_atlas
    df = at.to_pandas()
    assert list(df.columns) == at.columns and len(df) == 6 and df["success"].all()
    assert sorted(set(df["boundary.end.force"].round(12))) == [0.01, 0.02, 0.03]
    np.testing.assert_allclose(df["N3_end"], df["boundary.end.force"], rtol=CLOSED_FORM_RTOL)
    units = df.attrs["units"]
    assert (units["boundary.end.force"], units["rods.plus.length"], units["N3_end"]) == ("N", "m", "N")
    assert (units["solve_s"], units["message"]) == ("s", "")
    assert df.attrs["keys"] == ["boundary.end.force", "rods.plus.length"]


# ------------------------------------------------------------------ HTML summaries

def test_a_problems_html_names_scene_model_sizes_and_escapes_the_scene():
    prob = Problem(_line(name='<b>&"stalk"</b>'))
    text = prob._repr_html_()
    assert "&lt;b&gt;&amp;&quot;stalk&quot;&lt;/b&gt;" in text and '<b>&"stalk"' not in text
    size = prob.solver.size
    assert f"{size['variables']} variables, {size['constraints']} constraints" in text
    assert "line" in text and "length m, force N" in text and "20 intervals of degree 4 (legendre)" in text


def test_a_results_html_gives_status_energy_stability_and_numbers_with_units(line):
    _, res = line
    text = res._repr_html_()
    assert "SolveResult" in text and "rhubarb-stalk" in text and ">ok<" in text
    assert "success (solver: Newton_Converged)" in text and "&lt;= tolerance" in text  # the message, escaped
    elastic = res.summary["elastic_energy"]
    assert f"elastic {elastic:.6g} N m" in text
    assert f"index 0 (stable), lowest eigenvalue {res.stability['lowest_eigenvalues'][0]:.6g}" in text
    assert f"{res.summary['position_end']:.6g} m" in text  # a summary number with its unit
    assert f"{res.nlp['variables']} variables" in text


def test_a_failed_results_html_says_failed_and_escapes_its_message(line):
    _, res = line
    bad = res.replace(status="max_iter", success=False, message="stopped <early> & failed")
    text = bad._repr_html_()
    assert ">failed<" in text and "stopped &lt;early&gt; &amp; failed" in text and "<early>" not in text
    bare = SolveResult.failed("guess", "a <warm> start", {}, 0.0)._repr_html_()
    assert "a &lt;warm&gt; start" in bare and "<warm>" not in bare


def test_sweep_and_atlas_html(force_sweep, force_atlas):
    text = force_sweep._repr_html_()
    assert "SweepResult" in text and "5 accepted, last at 0.05 N" in text
    assert "boundary.end.force from 0.01 to 0.05 N (natural)" in text and "events</th><td" in text
    folded = dataclasses.replace(force_sweep, events=[{"type": "fold", "parameter": 0.025}])
    assert "1 fold: fold at 0.025" in folded._repr_html_()
    text = force_atlas._repr_html_()
    assert "AtlasResult" in text and "6 (6 rows), 0 failed" in text
    assert "0.01 to 0.03 N" in text and "0.8 to 0.9 m" in text and "serial (1 worker)" in text


def test_design_html_gives_the_designed_value_with_its_unit():
    res = design(load_scenes(ROOT / "configs" / "design-bimetal-curvature.yaml")[0])
    text = res._repr_html_()
    assert res.success and "DesignResult" in text and ">ok<" in text
    assert f"value t</th><td style=\"text-align:left\">{res.values['t']:.6g} K" in text
    assert f"objective</th><td style=\"text-align:left\">{res.objective:.6g}" in text
    assert "1 start, 1 distinct optimum" in text


# ------------------------------------------------------------------ load_scenes(path, overrides=...)

def test_load_scenes_takes_overrides_none_a_mapping_or_strings():
    """Was TypeError with overrides=None (the documented default) and a located error for a
    mapping (its keys read as 'key=value' strings)."""
    plain = load_scenes(BIMETAL, overrides=None)[0]
    assert plain.overrides == () and plain.data["solve"]["intervals"] == 20
    mapped = load_scenes(BIMETAL, overrides={"solve.intervals": 7, "growth.time": 2.5e-3,
                                             "boundary.end": {"force": np.array([0.0, 1e-3])}})[0]
    listed = load_scenes(BIMETAL, overrides=["solve.intervals=7", "growth.time=2.5e-3",
                                             "boundary.end={force: [0, 0.001]}"])[0]
    for s in (mapped, listed):
        assert s.data["solve"]["intervals"] == 7 and s.data["growth"]["time"] == 2.5e-3
        assert s.raw["boundary"]["end"]["force"] == [0.0, 1e-3]
    assert mapped.overrides == ("solve.intervals=7", "growth.time=0.0025",
                               "boundary.end={force: [0.0, 0.001]}")
    assert load_scenes(BIMETAL, overrides="solve.intervals=9")[0].data["solve"]["intervals"] == 9
    assert plain.with_overrides({"solve.intervals": 5}).data["solve"]["intervals"] == 5
    assert _line(**{"solve.degree": 3}).data["solve"]["degree"] == 3  # load_scene_text too


def test_bad_overrides_are_located():
    with pytest.raises(SceneError, match=r"solve\.intervals: expected an integer in \[1, 8192\], found -1"):
        load_scenes(BIMETAL, overrides={"solve.intervals": -1})
    with pytest.raises(SceneError, match=r"<overrides>: solve\.intervals: expected a number, string, boolean"):
        load_scenes(BIMETAL, overrides={"solve.intervals": object()})
    with pytest.raises(SceneError, match="<overrides>: 3: expected a dotted key path string"):
        load_scenes(BIMETAL, overrides={3: 4})
    with pytest.raises(SceneError, match=r"<overrides>: <document>: expected overrides as 'key.path=value'"):
        load_scenes(BIMETAL, overrides=5)
