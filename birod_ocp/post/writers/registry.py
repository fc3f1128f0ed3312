"""The output writers: every file format by its name (`--format`), one module each.

To add one, write `birod_ocp/post/writers/<name>.py` -- a `base.Writer` subclass declaring
`name`, `suffixes`, `kinds` (any of "solution", "sweep", "atlas") and one method per kind
(`write_solution(data, out)`, `write_sweep(data, out)`, `write_table(data, out)`, each returning
the paths written below `out`), with `WRITER = <Class>()` at the end -- and add the module to
PLUGINS below (one line). `birod solve` and `birod sweep` then accept it in `--format` (and
`all`), the atlas writes its table with it; tests/test_writers.py checks the module is listed.
"""
from __future__ import annotations

from . import csv, npz, parquet, vtk
from .base import Writer

__all__ = ["PLUGINS", "REGISTRY", "UnknownWriter", "by_name", "spec", "names", "chosen", "parse_formats"]

PLUGINS = (npz, csv, vtk, parquet)  # one entry per writer module; the order files are written in


def by_name(plugins) -> dict[str, Writer]:
    """{name: writer} of plugin modules (each with its WRITER), in their order."""
    return {m.WRITER.name: m.WRITER for m in plugins}


REGISTRY: dict[str, Writer] = by_name(PLUGINS)


class UnknownWriter(ValueError):
    """A format name that no writer of this version of birod_ocp has."""


def names(kind: str | None = None) -> tuple[str, ...]:
    """Every writer's name, or those that can write `kind` (solution | sweep | atlas)."""
    return tuple(n for n, w in REGISTRY.items() if kind is None or w.can_write(kind))


def spec(name: str) -> Writer:
    if name not in REGISTRY:
        raise UnknownWriter(f"no output writer {name!r} in this version of birod_ocp "
                            f"(available: {', '.join(REGISTRY)})")
    return REGISTRY[name]


def chosen(kind: str, formats=None) -> list[Writer]:
    """The writers of `kind` among `formats` (None: all of that kind), in registry order."""
    return [w for n, w in REGISTRY.items() if w.can_write(kind) and (formats is None or n in formats)]


def parse_formats(text: str) -> tuple:
    """'npz,csv' -> ('npz', 'csv'); 'all' -> every solution format; ValueError naming the bad entry.
    The names are those of the writers of a solution or a sweep (an atlas writes every table format)."""
    every = names("solution")
    known = tuple(n for n in REGISTRY if n in every or n in names("sweep"))
    items = [t.strip().lower() for t in str(text).split(",") if t.strip()]
    if items == ["all"]:
        return every
    bad = [t for t in items if t not in known]
    if bad or not items:
        raise ValueError(f"expected a comma-separated subset of {','.join(known)} (or all), found {text!r}")
    return tuple(dict.fromkeys(items))
