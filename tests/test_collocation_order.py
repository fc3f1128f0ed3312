"""The collocation core on BVP-DAEs with exact solutions: measured order of accuracy at mesh points
(Gauss-Legendre 2d, Radau 2d-1), honest failure, warm starts, error estimate sanity."""
import casadi as ca
import numpy as np
import pytest

from birod_ocp.colloc.bvp import BVP, Guess
from birod_ocp.colloc.scheme import SCHEMES, make_scheme
from birod_ocp.colloc.solve import Solver

from tolerances import ORDER_ABS


def nonlinear_dae():
    """Manufactured nonlinear BVP-DAE: y'' = 2 q^3 + m(s), 0 = q - y, Dirichlet ends, with m chosen
    so that y_e = sin(2s) + cos(3s)/2 is the exact solution (generic: no special error cancellation)."""
    s, x, z = ca.SX.sym("s"), ca.SX.sym("x", 2), ca.SX.sym("z", 1)
    w, p = ca.SX.sym("w", 0), ca.SX.sym("p", 0)
    xa, xb = ca.SX.sym("xa", 2), ca.SX.sym("xb", 2)
    ye = ca.sin(2 * s) + 0.5 * ca.cos(3 * s)
    m = ca.hessian(ye, s)[0] - 2 * ye**3
    exact = lambda s: np.sin(2 * s) + 0.5 * np.cos(3 * s)
    bvp = BVP(s=s, x=x, z=z, w=w, p=p, f=ca.vertcat(x[1], 2 * z[0] ** 3 + m), h=z[0] - x[0], xa=xa, xb=xb,
              r=ca.vertcat(xa[0] - exact(0.0), xb[0] - exact(1.0)), x_names=("y", "v"), z_names=("q",))
    guess = Guess(x=lambda s: np.vstack([exact(0) + (exact(1) - exact(0)) * s, 0 * s]),
                  z=lambda s: exact(0) + (exact(1) - exact(0)) * s)
    return bvp, guess, exact


def oscillator(k=3.0):
    """y'' = -k^2 y with an unknown constant c = y'(0) (w) and parameter k (p); y = sin(k s)."""
    s, x = ca.SX.sym("s"), ca.SX.sym("x", 2)
    z, w, p = ca.SX.sym("z", 0), ca.SX.sym("w", 1), ca.SX.sym("p", 1)
    xa, xb = ca.SX.sym("xa", 2), ca.SX.sym("xb", 2)
    bvp = BVP(s=s, x=x, z=z, w=w, p=p, f=ca.vertcat(x[1], -p[0] ** 2 * x[0]), h=ca.SX(0, 1), xa=xa, xb=xb,
              r=ca.vertcat(xa[0], xa[1] - w[0], xb[0] - ca.sin(p[0])), x_names=("y", "v"), w_names=("c",),
              p_names=("k",))
    return bvp, Guess(), (lambda s: np.sin(k * s))


def mesh_error(bvp, guess, exact, scheme, N, p=None):
    solver = Solver(bvp, scheme, np.linspace(0, 1, N + 1), tolerance=1e-13)
    res = solver.solve(p, guess)
    assert res.success, res.message
    m = np.linspace(0, 1, N + 1)
    return np.abs(res.trajectory.x(m)[0] - exact(m)).max(), res


CASES = [("legendre", 1, (8, 16, 32)), ("legendre", 2, (4, 8, 16)), ("legendre", 3, (2, 4, 8)),
         ("radau", 1, (32, 64, 128)), ("radau", 2, (8, 16, 32)), ("radau", 3, (4, 8, 16)),
         ("radau", 4, (2, 4, 8)), ("legendre", 4, (2, 4, 8))]


@pytest.mark.parametrize("name,degree,Ns", CASES)
def test_measured_order_matches_declared(name, degree, Ns):
    scheme = make_scheme(name, degree)
    bvp, guess, exact = nonlinear_dae()
    errs = [mesh_error(bvp, guess, exact, scheme, N)[0] for N in Ns]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert abs(orders[-1] - scheme.order) < ORDER_ABS, (errs, orders)


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_order_with_unknown_constant_and_parameter(name):
    scheme = make_scheme(name, 2)
    bvp, guess, exact = oscillator()
    # Radau's error on this oscillator reaches its asymptotic order only past N ~ 64
    Ns = (16, 32) if name == "legendre" else (64, 128)
    errs = [mesh_error(bvp, guess, exact, scheme, N, p=[3.0])[0] for N in Ns]
    assert abs(np.log2(errs[0] / errs[1]) - scheme.order) < ORDER_ABS, errs


def test_tableau_invariants():
    for name in SCHEMES:
        for d in range(1, 10):
            sc = make_scheme(name, d)
            assert abs(sc.B.sum() - 1) < 1e-12
            # quadrature exact for polynomials up to degree order-1
            for k in range(sc.order):
                assert abs(sc.B @ sc.tau**k - 1 / (k + 1)) < 1e-11
    with pytest.raises(ValueError):
        make_scheme("legendre", 10)
    with pytest.raises(ValueError):
        make_scheme("chebyshev", 3)


def test_forced_failure_is_not_success():
    bvp, guess, _ = nonlinear_dae()
    solver = Solver(bvp, make_scheme("legendre", 3), np.linspace(0, 1, 9), max_iter=1)
    res = solver.solve(None, guess)
    assert not res.success
    assert res.status == "max_iter"
    assert "max_iter" in res.message


def test_warm_start_and_reuse():
    bvp, guess, exact = oscillator()
    solver = Solver(bvp, make_scheme("legendre", 3), np.linspace(0, 1, 21), tolerance=1e-12)
    r1 = solver.solve([3.0], guess)
    r2 = solver.solve([3.0], r1)  # same parameters, primal-dual warm start
    assert r2.success and r2.warm_started and r2.iterations <= 1
    r3 = solver.solve([3.1], r1)  # new parameter, no rebuild, warm start
    cold = solver.solve([3.1], guess)
    assert r3.success and cold.success and r3.iterations <= cold.iterations
    m = np.linspace(0, 1, 21)
    # same discretisation: warm and cold solutions agree to the solver tolerance
    assert np.abs(r3.trajectory.x(m)[0] - cold.trajectory.x(m)[0]).max() < 1e-10
    # and both approximate sin(3.1 s): degree-3 Gauss error ~ C h^6 with h = 1/20 (measured 1e-8)
    assert np.abs(r3.trajectory.x(m)[0] - np.sin(3.1 * m)).max() < 1e-7


def test_nan_guess_fails_cleanly_and_solver_stays_usable():
    bvp, guess, exact = nonlinear_dae()
    solver = Solver(bvp, make_scheme("radau", 3), np.linspace(0, 1, 11))
    bad = solver.solve(None, Guess(x=np.nan))
    assert not bad.success and bad.status == "invalid_guess"
    good = solver.solve(None, guess)
    assert good.success


def test_error_estimate_decreases_with_refinement():
    bvp, guess, exact = nonlinear_dae()
    ests = []
    for N in (4, 8, 16):
        err, res = mesh_error(bvp, guess, exact, make_scheme("radau", 2), N)
        ests.append(res.error_estimate)
        assert res.error_estimate >= 0.1 * err  # not an underestimate of the mesh-point error
    assert ests[0] > ests[1] > ests[2]


def test_nlp_size_formula():
    bvp, guess, _ = nonlinear_dae()
    for name in SCHEMES:
        sc = make_scheme(name, 3)
        solver = Solver(bvp, sc, np.linspace(0, 1, 6))
        N, d, nx, nz = 5, 3, 2, 1
        assert solver.size["variables"] == N * (nx * (d + 1) + nz * d) + nx
        assert solver.size["constraints"] == N * (nx * d + nz * d + nx) + 2


def test_objective_and_path_inequality_design():
    """Design: x' = w (w an unknown constant), x(0) = 0; minimise (x(1) - 1)^2 + 0.1 w^2 + int_0^1 0 ds.
    Unconstrained optimum w = 1/1.1; with the path constraint x(s) <= 0.5 it is w = 0.5."""
    s, x, z = ca.SX.sym("s"), ca.SX.sym("x", 1), ca.SX.sym("z", 0)
    w, p = ca.SX.sym("w", 1), ca.SX.sym("p", 0)
    xa, xb = ca.SX.sym("xa", 1), ca.SX.sym("xb", 1)
    common = dict(s=s, x=x, z=z, w=w, p=p, f=w, h=ca.SX(0, 1), xa=xa, xb=xb, r=xa[0], x_names=("x",),
                  w_names=("w",), terminal=(xb[0] - 1) ** 2 + 0.1 * w[0] ** 2, quad=0 * x[0])
    free = Solver(BVP(**common), make_scheme("radau", 2), np.linspace(0, 1, 5), tolerance=1e-10).solve()
    assert free.success and free.trajectory["w"] == pytest.approx(1 / 1.1, rel=1e-8)
    capped = Solver(BVP(**common, c=x, c_ub=[0.5]), make_scheme("radau", 2), np.linspace(0, 1, 5),
                    tolerance=1e-10).solve()
    assert capped.success and capped.trajectory["w"] == pytest.approx(0.5, rel=1e-6)  # IPOPT's mu -> 0
