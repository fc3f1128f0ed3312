"""Every equilibrium by deflation (issue 22, strategy/deflation.py) against answers known
independently of it.

Columns (the inextensible column of tests/test_stability.py: K = 0.13, L = 1, minus rod
inextensible), clamped at S = 0, dead end force [-P, 0], lambda = sqrt(P / K):
  * end angle 0 (a sliding clamp): theta'' + lambda^2 sin theta = 0, theta(0) = theta(L) = 0. Its
    linearisation has the pinned-pinned thresholds P_n = (n pi)^2 K / L^2. The k-th mode is k
    half-waves of the pendulum's motion, each of length L / k: max |theta| = alpha_k with
    K(sin(alpha_k / 2)) = lambda L / (2 k) (K: the complete elliptic integral of the first kind,
    a quarter period of the pendulum of amplitude alpha). A real alpha_k exists iff
    lambda L / (2k) > pi / 2, i.e. P > P_k: between P_n and P_(n+1) the equilibria are the straight
    state and +-theta_k for k = 1..n, 1 + 2n of them.
  * end free (moment 0): theta(0) = 0, theta'(L) = 0: the k-th mode is 2k - 1 quarter-waves,
    K(sin(alpha_k / 2)) = lambda L / (2k - 1); thresholds ((2n - 1) pi / 2)^2 K / L^2, again 1 + 2n.
Indices: the straight state has index n (its second variation int K phi'^2 - P phi^2 with those
boundary conditions has n negative eigenvalues: tests/test_stability.py checks it by Jacobi), the
k-th mode index k - 1 (each of its k - 1 interior zeros of theta adds one conjugate point: the
pattern tests/test_stability.py::test_buckled_inextensible_branches confirms by Jacobi).

Loads sit well inside the intervals (c = P L^2 / (pi^2 K) = 5, 10 and 4, 9), so no state is near a
branch point where the discretisation could merge two.
"""
import json

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipk

from birod_ocp import Problem, load_scene_text, load_scenes
from birod_ocp.cli import main
from birod_ocp.strategy.deflation import SAME_BRANCH, Deflation, DeflationSettings, Search, SearchReport, modes_of
from birod_ocp.strategy.equilibria import solve_all
from birod_ocp.result import primal_guess
from birod_ocp.strategy.cold import DirectStart
from birod_ocp.errors import SceneError
from birod_ocp.sweep import run_sweep
from columns import COLUMN, K_INEXT

# max|theta| of a mode against the elliptic-integral amplitude: the collocation error at 30
# intervals, degree 3 (~1e-7 on theta, tests/test_stability.py's mesh study: order 6 in the states)
# and the sampled maximum on 4001 points (below the true one by <= lambda^2 h^2 / 8 ~ 1e-6) are far
# below 1e-4
AMPLITUDE_ABS = 1e-4
ENERGY_RTOL = 1e-9  # +-theta_k are mirror images: equal energies to the solver's tolerance (1e-10)


def column(c, end):
    P = c * np.pi ** 2 * K_INEXT
    return Problem(load_scene_text(COLUMN, overrides=[f"boundary.end={{force: [{-P}, 0.0], {end}}}"])[0])


def amplitude(c, half_waves_per_length) -> float:
    """alpha with K(sin^2(alpha/2)) = lambda L / half_waves_per_length (scipy's ellipk takes m = k^2)."""
    lam = np.pi * np.sqrt(c)  # lambda L with P = c pi^2 K
    target = lam / half_waves_per_length
    k = brentq(lambda k: ellipk(k ** 2) - target, 1e-12, 1 - 1e-16)
    return 2 * np.arcsin(k)


CASES = [  # (c, end, n, mode k's K(sin(alpha_k/2)) = lambda L / waves(k))
    (5.0, "angle: 0.0", 2, lambda k: 2 * k), (10.0, "angle: 0.0", 3, lambda k: 2 * k),
    (4.0, "moment: 0.0", 2, lambda k: 2 * k - 1), (9.0, "moment: 0.0", 3, lambda k: 2 * k - 1),
]


@pytest.mark.parametrize("c, end, n, waves", CASES, ids=[f"{e.split(':')[0]}-c{c:g}" for c, e, _, _ in CASES])
def test_columns_have_exactly_1_plus_2n_equilibria_with_their_indices_and_amplitudes(c, end, n, waves):
    prob = column(c, end)
    branches, report = prob.solve_all()
    assert len(branches) == 1 + 2 * n, [b.row() for b in branches]
    assert all(b.result.success for b in branches)
    straight = [b for b in branches if np.abs(prob.samples(b.result, 201)["theta"]).max() < 1e-8]
    assert len(straight) == 1 and straight[0].index == n
    found = {}
    for b in branches:
        if b is straight[0]:
            continue
        th = prob.samples(b.result, 4001)["theta"]
        zeros = np.count_nonzero(np.diff(np.sign(th[1:-1])) != 0)  # interior sign changes: k - 1
        k = zeros + 1
        assert b.index == k - 1, (k, b.index)
        assert abs(np.abs(th).max() - amplitude(c, waves(k))) < AMPLITUDE_ABS, (k, np.abs(th).max())
        found.setdefault(k, []).append(b)
    assert sorted(found) == list(range(1, n + 1)) and all(len(v) == 2 for v in found.values())
    for pair in found.values():  # the mirror images
        assert pair[0].energy == pytest.approx(pair[1].energy, rel=ENERGY_RTOL)
    assert report["stopped_by"] == "starts exhausted" and report["complete"].startswith("not proven")
    new = [s for s in report["starts"] if s["outcome"] == "new branch"]
    assert len(new) == len(branches) - 1  # the cold start's branch is found on the load path too


def test_the_deflated_step_is_the_newton_step_of_the_deflated_system():
    """Sherman-Morrison (module doc): d / (1 - u.d) solves (M J + g grad M^T) d_G = -M g, with
    grad M here by central differences of M itself (an independent route to u = grad M / M)."""
    rng = np.random.default_rng(7)
    n = 6
    J, g, x = rng.standard_normal((n, n)) + 4 * np.eye(n), rng.standard_normal(n), rng.standard_normal(n)
    defl = Deflation(power=2.0, shift=0.5)
    for _ in range(2):
        defl.add(x + 0.3 * rng.standard_normal(n))
    M = defl.factor(x)
    h = 1e-6
    grad = np.array([(defl.factor(x + h * e) - defl.factor(x - h * e)) / (2 * h) for e in np.eye(n)])
    dense = np.linalg.solve(M * J + np.outer(g, grad), -M * g)
    d = -np.linalg.solve(J, g)
    assert np.allclose(defl.log_gradient(x), grad / M, rtol=1e-6)  # central differences: O(h^2)
    assert np.allclose(d / (1 - defl.log_gradient(x) @ d), dense, rtol=1e-6, atol=1e-9)


def test_two_points_closer_than_the_tolerance_are_one_branch():
    prob = column(5.0, "angle: 0.0")
    res = prob.solve()
    search = Search(prob, None, DeflationSettings.of(prob), SearchReport())
    assert search.accept(res, "first", 0) == "new branch"
    again = prob.solve(guess=res)  # the same equilibrium re-solved: within SAME_BRANCH of it
    assert search.defl.distance(again.raw["x"], res.raw["x"]) < SAME_BRANCH
    assert search.accept(again, "again", 0) == "known branch" and len(search.branches) == 1


def test_a_second_solve_of_a_near_neutral_state_is_the_same_branch():
    """A state with an almost free mode (Fig. 17's 1-oscillating domain wall at 20 intervals) converges
    from two starts to points ~1e-3 apart at equal energies: one branch (NEUTRAL_DISTANCE), where
    SAME_BRANCH alone made two. The same point moved 100x farther, or at another energy, is new."""
    prob = column(5.0, "angle: 0.0")
    res = prob.solve()
    search = Search(prob, None, DeflationSettings.of(prob), SearchReport())
    assert search.accept(res, "first", 0) == "new branch"
    x = np.asarray(res.raw["x"], float)
    step = np.random.default_rng(0).standard_normal(x.size)
    step /= np.sqrt(np.mean(step ** 2))  # unit RMS in the scaled unknowns: the deflation norm's
    near = res.replace(raw={**res.raw, "x": x + 1e-3 * step})
    assert search.accept(near, "near", 0).startswith("known branch (a near-neutral state")
    far = res.replace(raw={**res.raw, "x": x + 1e-1 * step})
    other = res.replace(raw={**res.raw, "x": x + 1e-3 * step},
                        summary={**res.summary, "total_energy": res.summary["total_energy"] * (1 + 1e-6)})
    assert search.accept(other, "other", 0) == "new branch"
    assert search.accept(far, "far", 0) == "new branch" and len(search.branches) == 3


def test_a_budget_that_is_hit_is_reported():
    prob = column(10.0, "angle: 0.0")
    branches, report = prob.solve_all(max_branches=2)
    assert len(branches) == 2 and report["stopped_by"] == "solve.deflation.max_branches = 2 reached"
    branches, report = prob.solve_all(max_starts=3)
    assert report["starts_tried"] == 3 and report["stopped_by"] == "solve.deflation.max_starts = 3 reached"


def test_the_snap_arch_between_its_folds_has_the_three_states_of_its_s_curve():
    """configs/sweep-snap-arch.yaml at t = 1, between its folds (0.577, 1.686): the three states
    the arclength sweep lands on at t = 1 (an independent route: one connected path, no deflation)
    are among the equilibria deflation finds at that one load, with the same energies and indices."""
    sc = load_scenes("configs/sweep-snap-arch.yaml")[0]
    path = run_sweep(sc, stop=2.5, method="arclength", switch_branches=False, milestones=[1.0])
    on_path = [s for s in path.steps if abs(s.parameter - 1.0) < 1e-12]
    assert len(on_path) == 3
    branches, _ = Problem(load_scenes("configs/sweep-snap-arch.yaml", overrides=["growth.time=1.0"])[0]).solve_all()
    for s in on_path:
        e, idx = s.summary["total_energy"], s.summary["stability"]["index"]
        match = [b for b in branches if abs(b.energy - e) <= 1e-8 * abs(e)]
        assert len(match) == 1 and match[0].index == idx, (e, idx, [b.row() for b in branches])


@pytest.mark.parametrize("key, value", [("max_starts", 0), ("max_branches", 10000), ("power", 0), ("shift", -1),
                                        ("load_steps", -1), ("max_branches", -3), ("max_starts", 10 ** 5),
                                        ("power", -1.5), ("shift", -1e-9)])
def test_impossible_settings_are_refused_with_the_key_path(key, value, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["solve", "--set", f"solve.deflation.{key}={value}", "--branches", "all", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"solve.deflation.{key}" in err and "expected" in err and "Traceback" not in err
    assert not out.exists()


def test_cli_branches_all_writes_every_equilibrium_and_each_re_solves(tmp_path, capsys):
    scene = tmp_path / "column.yaml"
    P = 5.0 * np.pi ** 2 * K_INEXT
    scene.write_text(COLUMN.replace("force: [-1.0, 0.0]", f"force: [{-P}, 0.0]"))
    out = tmp_path / "o"
    assert main(["solve", str(scene), "--branches", "all", "--out", str(out), "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "5 equilibria by deflation" in text and "cannot prove" in text
    result = json.loads((out / "result.json").read_text())
    rows = result["summary"]["branches"]
    assert result["summary"]["branches_route"] == "deflation" and len(rows) == 5
    assert result["summary"]["deflation"]["failed"] == sum(s["outcome"] == "failed"
                                                           for s in result["summary"]["deflation"]["starts"])
    assert sorted(r["index"] for r in rows) == [0, 0, 1, 1, 2]
    row = next(r for r in rows if r["index"] == 1)
    again = tmp_path / "again"
    assert main(["solve", str(out / row["directory"] / "scene.yaml"), "--out", str(again), "--no-plots"]) == 0
    solved = json.loads((again / "result.json").read_text())
    assert solved["summary"]["total_energy"] == pytest.approx(row["energy"], rel=1e-9)
    assert solved["stability"]["index"] == 1


def test_solve_all_leaves_the_problem_as_it_was():
    """The search re-solves the scene's own NLP: a later cold solve gives the same answer."""
    prob = column(5.0, "angle: 0.0")
    before = prob.solve()
    solve_all(prob)
    after = prob.solve()
    assert np.array_equal(before.raw["x"], after.raw["x"])


def test_a_root_is_infinitely_deflated_and_ends_a_start():
    defl = Deflation(2.0, 1.0)
    x = np.arange(4.0)
    defl.add(x)
    assert defl.factor(x) == np.inf and not np.all(np.isfinite(defl.log_gradient(x)))


def test_settings_from_python_are_validated_and_any_start_strategy_works():
    prob = column(5.0, "angle: 0.0")
    with pytest.raises(SceneError, match="solve.deflation.max_starts"):
        prob.solve_all(max_starts=0)
    with pytest.raises(SceneError, match="did you mean 'max_starts'"):
        prob.solve_all(max_start=3)
    direct = Problem(prob.scene, start=DirectStart)  # no ColdStart: the load path builds its own NLP
    branches, _ = direct.solve_all()
    assert len(branches) == 5
    route = prob.solver.newton.route
    prob.solve_all()
    assert prob.solver.newton.route == route  # the search leaves the LU route as it found it


def test_branches_all_without_newton_is_refused(tmp_path, capsys):
    scene = tmp_path / "column.yaml"
    scene.write_text(COLUMN)
    out = tmp_path / "o"
    assert main(["solve", str(scene), "--branches", "all", "--set", "solve.method=ipopt", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "solve.branches" in err and "Newton" in err and "Traceback" not in err
    assert not out.exists()


def test_an_atlas_lists_every_equilibrium_per_point_on_one_nlp():
    """branches: all on a planar atlas: deflation at each point's values on one NLP (the load is an
    NLP parameter, not rebuilt): c = 2.5 has 1 + 2*1 equilibria, c = 5.5 has 1 + 2*2."""
    from birod_ocp.atlas import run_atlas

    P = [-c * np.pi ** 2 * K_INEXT for c in (2.5, 5.5)]
    res = run_atlas(load_scene_text(COLUMN)[0], grid=[f"boundary.end.force[0]={P[0]}:{P[1]}:2"], branches="all",
                    stability=True, quantities=["total_energy"])
    rows = {p: [r for r in res.rows if r["boundary.end.force[0]"] == pytest.approx(p)] for p in P}
    assert [len(v) for v in rows.values()] == [3, 5] and all(r["success"] for r in res.rows)
    assert sorted(r["index"] for r in rows[P[1]]) == [0, 0, 1, 1, 2]
    assert res.stats["nlps_built"] <= 3  # the scene's NLP (+ the load path's homotopy NLP), not one per point


def test_user_starts_guess_files_and_amplitudes(tmp_path):
    """solve.deflation.starts: a guess.npz (here a branch the CLI wrote) is a start of its own,
    reported by its key path; a number joins the amplitudes; a missing file is a located error."""
    scene = tmp_path / "column.yaml"
    P = 5.0 * np.pi ** 2 * K_INEXT
    scene.write_text(COLUMN.replace("force: [-1.0, 0.0]", f"force: [{-P}, 0.0]"))
    out = tmp_path / "o"
    assert main(["solve", str(scene), "--branches", "all", "--out", str(out), "--no-plots"]) == 0
    rows = json.loads((out / "result.json").read_text())["summary"]["branches"]
    guess = out / next(r for r in rows if r["index"] == 1)["directory"] / "guess.npz"
    sc = load_scenes(str(scene), overrides=[f"solve.deflation={{starts: [{str(guess)!r}, 0.6], load_steps: 0}}"])[0]
    branches, report = Problem(sc).solve_all()
    mine = [s for s in report["starts"] if s["start"].startswith("solve.deflation.starts[0]")]
    assert len(mine) == 1 and mine[0]["outcome"] in ("new branch", "known branch")
    assert 0.6 in DeflationSettings.of(Problem(sc)).amplitudes
    bad = load_scenes(str(scene), overrides=["solve.deflation={starts: [nowhere.npz]}"])[0]
    with pytest.raises(SceneError, match=r"solve.deflation.starts\[0\]"):
        Problem(bad).solve_all()


def test_under_loads_the_report_says_which_route_found_each_state_and_images_are_mirror_images():
    """The column at c = 10 (n = 3): the first root (the straight state, index 3) is the cold start
    at the loads; the pairs of its last two crossings are found there from it, the first pair (a
    near-loop, theta up to 3.09: no mode start of the straight state reaches it at c = 10) on the
    load path near its birth; each pair's second state is the first's mirror image y -> -y, solved
    as a start of its own. Checked against the physics: an image's theta(s) is minus its pair's."""
    prob = column(10.0, "angle: 0.0")
    branches, report = prob.solve_all()
    assert report["first"]["start"] == "cold start" and report["first"]["outcome"] == "new branch"
    assert report["count"] == {"morse_sum": 1, "expected": 1, "consistent": True}
    theta = {id(b): prob.samples(b.result, 201)["theta"] for b in branches}
    images = [b for b in branches if b.found_by.startswith("mirror image (y -> -y) of ")]
    assert len(images) == 3
    for b in images:
        of = b.found_by.removeprefix("mirror image (y -> -y) of ")
        pair = [o for o in branches if o is not b and o.found_by == of]
        assert len(pair) == 1 and pair[0].index == b.index
        # both converged to the solver's 1e-10 in the scaled residuals: theta agrees far below 1e-8
        assert np.abs(theta[id(b)] + theta[id(pair[0])]).max() < 1e-8
    route = {b.index: b.found_by for b in branches if b not in images}
    assert route[3] == "cold start" and route[0].startswith("loads x ")  # the first pair: on the load path
    assert all("at the cold start" in route[k] for k in (1, 2))  # the later pairs: at the loads
    # the cost (issue 22): 9 starts measured (3 failed), against 16 (8 failed) when every branch was
    # continued along the whole load path and every stable state's softest mode started
    assert report["starts_tried"] <= 12 and report["failed"] <= 4


def test_a_stable_first_root_walks_no_load_path():
    """Below the first threshold (c = 0.5 < 1) the straight column is the one equilibrium, stable:
    nothing was born on its load path, which is not walked."""
    branches, report = column(0.5, "angle: 0.0").solve_all()
    assert len(branches) == 1 and branches[0].index == 0 and report["load_path"] == []
    assert report["count"]["consistent"]


def test_a_stagnating_deflated_start_is_given_up_by_the_patience():
    """From the straight column at c = 10 along its first mode, with every equilibrium deflated,
    no root is left to find: the patience (3 iterations without a 10% fall of M max|g|) ends the
    start earlier than STALL alone; a start that converges (along the third mode with only the
    straight state deflated: the 3-half-wave state, 5 iterations measured) converges with it."""
    prob = column(10.0, "angle: 0.0")
    branches, _ = prob.solve_all()
    straight = next(b for b in branches if b.index == 3)
    search = Search(prob, None, DeflationSettings.of(prob), SearchReport())
    newton, x, modes = search.newton, straight.result.raw["x"], straight.mode_vectors(prob)
    for b in branches:
        search.defl.add(b.result.raw["x"])
    root, its, why = newton.solve(x + 2.0 * modes[0], search.defl, 30, patience=3)
    root_stall, its_stall, _ = newton.solve(x + 2.0 * modes[0], search.defl, 30)
    assert root is None and root_stall is None and "in 3 deflated Newton iterations" in why and its < its_stall
    only = Deflation(2.0, 1.0)
    only.add(x)
    root, its, why = newton.solve(x + 0.5 * modes[2], only, 30, patience=3)
    assert root is not None and why == "converged"


def test_the_non_homogeneous_column_deflated_set_holds_every_state_a_multistart_finds():
    """Bending stiffness 0.01 (1 + 2 s0) (no closed form), c = 6: every equilibrium that 60 undeflated
    Newton solves from the straight state plus random combinations of its four lowest modes
    (amplitudes uniform in [-3, 3]: an independent route, no deflation, no load path) converge to is
    in the deflated set (benchmarks/deflation.py runs 200: the same 5)."""
    P = 6.0 * np.pi ** 2 * K_INEXT
    graded = COLUMN.replace("stiffness: {bend: 0.01}", "stiffness: {bend: '0.01*(1 + 2*s0)'}")
    prob = Problem(load_scene_text(graded, overrides=[f"boundary.end={{force: [{-P}, 0.0], angle: 0.0}}"])[0])
    branches, report = prob.solve_all()
    assert sorted(b.index for b in branches) == [0, 0, 1, 1, 2] and report["count"]["consistent"]
    found = Deflation(2.0, 1.0)
    for b in branches:
        found.add(b.result.raw["x"])
    base = prob.solve()
    x0 = np.asarray(base.raw["x"], float)
    modes = modes_of(prob, base, 4)[:4]
    rng = np.random.default_rng(0)
    converged = 0
    for _ in range(60):
        x = x0 + sum(rng.uniform(-3, 3) * v for v in modes)
        res = prob.solve(guess=primal_guess(x, x.size, prob.solver.tr.ng))
        if res.success:
            converged += 1
            assert found.nearest(res.raw["x"])[1] <= SAME_BRANCH, res.summary["total_energy"]
    assert converged >= 30  # the comparison has substance: most starts converge somewhere


# the arch's multistart (below): a converged state whose own halving error estimate exceeds 1 is a loop
# the 16 intervals do not resolve (max |u2| ~ 130-240 against h = 1/16: a turn and more inside one
# interval; measured estimates 190-4600, their energies 40-270 moving by ~1% at 32 intervals), no
# equilibrium of the rod; the arch's own states have estimates <= 1.4e-4: 1 is 3 decades from both
UNRESOLVED = 1.0


def test_the_snap_arch_deflated_set_holds_every_state_a_multistart_finds_and_its_morse_count_is_1():
    """configs/sweep-snap-arch.yaml at t = 1 (tilted load: no mirror symmetry): besides the S-curve's
    three states (the arclength sweep's, with or without branch switching: the tilt leaves no branch
    point on it) a pair of indices 1 and 2 lies on a branch disconnected from it, born at a fold of
    its own. Deflation found its index-1 state and missed the index-2 one (Morse count 0): the
    saddle's fold partner, along its softest stable mode. Independent route: 60 undeflated Newton
    solves from the states of index 0 and 1 plus random combinations of their four lowest modes
    (amplitudes uniform in [-a, a], a = 0.5, 1, 2), no deflation, reach all 5 and no other resolved
    state (200 such solves, amplitudes up to 4: the same 5, and the same 5 at 32 intervals)."""
    prob = Problem(load_scenes("configs/sweep-snap-arch.yaml", overrides=["growth.time=1.0"])[0])
    branches, report = prob.solve_all()
    assert sorted(b.index for b in branches) == [0, 0, 1, 1, 2]
    assert report["count"] == {"morse_sum": 1, "expected": 1, "consistent": True}
    found = Deflation(2.0, 1.0)
    for b in branches:
        found.add(b.result.raw["x"])
    # from the states of index 0 and 1 alone (those deflation found before the fix): reaching the index-2
    # state from them is no echo of the search's own start
    bases = [(np.asarray(b.result.raw["x"], float), b.mode_vectors(prob)[:4]) for b in branches if b.index < 2]
    rng = np.random.default_rng(1)
    tr = prob.solver.tr
    reached = set()
    for i in range(60):
        x0, modes = bases[i % len(bases)]
        a = (0.5, 1.0, 2.0)[(i // len(bases)) % 3]
        x = x0 + sum(rng.uniform(-a, a) * v for v in modes)
        res = prob.solve(guess=primal_guess(x, tr.nv, tr.ng))
        if res.success and res.error_estimate <= UNRESOLVED:
            k, d = found.nearest(res.raw["x"])
            assert d <= SAME_BRANCH, (res.summary["total_energy"], res.stability)
            reached.add(k)
    assert len(reached) == len(branches)  # the multistart reaches every deflated state: the sets are equal
