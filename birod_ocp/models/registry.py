"""The model plug-ins: every model's declaration (`ModelSpec`, models/spec.py) by its name.

A new model is one module (its physics, typed effects and `SPEC`) plus its entry in PLUGINS
below. Nothing outside this registry dispatches on a model's name: the scene schema asks
`schema_rules`, the CLI, figures and sweeps ask `spec(name)` for checks and capabilities.
"""
from __future__ import annotations

from . import line, planar, spatial
from .spec import ModelSpec

__all__ = ["REGISTRY", "ModelNotAvailable", "spec", "names", "schema_rules"]

PLUGINS = (line, planar, spatial)  # one entry per model module
REGISTRY: dict[str, ModelSpec] = {m.SPEC.name: m.SPEC for m in PLUGINS}


class ModelNotAvailable(Exception):
    """The scene names a model that this version of birod_ocp does not have."""


def names() -> tuple[str, ...]:
    return tuple(REGISTRY)


def spec(name: str) -> ModelSpec:
    if name not in REGISTRY:
        raise ModelNotAvailable(f"model {name!r} is not available in this version of birod_ocp "
                                f"(available: {', '.join(sorted(REGISTRY))})")
    return REGISTRY[name]


def schema_rules() -> dict:
    """name -> SchemaRules of every model (the scene validator names the other models that use a
    key one model rejects)."""
    return {n: s.schema for n, s in REGISTRY.items()}
