"""Every branch of `solve.branches: all` saved on its own:

    DIR/branches.csv                the table, with `directory` = branches/<name> (empty if the
                                    branch did not converge)
    DIR/branches/<name>/            result.json, solution.{npz,csv,vtu} (per --format), its figures
                                    (shape3d.png, theta.png), guess.npz and scene.yaml

<name> is `<kind>-<k>` (planar-0, helix-0, oscillating-3), with the handedness appended when two
branches share it (helix-0-left, helix-0-right) and then an index; with the cross-check
(solve.branches_cross_check) a deflated mirror image theta -> -theta is `<kind>-<k>-mirror`.
The branch's scene.yaml is the scene with `solve.branches: one` and `solve.guess: guess.npz`: `birod solve
DIR/branches/<name>/scene.yaml` re-solves that branch (post/guessfile.py).
"""
from __future__ import annotations

import csv
import io
from pathlib import Path

from .safewrite import atomic_write
from .guessfile import write_guess  # noqa: F401  (re-exported for callers that save one branch)

__all__ = ["branch_names", "save_branches", "write_table"]


def branch_names(branches) -> list[str]:
    """Each branch's directory name (module doc); a branch whose `stem` is set (a cross-checked
    table's mirror image, strategy/branches.Checked: oscillating-3-mirror) is named by it."""
    base = [getattr(b, "stem", None) or f"{b.kind}-{b.k}" for b in branches]
    names = []
    for i, (b, n) in enumerate(zip(branches, base)):
        if base.count(n) > 1 and b.handedness:
            n = f"{n}-{b.handedness}"
        names.append(n)
    seen: dict = {}
    out = []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        out.append(n if names.count(n) == 1 else f"{n}-{seen[n]}")
    return out


def write_table(path, rows: list) -> Path:
    """The rows as CSV; the columns are every row's keys in order of appearance (an empty cell
    where a row has none)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(dict.fromkeys(k for r in rows for k in r)), lineterminator="\r\n")
    w.writeheader()
    w.writerows(rows)
    return atomic_write(path, lambda fh: fh.write(buf.getvalue().encode()))


def save_branches(problem, branches, target, samples: int, plots: bool, formats, plot_options=None, protect=()):
    """Write every converged branch into target/branches/<name>/ and target/branches.csv;
    returns (rows of the table, paths written)."""
    from .output import write_outputs

    target = Path(target)
    scene = problem.scene.with_overrides(["solve.branches=one", "solve.guess=guess.npz"])
    rows, paths = [], []
    for b, name in zip(branches, branch_names(branches)):
        row = b.row()
        ok = b.result is not None and b.result.success
        row["directory"] = f"branches/{name}" if ok else ""
        rows.append(row)
        if ok:
            paths += write_outputs(problem, b.result, target / "branches" / name, samples=samples, plots=plots,
                                   formats=formats, guess=True, plot_options=plot_options,
                                   scene_yaml=scene.to_yaml(), title=f"{problem.scene.name}, {name}",
                                   protect=protect)
    target.mkdir(parents=True, exist_ok=True)
    paths.append(write_table(target / "branches.csv", rows))
    return rows, paths
