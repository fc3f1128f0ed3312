"""Exports of a sampled solution -- the names callers used before the writers had their own
modules. Each format is now one module of post/writers/ (npz.py, csv.py, vtk.py, parquet.py;
the file layouts are described there), listed in post/writers/registry.py."""
from __future__ import annotations

from .writers.base import scene_beta
from .writers.csv import read_csv, write_csv
from .writers.registry import names, parse_formats
from .writers.vtk import curves, vtu_mesh, write_pvd, write_vtu

__all__ = ["FORMATS", "parse_formats", "write_csv", "write_vtu", "vtu_mesh", "curves", "write_pvd", "read_csv",
           "scene_beta"]

FORMATS = names("solution")  # every one is cheap: O(samples) numbers, no extra solve
