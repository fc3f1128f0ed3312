"""Sweep files in one directory, every write atomic (temporary file + os.replace).

    steps/NNNNN.npz   one chunk per continuation step, named by its first step index: the
                      accepted records (metadata JSON + samples) and the continuation state
                      after them (cursor, pending branch switches) -- the source of truth
    sweep.csv         the table, rewritten after every chunk
    steps.npz         all samples keyed '<step>/<output>' (assembled when the sweep ends)
    sweep.json        status, message, spec, events (when the sweep ends)
    sweep.done        completion marker with the parameters hash: a finished sweep is not recomputed

Resume reads the chunks in order; a chunk is either complete or absent, so nothing is lost or
duplicated. Every chunk carries the hash of the scene and sweep settings it was computed for.
"""
from __future__ import annotations

import csv
import io
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["Store", "CheckpointMismatch"]


class CheckpointMismatch(Exception):
    """The directory holds a sweep computed for another scene or other sweep settings."""


def _atomic(path: Path, write, durable: bool = False):
    """Write via a temporary file and os.replace; durable: fsync first (the chunks, which are the
    source of truth; the table and the assembled files can be rebuilt from them)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            if durable:
                os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; these are ordinary result files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _json(obj) -> str:
    return json.dumps(obj, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))


class Store:
    FILES = ("sweep.csv", "steps.npz", "sweep.json", "sweep.done", "bifurcation.png")

    def __init__(self, out_dir, digest: str):
        self.dir, self.digest = Path(out_dir), digest
        self.chunks = self.dir / "steps"

    # -- state ------------------------------------------------------------------------------------
    def finished(self) -> bool:
        marker = self.dir / "sweep.done"
        return marker.is_file() and json.loads(marker.read_text()).get("digest") == self.digest

    def has_chunks(self) -> bool:
        return self.chunks.is_dir() and any(self.chunks.glob("*.npz"))

    def clear(self):
        shutil.rmtree(self.chunks, ignore_errors=True)
        for name in self.FILES:
            (self.dir / name).unlink(missing_ok=True)

    def write_chunk(self, records: list, state: dict, arrays: dict):
        """records: [(meta dict, samples dict or None)]; state: JSON-able; arrays: name -> array."""
        data = {"meta": np.array(_json({"digest": self.digest, "records": [m for m, _ in records],
                                        "state": state}))}
        for i, (meta, samples) in enumerate(records):
            for k, v in (samples or {}).items():
                data[f"r{i}/{k}"] = np.asarray(v)
        data.update(arrays)
        first = records[0][0]["step"] if records else state["next_index"]
        _atomic(self.chunks / f"{first:05d}.npz", lambda fh: np.savez(fh, **data), durable=True)

    def load(self):
        """(records [(meta, chunk path, i)], state, arrays of the last chunk) or None."""
        if not self.has_chunks():
            return None
        for stale in list(self.chunks.glob(".tmp-*")) + list(self.dir.glob(".tmp-*")):
            stale.unlink(missing_ok=True)  # a write cut short by a kill: never part of the sweep
        records, state, arrays = [], None, None
        for path in sorted(self.chunks.glob("*.npz")):
            with np.load(path) as z:
                meta = json.loads(str(z["meta"]))
                if meta["digest"] != self.digest:
                    raise CheckpointMismatch(
                        f"{self.dir} holds a sweep computed for another scene or other sweep settings "
                        f"(hash {meta['digest']}, now {self.digest}); run without --resume to start over, "
                        "or choose another --out directory")
                records += [(m, path, i) for i, m in enumerate(meta["records"])]
                state = meta["state"]
                arrays = {k: np.array(z[k]) for k in z.files if k != "meta" and not k.startswith("r")}
        expected = list(range(len(records)))
        if [m["step"] for m, _, _ in records] != expected:
            raise CheckpointMismatch(f"{self.chunks}: step files are not contiguous; run without --resume")
        return records, state, arrays

    @staticmethod
    def samples(path: Path, i: int) -> dict:
        with np.load(path) as z:
            pre = f"r{i}/"
            return {k[len(pre):]: np.array(z[k]) for k in z.files if k.startswith(pre)}

    # -- outputs ----------------------------------------------------------------------------------
    def write_table(self, rows: list, columns: list):
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
        _atomic(self.dir / "sweep.csv", lambda fh: fh.write(buf.getvalue().encode()))

    def write_steps_npz(self, known: dict | None = None):
        """Assemble steps.npz; `known` {step: samples} already in memory (not re-read)."""
        known = known or {}
        data = {f"{i}/{k}": v for i, smp in known.items() for k, v in smp.items()}
        for path in sorted(self.chunks.glob("*.npz")):
            if int(path.stem) in known:
                continue
            with np.load(path) as z:
                recs = json.loads(str(z["meta"]))["records"]
                for i, m in enumerate(recs):
                    pre = f"r{i}/"
                    data.update({f"{m['step']}/{k[len(pre):]}": np.array(z[k]) for k in z.files if k.startswith(pre)})
        _atomic(self.dir / "steps.npz", lambda fh: np.savez(fh, **data))

    def write_report(self, report: dict, done: bool):
        _atomic(self.dir / "sweep.json", lambda fh: fh.write((json.dumps(report, indent=2, default=str) + "\n").encode()))
        if done:
            marker = _json({"digest": self.digest, "steps": report.get("steps")})
            _atomic(self.dir / "sweep.done", lambda fh: fh.write(marker.encode()))
