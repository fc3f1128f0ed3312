"""The continuation steppers (continuation/stepper.py: one `Stepper` interface), by name.

To add one: write its module (a class with the Stepper's name, needs_parameter, needs_square,
begin and step, and `STEPPER = ThatClass()`) and add the module to PLUGINS below. Its name is
then a value of `sweep.method` (scene, CLI `--method`, Python `sweep(method=...)`), and the
sweep driver steps with it; nothing else dispatches on a method's name.
"""
from __future__ import annotations

from . import natural, pseudo
from .stepper import Stepper

__all__ = ["PLUGINS", "REGISTRY", "by_name", "stepper", "names"]

PLUGINS = (natural, pseudo)  # one entry per stepper module


def by_name(plugins) -> dict[str, Stepper]:
    """{name: stepper} of plugin modules (each with its STEPPER), in their order."""
    return {m.STEPPER.name: m.STEPPER for m in plugins}


REGISTRY: dict[str, Stepper] = by_name(PLUGINS)


def names() -> tuple[str, ...]:
    return tuple(REGISTRY)


def stepper(name: str) -> Stepper:
    if name not in REGISTRY:
        raise KeyError(f"continuation method {name!r} is not available (available: {', '.join(REGISTRY)})")
    return REGISTRY[name]
