"""parquet: `atlas.parquet`, the atlas table with its provenance in the schema metadata
(key `birod_atlas`, JSON), when pyarrow is installed (the optional extra `pip install ".[parquet]"`;
without it nothing is written). A column of ints and floats is float64; a column of mixed
other types is strings; None is null."""
from __future__ import annotations

import json
from pathlib import Path

from ..safewrite import atomic_write
from .base import TableData, Writer

__all__ = ["WRITER", "write_parquet"]


def write_parquet(path, rows: list, cols: list, meta: dict) -> bool:
    """False (nothing written) when pyarrow is not installed."""
    try:  # the optional extra: imported when a table is written
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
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
    atomic_write(path, lambda fh: fh.write(buf.getvalue().to_pybytes()))
    return True


class ParquetWriter(Writer):
    name = "parquet"
    suffixes = (".parquet",)
    kinds = frozenset({"atlas"})

    def write_table(self, data: TableData, out: Path) -> list[Path]:
        path = out / f"{data.stem}.parquet"
        return [path] if write_parquet(path, data.rows, data.columns, data.meta) else []


WRITER = ParquetWriter()
