"""Models as plug-ins (issue 11, item 5): the registry, validate == solve acceptance, typed effects."""
import ast
import dataclasses
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from birod_ocp.cli import main
from birod_ocp.errors import SceneError
from birod_ocp.models import registry
from birod_ocp.models.line import LineEffects
from birod_ocp.models.spatial import SpatialEffects
from birod_ocp.problem import Problem
from birod_ocp.scene import load_scene_text

PACKAGE = Path(__file__).parent.parent / "birod_ocp"

SMALL = {"intervals": 3, "degree": 2, "max_iter": 20, "estimate": "defect", "homotopy": "off"}

ROD = {
    "line": lambda L, inext: {"length": L, "inextensible": inext, "stiffness": {"stretch": 1.0}},
    "planar": lambda L, inext: {"length": L, "inextensible": inext, "stiffness": {"stretch": 1.0, "bend": 0.01}},
    "spatial": lambda L, inext: {"length": L, "inextensible": inext,
                                 "stiffness": {"stretch": 10.0, "bend": 0.01, "twist": 0.01}},
}


def scene_text(model, start, end, **extra):
    doc = {"model": model, "rods": {"minus": ROD[model](1.0, False), "plus": ROD[model](1.1, False)},
           "boundary": {"start": start, "end": end}, "solve": dict(SMALL), "outputs": {"plots": False}}
    if model != "line":
        doc["attachment"] = {"distance": 0.1}
    for key, value in extra.items():
        doc[key] = value
    return yaml.safe_dump(doc, sort_keys=False)


def test_every_model_is_a_registered_plugin():
    assert registry.names() == ("line", "planar", "spatial")
    for name, spec in registry.REGISTRY.items():
        assert spec.name == name and spec.model.name == name and spec.figures
    assert registry.spec("spatial").branches is not None and registry.spec("planar").branches is None
    assert registry.spec("planar").schema.closed_ring and registry.spec("spatial").schema.closed_ring
    assert not registry.spec("line").schema.closed_ring
    with pytest.raises(registry.ModelNotAvailable):
        registry.spec("membrane")


# the model modules' own declarations and the registry; homogeneous.py is the spatial model's branch
# enumeration, whose branch kinds ('planar', 'helix', ...) share a word with a model name
OWN = {"models/line.py", "models/planar.py", "models/spatial.py", "models/homogeneous.py", "models/registry.py"}


def _names_in(node, names) -> list:
    """The model names a literal spells: a string constant, or the constants of a tuple/list/set."""
    if isinstance(node, ast.Constant):
        return [node.value] if node.value in names else []
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [e.value for e in node.elts if isinstance(e, ast.Constant) and e.value in names]
    return []


def model_name_dispatch(source: str, names) -> list:
    """[(line, form)] of every place ``source`` dispatches on a model's name: a comparison (==, !=,
    in, is, ...) of anything with a model-name literal or a literal collection holding one;
    ``choices=`` naming models; a literal tuple/list/set of strings holding a model name; a dict
    key that is a model name; ``case 'planar':``."""
    hits = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            if any(_names_in(x, names) for x in [node.left, *node.comparators]):
                hits.append((node.lineno, "comparison"))
        elif isinstance(node, ast.keyword) and node.arg == "choices" and _names_in(node.value, names):
            hits.append((node.value.lineno, "choices="))
        elif isinstance(node, (ast.Tuple, ast.List, ast.Set)) and _names_in(node, names) and all(
                isinstance(e, ast.Constant) and isinstance(e.value, str) for e in node.elts):
            hits.append((node.lineno, "literal names"))
        elif isinstance(node, ast.Dict) and any(k is not None and _names_in(k, names) for k in node.keys):
            hits.append((node.lineno, "dict key"))
        elif isinstance(node, ast.MatchValue) and _names_in(node.value, names):
            hits.append((node.lineno, "case"))
    return sorted(set(hits))


@pytest.mark.parametrize("code, form", [
    ('if model.name != "planar": pass', "comparison"),
    ('ok = "spatial" == scene.model', "comparison"),
    ('if m in ("line", "planar"): pass', "comparison"),
    ('if "line" in names: pass', "comparison"),
    ('p.add_argument("model", choices=("line", "planar", "spatial"))', "choices="),
    ('MODELS = ["line", "spatial"]', "literal names"),
    ('FIG = {"planar": "shape"}', "dict key"),
    ('match m:\n    case "line": pass', "case"),
])
def test_the_dispatch_guard_sees_every_form(code, form):
    assert form in [f for _, f in model_name_dispatch(code, registry.names())], code


@pytest.mark.parametrize("code", [
    'mesh = meshio.Mesh(points, [("line", cells)])',  # a VTK cell type, beside data
    'kind = "planar"',                                # a value, not a dispatch
    'if kind == name: pass',
    'if str(z.get("model")) != scene.model: pass',   # two models compared (a guess file's, the scene's)
    'help = "birod model: line | planar | spatial"',
])
def test_the_dispatch_guard_lets_plain_strings_be(code):
    assert model_name_dispatch(code, registry.names()) == []


def test_no_model_name_dispatch_outside_the_registry():
    """Only the model modules' own declarations and the registry name models (the AST forms of
    model_name_dispatch); everything else asks registry.spec(name) for a capability or a flag."""
    hits = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel in OWN:
            continue
        text = path.read_text()
        lines = text.splitlines()
        hits += [f"{rel}:{i}: {form}: {lines[i - 1].strip()}"
                 for i, form in model_name_dispatch(text, registry.names())]
    assert not hits, "\n".join(hits)


def test_a_new_model_is_one_module_and_one_registry_entry(monkeypatch, tmp_path):
    """A plug-in registered under a new name (here the line model's declaration renamed) is
    validated, solved and reported without any other edit."""
    line = registry.spec("line")
    twin = dataclasses.replace(line, name="line_twin")
    monkeypatch.setitem(registry.REGISTRY, "line_twin", twin)
    text = scene_text("line", "fixed", {"force": 0.1}).replace("model: line", "model: line_twin")
    sc = load_scene_text(text)[0]
    assert sc.model == "line_twin"
    res = Problem(sc).solve()
    assert res.success and res.model == "line_twin" and "stretch_unknown" in res.effects


# scenes that `birod solve` refused while building the model (exit 2) and `birod validate`
# accepted before the checks moved into the model declarations
REFUSED_AT_BUILD = [
    ("line", "forces at both ends", scene_text("line", {"force": 0.1}, {"force": 0.1}), "boundary"),
    ("planar", "closed ring with loads", scene_text("planar", None, None, loads={"force": [0.0, -0.1]})
     .replace("boundary:\n  start: null\n  end: null", "boundary: closed"), "loads"),
    ("planar", "coupling on an inextensible rod", scene_text("planar", "clamped", "free").replace(
        "minus:\n    length: 1.0\n    inextensible: false\n    stiffness:\n      stretch: 1.0\n      bend: 0.01",
        "minus:\n    length: 1.0\n    inextensible: true\n    stiffness:\n      bend: 0.01\n      coupling: 0.001"),
     "rods.minus.stiffness.coupling"),
    ("planar", "beta off the inextensible rod", scene_text("planar", "clamped", "free").replace(
        "minus:\n    length: 1.0\n    inextensible: false", "minus:\n    length: 1.0\n    inextensible: true")
     .replace("distance: 0.1", "distance: 0.1\n  centreline: 0.5"), "attachment.centreline"),
    ("spatial", "two pins at one point", scene_text("spatial", "pinned", {"position": [0, 0, 0.0]}),
     "boundary.end.position"),
    ("spatial", "pin and a free end", scene_text("spatial", "pinned", "free"), "boundary.end"),
    ("spatial", "clamped end without a position", scene_text("spatial", "clamped", "clamped"), "boundary.end.position"),
    ("spatial", "held end without a position", scene_text("spatial", {"force": [0, 0, 0.1]}, "pinned"),
     "boundary.end.position"),
    ("spatial", "forces at both ends", scene_text("spatial", {"force": [0, 0, -0.1]}, {"force": [0, 0, 0.1]}),
     "boundary"),
    ("spatial", "free ends under loads", scene_text("spatial", "free", "free", loads={"force": [0, 0.1, 0]}),
     "boundary"),
]


@pytest.mark.parametrize("model,what,text,keypath", REFUSED_AT_BUILD, ids=[c[1] for c in REFUSED_AT_BUILD])
def test_validate_refuses_what_solve_refuses(model, what, text, keypath, tmp_path, capsys):
    assert f"model: {model}" in text
    path = tmp_path / "s.yaml"
    path.write_text(text)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "s.yaml:" in err and f" {keypath}:" in err and "Traceback" not in err
    assert main(["solve", str(path), "--out", str(tmp_path / "o"), "--no-plots"]) == 2
    assert not (tmp_path / "o").exists()
    with pytest.raises(SceneError):
        load_scene_text(text)


def test_typed_effects_give_the_report_labels():
    fx = SpatialEffects(rigid_glue=True, inextensible_plus=True, elastic_glue=False)
    assert fx.labels() == ("rigid_glue", "extensible:minus", "inextensible:plus")
    assert LineEffects(stretch_unknown=True, distributed_force=True).labels() == ("stretch_unknown",
                                                                                  "distributed_force")
    with pytest.raises(dataclasses.FrozenInstanceError):
        fx.rigid_glue = False
    sc = load_scene_text(scene_text("line", "fixed", {"force": 0.1}, loads={"force": 0.2}))[0]
    prob = Problem(sc)
    assert prob.model.effects.distributed_force and prob.model.effects.stretch_unknown
    res = prob.solve()
    assert res.effects == ("uniform_reference", "stretch_unknown", "distributed_force")
    assert res.to_dict()["effects"] == ["uniform_reference", "stretch_unknown", "distributed_force"]


# -- property: validate exit 0 => solve never exits 2 ------------------------------------------------
END = {
    "line": st.sampled_from(["fixed", "free", {"force": 0.05}, {"position": 1.2}, {"position": None}]),
    "planar": st.sampled_from(["clamped", "pinned", "free", {"force": [0.0, 0.01]}, {"position": None},
                               {"position": [1.0, 0.0], "moment": 0.0}, {"angle": 0.1, "force": [0.0, 0.0]}]),
    "spatial": st.sampled_from(["clamped", "pinned", "free", {"force": [0.0, 0.01, 0.0]},
                                {"position": [0.0, 0.0, 1.0]}, {"position": None},
                                {"moment": [0.0, 0.0, 0.001]}, {"position": [0.0, 0.0, 1.0], "twist": 0.1},
                                {"position": [0.1, 0.0, 0.9], "rotation": [0.0, 0.2, 0.0]}]),
}


@st.composite
def random_scene(draw):
    model = draw(st.sampled_from(registry.names()))
    inext = [draw(st.sampled_from([False, False, True])) for _ in range(2)]  # mostly extensible: valid
    doc = {"model": model,
           "rods": {"minus": ROD[model](1.0, inext[0]),
                    "plus": ROD[model](draw(st.sampled_from([1.0, 1.1])), inext[1])},
           "solve": dict(SMALL), "outputs": {"plots": False}}
    if model == "planar" and draw(st.booleans()):
        doc["boundary"] = "closed"
    else:
        doc["boundary"] = {"start": draw(END[model]), "end": draw(END[model])}
    if model != "line":
        doc["attachment"] = {"distance": 0.1}
    if model == "planar":
        doc["attachment"]["centreline"] = draw(st.sampled_from(["diagonal", 0.0, 0.5, 1.0]))
        if draw(st.booleans()):
            doc["rods"]["minus"]["stiffness"]["coupling"] = 0.001
    if model == "spatial":
        doc["attachment"]["glue"] = draw(st.sampled_from(["free", "rigid", {"elastic": {"stiffness": 0.1}}]))
        doc["solve"]["branches"] = draw(st.sampled_from(["one", "all"]))
    if draw(st.booleans()):
        doc["loads"] = {"force": {"line": 0.05, "planar": [0.0, -0.05], "spatial": [0.0, 0.05, 0.0]}[model]}
    return yaml.safe_dump(doc, sort_keys=False)


@pytest.mark.slow  # ~6 s: a third to a half of the scenes validate, each then a 3-interval solve
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_scene())
def test_a_valid_scene_never_exits_2_in_solve(text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.yaml"
        path.write_text(text)
        if main(["validate", str(path)]) != 0:
            return
        assert main(["solve", str(path), "--out", str(Path(tmp) / "o"), "--no-plots"]) != 2, text
