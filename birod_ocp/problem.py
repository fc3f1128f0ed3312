"""Scene -> model -> transcription -> solver, built once; `Problem.solve` re-solves with new
parameters and warm starts (sweeps and design drive this object, not the physics)."""
from __future__ import annotations

import logging

import numpy as np

from .colloc.scheme import make_scheme
from .colloc.solve import Solver
from .homotopy import LOAD_CONTINUATION, solve_by_homotopy, solve_by_load_continuation
from .models.base import sample_outputs
from .models.line import LineModel
from .models.planar import PlanarModel
from .models.spatial import SpatialModel
from .result import SolveResult

__all__ = ["Problem", "MODELS", "solve_scene", "ModelNotAvailable"]
log = logging.getLogger(__name__)

MODELS = {"line": LineModel, "planar": PlanarModel, "spatial": SpatialModel}


class ModelNotAvailable(Exception):
    """The scene is valid but its model is not implemented in this version."""


class Problem:
    """A built birod problem.

    >>> prob = Problem(scene)            # builds the NLP once
    >>> res = prob.solve()               # scene parameter values, model's initial guess
    >>> res2 = prob.solve(p={"t": 2.0}, guess=res)   # new growth time, primal-dual warm start
    """

    def __init__(self, scene, mesh=None):
        if scene.model not in MODELS:
            raise ModelNotAvailable(f"model {scene.model!r} is not available in this version of birod_ocp "
                                    f"(available: {', '.join(sorted(MODELS))})")
        self.scene = scene
        self.model = MODELS[scene.model](scene)
        self.bvp = self.model.bvp_cached
        opts = scene.data["solve"]
        self.scheme = make_scheme(opts["scheme"], opts["degree"])
        if mesh is None:
            mesh = opts.get("mesh") or np.linspace(0.0, 1.0, opts["intervals"] + 1)
        self.tolerance = opts["tolerance"]
        self.solver = Solver(self.bvp, self.scheme, mesh, tolerance=opts["tolerance"],
                             max_iter=opts["max_iter"], ipopt=opts.get("ipopt") or {},
                             method=opts.get("method", "auto"))

    @property
    def parameter_names(self) -> tuple:
        return self.bvp.p_names

    def parameters(self, p=None) -> np.ndarray:
        vals = dict(self.model.parameters)
        if p is not None:
            unknown = set(p) - set(vals)
            if unknown:
                raise KeyError(f"unknown parameter(s) {sorted(unknown)}; this problem has {sorted(vals)}")
            vals.update(p)
        return np.array([vals[n] for n in self.bvp.p_names], float)

    def solve(self, p: dict | None = None, guess=None, estimate: str = "defect") -> SolveResult:
        """Solve at parameters `p` (dict; default the scene's) from `guess` (a previous result:
        warm start). estimate='halving' replaces the cheap defect-based error_estimate by the
        halved-mesh (Richardson) estimate of the mesh-point error (one extra solve on 2N intervals,
        whose NLP is built once and cached). A failed cold solve (no guess) is retried by
        homotopy from an easier scene unless solve.homotopy is off (birod_ocp.homotopy)."""
        res = self.solver.solve(self.parameters(p), guess) if guess is not None else self._cold_start(p)
        res.error_estimate_method = "defect"
        if estimate == "halving" and res.success:
            from .accuracy.estimate import halving_estimate

            est, _, self._fine = halving_estimate(self.solver, res, getattr(self, "_fine", None))
            res.error_estimate, res.error_estimate_method = est, "halving"
        return self._finish(res)

    def _cold_start(self, p: dict | None) -> SolveResult:
        """A solve without a user guess: load continuation under large loads (so the answer is the
        equilibrium reached by loading), else a direct start from the model's guess, retried by
        homotopy if it fails -- unless solve.homotopy is off (birod_ocp.homotopy)."""
        auto = self.scene.data["solve"]["homotopy"]["mode"] == "auto"
        t = (p or {}).get("t", self.scene.data["growth"]["time"])
        load = self.model.load_number(t=t) if auto else 0.0
        res, record = None, None
        if load > LOAD_CONTINUATION:  # large loads: load it quasi-statically
            res, record = solve_by_load_continuation(self, p, load)
        if res is None:
            res = self.solver.solve(self.parameters(p), self.model.guess())
            if record is not None:
                res.homotopy = record
                res.message += (f" ({record['reason']}: this direct start may have found another equilibrium "
                                "than the one reached by loading; raise solve.homotopy.max_steps or sweep the load.)")
            elif auto and not res.success and res.status != "invalid_guess":
                res = solve_by_homotopy(self, p, res)
        return res

    def solve_to_target(self, target: float, p: dict | None = None, guess=None, max_intervals: int = 4096):
        """Refine the mesh until the halved-mesh error estimate is <= target (solve.target_error);
        the refined solver replaces this problem's solver. Non-success 'target_not_reached' when
        the interval limit stops the refinement."""
        from .accuracy.estimate import trajectory_guess
        from .accuracy.refine import refine_to_target

        homotopy = None
        if guess is None:  # the same cold start as solve(): load continuation / homotopy first
            start = self._cold_start(p)
            homotopy = start.homotopy
            guess = trajectory_guess(start) if start.success else self.model.guess()
        res, self.solver, ref = refine_to_target(self.solver, guess, self.parameters(p), target,
                                                 max_intervals=max_intervals)
        self._fine = None  # the cached halving solver belonged to the old mesh
        res.homotopy = res.homotopy or homotopy
        res.error_estimate_method = "halving"
        res.refinement = ref.to_dict()
        return self._finish(res)

    def solve_scene_settings(self) -> SolveResult:
        """Solve as the scene's solve block asks (target_error -> refinement; estimate method)."""
        opts = self.scene.data["solve"]
        if opts.get("target_error") is not None:
            return self.solve_to_target(opts["target_error"], max_intervals=opts.get("max_intervals", 4096))
        return self.solve(estimate=opts.get("estimate", "halving"))

    def finish(self, res: SolveResult) -> SolveResult:
        """Attach model, effects, parameter values and the model's summary to a result of this
        problem's solver, e.g. a point solved by a driver's related NLP (pseudo-arclength sweeps)."""
        return self._finish(res)

    def _finish(self, res: SolveResult) -> SolveResult:
        res.model = self.scene.model
        res.effects = list(self.model.effects)
        res.parameters = dict(zip(self.bvp.p_names, map(float, res.p if res.p is not None else [])))
        if res.trajectory is not None and np.isfinite(res.max_residual):
            try:
                res.summary = self.model.summary(res)
            except Exception as exc:  # a summary must never hide the solve status
                log.warning("summary failed: %s", exc)
                res.summary = {}
        if res.success and self.scene.data["solve"].get("stability", "off") == "on":
            self.assess_stability(res)
        return res

    def assess_stability(self, res: SolveResult, keep_modes: bool = False) -> dict:
        """Attach the stability block (birod_ocp.stability) to a successful result of this problem's
        solver; an unstable equilibrium keeps success but says so in its message."""
        from . import stability

        if res.raw is None or np.size(res.raw["x"]) != self.solver.tr.nv:
            return None
        res.stability = stability.assess(self.solver, res, nonconservative=getattr(self.model, "nonconservative", ()),
                                         keep_modes=keep_modes)
        res.message += stability.message(res.stability)
        if res.stability.get("index") is not None:  # compact, so sweep tables get an index column
            lam = res.stability["lowest_eigenvalues"]
            res.summary["stability"] = {"index": res.stability["index"],
                                        "lowest_eigenvalue": lam[0] if lam else float("nan")}
        return res.stability

    def samples(self, res: SolveResult, m: int) -> dict:
        """Arc-length samples of every state and output (for solution.npz)."""
        sigma = np.linspace(0.0, 1.0, m)
        out = {"sigma": sigma}
        out.update(sample_outputs(self.model, res, sigma))
        return out


def solve_scene(scene) -> tuple[Problem, SolveResult]:
    prob = Problem(scene)
    return prob, prob.solve()
