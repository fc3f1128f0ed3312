"""YAML documents as plain data plus a ``{keypath: line}`` table, and ``--set`` overrides.

The loader composes the node tree (no Python object construction beyond safe scalars) and
builds dicts/lists itself, recording the 1-based start line of every mapping key and list
item.  Scalars resolve as in YAML 1.2: only ``true``/``false`` are booleans (``yes``/``on``
stay strings) and ``1e-3`` is a float.  Duplicate keys and non-string keys are errors.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping

import yaml

from ..errors import SceneError, describe, join_keypath

_BOOL = "tag:yaml.org,2002:bool"
_FLOAT = "tag:yaml.org,2002:float"
_MAX_DEPTH = 64
_MAX_NODES = 100_000  # a real scene has < 1,000; alias "billion laughs" documents expand to millions


class LineLoader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 booleans and floats."""


LineLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in (_BOOL, _FLOAT)]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
LineLoader.add_implicit_resolver(_BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                                 list("tTfF"))
LineLoader.add_implicit_resolver(
    _FLOAT, re.compile(r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
                        |[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def _yaml_error(source: str, exc: yaml.YAMLError, keypath: str = "") -> SceneError:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    line = None if mark is None or source == "<--set>" else mark.line + 1
    return SceneError(source, keypath, "valid YAML", problem, line=line)


class _Builder:
    def __init__(self, loader: LineLoader, source: str):
        self.loader, self.source = loader, source
        self.lines: dict[str, int] = {}

    def fail(self, node, keypath, expected, found):
        raise SceneError(self.source, keypath, expected, found, line=node.start_mark.line + 1)

    def build(self, node, keypath: str = "", depth: int = 0):
        self.count = getattr(self, "count", 0) + 1  # aliases re-expand shared nodes: count built ones
        if self.count > _MAX_NODES:
            self.fail(node, keypath, f"at most {_MAX_NODES} YAML nodes (after expanding aliases)",
                      "more (a scene this large is refused before it is built, issue 17)")
        if depth > _MAX_DEPTH:
            self.fail(node, keypath, f"at most {_MAX_DEPTH} levels of nesting", "deeper nesting")
        if isinstance(node, yaml.MappingNode):
            return self.mapping(node, keypath, depth)
        if isinstance(node, yaml.SequenceNode):
            out = []
            for i, item in enumerate(node.value):
                path = join_keypath(keypath, i)
                self.lines[path] = item.start_mark.line + 1
                out.append(self.build(item, path, depth + 1))
            return out
        try:
            return self.loader.construct_object(node)
        except yaml.YAMLError as exc:
            self.fail(node, keypath, "a plain YAML value", getattr(exc, "problem", str(exc)))

    def mapping(self, node, keypath: str, depth: int) -> dict:
        try:
            self.loader.flatten_mapping(node)  # '<<' merge keys
        except yaml.YAMLError as exc:
            self.fail(node, keypath, "a valid merge", getattr(exc, "problem", str(exc)))
        out = {}
        for key_node, value_node in node.value:
            key = self.build(key_node, keypath, depth + 1) \
                if isinstance(key_node, yaml.ScalarNode) else None
            if not isinstance(key, str):
                self.fail(key_node, keypath, "a key name", describe(key) if key is not None
                          else "a complex key")
            path = join_keypath(keypath, key)
            if key in out:
                self.fail(key_node, path, "each key once per mapping",
                          f"duplicate key {key!r} (first on line {self.lines.get(path)})")
            self.lines[path] = key_node.start_mark.line + 1
            out[key] = self.build(value_node, path, depth + 1)
        return out


def load_documents(text: str, source: str) -> list[tuple[object, dict[str, int]]]:
    """``[(data, {keypath: line})]`` for each non-empty YAML document of ``text``."""
    loader = LineLoader(text)
    docs = []
    try:
        while loader.check_node():
            node = loader.get_node()
            if isinstance(node, yaml.ScalarNode) and node.tag.endswith(":null") and not node.value:
                continue  # an empty document, e.g. after a trailing '---'
            builder = _Builder(loader, source)
            builder.lines[""] = node.start_mark.line + 1
            docs.append((builder.build(node), builder.lines))
    except yaml.YAMLError as exc:
        raise _yaml_error(source, exc) from None
    finally:
        loader.dispose()
    return docs


# ------------------------------------------------------------------ --set overrides

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def parse_override(text: str) -> tuple[str, list, object]:
    """``"a.b[1]=value"`` -> ``('a.b[1]', ['a', 'b', 1], value)``, value read as YAML."""
    path, sep, value_text = text.partition("=")
    path = path.strip()
    if not sep or not path:
        raise SceneError("<--set>", path or text, "key.path=value", repr(text))
    segments: list = []
    for part in path.split("."):
        m = _SEGMENT.fullmatch(part)
        if m is None:
            raise SceneError("<--set>", path, "a dotted key path such as solve.intervals",
                             repr(path))
        segments.append(m.group(1))
        segments.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    try:
        value = yaml.load(value_text, Loader=LineLoader) if value_text.strip() else None
    except yaml.YAMLError as exc:
        raise _yaml_error("<--set>", exc, path) from None
    return path, segments, value


def _shallow(node):
    return dict(node) if isinstance(node, dict) else list(node) if isinstance(node, list) else node


def apply_overrides(raw, overrides, deep: bool = True) -> tuple[object, frozenset[str]]:
    """A deep copy of ``raw`` with overrides applied, and the key paths they set or created.
    deep=False: only the containers along the overrides' paths are copied, the rest is shared
    with ``raw`` (for a validation that only reads the result: Scene.check_values)."""
    raw = copy.deepcopy(raw) if deep else _shallow(raw)
    touched: set[str] = set()
    for text in overrides:
        _, segments, value = parse_override(text)
        if not isinstance(raw, Mapping):
            return raw, frozenset(touched)  # validation reports the document itself
        node, path = raw, ""
        for seg, nxt in zip(segments, segments[1:] + [None]):
            here = join_keypath(path, seg)
            if isinstance(seg, int):
                if not isinstance(node, list) or seg >= len(node):
                    raise SceneError("<--set>", here, f"an existing list item [{seg}] of {path}",
                                     describe(node))
            elif not isinstance(node, dict):
                raise SceneError("<--set>", path, f"a mapping to set {seg!r} in", describe(node),
                                 hint=f"set the whole value: --set '{path}={{{seg}: ...}}'")
            if nxt is None:
                node[seg] = value
                touched.add(here)
                break
            if isinstance(seg, str) and (seg not in node or node[seg] is None):
                node[seg] = [] if isinstance(nxt, int) else {}
                touched.add(here)
            elif not deep:
                node[seg] = _shallow(node[seg])
            node, path = node[seg], here
    return raw, frozenset(touched)
