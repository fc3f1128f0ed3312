"""The atlas table: one tidy row per (point, branch), written as CSV (always) and Parquet (when
pyarrow is installed: the optional extra `pip install ".[parquet]"`).

Columns: `point` (the point's index in the plan), `id` (hash of its values), the atlas keys,
`branch` (only with branches: all), then `status, success, method, start, iterations,
max_residual, solve_s, worker`, the summary columns (flattened summary keys, as in sweep.csv, in
first-seen order), stability columns when a model provides them, and `message` last. Failed
points are rows with their status, never dropped. Floats are written with repr (exact round
trip). Provenance (package versions, scene hash, options) goes into the Parquet schema metadata
and atlas.json next to the CSV.
"""
from __future__ import annotations

import csv
import io
import json
import math

__all__ = ["columns", "write_csv", "write_parquet", "read_csv", "HEAD", "TAIL"]

HEAD = ["status", "success", "method", "start", "iterations", "max_residual", "solve_s", "worker"]
TAIL = ["message"]


def columns(rows: list, keys) -> list:
    lead = ["point", "id", *keys] + (["branch", "k"] if any("branch" in r for r in rows) else []) + HEAD
    seen = {}
    for r in rows:
        for k in r:
            if k not in lead and k not in TAIL and not k.startswith("_"):
                seen.setdefault(k, None)
    return lead + list(seen) + TAIL


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return v


def csv_text(rows: list, cols: list) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _cell(v) for k, v in r.items() if k in cols})
    return buf.getvalue()


def write_csv(path, rows: list, cols: list):
    from ..sweep.checkpoint import _atomic

    text = csv_text(rows, cols)
    _atomic(path, lambda fh: fh.write(text.encode()))


def write_parquet(path, rows: list, cols: list, meta: dict) -> bool:
    """False (nothing written) when pyarrow is not installed."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    from ..sweep.checkpoint import _atomic

    data = {}
    for c in cols:
        vals = [r.get(c) for r in rows]
        kinds = {type(v) for v in vals if v is not None}
        if kinds <= {int, float} and float in kinds:
            vals = [None if v is None else float(v) for v in vals]
        elif len(kinds) > 1:
            vals = [None if v is None else str(v) for v in vals]
        data[c] = vals
    table = pa.table(data).replace_schema_metadata({"birod_atlas": json.dumps(meta, default=str)})
    buf = pa.BufferOutputStream()
    pq.write_table(table, buf)
    _atomic(path, lambda fh: fh.write(buf.getvalue().to_pybytes()))
    return True


def read_csv(path) -> list:
    """The rows of an atlas CSV with numbers parsed (for tests and scripts)."""
    def parse(v):
        if v == "":
            return None
        if v in ("true", "false"):
            return v == "true"
        try:
            x = float(v)
        except ValueError:
            return v
        return int(x) if x.is_integer() and "." not in v and "e" not in v.lower() and math.isfinite(x) else x

    with open(path, newline="") as fh:
        return [{k: parse(v) for k, v in r.items()} for r in csv.DictReader(fh)]
