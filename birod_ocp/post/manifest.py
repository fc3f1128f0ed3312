"""What a run left in its output directory: `manifest.json` lists the files of the last run, and
the files of the same kind that the run did not rewrite are removed (a `shape3d.png` of an
earlier spatial scene does not stay beside a planar result).

"Of its kind": the files listed in the previous manifest.json (of a solve or a sweep), and, for
`birod solve` into a directory written before manifests existed, the fixed names it writes
(SOLVE_FILES) and the branch directories (branches/*/ holding only SOLVE_FILES). Nothing else in
the directory is touched.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["SOLVE_FILES", "finalize", "MANIFEST"]
MANIFEST = "manifest.json"
SOLVE_FILES = ("result.json", "solution.npz", "solution.csv", "solution.vtu", "scene.yaml", "guess.npz",
               "line.png", "shape.png", "stresses.png", "shape3d.png", "theta.png", "branches.png", "branches.csv")


def _previous(out_dir: Path, kind: str) -> set:
    """The files of the previous manifest if it was written by a run of the same kind."""
    try:
        m = json.loads((out_dir / MANIFEST).read_text())
        return set(m["files"]) if m.get("kind") == kind else set()
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return set()


def finalize(out_dir, written: list, kind: str = "solve") -> list[Path]:
    """Remove out_dir's stale files of this kind, write manifest.json listing `written` (paths
    inside out_dir), return the stale paths removed."""
    out_dir = Path(out_dir)
    now = {Path(p).resolve().relative_to(out_dir.resolve()).as_posix() for p in written}
    old = _previous(out_dir, kind)
    if kind == "solve":
        old |= {n for n in SOLVE_FILES if (out_dir / n).is_file()}
    bdir = out_dir / "branches"
    if kind == "solve" and bdir.is_dir():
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
