"""The export formats' names (`--format`, `outputs.formats`), apart from post/export.py so that
the CLI declares its options without importing the exporters (numpy, the scene)."""
from __future__ import annotations

__all__ = ["FORMATS", "parse_formats"]

FORMATS = ("npz", "csv", "vtk")  # every one is cheap: O(samples) numbers, no extra solve


def parse_formats(text: str) -> tuple:
    """'npz,csv' -> ('npz', 'csv'); 'all' -> FORMATS; ValueError naming the bad entry."""
    items = [t.strip().lower() for t in str(text).split(",") if t.strip()]
    if items == ["all"]:
        return FORMATS
    bad = [t for t in items if t not in FORMATS]
    if bad or not items:
        raise ValueError(f"expected a comma-separated subset of {','.join(FORMATS)} (or all), found {text!r}")
    return tuple(dict.fromkeys(items))
