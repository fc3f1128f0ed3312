"""Result files: result.json (the units of its numbers in its "units" map, post/result_units.py),
the solution's exports (post/writers/: npz, csv, vtk, ...) and figures, written atomically (nothing
half-written); a sweep's per-step exports (write_sweep_exports)."""
from __future__ import annotations

import json
import logging
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..version import package_version
from .guessfile import write_guess
from .result_units import UNITS_KEY, result_units
from .safewrite import writing
from .writers import registry as writers
from .writers.base import SolutionData, SweepData

__all__ = ["write_outputs", "write_sweep_exports"]
log = logging.getLogger(__name__)


def write_outputs(problem, result, out_dir: Path, samples: int = 201, plots: bool = True,
                  formats=None, guess: bool = False, plot_options: dict | None = None,
                  scene_yaml: str | None = None, title: str | None = None, eigenmodes: bool = False,
                  protect=()) -> list[Path]:
    """Write everything for one solve into `out_dir`; files appear only once complete.
    formats: writer names (post/writers/registry.py: npz, csv, vtk, ...; None: every
    writer of a solution); guess: also guess.npz (post/guessfile.py);
    plot_options: keyword arguments of plot_result (e.g. exaggerate); scene_yaml: the scene.yaml
    text (default the problem's scene); title: the figures' scene label (default the scene name);
    eigenmodes: also eigenmodes.png when the result is unstable or marginal (post/eigenmodes.py;
    `birod solve` asks for it, branch tables do not: one Ritz-vector run per branch);
    protect: paths never overwritten, the run's own inputs (the scene file, solve.guess: a
    re-solve in place keeps them and stays repeatable). An OSError -> WriteFailed (exit 3),
    the files already in out_dir untouched (everything is complete in a temporary directory
    before the first os.replace)."""
    out_dir = Path(out_dir)
    with writing(out_dir):
        return _write_outputs(problem, result, out_dir, samples, plots, formats, guess, plot_options, scene_yaml,
                              title, eigenmodes, {os.path.abspath(p) for p in protect})


def _write_outputs(problem, result, out_dir, samples, plots, formats, guess, plot_options, scene_yaml, title,
                   eigenmodes, protect) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".birod-tmp-", dir=out_dir))
    try:
        record = result.to_dict()
        record["scene"] = problem.scene.name
        record["source"] = str(problem.scene.source)
        record["version"] = package_version()  # the birod_ocp that wrote it (pyproject's version)
        record[UNITS_KEY] = result_units(record, problem.scene)  # post/result_units.py
        (tmp / "result.json").write_text(json.dumps(record, indent=2) + "\n")
        written = ["result.json"]
        if result.trajectory is not None and np.isfinite(result.max_residual):
            data = problem.samples(result, samples)
            written += _exports(problem, result, data, tmp, formats, guess)
            if plots:
                from .plots import plot_result  # matplotlib only when figures are wanted
                written += plot_result(problem, result, data, tmp, **{**(plot_options or {}),
                                                                       **({"title": title} if title else {})})
                if eigenmodes:
                    from .eigenmodes import plot_eigenmodes  # only for unstable / marginal results
                    written += plot_eigenmodes(problem, result, tmp, title=title)
        (tmp / "scene.yaml").write_text(problem.scene.to_yaml() if scene_yaml is None else scene_yaml)
        written.append("scene.yaml")
        paths = []
        for name in written:
            if os.path.abspath(out_dir / name) in protect:
                log.warning("kept %s: it is an input of this run (not overwritten)", out_dir / name)
                continue
            os.replace(tmp / name, out_dir / name)
            paths.append(out_dir / name)
        return paths
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _exports(problem, result, data: dict, tmp: Path, formats, guess: bool) -> list[str]:
    solution = SolutionData(problem.scene, data, result)
    names = [p.name for w in writers.chosen("solution", formats) for p in w.write(solution, tmp)]
    if guess:
        write_guess(tmp / "guess.npz", problem, result)
        names.append("guess.npz")
    return names


def write_sweep_exports(out_dir, scene, steps: list, formats=("vtk",)) -> list[Path]:
    """Per accepted step of a finished (or stopped) sweep in out_dir, from its steps.npz, the
    files of each writer in `formats` that writes sweeps (vtk: vtk/step-NNNNN.vtu and the
    ParaView index sweep.pvd, sweep-branch-<b>.pvd for branches b > 0; csv: csv/step-NNNNN.csv;
    post/writers/). Stale step files of an earlier sweep are removed by the manifest (only files
    whose recorded hash still matches). steps: the sweep's Step records (index, branch, parameter)."""
    out_dir = Path(out_dir)
    src = out_dir / "steps.npz"
    chosen = writers.chosen("sweep", formats)
    if not src.is_file() or not steps or not chosen:
        return []
    with np.load(src) as z:
        data = {}
        for key in z.files:
            i, name = key.split("/", 1)
            data.setdefault(int(i), {})[name] = np.array(z[key])
    sweep = SweepData(scene, list(steps), data)
    return [p for w in chosen for p in w.write(sweep, out_dir)]
