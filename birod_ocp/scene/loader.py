"""Loading scene files into validated, frozen :class:`Scene` objects.

>>> scenes = load_scenes("bimetal.yaml", overrides=["solve.intervals=80"])
>>> scenes = load_scenes("bimetal.yaml", overrides={"solve.intervals": 80, "growth.time": 2.5})
>>> scenes[0].data["rods"]["minus"]["stiffness"]["bend"].value

Overrides are ``--set`` strings (``"key.path=value"``, the value read as YAML), one such string,
or a mapping ``{key.path: Python value}`` (each value written as YAML: numbers, strings, booleans,
None, lists and mappings of them; numpy scalars and arrays too); None is no override.
"""

from __future__ import annotations

import copy
import dataclasses
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import yaml

from ..errors import SceneError
from .fields import BlockCtx, Ctx
from .magnitudes import check_magnitudes
from .schema import validate
from .parameters import document_path, get_value, promotable
from .yamlnodes import MAX_TEXT, apply_overrides, load_documents

__all__ = ["Scene", "load_scenes", "load_scene_text", "build_scene", "override_texts", "Overrides"]

# what `overrides=` accepts (module doc): --set strings, one such string, {key path: value}, or None
Overrides = Iterable[str] | str | Mapping[str, Any] | None
OVERRIDES_SOURCE = "<overrides>"


def _plain(value: Any) -> Any:
    """`value` with numpy scalars and arrays as Python numbers and lists, tuples as lists."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _yaml_value(key: str, value: Any) -> str:
    """`value` (a Python value of an overrides mapping) as the YAML text of a --set value."""
    try:
        text = yaml.safe_dump(_plain(value), default_flow_style=True, width=float("inf"), allow_unicode=True)
    except yaml.YAMLError:
        raise SceneError(OVERRIDES_SOURCE, key, "a number, string, boolean, None, or a list or mapping of "
                         "them", f"{type(value).__name__} {value!r}") from None
    return text.removesuffix("\n").removesuffix("\n...").strip()  # a scalar ends its document with '...'


def override_texts(overrides: Overrides) -> tuple[str, ...]:
    """`overrides` (module doc) as ``key.path=value`` strings, the form Scene.overrides keeps."""
    if overrides is None:
        return ()
    if isinstance(overrides, str):
        return (overrides,)
    if isinstance(overrides, Mapping):
        out = []
        for key, value in overrides.items():
            if not isinstance(key, str) or not key.strip():
                raise SceneError(OVERRIDES_SOURCE, str(key), "a dotted key path string such as solve.intervals",
                                 repr(key))
            out.append(f"{key.strip()}={_yaml_value(key.strip(), value)}")
        return tuple(out)
    if isinstance(overrides, Iterable):
        texts = tuple(overrides)
        for text in texts:
            if not isinstance(text, str):
                raise SceneError(OVERRIDES_SOURCE, "", "overrides as 'key.path=value' strings or a mapping "
                                 "{key.path: value}", f"an item {text!r} ({type(text).__name__})")
        return texts
    raise SceneError(OVERRIDES_SOURCE, "", "overrides as 'key.path=value' strings, a mapping {key.path: value} "
                     "or None", f"{type(overrides).__name__} {overrides!r}")


@dataclass(frozen=True, eq=False)
class Scene:
    """One validated scene.

    ``data`` is the normalized dict (a fresh deep copy on each access; Exprs are shared, they
    are immutable); ``raw`` the document as validated (overrides applied); ``source`` the file
    name; ``overrides`` the ``--set`` strings applied.
    """

    source: str
    _data: dict = field(repr=False)
    _document: Any = field(repr=False)             # the document before overrides
    _lines: Mapping = field(repr=False)
    overrides: tuple[str, ...] = ()
    _raw: Any = field(default=None, repr=False)     # the document after overrides
    _overridden: frozenset = field(default=frozenset(), repr=False)
    promote: tuple[str, ...] = ()                    # key paths a driver made NLP parameters
    local: tuple = ()  # ((symbol, (segment symbols, ...)), ...): piecewise-constant parameters (colloc/bvp.py)
    values: tuple = ()  # ((key path, number), ...): a driver's parameter values, put after the overrides

    def __reduce__(self):
        """Picklable (process pools, Dask workers): rebuilt from its plain fields, unvalidated."""
        return (_restore, (self.source, self._data, self._document, dict(self._lines), self.overrides,
                           self._raw, self._overridden, self.promote, self.local, self.values))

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

    @property
    def parameters(self) -> dict:
        """{NLP parameter name: the scene's value}: the named symbols of the ``parameters:``
        block and every promoted key path (scene/parameters.py); the growth time 't' is added
        by the model when its physics depends on it."""
        par = self._data["parameters"]
        out = dict(par["symbols"])
        for k in par["keys"]:
            out[k] = float(get_value(self._raw, k))
        return out

    @property
    def catalog(self) -> Mapping:
        """{key path: None (can be an NLP parameter) or why it stays a number} of every numeric
        value of the scene, as its declarations say (scene/parameters.promotable)."""
        return MappingProxyType(self._data["parameters"]["catalog"])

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

    def keyword_block(self, section: str, named: Mapping, exclusive: tuple = (), source: str = "<arguments>",
                      names: Mapping | None = None) -> tuple[dict, BlockCtx]:
        """(block, ctx) for a driver's keywords over the scene's ``section:`` block (sweep, atlas,
        design): the block updated by the keywords that are not None, where a keyword of an
        ``exclusive`` pair (e.g. ('steps', 'milestones')) drops the block's other one; ``ctx``
        (fields.BlockCtx, key paths relative to the block such as 'grid[1]') locates an error at
        the keyword (source ``source``, named ``names[key]``, e.g. '--grid') when the keyword set
        the key, else at ``section.key`` in the scene file; ``ctx.report(key, expected, found,
        hint=None)`` raises it."""
        names = names or {}
        block = dict(self.data.get(section) or {})
        named = {k: v for k, v in named.items() if v is not None}
        for a, b in exclusive:
            for key, other in ((a, b), (b, a)):
                if key in named:
                    block.pop(other, None)
        block.update(named)

        def locate(key, expected, found, hint=None) -> SceneError:
            base = key.split("[")[0].split(".")[0]
            if base in named:
                return SceneError(source, names.get(base, base) + key[len(base):], expected, found, hint=hint)
            return self.error(f"{section}.{key}" if key else section, expected, found, hint)

        return block, BlockCtx(locate)

    def with_overrides(self, overrides: Overrides) -> "Scene":
        """A re-validated copy with more overrides applied (``key.path=value`` strings or a mapping
        {key.path: value}, as load_scenes takes)."""
        return dataclasses.replace(build_scene(self._document, self.source, self._lines,
                                               self.overrides + override_texts(overrides), self.promote,
                                               self.values),
                                   local=self.local)

    def value_paths(self, values: Mapping) -> tuple:
        """{parameter name or key path: number} -> ((document key path, float), ...) merged over
        this scene's own values (growth.time for t, parameters.<symbol> for a named symbol)."""
        symbols = self._data["parameters"]["symbols"]
        out = dict(self.values)
        out.update({document_path(k, symbols): float(v) for k, v in values.items()})
        return tuple(out.items())

    def with_values(self, values: Mapping) -> "Scene":
        """A re-validated copy with parameter values written in as numbers (no text, no YAML):
        {name or key path: value}, e.g. {'t': 2.0, 'rods.plus.material.youngs_modulus': 5e10}. The
        scene a sweep, an atlas or a design reaches is this scene, and it solves the same cold."""
        return dataclasses.replace(build_scene(self._document, self.source, self._lines, self.overrides,
                                               self.promote, self.value_paths(values)), local=self.local)

    def check_values(self, values: Mapping, sections: Iterable[str]) -> dict:
        """Raise the SceneError with_values(values) would raise, where the values change only
        what the top-level `sections` read (e.g. a parameter's new value: the sections whose
        expressions use it; Problem.check_values): only those are re-validated. Returns the
        domain margins of those sections ({key path: smallest value on the rod of a quantity that
        must stay positive}, scene/fields.check_on_rod)."""
        raw, touched = apply_overrides(self._document, self.overrides, deep=False,
                                       values=self.value_paths(values))
        ctx = Ctx(self.source, self._lines, touched, promote=self.promote)  # validate only reads raw
        validate(raw, ctx, reuse=self._data, sections=frozenset(sections))
        check_magnitudes(raw, ctx)
        return dict(ctx.margins)

    def with_parameters(self, keys: Iterable[str]) -> "Scene":
        """A re-validated copy in which the scene values at ``keys`` are NLP parameters too."""
        keys = tuple(k for k in keys if k not in self.promote)
        if not keys:
            return self
        for k in keys:  # the declarations refuse the others while validating (scene/fields.record)
            why = promotable(k, self)
            if why is not None and k not in self.catalog:
                raise self.error(k, "a key path of a numeric physics value to make an NLP parameter "
                                 "(e.g. rods.plus.material.youngs_modulus, boundary.end.force[1])", f"{k!r}: {why}")
        return dataclasses.replace(build_scene(self._document, self.source, self._lines, self.overrides,
                                               self.promote + keys, self.values), local=self.local)

    def to_yaml(self) -> str:
        """The validated document (overrides applied) as YAML; it loads to an equal scene."""
        return yaml.safe_dump(self._raw, sort_keys=False, default_flow_style=None,
                              allow_unicode=True)

    def __repr__(self) -> str:
        return f"Scene(name={self.name!r}, model={self.model!r}, source={self.source!r})"


def build_scene(document: Any, source: str, lines: Mapping[str, int] | None = None,
                overrides: Overrides = (), parameters: Iterable[str] = (), values: tuple = ()) -> Scene:
    """Validate one parsed document (plain data) with overrides (module doc); ``parameters``: key paths to
    make NLP parameters besides those of the scene's ``parameters:`` block; ``values``: ((key
    path, number), ...) written in after the overrides; raises SceneError."""
    overrides, parameters, values = override_texts(overrides), tuple(parameters), tuple(values)
    lines = dict(lines or {})
    raw, touched = apply_overrides(document, overrides, values=values)
    ctx = Ctx(source, MappingProxyType(lines), touched, promote=parameters)
    data = validate(raw, ctx)
    check_magnitudes(raw, ctx)  # issue 17: values whose products overflow double precision
    return Scene(source, data, copy.deepcopy(document), MappingProxyType(lines), overrides,
                 raw, touched, parameters, values=values)


def _restore(source, data, document, lines, overrides, raw, touched, promote, local=(), values=()) -> Scene:
    return Scene(source, data, document, MappingProxyType(lines), overrides, raw, touched, promote, local,
                 values)


def load_scene_text(text: str, source: str = "<string>", overrides: Overrides = None) -> list[Scene]:
    """All scenes of a YAML text (documents separated by ``---``); ``overrides`` (module doc)
    apply to every one; raises SceneError."""
    overrides = override_texts(overrides)  # checked before the text is read
    docs = load_documents(text, source)
    if not docs:
        raise SceneError(source, "", "at least one scene document", "an empty file")
    return [build_scene(doc, source, lines, overrides) for doc, lines in docs]


def load_scenes(path: str | os.PathLike, overrides: Overrides = None) -> list[Scene]:
    """All scenes of a YAML file; ``overrides`` apply to every one: ``"key.path=value"`` strings
    (a list, or one string), a mapping ``{"key.path": value}``, or None (module doc)."""
    source = os.fspath(path)
    try:
        with open(source, encoding="utf-8") as fh:
            text = fh.read(MAX_TEXT + 1)  # a larger file is refused unread (issue 32)
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(source, "", "a readable UTF-8 scene file", str(exc)) from None
    if len(text) > MAX_TEXT:
        raise SceneError(source, "", f"at most {MAX_TEXT} characters (the limit of a scene file)",
                         f"{os.path.getsize(source)} bytes")
    return load_scene_text(text, source, overrides)

