"""How a sweep solves at a parameter value lam, without knowing the physics.

`ParameterPath`: lam is an NLP parameter of one `Problem` built once (growth time t, ...): every
step re-solves the same NLP with a new parameter vector. `ScenePath`: lam is any numeric scene
value (a key path such as rods.plus.stiffness.stretch); the Problem is rebuilt at each value
(`scene.with_overrides`) and warm-started from the previous point (same NLP size), which allows
natural continuation only.

Both offer: solve(lam, guess) -> (SolveResult, Problem), jacobians(x, lam) -> (G_V, G_lam or None)
of the equality system at the scaled NLP point x, factor(x, lam) -> the LU of G_V (Newton's own at
the point it converged to, when the solve kept it), clip(x) to the variable bounds.

G_V (ng_eq, nv) is a scipy CSC matrix: the Newton system's own Jacobian, evaluated into its
preallocated buffer (colloc.newton NewtonSystem.jacobian), where the problem has one; else (no
Newton system: an objective or inequality rows, solve.method ipopt) the transcription's
equality_jacobian DM, converted. G_lam = dg/dlam (ng_eq,) is `parameter_derivative`, a forward
derivative of the transcription's graph built once per path. Measured (benchmarks/sweep_cost.md,
section 5; 3D pitchfork scene): one call 1.4 / 17 / 80 ms at 20 / 200 / 800 intervals against
10 / 112 / 675 ms through the DMs (their conversion, mostly), the first 2.5 / 23 / 111 ms against
95 / 577 / 2,504 ms (the DM Function's build); the time in jacobians of natural and arclength
sweeps, 0.17-0.44 of the DM route's, with the same points and events.
"""
from __future__ import annotations

import logging

import casadi as ca
import numpy as np

from ..errors import SceneError
from ..result import SolveResult
from .linalg import Factor, to_matrix

__all__ = ["ParameterPath", "ScenePath", "parameter_derivative", "state_jacobian"]
log = logging.getLogger(__name__)


def parameter_derivative(tr, index: int) -> ca.Function:
    """(V, P) -> dg/dP_index (ng_eq,): the equality rows' derivative in the swept NLP parameter, a
    forward derivative of the transcription's own graph (built in ~3 ms, called in ~0.5 ms, at 846
    unknowns)."""
    V, P = tr.nlp["x"], tr.nlp["p"]
    e = np.zeros(P.shape[0])
    e[index] = 1.0
    return ca.Function("g_lam", [V, P], [ca.jtimes(tr.nlp["g"][: tr.ng_eq], P, ca.DM(e))])


def state_jacobian(problem, x, p):
    """G_V = dg/dV (ng_eq, nv) of `problem`'s equality rows at the scaled point x, parameters p, as
    scipy CSC: the Newton system's buffered Jacobian (a new matrix, no DM conversion), or, without
    a Newton system, the transcription's equality_jacobian DM converted (to_matrix)."""
    newton = problem.solver.newton
    if newton is not None:
        return newton.jacobian(np.asarray(x, float), p)[0]
    return to_matrix(problem.solver.tr.equality_jacobian()(x, p)[0])


def newton_factor(problem, x, p) -> Factor | None:
    """The Factor of G_V from the LU Newton kept at its converged point (x, p) (colloc.newton
    factor_at), or None (another point, IPOPT's answer, no Newton system)."""
    newton = problem.solver.newton
    kept = newton.factor_at(x, p) if newton is not None else None
    return Factor(*kept) if kept is not None else None


class ParameterPath:
    rebuilds = False

    def __init__(self, problem, name: str, label: str | None = None):
        self.problem, self.name, self.label = problem, name, label or name
        self.index = list(problem.parameter_names).index(name)
        self.tr = problem.solver.tr
        self._g_lam = None  # parameter_derivative's Function: built on the first `jacobians` call

    def p_vector(self, lam: float) -> np.ndarray:
        return self.problem.parameters({self.name: float(lam)})

    def problem_at(self, lam: float):
        """The one Problem of every value (as ScenePath.problem_at, which builds one per value)."""
        return self.problem

    def solve(self, lam: float, guess=None, finish: bool = True):
        """finish=False skips the model's summary (intermediate solves of event location). Newton
        keeps G_V's LU at the answer (Solver.solve keep_factor): `factor` reuses it."""
        try:
            self.problem.check_values({self.name: float(lam)})
        except SceneError as exc:
            return SolveResult.failed("invalid_scene", f"{self.label} = {lam:g} makes the scene invalid: {exc}",
                                      {}, 0.0), self.problem
        if not finish:
            return self.problem.solver.solve(self.p_vector(lam), guess, keep_factor=True), self.problem
        # one NLP along the path (built at the sweep's start): its continuation works in this NLP's
        # unknowns, so no rescaled build (Problem._scaled_for) is switched to mid-path
        return self.problem.solve(p={self.name: float(lam)}, guess=guess, keep_factor=True,
                                  rescale=False), self.problem

    def jacobians(self, x, lam: float):
        """(G_V as scipy CSC (ng_eq, nv), G_lam (ng_eq,)) at the scaled point x (module doc)."""
        p = self.p_vector(lam)
        if self._g_lam is None:
            self._g_lam = parameter_derivative(self.tr, self.index)
        return state_jacobian(self.problem, x, p), np.asarray(self._g_lam(x, p), float).ravel()

    def factor(self, x, lam: float) -> Factor:
        """The LU of G_V at x: Newton's own when x is the point its last solve(keep_factor=True)
        converged to at lam (no second factorisation), else a new one."""
        p = self.p_vector(lam)
        return newton_factor(self.problem, x, p) or Factor(state_jacobian(self.problem, x, p))

    def clip(self, x):
        return np.clip(x, self.tr.lbx, self.tr.ubx)


class ScenePath:
    rebuilds = True

    def __init__(self, scene, keypath: str, build):
        """build(scene) -> a Problem: the continuation kernels sit below the problem layer (its
        cold start walks with them, strategy/homotopy.py), so the driver hands its builder in."""
        self._Problem = build
        self.scene, self.name, self.label = scene, keypath, keypath
        self._cache = {}

    def problem_at(self, lam: float):
        lam = float(lam)
        if lam not in self._cache:
            if len(self._cache) > 4:  # keep the few most recent builds (bisection revisits values)
                self._cache.pop(next(iter(self._cache)))
            self._cache[lam] = self._Problem(self.scene.with_values({self.name: lam}))  # a number, no text
        return self._cache[lam]

    def solve(self, lam: float, guess=None, finish: bool = True):
        try:
            prob = self.problem_at(lam)
        except SceneError as exc:
            return SolveResult.failed("invalid_scene", f"{self.name} = {lam:g} makes the scene invalid: {exc}",
                                      {}, 0.0), None
        if guess is not None and guess.raw is not None and guess.raw["x"].size != prob.solver.tr.nv:
            log.info("NLP size changed at %s = %g: cold start", self.name, lam)
            guess = None
        return (prob.solve(guess=guess, keep_factor=True) if finish
                else prob.solver.solve(prob.parameters(), guess, keep_factor=True)), prob

    def jacobians(self, x, lam: float):
        """(G_V as scipy CSC, None: a scene value is no NLP parameter) of the problem built at lam."""
        prob = self.problem_at(lam)
        return state_jacobian(prob, x, prob.parameters()), None

    def factor(self, x, lam: float) -> Factor:
        """As ParameterPath.factor, for the problem built at lam."""
        prob = self.problem_at(lam)
        return newton_factor(prob, x, prob.parameters()) or Factor(state_jacobian(prob, x, prob.parameters()))

    def clip(self, x, lam: float | None = None):
        return x
