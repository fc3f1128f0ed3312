"""Commented scene templates for `birod new MODEL [--example NAME]` (each validates; a test
checks it). Each model declares its templates (ModelSpec.templates), the first being the default."""
from __future__ import annotations

from importlib import resources

__all__ = ["templates", "template_text"]


def templates() -> dict:
    """{model: its template names} from the registry."""
    from ..models import registry

    return {n: registry.spec(n).templates for n in registry.names()}


def template_text(model: str, example: str | None = None) -> str:
    """The template's YAML text; ValueError naming the valid choices."""
    table = templates()
    if model not in table:
        raise ValueError(f"expected a model {', '.join(table)}, found {model!r}")
    name = example or table[model][0]
    if name not in table[model]:
        raise ValueError(f"expected an example of {model}: {', '.join(table[model])}, found {name!r}")
    return resources.files(__package__).joinpath(f"{model}-{name}.yaml").read_text()
