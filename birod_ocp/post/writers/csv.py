"""csv: tables with one header row, floats as repr (17 significant digits: exact round trip).

solution.csv          one row per sample, one column `key [unit]` per array (units from the
                      scene's `units:` and each key's dimension, post/units.py)
csv/step-NNNNN.csv    a sweep: the same table per accepted step (from steps.npz)
atlas.csv             an atlas: one tidy row per (point, branch) in the column order of
                      atlas/table.columns; None -> empty, booleans true/false
"""
from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ..safewrite import atomic_write
from .base import SolutionData, SweepData, TableData, Writer

__all__ = ["WRITER", "write_csv", "read_csv", "table_text"]


def _text(path: Path, text: str) -> Path:
    return atomic_write(path, lambda fh: fh.write(text.encode()))


def write_csv(path, data: dict, units: dict | None = None) -> Path:
    """One row per sample, one column `key [unit]` per array of shape (m,), values as repr (17
    significant digits, round-trips exactly). units: the scene's `units:` mapping."""
    from ..units import unit_of  # reads scene/parameters (the scene package loads casadi): not at `birod` start

    units = units or {}
    L, F = units.get("length", "m"), units.get("force", "N")
    keys = [k for k, v in data.items() if np.ndim(v) == 1]
    cols = [np.asarray(data[k], float) for k in keys]
    buf = io.StringIO(newline="")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([f"{k} [{unit_of(k, L, F)}]" for k in keys])
    for row in zip(*cols):
        w.writerow([repr(float(v)) for v in row])
    return _text(Path(path), buf.getvalue())


def read_csv(path) -> dict:
    """solution.csv -> {key: array (m,)} (the header's units dropped)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    keys = [h.split(" [", 1)[0] for h in rows[0]]
    vals = np.array(rows[1:], float).reshape(len(rows) - 1, len(keys))
    return {k: vals[:, j] for j, k in enumerate(keys)}


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return v


def table_text(rows: list, cols: list) -> str:
    """The CSV text of an atlas table (rows: dicts; cols: the column order)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _cell(v) for k, v in r.items() if k in cols})
    return buf.getvalue()


class CsvWriter(Writer):
    name = "csv"
    suffixes = (".csv",)
    kinds = frozenset({"solution", "sweep", "atlas"})

    def write_solution(self, data: SolutionData, out: Path) -> list[Path]:
        return [write_csv(out / f"{data.stem}.csv", data.data, data.scene.data["units"])]

    def write_sweep(self, data: SweepData, out: Path) -> list[Path]:
        d = out / "csv"
        d.mkdir(exist_ok=True)
        units = data.scene.data["units"]
        return [write_csv(d / f"step-{st.index:05d}.csv", data.data[st.index], units)
                for st in data.steps if st.index in data.data]

    def write_table(self, data: TableData, out: Path) -> list[Path]:
        return [_text(out / f"{data.stem}.csv", table_text(data.rows, data.columns))]


WRITER = CsvWriter()
