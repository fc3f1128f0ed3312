"""Output writers (issue 29): one module per format behind post/writers/base.Writer, listed in
post/writers/registry.py, picked there by solve, sweep and atlas. A contributor's new writer is
one module plus one PLUGINS entry: a toy .txt writer registered that way is written by
`birod solve`, `birod sweep` and an atlas, and listed in their manifests.

The toy writes repr() of float64 values, so its numbers compare with `==` against the npz,
sweep.csv and atlas rows (repr round-trips exactly)."""
import csv
import importlib
import json
import pkgutil
from pathlib import Path

import numpy as np
import pytest

from birod_ocp.cli import main
from birod_ocp.post import writers
from birod_ocp.post.writers import registry
from birod_ocp.post.writers.base import Writer
from toys import plug_in, written_module

ROOT = Path(__file__).resolve().parents[1]

TOY = '''
"""txt: a contributor's writer (tests/test_writers.py): one module, one PLUGINS line."""
from birod_ocp.post.safewrite import atomic_write
from birod_ocp.post.writers.base import Writer


def _text(path, lines):
    return atomic_write(path, lambda fh: fh.write(("\\n".join(lines) + "\\n").encode()))


class TxtWriter(Writer):
    name = "txt"
    suffixes = (".txt",)
    kinds = frozenset({"solution", "sweep", "atlas"})

    def write_solution(self, data, out):
        return [_text(out / f"{data.stem}.txt", [f"{k} {float(v[0])!r}" for k, v in data.data.items()])]

    def write_sweep(self, data, out):
        return [_text(out / "steps.txt", [f"{st.index} {st.branch} {float(st.parameter)!r}" for st in data.steps])]

    def write_table(self, data, out):
        return [_text(out / f"{data.stem}.txt", [f"{r['point']} {r['status']}" for r in data.rows])]


WRITER = TxtWriter()
'''


@pytest.fixture
def toy(tmp_path, monkeypatch):
    """The toy module on the path, added to PLUGINS as a contributor would add its line (the
    registry's REGISTRY is what importing the edited registry module computes from PLUGINS)."""
    yield plug_in(monkeypatch, registry, written_module(tmp_path, monkeypatch, "toy_txt_writer", TOY))
    importlib.invalidate_caches()


def _manifest_names(out: Path) -> set:
    files = json.loads((out / "manifest.json").read_text())["files"]
    return {Path(f if isinstance(f, str) else f.get("path", f.get("name"))).as_posix() for f in files}


def test_every_writer_module_is_registered_and_every_entry_is_a_module():
    found = {m.name for m in pkgutil.iter_modules(writers.__path__)} - {"base", "registry"}
    listed = {m.__name__.rsplit(".", 1)[1] for m in registry.PLUGINS}
    assert found == listed
    assert all(isinstance(m.WRITER, Writer) for m in registry.PLUGINS)
    assert registry.REGISTRY == registry.by_name(registry.PLUGINS)
    assert len(registry.REGISTRY) == len(registry.PLUGINS)  # names unique
    assert registry.names("solution") == ("npz", "csv", "vtk") and registry.names("atlas") == ("csv", "parquet")


def test_the_interface_refuses_a_writer_without_its_method():
    with pytest.raises(TypeError, match="write_sweep"):
        type("Half", (Writer,), {"name": "half", "suffixes": (".h",), "kinds": frozenset({"sweep"})})
    with pytest.raises(TypeError, match="subset"):
        type("Odd", (Writer,), {"name": "odd", "suffixes": (".o",), "kinds": frozenset({"movie"})})
    with pytest.raises(registry.UnknownWriter, match="available: npz, csv, vtk, parquet"):
        registry.spec("hdf5")


def test_a_registered_toy_writer_is_written_by_solve(toy, tmp_path, capsys):
    assert "txt" in registry.parse_formats("all")  # `all` is every registered solution writer
    out = tmp_path / "o"
    assert main(["solve", "--no-plots", "--out", str(out), "--format", "npz,txt"]) == 0
    assert "solution.txt" in capsys.readouterr().out
    npz = dict(np.load(out / "solution.npz"))
    lines = (out / "solution.txt").read_text().splitlines()
    assert [ln.split()[0] for ln in lines] == list(npz)
    for ln in lines:
        key, value = ln.split()
        assert float(value) == npz[key][0], key
    assert not (out / "solution.csv").exists()  # only the formats asked for
    assert "solution.txt" in _manifest_names(out)


def test_a_registered_toy_writer_is_written_by_a_sweep_and_an_atlas(toy, tmp_path):
    out = tmp_path / "sw"
    assert main(["sweep", str(ROOT / "configs" / "sweep-bimetal.yaml"), "--out", str(out), "--steps", "2",
                 "--to", "50", "--format", "txt"]) == 0
    with open(out / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    lines = [ln.split() for ln in (out / "steps.txt").read_text().splitlines()]
    assert [(int(i), float(p)) for i, _, p in lines] == [(int(r["step"]), float(r["parameter"])) for r in rows]
    assert "steps.txt" in _manifest_names(out)

    from birod_ocp.atlas import run_atlas

    at = tmp_path / "at"
    res = run_atlas(ROOT / "configs" / "atlas-open-biring.yaml", grid=["Ep=0.1:10:2:log"], out=at)
    assert (at / "atlas.txt").read_text().splitlines() == [f"{r['point']} {r['status']}" for r in res.rows]
    assert (at / "atlas.csv").is_file()
