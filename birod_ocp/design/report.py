"""Design outputs: design.json, designed.yaml, the designed equilibrium's result files, figures
(before/after shape with the targets, achieved quantities against their targets, design
profiles, convergence history: design/figures.py)."""
from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["write_design"]


def _atomic_text(path: Path, text: str):
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_design(res, out: Path, plots: bool = True, formats=None) -> list:
    """Write everything of a DesignResult `res` into `out`; returns the paths written. formats:
    the designed equilibrium's exports (writer names, as `birod solve --format`; None: all)."""
    from ..post.output import write_outputs

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    if res.best is not None and res.best.forward is not None:
        paths += write_outputs(res.problem, res.best.forward, out, plots=False, formats=formats,
                               samples=res.problem.scene.data["outputs"]["samples"])
    _atomic_text(out / "design.json", json.dumps(res.to_dict(), indent=2) + "\n")
    paths.append(out / "design.json")
    if res.best is not None and res.best.status != "start_failed":  # a failed start designed nothing
        _atomic_text(out / "designed.yaml", "# written by birod design: the scene with the design values\n"
                     + res.designed_yaml())
        paths.append(out / "designed.yaml")
    if plots and res.best is not None and res.best.forward is not None:
        paths += _figures(res, out)
    return paths


def _figures(res, out: Path) -> list:
    from .figures import design_figures  # matplotlib only when figures are wanted

    return design_figures(res, out)
