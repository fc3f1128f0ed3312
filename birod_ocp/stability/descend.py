"""Leave an unstable equilibrium along its unstable mode (issue 13, item 3, as an API function).

    res2 = descend(problem, res)      # res unstable -> a stable equilibrium of lower energy nearby

The lowest eigenmode of the second variation (birod_ocp.stability.index: a direction tangent to
the kinematic constraint manifold, along which the energy decreases) is added to the
configuration with amplitude +-`amplitude` (the mode normalised to max 1 over the states:
radians, lengths / L0-). From there the energy itself is minimised on the discrete constraint
manifold (IPOPT on min E(q) s.t. c(q) = 0, the other unknowns held: a true descent, unlike Newton
on the equilibrium equations, which falls back to the unstable state from small kicks), and the
full equilibrium system is then solved from that configuration (Newton; the stresses follow).
Of both signs, the converged result of lowest total energy is returned (None if neither).
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from . import formulation

__all__ = ["descend"]


def _minimiser(form):
    """IPOPT for min E(V) s.t. the kinematic rows of g = 0 (built once per formulation)."""
    solver = form.__dict__.get("_minimiser")
    if solver is None:
        tr = form.tr
        V, P = tr.nlp["x"], tr.nlp["p"]
        nlp = {"x": V, "p": P, "f": ca.sum1(tr.energy_fn(V, P)) / tr.bvp.energy_scale,
               "g": tr.nlp["g"][form.rows.tolist()]}
        solver = form.__dict__["_minimiser"] = ca.nlpsol(
            "descend", "ipopt", nlp, {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12, "max_iter": 500},
                                      "print_time": False, "error_on_fail": False})
    return solver


def descend(problem, res, amplitude: float = 0.1, p: dict | None = None):
    st = problem.assess_stability(res, keep_modes=True).stability
    if st is None or not st.get("index"):
        return res
    form = formulation(problem.solver.tr)
    tr = problem.solver.tr
    mode = st.pop("modes")[:, 0]
    states = np.isin(form.names, problem.bvp.x_names)
    mode = mode / np.abs(mode[states]).max()
    V0 = np.asarray(res.raw["x"], float)
    fixed = np.ones(V0.size, bool)
    fixed[form.index] = False
    lbx, ubx = np.where(fixed, V0, tr.lbx), np.where(fixed, V0, tr.ubx)
    found = []
    for sign in (1.0, -1.0):
        V = V0.copy()
        V[form.index] += sign * amplitude * mode
        sol = _minimiser(form)(x0=V, p=res.p, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
        if not _minimiser(form).stats()["success"]:
            continue
        Vm = np.array(sol["x"]).ravel()
        start = dataclasses.replace(res, raw={"x": Vm, "lam_x": np.zeros_like(Vm),
                                              "lam_g": np.zeros_like(res.raw["lam_g"])})
        out = problem.solve(p=p, guess=start)
        if out.success and np.abs(np.asarray(out.raw["x"]) - V0)[form.index].max() > 1e-6:
            found.append(out)
    return min(found, key=lambda r: r.summary["total_energy"]) if found else None
