"""The solver of a `Transcription`: built once, re-solved with new parameters and warm starts.

method 'auto' (default): a square equilibrium system (no design objective, no inequalities) is
solved by damped Newton with a sparse factorisation (colloc.newton; no KKT system, ~5x cheaper per
iteration than IPOPT + MUMPS), falling back to IPOPT from the same start if Newton fails (line
search stalls, singular Jacobian, NaN, a bound violated). 'newton': Newton only. 'ipopt': IPOPT
only (design problems always use IPOPT). IPOPT is built on first use.

Success is honest: the method must report convergence *and* the dimensionless residuals of the
collocation, algebraic, continuity and boundary equations (unscaled by IPOPT: divided only by
the model's physical scales) must all be below `tolerance`.
"""
from __future__ import annotations

import logging
import threading
import time
from functools import cached_property

import casadi as ca
import numpy as np

from .bvp import BVP, Guess
from .cache import STRUCTURES, structure_key
from .evaluation import RESIDUALS, Evaluation
from .ipopt_status import IpoptOutcome
from .newton import NewtonStats, NewtonSystem
from .scheme import CollocationScheme
from .trajectory import Trajectory
from .transcription import Transcription
from ..result import SolveResult, classify
from ..threads import apply as apply_threads

__all__ = ["Solver", "METHODS"]
METHODS = ("auto", "newton", "ipopt")
# method auto: Newton gets this many iterations before IPOPT takes over. A start inside Newton's
# region of quadratic convergence needs < 10; measured on the g = 5 all-branches enumeration,
# uncapped damped Newton crawled for up to ~300 iterations (30 s) where IPOPT needs ~30 (4 s).
AUTO_NEWTON_MAX_ITER = 30
log = logging.getLogger(__name__)

# Settings measured to matter (issue 2): without these, MUMPS' scaling/permutation stalled for
# ~90 s on a 3,202-unknown square collocation system; with them it solved in 2 iterations.
BASE_IPOPT = {
    "mumps_permuting_scaling": 0,
    "mumps_scaling": 0,
    "sb": "yes",
    "print_level": 0,
    "option_file_name": "",  # never read ./ipopt.opt (it could make IPOPT write files anywhere: issue 32)
}
WARM_IPOPT = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-9,
}


class Solver:
    """Collocation NLP of `bvp`; call `solve(p, guess)` any number of times.

    `guess`: a `Guess`, or a previous `SolveResult` of this solver (primal-dual warm start).
    `threads`: solve.threads (``auto`` | int), the BLAS thread count set before every solve
    (birod_ocp.threads; the environment variable BIROD_THREADS wins).
    """

    def __init__(self, bvp: BVP, scheme: CollocationScheme, mesh, tolerance: float = 1e-9,
                 max_iter: int = 500, ipopt: dict | None = None, expand: bool = False, method: str = "auto",
                 threads=1, probes: tuple = ()):
        """probes: the outputs every result's consumers read (colloc.evaluation.Probe: the model's
        summary, the balance check), evaluated with the result's checks in one call (SolveResult.samples)."""
        t0 = time.perf_counter()
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        self.expand, self.method, self.max_iter = expand, method, int(max_iter)
        self.bvp, self.scheme = bvp, scheme
        self.tr = Transcription(bvp, scheme, mesh)
        self.threads = threads  # solve.threads: birod_ocp.threads applies it before every solve
        apply_threads(threads, self.tr.nv)
        self.tolerance = float(tolerance)
        self.opts = dict(BASE_IPOPT, tol=0.1 * tolerance, constr_viol_tol=0.1 * tolerance,
                         acceptable_tol=tolerance, acceptable_constr_viol_tol=tolerance,
                         max_iter=int(max_iter))
        self.opts.update(ipopt or {})
        self.user_ipopt = dict(ipopt or {})
        self._solvers = {}
        self.ipopt_build_s: float | None = None  # IPOPT's build time, once an IPOPT solver is built (_ipopt)
        self.newton = None
        if method != "ipopt":
            if not self.tr.is_square:
                if method == "newton":
                    raise ValueError("solve.method 'newton' needs a square equilibrium system; this problem "
                                     "has an objective or inequalities: use 'auto' or 'ipopt'")
            else:
                self.newton = NewtonSystem(self.tr)
        if self.newton is None:
            self._ipopt("cold")
        self._fh = ca.Function("fh", [bvp.x, bvp.z, bvp.w, bvp.p, bvp.s], [bvp.f, bvp.h])
        self.probes = tuple(probes)
        self._evaluation = None  # colloc.evaluation.Evaluation, built by the first make_result
        self.build_s = time.perf_counter() - t0

    def _nlpsol(self, ipopt_opts, nlp=None, options=None):
        return ca.nlpsol("birod", "ipopt", self.tr.nlp if nlp is None else nlp,
                         {"ipopt": ipopt_opts, "print_time": False, "expand": self.expand,
                          "error_on_fail": False, **(options or {})})

    def remeshed(self, mesh) -> "Solver":
        """A solver of the same BVP and settings on another mesh (refinement, halving estimate)."""
        return Solver(self.bvp, self.scheme, mesh, tolerance=self.tolerance, max_iter=self.max_iter,
                      ipopt=self.user_ipopt, expand=self.expand, method=self.method, threads=self.threads,
                      probes=self.probes)

    def _ipopt(self, kind: str):
        """The cold or warm-start IPOPT solver, built on first use (timed in timing['ipopt_build_s'])."""
        if kind not in self._solvers:
            t0 = time.perf_counter()
            opts = dict(self.opts, **WARM_IPOPT) if kind == "warm" else self.opts
            # shared per structure and options, and per thread (an nlpsol's stats() are its last call's)
            try:
                key = structure_key("ipopt", self.tr.key, opts, self.expand, threading.get_ident())
            except TypeError:  # an option value the key cannot hold: this solver's own
                self._solvers[kind] = self._nlpsol(opts)
            else:
                self._solvers[kind] = STRUCTURES.memory(key, lambda: self._nlpsol(opts), self.tr.nv)
            apply_threads(self.threads, self.tr.nv)  # a BLAS the IPOPT plugin loaded, before its first solve
            self.ipopt_build_s = (self.ipopt_build_s or 0.0) + time.perf_counter() - t0
        return self._solvers[kind]

    def warm_nlpsol(self, nlp: dict, options: dict | None = None):
        """IPOPT for a related NLP built from this transcription (e.g. the pseudo-arclength system
        of birod_ocp.sweep), with this solver's IPOPT options and the warm-start settings;
        `options`: extra nlpsol options (e.g. a hand-built 'jac_g')."""
        return self._nlpsol(dict(self.opts, **WARM_IPOPT), nlp, options)

    @property
    def size(self) -> dict:
        return {"variables": int(self.tr.nv), "constraints": int(self.tr.ng),
                "intervals": int(self.tr.N), "degree": int(self.scheme.degree), "scheme": self.scheme.name}

    # -- guesses --------------------------------------------------------------------------------
    def initial_vector(self, guess: Guess) -> np.ndarray:
        b = self.bvp
        xs, zs = self.tr.node_points()
        Xc = Guess.sample(guess.x, xs, b.nx)
        Zc = Guess.sample(guess.z, zs, b.nz)
        XN = Guess.sample(guess.x, np.array([1.0]), b.nx)[:, 0]
        w = np.broadcast_to(np.asarray(guess.w, float), (b.nw,)) if b.nw else np.zeros(0)
        return self.tr.pack(Xc, Zc, XN, w)

    # -- solve ----------------------------------------------------------------------------------
    def solve(self, p=None, guess=None, keep_factor: bool = False) -> SolveResult:
        """keep_factor: Newton keeps the LU of the Jacobian at its converged point (newton.factor_at),
        for a continuation's determinant test."""
        b = self.bvp
        p = np.zeros(0) if p is None else np.atleast_1d(np.asarray(p, float))
        if p.shape != (b.np,):
            raise ValueError(f"expected {b.np} parameter values {b.p_names}, got {p.shape}")
        apply_threads(self.threads, self.tr.nv)  # ~60 us when nothing changed (birod_ocp.threads)
        args = {"p": p, "lbx": self.tr.lbx, "ubx": self.tr.ubx, "lbg": self.tr.lbg, "ubg": self.tr.ubg}
        kind = "cold"
        if isinstance(guess, SolveResult) and guess.raw is not None:
            if np.size(guess.raw["x"]) != self.tr.nv:
                return SolveResult.failed("invalid_guess", f"The warm-start result has {np.size(guess.raw['x'])} "
                                          f"unknowns, this NLP {self.tr.nv} (another mesh or problem). Pass "
                                          "birod_ocp.accuracy.estimate.trajectory_guess(result) to start from its "
                                          "trajectory instead.", self.size, self.build_s)
            args.update(x0=guess.raw["x"], lam_x0=guess.raw["lam_x"], lam_g0=guess.raw["lam_g"])
            kind = "warm"
        else:
            args["x0"] = self.initial_vector(guess if isinstance(guess, Guess) else Guess())
        if not np.all(np.isfinite(args["x0"])):
            return SolveResult.failed("invalid_guess", "The initial guess contains NaN or inf. "
                                      "Give a finite guess (or none: the model's default).", self.size,
                                      self.build_s)
        newton = None
        if self.newton is not None:
            t0 = time.perf_counter()
            cap = self.max_iter if self.method == "newton" else min(self.max_iter, AUTO_NEWTON_MAX_ITER)
            V, st = self.newton.solve(args["x0"], p, ftol=0.1 * self.tolerance, max_iter=cap,
                                      floor_tol=self.tolerance, keep_factor=keep_factor)
            solve_s = time.perf_counter() - t0
            if st.success or self.method == "newton":
                return self.make_result(p, V, np.zeros(self.tr.nv), np.zeros(self.tr.ng), None,
                                        st, solve_s, warm=(kind == "warm"), method="newton")
            newton = {"status": st.status.value, "iterations": st.iterations, "solve_s": solve_s}
            log.info("Newton ended with %s after %d iterations: IPOPT from the same start", newton["status"],
                     newton["iterations"])
        solver = self._ipopt(kind)
        t0 = time.perf_counter()
        sol = solver(**args)
        solve_s = time.perf_counter() - t0
        res = self.make_result(p, np.array(sol["x"]).ravel(), np.array(sol["lam_x"]).ravel(),
                               np.array(sol["lam_g"]).ravel(), float(sol["f"]), solver.stats(), solve_s,
                               warm=(kind == "warm"))
        if newton is not None:
            res = res.replace(fallback=newton, timing={**res.timing, "newton_s": newton["solve_s"]},
                              message=res.message + f" (Newton ended with {newton['status']} first; IPOPT then "
                              "ran from the same start.)")
        return res

    def evaluate(self, V, p) -> dict:
        """Everything a result reads at the NLP point V (nv,) and parameters p (np,), from one call
        (colloc.evaluation): residual blocks, scaled trajectories, objective, energy, the error
        estimate's defect and every probe's outputs, as numpy arrays."""
        if self._evaluation is None:
            self._evaluation = Evaluation(self.tr, self._fh, self.probes)
        return self._evaluation(V, p)

    def make_result(self, p, V, lam_x, lam_g, f, stats: dict | NewtonStats, solve_s: float, warm: bool = True,
                    method: str = "ipopt") -> SolveResult:
        """The honest `SolveResult` of an NLP point V (scaled, (nv,)) with multipliers lam_x (nv,),
        lam_g (ng,), at parameters p (np,); f: the objective's value (None: evaluated here); stats:
        the solver's outcome, IPOPT's stats (solver.stats()) or Newton's NewtonStats, each in its
        own status space (result.classify maps both). Used by
        `solve` and by drivers that solve a related NLP built from the same transcription (e.g. the
        pseudo-arclength system of birod_ocp.sweep). One evaluation (`evaluate`) gives the residual
        check, the error estimate, the energy and the probes' samples (SolveResult.samples)."""
        b = self.bvp
        p = np.atleast_1d(np.asarray(p, float))
        V = np.asarray(V, float)
        ev = self.evaluate(V, p)
        res = {k: np.abs(ev[k]).max(initial=0.0) for k in sorted(RESIDUALS)}  # residual_fn(V=, P=)'s order
        res = {k: float(v) if np.isfinite(v) else float("inf") for k, v in res.items()}
        max_res = max(res.values())
        Xc, Zc = ev["Xc"] * b.x_scale[:, None], ev["Zc"] * b.z_scale[:, None]  # physical (Transcription.unpack)
        XN, w = ev["XN"].ravel() * b.x_scale, ev["w"].ravel() * b.w_scale
        traj = Trajectory(self.scheme, self.tr.mesh, Xc, Zc, XN, w, b.x_names, b.z_names, b.w_names)
        ineq = self.inequality_violation(V, p) if self.tr.ng > self.tr.ng_eq else None
        # Newton solves square systems only: their solution is locally the only feasible point, so
        # it is stationary with lam = -J^-T grad f; it returns no multipliers to check
        kkt = self.kkt_residual(V, p, lam_x, lam_g) if self.has_objective and method == "ipopt" else None
        outcome = stats if isinstance(stats, NewtonStats) else IpoptOutcome.of(stats)
        status, message, success = classify(outcome.status, max_res, self.tolerance, inequality=ineq, kkt=kkt)
        energy = None
        if "energy" in ev:
            energy = dict(zip(b.energy_names, map(float, ev["energy"].ravel())))
        samples = {pr.name: {k: ev["probe:" + pr.name][i:i + n].ravel() for k, i, n in pr.layout}
                   for pr in self.probes}
        return SolveResult(
            status=status, message=message, success=success,
            solver_status=str(outcome.status), iterations=int(outcome.iterations),
            timing={"build_s": self.build_s, "solve_s": solve_s,
                    **({"ipopt_build_s": self.ipopt_build_s} if self.ipopt_build_s is not None else {})},
            nlp=self.size, max_residual=max_res, method=method, residuals=res,
            error_estimate=defect_estimate(ev["delta"], np.diff(self.tr.mesh), self.scheme.degree),
            trajectory=traj, p=p, warm_started=warm,
            raw={"x": V, "lam_x": lam_x, "lam_g": lam_g, "f": float(ev["objective"][0, 0] if f is None else f)},
            inequality_violation=ineq, kkt_residual=kkt, energy=energy, samples=samples or None)

    # -- optimality checks (result.classify decides with them) -------------------------------------
    @property
    def has_objective(self) -> bool:
        return self.bvp.quad is not None or self.bvp.terminal is not None

    @cached_property
    def _checks(self) -> ca.Function:
        """(V, P, lam_g) -> (inequality rows c (nc N d,), grad f (nv,), J_g^T lam_g (nv,)), built once
        per structure (colloc.cache)."""
        tr = self.tr

        def build():
            V, P, g, f = tr.nlp["x"], tr.nlp["p"], tr.nlp["g"], tr.nlp["f"]
            lam = ca.MX.sym("lam_g", tr.ng)
            return ca.Function("checks", [V, P, lam], [g[tr.ng_eq:], ca.gradient(f, V), ca.jtimes(g, V, lam, True)])

        return STRUCTURES.memory(structure_key("checks", tr.key), build, tr.nv)

    def inequality_violation(self, V, p) -> float:
        """max over the inequality rows of max(lb - c, c - ub, 0), in the units of the model's c."""
        c = np.array(self._checks(V, p, np.zeros(self.tr.ng))[0]).ravel()
        lb, ub = self.tr.lbg[self.tr.ng_eq:], self.tr.ubg[self.tr.ng_eq:]
        v = np.maximum(np.maximum(lb - c, c - ub), 0.0).max(initial=0.0)
        return float(v) if np.isfinite(v) else float("inf")

    def kkt_residual(self, V, p, lam_x, lam_g) -> float:
        """KKT residual of the point V (scaled unknowns) with the solver's multipliers, relative:
            |grad f + J_g^T lam_g' + lam_x'|_inf / max(|grad f|_inf, |J_g^T lam_g'|_inf, |lam_x'|_inf)
        for the Lagrangian f + lam_g^T g + lam_x^T V (CasADi's sign convention), where lam' keeps
        only what the KKT conditions allow: every equality row's multiplier; an inequality row's or
        a bound's only if it is active (slack <= sqrt(tolerance) max(1, |bound|)) and of the right
        sign (>= 0 at an upper bound, <= 0 at a lower one). So stationarity, complementarity and
        dual feasibility are one number. Relative to the largest term, it is O(1) whenever the
        terms do not cancel -- wrong multipliers, a point that is not stationary, an interior
        point held by a barrier multiplier -- whatever the objective's magnitude, where IPOPT's
        own scaled dual infeasibility (objective scaling, multiplier scaling s_d) can be tiny.
        0 when every term vanishes; Newton results (no multipliers) are not checked."""
        tr = self.tr
        V, lam_x, lam_g = (np.asarray(a, float).ravel() for a in (V, lam_x, lam_g))
        c = np.array(self._checks(V, p, lam_g)[0]).ravel()
        lam_g = lam_g.copy()
        lam_g[tr.ng_eq:] = active_multipliers(c, tr.lbg[tr.ng_eq:], tr.ubg[tr.ng_eq:], lam_g[tr.ng_eq:],
                                               np.sqrt(self.tolerance))
        lam_x = active_multipliers(V, tr.lbx, tr.ubx, lam_x, np.sqrt(self.tolerance))
        _, gf, jtl = (np.array(v).ravel() for v in self._checks(V, p, lam_g))
        return relative_kkt(gf, jtl, lam_x)

    def energy(self, V, p) -> dict | None:
        """The BVP's energy components {name: value} at the NLP point V (collocation quadrature,
        Transcription.energy_fn); None when the model declares no energy."""
        if self.tr.energy_fn is None:
            return None
        return dict(zip(self.bvp.energy_names, map(float, self.evaluate(V, p)["energy"].ravel())))


def defect_estimate(delta, h, degree: int) -> float:
    """Accumulated defect of the collocation polynomials, dimensionless: delta (nx, N (d+1)) the
    scaled defect |x'(s) - f(x(s), z(s), w, p, s)| / x_scale at d+1 test points per interval
    away from the collocation points (colloc.evaluation.defect_points), h (N,) the interval lengths.
    The estimate is max over states of sum_i h_i max_test delta_i, a Gronwall-type bound on the
    error of the interpolant between mesh points (for Gauss-Legendre, values at the mesh points
    are superconvergent and usually far more accurate than this)."""
    per_interval = np.asarray(delta).reshape(delta.shape[0], -1, degree + 1).max(axis=2)  # (nx, N)
    est = (per_interval * h[None, :]).sum(axis=1)
    return float(est.max()) if est.size and np.all(np.isfinite(est)) else float("inf")


def relative_kkt(gf, jtl, lam_x, floor: float = 0.0) -> float:
    """|gf + jtl + lam_x|_inf / max(|gf|_inf, |jtl|_inf, |lam_x|_inf, floor) (0 when all vanish,
    inf if not finite): gf the objective's gradient, jtl = J_g^T lam_g, multipliers filtered by
    active_multipliers. `floor`: a scale below which the terms are round-off (an optimum where
    the objective and every multiplier vanish, e.g. a target met exactly, has all three terms at
    rounding level, and their ratio means nothing). Shared by the Solver's and the design NLP's
    success checks."""
    r = np.abs(gf + jtl + lam_x).max(initial=0.0)
    den = max(np.abs(gf).max(initial=0.0), np.abs(jtl).max(initial=0.0), np.abs(lam_x).max(initial=0.0), floor)
    if not np.isfinite(r) or not np.isfinite(den):
        return float("inf")
    return float(r / den) if den > 0 else 0.0


def active_multipliers(v, lb, ub, lam, rtol):
    """lam (n,) with what an inactive bound or a wrong sign does not allow set to 0: at an active
    upper bound lam >= 0, at an active lower bound lam <= 0 (lb == ub: an equality, any sign)."""
    with np.errstate(invalid="ignore"):
        up = np.isfinite(ub) & (ub - v <= rtol * np.maximum(1.0, np.abs(ub)))
        lo = np.isfinite(lb) & (v - lb <= rtol * np.maximum(1.0, np.abs(lb)))
    return np.where(up & lo, lam, np.where(up, np.maximum(lam, 0.0), np.where(lo, np.minimum(lam, 0.0), 0.0)))
