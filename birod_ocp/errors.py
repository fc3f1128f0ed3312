"""Located errors for scene files.

A :class:`SceneError` says where (source file, dotted key path, line), what was
expected and what arrived, and optionally a hint such as ``did you mean 'stiffness'?``::

    scene.yaml:12: rods.plus.stiffness.stretch: expected a positive number, found -3.0

Key paths are dotted, list items are indexed: ``boundary.end.force[1]``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping

__all__ = ["SceneError", "scene_error", "describe", "did_you_mean", "hint_suffix", "join_keypath", "parent_keypath",
           "top_section"]

_MAX_FOUND = 80


class SceneError(Exception):
    """An invalid scene, located by ``source``, ``keypath`` and ``line``.

    Attributes
    ----------
    source : str
        File name, ``'<string>'`` for text input or ``'<--set>'`` for a command-line override.
    keypath : str
        Dotted key path, e.g. ``'rods.plus.stiffness.stretch'``; ``''`` for the whole document.
    line : int or None
        1-based line of the offending key or value, when known.
    expected, found : str
        What the key needs and what was given.
    hint : str or None
        A remedy, e.g. ``"did you mean 'stiffness'?"``.
    """

    def __init__(self, source: str, keypath: str, expected: str, found: str,
                 line: int | None = None, hint: str | None = None):
        self.source = source
        self.keypath = keypath
        self.line = line
        self.expected = expected
        self.found = found
        self.hint = hint
        super().__init__(self._message())

    def _message(self) -> str:
        where = self.source if self.line is None else f"{self.source}:{self.line}"
        key = self.keypath or "<document>"
        text = f"{where}: {key}: expected {self.expected}, found {self.found}"
        return f"{text} ({self.hint})" if self.hint else text

    def __str__(self) -> str:
        return self._message()

    def __reduce__(self):
        return (SceneError, (self.source, self.keypath, self.expected, self.found,
                             self.line, self.hint))


def describe(value) -> str:
    """A short human description of a YAML value, for the ``found`` part of a message."""
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float):
        text = "nan" if math.isnan(value) else repr(value)
    elif isinstance(value, (int, str)):
        text = repr(value)
    elif isinstance(value, Mapping):
        keys = ", ".join(str(k) for k in value)
        text = f"a mapping with keys {{{keys}}}" if value else "an empty mapping"
    elif isinstance(value, (list, tuple)):
        text = repr(list(value))
        if len(text) > _MAX_FOUND:
            text = f"a list of {len(value)} items"
    else:
        text = repr(value)
    return text if len(text) <= _MAX_FOUND else text[:_MAX_FOUND - 3] + "..."


def did_you_mean(word, choices) -> str | None:
    """The hint ``"did you mean 'x'?"`` for the closest of ``choices`` to ``word``, or None: the one
    spelling of that hint (scene keys and values, driver blocks, IPOPT options, CLI flags)."""
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.6)
    return f"did you mean {close[0]!r}?" if close else None


def hint_suffix(word, choices) -> str:
    """did_you_mean as the end of a one-line message: " (did you mean 'x'?)", or ""."""
    hint = did_you_mean(word, choices)
    return f" ({hint})" if hint else ""


def scene_error(source: str, keypath: str, expected: str, value=None, *, found: str | None = None,
                line: int | None = None, hint: str | None = None) -> SceneError:
    """Build a :class:`SceneError`; ``found`` defaults to :func:`describe` of ``value``."""
    return SceneError(source, keypath, expected, describe(value) if found is None else found,
                      line=line, hint=hint)


def join_keypath(parent: str, key: str | int) -> str:
    """``join_keypath('boundary.end', 'force') == 'boundary.end.force'``; ints index lists."""
    if isinstance(key, int):
        return f"{parent}[{key}]"
    return f"{parent}.{key}" if parent else str(key)


def top_section(keypath: str) -> str:
    """The top-level scene section of a key path: ``'boundary.end.force[1]' -> 'boundary'``."""
    return keypath.split(".")[0].split("[")[0]


def parent_keypath(keypath: str) -> str:
    """The enclosing key path: ``'a.b[1]' -> 'a.b' -> 'a' -> ''``."""
    if keypath.endswith("]"):
        return keypath[: keypath.rindex("[")]
    return keypath.rpartition(".")[0]
