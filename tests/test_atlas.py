"""Parameter atlases (issue 16): engines give the same table, every point equals an independent
cold solve, resume recomputes nothing (also after kill -9), failures and time limits are rows,
bad input exits 2 naming the option and key.

Scene: configs/atlas-open-biring.yaml (planar open biring, Fig. 9B; Ep = E+/E- a named symbol
scaling both plus stiffnesses, a = attachment.distance), on small grids (each solve ~20 ms)."""
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.atlas import run_atlas
from birod_ocp.atlas.table import read_csv
from birod_ocp.atlas.worker import Delay
from tolerances import SOLVE_TOL

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "configs" / "atlas-open-biring.yaml"
GRID = ["Ep=0.01:100:4:log", "attachment.distance=0.05:0.15:3"]
Q = ["reference_curvature_uhat2.mean", "end_angle"]
UHAT2 = "reference_curvature_uhat2.mean"
# columns that legitimately depend on the engine (which process, how long)
ENGINE_COLUMNS = {"worker", "solve_s"}
# Two converged Newton solutions of the same square system from different starts (warm/cold)
# differ by about cond(J) x residual ~ 1e2 x 1e-14; 1e-10 (= SOLVE_TOL) leaves margin.
SAME_POINT_RTOL = SOLVE_TOL


@pytest.fixture(scope="module")
def scene():
    return load_scenes(SCENE)[0]


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in ENGINE_COLUMNS} for r in rows]


def _same_tables(a, b, tol=1e-10):
    assert len(a) == len(b)
    for ra, rb in zip(_strip(a), _strip(b)):
        assert ra.keys() == rb.keys()
        for k in ra:
            if isinstance(ra[k], float) and isinstance(rb[k], float):
                assert ra[k] == pytest.approx(rb[k], rel=tol, abs=tol, nan_ok=True), k
            else:
                assert ra[k] == rb[k], k


@pytest.fixture(scope="module")
def serial(scene, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return run_atlas(scene, grid=GRID, quantities=Q, out=out)


def test_serial_table_shape_and_chains(serial):
    rows = serial.rows
    assert len(rows) == 12 and [r["point"] for r in rows] == list(range(12))
    assert all(r["success"] for r in rows)
    # chains run along the last grid key (a): the first point of each line cold, the others warm
    assert [r["start"] for r in rows] == ["cold", "warm", "warm"] * 4
    # both keys are NLP parameters: one NLP re-solved, plus one build at Ep = 100, where the stretch
    # scale k_ref = max(k-, Ep k+) is 100x the scene's (Ep = 1): beyond RESCALE = 10 (Problem._scaled_for)
    assert serial.stats["nlps_built"] == 2
    csv_rows = read_csv(serial.out_dir / "atlas.csv")
    assert [r[UHAT2] for r in csv_rows] == [r[UHAT2] for r in rows]  # repr floats: exact round trip


def test_points_equal_independent_cold_solves(scene, serial):
    """Spot checks: the scene with the point's values written in as plain numbers (no symbol, no
    NLP parameter), built and cold-solved on its own."""
    for row in (serial.rows[0], serial.rows[5], serial.rows[11]):
        Ep, a = row["Ep"], row["attachment.distance"]
        k, K = 7.853981633974483e-3 * Ep, 4.908738521234052e-6 * Ep
        sc = scene.with_overrides([f"rods.plus.stiffness.stretch={k!r}", f"rods.plus.stiffness.bend={K!r}",
                                   f"attachment.distance={a!r}", "parameters=null"])
        assert sc.parameters == {}
        res = Problem(sc).solve()
        assert res.success
        assert row[UHAT2] == pytest.approx(res.summary["reference_curvature_uhat2"]["mean"], rel=SAME_POINT_RTOL)
        assert row["end_angle"] == pytest.approx(res.summary["end_angle"], rel=SAME_POINT_RTOL, abs=SAME_POINT_RTOL)


def test_processes_and_dask_give_the_serial_table(scene, serial, tmp_path):
    pytest.importorskip("distributed")
    procs = run_atlas(scene, grid=GRID, quantities=Q, workers=2, out=tmp_path / "p")
    _same_tables(serial.rows, procs.rows)
    assert procs.stats["worker_blas_threads"] == ["1", "1"]  # BLAS pinned before numpy in the workers
    # one NLP per worker, and a rescaled one in the worker that meets Ep = 100 (see above)
    assert len({r["worker"] for r in procs.rows}) == 2 and 2 <= procs.stats["nlps_built"] <= 4
    dask = run_atlas(scene, grid=GRID, quantities=Q, dask="local", out=tmp_path / "d")
    _same_tables(serial.rows, dask.rows)
    # without a time limit both engines send a task per chain (4 lines along a; processes: runs of
    # at most ProcessEngine.batch_max points), the points warm-started in the worker -- the same rows as
    # a task per point (below: batch_max = 2 cuts each 3-point chain into 2 tasks, 8 in all)
    assert dask.stats["tasks"] == 4 and procs.stats["tasks"] == 4
    assert [r["start"] for r in dask.rows] == ["cold", "warm", "warm"] * 4
    assert [r["start"] for r in procs.rows] == ["cold", "warm", "warm"] * 4
    from birod_ocp.atlas.engines import ProcessEngine
    old, ProcessEngine.batch_max = ProcessEngine.batch_max, 2
    try:
        cut = run_atlas(scene, grid=GRID, quantities=Q, workers=2, out=tmp_path / "p2")
    finally:
        ProcessEngine.batch_max = old
    _same_tables(serial.rows, cut.rows)
    assert cut.stats["tasks"] == 8 and [r["start"] for r in cut.rows] == ["cold", "warm", "warm"] * 4


def test_forkserver_workers_give_the_serial_table(scene, serial, tmp_path):
    procs = run_atlas(scene, grid=GRID, quantities=Q, workers=2, start_method="forkserver", out=tmp_path)
    _same_tables(serial.rows, procs.rows)
    assert procs.stats["worker_blas_threads"] == ["1", "1"]


def test_parquet_table_and_provenance(serial):
    pq = pytest.importorskip("pyarrow.parquet")
    t = pq.read_table(serial.out_dir / "atlas.parquet")
    assert t.column(UHAT2).to_pylist() == [r[UHAT2] for r in serial.rows]
    meta = json.loads(t.schema.metadata[b"birod_atlas"])
    manifest = json.loads((serial.out_dir / "atlas.json").read_text())
    assert meta["scene_hash"] == manifest["digest"] and meta["casadi"]


def _count_solves(monkeypatch):
    calls = []
    orig = Problem.solve

    def counted(self, *a, **k):
        calls.append(1)
        return orig(self, *a, **k)
    monkeypatch.setattr(Problem, "solve", counted)
    return calls


class _Interrupt:
    """Hook: Ctrl-C before the n-th solve (in-process: the serial engine)."""
    def __init__(self, n):
        self.n, self.seen = n, 0

    def __call__(self, values):
        self.seen += 1
        if self.seen == self.n:
            raise KeyboardInterrupt


def test_resume_recomputes_nothing_and_an_interrupted_run_resumes_to_the_same_table(scene, serial, tmp_path,
                                                                                     monkeypatch):
    calls = _count_solves(monkeypatch)
    again = run_atlas(scene, grid=GRID, quantities=Q, out=serial.out_dir, resume=True)
    assert calls == [] and again.stats["skipped"] == 12 and again.stats["computed"] == 0
    _same_tables(serial.rows, again.rows, tol=0)
    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):  # stops in the middle of the second chain
        run_atlas(scene, grid=GRID, quantities=Q, out=out, hook=_Interrupt(5))
    assert len((out / "points.jsonl").read_text().splitlines()) == 4
    calls.clear()
    resumed = run_atlas(scene, grid=GRID, quantities=Q, out=out, resume=True)
    assert len(calls) == 8 and resumed.stats["skipped"] == 4
    _same_tables(serial.rows, resumed.rows, tol=0)  # the 5th point warm-started from the saved state
    assert [r["start"] for r in resumed.rows] == [r["start"] for r in serial.rows]


KILL_SCRIPT = """
import os, signal, sys
from birod_ocp import load_scenes
from birod_ocp.atlas import run_atlas
n = [0]
def hook(values):
    n[0] += 1
    if n[0] == 8:
        os.kill(os.getpid(), signal.SIGKILL)   # kill -9 in the middle of the third chain
run_atlas(load_scenes(sys.argv[1])[0], grid=sys.argv[3].split(), quantities=sys.argv[4].split(), out=sys.argv[2],
          hook=hook)
"""


def test_kill_minus_9_then_resume_gives_the_same_table(serial, tmp_path):
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    p = subprocess.run([sys.executable, "-c", KILL_SCRIPT, str(SCENE), str(out), " ".join(GRID), " ".join(Q)],
                       env=env, capture_output=True, text=True)
    assert p.returncode == -signal.SIGKILL, p.stderr
    assert len((out / "points.jsonl").read_text().splitlines()) == 7 and not (out / "atlas.csv").exists()
    r = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "atlas", str(SCENE), "--grid", *GRID,
                        "--quantities", ",".join(Q), "--out", str(out), "--resume"], env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "5 computed, 7 from" in r.stdout
    rows = read_csv(out / "atlas.csv")
    assert len(rows) == 12
    _same_tables(read_csv(serial.out_dir / "atlas.csv"), rows, tol=0)


def test_failed_points_are_rows_and_rebuild_keys_are_grouped(scene, tmp_path):
    """solve.max_iter is not an NLP parameter: the points are grouped by it (one NLP per value);
    max_iter = 1 cannot converge from the model's guess under a small end force (the unloaded
    biring's guess, the reference state at the point's values, is exact), so its points fail --
    each recorded, the next one started cold -- and the atlas goes on."""
    scene = scene.with_overrides(["boundary.end={force: [0.0, 1.0e-7]}", "solve.homotopy={mode: off}"])
    res = run_atlas(scene, grid=["solve.max_iter=1:25:2", "Ep=0.5:2:3"], quantities=Q, out=tmp_path)
    rows = res.rows
    assert res.stats["nlps_built"] == 2 and len(rows) == 6
    assert [r["success"] for r in rows] == [False] * 3 + [True] * 3
    assert {r["status"] for r in rows[:3]} == {"max_iter"} and all(r["start"] == "cold" for r in rows[:3])
    assert [r["start"] for r in rows[3:]] == ["cold", "warm", "warm"]
    # a failed point's iterate is not an equilibrium: no summary values, its message says why
    assert all(r[UHAT2] is None and "max_iter" in r["message"] for r in rows[:3])
    assert all(math.isfinite(r[UHAT2]) for r in rows[3:])


@pytest.mark.parametrize("workers", [0, 2])
def test_a_hung_point_is_stopped_by_the_time_limit(scene, tmp_path, workers):
    """The middle point sleeps 60 s. Serial: the worker's alarm interrupts it; processes: the
    sleep ignores the alarm (like a solver stuck in C), so its worker is killed and replaced."""
    a_mid = 0.1
    hook = Delay("attachment.distance", a_mid, 60.0, uninterruptible=workers > 0)
    t0 = time.perf_counter()
    res = run_atlas(scene, grid=["Ep=1.5:1.5:1", "attachment.distance=0.05:0.15:3"], quantities=Q,
                    out=tmp_path, workers=workers, time_limit=1.0, hook=hook)
    wall = time.perf_counter() - t0
    assert wall < 30  # nowhere near the 60 s the hung point would take
    rows = res.rows
    hung = [r for r in rows if abs(r["attachment.distance"] - a_mid) < 1e-12]
    assert len(hung) == 1 and all(r["status"] == "time_limit" and not r["success"] for r in hung)
    how = "worker process was killed and replaced" if workers else "by the worker's alarm"
    assert how in hung[0]["message"]
    others = [r for r in rows if r not in hung]
    assert len(others) == 2 and all(r["success"] for r in others)
    # the point after a stopped one starts cold
    assert all(r["start"] == "cold" for r in others if r["attachment.distance"] == 0.15)
    assert res.stats["time_limit"] == 1


def _cli(*args, cwd=None):
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-m", "birod_ocp.cli", "atlas", *map(str, args)], env=env,
                          capture_output=True, text=True, cwd=cwd)


def test_a_note_every_worker_makes_is_shown_once_per_run(tmp_path, monkeypatch):
    """Each worker process writes its structures to the disk cache; where that cannot be written
    (here BIROD_CACHE is a file) each logs "structure cache: could not write to ..." once. On 2
    workers the run shows it once (the workers' warnings go through the parent's logging and the
    run's Reporter: each distinct warning once)."""
    blocked = tmp_path / "cache-is-a-file"
    blocked.write_text("")
    monkeypatch.setenv("BIROD_CACHE", str(blocked))
    r = _cli(SCENE, "--grid", "Ep=1:2:2", "--grid", "attachment.distance=0.05:0.15:2", "--workers", 2,
             "--out", tmp_path / "o")
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("structure cache: could not write to") == 1, r.stderr
    assert len(set(json.loads((tmp_path / "o" / "atlas.json").read_text())["stats"]["workers"])) == 2


def test_bad_input_exits_2_naming_the_option_and_key(tmp_path, capsys):
    from birod_ocp.cli import main

    out = tmp_path / "bad"
    cases = [
        (["--grid", "Ep=0.1:10"], "--grid[0]"),                            # no n
        (["--grid", "Ep=1:2:3", "attachment.distance=0.1:0.2:x"], "--grid[1]"),
        (["--grid", "rods.plus.foo=1:2:3"], "rods.plus.foo"),              # unknown key
        (["--grid", "attachment.distance=-0.1:0.1:3"], "attachment.distance"),  # outside the domain
        (["--grid", "boundary.end=1:2:2"], "boundary.end"),                # not a number
        (["--sample", "lhs:5", "Ep=2:1"], "--sample[1]"),
        (["--grid", "Ep=1:2:2", "--time-limit", "0"], "--time-limit"),
        (["--grid", "Ep=1:2:2", "--retry-failed"], "--retry-failed"),
        (["--grid", "Ep=1:2:2", "--workers", "two"], "--workers"),        # argparse
    ]
    for args, named in cases:
        try:
            code = main(["atlas", str(SCENE), *args, "--out", str(out)])
        except SystemExit as exc:
            code = exc.code
        err = capsys.readouterr().err
        assert code == 2 and named in err, (args, err)
    assert not out.exists()  # nothing computed, nothing written
    bad = tmp_path / "bad.yaml"
    bad.write_text(SCENE.read_text().replace("attachment.distance=0.05:0.15:20", "attachment.distance=0.05:0.15"))
    r = _cli(bad, "--out", out)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert f"{bad}:" in r.stderr and "atlas.grid[1]" in r.stderr, r.stderr  # file:line: key path


def test_yaml_block_and_a_rebuilt_rod_length(tmp_path):
    """The scene's atlas: block drives the CLI; a rod length (not an NLP parameter: it fixes s0 and
    the scales) is allowed and rebuilt once per value."""
    sc = tmp_path / "s.yaml"
    sc.write_text(SCENE.read_text().replace(
        "grid: [Ep=0.001:1000:20:log, attachment.distance=0.05:0.15:20]",
        "grid: [rods.minus.length=5.5:5.8:2, Ep=0.5:2:3]"))
    r = _cli(sc, "--out", tmp_path / "o")
    assert r.returncode == 0, r.stderr
    assert "2 NLPs built (one per worker and value of rods.minus.length)" in r.stdout
    rows = read_csv(tmp_path / "o" / "atlas.csv")
    assert [r["rods.minus.length"] for r in rows] == [5.5] * 3 + [5.8] * 3 and all(r["success"] for r in rows)


def test_lhs_sample_is_stratified_and_seeded(scene):
    from birod_ocp.atlas.plan import lhs

    ranges = (("Ep", 0.01, 100.0, True), ("attachment.distance", 0.05, 0.15, False))
    X = lhs(16, ranges, seed=3)
    assert np.array_equal(X, lhs(16, ranges, seed=3)) and not np.array_equal(X, lhs(16, ranges, seed=4))
    strata_a = np.floor((X[:, 1] - 0.05) / 0.1 * 16).astype(int)
    strata_E = np.floor(np.log(X[:, 0] / 0.01) / np.log(1e4) * 16).astype(int)
    assert sorted(strata_a) == list(range(16)) and sorted(strata_E) == list(range(16))  # one point per stratum
    res = run_atlas(scene, sample=["lhs:6", "Ep=0.5:2", "attachment.distance=0.08:0.12"], quantities=Q)
    assert len(res.rows) == 6 and all(r["success"] for r in res.rows)
    assert sum(r["start"] == "cold" for r in res.rows) == 2  # chains of ceil(sqrt(6)) = 3 points


def test_branches_all_gives_a_row_per_branch_either_side_of_the_hill_m_boundary():
    """configs/sweep-pitchfork-3d.yaml (homogeneous inextensible 3D birod, Gamma = 2/3, g = t):
    below the hill/M boundary g* = 2 + sqrt(3) (7.9)/E9 only the planar state; at g = 4 also the
    two helices theta = +-theta*, cos theta* = B/A, A = (1 - Gamma)(g^2 + 1/g), B = 1 + g (E9), and
    the k = 1, 2 oscillating branches (born at g = 3.7709, 3.8804 < 4 < 4.0437, docs/guide/sweeps.md)."""
    from tolerances import CLOSED_FORM_RTOL

    sc = load_scenes(ROOT / "configs" / "sweep-pitchfork-3d.yaml")[0]
    res = run_atlas(sc, grid=["growth.time=3.5:4:2"], branches="all", quantities=["elastic_energy"])
    below = [r for r in res.rows if r["growth.time"] == 3.5]
    above = [r for r in res.rows if r["growth.time"] == 4.0]
    assert [r["branch"] for r in below] == ["planar"]
    assert sorted(r["branch"] for r in above) == ["1-oscillating", "2-oscillating", "helix", "helix", "planar"]
    assert all(r["success"] for r in res.rows) and res.stats["nlps_built"] == 2  # rebuilt per point
    g, gamma = 4.0, 2.0 / 3.0
    theta_star = math.acos((1 + g) / ((1 - gamma) * (g * g + 1 / g)))
    helices = sorted(r["theta_max"] for r in above if r["branch"] == "helix")
    assert helices == pytest.approx([-theta_star, theta_star], rel=CLOSED_FORM_RTOL)


def test_example_open_biring_atlas_flat_birings(tmp_path):
    """examples/atlas_open_biring.py: every point's sign of uhat2 and the flat birings located on
    the atlas' NLP against the closed-form quadratic (docstring there)."""
    from examples_loader import load_example

    ex = load_example("atlas_open_biring")
    path, res, found, exact = ex.main(tmp_path, n_E=12, n_a=3)
    # Ep = E+/E- over 0.001..1000: where the stretch scale k_ref = max(k-, Ep k+) leaves the 10x band
    # of the scene's (Ep = 1), the point is solved on a build at its values rounded to powers of
    # ten (Problem._scaled_for): here three such builds besides the scene's NLP
    assert path.stat().st_size > 0 and res.stats["nlps_built"] == 4 and res.success
    # uhat2 is a constant of the uniform reference state, exact on any mesh up to the solver
    # tolerance; regula falsi stops at 1e-13 in log Ep: 1e-8 leaves two orders of margin
    for f, x in zip(found, exact):
        assert f == pytest.approx(x, rel=1e-8)
    for r in res.rows:  # negative exactly between the two flat birings (Fig. 9B), at every point
        lo, hi = ex.flat_closed_form(r["attachment.distance"])
        assert (r[UHAT2] < 0) == (lo < r["Ep"] < hi)


def test_stability_index_only_when_asked(scene, serial):
    """Default: no stability column (the points are solved with solve.stability off: it about
    doubled a point's cost); stability: true adds the index and lowest eigenvalue per row, the
    same equilibria (a clamped open biring: stable, index 0)."""
    assert not any(k.startswith("stability.") for k in serial.columns)
    withst = run_atlas(scene, grid=GRID, quantities=Q + ["stability.index", "stability.lowest_eigenvalue"],
                       stability=True)
    assert all(r["stability.index"] == 0 and r["stability.lowest_eigenvalue"] > 0 for r in withst.rows)
    assert [r[UHAT2] for r in withst.rows] == pytest.approx([r[UHAT2] for r in serial.rows], rel=SAME_POINT_RTOL)
