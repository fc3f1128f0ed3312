"""The structure cache (issue 26 item 1): CasADi Functions built once per NLP *structure*.

Two problems whose scenes differ only in NLP parameter values (growth time t, the scene's
parameters: block, promoted key paths) have the same BVP graph -- the parameters are symbols --
and so the same transcription, Newton system and IPOPT solver. Anything else the model bakes in
(a rod's length that is not a parameter, a law's constant, the scales it chose) is a constant of
the graph and changes the key. The key is a sha256 of what the Functions are built from (the
BVP's serialised graph and numeric arrays, the scheme, the mesh, ...; `structure_key`) and of
the version stamp `STAMP` (package, CasADi, cache format, and a digest of the source of the
modules that build an entry: an edited tree never reads another code's entries).

Two stores:
  * memory (this process): the built objects themselves, by key, the least recently used dropped
    beyond MEMORY_ENTRIES entries or MEMORY_UNKNOWNS NLP unknowns;
  * disk: named CasADi Functions serialised by CasADi (StringSerializer), one file per key under
    the user cache directory (platformdirs, else $XDG_CACHE_HOME or ~/.cache, then birod_ocp/).
    Only what loads faster than it builds goes to disk: the per-interval SX Functions (the
    symbolic differentiation of the model's equations). The N-dependent MX layer (the mesh-wide
    Jacobian's sparsity and nonzero permutation: 1.2e5 nonzeros at N = 400 planar, 13 MB as
    CasADi serialises them) deserialises slower than it builds (measured: 110 ms against 65 ms;
    a 600k-entry Sparsity alone takes 115 ms) and is kept in memory only.

Safety: an entry is `MAGIC`, the sha256 of its payload, the payload; one whose checksum,
header or contents do not match is rebuilt and replaced, never used. Writes go to a temporary
file in the same directory, then os.replace: a reader sees the old entry or the new one, never a
half-written file, whatever the number of concurrent writers. The directory's size is bounded
(BIROD_CACHE_MAX_MB, default 200): the least recently used entries (modification time, renewed on
every load) are removed when a write passes the bound.

Environment: BIROD_CACHE=<dir> puts the disk store there; BIROD_CACHE=off disables both stores
(every build is a cold build; `birod ... --no-cache` sets it for the command).
"""
from __future__ import annotations

import dataclasses
import hashlib
import logging
import os
import tempfile
from collections import OrderedDict
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np

from ..version import package_version

try:  # optional: the platform's user cache directory (on Linux the same as the XDG rule of cache_dir)
    import platformdirs
except ImportError:
    platformdirs = None

__all__ = ["StructureCache", "STRUCTURES", "STAMP", "FORMAT", "structure_key", "bvp_digest", "cache_dir",
           "cache_enabled"]
log = logging.getLogger(__name__)

FORMAT = 1  # the entry layout below; raise it when the file format or what an entry holds changes
SOURCES = ("bvp.py", "scheme.py", "transcription.py", "cache.py")  # the code that builds a disk entry


def source_digest() -> str:
    """sha256 (16 hex digits) of the SOURCES beside this module ('unknown' if unreadable)."""
    h = hashlib.sha256()
    try:
        for name in SOURCES:
            h.update((Path(__file__).parent / name).read_bytes())
    except OSError:
        return "unknown"
    return h.hexdigest()[:16]


STAMP = f"birod_ocp {package_version()} casadi {ca.__version__} format {FORMAT} source {source_digest()}"
MAGIC = b"birod-structure-cache\n"
SUFFIX = ".casadi"
# the memory store keeps at most MEMORY_ENTRIES objects, of at most MEMORY_UNKNOWNS NLP unknowns together
# (their weights): a 3D build at N = 3,200 (~3e5 unknowns) holds ~0.4 GB; an object larger than the
# bound is not kept (it lives as long as its problem, as without the cache)
MEMORY_ENTRIES = 64
MEMORY_UNKNOWNS = 400_000
DEFAULT_MAX_MB = 200.0


def cache_enabled() -> bool:
    """False when BIROD_CACHE is 'off' (or '0', 'no', 'false')."""
    return os.environ.get("BIROD_CACHE", "").strip().lower() not in ("off", "0", "no", "false")


def cache_dir() -> Path | None:
    """The disk store's directory (None: disabled): BIROD_CACHE if set to a path, else the user
    cache directory of birod_ocp (platformdirs when installed, else the XDG rule)."""
    if not cache_enabled():
        return None
    env = os.environ.get("BIROD_CACHE", "").strip()
    if env:
        return Path(env).expanduser()
    if platformdirs is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        return Path(base) / "birod_ocp"
    return Path(platformdirs.user_cache_dir("birod_ocp", appauthor=False))


def max_bytes() -> int:
    """BIROD_CACHE_MAX_MB (default 200) in bytes; a malformed value is the default (logged)."""
    text = os.environ.get("BIROD_CACHE_MAX_MB")
    try:
        mb = float(text) if text else DEFAULT_MAX_MB
    except ValueError:
        log.warning("BIROD_CACHE_MAX_MB=%r is not a number: using %g MB", text, DEFAULT_MAX_MB)
        mb = DEFAULT_MAX_MB
    return int(max(mb, 0.0) * 2**20)


def _update(h, value) -> None:
    """Feed `value` (numbers, strings, arrays, CasADi DM / Functions, nested tuples and dicts) to
    the hash h, with its type, so that e.g. 1 and '1' or (1, 2) and ((1,), 2) differ."""
    if isinstance(value, ca.Function):
        h.update(b"F" + value.serialize().encode())
    elif isinstance(value, (ca.DM, np.ndarray)):
        a = np.ascontiguousarray(np.asarray(value, float) if isinstance(value, ca.DM) else value)
        h.update(b"A" + str((a.dtype.str, a.shape)).encode() + a.tobytes())
    elif isinstance(value, dict):
        h.update(b"D%d" % len(value))
        for k in sorted(value, key=repr):
            _update(h, k)
            _update(h, value[k])
    elif isinstance(value, (list, tuple)):
        h.update(b"T%d" % len(value))
        for v in value:
            _update(h, v)
    elif isinstance(value, np.generic):  # a numpy scalar: as the Python number it holds
        _update(h, value.item())
    elif value is None or isinstance(value, (bool, int, float, str, bytes)):
        h.update(b"V" + f"{type(value).__name__}:{value!r}".encode())
    else:  # a repr need not show the whole content: no key rather than a false hit
        raise TypeError(f"structure_key: cannot hash a {type(value).__name__}")


def structure_key(*parts) -> str:
    """sha256 (hex) of the version stamp and `parts` (see _update for what a part may be)."""
    h = hashlib.sha256(STAMP.encode())
    _update(h, parts)
    return h.hexdigest()


def bvp_digest(bvp) -> str:
    """What a transcription of `bvp` is built from, as one hex digest: its equations as one SX
    Function (serialised: the graph, its constants and symbol names) and every other field
    (names, scales, bounds, local parameters, energy names...). Parameter values are not part of
    a BVP, so they are not part of the digest; the scales a model chose at them are."""
    sx_in = ("x", "z", "w", "p", "s", "xa", "xb")
    sx_out = ("f", "h", "r", "quad", "terminal", "c", "energy", "energy_terminal")
    outs = [getattr(bvp, n) if getattr(bvp, n) is not None else ca.SX(0, 0) for n in sx_out]
    fn = ca.Function("bvp", [getattr(bvp, n) for n in sx_in], outs)
    rest = {f.name: getattr(bvp, f.name) for f in dataclasses.fields(bvp)
            if f.name not in sx_in + sx_out and not f.name.startswith("_")}  # _: its own caches
    return structure_key("bvp", fn, rest, [o is None for o in (bvp.quad, bvp.terminal, bvp.c, bvp.energy)])


class StructureCache:
    """The process's structure cache: `memory(key, build)` for built objects, `functions(key,
    build)` for named CasADi Functions (memory, then disk, then `build()`). `stats` counts
    memory hits, disk hits, builds and rejected (corrupted) entries."""

    def __init__(self):
        self._memory: OrderedDict = OrderedDict()
        self._weights: dict = {}  # key -> weight (memory)
        self.stats = {"memory": 0, "disk": 0, "built": 0, "rejected": 0}

    def clear_memory(self) -> None:
        self._memory.clear()
        self._weights.clear()

    def memory(self, key: str, build: Callable, weight: int = 0):
        """The object of `key` built by build() once per process; `weight`: its size in NLP
        unknowns, for the memory bound (MEMORY_UNKNOWNS)."""
        hit, value = self._lookup(key, build)
        if hit:
            return value
        value = build()
        self.stats["built"] += 1
        self._keep(key, value, weight)
        return value

    def _lookup(self, key: str, build: Callable) -> tuple[bool, object]:
        """(True, value) when the answer needs no build of this store: the cache off (built now,
        not kept) or `key` in memory (the latest used); else (False, None)."""
        if not cache_enabled():
            self.stats["built"] += 1
            return True, build()
        if key in self._memory:
            self._memory.move_to_end(key)
            self.stats["memory"] += 1
            return True, self._memory[key]
        return False, None

    def _keep(self, key, value, weight: int = 0) -> None:
        """Keep value (the latest used), then drop the least recently used entries beyond the bounds."""
        if weight > MEMORY_UNKNOWNS:
            return
        self._memory[key] = value
        self._weights[key] = weight
        while len(self._memory) > MEMORY_ENTRIES or sum(self._weights.values()) > MEMORY_UNKNOWNS:
            old, _ = self._memory.popitem(last=False)
            del self._weights[old]

    def functions(self, key: str, build: Callable[[], dict]) -> dict:
        """{name: ca.Function} of `key`: from memory, else from the disk entry (checksum
        verified), else build() -- stored in both."""
        hit, value = self._lookup(key, build)
        if hit:
            return value
        directory = cache_dir()
        fns = self._load(directory / (key + SUFFIX)) if directory is not None else None
        if fns is None:
            fns = build()
            self.stats["built"] += 1
            if directory is not None:
                self._store(directory, key, fns)
        else:
            self.stats["disk"] += 1
        self._keep(key, fns)
        return fns

    # -- disk -------------------------------------------------------------------------------------
    def _load(self, path: Path) -> dict | None:
        """The Functions of the entry at `path`, None when it is missing or not valid (a bad entry
        is logged and left for the rebuild to replace)."""
        try:
            blob = path.read_bytes()
        except OSError:
            return None
        fns = decode(blob)
        if fns is None:
            self.stats["rejected"] += 1
            log.warning("structure cache: %s is corrupted or truncated: rebuilt", path)
            return None
        try:
            os.utime(path)  # its use, for the LRU bound
        except OSError:
            pass
        return fns

    def _store(self, directory: Path, key: str, fns: dict) -> None:
        """Write the entry atomically (a temporary file in the same directory, then os.replace),
        then trim the directory to its size bound. A store that fails is logged, never raised:
        the cache is an optimisation."""
        try:
            directory.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=SUFFIX, dir=directory)
            try:
                with os.fdopen(fd, "wb") as f:
                    f.write(encode(fns))
                os.replace(tmp, directory / (key + SUFFIX))
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
            trim(directory, max_bytes())
        except OSError as exc:
            log.warning("structure cache: could not write to %s (%s)", directory, exc)


def encode(fns: dict) -> bytes:
    """MAGIC, the payload's sha256 (hex) and a newline, the payload: the names, one line, then the
    Functions in one CasADi StringSerializer stream (Functions they share are written once)."""
    s = ca.StringSerializer()
    for fn in fns.values():
        s.pack(fn)
    payload = ("\t".join(fns) + "\n").encode() + s.encode().encode()
    return MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload


def decode(blob: bytes) -> dict | None:
    """The Functions of an entry, or None unless its header and checksum are right and every
    Function deserialises."""
    head = len(MAGIC) + 65
    if not blob.startswith(MAGIC) or len(blob) < head:
        return None
    digest, payload = blob[len(MAGIC): head - 1], blob[head:]
    if hashlib.sha256(payload).hexdigest().encode() != digest:
        return None
    names, _, text = payload.partition(b"\n")
    try:
        d = ca.StringDeserializer(text.decode())
        return {n: d.unpack() for n in names.decode().split("\t")}
    except (RuntimeError, UnicodeDecodeError):
        return None


def trim(directory: Path, limit: int) -> None:
    """Remove the least recently used entries of `directory` (by modification time) until their
    total size is at most `limit` bytes; only files of the cache's own name pattern."""
    entries = []
    for p in directory.glob("*" + SUFFIX):
        if p.name.startswith(".tmp-"):
            continue
        try:
            st = p.stat()
        except OSError:  # removed by another process meanwhile
            continue
        entries.append((st.st_mtime, st.st_size, p))
    total = sum(size for _, size, _ in entries)
    for _, size, p in sorted(entries, key=lambda e: e[0]):
        if total <= limit:
            break
        p.unlink(missing_ok=True)
        total -= size


STRUCTURES = StructureCache()  # the process's (Transcription, NewtonSystem and Solver use it)
