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
(Sturm oscillation for (J1)) the index of the equilibrium is
    end angle prescribed (phi(L) = 0):   the number of zeros of phi in (0, L)
    end moment given (natural end):      the number of zeros of psi = C phi' in (0, L)
Nothing of the collocation Hessian, the KKT system or its inertia is used.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from ..models.base import consistent_z, sample_outputs

__all__ = ["jacobi_index", "JacobiNotApplicable"]


class JacobiNotApplicable(ValueError):
    pass


def _check(model):
    d = model.data
    if model.name != "planar" or not any(model.inext.values()) or d["boundary"]["closed"]:
        raise JacobiNotApplicable("needs a planar open birod with an inextensible sub-rod (alpha = 1)")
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
    k = 0 if end == "angle" else 1
    y = sol.y[k]
    S = out["S"][1:-1]
    idx = np.flatnonzero(np.sign(y[1:]) * np.sign(y[:-1]) < 0)
    return {"index": int(idx.size), "end": end, "zeros": [float(0.5 * (S[i] + S[i + 1])) for i in idx],
            "method": "Jacobi equation (conjugate points), scipy DOP853"}
