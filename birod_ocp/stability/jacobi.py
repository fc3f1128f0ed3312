"""A second, independent route to the index: conjugate points of the Jacobi equation for
inextensible planar birods with a clamped start and a loaded end (dead end force given).

With alpha = 1 the configuration is theta(S) alone (r = r(0) + int t dS, t = (cos, sin) theta),
and the total energy is E = int W(theta') dS - F . r(L) - int f . r dS (+ linear moment terms). Its
second variation about an equilibrium, for delta theta(0) = 0, is

    d2E = int_0^L ( C phi'^2 + N3 phi^2 ) dS,   C = d2W/du2^2 (= dM2/du2),  N3 = n . t,   (J1)

n the internal force (n' = -f; -F . d2r(L) - int f . d2r = int n . t phi^2). Its Jacobi equation
(C phi')' = N3 phi, phi(0) = 0, (C phi')(0) = 1, written as the first-order system
    phi' = psi / C,   psi' = N3 phi                                                   (J2)
is integrated by scipy's adaptive RK (DOP853) on the solved N3(S), C(S). By the Morse index theorem
(Sturm oscillation for (J1)) the index of the equilibrium is the number of eigenvalue levels the Prufer angle of
(phi, psi) passes on (0, L) (sturm_count):
    end angle prescribed (phi(L) = 0):   the number z of zeros of phi in (0, L)
    end moment given (natural end):      z, + 1 if phi(L) psi(L) < 0
Nothing of the collocation Hessian, the KKT system or its inertia is used.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from ..models import registry
from ..models.base import consistent_z, sample_outputs

__all__ = ["jacobi_index", "reduced_index", "JacobiNotApplicable"]


class JacobiNotApplicable(ValueError):
    pass


def _check(model):
    d = model.data
    if not registry.spec(model.name).jacobi or not any(model.inext.values()) or d["boundary"]["closed"]:
        raise JacobiNotApplicable("needs an open birod of a model whose configuration is one tangent angle "
                                  "(ModelSpec.jacobi: planar) with an inextensible sub-rod (alpha = 1)")
    st, en = d["boundary"]["start"], d["boundary"]["end"]
    if "position" not in st or "angle" not in st:
        raise JacobiNotApplicable("needs a clamped start (position and angle)")
    if en.get("force") is None:
        raise JacobiNotApplicable("needs a dead force at the end (a free end position)")
    return "angle" if "angle" in en else "moment"


def jacobi_index(problem, result, samples: int = 2001) -> dict:
    """{'index', 'end': 'angle' | 'moment', 'zeros': [S of each conjugate / focal point]}."""
    model = problem.model
    end = _check(model)
    b = model.B
    u2 = dict(b.z)["u2"]
    C_expr = ca.hessian(b.post["energy_density"], u2)[0]  # d2W/du2^2 per unit S
    args = [ca.vertcat(*[v for _, v in g]) if g else ca.SX(0, 1) for g in (b.x, b.z, b.w, b.p)] + [b.s]
    Cf = ca.Function("C", args, [C_expr])
    sig = np.linspace(0.0, 1.0, samples)
    out = sample_outputs(model, result, sig)
    tr = result.trajectory
    Z = consistent_z(model.bvp_cached, tr, result.p, sig)
    W = np.tile(np.asarray(tr.w, float).reshape(-1, 1), (1, sig.size))
    P = np.tile(np.asarray(result.p, float).reshape(-1, 1), (1, sig.size))
    C = np.array(Cf.map(sig.size)(tr.x(sig), Z, W, P, sig)).ravel()
    J, N3 = out["dS_dsigma"], out["N3"]
    Ci = lambda s: np.interp(s, sig, C)
    Ji = lambda s: np.interp(s, sig, J)
    Ni = lambda s: np.interp(s, sig, N3)

    def rhs(s, y):  # (J2) in sigma: d/dsigma = J d/dS
        return [Ji(s) * y[1] / Ci(s), Ji(s) * Ni(s) * y[0]]

    sol = solve_ivp(rhs, (0.0, 1.0), [0.0, 1.0], method="DOP853", t_eval=sig[1:-1], rtol=1e-10, atol=1e-12,
                    max_step=1.0 / samples * 4)
    S = out["S"][1:-1]
    idx, index = sturm_count(sol.y[0], sol.y[1], natural_end=(end == "moment"))
    return {"index": index, "end": end, "zeros": [float(0.5 * (S[i] + S[i + 1])) for i in idx],
            "method": "Jacobi equation (conjugate points), scipy DOP853"}


def sturm_count(phi, psi, natural_end: bool):
    """(indices of the zeros of phi, index) from a Jacobi field sampled on (0, L) (phi, psi arrays,
    psi = C phi' + ...). The Prufer angle of (phi, psi) crosses the levels k pi (zeros of phi)
    upwards only (phi' = psi / C there, C > 0), so after z zeros it lies in (z pi, (z + 1) pi).
    A prescribed end (phi(L) = 0) counts the levels k pi passed: z. A natural end (psi(L) = 0)
    counts the levels pi/2 + k pi passed: z, plus one when the angle lies beyond z pi + pi/2, i.e.
    when phi(L) psi(L) < 0 (valid for both a prescribed start, angle 0, and a natural start, pi/2)."""
    idx = np.flatnonzero(np.sign(phi[1:]) * np.sign(phi[:-1]) < 0)
    index = idx.size + (1 if natural_end and phi[-1] * psi[-1] < 0 else 0)
    return idx, int(index)


def reduced_index(problem, result, samples: int = 4001) -> dict:
    """The index of an unloaded free-free homogeneous 3D birod's equilibrium from the reduced
    one-dimensional functional of Sec. 7.3, int_0^L0 L(theta, theta') ds0 (L = min over U of the
    sub-rods' energy + glue, models.homogeneous.reduced_lagrangian; the configuration of a
    free-free birod of inextensible rods is theta(s0) and U(s0) up to a rigid motion, and U is
    minimised out exactly). Second variation int L_oo phi'^2 + 2 L_to phi phi' + L_tt phi^2 with
    natural (free) ends; Jacobi fields psi = L_oo phi' + L_to phi:
        phi' = (psi - L_to phi) / L_oo,   psi' = L_to phi' + L_tt phi,   phi(0) = 1, psi(0) = 0,
    and the index is the number of Neumann levels pi/2 + k pi the Prufer angle of (phi, psi) passes
    on (0, L0) (sturm_count)."""
    from ..models.homogeneous import check_enumerable

    model = problem.model
    Lf = check_enumerable(model)   # refuses what Sec. 7 does not cover
    th, om = ca.SX.sym("th"), ca.SX.sym("om")
    L = Lf(th, om)[0]
    Lo = ca.jacobian(L, om)
    D = ca.Function("D", [th, om], [ca.jacobian(Lo, om), ca.jacobian(Lo, th), ca.hessian(L, th)[0]])
    sig = np.linspace(0.0, 1.0, samples)
    out = problem.samples(result, samples)
    Loo, Lto, Ltt = (np.array(v).ravel() for v in D.map(samples)(out["theta"], out["omega"]))
    L0 = model.L0m
    Loo_, Lto_, Ltt_ = (CubicSpline(sig, a) for a in (Loo, Lto, Ltt))  # O(h^4) coefficients

    def rhs(s, y):  # d/dsigma = L0 d/ds0
        dphi = (y[1] - Lto_(s) * y[0]) / Loo_(s)
        return [L0 * dphi, L0 * (Lto_(s) * dphi + Ltt_(s) * y[0])]

    sol = solve_ivp(rhs, (0.0, 1.0), [1.0, 0.0], method="DOP853", t_eval=sig[1:-1], rtol=1e-10, atol=1e-12,
                    max_step=4.0 / samples)
    idx, index = sturm_count(sol.y[0], sol.y[1], natural_end=True)
    return {"index": index, "zeros_s0": [float(L0 * sig[1:-1][i]) for i in idx],
            "method": "reduced functional int L(theta, theta') (Sec. 7.3), Jacobi fields, scipy DOP853"}
