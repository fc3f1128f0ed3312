"""Per-model rules: which keys a model does not use, and which stiffnesses it needs."""

from __future__ import annotations

from collections.abc import Mapping
from fnmatch import fnmatchcase

from ..errors import join_keypath
from .fields import Ctx

MODELS = ("line", "planar", "spatial")

_BENDING = ("bend", "bend2", "bend_ratio", "twist", "twist_ratio", "coupling")
_SPATIAL_ONLY = ("bend2", "bend_ratio", "twist", "twist_ratio")

# Key-path patterns ('*' = one segment) that a model rejects as "not used by model ...".
UNUSED: dict[str, tuple[str, ...]] = {
    "line": ("rods.*.intrinsic", *(f"rods.*.stiffness.{k}" for k in _BENDING),
             "attachment.distance", "attachment.centreline", "attachment.polar_angle",
             "attachment.glue", "loads.moment", "boundary.*.angle", "boundary.*.moment",
             "solve.branches"),
    "planar": ("rods.*.intrinsic.u1", "rods.*.intrinsic.u3",
               *(f"rods.*.stiffness.{k}" for k in _SPATIAL_ONLY),
               "attachment.polar_angle", "attachment.glue", "solve.branches"),
    "spatial": ("boundary.*.angle", "rods.*.stiffness.coupling"),
}

# Keys a model needs (a missing parent mapping counts as missing).
NEEDED: dict[str, tuple[str, ...]] = {
    "line": (),
    "planar": ("attachment", "attachment.distance"),
    "spatial": ("attachment", "attachment.distance"),
}

# Stiffnesses each rod needs, by model: (key, needed only when extensible).
STIFFNESS_NEEDED: dict[str, tuple[tuple[str, bool], ...]] = {
    "line": (("stretch", True),),
    "planar": (("stretch", True), ("bend", False)),
    "spatial": (("stretch", True), ("bend", False), ("twist", False)),
}

_STIFFNESS_KEYS = {"stretch": "stiffness.stretch", "bend": "stiffness.bend",
                   "twist": "stiffness.twist or stiffness.twist_ratio"}


def _keypaths(value: Mapping, prefix: str = ""):
    for key, sub in value.items():
        path = join_keypath(prefix, str(key))
        yield path
        if isinstance(sub, Mapping):
            yield from _keypaths(sub, path)


def _matches(path: str, pattern: str) -> bool:
    parts, pats = path.split("."), pattern.split(".")
    return len(parts) == len(pats) and all(fnmatchcase(a, p) for a, p in zip(parts, pats))


def check_unused(ctx: Ctx, raw: Mapping, model: str) -> None:
    """Reject keys the model does not use, naming the key and the model."""
    others = [m for m in MODELS if m != model]
    for path in _keypaths(raw):
        for pattern in UNUSED[model]:
            if _matches(path, pattern):
                users = [m for m in others if not any(_matches(path, p) for p in UNUSED[m])]
                hint = f"remove it, or use model {' or '.join(map(repr, users))}" if users else None
                ctx.fail(path, f"only keys used by model {model!r}",
                         found=f"{path.rpartition('.')[2]!r}, which is not used by model {model!r}",
                         hint=hint)


def check_needed(ctx: Ctx, raw: Mapping, model: str) -> None:
    for path in NEEDED[model]:
        node, parent = raw, ""
        for key in path.split("."):
            if not isinstance(node, Mapping) or key not in node:
                ctx.fail(parent, f"a key {key!r} (needed by model {model!r})", found=f"no {key!r}")
            node, parent = node[key], join_keypath(parent, key)


def check_stiffness(ctx: Ctx, rod: dict, keypath: str, model: str, hint: str | None = None) -> None:
    """Each rod has the stiffnesses its model needs (a tension law mu stands in for stretch)."""
    for key, only_extensible in STIFFNESS_NEEDED[model]:
        if only_extensible and rod["inextensible"]:
            continue
        if rod["stiffness"][key] is not None:
            continue
        if key == "stretch" and rod["tension_law"]["mu"] is not None:
            continue
        ctx.fail(keypath, f"a {key} stiffness for model {model!r} ({_STIFFNESS_KEYS[key]}, "
                          "or 'section' + 'material')", found=f"no {key} stiffness",
                 hint=hint or ("or set inextensible: true" if key == "stretch" else None))


def check_line_extensible(ctx: Ctx, rods: dict) -> None:
    if ctx.model == "line" and rods["minus"]["inextensible"] and rods["plus"]["inextensible"]:
        ctx.fail("rods.plus.inextensible", "at most one inextensible rod for model 'line'",
                 found="both rods inextensible",
                 hint="two glued inextensible rods on a line cannot grow differentially")
