"""Stability of computed equilibria (issue 13): the index of the second variation of the total
energy (elastic + glue + load potential, the BVP's one energy functional) on the discrete
constraint manifold of the configuration, on the mesh the equilibrium was solved on.

    block = assess(solver, result)      # the JSON 'stability' block (modes kept out of it)

formulation.py: the energy formulation (configuration unknowns, kinematic rows, multipliers).
assembly.py:    its gradient, Jacobian and Hessian, assembled per interval.
cache.py:       one formulation per transcription, built at the first assessment.
index.py:       inertia (index) and the lowest eigenvalues / modes.
jacobi.py:      an independent route for inextensible planar rods (conjugate points).
"""
from __future__ import annotations

import logging

import numpy as np

from .cache import FORMULATIONS, FormulationCache
from .formulation import EnergyFormulation, NotVariational
from .index import second_variation

__all__ = ["assess", "formulation", "message", "EnergyFormulation", "NotVariational", "FORMULATIONS",
           "FormulationCache"]
log = logging.getLogger(__name__)


def formulation(tr) -> EnergyFormulation:
    """The energy formulation of a transcription, built on the first call (FORMULATIONS)."""
    return FORMULATIONS.get(tr)


def assess(solver, result, k: int = 4, nonconservative=(), keep_modes: bool = False) -> dict:
    """The stability block of `result` (a success of `solver`): index, stable, marginal, the
    k + index lowest eigenvalues, method, cost. Loads without a potential (`nonconservative`, e.g.
    3D dead couples) make the energy criterion inapplicable: then {'index': None, 'reason': ...}."""
    if nonconservative:
        return {"index": None, "stable": None, "method": "none",
                "reason": "loads without a potential (" + ", ".join(nonconservative) + "): the energy "
                          "criterion does not apply"}
    try:
        block = second_variation(formulation(solver.tr), result.raw["x"], result.p, k, result.error_estimate,
                                 modes=keep_modes)
    except (NotVariational, ArithmeticError, RuntimeError) as exc:
        log.warning("stability not assessed: %s", exc)
        return {"index": None, "stable": None, "method": "none", "reason": str(exc)}
    modes = block.pop("_modes")
    if keep_modes:
        block["modes"] = modes
    n_neg = int(np.count_nonzero(np.asarray(block["lowest_eigenvalues"]) < 0))
    if n_neg != block["index"]:  # the two counts are independent: say so rather than pick one
        block["warning"] = (f"{n_neg} negative eigenvalues found against index {block['index']} from the "
                            "inertia (a marginal mode, or eigenvalues beyond those computed)")
    return block


def message(block: dict) -> str:
    """A sentence for the result's message ('' when stable or not assessed)."""
    if not block or block.get("index") is None:
        return ""
    if not block["lowest_eigenvalues"]:
        return ""
    lam = block["lowest_eigenvalues"][0]
    if block["index"] > 0:
        return (f" UNSTABLE equilibrium: index {block['index']} ({block['index']} direction(s) lower the "
                f"energy; lowest eigenvalue {lam:.4g}). The equations are solved, but a real birod would "
                "leave this state: look for a stable neighbour (perturb along the unstable mode, or sweep "
                "the load from an easier state).")
    if block["marginal"]:
        return f" Marginally stable: lowest eigenvalue {lam:.3g} (near a bifurcation or a neutral mode)."
    return ""
