"""Output directories checked before any work: not a file, creatable, writable.

`check_out_dir(path, flag)` raises `OutDirError` (the CLI prints it and exits 2) when `path`
cannot become a directory we can write into. It creates nothing that stays: for a directory that
does not exist yet, the nearest existing ancestor must be a directory in which a probe directory
can be made (and is removed at once); an existing directory gets a probe file. The probe is the
only honest test: `os.access` says yes to root on read-only mounts and on /proc.
"""
from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path

__all__ = ["OutDirError", "check_out_dir"]


class OutDirError(Exception):
    """An output directory that cannot be used; str() names the flag and the reason."""


def _probe(directory: Path, kind: str) -> None:
    """Make (and remove) a temporary directory or file in `directory`; OSError if impossible."""
    if kind == "dir":
        os.rmdir(tempfile.mkdtemp(prefix=".birod-probe-", dir=directory))
    else:
        fd, name = tempfile.mkstemp(prefix=".birod-probe-", dir=directory)
        os.close(fd)
        os.unlink(name)


def check_out_dir(path, flag: str = "--out") -> Path:
    """`path` as a Path if it is (or can be created as) a writable directory, else OutDirError."""
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise OutDirError(f"{flag} {path}: expected a directory, found an existing file")
        try:
            _probe(p, "file")
        except OSError as exc:
            raise OutDirError(f"{flag} {path}: directory is not writable ({exc.strerror})") from None
        return p
    anc = p.absolute()
    while not anc.exists():
        if anc.parent == anc:
            break
        anc = anc.parent
    if anc.exists() and not anc.is_dir():
        raise OutDirError(f"{flag} {path}: cannot create a directory inside {anc}, which is a file")
    try:
        _probe(anc, "dir")
    except OSError as exc:
        reason = exc.strerror or errno.errorcode.get(exc.errno, str(exc))
        raise OutDirError(f"{flag} {path}: cannot create the directory in {anc} ({reason})") from None
    return p
