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

    res2 = descend_result(problem, res)   # solve.descend: true / birod solve --descend

repeats descend while the index stays positive (at most MAX_DESCENTS times: each descent lowers
the energy, so it cannot cycle) and records what was done in the result: stability['descended'] =
{from_index, to_index, from_energy, to_energy, descents} and a sentence in the message; when no
neighbour is found the original result is returned with a message saying so.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..words import plural
from . import formulation

__all__ = ["descend", "descend_result"]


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
        sol = form.minimiser(x0=V, p=res.p, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
        if not form.minimiser.stats()["success"]:
            continue
        Vm = np.array(sol["x"]).ravel()
        start = dataclasses.replace(res, raw={"x": Vm, "lam_x": np.zeros_like(Vm),
                                              "lam_g": np.zeros_like(res.raw["lam_g"])})
        out = problem.solve(p=p, guess=start)
        if out.success and np.abs(np.asarray(out.raw["x"]) - V0)[form.index].max() > 1e-6:
            found.append(out)
    return min(found, key=lambda r: r.summary["total_energy"]) if found else None


MAX_DESCENTS = 3  # a descent lands on a local minimum of E on the manifold; a saddle there is rare


def descend_result(problem, res):
    """`res` if stable (or not assessable), else the stable neighbour reached by descend (see the
    module doc), its stability block and message saying from which index it came."""
    if not res.success:
        return res
    if res.stability is None:
        res = problem.assess_stability(res)
    st = res.stability or {}
    if not st.get("index"):
        return res
    e0, i0 = res.summary.get("total_energy"), st["index"]
    cur, n = res, 0
    while cur.stability and cur.stability.get("index") and n < MAX_DESCENTS:
        nxt = descend(problem, cur)
        if nxt is None or nxt is cur:
            break
        cur, n = (nxt if nxt.stability is not None else problem.assess_stability(nxt)), n + 1
    if n == 0:
        note = (f" solve.descend: no neighbour found along the unstable mode (index {i0} kept); try a larger "
                "amplitude (birod_ocp.stability.descend.descend) or a sweep of the load from an easier state.")
        return res.replace(message=res.message + note,
                           stability={**st, "descended": {"from_index": i0, "to_index": i0, "descents": 0}})
    i1, e1 = cur.stability.get("index"), cur.summary.get("total_energy")
    info = {"from_index": i0, "to_index": i1, "from_energy": e0, "to_energy": e1, "descents": n}
    msg = (f"Descended (solve.descend) from an unstable equilibrium (index {i0}, total energy {e0:.6g}) along "
           f"its unstable mode to {'a stable' if i1 == 0 else 'an'} equilibrium of index {i1} (total energy "
           f"{e1:.6g}; {plural(n, 'descent')}). ")
    return cur.replace(message=msg + cur.message, stability={**cur.stability, "descended": info})
