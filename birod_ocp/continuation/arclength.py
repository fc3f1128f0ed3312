"""Pseudo-arclength continuation: a second NLP built once from the same transcription.

Unknowns z = [V; q] (nv + 1): the scaled collocation unknowns V and the continuation parameter,
lam = lam_ref + scale q (scale = |to - from|, so q runs over [0, 1] on the sweep range).
Constraints (ng + 1):

    g(V, P(lam)) = 0                      the equilibrium system (bounds and objective kept)
    <z - z0, tau>_W - ds = 0              the arclength equation (Keller)

with z0 the last accepted point, tau its unit tangent and the weighted inner product
<a, b>_W = sum_i wv_i a_i b_i + a_q b_q. The weights wv_i = 1 / (nv max(1, r_i^2)), r_i = |dV_i/dq|
at the start of the sweep (`balance`), give an RMS norm in which an unknown that moves much
faster than the parameter (e.g. a force far above the model's nominal scale) counts only by its
relative change: the first tangent is balanced (|tau_q| >= 1/sqrt 2), so the arclength step stays
meaningful in the parameter, and a change of shape is never hidden behind a fast force. The
tangent solves the bordered system

    [ G_V    G_q ] tau = [0]      G_V = dg/dV, G_q = scale dg/dlam,  b = W tau_prev
    [ b^T     .  ]       [1]      (orientation: <tau, tau_prev>_W > 0),

whose determinant sign is the branch-point test: sign det = sign(det G_V) sign(tau_q) changes
at a simple branch point but not at a fold, where tau_q (d lam/ds) changes sign instead.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .linalg import Factor, bordered, null_vector

__all__ = ["ArclengthSystem"]


class ArclengthSystem:
    def __init__(self, path, lam_ref: float, scale: float):
        tr = path.tr
        self.path, self.lam_ref, self.scale = path, float(lam_ref), float(scale)
        self.nv, self.ng = tr.nv, tr.ng
        nv = tr.nv
        F = ca.Function("nlp_fg", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["f"], tr.nlp["g"]])
        V, q = ca.MX.sym("V", nv), ca.MX.sym("q")
        P0 = ca.MX.sym("P0", tr.bvp.np)
        z0, tau, ds = ca.MX.sym("z0", nv + 1), ca.MX.sym("tau", nv + 1), ca.MX.sym("ds")
        wv = ca.MX.sym("wv", nv)
        self.wv = np.full(nv, 1.0 / nv)
        i = path.index
        parts = [P0[j] for j in range(tr.bvp.np)]
        parts[i] = self.lam_ref + self.scale * q
        P = ca.vertcat(*parts)
        f, g = F(V, P)
        z = ca.vertcat(V, q)
        wt = ca.vertcat(wv * tau[:nv], tau[nv])  # elementwise
        g_aug = ca.vertcat(g, ca.dot(wt, z - z0) - ds)
        pp = ca.vertcat(P0, z0, tau, ds, wv)
        self.nlp = {"x": z, "p": pp, "f": f, "g": g_aug}
        # The arclength row is dense: automatic (forward, column-coloured) AD would need nv sweeps
        # for it, so the constraint Jacobian is assembled by hand from the sparse dg/d(V, P).
        Vo, Po = tr.nlp["x"], tr.nlp["p"]
        jac = ca.Function("jac_g_full", [Vo, Po], [ca.jacobian(tr.nlp["g"], Vo), ca.jacobian(tr.nlp["g"], Po)])
        JV, JP = jac(V, P)
        J = ca.vertcat(ca.horzcat(JV, self.scale * JP[:, i]), wt.T)
        jac_g = ca.Function("nlp_jac_g", [z, pp], [g_aug, J], ["x", "p"], ["g", "jac_g_x"])
        self.solver = path.problem.solver.warm_nlpsol(self.nlp, {"jac_g": jac_g})
        self.lbx, self.ubx = np.r_[tr.lbx, -np.inf], np.r_[tr.ubx, np.inf]
        self.lbg, self.ubg = np.r_[tr.lbg, 0.0], np.r_[tr.ubg, 0.0]

    # -- geometry of the (V, q) space -------------------------------------------------------------
    @property
    def w(self) -> np.ndarray:
        return np.r_[self.wv, 1.0]

    def restore_weights(self, wv) -> None:
        """The weights of a checkpointed sweep (its `balance` at the start), restored on resume."""
        self.wv = np.array(wv, float)

    def balance(self, x, lam: float) -> np.ndarray:
        """Set the weights wv from dV/dq = -G_V^{-1} G_q at (x, lam) (see the module doc)."""
        GV, Gl = self.path.jacobians(x, lam)
        dx = Factor(GV).solve(Gl * self.scale)
        r2 = dx**2 if np.all(np.isfinite(dx)) else np.ones(self.nv)
        self.wv = 1.0 / (self.nv * np.maximum(1.0, r2))
        return self.wv

    def z(self, x, lam: float) -> np.ndarray:
        return np.r_[np.asarray(x, float), (lam - self.lam_ref) / self.scale]

    def lam(self, z) -> float:
        return self.lam_ref + self.scale * float(z[-1])

    def inner(self, a, b) -> float:
        return float(np.sum(self.w * a * b))

    def norm(self, a) -> float:
        return float(np.sqrt(self.inner(a, a)))

    # -- solves -----------------------------------------------------------------------------------
    def solve(self, z0, tau, ds: float, raw: dict, z_pred=None, finish: bool = True):
        """Solve from z0 at arclength ds along tau; warm start: primal z_pred (default the linear
        predictor z0 + ds tau), duals of `raw`. Returns (SolveResult of the original NLP, lam)."""
        prob = self.path.problem
        z_pred = z0 + ds * tau if z_pred is None else z_pred
        p = np.r_[self.path.p_vector(self.lam_ref), z0, tau, ds, self.wv]
        lam_g0 = np.r_[raw["lam_g"], raw.get("lam_arc", 0.0)]
        t0 = time.perf_counter()
        sol = self.solver(x0=np.clip(z_pred, self.lbx, self.ubx), lam_x0=np.r_[raw["lam_x"], 0.0], lam_g0=lam_g0,
                          p=p, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        solve_s = time.perf_counter() - t0
        zs, lam_x, lam_g = (np.array(sol[k]).ravel() for k in ("x", "lam_x", "lam_g"))
        lam = self.lam(zs)
        res = prob.solver.make_result(self.path.p_vector(lam), zs[: self.nv], lam_x[: self.nv],
                                      lam_g[: self.ng], float(sol["f"]), self.solver.stats(), solve_s)
        res = prob.finish(res) if finish else res
        res = res.replace(raw={**res.raw, "lam_arc": float(lam_g[self.ng])})
        return res, lam

    def tangent(self, x, lam: float, border, factor: bool = False):
        """Unit tangent (nv + 1,) at the point (x, lam) with <tau, border>_W > 0, and the sign of
        the bordered determinant (the branch-point test); with factor=True also its LU."""
        GV, Gl = self.path.jacobians(x, lam)
        wb = self.w * border
        A = bordered(GV, Gl * self.scale, wb[: self.nv], float(wb[-1]))
        fac = Factor(A)
        rhs = np.zeros(self.nv + 1)
        rhs[-1] = 1.0
        t = fac.solve(rhs)
        if not np.all(np.isfinite(t)):
            return (None, 0, fac) if factor else (None, 0)
        tau = t / self.norm(t)
        return (tau, fac.sign, fac) if factor else (tau, fac.sign)

    def null_direction(self, x, lam: float, tau_old) -> np.ndarray:
        """At a branch point: the unit direction (phi, 0) of the null vector of G_V, made
        W-orthogonal to the old branch's tangent (the new branch's initial direction)."""
        GV, _ = self.path.jacobians(x, lam)
        phi = np.r_[null_vector(Factor(GV)), 0.0]
        d = phi - self.inner(phi, tau_old) * tau_old
        return d / self.norm(d)
