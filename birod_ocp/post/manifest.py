"""What a run left in its output directory: `manifest.json` lists the files of the last run, and
the files of the same kind that the run did not rewrite are removed (a `shape3d.png` of an
earlier spatial scene does not stay beside a planar result).

"Of its kind": the files listed in the previous manifest.json, and, for directories written
before manifests existed, the fixed names `birod solve` writes (SOLVE_FILES) and the branch
directories (branches/*/ holding only SOLVE_FILES). Nothing else in the directory is touched.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["SOLVE_FILES", "finalize", "MANIFEST"]
MANIFEST = "manifest.json"
SOLVE_FILES = ("result.json", "solution.npz", "solution.csv", "solution.vtu", "scene.yaml", "guess.npz",
               "line.png", "shape.png", "stresses.png", "shape3d.png", "theta.png", "branches.png", "branches.csv")


def _previous(out_dir: Path) -> set:
    try:
        return set(json.loads((out_dir / MANIFEST).read_text())["files"])
    except (OSError, ValueError, KeyError, TypeError):
        return set()


def finalize(out_dir, written: list, kind: str = "solve") -> list[Path]:
    """Remove out_dir's stale files of this kind, write manifest.json listing `written` (paths
    inside out_dir), return the stale paths removed."""
    out_dir = Path(out_dir)
    now = {Path(p).resolve().relative_to(out_dir.resolve()).as_posix() for p in written}
    old = _previous(out_dir) | {n for n in SOLVE_FILES if (out_dir / n).is_file()}
    bdir = out_dir / "branches"
    if bdir.is_dir():
        for sub in bdir.iterdir():
            if sub.is_dir() and all(f.name in SOLVE_FILES for f in sub.iterdir()):
                old |= {f"branches/{sub.name}/{f.name}" for f in sub.iterdir()}
    removed = []
    for rel in sorted(old - now - {MANIFEST}):
        p = out_dir / rel
        if ".." in Path(rel).parts or not p.is_file():
            continue
        p.unlink()
        removed.append(p)
        parent = p.parent
        while parent != out_dir and parent.is_dir() and not any(parent.iterdir()):
            parent.rmdir()
            parent = parent.parent
    text = json.dumps({"kind": kind, "files": sorted(now)}, indent=2) + "\n"
    tmp = out_dir / f".{MANIFEST}.tmp"
    tmp.write_text(text)
    os.replace(tmp, out_dir / MANIFEST)
    return removed
