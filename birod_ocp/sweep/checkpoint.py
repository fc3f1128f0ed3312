"""Sweep files in one directory, every write atomic (temporary file + os.replace).

    steps/NNNNN.npz   one chunk per continuation step, named by its first step index: the
                      accepted records (metadata JSON + samples) and the continuation state
                      after them (cursor, pending branch switches) -- the source of truth
    sweep.csv         the table, rewritten after every chunk
    steps.npz         all samples keyed '<step>/<output>' (assembled when the sweep ends)
    sweep.json        status, message, spec, events (when the sweep ends)
    sweep.done        completion marker with the parameters hash: a finished sweep is not recomputed

Resume reads the chunks in order; a chunk is either complete or absent, so nothing is lost or
duplicated. Every chunk carries the hash of the scene and sweep settings it was computed for,
and a checksum (sha256) of its metadata and arrays, as does sweep.done (issue 32). A chunk that
fails it or does not parse (garbled, empty, cut short, edited) is never trusted: it and the
chunks after it are removed and recomputed from the last good chunk's continuation state, and
the run says so (`Store.failed`); the final table is the uninterrupted run's.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
import re
from pathlib import Path

import numpy as np

from ..post.manifest import file_matches, read_manifest
from ..post.safewrite import TEMP_PREFIX, atomic_write

__all__ = ["Store", "CheckpointMismatch"]
log = logging.getLogger(__name__)
CHUNK = re.compile(r"\d{5}\.npz")  # steps/NNNNN.npz: the only names read or removed in steps/


class CheckpointMismatch(Exception):
    """The directory holds a sweep computed for another scene or other sweep settings."""


def _atomic(path: Path, write, durable: bool = False):
    """post/safewrite.atomic_write (the one writer of result files; kept under this name for callers)."""
    return atomic_write(path, write, durable)


def _json(obj) -> str:
    return json.dumps(obj, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))


def _chunk_checksum(arrays: dict) -> str:
    """sha256 over every array of a chunk (name, dtype, shape, bytes), 'meta' included."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(f"{k}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _text_checksum(obj: dict) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()


def _read_chunk(path: Path):
    """(meta, arrays without meta) of a chunk that verifies, else None (never raises)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: np.array(z[k]) for k in z.files}
        checksum = str(arrays.pop("checksum"))
        if checksum != _chunk_checksum(arrays):
            return None
        meta = json.loads(str(arrays.pop("meta")))
        steps = [m["step"] for m in meta["records"]]
        if not isinstance(meta["digest"], str) or not all(isinstance(i, int) for i in steps) \
                or not isinstance(meta["state"], dict):
            return None
        return meta, arrays
    except Exception:  # an untrusted file: zipfile, zlib, EOF, value, key, type and OS errors alike
        return None


class Store:
    FILES = ("sweep.csv", "steps.npz", "sweep.json", "sweep.done", "bifurcation.png")

    def __init__(self, out_dir, digest: str):
        self.dir, self.digest = Path(out_dir), digest
        self.chunks = self.dir / "steps"
        self.failed = 0  # chunks that failed their checksum or did not parse (recomputed)
        self.discarded = 0  # good chunks after a failed one (recomputed too)
        self.paths = []  # the chunks of this sweep, in order (loaded and written)
        self.written = set()  # every file of this run (the manifest lists them)

    # -- state ------------------------------------------------------------------------------------
    @classmethod
    def recognizes(cls, directory) -> bool:
        """Does `directory` hold a sweep checkpoint of this tool (a chunk that verifies)?"""
        steps = Path(directory) / "steps"
        return steps.is_dir() and any(CHUNK.fullmatch(p.name) and _read_chunk(p) is not None
                                      for p in steps.iterdir())

    def _chunk_files(self) -> list:
        if not self.chunks.is_dir() or self.chunks.is_symlink():
            return []
        return sorted(p for p in self.chunks.iterdir() if CHUNK.fullmatch(p.name) and not p.is_symlink())

    def marker(self) -> dict | None:
        """sweep.done if it parses, verifies and is of this digest."""
        try:
            m = json.loads((self.dir / "sweep.done").read_bytes())
            ok = isinstance(m, dict) and m.get("checksum") == _text_checksum({k: v for k, v in m.items()
                                                                               if k != "checksum"})
        except (OSError, ValueError):
            return None
        return m if ok and m.get("digest") == self.digest else None

    def outputs_intact(self, plots: bool) -> bool:
        """Are the files a finished sweep assembled (FILES) all there, as the manifest recorded
        them? Then they are part of this run unchanged (else the caller writes them again)."""
        m = read_manifest(self.dir)
        names = [n for n in self.FILES if plots or n != "bifurcation.png"]
        if m is None or m["kind"] != "sweep" or not all(
                n in m["files"] and file_matches(self.dir / n, m["files"][n]) for n in names):
            return False
        self.written |= {self.dir / n for n in names}
        return True

    def finished(self) -> bool:
        return self.marker() is not None

    def has_chunks(self) -> bool:
        return bool(self._chunk_files())

    def clear(self):
        """Remove the files of an earlier sweep here that are provably this tool's: chunks that
        verify, a sweep.done that verifies, FILES whose content matches the manifest's hash.
        Anything else stays (a file of one of these names is replaced when this run writes it)."""
        for p in self._chunk_files():
            if _read_chunk(p) is not None:
                p.unlink(missing_ok=True)
        for stale in self.chunks.glob(TEMP_PREFIX + "*") if self.chunks.is_dir() else ():
            stale.unlink(missing_ok=True)
        m = read_manifest(self.dir)
        recorded = m["files"] if m is not None and m["kind"] == "sweep" else {}
        for name in self.FILES:
            p = self.dir / name
            ours = (name in recorded and file_matches(p, recorded[name])) or (name == "sweep.done" and self.marker())
            if ours:
                p.unlink(missing_ok=True)
        self.paths = []

    def write_chunk(self, records: list, state: dict, arrays: dict):
        """records: [(meta dict, samples dict or None)]; state: JSON-able; arrays: name -> array."""
        data = {"meta": np.array(_json({"digest": self.digest, "records": [m for m, _ in records],
                                        "state": state}))}
        for i, (meta, samples) in enumerate(records):
            for k, v in (samples or {}).items():
                data[f"r{i}/{k}"] = np.asarray(v)
        data.update(arrays)
        data["checksum"] = np.array(_chunk_checksum(data))
        first = records[0][0]["step"] if records else state["next_index"]
        path = self.chunks / f"{first:05d}.npz"
        _atomic(path, lambda fh: np.savez(fh, **data), durable=True)
        self.paths.append(path)
        self.written.add(path)

    def load(self):
        """(records [(meta, chunk path, i)], state, arrays of the last chunk) or None: the chunks
        that verify, in order, up to the first that does not (or does not continue the steps);
        that one and the later ones are removed (counted in self.failed / self.discarded)."""
        files = self._chunk_files()
        if not files:
            return None
        for stale in list(self.chunks.glob(TEMP_PREFIX + "*")) + list(self.dir.glob(TEMP_PREFIX + "*")):
            stale.unlink(missing_ok=True)  # a write cut short by a kill: never part of the sweep
        records, state, arrays, good = [], None, None, []
        for k, path in enumerate(files):
            got = _read_chunk(path)
            if got is not None and got[0]["digest"] != self.digest:
                raise CheckpointMismatch(
                    f"{self.dir} holds a sweep computed for another scene or other sweep settings "
                    f"(hash {got[0]['digest']}, now {self.digest}); run without --resume to start over, "
                    "or choose another --out directory")
            steps = [m["step"] for m in got[0]["records"]] if got is not None else None
            if got is None or steps != list(range(len(records), len(records) + len(steps))):
                bad = files[k:]
                self.failed = sum(_read_chunk(p) is None for p in bad)
                self.discarded = len(bad) - self.failed
                log.warning("%s: %d checkpoint record(s) failed their checksum or did not parse; recomputed "
                            "from step %d", self.chunks, self.failed, len(records))
                for p in bad:
                    p.unlink(missing_ok=True)
                break
            meta, arr = got
            records += [(m, path, i) for i, m in enumerate(meta["records"])]
            state = meta["state"]
            arrays = {k: v for k, v in arr.items() if not k.startswith("r")}
            good.append(path)
        if not good:
            return None
        self.paths = list(good)
        self.written |= set(good)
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
        self.written.add(self.dir / "sweep.csv")

    def write_steps_npz(self, known: dict | None = None):
        """Assemble steps.npz; `known` {step: samples} already in memory (not re-read)."""
        known = known or {}
        data = {f"{i}/{k}": v for i, smp in known.items() for k, v in smp.items()}
        for path in self.paths:
            if int(path.stem) in known:
                continue
            with np.load(path) as z:
                recs = json.loads(str(z["meta"]))["records"]
                for i, m in enumerate(recs):
                    pre = f"r{i}/"
                    data.update({f"{m['step']}/{k[len(pre):]}": np.array(z[k]) for k in z.files if k.startswith(pre)})
        _atomic(self.dir / "steps.npz", lambda fh: np.savez(fh, **data))
        self.written.add(self.dir / "steps.npz")

    def write_report(self, report: dict, done: bool):
        _atomic(self.dir / "sweep.json",
                lambda fh: fh.write((json.dumps(report, indent=2, default=str) + "\n").encode()))
        self.written.add(self.dir / "sweep.json")
        if done:
            m = {"digest": self.digest, "steps": report.get("steps")}
            marker = json.dumps({**m, "checksum": _text_checksum(m)})
            _atomic(self.dir / "sweep.done", lambda fh: fh.write(marker.encode()))
            self.written.add(self.dir / "sweep.done")
