"""Loading scene files into validated, frozen :class:`Scene` objects.

>>> scenes = load_scenes("bimetal.yaml", overrides=["solve.intervals=80"])
>>> scenes[0].data["rods"]["minus"]["stiffness"]["bend"].value
"""

from __future__ import annotations

import copy
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import yaml

from ..errors import SceneError
from .fields import Ctx
from .magnitudes import check_magnitudes
from .schema import validate
from .yamlnodes import apply_overrides, load_documents

__all__ = ["Scene", "load_scenes", "load_scene_text", "build_scene"]


@dataclass(frozen=True, eq=False)
class Scene:
    """One validated scene.

    ``data`` is the normalized dict (a fresh deep copy on each access; Exprs are shared, they
    are immutable); ``raw`` the document as validated (overrides applied); ``source`` the file
    name; ``overrides`` the ``--set`` strings applied.
    """

    source: str
    _data: dict = field(repr=False)
    _document: object = field(repr=False)          # the document before overrides
    _lines: Mapping = field(repr=False)
    overrides: tuple[str, ...] = ()
    _raw: object = field(default=None, repr=False)  # the document after overrides
    _overridden: frozenset = field(default=frozenset(), repr=False)

    @property
    def name(self) -> str:
        return self._data["name"]

    @property
    def model(self) -> str:
        return self._data["model"]

    @property
    def data(self) -> dict:
        return copy.deepcopy(self._data)

    @property
    def raw(self) -> dict:
        return copy.deepcopy(self._raw)

    def _ctx(self) -> Ctx:
        return Ctx(self.source, self._lines, self._overridden, self.model,
                   self._data["growth"]["time"])

    def where(self, keypath: str) -> int | None:
        """Line of ``keypath`` in the file (or of its nearest enclosing key); None if unknown."""
        return self._ctx().line(keypath)

    def error(self, keypath: str, expected: str, found: str, hint: str | None = None) -> SceneError:
        """A located SceneError, e.g. ``raise scene.error('boundary', 'an end with a position',
        'both ends free')``."""
        return self._ctx().error(keypath, expected, found, hint)

    def with_overrides(self, overrides: Iterable[str]) -> "Scene":
        """A re-validated copy with more ``key.path=value`` overrides applied."""
        return build_scene(self._document, self.source, self._lines,
                           self.overrides + tuple(overrides))

    def to_yaml(self) -> str:
        """The validated document (overrides applied) as YAML; it loads to an equal scene."""
        return yaml.safe_dump(self._raw, sort_keys=False, default_flow_style=None,
                              allow_unicode=True)

    def __repr__(self) -> str:
        return f"Scene(name={self.name!r}, model={self.model!r}, source={self.source!r})"


def build_scene(document, source: str, lines: Mapping[str, int] | None = None,
                overrides: Iterable[str] = ()) -> Scene:
    """Validate one parsed document (plain data) with overrides; raises SceneError."""
    overrides = tuple(overrides)
    lines = dict(lines or {})
    raw, touched = apply_overrides(document, overrides)
    ctx = Ctx(source, MappingProxyType(lines), touched)
    data = validate(raw, ctx)
    check_magnitudes(raw, ctx)  # issue 17: values whose products overflow double precision
    return Scene(source, data, copy.deepcopy(document), MappingProxyType(lines), overrides,
                 raw, touched)


def load_scene_text(text: str, source: str = "<string>",
                    overrides: Iterable[str] = ()) -> list[Scene]:
    """All scenes of a YAML text (documents separated by ``---``); raises SceneError."""
    docs = load_documents(text, source)
    if not docs:
        raise SceneError(source, "", "at least one scene document", "an empty file")
    overrides = tuple(overrides)
    return [build_scene(doc, source, lines, overrides) for doc, lines in docs]


def load_scenes(path: str | os.PathLike, overrides: Iterable[str] = ()) -> list[Scene]:
    """All scenes of a YAML file; ``overrides`` (``"key.path=value"``) apply to every one."""
    source = os.fspath(path)
    try:
        with open(source, encoding="utf-8") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(source, "", "a readable UTF-8 scene file", str(exc)) from None
    return load_scene_text(text, source, overrides)

