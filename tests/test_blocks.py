"""The driver blocks (sweep:, atlas:, design:) on the scene's declarative fields (issue 29, item 3):
one error format (file:line: key path: expected ..., found ... (did you mean ...?)), their
defaults in the field declarations, one did-you-mean."""
import ast
from pathlib import Path

import pytest
import yaml

from birod_ocp.atlas.spec import ATLAS, parse_spec as parse_atlas
from birod_ocp.cli import main
from birod_ocp.design import design
from birod_ocp.design.spec import DESIGN, VARIABLE, parse_design
from birod_ocp.errors import SceneError
from birod_ocp.scene import load_scene_text
from birod_ocp.sweep.spec import SWEEP, parse_spec as parse_sweep

ROOT = Path(__file__).parents[1]
DESIGN_CFG = ROOT / "configs" / "design-bimetal-curvature.yaml"


def _scene(**blocks):
    doc = yaml.safe_load(DESIGN_CFG.read_text())
    doc.update(blocks)
    text = yaml.safe_dump(doc, sort_keys=False)
    return load_scene_text(text, source="s.yaml")[0], text


def _parse(section, sc):
    block, ctx = sc.keyword_block(section, {})
    now = sc.data["growth"]["time"]
    return {"sweep": lambda: parse_sweep(block, ctx, lambda over: now), "atlas": lambda: parse_atlas(block, ctx),
            "design": lambda: parse_design(sc)}[section]()


@pytest.mark.parametrize("section, block, typo, meant", [
    ("sweep", {"to": 1.0, "stepz": 3}, "stepz", "steps"),
    ("atlas", {"grid": ["growth.time=0:1:2"], "seeed": 1}, "seeed", "seed"),
    ("design", {"variables": {"growth.time": {"lower": 0, "upper": 1, "start": 0.5}},
                "objective": [{"term": "profile", "quantity": "uhat2"}], "hesian": "exact"}, "hesian", "hessian"),
])
def test_an_unknown_key_is_located_with_a_did_you_mean(section, block, typo, meant):
    sc, text = _scene(**{section: block})
    with pytest.raises(SceneError) as info:
        _parse(section, sc)
    e = info.value
    line = next(i for i, t in enumerate(text.splitlines(), 1) if t.strip().startswith(typo + ":"))
    assert (e.source, e.keypath, e.line) == ("s.yaml", f"{section}.{typo}", line)
    assert e.expected.startswith("one of the keys ") and e.found == f"unknown key {typo!r}"
    assert e.hint == f"did you mean {meant!r}?"


def test_a_term_key_typo_is_refused_by_validate(tmp_path, capsys):
    """Was: `wieght: 2` in an objective term was ignored (weight 1), by validate and by design."""
    f = tmp_path / "s.yaml"
    f.write_text(DESIGN_CFG.read_text().replace("quantity: uhat2,", "quantity: uhat2, wieght: 2,"))
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert "design.objective[0].wieght" in err and "did you mean 'weight'?" in err and "Traceback" not in err


def test_constraint_keys_are_checked_at_validate(tmp_path, capsys):
    """Was: a constraint's unknown key or equals + lower were found only when the NLP was built."""
    f = tmp_path / "s.yaml"
    f.write_text(DESIGN_CFG.read_text() + "  constraints:\n    - {quantity: y, equals: 0.1, lower: 0.0}\n")
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f}:" in err and "design.constraints[0].lower" in err and "at most one of 'equals', 'lower'" in err


def test_a_design_keyword_is_named_as_a_keyword():
    """Was: design(scene, starts=0) was reported at design.starts of the scene file."""
    sc, _ = _scene()
    with pytest.raises(SceneError) as info:
        design(sc, starts=0)
    assert (info.value.source, info.value.keypath) == ("<design() arguments>", "starts")
    assert info.value.expected == "an integer in [1, 1000]"


def test_the_defaults_are_the_field_declarations():
    """Absent keys take their Field default (as checked), nothing restated by the parsers."""
    sc, _ = _scene(sweep={"to": 1.0}, atlas={"grid": ["growth.time=0:1:2"]})
    sw, at, de = _parse("sweep", sc), _parse("atlas", sc), _parse("design", sc)
    for spec, declared, absent in ((sw, SWEEP, {"from", "to"}), (at, ATLAS, {"grid"}),
                                   (de, DESIGN, {"variables", "objective", "constraints", "starts"})):
        for key, fld in declared.fields.items():
            if key not in absent and not fld.required:
                got = getattr(spec, key)
                want = fld.default() if callable(fld.default) else fld.default
                assert got == want or (got, want) == ((), []), (key, got, want)
    assert sw.start == sc.data["growth"]["time"]  # 'from' absent: the scene's current value
    v = de.variables[0]
    assert (v.scale, v.smoothness, v.max_jump) == (VARIABLE.fields["scale"].default,
                                                   VARIABLE.fields["smoothness"].default, None)


def test_one_did_you_mean():
    """The hint is spelt once (errors.did_you_mean): no other module calls difflib."""
    users = []
    for path in (ROOT / "birod_ocp").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, (ast.Import, ast.ImportFrom)) else []
            if "difflib" in names or (isinstance(node, ast.ImportFrom) and node.module == "difflib"):
                users.append(path.relative_to(ROOT).as_posix())
    assert users == ["birod_ocp/errors.py"]
