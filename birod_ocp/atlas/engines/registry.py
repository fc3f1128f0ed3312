"""The atlas engines: where the points are solved, every engine by its name.

To add one, write `birod_ocp/atlas/engines/<name>.py` -- a `base.Engine` subclass with its
`name`, `from_spec(spec)`, `start`, `submit`, `wait`, `close` (and `check(spec)` when it can
fail before the run, e.g. an unreachable cluster), with `ENGINE = <Class>` at the end -- and add
the module to PLUGINS below (one line). `run_atlas(..., engine="<name>")` then runs on it;
tests/test_engines.py checks the module is listed and that an engine gives the serial table.
"""
from __future__ import annotations

from . import dask, processes, serial
from .base import Engine

__all__ = ["PLUGINS", "REGISTRY", "UnknownEngine", "by_name", "spec", "names", "name_for", "make"]

PLUGINS = (serial, processes, dask)  # one entry per engine module


def by_name(plugins) -> dict[str, type[Engine]]:
    """{name: engine class} of plugin modules (each with its ENGINE), in their order."""
    return {m.ENGINE.name: m.ENGINE for m in plugins}


REGISTRY: dict[str, type[Engine]] = by_name(PLUGINS)


class UnknownEngine(ValueError):
    """An engine name that this version of birod_ocp does not have."""


def names() -> tuple[str, ...]:
    return tuple(REGISTRY)


def spec(name: str) -> type[Engine]:
    if name not in REGISTRY:
        raise UnknownEngine(f"no atlas engine {name!r} in this version of birod_ocp "
                            f"(available: {', '.join(REGISTRY)})")
    return REGISTRY[name]


def name_for(atlas_spec) -> str:
    """The engine an atlas block asks for by its keys: `dask` (an address or local), `workers`
    >= 1 (local processes), else serial (in this process)."""
    if atlas_spec.dask:
        return dask.ENGINE.name
    return processes.ENGINE.name if atlas_spec.workers else serial.ENGINE.name


def make(name: str, atlas_spec) -> Engine:
    """The engine `name` for an AtlasSpec, not started."""
    return spec(name).from_spec(atlas_spec)
