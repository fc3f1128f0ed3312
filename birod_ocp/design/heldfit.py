"""The first stage of a fit with unknown positions (issue 24): Gauss-Newton steps on the design
values with every point held at its start position, on the forward problem alone (no NLP).

The start's shape may be far from the data's, so projecting the points on it misplaces them (and
their intervals, design/dataterm.py): the design values are first moved with the positions held
at the data's chord length (dataterm.start_positions). There the weighted residuals are linear in
the collocation unknowns, r = A V - b (the collocation polynomials at known positions), and on the
equilibrium g(V, v) = 0 their derivative along the manifold is

    J = A dV/dv,   dV/dv = -G_V^-1 G_v     (uncertainty.manifold_tangent: the forward Newton's own
                                            LU at its converged point where it kept one, else one
                                            sparse LU; one solve per design value, as the covariance)

a Levenberg-Marquardt step dv = -(J^T J + lam diag J^T J)^-1 J^T r (clipped to the bounds; lam
raised tenfold while chi^2 grows), then a forward solve warm from the last (`damped_step`, the
reduced route's step too, design/reduced_fit.py). GN_STEPS steps at the
chord positions, then PROJECTED steps each from the points projected on the last equilibrium (an
alternating orthogonal-distance fit); the positions projected on the final shape, one NLP with
them free is built (design/fitting.py). Applies to point terms without a rigid motion whose
centreline coordinates are states (else fitting.py's first stage is an NLP with the positions held).
"""
from __future__ import annotations

import logging
import time

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..continuation.linalg import to_matrix
from .dataterm import (DENSE, lagrange_weights, nearest, node_values, reference_sigma, start_positions,
                       unknown_positions, weights)
from .sample import OutputSampler
from .uncertainty import lm_step, manifold_tangent

__all__ = ["HeldStage", "held_applicable", "GN_STEPS", "PROJECTED"]
log = logging.getLogger(__name__)
# the 200-point benchmark (tests/test_fit.py's strip, 16 segments; its optimum chi^2 192): 8.9e6 at the start,
# 2.8e5 after the held step, then 526, 227, 206 after the projected ones; the one NLP then took 8-9 IPOPT
# iterations to the two-NLP fit's optimum (chi^2 to 1e-8). A second held step sent the tip's segments to
# their bounds (the chord misplaces the tip's points) and the NLP took 13, to an optimum 0.01-0.07 SE off
GN_STEPS = 1
PROJECTED = 3   # then steps each from the positions projected on the last equilibrium
SETTLED = 1e-2     # steps stop once chi^2 falls by less than this fraction
HALVINGS = 3       # a step that raises chi^2 is damped (tenfold) at most this many times
DAMPING = 1e-3     # Levenberg-Marquardt: the first damping of every step, times diag(J^T J)
REJECTED = 1e-3    # a rejected trial raises the damping to at least this, else tenfold (damped_step)


def held_applicable(problem, objective, sets) -> bool:
    """Whether every data term is a point term without a rigid motion on a centreline of states."""
    names = tuple(problem.model.bvp_cached.x_names)
    return all(t["quantity"] is None and not t["rigid"] and all(c in names for c in problem.spec.centrelines[t["rod"]])
               for (_, t), _ in zip(objective, sets))


class HeldStage:
    """The residuals of a fit's data terms (`objective`, their data `sets`) on `problem` at held
    positions, its design unknowns `slots` (design/nlp.py), from the start equilibrium `fwd`."""

    def __init__(self, problem, objective, sets, slots, fwd):
        self.problem, self.slots, self.tr = problem, slots, problem.solver.tr
        self.sampler = OutputSampler(problem)
        V = ca.MX.sym("V", self.tr.nv)
        names = tuple(problem.model.bvp_cached.x_names)
        # per term: key path, unknown, state rows, points (m, k), w (m,), the held sigma (m,), d nodes / dV per
        # coordinate, the Lagrange weights (m, nodes) at sigma
        self.terms = []
        for (at, t), d in zip(objective, sets):
            comps = problem.spec.centrelines[t["rod"]]
            rows = [names.index(c) for c in comps]
            unknown = unknown_positions(t, d)
            if unknown:
                curve = lambda s, rows=rows: np.asarray(fwd.trajectory.x(np.asarray(s, float)), float)[rows]
                sig = np.clip(np.maximum.accumulate(start_positions(d.values, curve, False)[0]), 0.0, 1.0)
            else:
                sig = reference_sigma(problem, t["rod"], d)
            Q = node_values(self.sampler, V, ca.MX(0, 1), comps)                 # (k, nodes), linear in V
            B = sp.csr_matrix(ca.Function("nodes", [V], [ca.jacobian(ca.vec(Q), V)])(np.zeros(self.tr.nv)).sparse())
            k = len(comps)
            self.terms.append([at, unknown, rows, d.values, weights(d)[0], sig, [B[c::k] for c in range(k)],
                               self._weights_t(sig)])
        self.index = [problem.parameter_names.index(n) for n, *_ in slots]
        self.lo = np.array([v.lower for _, v, *_ in slots])
        self.hi = np.array([v.upper for _, v, *_ in slots])

    def _p(self, vals):
        return {n: float(v) for (n, *_), v in zip(self.slots, vals)}

    def _weights_t(self, sig):
        return lagrange_weights(self.sampler, sig).T.tocsr()

    def residual(self, fwd, jacobian: bool = False):
        """(r, dr/dV or None): the weighted residuals at the held positions on the equilibrium fwd."""
        V = fwd.raw["x"]
        rs, As = [], []
        for _, _, _, pts, w, _, Bs, WT in self.terms:
            for c, Bc in enumerate(Bs):
                rs.append((WT @ (Bc @ V) - pts[:, c]) / w)
                if jacobian:
                    As.append(sp.diags(1.0 / w) @ (WT @ Bc))
        return np.concatenate(rs), (sp.vstack(As).tocsr() if jacobian else None)

    def dV(self, vals, fwd) -> np.ndarray:
        """dV/dv (nv, nq) at the equilibrium fwd of the design values `vals` (uncertainty.manifold_tangent):
        by the forward Newton's own LU where its solve(keep_factor=True) converged at fwd, else one here."""
        V, P = fwd.raw["x"], self.problem.parameters(self._p(vals))
        GV, GP = self.tr.equality_jacobian()(V, P)
        newton = self.problem.solver.newton
        kept = newton.factor_at(V, P) if newton is not None else None     # (G_V, its SuperLU) or None
        return manifold_tangent(GV, to_matrix(GP)[:, self.index], kept[1] if kept is not None else None)

    def jacobian(self, vals, fwd) -> tuple[np.ndarray, np.ndarray]:
        """(r (n,), J (n, nq)): the residuals at the held positions on the equilibrium `fwd` at the
        design values `vals`, and their derivative along the manifold (module doc)."""
        r, A = self.residual(fwd, jacobian=True)
        return r, A @ self.dV(vals, fwd)

    def damped_step(self, vals, fwd, J, r, chi2: float, lam: float, tries: int, evaluate) -> tuple:
        """One Levenberg-Marquardt step of the fit (the held stage's and the reduced route's): from the
        design values `vals` at their equilibrium `fwd`, with the residuals r and their Jacobian J
        there, the step lm_step(J, r, lam) clipped to the bounds, a warm forward solve (keeping its LU:
        the next dV's), accepted if evaluate(trial) -> (r2, extra) lowers chi^2 below `chi2`; else the
        damping raised (to at least REJECTED, else tenfold), `tries` trials at most. Returns
        ((values, forward, r2, extra) or None, the damping of the last trial)."""
        for _ in range(tries):
            new = np.clip(vals + lm_step(J, r, lam), self.lo, self.hi)  # no LinAlgError for a column the data ignore
            # the built NLP's own Newton (its scaling: dV, the node matrices), finished by the caller
            trial = self.problem.solver.solve(self.problem.parameters(self._p(new)), fwd, keep_factor=True)
            if trial.success:
                r2, extra = evaluate(trial)
                if r2 @ r2 < chi2:
                    return (new, trial, r2, extra), lam
            lam = max(10 * lam, REJECTED)
        return None, lam

    def run(self, vals, fwd, steps: int = GN_STEPS, projected: int = PROJECTED) -> tuple:
        """(values, forward solve there, chi^2 per step, seconds): up to `steps` Gauss-Newton steps
        from the design values `vals` at the equilibrium `fwd` at the start positions, then up to
        `projected` steps each from the positions projected on the last equilibrium (module doc)."""
        t0 = time.perf_counter()
        vals = np.asarray(vals, float)
        r = self.residual(fwd)[0]
        history = [float(r @ r)]
        for k in range(steps + projected):
            if k >= steps:
                self.project(fwd)
            r, J = self.jacobian(vals, fwd)
            history[-1] = float(r @ r)
            out, _ = self.damped_step(vals, fwd, J, r, history[-1], DAMPING, HALVINGS + 1,
                                      lambda trial: (self.residual(trial)[0], None))
            if out is None:
                log.info("fit: Gauss-Newton at held positions stopped: no step lowers chi^2")
                if k < steps:
                    continue
                break
            vals, fwd, r, _ = out
            c = float(r @ r)
            settled = history[-1] - c < SETTLED * history[-1]
            history.append(c)
            if settled and k >= steps:
                break
        return vals, fwd, history, time.perf_counter() - t0

    def project(self, fwd) -> tuple[dict, np.ndarray]:
        """({term: positions}, the extra unknowns): each unknown-position term's points projected
        on the equilibrium `fwd`'s centreline (sampled at DENSE sigma), monotone in file order;
        they become the held positions."""
        dense = np.linspace(0.0, 1.0, DENSE)
        X = np.asarray(fwd.trajectory.x(dense), float)
        assign, extra = {}, []
        for term in self.terms:
            at, unknown, rows, pts = term[:4]
            if unknown:
                sig = nearest(pts, X[rows].T, dense, monotone=True)[0]
                term[5], term[7] = sig, self._weights_t(sig)
                assign[at] = sig
                extra.append(sig)
        return assign, np.concatenate(extra) if extra else np.zeros(0)
