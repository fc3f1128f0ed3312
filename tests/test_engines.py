"""Atlas engines (issue 29): one interface (atlas/engines/base.Engine), one module per engine,
listed in atlas/engines/registry.py and chosen there by name. A contributor's engine is one
module plus one PLUGINS entry: a toy engine registered that way -- serial, but solving the
points in flight in reverse order of submission -- gives the serial engine's table.

Scene and grid as tests/test_atlas.py (planar open biring, 12 points in 3 chains). Same rows:
both engines solve each chain by the same sequence of solves from the same starts, and the
build of a point depends on the point alone, so the numbers agree exactly; compared to 1e-10
(= SOLVE_TOL) as test_atlas compares engines, beyond the columns that name the worker and its time."""
import pkgutil
from pathlib import Path

import pytest

from birod_ocp import load_scenes
from birod_ocp.atlas import engines, run_atlas
from birod_ocp.atlas.engines import registry
from birod_ocp.atlas.engines.base import Engine
from tolerances import SOLVE_TOL
from toys import plug_in, written_module

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "configs" / "atlas-open-biring.yaml"
GRID = ["Ep=0.01:100:4:log", "attachment.distance=0.05:0.15:3"]
ENGINE_COLUMNS = {"worker", "solve_s"}

TOY = '''
"""reverse: a contributor's engine (tests/test_engines.py): one module, one PLUGINS line."""
from birod_ocp.atlas.engines.serial import SerialEngine
from birod_ocp.atlas.worker import run_task


class ReverseEngine(SerialEngine):
    """In this process, up to three points in flight, solved last-submitted first."""
    name = "reverse"
    slots = 3
    solved = []  # the order the points were solved in (the test reads it)

    def wait(self, timeout=None):
        out = [run_task(self.job, t) for t in reversed(self.queue)]
        ReverseEngine.solved += [t.index for t in reversed(self.queue)]
        self.queue = []
        return out


ENGINE = ReverseEngine
'''


@pytest.fixture
def toy(tmp_path, monkeypatch):
    return plug_in(monkeypatch, registry, written_module(tmp_path, monkeypatch, "toy_reverse_engine", TOY))


def test_every_engine_module_is_registered_and_every_entry_is_a_module():
    found = {m.name for m in pkgutil.iter_modules(engines.__path__)} - {"base", "registry"}
    assert found == {m.__name__.rsplit(".", 1)[1] for m in registry.PLUGINS}
    assert all(issubclass(m.ENGINE, Engine) for m in registry.PLUGINS)
    assert registry.names() == ("serial", "processes", "dask")
    with pytest.raises(registry.UnknownEngine, match="available: serial, processes, dask"):
        registry.spec("mpi")


def test_the_spec_keys_name_the_engine():
    """The atlas block's keys (its declared defaults: workers, dask absent) choose the engine."""
    from birod_ocp.atlas.api import resolve

    def spec(**keys):
        return resolve(load_scenes(SCENE)[0], {"grid": GRID, **keys})[0]

    assert registry.name_for(spec()) == "serial"
    assert registry.name_for(spec(workers=2)) == "processes"
    assert registry.name_for(spec(dask="local")) == "dask"


def test_a_registered_toy_engine_gives_the_serial_table(toy, tmp_path):
    serial = run_atlas(SCENE, grid=GRID, out=tmp_path / "serial")
    rev = run_atlas(SCENE, grid=GRID, out=tmp_path / "reverse", engine="reverse")
    assert rev.stats["engine"] == "reverse" and serial.stats["engine"] == "serial"
    solved = toy.ReverseEngine.solved
    assert sorted(solved) == list(range(12)) and solved != sorted(solved)  # really another order
    assert len(rev.rows) == len(serial.rows) == 12 and all(r["success"] for r in serial.rows)
    for a, b in zip(serial.rows, rev.rows):
        a = {k: v for k, v in a.items() if k not in ENGINE_COLUMNS}
        b = {k: v for k, v in b.items() if k not in ENGINE_COLUMNS}
        assert a.keys() == b.keys()
        for k in a:
            if isinstance(a[k], float):
                assert b[k] == pytest.approx(a[k], rel=SOLVE_TOL, abs=SOLVE_TOL, nan_ok=True), k
            else:
                assert b[k] == a[k], k


def test_an_unknown_engine_name_is_refused_before_anything_runs(tmp_path):
    with pytest.raises(registry.UnknownEngine, match="'mpi'"):
        run_atlas(SCENE, grid=GRID, out=tmp_path / "o", engine="mpi")
    assert not (tmp_path / "o").exists()
