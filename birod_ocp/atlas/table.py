"""The atlas table: one tidy row per (point, branch), written by every table writer of
post/writers/ (csv always; parquet when pyarrow is installed: the optional extra
`pip install ".[parquet]"`).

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
import math

__all__ = ["columns", "read_csv", "HEAD", "TAIL"]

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
