"""The reduced route of a fit (issue 24): Levenberg-Marquardt on the design values alone, the
equilibrium solved by the forward Newton, the unknown positions by orthogonal projection (no NLP).

A fit is a nonlinear least-squares problem min chi^2(v, sigma) = |r|^2 on the equilibrium manifold
g(V, v) = 0. Where no design constraint exists (no constraint rows, no max_jump) and every data
term is a point term without a rigid motion on a centreline of states (heldfit.held_applicable),
its standard solver is Gauss-Newton on the reduced problem:

    r(v) = (c(sigma; V(v)) - p) / w,   J = dr/dV dV/dv,   dV/dv = -G_V^-1 G_v   (the implicit
    function: one sparse LU of the forward Newton matrix, one solve per design value; the
    covariance's reduced Jacobian, design/fitting.py)

Unknown positions by variable projection (Golub-Pereyra; orthogonal distance regression, Boggs-
Rogers): sigma_k(v) = the orthogonal projection of point k on the curve of V(v) (the curve on
[0, 1] sampled at SAMPLES points per interval, then Gauss-Newton on sigma in the collocation
polynomial of the point's interval). There r_k is normal to the curve (c' . r_k = 0), so the gradient of the
projected chi^2(v) = min_sigma chi^2 is J^T r (the envelope theorem) and its Gauss-Newton matrix
is J_n^T J_n with J_n = (I - t t^T) J the normal component (t the unit tangent): the Schur
complement of the full problem's (v, sigma) Gauss-Newton matrix, so (J_n^T J_n)^-1 is the design
values' block of the full covariance. A point projecting on an end of the rod (sigma = 0 or 1, its
bound active as in the NLP) keeps its whole residual row (its sigma does not move with v).

Steps dv = -(J_n^T J_n + lam D)^-1 J_n^T r (D = diag J_n^T J_n; `step`), clipped to the bounds, a
forward solve warm from the last; lam starts at 0 (Gauss-Newton), / 10 on a step that lowers chi^2
(to 0 below MIN_DAMPING), raised to REJECTED then x 10 (HALVINGS times at most) on one that does
not. Converged when the Gauss-Newton step is below STEP_SE standard errors in every identifiable
direction (|J^T r| in the covariance's metric: the optimum's own accuracy scale); success also
needs every design value inside its bounds and the positions monotone along the rod (the NLP's rows
sigma_k+1 >= sigma_k inactive): then it is the NLP's optimum, its KKT point with no active row.
Otherwise (not converged, a bound, non-monotone) fitting.py falls back to the
IPOPT NLP from the last iterate. The verification is the NLP route's: fitted.yaml built and solved
cold reproduces the equilibrium and the data terms.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..colloc.scheme import lagrange_basis
from .dataterm import build_data_term, intervals_of, nearest
from .assigned import STEP_SE
from .nlp import REPRODUCE, DesignRun
from .uncertainty import IDENTIFIABLE, lm_step

__all__ = ["ReducedFit", "ReducedOutcome", "ReducedResiduals", "reduced_refusal", "STEP_SE"]
log = logging.getLogger(__name__)
MAX_STEPS = 15      # Levenberg-Marquardt steps at most (the 200-point benchmark: 5), then the NLP
HALVINGS = 4        # a step that raises chi^2 is damped (tenfold) at most this many times
# the damping, times diag(J^T J): none at first (Gauss-Newton); a rejected step raises it to REJECTED (heldfit's
# damped_step, the one Levenberg-Marquardt step of both), then tenfold;
# an accepted one lowers it tenfold, to none below MIN_DAMPING. The 200-point benchmark (16 segments, ill-conditioned:
# a damping slows every step) with a damping kept at 1e-3 did not converge in 15 steps, at 1e-5 took 5 (given
# positions; 7 with unknown ones), with none 4 (3)
DAMPING = 0.0
MIN_DAMPING = 1e-6
SAMPLES = 8         # a projection starts at the nearest of SAMPLES points per interval on the curve (a cubic on
                    # 1/N of the rod: its nearest point is within 1/SAMPLES of an interval of the nearest sample)
PROJECT_STEPS = 8    # Gauss-Newton steps of each point's projection on its interval's polynomial
PROJECT_TOL = 1e-13  # ... until |d sigma| is below this (sigma in [0, 1]: rounding)
AT_BOUND = 1e-9      # a design value within this fraction of its range of a bound is at it


def reduced_refusal(spec, profile, applicable: bool) -> str | None:
    """None if the reduced route applies to the fit (module doc), else why not (fit.json);
    applicable: heldfit.held_applicable of its data terms."""
    if profile is not None:
        return "a profile likelihood (its re-optimisations are NLPs with one variable held)"
    if spec.constraints or any(v.max_jump is not None for v in spec.variables):
        return "design constraints"
    if not applicable:
        return "a rigid motion, a measured quantity or a centreline that is not the states"
    return None


def interval_weights(mesh: np.ndarray, nodes: np.ndarray, sig: np.ndarray) -> tuple:
    """(cols (m, d+1), L (m, d+1), dL (m, d+1)): point k's interval's node indices among the N (d+1)
    state nodes, the Lagrange weights at sigma_k (dataterm.lagrange_weights) and their sigma-
    derivatives: the curve of node values Q (N (d+1),) at sigma_k is L_k . Q[cols_k], its tangent
    dL_k . Q[cols_k]."""
    n = len(nodes)
    iv = intervals_of(mesh, sig)
    h = np.diff(mesh)[iv]
    L, dL = lagrange_basis(nodes, (sig - mesh[iv]) / h)                 # (d+1, m)
    return iv[:, None] * n + np.arange(n), L.T, (dL / h).T


def at_points(Q: np.ndarray, cols: np.ndarray, L: np.ndarray) -> np.ndarray:
    """(m, ...) the node values Q (nodes, ...) interpolated at the points of (cols, L) (interval_weights)."""
    return np.einsum("mj,mj...->m...", L, Q[cols])


@dataclass
class TermState:
    """One data term at an equilibrium: positions sigma (m,), curve points c and tangents dc
    (m, k), weighted residuals r (m, k), the interpolation W = (cols, L) (interval_weights) and
    whether sigma is at an end."""
    sig: np.ndarray
    c: np.ndarray
    dc: np.ndarray
    r: np.ndarray
    W: tuple
    end: np.ndarray


@dataclass
class ReducedOutcome:
    """The Levenberg-Marquardt run: success (converged, inside the bounds, monotone), why not,
    the last accepted values and equilibrium, chi^2 per step, the steps, the Gauss-Newton step in
    standard errors and the scaled gradient max_j |J_j^T r| / (|J_j| |r|) at the last point."""
    success: bool
    why: str
    values: np.ndarray
    forward: object
    history: list
    steps: int
    step_se: float
    gradient: float
    seconds: float
    states: list = field(default_factory=list, repr=False)
    dV: np.ndarray | None = field(default=None, repr=False)


class ReducedFit:
    """The reduced fit of `problem`'s data terms (`objective`, their data `sets`) over the design
    unknowns `slots` ((name, variable, scale kind, scale), DesignNLP's); `stage` the fit's
    HeldStage (design/heldfit.py: its node matrices, points and weights). After `run`, `result`
    makes the fit's DesignRun, and `data` / `residuals` are what design/fit_report.py reads of an
    NLP (the data terms built at the fitted positions, the residuals' Function)."""

    def __init__(self, stage, problem, objective, sets, slots):
        self.stage, self.problem, self.objective, self.sets = stage, problem, objective, sets
        self.tr = problem.solver.tr
        self.slots, self.nq, self.ne = slots, len(slots), 0
        self.mesh, self.nodes = self.tr.mesh, problem.scheme.nodes
        h = np.diff(self.mesh)
        self.dense = np.append((self.mesh[:-1, None] + h[:, None] * np.arange(SAMPLES)[None, :] / SAMPLES).ravel(), 1.0)
        self.W_dense = interval_weights(self.mesh, self.nodes, self.dense)[:2]
        self.lo, self.hi = stage.lo, stage.hi
        self.data, self.residuals = [], None

    # -- values (DesignNLP's scaling: the unknowns' x = [V, q, a] of fit_report) -------------------
    def to_scaled(self, vals) -> np.ndarray:
        return np.array([np.log(v) if kind == "log" else v / sc for v, (_, _, kind, sc) in zip(vals, self.slots)])

    def from_scaled(self, q) -> np.ndarray:
        return np.array([np.exp(x) if kind == "log" else sc * x for x, (_, _, kind, sc) in zip(q, self.slots)])

    def p_of(self, vals) -> dict:
        return {name: float(x) for (name, *_), x in zip(self.slots, vals)}

    # -- residuals at an equilibrium ---------------------------------------------------------
    def states(self, fwd) -> list:
        """Per data term its TermState on the equilibrium fwd: given positions as given, unknown
        ones projected (module doc)."""
        V = fwd.raw["x"]
        out = []
        for _, unknown, _, pts, w, sig, Bs, _ in self.stage.terms:
            Q = np.array([Bc @ V for Bc in Bs]).T                             # (nodes, k)
            if unknown:
                sig = nearest(pts, at_points(Q, *self.W_dense), self.dense)[0]   # then Gauss-Newton on sigma
                for _ in range(PROJECT_STEPS):
                    cols, L, dL = interval_weights(self.mesh, self.nodes, sig)
                    c, dc = at_points(Q, cols, L), at_points(Q, cols, dL)
                    ds = -((c - pts) * dc).sum(1) / np.maximum((dc ** 2).sum(1), 1e-300)
                    new = np.clip(sig + ds, 0.0, 1.0)
                    moved = np.abs(new - sig).max(initial=0.0)
                    sig = new
                    if moved < PROJECT_TOL:
                        break
            cols, L, dL = interval_weights(self.mesh, self.nodes, sig)
            c, dc = at_points(Q, cols, L), at_points(Q, cols, dL)
            end = (sig <= 0.0) | (sig >= 1.0) if unknown else np.ones(len(sig), bool)
            out.append(TermState(sig, c, dc, (c - pts) / w[:, None], (cols, L), end))
        return out

    @staticmethod
    def residual(states) -> np.ndarray:
        """The weighted residuals, the NLP's order (point by point, its coordinates together)."""
        return np.concatenate([st.r.ravel() for st in states])

    def dV(self, vals, fwd) -> np.ndarray:
        """dV/dv (nv, nq) at the equilibrium fwd: -G_V^-1 G_v (HeldStage.dV: the forward Newton's LU
        at its converged point when it kept it, nq solves)."""
        return self.stage.dV(vals, fwd)

    def jacobians(self, states, dV) -> tuple[np.ndarray, np.ndarray]:
        """(J, J_n), each (n, nq): the residuals' derivative along the manifold at held positions,
        and its normal component at the projected ones (module doc), per unit of each value."""
        Js, Jn = [], []
        for st, (_, unknown, _, _, w, _, Bs, _) in zip(states, self.stage.terms):
            J = np.stack([at_points(Bc @ dV, *st.W) for Bc in Bs], axis=1) / w[:, None, None]   # (m, k, nq)
            Js.append(J.reshape(-1, dV.shape[1]))
            if unknown:
                t = st.dc / np.maximum(np.linalg.norm(st.dc, axis=1, keepdims=True), 1e-300)
                t = np.where(st.end[:, None], 0.0, t)                       # an end point keeps its row
                J = J - t[:, :, None] * np.einsum("mk,mkq->mq", t, J)[:, None, :]
            Jn.append(J.reshape(-1, dV.shape[1]))
        return np.vstack(Js), np.vstack(Jn)

    def position_columns(self, states) -> np.ndarray:
        """dr/dsigma (n, number of unknown positions): c'(sigma_k) / w_k in point k's rows."""
        blocks = []
        for st, (_, unknown, _, _, w, _, _, _) in zip(states, self.stage.terms):
            m, k = st.dc.shape
            if unknown:
                D = np.zeros((m, k, m))
                D[np.arange(m), :, np.arange(m)] = st.dc / w[:, None]
                blocks.append((D.reshape(m * k, m), True))
            else:
                blocks.append((np.zeros((m * k, 0)), False))
        n = sum(b.shape[0] for b, _ in blocks)
        cols = sum(b.shape[1] for b, _ in blocks)
        out, r0, c0 = np.zeros((n, cols)), 0, 0
        for b, _ in blocks:
            out[r0:r0 + b.shape[0], c0:c0 + b.shape[1]] = b
            r0, c0 = r0 + b.shape[0], c0 + b.shape[1]
        return out

    # -- the Levenberg-Marquardt run --------------------------------------------------------------
    def converged(self, Jn, r, s2) -> tuple[float, float]:
        """(the Gauss-Newton step's largest |component| / its standard error over the identifiable
        directions, the scaled gradient max_j |J_j^T r| / (|J_j| |r|))."""
        norms = np.linalg.norm(Jn, axis=0)
        if not norms.any():
            return 0.0, 0.0
        scale = np.where(norms > 0, norms, 1.0)
        U, S, Vt = np.linalg.svd(Jn / scale, full_matrices=False)
        keep = S > IDENTIFIABLE * S[0]
        step = Vt[keep].T @ ((U[:, keep].T @ r) / S[keep])
        se = np.sqrt(s2 * ((Vt[keep] ** 2) / S[keep, None] ** 2).sum(0))
        seen = norms > 0
        ratio = float(np.max(np.abs(step[seen]) / np.maximum(se[seen], 1e-300), initial=0.0))
        rn = float(np.linalg.norm(r))
        grad = float(np.max(np.abs(Jn.T @ r)[seen] / (norms[seen] * max(rn, 1e-300)), initial=0.0))
        return ratio, grad

    def _evaluate(self, fwd) -> tuple:
        """(r, states) at the equilibrium fwd, the points projected (damped_step's evaluate)."""
        states = self.states(fwd)
        return self.residual(states), states

    def _outward(self, vals, step_to) -> str:
        """The design unknowns on a bound that the point `step_to` lies beyond ('': none)."""
        tol = AT_BOUND * (self.hi - self.lo)
        out = ((vals - self.lo <= tol) & (step_to < self.lo)) | ((self.hi - vals <= tol) & (step_to > self.hi))
        return ", ".join(n for (n, *_), o in zip(self.slots, out) if o)

    def run(self, vals, fwd, dof: int, given: bool) -> ReducedOutcome:
        """Levenberg-Marquardt from the design values `vals` at their equilibrium `fwd` (module
        doc); dof: residuals minus every fitted unknown; given: sigma given (else s^2 = RSS / dof)."""
        t0 = time.perf_counter()
        vals = np.asarray(vals, float)
        states = self.states(fwd)
        r = self.residual(states)
        history, lam, why, ratio, grad, dV = [float(r @ r)], DAMPING, "", np.inf, np.inf, None
        steps = 0
        while True:
            dV = self.dV(vals, fwd)
            _, Jn = self.jacobians(states, dV)
            s2 = 1.0 if given else history[-1] / max(dof, 1)
            ratio, grad = self.converged(Jn, r, s2)
            if ratio <= STEP_SE:
                break
            if steps >= MAX_STEPS:
                why = f"not converged in {MAX_STEPS} steps (the step is {ratio:.2g} standard errors)"
                break
            out = self._outward(vals, vals + lm_step(Jn, r, 0.0))
            if out:  # the Gauss-Newton step leaves the box where a value is on its bound already: a bound is active
                why = "a design value at its bound: " + out
                break
            accepted, lam = self.stage.damped_step(vals, fwd, Jn, r, history[-1], lam, HALVINGS + 1, self._evaluate)
            if accepted is None:
                why = f"no step lowers chi^2 (the step is {ratio:.2g} standard errors)"
                break
            vals, fwd, r, states = accepted
            history.append(float(r @ r))
            log.debug("fit: Levenberg-Marquardt step %d: chi^2 %.10g, damping %.1e (the step was %.2g SE)", steps + 1,
                      history[-1], lam, ratio)
            lam = lam / 10 if lam > MIN_DAMPING else 0.0
            steps += 1
        fwd = self.problem.finish(fwd)   # the model, its summary, the physical check (Problem.solve's)
        if not fwd.success:
            why = f"the forward solve at the last step failed the physical check: {fwd.message}"
        if not why:
            span = self.hi - self.lo
            at = (vals - self.lo <= AT_BOUND * span) | (self.hi - vals <= AT_BOUND * span)
            if at.any():
                why = "a design value at its bound: " + ", ".join(n for (n, *_), a in zip(self.slots, at) if a)
            for st, (at_path, unknown, *_) in zip(states, self.stage.terms):
                if not why and unknown and np.any(np.diff(st.sig) < 0):
                    why = f"{at_path}: the projected positions are not monotone along the rod"
        log.info("fit: reduced Levenberg-Marquardt, %d step(s), chi^2 %s; step %.2g SE%s", steps,
                 " -> ".join(f"{c:.6g}" for c in history), ratio, f"; falls back: {why}" if why else "")
        return ReducedOutcome(not why, why, vals, fwd, history, steps, ratio, grad, time.perf_counter() - t0,
                              states, dV)

    def full_jacobian(self, vals, fwd) -> tuple[np.ndarray, np.ndarray]:
        """(r, J) of covariance_jacobian at the design values `vals` and their equilibrium `fwd`,
        the points projected again (the benchmark times it: one LU, nq solves, the projection)."""
        states = self.states(fwd)
        J = self.jacobians(states, self.dV(vals, fwd))[0]
        return self.residual(states), np.hstack([J, self.position_columns(states)])

    def covariance_jacobian(self, out: ReducedOutcome) -> tuple[np.ndarray, np.ndarray]:
        """(r, J) at the fit: J over the design values (at the positions held) and the unknown
        positions, the NLP's unknowns (fitting.Residuals.reduced_jacobian's), from the last dV."""
        J = self.jacobians(out.states, out.dV)[0]
        return self.residual(out.states), np.hstack([J, self.position_columns(out.states)])

    # -- the result ------------------------------------------------------------------------
    def build_terms(self, out: ReducedOutcome, fail) -> None:
        """The data terms as the NLP builds them, at the fitted positions (dataterm.build_data_term),
        and the residuals' Function of x = [V, q, a] (fit_report's figures read both)."""
        V, q = ca.MX.sym("V", self.tr.nv), ca.MX.sym("q", self.nq)
        sampler = self.stage.sampler
        self.data = [build_data_term(at, t, sampler, V, ca.MX(0, 1), self.problem, self.problem.spec.centrelines,
                                     fail, assign=st.sig) for (at, t), st in zip(self.objective, out.states)]
        x = ca.vertcat(V, q, *[d.extra for d in self.data])
        r = ca.vertcat(*[d.residual for d in self.data])
        self.residuals = ReducedResiduals(self, ca.Function("fit_r", [x], [r, ca.sumsqr(r)]))

    def x_of(self, out: ReducedOutcome) -> np.ndarray:
        """The fit's unknowns as the NLP orders them: [V, q (scaled), positions]."""
        sig = [st.sig for st, term in zip(out.states, self.stage.terms) if term[1]]
        return np.concatenate([out.forward.raw["x"], self.to_scaled(out.values)] + sig)

    def result(self, out: ReducedOutcome, start: dict, weights: list, cold_build) -> DesignRun:
        """The fit's DesignRun of a successful outcome, verified: fitted.yaml built and solved cold
        (cold_build) gives the same equilibrium (REPRODUCE) and the same data terms."""
        fwd = out.forward
        terms = {d.label: float(st.r.ravel() @ st.r.ravel()) / st.r.size for d, st in zip(self.data, out.states)}
        objective = float(sum(w * J for w, J in zip(weights, terms.values())))
        run = DesignRun(start, "success", True, "", values=self.p_of(out.values), objective=objective, terms=terms,
                        iterations=out.steps, solve_s=out.seconds, kkt_residual=out.gradient,
                        max_residual=float(fwd.max_residual), history={"chi2": out.history}, forward=fwd,
                        raw={"x": self.x_of(out)})
        run.verification = self.verify(out, terms, cold_build)
        if not run.verification["reproduced"]:
            run.status, run.success = "verification_failed", False
            run.message = ("The forward solve at the fitted values did not reproduce the fit "
                           f"({run.verification['why']}). Try a finer mesh or a tighter solve.tolerance.")
            return run
        run.message = (f"Levenberg-Marquardt on the reduced problem converged in {out.steps} steps (the last "
                       f"Gauss-Newton step {out.step_se:.1e} standard errors, scaled gradient {out.gradient:.1e}); "
                       f"equilibrium residual {fwd.max_residual:.2e}.")
        run.stability = fwd.stability
        if (run.stability or {}).get("index"):
            run.message += (f" The fitted equilibrium is UNSTABLE (index {run.stability['index']}): a real birod "
                            "would leave it.")
        return run

    def verify(self, out: ReducedOutcome, terms: dict, cold_build) -> dict:
        """DesignNLP._verify's check on the reduced route: fitted.yaml's cold build and solve gives
        the fitted equilibrium (scaled unknowns to REPRODUCE, relative) and, at the fitted
        positions, the same data terms (their RMS to REPRODUCE (1 + RMS))."""
        prob, cold = cold_build(self.p_of(out.values))
        rec = {"forward": "fitted.yaml, built and solved cold", "forward_status": cold.status,
               "forward_method": cold.method, "forward_iterations": cold.iterations}
        if not cold.success:
            return {**rec, "reproduced": False, "why": f"fitted.yaml's cold solve ended {cold.status}"}
        if prob.solver.tr.nv != self.tr.nv:
            return {**rec, "reproduced": False, "why": f"fitted.yaml builds {prob.solver.tr.nv} unknowns, the fit "
                    f"{self.tr.nv}"}
        V = out.forward.raw["x"]
        V2 = self.tr.pack(*prob.solver.tr.unpack(cold.raw["x"]))
        dx = float(np.max(np.abs(V2 - V) / (1.0 + np.abs(V)))) if V.size else 0.0
        rec["max_equilibrium_difference"] = dx
        if dx > REPRODUCE:
            return {**rec, "reproduced": False, "why": f"fitted.yaml's equilibrium differs by {dx:.2e} (scaled, "
                    f"relative, > {REPRODUCE:g})"}
        r2 = np.array(self.residuals.fn(np.concatenate([V2, self.x_of(out)[self.tr.nv:]]))[0]).ravel()
        rms = lambda v: np.sqrt(max(float(v), 0.0))
        dterm, off = 0.0, 0
        for d, J in zip(self.data, terms.values()):
            n = d.residual.numel()
            J2 = float(r2[off:off + n] @ r2[off:off + n]) / n
            dterm = max(dterm, abs(rms(J2) - rms(J)) / (1 + rms(J)))
            off += n
        ok = dterm <= REPRODUCE
        return {**rec, "reproduced": bool(ok), "max_term_difference": float(dterm), "max_constraint_difference": 0.0,
                "why": "" if ok else f"terms differ by {dterm:.2e} (relative, > {REPRODUCE:g})"}


class ReducedResiduals:
    """The weighted residuals of a reduced fit: fn(x) -> (r, chi^2) of x = [V, q, a] (what
    fit_report reads, as of fitting.Residuals); at(values, extra) on the equilibrium at the values."""

    def __init__(self, fit: ReducedFit, fn: ca.Function):
        self.fit, self.fn = fit, fn

    def at(self, values, extra) -> np.ndarray:
        """The weighted residuals at design `values` on the equilibrium (a cold forward solve) with
        the positions `extra` (fitting.Residuals.at's: finite differences in the tests)."""
        fwd = self.fit.problem.solve(p=self.fit.p_of(values))
        if not fwd.success:
            raise RuntimeError(f"forward solve failed: {fwd.message}")
        x = np.concatenate([fwd.raw["x"], self.fit.to_scaled(values), np.asarray(extra, float)])
        return np.array(self.fn(x)[0]).ravel()
