"""The deflation search's review (issue 22): the operator taken once per point, SuperLU's options
in one place, one amplitude loop, the load path's second run on the first run's points.

References independent of the code under test: the deflation operator's formula written out with
numpy (and its gradient by central differences), determinants by numpy's dense LU and by SuperLU
under another column order, the columns' buckled amplitudes by the elliptic integral
(tests/test_deflation.py's module doc), and the branches a single load-path run finds.
"""
import numpy as np
import pytest
import scipy.sparse as sps
from scipy.optimize import brentq
from scipy.special import ellipk

from birod_ocp import Problem, load_scene_text
from birod_ocp.continuation.linalg import Factor, superlu
from birod_ocp.strategy import loaded
from birod_ocp.strategy.deflation import (DEFLATED_TOL, SAME_BRANCH, Deflation, DeflatedNewton, DeflationSettings,
                                          Search, SearchReport)
from columns import COLUMN, K_INEXT

# M and grad M / M against the formula: the same floating-point operations in another order, ~1e-15
# relative; the central differences (h = 1e-6) of M are O(h^2) ~ 1e-12 relative plus rounding
# eps M / h ~ 1e-10: 1e-7 leaves margin for both
FORMULA_RTOL, DIFFERENCE_RTOL = 1e-12, 1e-7
# log|det| of a 200 x 200 well-conditioned matrix by two LUs: rounding ~ n eps log-terms, ~1e-13
LOGDET_ABS = 1e-9
# max|theta| against the elliptic-integral amplitude (tests/test_deflation.py's AMPLITUDE_ABS:
# the collocation error at 30 intervals ~1e-7, the sampled maximum ~1e-6)
AMPLITUDE_ABS = 1e-4


def column(c: float) -> Problem:
    """The sliding-clamped column (end angle 0) at c = P L^2 / (pi^2 K): index n = floor(sqrt(c))."""
    P = c * np.pi ** 2 * K_INEXT
    return Problem(load_scene_text(COLUMN, overrides=[f"boundary.end={{force: [{-P}, 0.0], angle: 0.0}}"])[0])


def amplitude(c: float, k: int) -> float:
    """max|theta| of the sliding-clamped column's k-th mode: K(sin(alpha / 2)) = lambda L / (2 k)."""
    target = np.pi * np.sqrt(c) / (2 * k)
    return 2 * np.arcsin(brentq(lambda m: ellipk(m ** 2) - target, 1e-12, 1 - 1e-16))


def test_the_operator_at_a_point_is_its_formula_over_the_nearest_gauge_images():
    rng = np.random.default_rng(3)
    n, power, shift = 8, 2.0, 0.5
    mask = np.zeros(n, bool)
    mask[:4] = True  # a quaternion's four unknowns: their joint sign is a gauge
    roots = [rng.standard_normal(n) for _ in range(3)]
    x = rng.standard_normal(n)
    x[:4] = -roots[0][:4] + 0.1 * rng.standard_normal(4)  # nearest root 0's flipped image
    defl = Deflation(power, shift, mask)
    for r in roots:
        defl.add(r)

    def M(y):
        flip = np.where(mask, -1.0, 1.0)
        rho = [min(np.sqrt(np.mean((y - r) ** 2)), np.sqrt(np.mean((y - flip * r) ** 2))) for r in roots]
        return np.prod([d ** -power + shift for d in rho])

    at = defl.at(x)
    assert at.factor == pytest.approx(M(x), rel=FORMULA_RTOL) and defl.factor(x) == at.factor
    h = 1e-6
    grad = np.array([(M(x + h * e) - M(x - h * e)) / (2 * h) for e in np.eye(n)])
    assert np.allclose(at.log_gradient(), grad / M(x), rtol=DIFFERENCE_RTOL, atol=0.0)
    assert np.array_equal(defl.log_gradient(x), at.log_gradient())


class _Quadratic:
    """DeflatedNewton's iteration on the scalar g(x) = x^2 - 1 (the pieces its solve reads)."""

    solve = DeflatedNewton.solve

    def __init__(self):
        self.P, self.system, self.evaluated = None, self, 0
        self.tr = type("Bounds", (), {"lbx": np.array([-10.0]), "ubx": np.array([10.0])})

    def residual(self, x):
        self.evaluated += 1
        return np.asarray(x, float) ** 2 - 1.0

    def jacobian(self, x, p):
        return sps.csc_matrix(2.0 * np.asarray(x, float).reshape(1, 1)), self.residual(x)


class _Counting(Deflation):
    def __init__(self, *args):
        super().__init__(*args)
        self.taken = 0

    def at(self, x):
        self.taken += 1
        return super().at(x)


def test_the_deflated_newton_takes_each_points_distances_once():
    newton, defl = _Quadratic(), _Counting(2.0, 1.0)
    defl.add([1.0])  # +1 known: deflated Newton from 0.9 goes to the other root, -1
    root, its, why = newton.solve([0.9], defl, 30)
    assert why == "converged" and abs(root[0] + 1.0) <= DEFLATED_TOL  # |x^2 - 1| ~ 2 |x + 1|
    # one residual per point (the start, each trial of the line search) and one per Jacobian (not
    # a point of its own): the operator taken once at each point, its factor and gradient from that
    assert defl.taken == newton.evaluated - its and its > 1


def test_factor_in_the_natural_order_is_the_determinant_of_numpy_and_of_colamd():
    rng = np.random.default_rng(5)
    n = 200
    A = sps.random(n, n, density=0.02, random_state=6, format="csc") + sps.diags(rng.uniform(1, 2, n) * rng.choice(
        [-1.0, 1.0], n))
    A = A.tocsc()
    sign, logdet = np.linalg.slogdet(A.toarray())
    nat = Factor(A, natural=True)
    assert nat.sign == int(sign) and nat.logabsdet == pytest.approx(logdet, abs=LOGDET_ABS)
    b = rng.standard_normal(n)
    x = superlu(A).solve(b)
    assert np.linalg.norm(A @ x - b) <= 1e-12 * np.linalg.norm(b)  # a backward-stable LU of a cond ~1e2 matrix
    prob = column(5.0)  # a collocation Jacobian at the straight state (index 2: det > 0 or < 0, not 0)
    res = prob.solve()
    J = prob.solver.newton.jacobian(res.raw["x"], prob.parameters())[0]
    nat, colamd = Factor(J, natural=True), Factor(J)
    assert nat.sign == colamd.sign and nat.logabsdet == pytest.approx(colamd.logabsdet, abs=LOGDET_ABS)


def test_starts_along_a_mode_end_at_the_first_new_branch_and_at_the_budget():
    c = 5.0
    prob = column(c)
    report = SearchReport()
    search = Search(prob, None, DeflationSettings.of(prob), report)
    assert search.accept(prob.solve(), "cold start", 0) == "new branch"
    root = search.branches[0]
    x, v = np.asarray(root.result.raw["x"], float), root.mode_vectors(prob)[0]
    assert search.along(x, v, "mode 0", 1) is True and len(search.branches) == 2
    th = np.abs(prob.samples(search.branches[1].result, 4001)["theta"]).max()
    assert min(abs(th - amplitude(c, k)) for k in (1, 2)) < AMPLITUDE_ABS  # a buckled state (k = 1, 2)
    assert report.starts[-1]["outcome"] == "new branch" and report.starts[-1]["start"].startswith("mode 0 x +")
    spent = len(report.starts)
    broke = Search(prob, None, DeflationSettings.of(prob, max_starts=spent), report)
    assert broke.along(x, v, "mode 0", -1) is None and len(report.starts) == spent


def test_a_second_load_path_run_solves_no_point_of_the_first_again(monkeypatch):
    """The column at c = 10 (index 3): its first pair is found on the load path alone, the others at
    the loads. With the Morse count made to read inconsistent, the path runs again for the crossings
    whose pairs were judged found at the loads (1 and 2, not 0 again), on the first run's points:
    each value of the first root's branch solved once, the branches those of one search."""
    expected, _ = column(10.0).solve_all()
    runs = []
    real_path, real_count = loaded._load_path, loaded.morse_count

    def spy(*args, **kw):
        runs.append(args[6] if len(args) > 6 else kw.get("only"))
        return real_path(*args, **kw)

    monkeypatch.setattr(loaded, "_load_path", spy)
    monkeypatch.setattr(loaded, "morse_count", lambda branches: {**real_count(branches), "consistent": False})
    branches, report = column(10.0).solve_all()
    assert runs == [{0}, {1, 2}]
    trunk = [e["load"] for e in report["load_path"] if e["start"] in ("cold start", "continue cold start")]
    assert len(trunk) == len(set(trunk)) == 7  # load_steps 8: the values 1/8 .. 7/8 below 1, each solved once
    assert sorted(b.index for b in branches) == [0, 0, 1, 1, 2, 2, 3]
    defl = Deflation(1.0, 0.0)
    for b in expected:
        defl.add(b.result.raw["x"])
    assert all(defl.nearest(b.result.raw["x"])[1] <= SAME_BRANCH for b in branches)
