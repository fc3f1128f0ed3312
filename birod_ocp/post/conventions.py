"""The conventions of the spatial and planar models, recovered from sampled solutions only
(positions and the chord), so that the documented conventions can be checked against what the
model computes (examples/conventions.py draws them; tests/test_conventions.py checks them).

Spatial (spatial_kinematics.py, App. I): E^- = (e1, e2, e3) with e1 = c1 the chord from r^- to
r^+ (r^+ = r^- + a e1), e3 = d3^- the minus rod's unit tangent, e2 = e3 x e1 (right-handed). The
plus rod's tangent is d3^+ = cos(theta) e3 - sin(theta) e2: theta is the angle from d3^- to d3^+
about c1 (right-hand rule). Directors (6.2)-(6.5): d1^- = cos(phi^-) e1 - sin(phi^-) e2,
d2^- = sin(phi^-) e1 + cos(phi^-) e2; d1^+ = -cos(phi^+) e1 + sin(phi^+) e2^+,
d2^+ = -sin(phi^+) e1 - cos(phi^+) e2^+, e2^+ = cos(theta) e2 + sin(theta) e3. With the default
polar angles phi^+- = 0 each rod's d1 points at the other rod: d1^- = c1, d1^+ = -c1.
Darboux vectors d_i' = u x d_i per unit of the rod's own reference length:
d3' = -u1 d2 + u2 d1, so u2 > 0 turns a rod's tangent towards its d1 (towards the partner rod
when phi = 0), u1 > 0 towards -d2 (bending about the chord), u3 is the twist about d3.

Planar (planar.py): tangent d3 = (cos theta, sin theta), normal d1 = (-sin theta, cos theta) (the
left normal); the plus rod sits at r + a (1 - beta) d1, the minus rod at r - a beta d1;
u2 = dtheta/dS (> 0 counter-clockwise), m > 0 counter-clockwise.
"""
from __future__ import annotations

import numpy as np

__all__ = ["spatial_frames", "theta_from_positions", "spatial_directors", "planar_frame"]


def _unit(v):
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def spatial_frames(data: dict) -> dict:
    """e1 (chord), e2, e3 = d3^- and d3^+ (unit tangent of r^+), each (m, 3), from the sampled
    positions (tangents by second-order finite differences in s0)."""
    s0 = np.asarray(data["s0"], float)
    rm = np.column_stack([data[f"{c}_minus"] for c in "xyz"])
    rp = np.column_stack([data[f"{c}_plus"] for c in "xyz"])
    e1 = _unit(rp - rm)
    e3 = _unit(np.gradient(rm, s0, axis=0, edge_order=2))
    e2 = np.cross(e3, e1)
    d3p = _unit(np.gradient(rp, s0, axis=0, edge_order=2))
    return {"e1": e1, "e2": e2, "e3": e3, "d3_plus": d3p, "r_minus": rm, "r_plus": rp}


def theta_from_positions(data: dict) -> np.ndarray:
    """theta (m,) as the angle from d3^- to d3^+ about c1: d3^+ = cos(theta) e3 - sin(theta) e2."""
    f = spatial_frames(data)
    return np.arctan2(-np.sum(f["d3_plus"] * f["e2"], axis=1), np.sum(f["d3_plus"] * f["e3"], axis=1))


def spatial_directors(frames: dict, theta, phi_minus=0.0, phi_plus=0.0) -> dict:
    """Both rods' directors (d1, d2, d3), each (m, 3), from the frames and the polar angles (6.2)-(6.5)."""
    e1, e2, e3 = frames["e1"], frames["e2"], frames["e3"]
    th = np.asarray(theta, float)[:, None]
    e2p = np.cos(th) * e2 + np.sin(th) * e3
    e3p = -np.sin(th) * e2 + np.cos(th) * e3
    cm, sm, cp, sp = np.cos(phi_minus), np.sin(phi_minus), np.cos(phi_plus), np.sin(phi_plus)
    return {"minus": (cm * e1 - sm * e2, sm * e1 + cm * e2, e3),
            "plus": (-cp * e1 + sp * e2p, -sp * e1 - cp * e2p, e3p)}


def planar_frame(theta) -> tuple:
    """(d1, d3), each (m, 2): the left normal and the tangent of a planar birod."""
    th = np.asarray(theta, float)
    return np.column_stack([-np.sin(th), np.cos(th)]), np.column_stack([np.cos(th), np.sin(th)])
