"""Commented scene templates for `birod new MODEL [--example NAME]` (each validates; a test
checks it). TEMPLATES[model] lists the examples, the first being the default."""
from __future__ import annotations

from importlib import resources

__all__ = ["TEMPLATES", "template_text"]

TEMPLATES = {"line": ("strip", "pulled"), "planar": ("bimetal", "ring"), "spatial": ("helix", "cantilever")}


def template_text(model: str, example: str | None = None) -> str:
    """The template's YAML text; ValueError naming the valid choices."""
    if model not in TEMPLATES:
        raise ValueError(f"expected a model {', '.join(TEMPLATES)}, found {model!r}")
    name = example or TEMPLATES[model][0]
    if name not in TEMPLATES[model]:
        raise ValueError(f"expected an example of {model}: {', '.join(TEMPLATES[model])}, found {name!r}")
    return resources.files(__package__).joinpath(f"{model}-{name}.yaml").read_text()
