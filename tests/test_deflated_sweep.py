"""Deflated continuation across sweeps (issue 22 item 4, birod_ocp/sweep/deflated.py) against
answers known independently of it.

* The column of tests/test_deflation.py (K = 0.13, L = 1, theta(0) = theta(L) = 0 under a dead
  end load P: the pinned-pinned thresholds P_n = (n pi)^2 K / L^2) swept through c = P / P_1 from
  0.6 to 4.6 on the grid 0.6, 1.1, ..., 4.6: 1 equilibrium below c = 1, 1 + 2 = 3 for 1 < c < 4,
  1 + 4 = 5 above 4 (each branch point gives the pair +-theta_n), the straight state's index n
  (the number of thresholds below c) and the k-th mode's k - 1 with the elliptic-integral
  amplitude, as test_deflation.py derives them.
* The snap-through arch (configs/sweep-snap-arch.yaml) between its folds t = 0.577 and 1.686
  (located by the pseudo-arclength sweep, tests/test_sweep.py): the three states on the
  arclength path at t = 1 (one connected path, no deflation) are among the branches the
  deflated sweep carries there, with their energies and indices; below the lower fold one state.
  Its fold pair is disconnected from the start (no index of branch 0 shows it): the per-step
  probes (birod_ocp/sweep/probes.py) find it, with no full search before it.
* a probe's budgeted deflated Newton (DeflatedNewton.solve with stall = PATIENCE) on g(x) = x^2 - 1
  (roots +-1) and g(x) = x^2 + 1 (none).
"""
import csv
import json

import numpy as np
import pytest
import scipy.sparse as sps
from scipy.sparse.linalg import spsolve

from birod_ocp import load_scene_text, load_scenes
from birod_ocp.cli import main
from birod_ocp.colloc.transcription import CollocationNLP
from birod_ocp.strategy.deflation import DEFLATED_TOL, Deflation, DeflatedNewton
from birod_ocp.sweep import run_sweep, sweep
from birod_ocp.continuation.path import parameter_derivative
from birod_ocp.sweep.probes import PATIENCE, probe_count
from columns import COLUMN, K_INEXT
from test_deflation import AMPLITUDE_ABS, amplitude

P1 = np.pi ** 2 * K_INEXT  # the first threshold, L = 1
OVER = "boundary.end.force[0]"  # -P: an NLP parameter of the one build (nothing rebuilt)
C_GRID = dict(start=-0.6 * P1, stop=-4.6 * P1, steps=8)  # c = 0.6, 1.1, ..., 4.6: no grid point at c = 1, 4
# the folds of the snap arch (configs/sweep-snap-arch.yaml's header, from its arclength sweep)
LOWER_FOLD, UPPER_FOLD = 0.577, 1.686
ENERGY_RTOL = 1e-8  # one equilibrium solved twice to the scenes' tolerance 1e-10 (x cond ~1e2)


def column_sweep(**kw):
    return run_sweep(load_scene_text(COLUMN)[0], over=OVER, deflation=True, **{**C_GRID, **kw})


def driven(s):
    """The sweep driver `s` run to its end (its searches are the driver's, not the result's)."""
    for _ in s:
        pass
    return s


@pytest.fixture(scope="module")
def column_run():
    return driven(sweep(load_scene_text(COLUMN)[0], over=OVER, deflation=True, **C_GRID))


@pytest.fixture(scope="module")
def column(column_run):
    return column_run.result


def by_parameter(steps):
    out = {}
    for s in steps:
        out.setdefault(round(-s.parameter / P1, 9), []).append(s)
    return out


def test_the_column_has_1_then_3_then_5_branches_born_at_the_analytic_thresholds(column):
    assert column.success, column.message
    at = by_parameter(column.steps)
    counts = {c: len(v) for c, v in at.items()}
    assert len(counts) == 9 and counts == {c: 1 if c < 1 else 3 if c < 4 else 5 for c in counts}, counts
    born = [e for e in column.events if e["type"] == "branch_born" and e["parameter"] != C_GRID["start"]]
    # two births at the first grid point past each threshold (n pi)^2 K / L^2, at a branch point of
    # the straight branch 0, whose index rises there
    births = sorted(round(-e["parameter"] / P1, 9) for e in born)
    assert births == [1.1, 1.1, 4.1, 4.1], births
    assert all(e["how"] == "branch point of branch 0" for e in born)
    rises = [(round(-e["parameter"] / P1, 9), e["from"], e["to"]) for e in column.events
             if e["type"] == "index_change" and e["branch"] == 0]
    assert rises == [(1.1, 0, 1), (4.1, 1, 2)]
    assert not [e for e in column.events if e["type"] in ("branch_ended", "branch_merged")]
    # the sweep's one NLP, the load path's homotopy NLP and the halving estimate's NLP (the scene's
    # solve.estimate), both at the first point only: nothing is rebuilt per parameter
    assert column.nlps_built <= 3


def test_each_buckled_branch_has_its_mode_index_and_elliptic_amplitude(column):
    prob = column.steps[0].problem
    for c, steps in by_parameter(column.steps).items():
        n = int(c > 1) + int(c > 4)
        modes = {}
        for s in steps:
            th = prob.samples(s.result, 4001)["theta"]
            if np.abs(th).max() < 1e-8:  # the straight state: index n
                assert s.branch == 0 and s.summary["stability"]["index"] == n
                continue
            k = np.count_nonzero(np.diff(np.sign(th[1:-1])) != 0) + 1  # interior sign changes: k - 1
            assert s.summary["stability"]["index"] == k - 1, (c, k)
            assert abs(np.abs(th).max() - amplitude(c, 2 * k)) < AMPLITUDE_ABS, (c, k)
            modes.setdefault(k, []).append(s)
        assert sorted(modes) == list(range(1, n + 1)) and all(len(v) == 2 for v in modes.values())
        for pair in modes.values():  # +-theta_k: mirror images of one energy
            assert pair[0].summary["total_energy"] == pytest.approx(pair[1].summary["total_energy"], rel=ENERGY_RTOL)
    # each branch keeps its id: the same mode at every load (the pair born at c = 1.1 is k = 1)
    ids = {s.branch for s in column.steps if -s.parameter / P1 > 1 and s.branch != 0}
    assert ids == {1, 2, 3, 4}


def test_branches_that_land_on_one_point_are_merged_and_reported():
    """Two branches continued from the same equilibrium (one of them nudged by 1e-9) are one: the
    later is ended as merged into the earlier, and only one row is written at that load."""
    s = sweep(load_scene_text(COLUMN)[0], over=OVER, deflation=True, start=-0.6 * P1, stop=-0.8 * P1, steps=1)
    s.tracks = s._first()
    twin = s._first()[0]
    twin.id, twin.raw = 1, {**twin.raw, "x": twin.raw["x"] + 1e-9}
    s.tracks.append(twin)
    live, _ = s._step_at(s.grid[1], 1)
    merged = [e for e in s.events if e["type"] == "branch_merged"]
    assert [t.id for t in live] == [0] and len(merged) == 1 and merged[0]["branch"] == 1 and merged[0]["into"] == 0
    assert merged[0]["reason"].startswith("merged into branch 0") and "bisected" not in merged[0]["reason"]


@pytest.fixture(scope="module")
def arch_run():
    sc = load_scenes("configs/sweep-snap-arch.yaml")[0]
    return sc, driven(sweep(sc, start=0.0, stop=1.8, steps=9, deflation=True))  # t = 0, 0.2, ..., 1.8


@pytest.fixture(scope="module")
def arch(arch_run):
    return arch_run[0], arch_run[1].result


def test_the_snap_arch_between_its_folds_carries_the_three_states_of_its_s_curve(arch):
    sc, res = arch
    assert res.success, res.message
    path = run_sweep(sc, stop=2.5, method="arclength", switch_branches=False, milestones=[1.0])
    on_path = [s for s in path.steps if abs(s.parameter - 1.0) < 1e-12]
    assert len(on_path) == 3  # the independent route: one connected S-curve crosses t = 1 three times
    at_one = [s for s in res.steps if abs(s.parameter - 1.0) < 1e-12]
    for s in on_path:
        e, idx = s.summary["total_energy"], s.summary["stability"]["index"]
        match = [b for b in at_one if abs(b.summary["total_energy"] - e) <= ENERGY_RTOL * abs(e)]
        assert len(match) == 1 and match[0].summary["stability"]["index"] == idx, (e, idx)
    below = [s for s in res.steps if s.parameter < LOWER_FOLD]
    assert {s.branch for s in below} == {0}  # one equilibrium below the lower fold
    for t in (1.0, 1.2, 1.4, 1.6):  # between the folds, from the first full search that reached them (t = 1)
        idx = sorted(s.summary["stability"]["index"] for s in res.steps if abs(s.parameter - t) < 1e-12)
        assert len(idx) >= 3 and idx[:3] == [0, 0, 1], (t, idx)  # the S-curve: stable, unstable, stable


def test_the_snap_arch_branches_are_born_past_the_lower_fold_and_end_at_the_upper(arch):
    _, res = arch
    born = [e for e in res.events if e["type"] == "branch_born" and e["parameter"] > 0]
    assert born and min(e["parameter"] for e in born) > LOWER_FOLD
    assert any(e["how"].startswith("fold with branch") for e in born)  # the halves of the lower fold
    end0 = [e for e in res.events if e["type"] == "branch_ended" and e["branch"] == 0]
    assert len(end0) == 1 and end0[0]["parameter"] < UPPER_FOLD < end0[0]["tried"] and end0[0]["reason"]
    assert max(s.parameter for s in res.steps if s.branch == 0) < UPPER_FOLD


def test_resume_gives_the_same_table_as_an_uninterrupted_run(tmp_path):
    kw = dict(start=-0.6 * P1, stop=-2.6 * P1, steps=4)
    full_dir, part_dir = tmp_path / "full", tmp_path / "part"
    full = column_sweep(checkpoint=full_dir, **kw)

    class Interrupted(Exception):
        pass

    def interrupt(step):
        if step.index == 5:  # the first point after the births at c = 1.1
            raise Interrupted

    with pytest.raises(Interrupted):
        column_sweep(checkpoint=part_dir, callback=interrupt, **kw)
    resumed = column_sweep(checkpoint=part_dir, resume=True, **kw)
    restored = [s.index for s in resumed.steps if s.restored]
    assert resumed.success and restored == list(range(len(restored))) and 4 <= len(restored) < len(full.steps)
    assert (part_dir / "sweep.csv").read_text() == (full_dir / "sweep.csv").read_text()
    with np.load(full_dir / "steps.npz") as a, np.load(part_dir / "steps.npz") as b:
        assert sorted(a.files) == sorted(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)
    rep = [json.loads((d / "sweep.json").read_text()) for d in (full_dir, part_dir)]
    assert rep[0]["branches"] == rep[1]["branches"] and rep[0]["events"] == rep[1]["events"]
    again = column_sweep(checkpoint=part_dir, resume=True, **kw)
    assert "nothing recomputed" in again.message and [s.row() for s in again.steps] == [s.row() for s in full.steps]


def test_cli_deflation_writes_every_branch_to_the_table_and_figure(tmp_path, capsys):
    scene = tmp_path / "column.yaml"
    scene.write_text(COLUMN.replace("outputs: {plots: false}", "outputs: {plots: true}"))
    out = tmp_path / "o"
    assert main(["sweep", str(scene), "--over", OVER, "--from", str(-0.6 * P1), "--to", str(-1.6 * P1),
                 "--steps", "2", "--deflation", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [r["branch"] for r in rows] == ["0", "0", "1", "2", "0", "1", "2"]
    assert {"stability.index", "total_energy", "parameter"} <= set(rows[0])
    assert [float(r["stability.index"]) for r in rows[-3:]] == [1, 0, 0]
    assert (out / "bifurcation.png").stat().st_size > 0
    report = json.loads((out / "sweep.json").read_text())
    assert [b["branch"] for b in report["branches"]] == [0, 1, 2] and report["searches"][0]["starts"] >= 1


def test_deflation_over_a_rebuilt_scene_value_is_refused(tmp_path, capsys):
    scene = tmp_path / "column.yaml"
    scene.write_text(COLUMN)
    out = tmp_path / "o"
    assert main(["sweep", str(scene), "--over", "rods.plus.length", "--from", "1.0", "--to", "1.1",
                 "--deflation", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "deflation" in err and "NLP parameter" in err and "Traceback" not in err and not out.exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text(COLUMN + f"sweep: {{over: '{OVER}', to: -2.0, deflation: 0}}\n")
    assert main(["sweep", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "sweep.deflation" in err and "true, false or the number N >= 1" in err and not out.exists()
    assert main(["sweep", str(scene), "--over", OVER, "--to", "-2.0", "--deflation", "nope", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--deflation" in err and "Traceback" not in err and not out.exists()


def test_a_sparse_full_search_still_finds_the_births_at_branch_points():
    """deflation: N runs the full search (fold and disconnected births) every N-th step only; a
    branch point shows in the continued branch's index and its births are searched at once."""
    s = sweep(load_scene_text(COLUMN)[0], over=OVER, deflation=5, start=-0.6 * P1, stop=-1.6 * P1, steps=2)
    steps = list(s)
    assert s.result.success and [len(v) for v in by_parameter(steps).values()] == [1, 3, 3]
    assert [x["full"] for x in s.searches] == [True, False, False]
    born = [e for e in s.events if e["type"] == "branch_born" and e["parameter"] != s.grid[0]]
    assert len(born) == 2 and all(e["how"] == "branch point of branch 0" for e in born)


def test_the_snap_arch_fold_pair_is_found_by_the_per_step_probes_without_a_full_search(arch_run):
    """The pair born at the lower fold (t = 0.577) is not connected to branch 0 and shows in no
    index of it: before it is found, every step ran max(1, B // 3) = 1 probe and no full search
    (the cost of a routine step); the step that finds it by a probe runs the full search, which
    finds the other half of the pair."""
    res = arch_run[1]
    born = [e for e in res.events if e["type"] == "branch_born" and e["parameter"] > 0]
    first = min(e["parameter"] for e in born)
    assert LOWER_FOLD < first <= 1.0 + 1e-12  # between the folds, by the first step the old full search found it
    at_first = [e for e in born if e["parameter"] == first]
    assert any(e["start"].split(": ", 1)[1].startswith("probe:") for e in at_first), at_first
    before = [x for x in res.searches[1:] if x["parameter"] < first]
    assert before and all(not x["full"] and x["probes"] == x["starts"] == 1 for x in before), before
    here = next(x for x in res.searches if x["parameter"] == first)
    assert here["full"] and "a branch found" in here["full_search"]


def test_a_routine_column_step_runs_its_probes_and_no_full_search(column_run):
    """Where nothing changes (no birth, end or index change), a step of `deflation: true` spends
    max(1, B // 3) probes and a start from each point where a continuation jumped; the steps where
    the diagram changes (c = 1.1, 4.1) run the full search."""
    at = by_parameter(column_run.steps)
    for x in column_run.searches[1:]:
        c = round(-x["parameter"] / P1, 9)
        if c in (1.1, 4.1):
            assert x["full"] and "index" in x["full_search"], x
        else:
            assert not x["full"] and x["probes"] == probe_count(len(at[c])), x
            assert x["starts"] == x["probes"] + x["jumps"], x  # and the points where continuations jumped


# one tangent by two routes: G_V the same nonzeros; g_lam by forward mode of the graph against a
# central difference of the residual (h = 1e-6 |P|: truncation ~h^2 |g'''|, rounding ~eps |g| / h,
# both <= 1e-9 of |g_lam| here); the solves' relative difference is cond(G_V) ~1e3 times that
TANGENT_RTOL = 1e-6


def test_the_first_step_tangent_is_the_jacobians_tangent_without_building_them(monkeypatch):
    """A branch's first step (no previous point for the secant) predicts by the tangent
    -G_V^-1 g_lam: the same as from equality_jacobian's dg/dV and dg/dP (DMs), and g_lam
    (parameter_derivative) is what a central difference of the residual gives; the step builds no
    dg/dV Function of its own (the DM route cost 0.25-0.4 B on that step: benchmarks/deflated_sweep.md)."""
    s = sweep(load_scene_text(COLUMN)[0], over=OVER, deflation=True, start=-1.6 * P1, stop=-1.8 * P1, steps=1)
    s.tracks = s._first()
    lam0, lam1 = s.grid
    newton, index = s.problem.solver.newton, s.path.index
    for t in s.tracks:
        x, P = np.asarray(t.raw["x"], float), s.path.p_vector(lam0)
        h = 1e-6 * abs(P[index])
        Pa, Pb = P.copy(), P.copy()
        Pa[index] += h
        Pb[index] -= h
        fd = (newton.residual(x, Pa) - newton.residual(x, Pb)) / (2 * h)
        g_lam = np.asarray(parameter_derivative(s.problem.solver.tr, index)(x, P), float).ravel()
        assert np.abs(g_lam - fd).max() <= TANGENT_RTOL * np.abs(fd).max()
        GV, GP = s.problem.solver.tr.equality_jacobian()(x, P)  # the DM route, independent of Newton's
        ref = x - (lam1 - lam0) * spsolve(sps.csc_matrix(GV.sparse()), np.array(GP.full())[:, index])
        pred, predicted = s._predict(t, lam1)
        assert predicted and np.abs(pred - ref).max() <= TANGENT_RTOL * np.abs(ref - x).max()

    def refused(self):
        raise AssertionError("a deflated step built equality_jacobian's dg/dV")
    monkeypatch.setattr(CollocationNLP, "equality_jacobian", property(refused))
    s2 = sweep(load_scene_text(COLUMN)[0], over=OVER, deflation=True, start=-1.6 * P1, stop=-1.8 * P1, steps=1)
    s2.tracks = s2._first()
    live, _ = s2._step_at(s2.grid[1], 1)
    assert len(live) == 3 and all(t.lam == s2.grid[1] for t in live)


class _Quadratic:
    """strategy/deflation.DeflatedNewton's iteration (solve) on the scalar g(x) = x^2 + c: the
    pieces it uses (residual, system.jacobian, P, tr's bounds)."""

    solve = DeflatedNewton.solve

    def __init__(self, c):
        self.c, self.P = c, None
        self.tr = type("Bounds", (), {"lbx": np.array([-10.0]), "ubx": np.array([10.0])})
        self.system = self

    def residual(self, x):
        return np.asarray(x, float) ** 2 + self.c

    def jacobian(self, x, p):
        return sps.csc_matrix(2.0 * np.asarray(x, float).reshape(1, 1)), self.residual(x)


def test_a_probes_budget_finds_the_other_root_and_gives_up_without_progress():
    defl = Deflation(2.0, 1.0)
    defl.add([1.0])  # +1 known: from next to it, on the side of the other root, deflated Newton goes to -1
    root, its, why = _Quadratic(-1.0).solve([0.9], defl, 30, stall=PATIENCE["mode"])
    assert why == "converged" and abs(root[0] + 1.0) <= DEFLATED_TOL  # |g| = |x^2 - 1| ~ 2 |x + 1| <= tol
    # no real root: |g| >= 1 everywhere, so M max|g| = max|g| (nothing deflated) never halves from
    # 1.25; given up after `patience` such iterations, long before max_iter
    for patience in PATIENCE.values():
        root, its, why = _Quadratic(1.0).solve([0.5], Deflation(2.0, 1.0), 30, stall=patience)
        assert root is None and "did not halve" in why and its == patience
