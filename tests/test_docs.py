"""The documentation (issue 23): the generated scene reference lists every key the schema declares,
the README stays short and keeps the set-up commands, and every command of docs/first-hour.md runs.

The site itself is built by `.ci/run` (`mkdocs build --strict`: a broken link, a missing page or a
docstring mkdocstrings cannot read is an error).
"""
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

from birod_ocp.atlas import spec as atlas_spec
from birod_ocp.design import spec as design_spec
from birod_ocp.models import registry
from birod_ocp.scene import attachment, rods, schema, sections
from birod_ocp.scene.fields import Field, Spec
from birod_ocp.sweep import spec as sweep_spec

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
FIRST_HOUR = ROOT / "docs" / "first-hour.md"
SETUP = ("pip install . && birod solve", 'pip install ".[test]" && python -m pytest -q')  # .ci/run runs the second
SCHEMA_MODULES = (schema, rods, attachment, sections, sweep_spec, atlas_spec, design_spec)
BLOCK_TIMEOUT_S = 120  # one block; the page's 11 blocks took 63 s in all on 2 cores shared by 8 (mostly imports)


def _reference():
    spec = importlib.util.spec_from_file_location("scene_reference", ROOT / "docs" / "hooks" / "scene_reference.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


REF = _reference()


# ------------------------------------------------------------------ the scene reference

def declared_specs() -> dict[int, tuple[str, Spec]]:
    """Every Spec the schema modules declare (module-level, or values of a module-level dict), and
    each model's end mapping (sections._end_spec): id -> (where, spec). Walked here, not taken from
    the generator, so a Spec the generator does not place is found."""
    out = {}
    for module in SCHEMA_MODULES:
        for name, value in vars(module).items():
            values = value.items() if isinstance(value, dict) else [("", value)]
            for key, v in values:
                if isinstance(v, Spec):
                    out[id(v)] = (f"{module.__name__}.{name}" + (f"[{key!r}]" if key else ""), v)
    return out


def _section_rows(page: str) -> dict[str, set[str]]:
    """heading -> the keys of its table rows."""
    sections_, heading = {}, None
    for line in page.splitlines():
        if line.startswith("## "):
            heading = line[3:].strip().strip("`")
            sections_[heading] = set()
        m = re.match(r"^\| `([^`]+)` \|", line)
        if m and heading is not None:
            sections_[heading].add(m.group(1))
    return sections_


def missing_from_reference(page: str, blocks, specs: dict) -> list[str]:
    """What a reader would not find: a declared Spec no block places, a key of a block's Spec
    without its row under the block's heading, or a model's end or loads key without its row."""
    rows = _section_rows(page)
    placed = {id(b.spec) for b in blocks}
    missing = [f"{where}: not in the reference" for i, (where, _) in specs.items() if i not in placed]
    for b in blocks:
        got = rows.get(b.path or "<top level>", set())
        missing += [f"{b.path or '<top level>'}.{k}" for k in b.spec.fields if k not in got]
    for model, rules in registry.schema_rules().items():
        # independently of the generator: an end has position and force, a moment if the model has
        # moments, an angle if its ends take one, the frame keys if they hold a frame
        end = {"position", "force"} | ({"moment"} if rules.moment_dim else set()) | \
              ({"angle"} if rules.end_angle else set()) | \
              (set(sections.FRAME_KEYS) | {"slide"} if rules.end_frame else set())
        loads = {"force"} | ({"moment"} if rules.moment_dim else set())
        missing += [f"boundary.<end> ({model}).{k}" for k in end - rows.get(f"boundary.<end> ({model})", set())]
        missing += [f"loads ({model}).{k}" for k in loads - rows.get(f"loads ({model})", set())]
    return missing


def test_every_scene_key_is_in_the_generated_reference():
    specs, blocks = declared_specs(), list(REF.blocks())
    assert len(specs) >= 30  # the walk found the declarations (32 today)
    page = REF.render()
    assert missing_from_reference(page, blocks, specs) == []
    n_rows = len(re.findall(r"^\| `", page, flags=re.M))
    assert n_rows >= sum(len(s.fields) for _, s in specs.values())  # every declared field is a row


def test_the_reference_check_can_fail(monkeypatch):
    """A key dropped from the page, and a Spec declared but placed nowhere, are both reported."""
    specs, blocks = declared_specs(), list(REF.blocks())
    page = REF.render().replace("| `max_intervals` |", "| max_intervals |")
    assert missing_from_reference(page, blocks, specs) == ["solve.max_intervals"]
    monkeypatch.setattr(sections, "NEW_BLOCK", Spec({"k": Field(lambda c, v, p: v)}), raising=False)
    assert missing_from_reference(REF.render(), blocks, declared_specs()) == \
        ["birod_ocp.scene.sections.NEW_BLOCK: not in the reference"]


def test_the_reference_rows_say_what_the_checks_expect():
    """Spot checks of the derived columns against the declarations they come from."""
    page = REF.render()
    assert "| `intervals` | an integer in [1, 8192] | `40` | all |" in page          # sections.SOLVE
    assert "| `length` | a number &gt; 0 | **required** | all |" in page             # rods.ROD
    assert "| `bend_ratio` | a number or an expression in s0, t | — | spatial |" in page  # planar/line reject it
    assert "| `coupling` | a number or an expression in s0, t | — | planar |" in page


def test_the_api_reference_documents_every_public_name():
    """Each name of the public modules' __all__ has its mkdocstrings entry, under the module that
    defines it (the package's names are lazy: their objects say where they live)."""
    import importlib

    page = (ROOT / "docs" / "reference" / "api.md").read_text()
    entries = set(re.findall(r"^::: (\S+)$", page, flags=re.M))
    names = []
    for module in ("birod_ocp", "birod_ocp.sweep", "birod_ocp.atlas", "birod_ocp.design"):
        mod = importlib.import_module(module)
        names += [getattr(mod, name) for name in mod.__all__]
    assert len(names) >= 20
    assert [f"{o.__module__}.{o.__qualname__}" for o in names
            if f"{o.__module__}.{o.__qualname__}" not in entries] == []


# ------------------------------------------------------------------ README

def test_readme_is_short_and_keeps_the_set_up_commands():
    text = README.read_text()
    assert len(text.splitlines()) <= 250
    blocks = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    for command in SETUP:
        assert f"{command}\n" in blocks, command  # each alone in its own block, verbatim
    ci = (ROOT / ".ci" / "run").read_text()
    assert SETUP[1] in ci  # CI runs the second command as written
    assert ci.index(SETUP[1]) < ci.index("mkdocs build --strict")  # ... and then builds the site strictly


def test_readme_links_resolve():
    """Every relative link and image of the README names a file of the repository (the site's
    pages are under docs/, the figures of the tour under docs/figures and docs/tutorial)."""
    targets = re.findall(r"\]\(([^)#\s]+)[^)]*\)", README.read_text())
    local = [t for t in targets if not re.match(r"[a-z]+://", t)]
    assert len(local) >= 10
    assert [t for t in local if not (ROOT / t).exists()] == []
    assert sum(t.endswith(".png") for t in local) >= 4  # solve, sweep, design, atlas


def test_readme_tour_commands_parse_and_its_scenes_validate(monkeypatch):
    """The tour's commands are those the CLI accepts, on scenes that validate (the tutorial runs the
    solve and the sweep, docs/first-hour.md the design and the atlas); its Python lines run."""
    import shlex

    from birod_ocp import load_scenes
    from birod_ocp.cli import build_parser

    text = README.read_text()
    commands = [b.strip() for b in re.findall(r"```bash\n(.*?)```", text, flags=re.S) if b.strip() not in SETUP]
    assert [shlex.split(c)[1] for c in commands] == ["solve", "sweep", "design", "atlas"]
    for command in commands:
        words = shlex.split(command)
        assert words[0] == "birod"
        args = build_parser().parse_args(words[1:])
        assert load_scenes(ROOT / args.scene)
    python, = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    monkeypatch.chdir(ROOT)
    names: dict = {}
    exec(compile(python, "README.md", "exec"), names)
    assert names["res"].success and names["hot"].success
    assert names["hot"].parameters["t"] == 500.0


# ------------------------------------------------------------------ docs/first-hour.md

def first_hour_blocks() -> list[tuple[str, str]]:
    return re.findall(r"```(bash|python)\n(.*?)```", FIRST_HOUR.read_text(), flags=re.S)


def test_first_hour_commands_run(tmp_path):
    """Each bash block of the page runs in a fresh directory holding the repository's configs/ (as
    a clone's root does), in order, with `birod` this checkout's CLI; each python block too. The
    install line is not run here: it is the README's first set-up command (checked above)."""
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    prelude = f'set -euo pipefail\nbirod() {{ "{sys.executable}" -m birod_ocp.cli "$@"; }}\n'
    blocks = first_hour_blocks()
    assert [lang for lang, _ in blocks].count("bash") >= 6
    ran = 0
    for lang, body in blocks:
        if lang == "bash" and body.strip() == "pip install .":
            assert SETUP[0].startswith(body.strip())
            continue
        cmd = ["bash", "-c", prelude + body] if lang == "bash" else [sys.executable, "-c", body]
        proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=BLOCK_TIMEOUT_S)
        assert proc.returncode == 0, f"{body}\n--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"
        assert "Traceback" not in proc.stderr
        ran += 1
    assert ran == len(blocks) - 1
    # what the page says each step leaves behind
    for path in ("birod-out/result.json", "my-strip/shape.png", "hotter/result.json", "my-sweep/sweep.csv",
                 "flat/designed.yaml", "flat-check/result.json", "atlas/atlas.csv", "atlas/atlas.png"):
        assert (tmp_path / path).is_file(), path
    assert len((tmp_path / "atlas" / "atlas.csv").read_text().splitlines()) == 1 + 27  # 9 x 3 points


def test_first_hour_mistakes_are_the_documented_ones(tmp_path):
    """The page promises exit code 2 and a did-you-mean for its two mistakes: check both."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    scene = tmp_path / "my-strip.yaml"
    scene.write_text(subprocess.run([sys.executable, "-m", "birod_ocp.cli", "new", "planar"], env=env,
                                    capture_output=True, text=True, check=True).stdout)
    for setting, words in (("solve.intervals=0", "expected an integer in [1, 8192], found 0"),
                           ("solve.intervls=80", "did you mean 'intervals'?")):
        assert f"--set {setting}" in FIRST_HOUR.read_text()
        proc = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "validate", str(scene), "--set", setting],
                              env=env, capture_output=True, text=True)
        assert proc.returncode == 2 and words in proc.stderr, proc.stderr
