"""The structure cache (birod_ocp/colloc/cache.py, issue 26 item 1): a second build of an NLP
structure takes its Functions from memory or disk and solves bit for bit as a cold build; bad
entries are rebuilt, concurrent writers never leave one, the version stamp and a baked-in
constant change the key, parameter values do not; BIROD_CACHE=off and --no-cache build cold."""
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from birod_ocp import Problem
from birod_ocp.colloc import cache
from birod_ocp.colloc.cache import STRUCTURES, SUFFIX, decode, trim
from birod_ocp.scene import load_scene_text
from birod_ocp.templates import template_text

PLANAR = template_text("planar", "bimetal")
ROOT = Path(__file__).resolve().parents[1]


def scene(*overrides):
    return load_scene_text(PLANAR, overrides=list(overrides))[0]


def entries(directory: Path) -> list:
    return sorted(directory.glob("*" + SUFFIX)) if directory.is_dir() else []


@pytest.fixture
def store(tmp_path, monkeypatch):
    """An empty disk store of this test, and an empty memory store."""
    d = tmp_path / "cache"
    monkeypatch.setenv("BIROD_CACHE", str(d))
    STRUCTURES.clear_memory()
    yield d
    STRUCTURES.clear_memory()


def cold_solution(monkeypatch, *overrides, method="auto"):
    """The solution vector of a build without any cache."""
    with monkeypatch.context() as m:
        m.setenv("BIROD_CACHE", "off")
        res = Problem(scene(f"solve.method={method}", *overrides)).solve()
    assert res.success, res.message
    return res.raw["x"]


@pytest.mark.parametrize("method", ["auto", "ipopt"])
def test_hit_equals_cold_build_bit_for_bit(store, monkeypatch, method):
    """A build from the disk entry (memory cleared) and one from memory solve to exactly the cold
    build's vector (the same Functions, so the same floating-point operations: no tolerance)."""
    cold = cold_solution(monkeypatch, method=method)
    first = Problem(scene(f"solve.method={method}"))  # builds, writes the entry
    assert len(entries(store)) == 1
    STRUCTURES.clear_memory()
    before = dict(STRUCTURES.stats)
    from_disk = Problem(scene(f"solve.method={method}"))
    assert STRUCTURES.stats["disk"] == before["disk"] + 1
    from_memory = Problem(scene(f"solve.method={method}"))
    assert from_memory.solver.tr.parts is from_disk.solver.tr.parts  # the in-process store
    assert from_disk.solver.tr.parts is not first.solver.tr.parts
    for prob in (first, from_disk, from_memory):
        res = prob.solve()
        assert res.success and res.method == ("newton" if method == "auto" else "ipopt")
        assert np.array_equal(res.raw["x"], cold)


@pytest.mark.parametrize("damage", ["corrupted", "truncated"])
def test_bad_entry_is_rebuilt_and_replaced(store, monkeypatch, damage):
    """A flipped byte (checksum mismatch) or a half-written entry is refused, rebuilt and replaced
    by a valid one; the solve equals the cold build's."""
    cold = cold_solution(monkeypatch)
    Problem(scene())
    (path,) = entries(store)
    good = path.read_bytes()
    if damage == "corrupted":
        blob = bytearray(good)
        blob[len(blob) // 2] ^= 0x01
        path.write_bytes(bytes(blob))
    else:
        path.write_bytes(good[: len(good) // 2])
    assert decode(path.read_bytes()) is None
    STRUCTURES.clear_memory()
    before = dict(STRUCTURES.stats)
    prob = Problem(scene())
    assert STRUCTURES.stats["rejected"] == before["rejected"] + 1
    assert STRUCTURES.stats["built"] > before["built"] and STRUCTURES.stats["disk"] == before["disk"]
    assert path.read_bytes() == good and decode(good) is not None  # replaced by the rebuilt entry
    assert np.array_equal(prob.solve().raw["x"], cold)


CHILD = r"""
import sys, time
from pathlib import Path
from birod_ocp import Problem
from birod_ocp.colloc.cache import STRUCTURES
from birod_ocp.scene import load_scene_text
from birod_ocp.templates import template_text
go, n = Path(sys.argv[1]), int(sys.argv[2])
sc = load_scene_text(template_text("planar", "bimetal"))[0]
while not go.exists():
    time.sleep(0.002)
for i in range(n):
    STRUCTURES.clear_memory()
    if i % 2:  # the entry removed: this process and the other one rebuild and write it again
        for p in Path(sys.argv[3]).glob("*.casadi"):
            p.unlink(missing_ok=True)
    prob = Problem(sc)
res = prob.solve()
print(res.success, STRUCTURES.stats["rejected"], STRUCTURES.stats["built"], STRUCTURES.stats["disk"])
"""


def test_two_processes_filling_the_cache_at_once(store, tmp_path):
    """Two processes build, remove and rewrite the same entry 30 times each, released at the same
    instant: each load sees a whole entry (the old or the new one: atomic replace), never a
    half-written one (rejected = 0), both solve, and the entry left is valid, with no temporary
    file left over."""
    go = tmp_path / "go"
    env = dict(os.environ, PYTHONPATH=str(ROOT), BIROD_CACHE=str(store))
    procs = [subprocess.Popen([sys.executable, "-c", CHILD, str(go), "30", str(store)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    time.sleep(0.5)
    go.touch()
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-2000:] for o in outs]
    stats = [o[0].split() for o in outs]
    assert all(s[0] == "True" and s[1] == "0" for s in stats), stats
    assert sum(int(s[3]) for s in stats) > 0  # the processes did read entries (not only build)
    (path,) = entries(store)
    assert decode(path.read_bytes()) is not None
    assert not list(store.glob(".tmp-*"))


def test_version_stamp_invalidates(store, monkeypatch):
    """The stamp names the package and CasADi versions, the format and the digest of the code that
    builds an entry; another stamp is another key (a new entry, a build), the old entry untouched."""
    import casadi

    from birod_ocp import __version__

    assert __version__ in cache.STAMP and casadi.__version__ in cache.STAMP and f"format {cache.FORMAT}" in cache.STAMP
    assert f"source {cache.source_digest()}" in cache.STAMP and cache.source_digest() != "unknown"
    key = Problem(scene()).solver.tr.key
    (old,) = entries(store)
    monkeypatch.setattr(cache, "STAMP", cache.STAMP + " (next)")
    STRUCTURES.clear_memory()
    before = dict(STRUCTURES.stats)
    prob = Problem(scene())
    assert prob.solver.tr.key != key
    assert STRUCTURES.stats["disk"] == before["disk"] and STRUCTURES.stats["built"] > before["built"]
    assert len(entries(store)) == 2 and old.exists()


def test_off_builds_without_reading_or_writing(tmp_path, monkeypatch):
    """BIROD_CACHE=off: no entry read or written (not in the user cache directory either), no
    Function shared between problems; on, the second problem shares the first's (the control)."""
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("BIROD_CACHE", "off")
    assert cache.cache_dir() is None
    before = dict(STRUCTURES.stats)
    a, b = Problem(scene()), Problem(scene())
    assert a.solver.tr.parts is not b.solver.tr.parts and a.solver.newton.parts is not b.solver.newton.parts
    assert STRUCTURES.stats["memory"] == before["memory"] and STRUCTURES.stats["disk"] == before["disk"]
    assert not any(p.is_file() for p in tmp_path.rglob("*"))
    monkeypatch.setenv("BIROD_CACHE", str(tmp_path / "on"))
    c, d = Problem(scene()), Problem(scene())
    assert c.solver.tr.parts is d.solver.tr.parts and len(entries(tmp_path / "on")) == 1


def test_no_cache_flag(tmp_path):
    """`birod solve --no-cache` writes no entry; the same command without it does (the control),
    and the flag leaves BIROD_CACHE as it was after the command (cli_common.cache_setting)."""
    d = tmp_path / "cache"
    env = dict(os.environ, PYTHONPATH=str(ROOT), BIROD_CACHE=str(d), MPLBACKEND="Agg")
    for flag, n in (["--no-cache"], 0), ([], 1):
        out = tmp_path / f"out{n}"
        p = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "solve", "--no-plots", "--out", str(out), *flag],
                           env=env, capture_output=True, text=True, cwd=tmp_path, timeout=600)
        assert p.returncode == 0, p.stderr
        assert len(entries(d)) == n


def test_no_cache_setting_restores_the_environment(monkeypatch):
    from argparse import Namespace

    from birod_ocp.cli_common import cache_setting

    monkeypatch.setenv("BIROD_CACHE", "/somewhere")
    with cache_setting(Namespace(no_cache=True)):
        assert os.environ["BIROD_CACHE"] == "off" and not cache.cache_enabled()
    assert os.environ["BIROD_CACHE"] == "/somewhere"


def test_parameter_values_share_the_entry_baked_constants_do_not(store):
    """The growth time t is an NLP parameter of the bimetal: two values, one structure (one key,
    one entry, the second build from memory). rods.minus.length is not a parameter: its value is a
    constant of the graph, so another length is another structure."""
    a, b = Problem(scene("growth.time=50")), Problem(scene("growth.time=60"))
    assert a.parameter_names == ("t",) and a.solver.tr.key == b.solver.tr.key
    assert a.solver.tr.parts is b.solver.tr.parts and len(entries(store)) == 1
    assert not np.array_equal(a.parameters(), b.parameters())
    c = Problem(scene("rods.minus.length=110"))
    assert c.solver.tr.key != a.solver.tr.key and c.solver.tr.parts is not a.solver.tr.parts
    assert len(entries(store)) == 2


def test_size_bound_removes_the_least_recently_used(tmp_path):
    """trim keeps the most recently used entries within the bound, and touches no other file."""
    d = tmp_path / "c"
    d.mkdir()
    for i, name in enumerate(["a", "b", "c"]):
        p = d / (name + SUFFIX)
        p.write_bytes(b"x" * 1000)
        os.utime(p, (1000 + i, 1000 + i))  # a oldest
    (d / "other.txt").write_bytes(b"y" * 5000)
    trim(d, 2500)
    assert sorted(p.name for p in d.iterdir()) == ["b" + SUFFIX, "c" + SUFFIX, "other.txt"]


def test_size_bound_applies_to_writes(store, monkeypatch):
    """With BIROD_CACHE_MAX_MB below two entries, writing the second removes the first."""
    Problem(scene())
    (first,) = entries(store)
    monkeypatch.setenv("BIROD_CACHE_MAX_MB", str(1.5 * first.stat().st_size / 2**20))
    os.utime(first, (time.time() - 10, time.time() - 10))
    Problem(scene("rods.minus.length=110"))
    (left,) = entries(store)
    assert left != first


def test_key_distinguishes_types_and_nesting():
    """structure_key hashes a value with its type and nesting; what it cannot hash exactly is refused
    (TypeError: the caller builds without the cache) rather than hashed by a repr that may hide content."""
    key = cache.structure_key
    keys = {key(1), key("1"), key(1.0), key(True), key((1, 2)), key(((1,), 2)), key([1, 2, 3]), key({1: 2})}
    assert len(keys) == 8
    assert key(np.float64(0.5)) == key(0.5) and key(np.arange(3.0)) != key(np.arange(3))
    with pytest.raises(TypeError):
        key(object())
