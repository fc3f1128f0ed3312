"""Issue 26 item 3: each `birod` command imports what it uses. The CLI declares its subcommands
from the table cli_commands.COMMANDS and imports the chosen command's module only, so `birod
validate` and `birod new` load neither scipy nor matplotlib and `birod solve --no-plots` no
matplotlib. Each command runs in a fresh interpreter (sys.modules of this one is shared by every
test); the wall time of `birod validate` is benchmarks/cold_path.py's, not a test's."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from birod_ocp.cli import build_parser
from birod_ocp.cli_commands import COMMANDS, command
from birod_ocp.cli_common import default_scene_text

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("scipy", "matplotlib")


def _modules_after(argv, cwd) -> set:
    """The modules imported by `birod ARGV` (cli.main) in a fresh interpreter; asserts exit 0."""
    code = ("import json, sys\nfrom birod_ocp.cli import main\nrc = main(sys.argv[1:])\n"
            "print(json.dumps([rc, sorted(sys.modules)]))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, cwd=cwd, env=env)
    assert out.returncode == 0, out.stderr
    rc, mods = json.loads(out.stdout.strip().splitlines()[-1])
    assert rc == 0, out.stderr
    return set(mods)


def _tops(mods) -> set:
    return {m.split(".")[0] for m in mods}


def test_the_table_declares_every_subcommand_and_each_runner_resolves():
    import argparse

    subs = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)][0]
    assert list(subs.choices) == [c.name for c in COMMANDS]
    assert {c.name for c in COMMANDS} == {"solve", "validate", "accuracy", "sweep", "new", "design", "atlas", "modes",
                                          "fit"}
    for c in COMMANDS:
        assert callable(c.runner()), c.run
        assert command(c.name) is c


def test_declaring_the_parser_imports_no_subcommand_module(tmp_path):
    code = ("import json, sys\nfrom birod_ocp.cli import build_parser\nbuild_parser().parse_args(['new', 'line'])\n"
            "print(json.dumps(sorted(sys.modules)))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    mods = set(json.loads(out.stdout.strip().splitlines()[-1]))
    assert "birod_ocp.cli_commands" in mods  # the probe ran
    for room in ("atlas", "sweep", "design", "scene", "models", "problem", "colloc"):
        assert not any(m == f"birod_ocp.{room}" or m.startswith(f"birod_ocp.{room}.") for m in mods), room
    assert not _tops(mods) & {"numpy", "casadi", *HEAVY}


@pytest.mark.parametrize("scene", ["<default>", "configs/design-bimetal-curvature.yaml",
                                   "configs/fig12-13-potential.yaml", "configs/sweep-bimetal.yaml",
                                   "configs/atlas-fig13.yaml"])
def test_validate_imports_neither_scipy_nor_matplotlib(tmp_path, scene):
    """A design: block (design/spec.py), a 3D branches scene, a sweep: and an atlas: block too."""
    path = tmp_path / "scene.yaml"
    if scene == "<default>":
        path.write_text(default_scene_text())
    else:
        path = ROOT / scene
    mods = _modules_after(["validate", str(path)], tmp_path)
    assert "birod_ocp.scene.loader" in mods  # the scene was loaded and checked
    assert not _tops(mods) & set(HEAVY), sorted(_tops(mods) & set(HEAVY))


@pytest.mark.parametrize("model", ["line", "planar", "spatial"])
def test_new_imports_neither_scipy_nor_matplotlib(tmp_path, model):
    mods = _modules_after(["new", model], tmp_path)
    assert "birod_ocp.templates" in mods
    assert not _tops(mods) & set(HEAVY)


def test_solve_no_plots_imports_no_matplotlib(tmp_path):
    mods = _modules_after(["solve", "--no-plots", "--out", str(tmp_path / "o")], tmp_path)
    assert (tmp_path / "o" / "result.json").exists()
    assert "matplotlib" not in _tops(mods)


def test_solve_with_figures_imports_matplotlib(tmp_path):
    """The counter-check: the probe sees matplotlib when a figure is drawn."""
    mods = _modules_after(["solve", "--out", str(tmp_path / "o")], tmp_path)
    assert list((tmp_path / "o").glob("*.png")) and "matplotlib" in _tops(mods)
