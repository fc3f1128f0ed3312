"""Exports of a sampled solution: `solution.csv` (a table) and `solution.vtu` (ParaView), and the
ParaView time-series index (`.pvd`) of a sweep.

The samples are `Problem.samples(result, m)`: a dict of arrays of shape (m,), one entry per state
and output (the same arrays as solution.npz). Nothing is recomputed here: the files hold exactly
those numbers (CSV: 17 significant digits; VTU: float64).

solution.csv   one row per sample, one column per array, header `key [unit]` (units from the
               scene's `units:` and each key's dimension, post/units.py)
solution.vtu   VTK unstructured grid (meshio): the points of the minus rod, the plus rod and the
               birod centreline (m each, in that order), then line cells: each of the three
               curves as m-1 segments (a polyline), and for planar and spatial birods m spokes
               r^- -> r^+ (the chord a c1 at each sample). Point data: every sample array at the
               point's sample (so a centreline point carries N3, theta, ...), plus `part`
               (0 minus, 1 plus, 2 centreline), `sample` (index 0..m-1) and the curve's own
               `tension` (n3^-, n3^+, N3) and `stretch` (alpha^-, alpha^+, alpha); NaN where
               the model has no such array (a spatial birod has no single N3 or alpha). Cell data:
               `part` (0 minus, 1 plus, 2 centreline, 3 spoke). In ParaView: Threshold on
               `part` to show one rod; Tube to give the polylines a thickness.
sweep.pvd      <Collection> of DataSet timestep=parameter file=vtk/step-NNNNN.vtu, one per step

Positions: `line` birods lie on the x axis at r (both sub-rods coincide, (4.1)); `planar` in
z = 0; the planar centreline is (x, y), the spatial one r^- + beta (r^+ - r^-) with beta =
attachment.centreline (Sec. 3.1.1).
"""
from __future__ import annotations

import csv
import os
import tempfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["FORMATS", "parse_formats", "write_csv", "write_vtu", "curves", "write_pvd",
           "read_csv"]

from .formats import FORMATS, parse_formats  # re-exported
from .units import unit_of


def _atomic_text(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=Path(path).parent)
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            write(fh)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


# -- CSV -----------------------------------------------------------------------------------------
def write_csv(path, data: dict, units: dict | None = None) -> Path:
    """One row per sample, one column `key [unit]` per array of shape (m,), values as repr (17
    significant digits, round-trips exactly). units: the scene's `units:` mapping."""
    units = units or {}
    L, F = units.get("length", "m"), units.get("force", "N")
    keys = [k for k, v in data.items() if np.ndim(v) == 1]
    cols = [np.asarray(data[k], float) for k in keys]

    def write(fh):
        w = csv.writer(fh, lineterminator="\n")
        w.writerow([f"{k} [{unit_of(k, L, F)}]" for k in keys])
        for row in zip(*cols):
            w.writerow([repr(float(v)) for v in row])

    _atomic_text(Path(path), write)
    return Path(path)


def read_csv(path) -> dict:
    """solution.csv -> {key: array (m,)} (the header's units dropped)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    keys = [h.split(" [", 1)[0] for h in rows[0]]
    vals = np.array(rows[1:], float).reshape(len(rows) - 1, len(keys))
    return {k: vals[:, j] for j, k in enumerate(keys)}


# -- VTK -----------------------------------------------------------------------------------------
def curves(model: str, data: dict, beta: float = 0.5) -> tuple:
    """(minus, plus, centreline) positions, each (m, 3), of a sampled solution (module docstring),
    from the model's centreline outputs (ModelSpec.centrelines; missing coordinates are 0). A
    model whose 'birod' centreline is its minus rod's (spatial) gets the line r- + beta (r+ - r-)."""
    from ..models import registry

    names = registry.spec(model).centrelines
    m = len(np.asarray(data[names["minus"][0]]))
    get = lambda rod: np.column_stack([np.asarray(data[n], float) for n in names[rod]]
                                      + [np.zeros(m)] * (3 - len(names[rod])))
    rm, rp = get("minus"), get("plus")
    rc = rm + float(beta) * (rp - rm) if names["birod"] == names["minus"] != names["plus"] else get("birod")
    return rm, rp, rc


def _own(data: dict, m: int, minus: str, plus: str, birod: str) -> np.ndarray:
    nan = np.full(m, np.nan)
    return np.concatenate([np.asarray(data.get(k, nan), float) for k in (minus, plus, birod)])


def vtu_mesh(model: str, data: dict, beta: float = 0.5):
    """The meshio.Mesh of solution.vtu (module docstring)."""
    import meshio

    rm, rp, rc = curves(model, data, beta)
    m = len(rm)
    seg = np.column_stack([np.arange(m - 1), np.arange(1, m)])
    lines = [seg, seg + m, seg + 2 * m]
    part = [np.full(m - 1, 0), np.full(m - 1, 1), np.full(m - 1, 2)]
    if not np.array_equal(rm, rp):  # spokes between two distinct sub-rods
        lines.append(np.column_stack([np.arange(m), np.arange(m) + m]))
        part.append(np.full(m, 3))
    point_data = {k: np.tile(np.asarray(v, float), 3) for k, v in data.items() if np.ndim(v) == 1}
    point_data["part"] = np.repeat(np.arange(3), m).astype(np.int32)
    point_data["sample"] = np.tile(np.arange(m), 3).astype(np.int32)
    point_data["tension"] = _own(data, m, "n3_minus", "n3_plus", "N3")
    point_data["stretch"] = _own(data, m, "alpha_minus", "alpha_plus", "alpha")
    return meshio.Mesh(np.vstack([rm, rp, rc]), [("line", np.vstack(lines).astype(np.int64))],
                       point_data=point_data, cell_data={"part": [np.concatenate(part).astype(np.int32)]})


def write_vtu(path, model: str, data: dict, beta: float = 0.5) -> Path:
    """solution.vtu (VTK XML unstructured grid, binary) of one sampled solution."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".vtu", dir=path.parent)
    os.close(fd)
    try:
        vtu_mesh(model, data, beta).write(tmp, file_format="vtu")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_pvd(path, entries: list) -> Path:
    """ParaView collection: entries [(time, relative file name)], in order."""
    body = "".join(f'    <DataSet timestep="{t!r}" part="0" file={quoteattr(str(f))}/>\n' for t, f in entries)
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f"  <Collection>\n{body}  </Collection>\n</VTKFile>\n")
    _atomic_text(Path(path), lambda fh: fh.write(text))
    return Path(path)


def scene_beta(scene) -> float:
    """beta of the centreline drawn in the VTK file: attachment.centreline when it is a number,
    else 0.5 (a spatial birod has no 'diagonal' beta; planar samples carry their own x, y)."""
    b = (scene.data.get("attachment") or {}).get("centreline")
    try:
        return float(b)
    except (TypeError, ValueError):
        return 0.5


def write_sweep_exports(out_dir, scene, steps: list, formats=("vtk",)) -> list[Path]:
    """Per accepted step of a finished (or stopped) sweep in out_dir, from its steps.npz:
    vtk -> vtk/step-NNNNN.vtu and the ParaView index sweep.pvd (branch 0; sweep-branch-<b>.pvd for
    the others), timestep = the parameter when it is strictly monotonic along the branch, else the
    step index (a branch past a fold); csv -> csv/step-NNNNN.csv. Stale step files of an earlier
    sweep are removed by the manifest (only files whose recorded hash still matches). steps: the sweep's Step records (index, branch, parameter)."""
    out_dir = Path(out_dir)
    src = out_dir / "steps.npz"
    if not src.is_file() or not steps:
        return []
    with np.load(src) as z:
        data = {}
        for key in z.files:
            i, name = key.split("/", 1)
            data.setdefault(int(i), {})[name] = np.array(z[key])
    written = []
    beta, units = scene_beta(scene), scene.data["units"]
    for kind in [f for f in ("vtk", "csv") if f in formats]:
        d = out_dir / kind
        d.mkdir(exist_ok=True)
        for st in steps:
            if st.index not in data:
                continue
            name = f"step-{st.index:05d}.{'vtu' if kind == 'vtk' else 'csv'}"
            if kind == "vtk":
                written.append(write_vtu(d / name, scene.model, data[st.index], beta))
            else:
                written.append(write_csv(d / name, data[st.index], units))
        if kind == "vtk":  # step files of an earlier sweep: removed by their manifest hashes (manifest.py)
            for b in sorted({st.branch for st in steps}):
                pts = [st for st in steps if st.branch == b and st.index in data]
                lam = np.array([st.parameter for st in pts])
                mono = len(lam) < 2 or np.all(np.diff(lam) > 0) or np.all(np.diff(lam) < 0)
                entries = [(float(st.parameter) if mono else float(st.index), f"vtk/step-{st.index:05d}.vtu")
                           for st in pts]
                entries.sort(key=lambda e: e[0])
                written.append(write_pvd(out_dir / ("sweep.pvd" if b == 0 else f"sweep-branch-{b}.pvd"), entries))
    return written
