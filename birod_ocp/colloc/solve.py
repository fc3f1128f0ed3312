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
import time

import casadi as ca
import numpy as np

from .bvp import BVP, Guess
from .newton import NewtonSystem
from .scheme import CollocationScheme
from .trajectory import Trajectory
from .transcription import Transcription
from ..result import SolveResult, classify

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
    """

    def __init__(self, bvp: BVP, scheme: CollocationScheme, mesh, tolerance: float = 1e-9,
                 max_iter: int = 500, ipopt: dict | None = None, expand: bool = False, method: str = "auto"):
        t0 = time.perf_counter()
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        self.expand, self.method, self.max_iter = expand, method, int(max_iter)
        self.bvp, self.scheme = bvp, scheme
        self.tr = Transcription(bvp, scheme, mesh)
        self.tolerance = float(tolerance)
        self.opts = dict(BASE_IPOPT, tol=0.1 * tolerance, constr_viol_tol=0.1 * tolerance,
                         acceptable_tol=tolerance, acceptable_constr_viol_tol=tolerance,
                         max_iter=int(max_iter))
        self.opts.update(ipopt or {})
        self.user_ipopt = dict(ipopt or {})
        self._solvers = {}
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
        self.build_s = time.perf_counter() - t0

    def _nlpsol(self, ipopt_opts, nlp=None, options=None):
        return ca.nlpsol("birod", "ipopt", self.tr.nlp if nlp is None else nlp,
                         {"ipopt": ipopt_opts, "print_time": False, "expand": self.expand,
                          "error_on_fail": False, **(options or {})})

    def remeshed(self, mesh) -> "Solver":
        """A solver of the same BVP and settings on another mesh (refinement, halving estimate)."""
        return Solver(self.bvp, self.scheme, mesh, tolerance=self.tolerance, max_iter=self.max_iter,
                      ipopt=self.user_ipopt, expand=self.expand, method=self.method)

    def _ipopt(self, kind: str):
        """The cold or warm-start IPOPT solver, built on first use (timed in timing['ipopt_build_s'])."""
        if kind not in self._solvers:
            t0 = time.perf_counter()
            self._solvers[kind] = self._nlpsol(dict(self.opts, **WARM_IPOPT) if kind == "warm" else self.opts)
            self.ipopt_build_s = getattr(self, "ipopt_build_s", 0.0) + time.perf_counter() - t0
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
    def solve(self, p=None, guess=None) -> SolveResult:
        b = self.bvp
        p = np.zeros(0) if p is None else np.atleast_1d(np.asarray(p, float))
        if p.shape != (b.np,):
            raise ValueError(f"expected {b.np} parameter values {b.p_names}, got {p.shape}")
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
                                      floor_tol=self.tolerance)
            solve_s = time.perf_counter() - t0
            if st["success"] or self.method == "newton":
                return self.make_result(p, V, np.zeros(self.tr.nv), np.zeros(self.tr.ng), self._objective(V, p),
                                        st, solve_s, warm=(kind == "warm"), method="newton")
            newton = {"status": st["return_status"], "iterations": st["iter_count"], "solve_s": solve_s}
            log.info("Newton ended with %s after %d iterations: IPOPT from the same start", *newton.values())
        solver = self._ipopt(kind)
        t0 = time.perf_counter()
        sol = solver(**args)
        solve_s = time.perf_counter() - t0
        res = self.make_result(p, np.array(sol["x"]).ravel(), np.array(sol["lam_x"]).ravel(),
                               np.array(sol["lam_g"]).ravel(), float(sol["f"]), solver.stats(), solve_s,
                               warm=(kind == "warm"))
        if newton is not None:
            res.fallback = newton
            res.timing["newton_s"] = newton["solve_s"]
            res.message += f" (Newton ended with {newton['status']} first; IPOPT then ran from the same start.)"
        return res

    def _objective(self, V, p) -> float:
        if not hasattr(self, "_f_fn"):
            self._f_fn = ca.Function("objective", [self.tr.nlp["x"], self.tr.nlp["p"]], [self.tr.nlp["f"]])
        return float(self._f_fn(V, p))

    def make_result(self, p, V, lam_x, lam_g, f, stats: dict, solve_s: float, warm: bool = True,
                    method: str = "ipopt") -> SolveResult:
        """The honest `SolveResult` of an NLP point V (scaled, (nv,)) with multipliers lam_x (nv,),
        lam_g (ng,), at parameters p (np,). Used by `solve` and by drivers that solve a related NLP
        built from the same transcription (e.g. the pseudo-arclength system of birod_ocp.sweep)."""
        b = self.bvp
        p = np.atleast_1d(np.asarray(p, float))
        res = {k: np.abs(np.array(v)).max(initial=0.0) for k, v in self.tr.residual_fn(V=V, P=p).items()}
        res = {k: float(v) if np.isfinite(v) else float("inf") for k, v in res.items()}
        max_res = max(res.values())
        Xc, Zc, XN, w = self.tr.unpack(V)
        traj = Trajectory(self.scheme, self.tr.mesh, Xc, Zc, XN, w, b.x_names, b.z_names, b.w_names)
        status, message, success = classify(stats.get("return_status", "unknown"), max_res, self.tolerance)
        return SolveResult(
            status=status, message=message, success=success,
            ipopt_status=stats.get("return_status", "unknown"), iterations=int(stats.get("iter_count", -1)),
            timing={"build_s": self.build_s, "solve_s": solve_s,
                    **({"ipopt_build_s": self.ipopt_build_s} if hasattr(self, "ipopt_build_s") else {})},
            nlp=self.size, max_residual=max_res, method=method,
            residuals=res, error_estimate=self.error_estimate(traj, p), trajectory=traj, p=p,
            warm_started=warm, raw={"x": V, "lam_x": lam_x, "lam_g": lam_g, "f": float(f)},
            energy=self.energy(V, p))

    def energy(self, V, p) -> dict | None:
        """The BVP's energy components {name: value} at the NLP point V (collocation quadrature,
        Transcription.energy_fn); None when the model declares no energy."""
        if self.tr.energy_fn is None:
            return None
        with np.errstate(invalid="ignore"):
            E = np.array(self.tr.energy_fn(V, p), float).ravel()
        return dict(zip(self.bvp.energy_names, map(float, E)))

    # -- a-posteriori error ----------------------------------------------------------------------
    def error_estimate(self, traj: Trajectory, p) -> float:
        """Accumulated defect of the collocation polynomials, dimensionless.

        At d+1 test points per interval, away from the collocation points, the defect
        delta = x'(s) - f(x(s), z(s), w, p, s) of the piecewise polynomial is evaluated; the
        estimate is max over states of sum_i h_i max_test |delta_i| / x_scale, a Gronwall-type
        bound on the error of the interpolant between mesh points (for Gauss-Legendre, values at
        the mesh points are superconvergent and usually far more accurate than this).
        """
        b, d = self.bvp, self.scheme.degree
        mesh = self.tr.mesh
        h = np.diff(mesh)
        tau_t = (np.arange(d + 1) + 0.5) / (d + 1)
        s = (mesh[:-1, None] + h[:, None] * tau_t[None, :]).ravel()
        X, dX, Z = traj.x(s), traj.x(s, derivative=True), traj.z(s)
        m = s.size
        if getattr(self, "_fh_map", (None, 0))[1] != m:
            self._fh_map = (self._fh.map(m), m)
        fmap = self._fh_map[0]
        f, _ = fmap(X, Z, np.tile(traj.w.reshape(-1, 1), (1, m)), np.tile(p.reshape(-1, 1), (1, m)), s)
        delta = np.abs(dX - np.array(f)) / b.x_scale[:, None]
        per_interval = delta.reshape(b.nx, -1, d + 1).max(axis=2)  # (nx, N)
        est = (per_interval * h[None, :]).sum(axis=1)
        return float(est.max()) if est.size and np.all(np.isfinite(est)) else float("inf")
