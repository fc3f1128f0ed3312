"""vtk: ParaView files of sampled solutions (VTK XML unstructured grid, binary, through meshio).

solution.vtu   the points of the minus rod, the plus rod and the birod centreline (m each, in
               that order), then line cells: each of the three curves as m-1 segments (a
               polyline), and for planar and spatial birods m spokes r^- -> r^+ (the chord a c1
               at each sample). Point data: every sample array at the point's sample (so a
               centreline point carries N3, theta, ...), plus `part` (0 minus, 1 plus, 2
               centreline), `sample` (index 0..m-1) and the curve's own `tension` (n3^-, n3^+,
               N3) and `stretch` (alpha^-, alpha^+, alpha); NaN where the model has no such array
               (a spatial birod has no single N3 or alpha). Cell data: `part` (0 minus, 1 plus,
               2 centreline, 3 spoke). In ParaView: Threshold on `part` to show one rod; Tube to
               give the polylines a thickness.
vtk/step-NNNNN.vtu + sweep.pvd   a sweep: one .vtu per accepted step and the ParaView index,
               <Collection> of DataSet timestep=parameter (the step index on a branch past a
               fold) file=vtk/step-NNNNN.vtu; sweep-branch-<b>.pvd for branches b > 0.

Positions: `line` birods lie on the x axis at r (both sub-rods coincide, (4.1)); `planar` in
z = 0; the planar centreline is (x, y), the spatial one r^- + beta (r^+ - r^-) with beta =
attachment.centreline (Sec. 3.1.1). Float64 throughout: the file holds exactly solution.npz's numbers.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..safewrite import TEMP_PREFIX, atomic_write
from .base import SolutionData, SweepData, Writer, scene_beta

__all__ = ["WRITER", "curves", "vtu_mesh", "write_vtu", "write_pvd"]


def curves(model: str, data: dict, beta: float = 0.5) -> tuple:
    """(minus, plus, centreline) positions, each (m, 3), of a sampled solution (module docstring),
    from the model's centreline outputs (ModelSpec.centrelines; missing coordinates are 0). A
    model whose 'birod' centreline is its minus rod's (spatial) gets the line r- + beta (r+ - r-)."""
    from ...models import registry as models  # casadi: loaded when a file is drawn, not at `birod` start

    names = models.spec(model).centrelines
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
    import meshio  # the VTK writer's own dependency, loaded when a .vtu is written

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


def write_vtu(path, model: str, data: dict, beta: float = 0.5, point_data: dict | None = None) -> Path:
    """solution.vtu (VTK XML unstructured grid, binary) of one sampled solution, atomically
    (meshio writes a named file: a temporary one beside `path`, then os.replace); point_data:
    extra point arrays (3 m rows: minus, plus, centreline, vtu_mesh's order), e.g. a mode's
    displacement."""
    path = Path(path)
    mesh = vtu_mesh(model, data, beta)
    mesh.point_data.update({k: np.asarray(v, float) for k, v in (point_data or {}).items()})
    fd, tmp = tempfile.mkstemp(prefix=TEMP_PREFIX + "tmp-", suffix=".vtu", dir=path.parent)
    os.close(fd)
    try:
        mesh.write(tmp, file_format="vtu")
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
    return atomic_write(Path(path), lambda fh: fh.write(text.encode()))


def _branch_index(steps: list, data: dict, branch: int) -> list:
    """(timestep, file) of a branch's steps: the parameter when it is strictly monotonic along
    the branch, else the step index (a branch past a fold), sorted by timestep."""
    pts = [st for st in steps if st.branch == branch and st.index in data]
    lam = np.array([st.parameter for st in pts])
    mono = len(lam) < 2 or np.all(np.diff(lam) > 0) or np.all(np.diff(lam) < 0)
    entries = [(float(st.parameter) if mono else float(st.index), f"vtk/step-{st.index:05d}.vtu") for st in pts]
    entries.sort(key=lambda e: e[0])
    return entries


class VtkWriter(Writer):
    name = "vtk"
    suffixes = (".vtu", ".pvd")
    kinds = frozenset({"solution", "sweep"})

    def write_solution(self, data: SolutionData, out: Path) -> list[Path]:
        return [write_vtu(out / f"{data.stem}.vtu", data.scene.model, data.data, scene_beta(data.scene))]

    def write_sweep(self, data: SweepData, out: Path) -> list[Path]:
        d = out / "vtk"
        d.mkdir(exist_ok=True)
        beta, model = scene_beta(data.scene), data.scene.model
        written = [write_vtu(d / f"step-{st.index:05d}.vtu", model, data.data[st.index], beta)
                   for st in data.steps if st.index in data.data]
        # step files of an earlier sweep: removed by their manifest hashes (post/manifest.py)
        for b in sorted({st.branch for st in data.steps}):
            name = "sweep.pvd" if b == 0 else f"sweep-branch-{b}.pvd"
            written.append(write_pvd(out / name, _branch_index(data.steps, data.data, b)))
        return written


WRITER = VtkWriter()
