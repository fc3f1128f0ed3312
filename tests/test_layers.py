"""The package's floors (issue 29): tools/layers.py reads the import graph with ast and checks it
against its one declaration of floors; these tests run it in-process, on the package and on small
packages written here whose violations are known by construction."""
import ast
import importlib.util
import re
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "birod_ocp"
_spec = importlib.util.spec_from_file_location("tools_layers", ROOT / "tools" / "layers.py")
layers = sys.modules["tools_layers"] = importlib.util.module_from_spec(_spec)  # dataclasses look it up
_spec.loader.exec_module(layers)

# Violations of today's code, each by its key (no line numbers). The set must match exactly: a new
# violation fails, and so does a listed one that is gone (then delete its line here).
KNOWN_VIOLATIONS: set[str] = set()  # none left (the strategy restructure and models/balance.py)


@pytest.fixture(scope="module")
def violations():
    return layers.check()  # ~1 s: ast of the whole package


def test_floors_hold_but_for_the_known_violations(violations):
    found = {v.key: v.text for v in violations}
    new = sorted(found.keys() - KNOWN_VIOLATIONS)
    assert not new, "imports against the floors of tools/layers.py:\n" + "\n".join(found[k] for k in new)
    gone = sorted(KNOWN_VIOLATIONS - found.keys())
    assert not gone, "fixed: delete from KNOWN_VIOLATIONS in tests/test_layers.py:\n" + "\n".join(gone)


def _function_level_problem_imports(package: Path) -> set[str]:
    """A second reading, independent of the tool (grep's question asked of the AST): every
    `import` of the name Problem, or of the module problem, inside a function body, as
    "file in Class.function"; the package's own lazy __getattr__ (its public API) excepted."""
    out = set()

    def walk(node, scope, in_function):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                walk(child, [*scope, child.name], in_function or not isinstance(child, ast.ClassDef))
            elif isinstance(child, (ast.Import, ast.ImportFrom)) and in_function:
                names = {a.name.split(".")[-1] for a in child.names}
                if "Problem" in names or "problem" in names:
                    out.add(f"{rel} in {'.'.join(scope)}")
            else:
                walk(child, scope, in_function)

    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package.parent).as_posix()
        if rel == f"{package.name}/__init__.py":
            continue
        walk(ast.parse(path.read_text(encoding="utf-8")), [], False)
    return out


def test_no_function_level_problem_import_but_the_known_ones(violations):
    prefix = "function-level Problem import: "
    known = {k.removeprefix(prefix) for k in KNOWN_VIOLATIONS if k.startswith(prefix)}
    found = _function_level_problem_imports(PACKAGE)
    assert found == known, f"new: {sorted(found - known)}; gone (delete them): {sorted(known - found)}"
    # and the tool's own rule sees the same imports
    assert {v.key.removeprefix(prefix) for v in violations if v.rule == "deferred"} == found


def _write(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / "pkg" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return root / "pkg"


FLOORS = (("low", {"base": "", "util": ""}), ("mid", {"core/": ""}), ("high", {"problem": "", "app/": ""}),
          ("top", {"__init__": ""}))


def test_a_clean_package_passes(tmp_path):
    pkg = _write(tmp_path, {
        "__init__.py": "",
        "base.py": "from . import util\n",  # same floor, one way
        "util.py": "",
        "core/__init__.py": "from .impl import f\n",
        "core/impl.py": "from ..base import x\nimport pkg.util\n",
        "problem.py": "from .core import impl\nclass Problem: pass\n",
        "app/__init__.py": "from ..problem import Problem\n",
    })
    assert layers.check(pkg, FLOORS) == []


def test_each_rule_catches_its_violation(tmp_path):
    pkg = _write(tmp_path, {
        "__init__.py": "def __getattr__(name):\n    from .problem import Problem\n    return Problem\n",
        "base.py": "from . import util\n",
        "util.py": "import importlib\nM = importlib.import_module('pkg.base')\n",  # by name: a cycle base-util
        "core/__init__.py": "",
        "core/impl.py": textwrap.dedent("""\
            from typing import TYPE_CHECKING
            from ..problem import solve
            if TYPE_CHECKING:
                from pkg.app import App
            def late():
                from .. import problem
            """),
        "problem.py": "class Problem: pass\ndef solve(): pass\n",
        "app/__init__.py": "class App:\n    def run(self):\n        from ..problem import Problem\n",
        "extra.py": "",
    })
    keys = {v.key for v in layers.check(pkg, FLOORS)}
    assert keys == {
        "undeclared room: extra",
        "upward: pkg.core.impl -> pkg.problem (module)",
        "upward: pkg.core.impl -> pkg.app (type-checking)",
        "upward: pkg.core.impl -> pkg.problem (function)",
        "cycle: base util",
        "function-level Problem import: pkg/core/impl.py in late",
        "function-level Problem import: pkg/app/__init__.py in App.run",
    }  # and not the package __init__'s lazy __getattr__
    text = "\n".join(v.text for v in layers.check(pkg, FLOORS))
    assert "pkg/core/impl.py:2: from pkg.problem import solve [module]" in text
    assert "core (floor 2, mid) imports problem (floor 3, high)" in text


def test_check_exits_1_and_lists_each_violation(violations, capsys):
    found = violations
    assert layers.main(["--check"]) == (1 if found else 0)
    out = capsys.readouterr().out
    assert all(v.text in out for v in found)
    assert f"{len(found)} violation(s)" in out


def test_architecture_doc_has_the_tools_floor_table():
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    table = re.search(r"<!-- floors: python tools/layers.py --markdown -->\n(.*?)\n<!-- /floors -->", doc, re.S)
    assert table, "docs/architecture.md lost its generated floor table"
    assert table.group(1) == layers.markdown(), "regenerate: python tools/layers.py --markdown"


def test_every_room_of_the_package_is_declared_and_drawn(tmp_path):
    rooms = {layers.room(m) for m in layers.modules(PACKAGE)}
    assert rooms <= set(layers.floor_of())
    png = tmp_path / "architecture.png"
    layers.draw(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
