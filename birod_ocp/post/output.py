"""Result files: result.json, solution.npz and figures, written atomically (nothing half-written)."""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["write_outputs"]


def write_outputs(problem, result, out_dir: Path, samples: int = 201, plots: bool = True) -> list[Path]:
    """Write everything for one solve into `out_dir`; files appear only once complete."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".birod-tmp-", dir=out_dir))
    try:
        record = result.to_dict()
        record["scene"] = problem.scene.name
        record["source"] = str(problem.scene.source)
        (tmp / "result.json").write_text(json.dumps(record, indent=2) + "\n")
        written = ["result.json"]
        if result.trajectory is not None and np.isfinite(result.max_residual):
            data = problem.samples(result, samples)
            np.savez(tmp / "solution.npz", **data)
            written.append("solution.npz")
            if plots:
                from .plots import plot_result  # matplotlib only when figures are wanted
                written += plot_result(problem, result, data, tmp)
        (tmp / "scene.yaml").write_text(problem.scene.to_yaml())
        written.append("scene.yaml")
        paths = []
        for name in written:
            os.replace(tmp / name, out_dir / name)
            paths.append(out_dir / name)
        return paths
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
