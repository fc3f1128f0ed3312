"""The scene-format reference page, generated from the schema's own field declarations.

Every table row is one `Field` of a `Spec` (birod_ocp/scene/fields.py) declared by the scene
schema (scene/schema.py, rods.py, attachment.py, sections.py) or by a driver's block (sweep/spec.py,
atlas/spec.py, design/spec.py): its key, what its check expects (the check's own error text,
obtained by handing it a value no check accepts), its default, the models that use it (from each
model's SchemaRules) and its declared doc. Nothing here is written by hand except where each
mapping sits in a scene (``BLOCKS``), so the page cannot drift from the validator;
tests/test_docs.py checks that every Spec the schema modules declare is listed here.

MkDocs runs this file as a hook (mkdocs.yml ``hooks:``): ``on_files`` adds the page
``reference/scene.md``. ``python docs/hooks/scene_reference.py`` prints it.
"""
from __future__ import annotations

import html
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout's package, not an installed one

from birod_ocp.atlas import spec as atlas_spec  # noqa: E402
from birod_ocp.design import spec as design_spec  # noqa: E402
from birod_ocp.errors import SceneError  # noqa: E402
from birod_ocp.models import registry  # noqa: E402
from birod_ocp.scene import attachment, rods, schema, sections  # noqa: E402
from birod_ocp.scene.fields import REQUIRED, Ctx, Field, Spec  # noqa: E402
from birod_ocp.sweep import spec as sweep_spec  # noqa: E402

PAGE = "reference/scene.md"
MODULES = (schema, rods, attachment, sections, sweep_spec, atlas_spec, design_spec)  # where Specs are declared
MODELS = registry.names()


@dataclass(frozen=True)
class Block:
    """One mapping of a scene: where it sits (``path``, placeholders in <>), its Spec, and for
    which models (None: every model the key paths allow)."""

    path: str
    spec: Spec
    note: str = ""
    models: tuple[str, ...] | None = None


def _probe_keys(check: Callable, rules) -> tuple[str, ...]:
    """The keys a mapping check built at validation time accepts (the loads: its Spec depends on
    the model's dimensions): hand it an unknown key and read the keys its error lists."""
    ctx = Ctx("<reference>")
    ctx.rules = rules
    try:
        check(ctx, {"\0": 0})
    except SceneError as exc:
        prefix = "one of the keys "
        if exc.expected.startswith(prefix):
            return tuple(k.strip() for k in exc.expected[len(prefix):].split(","))
    raise RuntimeError("the loads check no longer reports its keys: update docs/hooks/scene_reference.py")


def _loads_spec(rules) -> Spec:
    """The loads: mapping of one model, rebuilt from the keys its check accepts (sections.check_loads
    declares its fields inline, from the model's dimensions)."""
    keys = _probe_keys(lambda ctx, value: sections.check_loads(ctx, value, rods={}), rules)
    doc = {"force": "distributed force per unit reference length, expr(s0, t) per component",
           "moment": "distributed moment per unit reference length, expr(s0, t) per component"}
    return Spec({k: Field(lambda c, v, p: v, doc=doc.get(k, "")) for k in keys})


def blocks() -> Iterator[Block]:
    """Every mapping of the scene format, in the order of a scene file."""
    yield Block("", schema.TOP, "The top level of a scene document.")
    yield Block("units", sections.UNITS, "Labels of the units (figures, csv headers); numbers are not converted.")
    yield Block("rods.<rod>", rods.ROD, "`<rod>` is `minus` or `plus`; both are required.")
    yield Block("rods.<rod>.stiffness", rods.STIFFNESS, "Each an expr(s0, t), > 0 on the rod (coupling: any sign).")
    for shape, spec in rods.SECTIONS.items():
        yield Block(f"rods.<rod>.section ({shape})", spec, f"`shape: {shape}`.")
    yield Block("rods.<rod>.material", rods.MATERIAL, "Needs a `section`.")
    for law, spec in rods.LAWS.items():
        yield Block(f"rods.<rod>.tension_law.{law}", spec, f"`tension_law: {law}` or `{{{law}: {{...}}}}`.")
    yield Block("rods.<rod>.intrinsic", rods.INTRINSIC, "Intrinsic Darboux vector per unit reference length.")
    yield Block("attachment", attachment.ATTACHMENT, "How the sub-rods are glued.")
    yield Block("attachment.polar_angle", attachment.POLAR)
    for kind, spec in attachment.GLUES.items():
        yield Block(f"attachment.glue.{kind}", spec, f"`glue: {{{kind}: {{...}}}}` (also the strings `free`, `rigid`).")
    yield Block("growth", attachment.GROWTH)
    yield Block("growth.<rod>", attachment.ROD_GROWTH)
    rules = registry.schema_rules()
    for model in MODELS:
        yield Block(f"loads ({model})", _loads_spec(rules[model]), models=(model,))
    for model in MODELS:
        kinds = " \\| ".join(f"`{k}`" for k in rules[model].end_kinds)
        yield Block(f"boundary.<end> ({model})", sections._end_spec(rules[model]),
                    f"`<end>` is `start` or `end`: a string ({kinds}) or this mapping.", models=(model,))
    yield Block("boundary.<end>.slide", sections.SLIDE,
                models=tuple(m for m in MODELS if rules[m].end_frame))
    yield Block("boundary.closed", sections.RING, "`boundary: closed` or `{closed: {...}}`: a ring.",
                models=tuple(m for m in MODELS if rules[m].closed_ring))
    yield Block("solve", sections.SOLVE, "Discretisation and solver settings.")
    yield Block("solve.homotopy", sections.HOMOTOPY, "Also the strings `auto` and `off` (the mode).")
    yield Block("solve.deflation", sections.DEFLATION, "The search of `solve.branches: all` on line and planar scenes.")
    yield Block("outputs", sections.OUTPUTS)
    yield Block("sweep", sweep_spec.SWEEP, "Read by `birod sweep` (its flags override these keys).")
    yield Block("atlas", atlas_spec.ATLAS, "Read by `birod atlas` (its flags override these keys).")
    yield Block("design", design_spec.DESIGN, "Read by `birod validate` and `birod design`.")
    yield Block("design.variables.<name>", design_spec.VARIABLE,
                "`<name>`: a parameter symbol or a promotable key path.")
    for kind, spec in design_spec.TERM_SPECS.items():
        yield Block(f"design.objective[i] ({kind})", spec, f"An objective term `term: {kind}`.")
    yield Block("design.constraints[i]", design_spec.CONSTRAINT)


# ---------------------------------------------------------------- one row per field

class _Unaccepted:
    """A value no check accepts: its error says what the check expects."""

    def __repr__(self) -> str:
        return "<probe>"


def expects(field: Field, rules=None) -> str:
    """What ``field``'s check expects, in its own words ('' for a mapping checked later)."""
    ctx = Ctx("<reference>")
    ctx.rules = rules
    try:
        field.check(ctx, _Unaccepted(), "key")
    except SceneError as exc:
        return exc.expected
    except Exception:  # a check that needs more context than a bare Ctx (none does today)
        return ""
    return ""  # a pass-through: the mapping is validated by its own block below


def default(field: Field) -> str:
    if field.default is REQUIRED:
        return "**required**"
    value = field.default() if callable(field.default) else field.default
    if isinstance(value, dict) and "kind" in value:
        value = value["kind"]
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "`true`" if value else "`false`"
    if isinstance(value, (list, tuple, dict)):
        return "`[]`" if isinstance(value, (list, tuple)) and not value else "`{}`" if not value else f"`{value}`"
    if isinstance(value, float):
        return f"`{value:g}`"
    return f"`{value}`"


def _concrete(path: str) -> str:
    return path.split(" (")[0].replace("<rod>", "minus").replace("<end>", "start")


def users(keypath: str) -> tuple[str, ...]:
    """The models that accept ``keypath`` (none of its prefixes matches one of their unused patterns)."""
    rules = registry.schema_rules()
    parts = keypath.split(".")
    prefixes = [".".join(parts[:i]) for i in range(1, len(parts) + 1)]

    def unused(model: str) -> bool:
        return any(len(p.split(".")) == len(pat.split(".")) and
                   all(fnmatchcase(a, b) for a, b in zip(p.split("."), pat.split(".")))
                   for p in prefixes for pat in rules[model].unused)
    return tuple(m for m in MODELS if not unused(m))


def _text(s: str) -> str:
    return html.escape(s, quote=False).replace("|", "&#124;").replace("*", "\\*").replace("_", "\\_")


# keys validated by a function of their own rather than a Spec (scene/parameters.py)
ELSEWHERE = {"parameters": "a mapping: named symbols `name: number` and promoted key paths `key.path: null` "
                           "([Parameters](../guide/parameters.md))"}


def _described(block: Block, key: str, text: str, paths: set[str]) -> str:
    """The check's words, or for a mapping checked later, where its table is."""
    if text:
        return _text(text)
    path = ".".join(p for p in (block.path, key) if p)
    if path in ELSEWHERE:
        return ELSEWHERE[path]
    if any(p == path or p.startswith((path + ".", path + " (")) for p in paths):
        return "a mapping (its table below)"
    return ""


def rows(block: Block, paths: set[str]) -> Iterator[str]:
    rules = registry.schema_rules()
    model_rules = rules[block.models[0]] if block.models and len(block.models) == 1 else None
    for key, fld in block.spec.fields.items():
        path = ".".join(p for p in (_concrete(block.path), key) if p)
        models = block.models or users(path)
        used = "all" if set(models) == set(MODELS) else ", ".join(models) or "none"
        yield (f"| `{key}` | {_described(block, key, expects(fld, model_rules), paths)} | {default(fld)} | "
               f"{used} | {_text(fld.doc)} |")


def render() -> str:
    out = ["# Scene reference", "",
           "Generated from the field declarations of the scene schema and of the drivers' blocks "
           "(`birod_ocp/scene/*.py`, `sweep/spec.py`, `atlas/spec.py`, `design/spec.py`) when the site is "
           "built, so it lists exactly the keys the validator accepts. *Expects* is the check's own "
           "wording (what an error would say); an empty cell is a mapping described by its own table. "
           "For the meaning of each key, the forms of the values and worked examples see the "
           "[scene format guide](../guide/scene-format.md).", ""]
    every = list(blocks())
    paths = {b.path for b in every}
    for block in every:
        out += [f"## `{block.path or '<top level>'}`", ""]
        if block.note:
            out += [block.note, ""]
        if block.spec.exclusive:
            groups = "; ".join(", ".join(f"`{k}`" for k in g) for g in block.spec.exclusive)
            out += [f"At most one of each group: {groups}.", ""]
        if not block.spec.fields:
            out += ["No keys.", ""]
            continue
        out += ["| key | expects | default | models | doc |", "|---|---|---|---|---|", *rows(block, paths), ""]
    return "\n".join(out)


def on_files(files, config):
    """MkDocs hook: add the generated page."""
    from mkdocs.structure.files import File  # here: the tests import this module without mkdocs
    files.append(File.generated(config, PAGE, content=render()))
    return files


if __name__ == "__main__":
    print(render())
