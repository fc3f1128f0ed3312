"""`birod sweep --modes K` (issue 25): the K lowest omega^2 of the vibration modes
(stability/modes.py) at every accepted step, beside the stability index of the same step.

sweep-modes.json   one row per step: step, branch, parameter, index (the step's stability
                   block), omega2 [K] (1/s^2; null where not computed: a restored step of a
                   resumed sweep keeps no solution, a step of a pseudo-arclength NLP none of this
                   problem's size) and `agree`: the count of negative omega^2 (rigid modes aside)
                   equals the index (the pencil's inertia is Sylvester's: M > 0 does not change
                   the signs, so they must agree wherever both are computed).
sweep-modes.png    omega^2 against the parameter, one line per k and branch; index changes marked.
"""
from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from ..post.plots import new_figure, save_figure
from ..post.safewrite import atomic_write
from ..result import jsonable
from ..stability.inertia import NoInertia, rod_inertia
from ..stability.modes import ModesError, modes_refusal

__all__ = ["step_modes", "write_sweep_modes", "refusal"]
log = logging.getLogger(__name__)


def step_modes(step, count: int) -> dict:
    """The row of one accepted step (module doc)."""
    st = (step.result.stability if step.result is not None else None) or {}
    row = {"step": step.index, "branch": step.branch, "parameter": step.parameter, "index": st.get("index"),
           "omega2": None, "rigid": None, "agree": None}
    res, prob = step.result, step.problem
    if res is None or prob is None or res.raw is None or np.size(res.raw["x"]) != prob.solver.tr.nv:
        return row
    try:
        rep = prob.modes(res, count)
    except (ModesError, ArithmeticError, RuntimeError, ValueError) as exc:
        log.warning("step %d: modes not computed: %s", step.index, exc)
        return row
    neg = int(np.count_nonzero((rep.omega2 < 0) & ~rep.rigid))
    row.update(omega2=[float(v) for v in rep.omega2], rigid=[bool(r) for r in rep.rigid],
               negative=neg, agree=None if row["index"] is None else bool(neg == min(row["index"], count)))
    return row


def refusal(scene, count: int, problem=None) -> str | None:
    """Why `--modes count` cannot run on this scene (checked before the sweep starts: exit 2), or
    None: the count, the inertia, and with the sweep's `problem` what `birod modes` checks too
    (stability.modes.modes_refusal: the model's kinetics, its formulation, the mesh's largest count)."""
    if count < 1:
        return f"argument --modes: expected a mode count >= 1, found {count}"
    try:
        rod_inertia(scene.data)
    except NoInertia as exc:
        return f"{scene.source}: {exc.keypath.rsplit('.', 1)[0]}: expected a 'density' (with a section) or a " \
               "'line_density' for --modes, found no inertia"
    why = None if problem is None else modes_refusal(problem, count)
    if why is not None:
        what, text = why
        return f"{scene.source}: model: {text}" if what == "model" else f"argument --modes: {text}"
    return None


def write_sweep_modes(out: Path, rows: list, over: str, plots: bool = True) -> list[Path]:
    out = Path(out)
    text = json.dumps(jsonable({"over": over, "units": {"omega2": "1/s^2"}, "steps": rows}), indent=1)
    written = [atomic_write(out / "sweep-modes.json", lambda fh: fh.write(text.encode()))]
    done = [r for r in rows if r["omega2"] is not None]
    if plots and done:
        written.append(_plot(out / "sweep-modes.png", done, over))
    return written


def _plot(path: Path, rows: list, over: str) -> Path:
    fig = new_figure((6.4, 4.4), dpi=110)
    ax = fig.subplots()
    K = max(len(r["omega2"]) for r in rows)
    for b in sorted({r["branch"] for r in rows}):
        pts = sorted((r for r in rows if r["branch"] == b), key=lambda r: r["step"])
        lam = np.array([r["parameter"] for r in pts])
        W = np.array([r["omega2"] + [np.nan] * (K - len(r["omega2"])) for r in pts])
        for k in range(K):
            ax.plot(lam, W[:, k], marker=".", ms=3, lw=1, color=f"C{k % 10}", ls="-" if b == 0 else "--",
                    label=f"ω²_{k + 1}" if b == 0 else None)
        idx = [r["index"] for r in pts]
        for i in range(1, len(pts)):
            if idx[i] is not None and idx[i - 1] is not None and idx[i] != idx[i - 1]:
                ax.axvline(0.5 * (lam[i] + lam[i - 1]), color="tab:red", lw=0.8, ls=":")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel(over)
    ax.set_ylabel("ω² (1/s²)")
    ax.set_title("ω² of the lowest modes (dotted red: the stability index changes)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save_figure(fig, path, dpi=110)
