"""Mesh refinement to a requested accuracy (solve.target_error).

Loop: solve on the current mesh; estimate the mesh-point error by a halved-mesh solve; stop when
it is below the target. Otherwise equidistribute: the local defect indicator of interval i,
eta_i = h_i max |x' - f| / scale (the terms of Solver.error_estimate), converges like h^(d+1),
so interval i is split into ceil((eta_i / eta*)^(1/(d+1))) pieces with eta* = target / N, at most
8 and at least 1; a uniform halving is forced when that would not refine at all. Each new mesh
is warm-started from the previous solution.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from ..colloc.solve import Solver
from ..result import target_not_reached
from .estimate import halving_estimate, refined_mesh, trajectory_guess

__all__ = ["refine_to_target", "Refinement"]
log = logging.getLogger(__name__)


@dataclass
class Refinement:
    target: float
    achieved: float
    reached: bool
    meshes: list = field(default_factory=list)  # intervals per iteration
    estimates: list = field(default_factory=list)
    iterations: int = 0  # total solver iterations (Newton or IPOPT)
    wall_s: float = 0.0

    def to_dict(self) -> dict:
        return {"target": self.target, "achieved": self.achieved, "reached": self.reached,
                "intervals": self.meshes, "estimates": self.estimates, "ipopt_iterations": self.iterations,
                "wall_s": self.wall_s}


def local_indicators(solver: Solver, result) -> np.ndarray:
    """eta_i (N,): h_i max over test points and states of the scaled defect."""
    tr, b, d = result.trajectory, solver.bvp, solver.scheme.degree
    mesh = solver.tr.mesh
    h = np.diff(mesh)
    tau = (np.arange(d + 1) + 0.5) / (d + 1)
    s = (mesh[:-1, None] + h[:, None] * tau[None, :]).ravel()
    m = s.size
    f, _ = solver._fh.map(m)(tr.x(s), tr.z(s), np.tile(np.reshape(tr.w, (-1, 1)), (1, m)),
                             solver.bvp.p_at(result.p, s), s)
    delta = np.abs(tr.x(s, derivative=True) - np.array(f)) / b.x_scale[:, None]
    return delta.reshape(b.nx, -1, d + 1).max(axis=(0, 2)) * h


def refine_to_target(solver: Solver, guess, p, target: float, max_intervals: int = 4096,
                     max_rounds: int = 12):
    """(result, solver, refinement): the first solution whose halved-mesh estimate <= target."""
    t0 = time.perf_counter()
    ref = Refinement(target=target, achieved=float("inf"), reached=False)
    res = solver.solve(p, guess)
    for _ in range(max_rounds):
        ref.iterations += max(res.iterations, 0)
        ref.meshes.append(int(solver.tr.N))
        if not res.success:
            break
        est, fine, _ = halving_estimate(solver, res)
        if fine is not None:
            ref.iterations += max(fine.iterations, 0)
        ref.estimates.append(est)
        ref.achieved = est
        if est <= target:
            ref.reached = True
            break
        eta = local_indicators(solver, res)
        star = target / eta.size
        pieces = np.clip(np.ceil((eta / star) ** (1.0 / (solver.scheme.degree + 1))), 1, 8).astype(int)
        if pieces.max() == 1:
            pieces[:] = 2
        mesh = refined_mesh(solver.tr.mesh, pieces)
        if mesh.size - 1 > max_intervals:
            log.info("refinement stopped: %d intervals needed, limit %d", mesh.size - 1, max_intervals)
            break
        solver = solver.remeshed(mesh)
        res = solver.solve(p, trajectory_guess(res))
    ref.wall_s = time.perf_counter() - t0
    res = res.replace(error_estimate=ref.achieved if np.isfinite(ref.achieved) else res.error_estimate)
    if res.success and not ref.reached:
        res = target_not_reached(res, ref.meshes[-1], ref.achieved, target)
    return res, solver, ref
