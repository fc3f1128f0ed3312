"""npz: `solution.npz`, the sampled solution as NumPy arrays ({key: array (m,)}, np.savez).
A sweep's steps.npz is written by the sweep itself (sweep/checkpoint.py), so npz has no sweep file."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .base import SolutionData, Writer

__all__ = ["WRITER"]


class NpzWriter(Writer):
    name = "npz"
    suffixes = (".npz",)
    kinds = frozenset({"solution"})

    def write_solution(self, data: SolutionData, out: Path) -> list[Path]:
        path = out / f"{data.stem}.npz"
        np.savez(path, **data.data)  # out: write_outputs' temporary directory (os.replace'd when complete)
        return [path]


WRITER = NpzWriter()
