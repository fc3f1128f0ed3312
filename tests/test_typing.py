"""The typed public API (issue 28): every public function and method of the names users import
(docs/guide/python-api.md) is annotated, and mypy (pyproject [tool.mypy]: the public modules at its
default strictness) finds no error in them."""
import inspect
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import birod_ocp
from birod_ocp.atlas import AtlasResult, atlas, resolve, run_atlas
from birod_ocp.design import DesignResult, design
from birod_ocp.problem import Problem, ProblemSpec, solve_scene
from birod_ocp.result import SolveResult
from birod_ocp.scene import Scene, build_scene, load_scene_text, load_scenes
from birod_ocp.sweep import Step, SweepResult, run_sweep, sweep

ROOT = Path(__file__).resolve().parents[1]
FUNCTIONS = (load_scenes, load_scene_text, build_scene, solve_scene, sweep, run_sweep, atlas, run_atlas,
             resolve, design)
CLASSES = (Scene, Problem, ProblemSpec, SolveResult, Step, SweepResult, AtlasResult, DesignResult)


def _public_callables():
    yield from ((f.__qualname__, f) for f in FUNCTIONS)
    for cls in CLASSES:
        for name, member in vars(cls).items():
            if name.startswith("_") and name != "__init__":
                continue
            member = member.fget if isinstance(member, property) else member
            member = member.__func__ if isinstance(member, (classmethod, staticmethod)) else member
            if inspect.isfunction(member) and not (name == "__init__" and "dataclass" in repr(cls.__init__)):
                yield f"{cls.__name__}.{name}", member


def _unannotated(fn) -> list[str]:
    sig = inspect.signature(fn)
    missing = [p.name for p in sig.parameters.values()
               if p.name not in ("self", "cls") and p.annotation is inspect.Parameter.empty]
    if sig.return_annotation is inspect.Signature.empty:
        missing.append("return")
    return missing


def test_public_api_is_annotated():
    names = dict(_public_callables())
    assert "Problem.solve" in names and "run_atlas" in names and "SolveResult.failed" in names  # the walk sees them
    missing = {name: m for name, fn in names.items() if (m := _unannotated(fn))}
    assert not missing, f"public callables without annotations (parameter or return): {missing}"


def test_the_package_is_marked_typed():
    assert (Path(birod_ocp.__file__).parent / "py.typed").is_file()  # PEP 561: checkers read our annotations


def test_mypy_finds_no_error_in_the_public_modules():
    """mypy with the project's configuration (files, strictness) on the public modules; the cache
    goes nowhere (os.devnull), so nothing is written into the source tree."""
    proc = subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", os.devnull], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    files = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]["files"]
    checked = re.search(r"Success: no issues found in (\d+) source files", proc.stdout)
    assert checked and int(checked.group(1)) == len(files) >= 14, proc.stdout  # every listed module was checked
