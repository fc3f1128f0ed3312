"""Growth and gluing kinematics in the minus rod's initial arc length s0 (paper (2.14), (3.3)-(3.6)).

Every model parameterises the birod by s0 = S0^- in [0, L0^-]: it is known before any solve
(growth and gluing are given in it), so the mesh never depends on the unknown reference length L.

    dS^-/ds0 = gamma^-(s0, t)
    dS^+/ds0 = gamma^+(G0(s0), t) G0'(s0)
    g        = dS^+/dS^-                                       (3.6)
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

__all__ = ["GrowthMaps", "growth_maps"]


@dataclass(frozen=True)
class GrowthMaps:
    s0_minus: object  # s0 (the minus rod's initial arc length)
    s0_plus: object   # G0(s0): the paired point's initial arc length on the plus rod
    gamma_minus: object
    gamma_plus: object  # at the paired point
    dS_minus: object    # dS^-/ds0
    dS_plus: object     # dS^+/ds0
    g: object           # (3.6)


def growth_maps(scene_data: dict, s0: ca.SX, env: dict) -> GrowthMaps:
    """The maps at s0; ``env``: the growth time 't' and the NLP parameters by name."""
    gr, att = scene_data["growth"], scene_data.get("attachment") or {}
    gluing = att.get("gluing") or {"kind": "proportional"}
    x = ca.SX.sym("s0")  # G0' is taken with respect to a pure symbol, then composed with s0
    if gluing.get("map") is not None:
        G0x = ca.SX(gluing["map"].casadi(s0=x))
    else:
        rods = scene_data["rods"]
        G0x = rods["plus"]["length"] / rods["minus"]["length"] * x
    G0, dG0 = (ca.substitute(e, x, s0) for e in (G0x, ca.jacobian(G0x, x)))
    gm = gr["minus"]["stretch"].casadi(**{**env, "s0": s0})
    gp = gr["plus"]["stretch"].casadi(**{**env, "s0": G0})
    dSm, dSp = gm, gp * dG0
    return GrowthMaps(s0, G0, gm, gp, dSm, dSp, dSp / dSm)
