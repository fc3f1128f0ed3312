"""Tolerances in one place, each justified.

SOLVE_TOL: the scenes' solve.tolerance; IPOPT plus our residual check drive the dimensionless
    residuals below it, and square Newton systems usually end near 1e-14.
CLOSED_FORM_RTOL: a converged collocation solution of a problem whose exact solution is
    constant or polynomial along the rod (uniform line birods) is exact up to the solver
    tolerance; 1e-8 leaves two orders of margin over SOLVE_TOL-level residuals amplified by
    condition numbers ~1e2 of the small systems.
QUADRATURE_RTOL: non-uniform reference states against scipy.integrate.quad (epsrel 1e-12) of
    pointwise brentq roots: the collocation error at 40 intervals, degree 4 is ~1e-12 for these
    smooth profiles (order 8); 1e-8 is loose enough to be robust and tight enough to catch a
    wrong formula (errors of O(1e-2) or more).
ORDER_ABS: measured convergence orders from two-level fits deviate from the declared order by
    pre-asymptotic terms; 0.35 separates order p from p +- 1 without flakiness.
"""
SOLVE_TOL = 1e-10
CLOSED_FORM_RTOL = 1e-8
QUADRATURE_RTOL = 1e-8
ORDER_ABS = 0.35
