"""Measured data for a fit (issue 24): a CSV file read and checked with located errors.

Two kinds of file, told apart by their header line (the first line that is not blank or a
``#`` comment; columns in any order):

    x, y[, z][, s][, sigma]     points of a centreline (planar x, y; spatial x, y, z), in the
                                scene's length unit; s: the point's reference arc length s0 along
                                the rod (a material mark), absent: an unknown position
    s, value[, sigma]           a measured quantity (e.g. a curvature, `quantity:` of the term)
                                against the reference arc length s0 (`value` may be written as
                                the quantity's name)

sigma: the point's standard deviation (every coordinate of a point, isotropic), > 0; absent:
one sigma for the whole file, estimated from the residuals. Every error is a DataError
(a SceneError: the CLI exits 2, nothing written) naming the file, line and column:

    points.csv:7:3: sigma: expected a number > 0, found -0.1
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import SceneError

__all__ = ["DataError", "DataSet", "read_data", "MAX_ROWS"]
MAX_ROWS = 100_000     # each row is one or more NLP residuals (and an unknown with positions unknown)
MAX_BYTES = 50_000_000


class DataError(SceneError):
    """A located error in a data file: source (the file), line and column (1-based), the
    column's name as the key path."""

    def __init__(self, source: str, line: int | None, column: int | None, name: str, expected: str, found: str,
                 hint: str | None = None):
        self.column = column
        super().__init__(source, name, expected, found, line, hint)

    def _message(self) -> str:
        where = self.source + (f":{self.line}" if self.line is not None else "") + \
            (f":{self.column}" if self.column is not None else "")
        text = f"{where}: {self.keypath or '<file>'}: expected {self.expected}, found {self.found}"
        return f"{text} ({self.hint})" if self.hint else text

    def __reduce__(self):
        return (DataError, (self.source, self.line, self.column, self.keypath, self.expected, self.found, self.hint))


@dataclass(frozen=True)
class DataSet:
    """A checked data file. values (m, k): the point coordinates (k = 2 or 3) or the quantity
    (k = 1); s (m,) or None; sigma (m,) or None; lines (m,): each row's line in the file."""
    source: str
    kind: str              # points | quantity
    columns: tuple         # the value columns' names (x, y[, z]) or (value,)
    values: np.ndarray
    s: np.ndarray | None
    sigma: np.ndarray | None
    lines: tuple

    @property
    def m(self) -> int:
        return int(self.values.shape[0])

    def residual_count(self) -> int:
        return self.values.size

    def fail(self, row: int | None, column: str | None, expected: str, found: str, hint: str | None = None):
        """Raise a DataError at data row `row` (0-based; None: the end of the file) and the named
        column (None: the row)."""
        line = self.lines[row] if row is not None else (self.lines[-1] if self.lines else None)
        raise DataError(self.source, line, None, column or "", expected, found, hint)


def _number(source, line, col, name, text) -> float:
    try:
        v = float(text)
    except ValueError:
        raise DataError(source, line, col, name, "a number", repr(text)) from None
    if not math.isfinite(v):
        raise DataError(source, line, col, name, "a finite number (no NaN or inf rows)", repr(text))
    return v


def read_data(path, coords: tuple, quantity: str | None = None, length: float | None = None) -> DataSet:
    """Read and check `path`: points of a centreline with coordinates `coords` (e.g. ('x', 'y')),
    or, with `quantity`, a measured quantity against s; `length`: the rod's reference length
    (s must lie in [0, length]). Raises DataError."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise DataError(source, None, None, "", "a CSV data file", "no such file" if not path.exists()
                        else "a directory")
    if path.stat().st_size > MAX_BYTES:
        raise DataError(source, None, None, "", f"a data file of at most {MAX_BYTES} bytes",
                        f"{path.stat().st_size} bytes")
    try:
        text = path.read_text()
    except UnicodeDecodeError as exc:
        raise DataError(source, None, None, "", "a UTF-8 text file", f"undecodable bytes ({exc.reason})") from None
    rows = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise DataError(source, 1, 1, "", "a header line naming the columns, then data rows", "an empty file")
    head_line, head = rows[0]
    names = [h.strip().lower() for h in head.split(",")]
    if quantity is None:
        allowed, need = tuple(coords) + ("s", "sigma"), tuple(coords)
        kind, vcols = "points", tuple(coords)
    else:
        allowed, need = ("s", "value", quantity.lower(), "sigma"), ("s",)
        kind, vcols = "quantity", ("value",)
    for j, n in enumerate(names):
        if n not in allowed:
            raise DataError(source, head_line, j + 1, "header", "column names among " + ", ".join(allowed),
                            repr(n) if n else "an empty name")
        if n in names[:j]:
            raise DataError(source, head_line, j + 1, "header", "each column once", f"{n!r} twice")
    if quantity is not None:
        names = ["value" if n == quantity.lower() else n for n in names]
        if "value" not in names:
            raise DataError(source, head_line, None, "header", f"a column value (or {quantity})", ", ".join(names))
    for n in need:
        if n not in names:
            raise DataError(source, head_line, None, "header", "the columns " + ", ".join(need)
                            + (" (the model's coordinates)" if quantity is None else ""), ", ".join(names))
    data = rows[1:]
    if len(data) > MAX_ROWS:
        raise DataError(source, data[MAX_ROWS][0], None, "", f"at most {MAX_ROWS} data rows", f"{len(data)}")
    table = np.empty((len(data), len(names)))
    for i, (line, ln) in enumerate(data):
        fields = ln.split(",")
        if len(fields) != len(names):
            col = len(names) + 1 if len(fields) > len(names) else len(fields) + 1  # the first extra or missing
            raise DataError(source, line, col, "row", f"{len(names)} columns ({', '.join(names)})",
                            f"{len(fields)}")
        for j, f in enumerate(fields):
            table[i, j] = _number(source, line, j + 1, names[j], f.strip())
    lines = tuple(ln for ln, _ in data)
    col = {n: j for j, n in enumerate(names)}
    if not data:
        raise DataError(source, head_line, None, "", "data rows after the header", "none")
    s = table[:, col["s"]] if "s" in col else None
    if s is not None:
        for i in range(len(s)):
            if length is not None and not 0.0 <= s[i] <= length * (1 + 1e-12):
                raise DataError(source, lines[i], col["s"] + 1, "s", f"a reference arc length in [0, {length:g}] "
                                "(the rod's length)", f"{s[i]:g}")
            if i and not s[i] > s[i - 1]:
                raise DataError(source, lines[i], col["s"] + 1, "s", "arc lengths increasing down the file "
                                f"(> {s[i - 1]:g} of line {lines[i - 1]})", f"{s[i]:g}")
    sigma = table[:, col["sigma"]] if "sigma" in col else None
    if sigma is not None:
        for i, v in enumerate(sigma):
            if not v > 0:
                raise DataError(source, lines[i], col["sigma"] + 1, "sigma", "a standard deviation > 0", f"{v:g}")
    values = table[:, [col[c] for c in vcols]]
    return DataSet(source, kind, vcols, values, s, sigma, lines)
