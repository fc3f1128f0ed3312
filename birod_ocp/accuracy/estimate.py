"""A-posteriori error of the states at the mesh points by a halved-mesh solve (Richardson).

With a scheme of order p at mesh points, e_N = x_N - x = C h^p + ..., so
x_N - x_2N = e_N (1 - 2^-p) + ...: the difference at the coarse mesh points, divided by
(1 - 2^-p), estimates the coarse error (reliable once both meshes resolve the solution, i.e. in
the asymptotic regime; the estimate of the fine solve is 2^-p times smaller). Errors are made
dimensionless by the model's state scales (as the residuals are), max over states and points.
"""
from __future__ import annotations

import numpy as np

from ..colloc.bvp import Guess
from ..colloc.solve import Solver

__all__ = ["halving_estimate", "refined_mesh", "trajectory_guess"]


def refined_mesh(mesh: np.ndarray, pieces) -> np.ndarray:
    """Split interval i of `mesh` into pieces[i] equal parts (an int applies to every interval)."""
    mesh = np.asarray(mesh, float)
    pieces = np.broadcast_to(np.asarray(pieces, int), (mesh.size - 1,))
    parts = [np.linspace(a, b, k + 1)[:-1] for a, b, k in zip(mesh[:-1], mesh[1:], pieces)]
    return np.concatenate(parts + [[1.0]])


def trajectory_guess(result) -> Guess:
    """A primal initial guess that interpolates a solved trajectory (any other mesh)."""
    tr = result.trajectory
    return Guess(x=tr.x, z=(lambda s: tr.z(s)) if tr.Zc.shape[0] else 0.0, w=np.asarray(tr.w, float))


def halving_estimate(solver: Solver, result, fine_solver: Solver | None = None):
    """(estimate, fine_result, fine_solver): the coarse solution's state error at its mesh points.

    `fine_solver` (same BVP and scheme on the halved mesh) may be passed in to reuse its NLP.
    Returns estimate = inf when the fine solve does not succeed.
    """
    if result.trajectory is None:
        return float("inf"), None, fine_solver
    mesh = solver.tr.mesh
    if fine_solver is None:
        fine_solver = solver.remeshed(refined_mesh(mesh, 2))
    fine = fine_solver.solve(result.p, trajectory_guess(result))
    if not fine.success:
        return float("inf"), fine, fine_solver
    diff = np.abs(result.trajectory.x(mesh) - fine.trajectory.x(mesh)) / solver.bvp.x_scale[:, None]
    p = solver.scheme.order
    return float(diff.max() / (1.0 - 2.0 ** -p)), fine, fine_solver
