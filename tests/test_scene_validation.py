"""Scene loading: located errors for malformed scenes, normalization of valid ones, overrides."""

import copy
import math

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from birod_ocp.errors import SceneError
from birod_ocp.expr import Expr
from birod_ocp.scene import build_scene, load_scene_text, load_scenes
from malformed_cases import (CASES, SET_CASES, VALID_LINE_SCENE, VALID_PLANAR_SCENE,
                             VALID_SPATIAL_SCENE)

VALID = {"line": VALID_LINE_SCENE, "planar": VALID_PLANAR_SCENE, "spatial": VALID_SPATIAL_SCENE}


def one(text, overrides=(), source="scene.yaml"):
    scenes = load_scene_text(text, source, overrides)
    assert len(scenes) == 1
    return scenes[0]


# ---------------------------------------------------------------- malformed scenes

@pytest.mark.parametrize("case_id, text, keypath, line", CASES, ids=[c[0] for c in CASES])
def test_malformed_scene_is_located(case_id, text, keypath, line):
    with pytest.raises(SceneError) as info:
        load_scene_text(text, "scene.yaml")
    err = info.value
    assert keypath in err.keypath
    if line is not None:
        assert err.line == line
    assert err.source == "scene.yaml"
    assert str(err).startswith("scene.yaml") and err.keypath in str(err)
    assert err.expected and err.found


@pytest.mark.parametrize("case_id, text, overrides, keypath", SET_CASES,
                         ids=[c[0] for c in SET_CASES])
def test_bad_overrides(case_id, text, overrides, keypath):
    with pytest.raises(SceneError) as info:
        load_scene_text(text, "scene.yaml", overrides)
    err = info.value
    assert err.source == "<--set>" and keypath in err.keypath and err.line is None
    assert str(err).startswith("<--set>: ")


def test_did_you_mean_hint():
    text = VALID_PLANAR_SCENE.replace("    section: {shape: rectangle, width: 10.0, thickness: 0.5}",
                                      "    stifness: {stretch: 1.0, bend: 1.0}")
    with pytest.raises(SceneError) as info:
        one(text)
    assert info.value.hint == "did you mean 'stiffness'?"
    assert "did you mean 'stiffness'?" in str(info.value)


def test_error_message_format():
    err = SceneError("scene.yaml", "rods.plus.stiffness.stretch", "a positive number", "-3.0",
                     line=12, hint="did you mean x?")
    assert str(err) == ("scene.yaml:12: rods.plus.stiffness.stretch: expected a positive number,"
                        " found -3.0 (did you mean x?)")


def test_model_rule_names_the_model():
    text = VALID_LINE_SCENE.replace("    length: 0.9\n", "    length: 0.9\n    intrinsic: {u2: 1.0}\n")
    with pytest.raises(SceneError, match="not used by model 'line'"):
        one(text)


# ---------------------------------------------------------------- valid scenes

@pytest.mark.parametrize("model", VALID)
def test_valid_scenes_load(model):
    scene = one(VALID[model])
    assert scene.model == model and scene.source == "scene.yaml"
    assert set(scene.data) == {"name", "model", "units", "rods", "attachment", "growth", "loads",
                               "boundary", "solve", "outputs", "sweep", "parameters", "design", "atlas"}


def test_line_normalization():
    d = one(VALID_LINE_SCENE).data
    minus, plus = d["rods"]["minus"], d["rods"]["plus"]
    assert minus["tension_law"] == {"kind": "neo_hookean", "mu": Expr("1.0", ("num", 1.0), ()),
                                    "nu": None}
    assert plus["tension_law"]["kind"] == "fung"
    assert plus["tension_law"]["mu"].value == 0.01 and plus["tension_law"]["nu"].value == 2.0
    assert minus["stiffness"] == dict.fromkeys(("stretch", "bend", "bend2", "twist", "coupling"))
    gluing = d["attachment"]["gluing"]
    assert gluing["kind"] == "proportional"
    assert gluing["map"].evaluate(s0=1.0) == pytest.approx(0.9)
    assert gluing["map"].symbols == {"s0"}
    assert d["attachment"]["distance"] is None and d["attachment"]["centreline"] is None
    assert d["boundary"] == {"closed": False, "start": {"kind": "fixed", "position": None},
                             "end": {"kind": "custom", "force": 0.001}}
    assert d["loads"] == {}
    assert d["growth"]["minus"]["form"] == "default" and d["growth"]["minus"]["stretch"].value == 1.0
    assert d["solve"] == {"scheme": "legendre", "degree": 4, "intervals": 40, "mesh": None,
                          "tolerance": 1e-9, "max_iter": 500, "target_error": None, "max_intervals": 4096,
                          "estimate": "halving", "branches": "one", "branches_cross_check": False, "method": "auto",
                          "ipopt": {},
                          "deflation": {"max_branches": 16, "max_starts": 48, "power": 2.0, "shift": 1.0,
                                        "load_steps": 8, "modes": 1, "starts": []},
                          "homotopy": {"mode": "auto", "max_steps": 24, "min_step": 1 / 64}, "guess": None,
                          "stability": "on", "descend": False, "threads": 1}
    assert d["outputs"] == {"samples": 201, "plots": True, "figures": []}
    assert d["units"] == {"length": "m", "force": "N", "temperature": "K"}
    assert d["name"] == "rhubarb" and d["sweep"] is None


def test_planar_normalization_from_section():
    d = one(VALID_PLANAR_SCENE).data
    minus = d["rods"]["minus"]
    assert minus["section_area"] == pytest.approx(3.0)
    assert minus["stiffness"]["stretch"].value == pytest.approx(2e5 * 3.0)
    assert minus["stiffness"]["bend"].value == pytest.approx(2e5 * 10.0 * 0.3**3 / 12)
    assert minus["stiffness"]["bend2"] is None and minus["stiffness"]["twist"] is None
    att = d["attachment"]
    assert att["distance"].value == 0.4 and att["centreline"] == "diagonal"
    assert att["polar_angle"]["minus"].value == pytest.approx(math.pi / 2)
    assert att["glue"]["kind"] == "rigid"
    gamma = d["growth"]["plus"]["stretch"]
    assert gamma.evaluate(t=d["growth"]["time"]) == pytest.approx(1 + 1.9e-5 * 50)
    assert d["boundary"]["start"] == {"kind": "clamped", "position": None, "angle": None}
    assert d["boundary"]["end"] == {"kind": "free", "force": [0.0, 0.0], "moment": 0.0}
    assert d["solve"]["tolerance"] == 1e-10


def test_spatial_normalization_resolves_ratios():
    d = one(VALID_SPATIAL_SCENE).data
    st_ = d["rods"]["minus"]["stiffness"]
    assert st_["stretch"] is None and st_["bend"].value == 1.0
    assert st_["bend2"].value == 1.0 and st_["twist"].value == pytest.approx(0.6667)
    assert d["rods"]["plus"]["intrinsic"]["u2"].value == 0.9
    assert d["attachment"]["centreline"] == 0.5 and d["attachment"]["glue"]["kind"] == "free"
    assert d["solve"]["branches"] == "all"
    assert d["boundary"]["start"] == {"kind": "free", "force": [0.0] * 3, "moment": [0.0] * 3}


def test_spatial_section_properties():
    text = VALID_SPATIAL_SCENE.replace(
        "    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6667}\n"
        "    intrinsic: {u1: 0.0, u2: 0.9, u3: 0.0}\n  plus",
        "    section: {shape: rectangle, width: 2.0, thickness: 1.0}\n"
        "    material: {youngs_modulus: 12.0, poisson_ratio: 0.25}\n  plus")
    st_ = one(text).data["rods"]["minus"]["stiffness"]
    w, h, e, g = 2.0, 1.0, 12.0, 12.0 / 2.5
    assert st_["bend"].value == pytest.approx(e * h * w**3 / 12)
    assert st_["bend2"].value == pytest.approx(e * w * h**3 / 12)
    j = w * h**3 * (1 / 3 - 0.21 * (h / w) * (1 - h**4 / (12 * w**4)))
    assert st_["twist"].value == pytest.approx(g * j)


def test_circle_section_and_shear_modulus():
    text = VALID_PLANAR_SCENE.replace("{shape: rectangle, width: 10.0, thickness: 0.5}",
                                      "{shape: circle, radius: 0.5}")
    plus = one(text).data["rods"]["plus"]
    assert plus["section_area"] == pytest.approx(math.pi * 0.25)
    assert plus["stiffness"]["bend"].value == pytest.approx(1e5 * math.pi * 0.5**4 / 4)


def test_numeric_strings_yaml11():
    text = VALID_LINE_SCENE.replace("{force: 0.001}", "{force: 1e-3}").replace(
        "length: 0.9", "length: '9e-1'")
    d = one(text).data
    assert d["boundary"]["end"]["force"] == 0.001
    assert d["rods"]["plus"]["length"] == 0.9


def test_thermal_growth():
    text = VALID_PLANAR_SCENE.replace('{stretch: "1 + 1.2e-5*t"}', "{thermal: 1.2e-5}")
    g = one(text).data["growth"]["minus"]
    assert g["form"] == "thermal" and g["coefficient"] == 1.2e-5
    assert g["stretch"].evaluate(s0=0.0, t=50.0) == pytest.approx(1 + 1.2e-5 * 50)


def test_expressions_and_loads():
    text = VALID_PLANAR_SCENE + "loads: {force: [0, '-1e-3*(1 + s0)'], moment: 0}\n"
    text = text.replace("intrinsic: {u2: 0.0}", "intrinsic: {u2: '0.01*sin(pi*s0/100)'}")
    d = one(text).data
    assert set(d["loads"]) == {"force"}  # zero moment dropped
    fx, fy = d["loads"]["force"]
    assert fx.value == 0.0 and fy.evaluate(s0=1.0, t=0.0) == pytest.approx(-2e-3)
    assert d["rods"]["minus"]["intrinsic"]["u2"].symbols == {"s0"}
    zero = VALID_PLANAR_SCENE + "loads: {force: [0, 0]}\n"
    assert one(zero).data["loads"] == {}


def test_gluing_expression_accepted():
    text = VALID_LINE_SCENE.replace("gluing: proportional", "gluing: '0.9*s0^2'")
    g = one(text).data["attachment"]["gluing"]
    assert g["kind"] == "expression" and g["map"].evaluate(s0=0.5) == pytest.approx(0.225)


def test_stiffness_expression_positive_everywhere():
    ok = VALID_LINE_SCENE.replace("tension_law: {neo_hookean: {mu: 1.0}}",
                                  "stiffness: {stretch: '2 - s0'}")
    assert one(ok).data["rods"]["minus"]["stiffness"]["stretch"].symbols == {"s0"}
    bad = ok.replace("'2 - s0'", "'0.999 - s0'")
    with pytest.raises(SceneError, match="at s0 = 1"):
        one(bad)


def test_neo_hookean_mu_defaults_to_stretch_over_three():
    text = VALID_LINE_SCENE.replace("tension_law: {neo_hookean: {mu: 1.0}}",
                                    "stiffness: {stretch: 3.0}\n    tension_law: neo_hookean")
    law = one(text).data["rods"]["minus"]["tension_law"]
    assert law["kind"] == "neo_hookean" and law["mu"].value == pytest.approx(1.0)


def test_elastic_glue_and_closed_ring():
    text = VALID_SPATIAL_SCENE.replace("glue: free", "glue: {elastic: {potential: '1 - cos(theta)'}}")
    glue = one(text).data["attachment"]["glue"]
    assert glue["kind"] == "elastic" and glue["potential"].symbols == {"theta"}
    ring = VALID_PLANAR_SCENE.replace("boundary:\n  start: clamped\n  end: free\n", "boundary: closed\n")
    assert one(ring).data["boundary"] == {"closed": True, "turns": 1, "start": None, "end": None}


def test_sweep_is_free_form():
    text = VALID_LINE_SCENE + "sweep: {parameter: boundary.end.force, values: [0.0, 0.01]}\n"
    assert one(text).data["sweep"] == {"parameter": "boundary.end.force", "values": [0.0, 0.01]}


# ---------------------------------------------------------------- Scene object

def test_scene_api():
    scene = one(VALID_PLANAR_SCENE)
    assert scene.where("solve.degree") == 25 and scene.where("rods.plus.length") == 11
    assert scene.where("boundary.end.force[0]") == 24  # nearest enclosing key
    err = scene.error("boundary", "at least one end with a position", "both ends free")
    assert isinstance(err, SceneError) and err.line == 22 and err.source == "scene.yaml"
    data = scene.data
    data["rods"]["minus"]["length"] = -1.0
    assert scene.data["rods"]["minus"]["length"] == 100.0  # read-only via copies
    assert scene.raw["rods"]["minus"]["length"] == 100.0
    with pytest.raises(AttributeError):
        scene.source = "x"
    again = one(scene.to_yaml())
    assert again.data == scene.data


# ---------------------------------------------------------------- overrides

def test_overrides():
    scene = one(VALID_PLANAR_SCENE, ["solve.intervals=80", "boundary.end={force: [2.0, 0]}",
                                     "outputs.samples=11", "rods.minus.length=1e2"])
    d = scene.data
    assert d["solve"]["intervals"] == 80 and d["outputs"]["samples"] == 11
    assert d["boundary"]["end"] == {"kind": "custom", "force": [2.0, 0.0], "moment": 0.0}
    assert d["rods"]["minus"]["length"] == 100.0
    nested = one(VALID_PLANAR_SCENE, ["boundary.end={force: [1, 2]}", "boundary.end.force[1]=3"])
    assert nested.data["boundary"]["end"]["force"] == [1.0, 3.0]
    later = scene.with_overrides(["solve.degree=3"])
    assert later.data["solve"]["degree"] == 3 and later.data["solve"]["intervals"] == 80
    assert later.overrides[-1] == "solve.degree=3"


def test_multi_document_file(tmp_path):
    path = tmp_path / "two.yaml"
    path.write_text(VALID_PLANAR_SCENE + "---\n" + VALID_SPATIAL_SCENE + "---\n")
    scenes = load_scenes(path, overrides=["solve.degree=3"])
    assert [s.name for s in scenes] == ["bimetal-strip", "helical-birod"]
    assert all(s.data["solve"]["degree"] == 3 for s in scenes)
    assert scenes[1].where("rods.minus.length") == VALID_PLANAR_SCENE.count("\n") + 1 + 5
    bad = tmp_path / "bad.yaml"
    bad.write_text(VALID_PLANAR_SCENE + "---\n" + VALID_SPATIAL_SCENE.replace("length: 18.0", "length: 0", 1))
    with pytest.raises(SceneError) as info:
        load_scenes(bad)
    assert info.value.source == str(bad) and info.value.keypath == "rods.minus.length"
    assert info.value.line == VALID_PLANAR_SCENE.count("\n") + 1 + 5
    with pytest.raises(SceneError, match="at least one scene"):
        load_scene_text("# nothing\n")
    with pytest.raises(SceneError, match="readable"):
        load_scenes(tmp_path / "missing.yaml")


# ---------------------------------------------------------------- robustness (hypothesis)

def _paths(node, prefix=()):
    """All (container path, key) pairs of a nested document."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, sub in items:
        yield prefix, key
        yield from _paths(sub, prefix + (key,))


_RAW = {m: yaml.safe_load(t) for m, t in VALID.items()}
_VALUES = st.one_of(
    st.text(max_size=12), st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10**6),
    st.booleans(), st.none(), st.lists(st.floats(-5, 5), max_size=4),
    st.dictionaries(st.sampled_from(["force", "moment", "stretch", "mu", "x"]),
                    st.floats(-2, 2) | st.text(max_size=4), max_size=2),
    st.sampled_from(["free", "clamped", "fixed", "closed", "linear", "s0", "1 - s0", "t", "-1",
                     "1e-3", "diagonal", "proportional", "theta", "yes"]),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(sorted(_RAW)), st.data())
def test_random_mutations_load_or_raise_scene_error(model, data):
    doc = copy.deepcopy(_RAW[model])
    paths = list(_paths(doc))
    for _ in range(data.draw(st.integers(1, 3))):
        prefix, key = data.draw(st.sampled_from(paths))
        node = doc
        try:
            for k in prefix:
                node = node[k]
            if data.draw(st.booleans()):
                del node[key]
            else:
                node[key] = data.draw(_VALUES)
        except (KeyError, IndexError, TypeError):
            continue  # the path vanished under an earlier mutation
    text = yaml.safe_dump(doc, sort_keys=False)
    try:
        load_scene_text(text, "mutant.yaml")
    except SceneError as err:
        assert str(err).startswith("mutant.yaml")
    try:
        build_scene(doc, "<doc>")
    except SceneError:
        pass


def test_section_alone_gives_area_only():
    text = VALID_LINE_SCENE.replace("{mu: 1.0}}", "{mu: 1.0}}\n    section: {shape: circle, radius: 0.4}")
    minus = one(text).data["rods"]["minus"]
    assert minus["section_area"] == pytest.approx(math.pi * 0.16)
    assert minus["stiffness"]["stretch"] is None


def test_what_was_written_is_checked_before_what_is_missing():
    with pytest.raises(SceneError) as info:
        one("model: line\nrods: {minus: {length: -1}}\n")
    assert info.value.keypath == "rods.minus.length" and info.value.line == 2
    with pytest.raises(SceneError) as info:
        one("model: line\nrods: {minus: {length: 1}, plus: {length: 1}}\n"
            "boundary: {start: fixed, end: free}\n")
    assert "stretch stiffness" in info.value.expected and info.value.keypath == "rods.minus"
