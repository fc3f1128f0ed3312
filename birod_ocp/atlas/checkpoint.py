"""Atlas files in one directory; resumable.

    atlas.json       the manifest: hash of the scene and the atlas settings, keys, point count,
                     provenance; at the end also the run's statistics (computed, skipped,
                     NLPs built, wall time, engine)
    points.jsonl     the source of truth: one JSON line per finished point (its rows), appended
                     with a single write(2) on an O_APPEND descriptor as each point finishes; a
                     line cut short by a kill is ignored on reading; the last line of a point wins
                     (--retry-failed appends a newer one)
    chains/C-P.state warm-start state (x, lam_x, lam_g) of the latest finished point P of chain C,
                     written before its line, the previous one removed after: a resumed chain
                     continues from exactly the point an uninterrupted run would have used
    atlas.csv        the table (table.py), rewritten atomically from points.jsonl
    atlas.parquet    the same table with provenance metadata (pyarrow installed)
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np

from ..sweep.checkpoint import _atomic

__all__ = ["AtlasStore", "CheckpointMismatch"]


class CheckpointMismatch(Exception):
    """The directory holds an atlas computed for another scene or other atlas settings."""


def _json(obj) -> str:
    def default(o):
        if isinstance(o, (np.floating, np.integer)):
            return o.item()
        if hasattr(o, "tolist"):
            return o.tolist()
        return str(o)
    return json.dumps(obj, default=default, allow_nan=True)


class AtlasStore:
    FILES = ("atlas.json", "points.jsonl", "atlas.csv", "atlas.parquet")

    def __init__(self, out_dir, digest: str):
        self.dir, self.digest = Path(out_dir), digest
        self.chains = self.dir / "chains"
        self.log = self.dir / "points.jsonl"

    def exists(self) -> bool:
        return (self.dir / "atlas.json").is_file() or self.log.is_file()

    def clear(self):
        shutil.rmtree(self.chains, ignore_errors=True)
        for name in self.FILES:
            (self.dir / name).unlink(missing_ok=True)

    def check(self):
        """Raise CheckpointMismatch if the directory was written for another atlas."""
        path = self.dir / "atlas.json"
        if not path.is_file():
            return
        have = json.loads(path.read_text()).get("digest")
        if have != self.digest:
            raise CheckpointMismatch(
                f"{self.dir} holds an atlas computed for another scene or other atlas settings (hash {have}, "
                f"now {self.digest}); run without --resume to start over, or choose another --out directory")

    def write_manifest(self, manifest: dict):
        text = json.dumps({"digest": self.digest, **manifest}, indent=2, default=str) + "\n"
        _atomic(self.dir / "atlas.json", lambda fh: fh.write(text.encode()))

    def append(self, record: dict):
        """One finished point: a single write of one line (kill-safe: a cut line is dropped)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        line = (_json({"digest": self.digest, **record}) + "\n").encode()
        fd = os.open(self.log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            n = os.write(fd, line)
            if n != len(line):
                raise OSError(f"{self.log}: short write ({n} of {len(line)} bytes)")
        finally:
            os.close(fd)

    def load(self) -> dict:
        """{point id: record} of the finished points (the last line of each id)."""
        done = {}
        if not self.log.is_file():
            return done
        data = self.log.read_bytes()
        complete = data[: data.rfind(b"\n") + 1]
        for line in complete.splitlines():
            try:
                rec = json.loads(line)
            except ValueError:
                continue
            if rec.get("digest") == self.digest:
                done[rec["id"]] = rec
        if len(complete) != len(data):  # a line cut short by a kill: drop it from the file
            _atomic(self.log, lambda fh: fh.write(complete))
        return done

    # -- warm-start states of the chains ----------------------------------------------------------
    def save_state(self, chain: int, pos: int, state: dict):
        """One small file per chain: a JSON header line (names, lengths) and the float64 bytes,
        written to a fixed temporary name and renamed (atomic; one writer per chain). About 0.1 ms
        (np.savez through a temporary file took ~1 ms per point, in the parent of the workers)."""
        names = list(state)
        arrays = [np.ascontiguousarray(np.asarray(state[k], dtype=np.float64)) for k in names]
        head = json.dumps({"names": names, "shapes": [a.shape for a in arrays]}).encode() + b"\n"
        self.chains.mkdir(parents=True, exist_ok=True)
        path = self.chains / f"{chain}-{pos}.state"
        tmp = self.chains / f".{chain}.tmp"
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            os.write(fd, head + b"".join(a.tobytes() for a in arrays))
        finally:
            os.close(fd)
        os.replace(tmp, path)

    def drop_state(self, chain: int, pos: int):
        try:
            os.unlink(self.chains / f"{chain}-{pos}.state")
        except FileNotFoundError:
            pass

    def state(self, chain: int, pos: int) -> dict | None:
        path = self.chains / f"{chain}-{pos}.state"
        if not path.is_file():
            return None
        data = path.read_bytes()
        nl = data.index(b"\n")
        head = json.loads(data[:nl])
        flat = np.frombuffer(data[nl + 1:], dtype=np.float64)
        sizes = [int(np.prod(sh)) for sh in head["shapes"]]
        if flat.size != sum(sizes):
            return None  # cannot happen after a rename; a cold start is always safe
        out, k = {}, 0
        for name, shape, n in zip(head["names"], head["shapes"], sizes):
            out[name] = flat[k:k + n].reshape(shape).copy()
            k += n
        return out
