"""Stability (birod_ocp.stability): the index of equilibria against the known answers of Euler
columns, buckled branches and a second, independent route (Jacobi conjugate points).

Columns (planar, straight, g = 1, no growth; K = bending_stiffness() of (5.26), L = 1):
  * inextensible (minus rod inextensible: alpha = 1), clamped start, end angle 0 and a dead end
    force [-P, 0] (a sliding clamp): the second variation int K phi'^2 - P phi^2, phi(0) = phi(L)
    = 0, has the pinned-pinned spectrum: index = #{n >= 1 : n^2 pi^2 K / L^2 < P};
  * extensible (configs/buckling-clamped.yaml, k = 4000, K = 0.33), end displaced to L - delta:
    P = k delta, and the thresholds are P (1 - P/k) = c pi^2 K / L^2 (the compressed length),
    c = 4 and 8.183 (tan(x) = x at x = 4.4934: (2 x / 2 pi)^2) clamped-clamped, c = n^2 pinned-pinned.
Loads are placed 3-5 % from the thresholds: the index is an integer and the eigenvalue through
zero moves by O(1) there (measured +-1.4 at 4 +- 0.15), far beyond the discretisation error.

MESH_RATIO: eigenvalue differences between successive meshes (Gauss-Legendre degree 2, smooth
    modes) must shrink by at least 2^3 per halving: the measured slopes are 3.9-4.0 for the
    straight column and 3.8-4.9 for the buckled first mode (order 2d = 4).
"""
import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.stability import formulation
from birod_ocp.stability.index import second_variation
from birod_ocp.stability.jacobi import jacobi_index
from columns import COLUMN as INEXTENSIBLE, K_INEXT

K_EXT, k_EXT = 0.33, 4000.0
MESH_RATIO = 8.0
NEAR_ZERO = 1e-8  # |eigenvalue| below which the reduced route cannot resolve its sign: cubic-spline
# coefficients from 4001 samples (O(h^4) ~ 4e-15) and DOP853 at rtol 1e-10 on a spectrum of scale 1-60



def column(tmp_path, P, end="angle: 0.0", intervals=30, degree=3):
    f = tmp_path / "column.yaml"
    f.write_text(INEXTENSIBLE)
    sc = load_scenes(str(f), overrides=[f"boundary.end={{force: [{-P}, 0.0], {end}}}",
                                        f"solve.intervals={intervals}", f"solve.degree={degree}"])[0]
    return Problem(sc)


def seeded(prob, theta):
    return prob.model.guess().with_state(prob.bvp.x_names.index("theta"), theta)


def test_bending_stiffness_of_the_columns(tmp_path):
    assert column(tmp_path, 1.0).model.bending_stiffness() == pytest.approx(K_INEXT, rel=1e-12)


@pytest.mark.parametrize("c, index", [(0.5, 0), (0.97, 0), (1.03, 1), (3.9, 1), (4.1, 2), (8.8, 2), (9.2, 3)])
def test_straight_inextensible_column_index(tmp_path, c, index):
    """Thresholds n^2 pi^2 K / L^2; the Jacobi route (zeros of phi, (J2)) agrees."""
    prob = column(tmp_path, c * np.pi**2 * K_INEXT)
    res = prob.solve()
    assert res.success and abs(res.summary["end_position"][1]) < 1e-12   # the straight state
    st = res.stability
    assert st["index"] == index and st["stable"] == (index == 0)
    assert sum(v < 0 for v in st["lowest_eigenvalues"]) == index and "warning" not in st
    assert jacobi_index(prob, res)["index"] == index
    if index:  # success stays true, the message says it
        assert res.success and "UNSTABLE" in res.message and f"index {index}" in res.message


def test_clamped_free_column_above_its_euler_load_is_unstable(tmp_path):
    """The issue's case: clamped at S = 0, dead end force 5.8 x the Euler load pi^2 K / (4 L^2):
    the straight state comes back (success) with index 1 (thresholds ((2n - 1) pi / 2)^2 K / L^2:
    5.8 pi^2 / 4 = 14.3 lies between 2.47 and 22.2); Jacobi (natural end): index 1."""
    prob = column(tmp_path, 5.8 * np.pi**2 * K_INEXT / 4, end="moment: 0.0")
    res = prob.solve()
    assert res.success and res.stability["index"] == 1 and res.stability["stable"] is False
    jac = jacobi_index(prob, res)
    assert jac["end"] == "moment" and jac["index"] == 1
    # phi = sin(kappa S), kappa = sqrt(P/K): its zero at pi / kappa < L; the natural end adds none
    # more (phi psi(L) = sin cos(kappa L) C kappa > 0 at kappa L = 3.78): index 1
    assert jac["zeros"] == [pytest.approx(np.pi / np.sqrt(5.8 * np.pi**2 / 4), abs=2e-3)]


@pytest.mark.parametrize("c, mode", [(2.0, 1), (5.0, 2), (10.0, 3)])
def test_buckled_inextensible_branches(tmp_path, c, mode):
    """The n-th buckled mode of the (pinned-pinned-spectrum) column has index n - 1: the first is
    stable, the S-shaped second has one unstable direction; Jacobi agrees."""
    prob = column(tmp_path, c * np.pi**2 * K_INEXT)
    res = prob.solve(guess=seeded(prob, lambda s: np.sin(mode * np.pi * s)))
    th = prob.samples(res, 401)["theta"][1:-1]
    assert res.success and np.abs(th).max() > 0.5
    assert np.count_nonzero(np.diff(np.sign(th)) != 0) == mode - 1   # the mode's shape
    assert res.stability["index"] == mode - 1
    assert jacobi_index(prob, res)["index"] == mode - 1


def extensible(start, end_rot, c):
    """configs/buckling-clamped.yaml with the end displaced so that P (1 - P/k) = c pi^2 K."""
    delta = (1 - np.sqrt(1 - 4 * c * np.pi**2 * K_EXT / k_EXT)) / 2   # k delta (1 - delta) = c pi^2 K
    sc = load_scenes("configs/buckling-clamped.yaml", overrides=[
        f"boundary.start={start}", f"boundary.end={{position: [{1 - delta}, 0.0], {end_rot}}}",
        "growth.time=0.0", "solve.homotopy=off"])[0]
    return Problem(sc)


@pytest.mark.parametrize("start, end_rot, c, index", [
    ("clamped", "angle: 0.0", 3.85, 0), ("clamped", "angle: 0.0", 4.15, 1),
    ("clamped", "angle: 0.0", 7.95, 1), ("clamped", "angle: 0.0", 8.45, 2),
    ("pinned", "moment: 0.0", 0.9, 0), ("pinned", "moment: 0.0", 1.1, 1),
    ("pinned", "moment: 0.0", 3.8, 1), ("pinned", "moment: 0.0", 4.2, 2)])
def test_straight_extensible_columns(start, end_rot, c, index):
    prob = extensible(start, end_rot, c)
    res = prob.solve()
    P = -prob.samples(res, 11)["N3"].mean()
    assert res.success and P * (1 - P / k_EXT) / (np.pi**2 * K_EXT) == pytest.approx(c, rel=1e-8)
    assert res.stability["index"] == index


def test_buckled_clamped_clamped_first_mode_is_stable():
    """Between the first two thresholds (c = 6) the straight state has index 1 and the first-mode
    buckled state (seeded with the mode theta = A sin(2 pi s), y ~ 1 - cos(2 pi s)) index 0, with
    less energy."""
    prob = extensible("clamped", "angle: 0.0", 6.0)
    straight = prob.solve()
    buckled = prob.solve(guess=seeded(prob, lambda s: 0.2 * np.sin(2 * np.pi * s)))
    assert straight.stability["index"] == 1
    assert buckled.success and buckled.summary["max_abs_u2"] > 0.5 and buckled.stability["index"] == 0
    assert buckled.summary["total_energy"] < straight.summary["total_energy"]


def test_eigenvalues_converge_under_mesh_refinement(tmp_path):
    """The two lowest eigenvalues of the straight column at c = 2 (one negative, one positive) and
    of the buckled first mode: differences between successive halvings shrink at high order."""
    for seed in (None, lambda s: np.sin(np.pi * s)):
        lam = []
        for N in (5, 10, 20, 40):
            prob = column(tmp_path, 2.0 * np.pi**2 * K_INEXT, intervals=N, degree=2)
            res = prob.solve(guess=seeded(prob, seed) if seed else None)
            lam.append(res.stability["lowest_eigenvalues"][:2])
        diff = np.abs(np.diff(np.array(lam), axis=0))   # (3, 2)
        assert np.all(diff[1:] * MESH_RATIO < diff[:-1]), diff
        assert diff[-1].max() < 1e-4 * abs(np.array(lam[-1])).max()


def test_index_is_independent_of_the_penalty_and_of_a_dense_count(tmp_path):
    """Sylvester + Debreu: n-(H + rho J^T J) for large rho equals the dense inertia of the KKT
    matrix minus the number of constraints (numpy eigvalsh on a small mesh)."""
    import scipy.sparse as sp

    prob = column(tmp_path, 5.0 * np.pi**2 * K_INEXT, intervals=8)
    res = prob.solve()
    form = formulation(prob.solver.tr)
    lam, _ = form.multipliers(res.raw["x"], res.p)
    H, J = form.hessian(res.raw["x"], res.p, lam), form.jacobian(res.raw["x"], res.p)
    KKT = sp.bmat([[H, J.T], [J, None]]).toarray()
    dense = int(np.sum(np.linalg.eigvalsh(KKT) < 0)) - form.m
    assert dense == 2 == second_variation(form, res.raw["x"], res.p)["index"]


def test_spatial_helices_and_planar_state_of_fig15(tmp_path):
    """3D (Fig. 15 birod, free-free, gauge fixed at the start by the position and frame rows): the
    helices at the maxima of V are stable (index 0), the planar state at its minimum is not."""
    from birod_ocp.models.homogeneous import classify_potential

    sc = load_scenes("configs/fig15-16-large-u2.yaml", overrides=["solve.intervals=20", "solve.branches=one"])[0]
    prob = Problem(sc)
    for e in classify_potential(prob.model)["extrema"]:
        res = prob.solve(guess=seeded(prob, lambda s, t=e["theta"]: t + 0 * s))
        assert res.success
        if e["V"] == "max":
            assert res.stability["index"] == 0, e
            # no spurious zero modes: rigid motions and the quaternion's scale are removed by the
            # start's gauge rows (position, frame); the lowest eigenvalue is O(1), not ~0
            assert res.stability["lowest_eigenvalues"][0] > 1.0 and not res.stability["marginal"]
        else:
            assert res.stability["index"] > 0, e


def test_result_json_and_cli_report_stability(tmp_path):
    import json
    import subprocess
    import sys

    f = tmp_path / "col.yaml"
    f.write_text(INEXTENSIBLE.replace("[-1.0, 0.0]", f"[{-2 * np.pi**2 * K_INEXT}, 0.0]"))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "solve", str(f), "--out", str(out), "--no-plots"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "stability: index 1 (UNSTABLE" in p.stdout
    data = json.loads((out / "result.json").read_text())
    assert data["success"] is True and data["stability"]["index"] == 1 and data["stability"]["stable"] is False
    off = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "solve", str(f), "--out", str(tmp_path / "o2"),
                          "--no-plots", "--set", "solve.stability=off"], capture_output=True, text=True)
    assert off.returncode == 0 and "stability" not in json.loads((tmp_path / "o2" / "result.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("config, K", [("configs/fig15-16-large-u2.yaml", 5), ("configs/fig17-18-large-g.yaml", 7)])
def test_branch_indices_of_figs_15_and_17_agree_with_the_reduced_functional(config, K):
    """Every unloaded branch (solve.branches: all): the index from the full second variation on the
    collocation mesh equals the index of the reduced one-dimensional functional int L(theta,
    theta') ds0 of Sec. 7.3 (Jacobi fields with free ends, scipy DOP853: an independent route).
    Helices at the maxima of V: 0 (stable: the paper's conjecture of Sec. 7.3 holds); the planar
    state at its minimum: K + 1 (the Neumann modes cos(n pi s / L), n = 0..K, below kappa L / pi);
    the k-oscillating states: k (the 1-oscillating one, a wall between the two helices, only
    marginally: its translation mode has an exponentially small eigenvalue, -1.2e-6 for Fig. 15 and
    -3.2e-7 for Fig. 17 (theta_m - amplitude = 7.7e-7), flagged 'marginal'; both routes still agree.
    Below NEAR_ZERO the sign would be beyond the reduced route's resolution: either count accepted)."""
    from birod_ocp.models.homogeneous import enumerate_branches
    from birod_ocp.stability.jacobi import reduced_index

    prob = Problem(load_scenes(config, overrides=["solve.intervals=40"])[0])
    branches = enumerate_branches(prob)
    assert len(branches) == 3 + K and all(b.status == "success" for b in branches)
    for b in branches:
        expected = {"helix": 0, "planar": K + 1}.get(b.kind, b.k)
        assert b.index == expected == b.row()["index"], (b.kind, b.k, b.index)
        lam0 = b.result.stability["lowest_eigenvalues"][0]
        reduced = reduced_index(prob, b.result)["index"]
        if abs(lam0) < NEAR_ZERO:  # a sign below both routes' resolution: either count, flagged marginal
            assert b.result.stability["marginal"] and reduced in (expected - 1, expected), (b.k, lam0, reduced)
        else:
            assert reduced == expected, (b.kind, b.k)


@pytest.mark.slow
def test_snap_arch_index_changes_by_one_at_each_fold():
    """configs/sweep-snap-arch.yaml (pseudo-arclength through both folds): the index per step is 0
    on the lower stable part, 1 on the unstable middle part, 0 after the second fold, and it
    changes exactly at the steps the driver flags as folds (the lowest eigenvalue passes 0)."""
    from birod_ocp.sweep import run_sweep

    out = run_sweep(load_scenes("configs/sweep-snap-arch.yaml")[0])
    idx = [s.summary["stability"]["index"] for s in out.steps]
    lam = [s.summary["stability"]["lowest_eigenvalue"] for s in out.steps]
    folds = [i for i, s in enumerate(out.steps) if any(e["type"] == "fold" for e in s.events)]
    changes = [i for i in range(1, len(idx)) if idx[i] != idx[i - 1]]
    assert len(folds) == 2 and changes == folds
    assert idx[0] == 0 and idx[folds[0]] == 1 and idx[folds[1]] == 0 and idx[-1] == 0
    assert all(abs(idx[i] - idx[i - 1]) <= 1 for i in range(1, len(idx)))
    assert all((l < 0) == (k == 1) for l, k in zip(lam, idx))


def test_the_unstable_mode_of_the_column_is_its_first_buckling_mode(tmp_path):
    """Eigenvectors: at c = 2 the one unstable direction of the straight column (pinned-pinned
    spectrum) is theta ~ sin(pi s) (+ the y it implies), to discretisation accuracy."""
    prob = column(tmp_path, 2.0 * np.pi**2 * K_INEXT, intervals=20)
    res = prob.solve()
    st = prob.assess_stability(res, keep_modes=True).stability  # a new result (frozen results)
    assert st["index"] == 1 and st["modes"].shape[1] == len(st["lowest_eigenvalues"])
    s, th = formulation(prob.solver.tr).mode_fields(st["modes"][:, 0])["theta"]
    ref = np.sin(np.pi * s)
    cos = abs(th @ ref) / (np.linalg.norm(th) * np.linalg.norm(ref))
    assert cos > 1 - 1e-3, cos  # measured 1 - 4e-4: the metric's y term tilts the optimum slightly


LINE_BAR = """
name: line-bar
model: line
rods:
  minus: {length: 1.0, stiffness: {stretch: 1.0}}
  plus: {length: 1.0, stiffness: {stretch: 3.0}}
boundary: {start: fixed, end: {force: 0.1}}
solve: {degree: 3, intervals: 10, tolerance: 1.0e-12}
"""


def test_line_bar_spectrum(tmp_path):
    """A uniform linear line birod fixed at S = 0 with an end force (no geometric stiffness on the
    line): d2E = int k delta r'^2, k = k- + k+ = 4, in units of k_ref L0 (k_ref = 3, the largest
    stiffness) against the metric int delta r^2 / L0^2: lam_n = (4/3) ((2n - 1) pi / 2)^2. On 10
    intervals (d = 3) measured relative errors 1.5e-10 and 1.1e-7 (the second mode is 3x shorter);
    1e-6 leaves margin and still catches any wrong factor."""
    f = tmp_path / "bar.yaml"
    f.write_text(LINE_BAR)
    res = Problem(load_scenes(str(f))[0]).solve()
    lam = res.stability["lowest_eigenvalues"]
    assert res.stability["index"] == 0
    assert lam[:2] == pytest.approx([4 / 3 * np.pi**2 / 4, 4 / 3 * 9 * np.pi**2 / 4], rel=1e-6)


def test_descend_buckles_the_unstable_column(tmp_path):
    """stability.descend: from the unstable straight clamped-free column (5.8 x its Euler load)
    along its unstable mode, the energy is minimised on the constraint manifold and the equations
    re-solved: a stable (index 0) buckled equilibrium of lower energy (the tip turns by ~3 rad)."""
    from birod_ocp.stability.descend import descend

    prob = column(tmp_path, 5.8 * np.pi**2 * K_INEXT / 4, end="moment: 0.0")
    straight = prob.solve()
    buckled = descend(prob, straight)
    assert buckled.success and buckled.stability["index"] == 0
    assert buckled.summary["total_energy"] < straight.summary["total_energy"] - 1.0
    assert abs(buckled.summary["end_angle"]) > 2.5


@pytest.mark.parametrize("c, index", [(0.5, 0), (0.8, 1)])
def test_3d_column_index_is_confirmed_by_descent(c, index):
    """3D (two identical inextensible rods, free glue, no intrinsic curvature, L = 2), clamped,
    with a dead compressive end force c pi^2 (2 EI) / (4 L^2) on the minus rod. There is no closed
    form for this eccentric, torsion-coupled column (measured threshold c ~ 0.63), so the index is
    checked by its meaning: index 1 -> minimising the energy from the unstable mode reaches a
    distinct stable equilibrium of lower energy; index 0 -> the state is kept."""
    from birod_ocp.stability.descend import descend

    L = 2.0
    P = c * np.pi**2 * 2.0 / (4 * L**2)
    sc = load_scenes("configs/fig15-16-large-u2.yaml", overrides=[
        "solve.intervals=30", "solve.branches=one", f"rods.minus.length={L}", f"rods.plus.length={L}",
        "rods.minus.intrinsic.u2=0.0", "rods.plus.intrinsic.u2=0.0", "solve.homotopy=off",
        f"boundary={{start: clamped, end: {{force: [0.0, 0.0, {-P}]}}}}"])[0]
    prob = Problem(sc)
    straight = prob.solve()
    assert straight.success and straight.stability["index"] == index
    after = descend(prob, straight)
    if index:
        assert after.success and after.stability["index"] == 0
        assert after.summary["total_energy"] < straight.summary["total_energy"] - 1e-3
        assert np.hypot(*after.summary["end_position_minus"][:2]) > 0.1   # it buckled sideways
    else:
        assert after is straight


def test_3d_dead_couples_have_no_potential_and_are_not_assessed():
    """A dead end couple in 3D does work that depends on the rotation's path: no potential, so
    the energy criterion does not apply; the block says why, the summary lists the load."""
    sc = load_scenes("configs/fig15-16-large-u2.yaml", overrides=[
        "solve.intervals=10", "solve.branches=one", "rods.minus.length=2.0", "rods.plus.length=2.0",
        "boundary={start: clamped, end: {force: [0.0, 0.0, 0.0], moment: [0.0, 0.0, 0.05]}}"])[0]
    res = Problem(sc).solve()
    assert res.success and res.stability["index"] is None and "no potential" not in res.message
    assert "boundary.end.moment" in res.stability["reason"]
    assert res.summary["load_potential_excludes"] == ["boundary.end.moment"]
