"""The design NLP: the equilibrium NLP of the scene with its design parameters as unknowns,
solved all at once by IPOPT with exact CasADi derivatives.

Unknowns (all scaled):
    [ V (the transcription's unknowns, colloc/transcription.py) ; q (design variables) ; e (epigraphs) ;
      a (the data terms' extra unknowns: unknown positions, rigid motions; design/dataterm.py) ]
    a design value is v = scale q (linear; scale = max(|lower|, |upper|)) or v = exp(q) (log)
Objective: sum_k weight_k J_k(V, q) + sum smoothness (c_k+1 - c_k)^2       (design/terms.py)
Constraints:
    g_eq(V, P(q)) = 0      the equilibrium equations, exactly the forward problem's rows
    c(V, q) in [lb, ub]    design constraints, profile jumps, epigraph rows
Success (DesignResult.success) needs all of: IPOPT converged; the equilibrium's honest residual
check (the forward solver's make_result at P(q*), physical scales); every design constraint
within its bound; the KKT stationarity residual ||grad f + J^T lam_g + lam_x||_inf /
max(|grad f|, |J^T lam_g|, |lam_x|) <= kkt_tolerance with only admissible multipliers (active,
right sign; colloc.solve.relative_kkt); for a pure target design (only target terms), every
target met to target_tolerance (else 'target_unreachable'); and the verification: a forward
Newton solve at v* from a perturbed start reproduces the objective terms and constraint values.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from ..colloc.ipopt_status import IpoptOutcome
from ..colloc.solve import active_multipliers, relative_kkt
from ..models.base import sample_outputs
from ..result import jsonable, primal_guess, termination
from .sample import OutputSampler
from .terms import TARGET_TERMS, build_terms

__all__ = ["DesignNLP", "DesignRun"]
log = logging.getLogger(__name__)
PERTURBATION = 1e-3   # verification start: V* + 1e-3 N(0, 1) in scaled units (O(1) unknowns)
# a warm start (run(warm=...)): IPOPT from the given primal-dual point, pushed off the bounds by 1e-9 only,
# with the barrier parameter at 1e-4 (a start near an optimum: mu = 0.1 would first leave it; 1e-6 stalled
# a fit whose positions had moved)
WARM = {"warm_start_init_point": "yes", "warm_start_bound_push": 1e-9, "warm_start_bound_frac": 1e-9,
        "warm_start_slack_bound_push": 1e-9, "warm_start_slack_bound_frac": 1e-9, "warm_start_mult_bound_push": 1e-9,
        "mu_init": 1e-4}
REPRODUCE = 1e-6      # verification: terms' RMS and constraint values reproduced to 1e-6 (1 + |value|)


@dataclass
class DesignRun:
    """One local optimisation (one start)."""
    start: dict
    status: str
    success: bool
    message: str
    values: dict = field(default_factory=dict)
    objective: float = float("nan")
    terms: dict = field(default_factory=dict)
    constraints: list = field(default_factory=list)
    ipopt_status: str = ""
    iterations: int = 0
    solve_s: float = 0.0
    kkt_residual: float = float("inf")
    max_residual: float = float("inf")
    targets_met: bool | None = None
    verification: dict = field(default_factory=dict)
    stability: dict | None = None  # the designed equilibrium's (birod_ocp.stability), solve.stability on
    history: dict = field(default_factory=dict)
    forward: object = field(default=None, repr=False)   # the SolveResult of the equilibrium at v*
    raw: dict = field(default=None, repr=False)
    # what the run was solved with (its KKT check's): the unknowns' bounds (lbx, ubx), held unknowns pinned,
    # and the objective's gradient scale at its start (DesignNLP.kkt_of)
    bounds: tuple | None = field(default=None, repr=False)
    grad_scale: float = 1.0

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in ("status", "success", "message", "start", "values", "objective", "terms",
                                           "constraints", "ipopt_status", "iterations", "solve_s", "kkt_residual",
                                           "max_residual", "targets_met", "verification", "stability", "history")}
        return jsonable(d)


class DesignNLP:
    """Built once from a Problem (whose NLP parameters include every design variable) and a
    DesignSpec; `run(start)` is one local optimisation from one start."""

    def __init__(self, problem, spec, fail, cold_build=None, assign=None, ipopt=None, start_forward=None,
                 warm_ipopt=None):
        """cold_build(values) -> (Problem, SolveResult): the cold build and solve of designed.yaml at
        the design values (the verification); None: a re-solve of this NLP from a perturbed start.
        assign: {data term key path: positions} the unknown positions' intervals come from
        (design/dataterm.py; default the start equilibrium's projection). ipopt: IPOPT options over
        the forward solver's (a fit's stopping tolerance: design/fitting.py), under the scene's own.
        warm_ipopt: IPOPT options over WARM for warm starts (a fit's re-assigned NLP: design/fitting.py);
        given, the NLP is one that starts warm: its cold solver is built only if a cold start asks for it.
        start_forward: the equilibrium at start_values(0) if the caller has solved it (else solved here
        when the data terms' starts need it). A start that does not solve raises nothing: its run is
        'start_failed' (run), and the unknown positions' intervals come from the data alone."""
        t0 = time.perf_counter()
        self.problem, self.spec, self.cold_build = problem, spec, cold_build
        tr = self.tr = problem.solver.tr
        self.p_names, self.p0 = tuple(problem.parameter_names), problem.parameters()
        self.slots = []  # (parameter name, variable, scale kind, scale) per design unknown
        for v in spec.variables:
            for name in v.names:
                self.slots.append((name, v, v.scale, max(abs(v.lower), abs(v.upper))))
        nq = len(self.slots)
        V, q = ca.MX.sym("V", tr.nv), ca.MX.sym("q", nq)
        value = {name: (ca.exp(q[i]) if kind == "log" else sc * q[i])
                 for i, (name, _, kind, sc) in enumerate(self.slots)}
        P = ca.vertcat(*[value[n] if n in value else ca.MX(float(v)) for n, v in zip(self.p_names, self.p0)])
        self.sampler = OutputSampler(problem)
        self.start_forward = start_forward  # the equilibrium at start_values(0) (the data terms' starts)
        q_start = self.to_scaled(self.start_values(0))
        growth_values = {name: value[name] for name, v, _, _ in self.slots if v.key.startswith("growth.")
                         and ".stretch" in v.key}
        built = build_terms(spec, self.sampler, V, P, q, q_start, problem.spec.centrelines, problem.model.L0m, fail,
                            values=growth_values, problem=problem, curve0=self._start_curves, assign=assign)
        self.data = built.data
        a = ca.vertcat(*[d.extra for d in built.data]) if built.data else ca.MX(0, 1)
        self.na = a.numel()
        self.residual = ca.vertcat(*[d.residual for d in built.data]) if built.data else ca.MX(0, 1)
        J = 0
        for w, Jk in built.terms.values():
            J = J + w * Jk
        g_rows, lb, ub = list(built.g), list(built.lb), list(built.ub)
        for v in spec.variables:  # profiles: jumps and smoothness, in the variable's own units
            if len(v.names) < 2:
                continue
            c = ca.vertcat(*[value[n] for n in v.names])
            jumps = c[1:] - c[:-1]
            if v.smoothness:
                J = J + v.smoothness * ca.sumsqr(jumps)
            if v.max_jump is not None:
                g_rows.append(jumps)
                lb.append(np.full(len(v.names) - 1, -v.max_jump))
                ub.append(np.full(len(v.names) - 1, v.max_jump))
        e = ca.vertcat(*built.epigraph) if built.epigraph else ca.MX(0, 1)
        self.nq, self.ne = nq, e.numel()
        geq = ca.Function("g_eq", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["g"][: tr.ng_eq]])(V, P)
        gd = ca.vertcat(*[ca.vec(r) for r in g_rows]) if g_rows else ca.MX(0, 1)
        self.n_eq, self.n_design = tr.ng_eq, gd.numel()
        x = ca.vertcat(V, q, e, a)
        self.nlp = {"x": x, "f": J, "g": ca.vertcat(geq, gd)}
        self.lbg = np.concatenate([np.zeros(tr.ng_eq)] + [np.asarray(a, float) for a in lb])
        self.ubg = np.concatenate([np.zeros(tr.ng_eq)] + [np.asarray(a, float) for a in ub])
        qlb = self.to_scaled([v.lower for _, v, _, _ in self.slots])
        qub = self.to_scaled([v.upper for _, v, _, _ in self.slots])
        self.lbx = np.concatenate([tr.lbx, qlb, np.zeros(self.ne)] + [d.extra_lb for d in built.data])
        self.ubx = np.concatenate([tr.ubx, qub, np.full(self.ne, np.inf)] + [d.extra_ub for d in built.data])
        self.groups, self.term_labels, self.targets = built.groups, list(built.terms), built.targets
        self.compared = built.compared  # {term key path: its targets as parsed} (design/terms.py Built)
        self.epi_rows = built.epi_rows
        self.pure_target = spec.targets == "required" and \
            all(k.split(":")[1] in TARGET_TERMS for k in built.terms) and not any(v.smoothness for v in spec.variables)
        self.fns = ca.Function("design_eval", [x], [J, gd, P] + [Jk for _, Jk in built.terms.values()])
        self.kkt_fn = ca.Function("kkt", [x], [ca.gradient(J, x), ca.jacobian(self.nlp["g"], x)])
        opts = dict(problem.solver.opts)
        for k in ("mumps_permuting_scaling", "mumps_scaling"):  # a design KKT system is not square
            opts.pop(k, None)
        opts.update(print_level=0, sb="yes")
        if spec.hessian == "lbfgs":
            opts["hessian_approximation"] = "limited-memory"
        opts.update(ipopt or {})
        opts.update(problem.solver.user_ipopt)
        self._opts, self._warm_opts = opts, dict(warm_ipopt or {})
        self._solver = self._warm_solver = None   # IPOPT's, cold and warm (warm_solver), each built on first use
        if warm_ipopt is None:
            self._solver = self.solver
        else:  # a re-built NLP that starts warm (a fit's re-assignment): its warm solver built with it
            self.warm_solver()
        self.build_s = time.perf_counter() - t0

    # -- values -------------------------------------------------------------------------------
    def to_scaled(self, vals) -> np.ndarray:
        return np.array([np.log(v) if kind == "log" else v / sc for v, (_, _, kind, sc) in zip(vals, self.slots)])

    def from_scaled(self, q) -> np.ndarray:
        return np.array([np.exp(x) if kind == "log" else sc * x for x, (_, _, kind, sc) in zip(q, self.slots)])

    def start_values(self, k: int, rng=None) -> list:
        """The k-th start: the variables' own starts (their last one when they have fewer), or
        seeded uniform (log-uniform for scale: log) samples once the given starts run out."""
        vals = []
        given = max(len(v.starts) for v in self.spec.variables)
        for v in self.spec.variables:
            if k < given:
                vals += list(v.starts[min(k, len(v.starts) - 1)])
            else:
                u = rng.uniform(size=v.size)
                vals += list(np.exp(np.log(v.lower) + u * np.log(v.upper / v.lower)) if v.scale == "log"
                             else v.lower + u * (v.upper - v.lower))
        return vals

    def p_of(self, vals) -> dict:
        return {name: float(x) for (name, *_), x in zip(self.slots, vals)}

    def reduced_gradient(self, vals) -> tuple[float, np.ndarray]:
        """(J, dJ/dv) at design values `vals` along the equilibrium manifold: a forward solve gives
        V(v); the adjoint G_V^T mu = dJ/dV of the square equilibrium Jacobian gives
        dJ/dv = dJ/dv|_V - mu^T G_v (per unit of each design value). Epigraph terms are not smooth
        functions of v: designs with 'max' terms have no reduced gradient."""
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla

        if self.ne or self.na:
            raise ValueError("the reduced gradient is defined for design variables alone (no 'max' term, no data "
                             "term's extra unknowns)")
        fwd = self.problem.solve(p=self.p_of(vals))
        if not fwd.success:
            raise RuntimeError(f"forward solve failed: {fwd.message}")
        x = np.concatenate([fwd.raw["x"], self.to_scaled(vals)])
        J, grad, G = self._reduced_fn(x)
        grad, G = np.array(grad).ravel(), G.sparse() if hasattr(G, "sparse") else G
        G = sp.csc_matrix(G)
        nv = self.tr.nv
        GV, Gq = G[:, :nv], G[:, nv:nv + self.nq].toarray()
        mu = spla.spsolve(GV.T.tocsc(), grad[:nv])
        dJ_dq = grad[nv:nv + self.nq] - Gq.T @ mu
        # chain rule to the design values: v = scale q (linear) or exp(q) (log)
        dq_dv = np.array([1.0 / v if kind == "log" else 1.0 / sc for v, (_, _, kind, sc) in zip(vals, self.slots)])
        return float(J), dJ_dq * dq_dv

    @cached_property
    def _reduced_fn(self) -> ca.Function:
        """x -> (f, grad f, d g_eq / dx) of this NLP (reduced_gradient), built on first use."""
        X = self.nlp["x"]
        g_eq = self.nlp["g"][: self.n_eq]
        return ca.Function("rg", [X], [self.nlp["f"], ca.gradient(self.nlp["f"], X), ca.jacobian(g_eq, X)])

    # -- one local optimisation ---------------------------------------------------------------
    def _start_curves(self, comps):
        """curve(sigma) -> (k, m) of the outputs `comps` at the first start's equilibrium; None if
        it does not solve (run(start_values(0), forward=start_forward) reports it: start_failed)."""
        if self.start_forward is None:
            self.start_forward = self.problem.solve(p=self.p_of(self.start_values(0)))
        fwd = self.start_forward
        if not fwd.success:
            log.warning("design: the forward solve at the first start did not succeed (%s); the unknown positions' "
                        "intervals come from the data's chord alone", fwd.status)
            return None
        return self.curve(fwd, comps)

    def curve(self, fwd, comps):
        """curve(sigma (m,)) -> (k, m): the outputs `comps` of the equilibrium `fwd` at sigma; the
        states' own collocation polynomials when they are states (a centreline's coordinates
        usually are: ~400 times cheaper than the outputs at 2001 sigma), else the outputs."""
        names = tuple(self.problem.model.bvp_cached.x_names)
        if all(c in names for c in comps):
            rows = [names.index(c) for c in comps]
            return lambda sig: np.asarray(fwd.trajectory.x(np.asarray(sig, float)), float)[rows]

        def outputs(sig):
            out = sample_outputs(self.problem.model, fwd, np.asarray(sig, float), names=comps)
            return np.array([np.asarray(out[c], float) for c in comps])
        return outputs

    def extra_start(self, fwd) -> np.ndarray:
        """The data terms' extra unknowns at the start: from the start equilibrium's curves."""
        parts = []
        for d in self.data:
            parts.append(np.asarray(d.start(self.curve(fwd, d.comps)), float))
        return np.concatenate(parts) if parts else np.zeros(0)

    @property
    def solver(self):
        """The IPOPT solver of this NLP from a cold start."""
        if self._solver is None:
            self._solver = ca.nlpsol("design", "ipopt", self.nlp, {"ipopt": self._opts, "print_time": False,
                                                                   "error_on_fail": False})
        return self._solver

    def warm_solver(self):
        """The IPOPT solver of this NLP that starts from given primal and dual values (WARM)."""
        if self._warm_solver is None:
            self._warm_solver = ca.nlpsol("design_warm", "ipopt", self.nlp, {
                "ipopt": {**self._opts, **WARM, **self._warm_opts}, "print_time": False, "error_on_fail": False})
        return self._warm_solver

    def run(self, vals, fixed: tuple = (), extra: np.ndarray | None = None, hold_extra: tuple = (),
            verify: bool = True, warm: dict | None = None, forward=None) -> DesignRun:
        """One local optimisation from the design values `vals`; `fixed`: indices of design
        unknowns held at their start (a profile likelihood); `extra`: the data terms' extra
        unknowns' start (default extra_start of the start equilibrium), `hold_extra` the indices
        of those held at it (a fit's first stage); verify=False: no verification (a stage whose
        optimum only starts another run); warm: {"x", "lam_g", "lam_x"} of a run of an NLP with the
        same unknowns and rows (this one, or one re-built with other intervals): IPOPT starts from
        them, primal and dual, at a small barrier parameter (WARM), and no forward solve is needed;
        forward: the equilibrium at `vals` if the caller has it (start_forward), else solved here."""
        start = self.p_of(vals)
        if warm is not None:
            return self._solve(start, np.asarray(warm["x"], float), fixed, hold_extra, verify, warm)
        fwd = self.problem.solve(p=start) if forward is None else forward
        if not fwd.success:
            return DesignRun(start, "start_failed", False, f"the forward solve at the start did not succeed "
                             f"({fwd.status}): {fwd.message} Give another start.")
        a0 = self.extra_start(fwd) if extra is None else np.asarray(extra, float)
        x0 = np.concatenate([fwd.raw["x"], self.to_scaled(vals), np.zeros(self.ne), a0])
        if self.ne:  # epigraph bounds start at the start's max |q|
            x0[self.tr.nv + self.nq: self.tr.nv + self.nq + self.ne] = self._epigraph_start(x0)
        return self._solve(start, x0, fixed, hold_extra, verify)

    def _solve(self, start, x0, fixed, hold_extra, verify, warm=None) -> DesignRun:
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        for i in [self.tr.nv + i for i in fixed] + [self.tr.nv + self.nq + self.ne + j for j in hold_extra]:
            lbx[i] = ubx[i] = x0[i]
        # the objective's gradient at the start: the scale of the terms (KKT floor, _kkt); at least 1:
        # the terms are dimensionless and the unknowns scaled, so an O(1) gradient is the natural
        # scale, and a start that is already optimal (gradient 0) is judged absolutely
        grad_scale = max(float(np.abs(np.array(self.kkt_fn(x0)[0])).max(initial=0.0)), 1.0)
        t0 = time.perf_counter()
        if warm is None:
            solver, duals = self.solver, {}
        else:
            solver, duals = self.warm_solver(), {"lam_g0": warm["lam_g"], "lam_x0": warm["lam_x"]}
            x0 = np.clip(x0, lbx, ubx)
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg, **duals)
        solve_s = time.perf_counter() - t0
        st = solver.stats()
        x = np.array(sol["x"]).ravel()
        lam_g, lam_x = np.array(sol["lam_g"]).ravel(), np.array(sol["lam_x"]).ravel()
        run = self._evaluate(start, x, lam_g, lam_x, st, solve_s, (lbx, ubx), grad_scale)
        return self.verify(run) if verify else run

    def verify(self, run: DesignRun) -> DesignRun:
        """The verification of a run that succeeded or came closest (nlp.py doc): its status
        becomes verification_failed if the forward solve does not reproduce it; the stability of
        its equilibrium is attached. Returns the run."""
        x = run.raw["x"] if run.raw is not None else None
        if x is not None and (run.status == "success" or run.status == "target_unreachable"):
            run.verification = self._verify(x, run)
            if not run.verification["reproduced"]:
                run.status, run.success = "verification_failed", False
                run.message = ("The forward solve at the designed values did not reproduce the design "
                               f"({run.verification['why']}). Try a finer mesh or a tighter solve.tolerance.")
            else:
                run.stability = run.forward.stability  # assessed by Problem.finish (solve.stability: on)
                if (run.stability or {}).get("index"):
                    run.message += (f" The designed equilibrium is UNSTABLE (index {run.stability['index']}): a "
                                    "real birod would leave it; constrain the design or choose another optimum.")
        return run

    def _epigraph_start(self, x0):
        """e_k = max |q| at the start (its rows q - e, -q - e evaluated with e = 0)."""
        gd = np.array(self.fns(x0)[1]).ravel()
        return np.array([float(np.max(gd[sl])) for sl in self.epi_rows])

    def _evaluate(self, start, x, lam_g, lam_x, st, solve_s, bounds, grad_scale) -> DesignRun:
        """The DesignRun of IPOPT's point (x, lam_g, lam_x), solved within `bounds` (lbx, ubx) from a
        start whose objective gradient had the scale `grad_scale` (the KKT check's, _kkt)."""
        tr, tol = self.tr, self.problem.tolerance
        V, q = x[: tr.nv], x[tr.nv: tr.nv + self.nq]
        ev = self.fns(x)
        J, gd, P = float(ev[0]), np.array(ev[1]).ravel(), np.array(ev[2]).ravel()
        terms = {lab: float(v) for lab, v in zip(self.term_labels, ev[3:])}
        vals = self.from_scaled(q)
        res = self.problem.solver.make_result(P, V, lam_x[: tr.nv], lam_g[: tr.ng_eq], J, st, solve_s)
        forward = self.problem.finish(res)
        kkt = self._kkt(x, lam_g, lam_x, bounds, grad_scale)
        cons = self._constraint_report(gd, lam_g[tr.ng_eq:])
        viol = max([c["violation"] for c in cons] + [0.0])
        outcome = IpoptOutcome.of(st)
        status, message, converged = termination(outcome.status)  # the one map of raw statuses (result.py)
        run = DesignRun(start, "", False, "", values=self.p_of(vals), objective=J, terms=terms, constraints=cons,
                        ipopt_status=outcome.status, iterations=outcome.iterations, solve_s=solve_s,
                        kkt_residual=kkt, max_residual=float(forward.max_residual),
                        history={k: list(map(float, st["iterations"][k])) for k in ("obj", "inf_pr", "inf_du")}
                        if "iterations" in st else {},
                        forward=forward, raw={"x": x, "lam_g": lam_g, "lam_x": lam_x}, bounds=bounds,
                        grad_scale=grad_scale)
        if self.pure_target:
            rms = {lab: float(np.sqrt(max(v, 0.0))) for lab, v in terms.items()}
            run.targets_met = all(rms[lab] <= self.spec.target_tolerance for lab in terms)  # relative RMS
        if status == "infeasible":
            run.status, run.message = "infeasible", ("IPOPT found the design's constraints locally infeasible: no "
                                                     "design within the bounds meets them. The values are the "
                                                     "closest design found (least infeasibility).")
        elif not converged or status == "converged_feasible":  # a design needs an optimum, not a feasible point
            run.status, run.message = status, message
        elif not forward.success:
            run.status, run.message = "residual_too_large", ("IPOPT converged but the equilibrium's residuals "
                                                             f"fail the honest check: {forward.message}")
        elif viol > 10 * tol * 1.0:
            run.status, run.message = "constraint_violated", f"a design constraint is violated by {viol:.2e}."
        elif kkt > self.spec.kkt_tolerance:
            run.status, run.message = "kkt_not_met", (f"the KKT stationarity residual {kkt:.2e} exceeds "
                                                      f"kkt_tolerance {self.spec.kkt_tolerance:.1e}: not a verified "
                                                      "optimum. Try more iterations or hessian: exact.")
        elif run.targets_met is False:
            run.status, run.message = "target_unreachable", ("the optimum within the bounds does not meet the "
                                                             "targets (the RMS mismatch of each term is in terms); "
                                                             "the values are the closest design found.")
        else:
            run.status, run.success = "success", True
            run.message = (f"IPOPT converged in {run.iterations} iterations; equilibrium residual "
                           f"{forward.max_residual:.2e}, KKT residual {kkt:.2e}.")
        return run

    def _kkt(self, x, lam_g, lam_x, bounds, grad_scale: float) -> float:
        """Relative KKT residual (colloc.solve.relative_kkt, the forward solver's measure): only
        multipliers the KKT conditions allow are kept -- every equality row's; a design row's or
        a bound's if active (slack <= sqrt(tolerance) max(1, |bound|)) with the right sign -- so
        a point held by a barrier multiplier of an inactive bound is not a KKT point. Relative to
        the largest term or, when every term is at rounding level (a target met exactly), to
        the objective's gradient at the start (at least 1): the scale on which the optimiser moved.
        bounds (lbx, ubx) and grad_scale: the run's (DesignRun.bounds, grad_scale); kkt_of(run) re-checks a run."""
        rtol = np.sqrt(self.problem.tolerance)
        grad, jac = self.kkt_fn(x)
        g = np.array(self.fns(x)[1]).ravel()
        lam_g = lam_g.copy()
        lam_g[self.n_eq:] = active_multipliers(g, self.lbg[self.n_eq:], self.ubg[self.n_eq:], lam_g[self.n_eq:], rtol)
        lam_x = active_multipliers(x, *bounds, lam_x, rtol)
        jtl = np.asarray(jac.T @ ca.DM(lam_g)).ravel()
        return relative_kkt(np.array(grad).ravel(), jtl, lam_x, floor=grad_scale)

    def kkt_of(self, run: DesignRun) -> float:
        """The relative KKT residual of a run of this NLP, with the bounds it was solved with."""
        return self._kkt(run.raw["x"], run.raw["lam_g"], run.raw["lam_x"], run.bounds, run.grad_scale)

    def _constraint_report(self, gd, lam) -> list:
        """Per design constraint: value range, violation, its rows' multipliers and the sensitivity
        of the optimal objective to its bound. One bound value is shared by all rows of the
        constraint (every collocation point), so d(objective*)/d(bound) = -sum_k lambda_k (IPOPT's
        sign: L = f + lam^T g); `active_at_sigma` is the row with the largest |lambda|."""
        out = []
        for label, sl, sig in self.groups:
            v, lg = gd[sl], lam[sl]
            lo, hi = self.lbg[self.n_eq:][sl], self.ubg[self.n_eq:][sl]
            viol = float(np.max(np.maximum(0.0, np.maximum(lo - v, v - hi)))) if v.size else 0.0
            k = int(np.argmax(np.abs(lg))) if lg.size else 0
            out.append({"constraint": label, "min": float(v.min()), "max": float(v.max()), "violation": viol,
                        "multiplier": float(lg.sum()), "sensitivity": float(-lg.sum()),
                        "active_rows": int(np.sum(np.abs(lg) > 1e-9 * max(1.0, float(np.abs(lg).max(initial=0.0))))),
                        "active_at_sigma": float(sig[k]) if lg.size and abs(lg[k]) > 0 else None})
        return out

    def _verify(self, x, run) -> dict:
        """The design is reproduced by what a user runs: a cold build and solve of designed.yaml at
        v* (cold_build) gives the same equilibrium (physical unknowns to REPRODUCE of their scales)
        and, evaluated in the design NLP, the same terms and constraint values. Without cold_build,
        a forward solve of this NLP at v* from a perturbed start."""
        tr = self.tr
        if self.cold_build is not None:
            prob, fwd = self.cold_build(run.values)
            rec = {"forward": "designed.yaml, built and solved cold", "forward_status": fwd.status,
                   "forward_method": fwd.method, "forward_iterations": fwd.iterations}
            if not fwd.success:
                return {**rec, "reproduced": False, "why": f"designed.yaml's cold solve ended {fwd.status}"}
            if prob.solver.tr.nv != tr.nv:
                return {**rec, "reproduced": False, "why": f"designed.yaml builds {prob.solver.tr.nv} unknowns, "
                        f"the design NLP {tr.nv}"}
            phys = prob.solver.tr.unpack(fwd.raw["x"])
            V2 = tr.pack(*phys)
            dx = float(np.max(np.abs(V2 - x[: tr.nv]) / (1.0 + np.abs(x[: tr.nv])))) if tr.nv else 0.0
            rec["max_equilibrium_difference"] = dx
            if dx > REPRODUCE:
                return {**rec, "reproduced": False, "why": f"designed.yaml's equilibrium differs by {dx:.2e} "
                        f"(scaled, relative, > {REPRODUCE:g})"}
            x2 = np.concatenate([V2, x[tr.nv:]])
        else:
            rng = np.random.default_rng(12345)
            V = x[: tr.nv] + PERTURBATION * rng.standard_normal(tr.nv)
            V = np.clip(V, tr.lbx, tr.ubx)
            P = np.array(self.fns(x)[2]).ravel()
            fwd = self.problem.solver.solve(P, primal_guess(V, tr.nv, tr.ng))
            rec = {"forward_status": fwd.status, "forward_method": fwd.method, "forward_iterations": fwd.iterations}
            if not fwd.success:
                return {**rec, "reproduced": False, "why": f"the forward solve ended {fwd.status}"}
            x2 = np.concatenate([fwd.raw["x"], x[tr.nv:]])
        ev = self.fns(x2)
        rms = lambda v: np.sqrt(max(float(v), 0.0))
        dterm = max([abs(rms(a) - rms(b)) / (1 + rms(b)) for a, b in zip(ev[3:], run.terms.values())] + [0.0])
        g1, g0 = np.array(ev[1]).ravel(), np.array(self.fns(x)[1]).ravel()
        dcon = float(np.max(np.abs(g1 - g0) / (1 + np.abs(g0)))) if g0.size else 0.0
        ok = dterm <= REPRODUCE and dcon <= REPRODUCE
        return {**rec, "reproduced": bool(ok), "max_term_difference": float(dterm),
                "max_constraint_difference": dcon, "why": "" if ok else
                f"terms differ by {dterm:.2e}, constraints by {dcon:.2e} (relative, > {REPRODUCE:g})"}
