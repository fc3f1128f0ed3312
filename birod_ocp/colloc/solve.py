"""IPOPT on a `Transcription`: built once, re-solved with new parameters and warm starts.

Success is honest: IPOPT must report convergence *and* the dimensionless residuals of the
collocation, algebraic, continuity and boundary equations (unscaled by IPOPT: divided only by
the model's physical scales) must all be below `tolerance`.
"""
from __future__ import annotations

import logging
import time

import casadi as ca
import numpy as np

from .bvp import BVP, Guess
from .scheme import CollocationScheme
from .trajectory import Trajectory
from .transcription import Transcription
from ..result import SolveResult, classify

__all__ = ["Solver"]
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
                 max_iter: int = 500, ipopt: dict | None = None, expand: bool = False):
        t0 = time.perf_counter()
        self.expand = expand
        self.bvp, self.scheme = bvp, scheme
        self.tr = Transcription(bvp, scheme, mesh)
        self.tolerance = float(tolerance)
        self.opts = dict(BASE_IPOPT, tol=0.1 * tolerance, constr_viol_tol=0.1 * tolerance,
                         acceptable_tol=tolerance, acceptable_constr_viol_tol=tolerance,
                         max_iter=int(max_iter))
        self.opts.update(ipopt or {})
        self._solvers = {"cold": self._nlpsol(self.opts)}
        self._fh = ca.Function("fh", [bvp.x, bvp.z, bvp.w, bvp.p, bvp.s], [bvp.f, bvp.h])
        self.build_s = time.perf_counter() - t0

    def _nlpsol(self, ipopt_opts, nlp=None, options=None):
        return ca.nlpsol("birod", "ipopt", self.tr.nlp if nlp is None else nlp,
                         {"ipopt": ipopt_opts, "print_time": False, "expand": self.expand,
                          "error_on_fail": False, **(options or {})})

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
            args.update(x0=guess.raw["x"], lam_x0=guess.raw["lam_x"], lam_g0=guess.raw["lam_g"])
            kind = "warm"
        else:
            args["x0"] = self.initial_vector(guess if isinstance(guess, Guess) else Guess())
        if not np.all(np.isfinite(args["x0"])):
            return SolveResult.failed("invalid_guess", "The initial guess contains NaN or inf. "
                                      "Give a finite guess (or none: the model's default).", self.size,
                                      self.build_s)
        if kind == "warm" and "warm" not in self._solvers:
            self._solvers["warm"] = self._nlpsol(dict(self.opts, **WARM_IPOPT))
        solver = self._solvers[kind]
        t0 = time.perf_counter()
        sol = solver(**args)
        solve_s = time.perf_counter() - t0
        return self.make_result(p, np.array(sol["x"]).ravel(), np.array(sol["lam_x"]).ravel(),
                                np.array(sol["lam_g"]).ravel(), float(sol["f"]), solver.stats(), solve_s,
                                warm=(kind == "warm"))

    def make_result(self, p, V, lam_x, lam_g, f, stats: dict, solve_s: float, warm: bool = True) -> SolveResult:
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
            timing={"build_s": self.build_s, "solve_s": solve_s}, nlp=self.size, max_residual=max_res,
            residuals=res, error_estimate=self.error_estimate(traj, p), trajectory=traj, p=p,
            warm_started=warm, raw={"x": V, "lam_x": lam_x, "lam_g": lam_g, "f": float(f)})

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
        fmap = self._fh.map(m)
        f, _ = fmap(X, Z, np.tile(traj.w.reshape(-1, 1), (1, m)), np.tile(p.reshape(-1, 1), (1, m)), s)
        delta = np.abs(dX - np.array(f)) / b.x_scale[:, None]
        per_interval = delta.reshape(b.nx, -1, d + 1).max(axis=2)  # (nx, N)
        est = (per_interval * h[None, :]).sum(axis=1)
        return float(est.max()) if est.size and np.all(np.isfinite(est)) else float("inf")
