"""The configuration states' rates -> the sub-rods' velocities, per model (the Kinetics capability
of models/spec.py, declared by planar.py and spatial.py; used by stability/inertia.py for the
kinetic energy of the vibration modes, issue 25). The derivation is in stability/inertia.py's
module doc, (1):
  planar   r^- = r - a beta d1, r^+ = r + a (1 - beta) d1 (3.16), d1' = -theta' d3 in time as in
           sigma: v^- = rd + a beta thd d3, v^+ = rd - a (1 - beta) thd d3; w^+- = thd about d2;
  spatial  Omega = 2 vec(conj(q) qd) / |q|^2 (body, E^-), w^- = D^- components of Omega, w^+ = D^+
           components of Omega + thd e1, v^- = rd, v^+ = rd + a R(q) (Omega x e1).
aux = (dS-/ds0, dS+/ds0, a, beta, phi-, phi+)."""
from __future__ import annotations

import casadi as ca

from . import spatial_kinematics as SK

__all__ = ["planar_rates", "spatial_rates"]


def planar_rates(x, xd, names, aux):
    """(v-, v+, w-, w+) of the planar model: 3-vectors (positions in the plane z = 0)."""
    g = {n: (x[i], xd[i]) for i, n in enumerate(names)}
    a, beta = aux[2], aux[3]
    (_, xdot), (_, ydot), (th, thd) = g["x"], g["y"], g["theta"]
    d3 = ca.vertcat(ca.cos(th), ca.sin(th), 0)
    rd = ca.vertcat(xdot, ydot, 0)
    w = ca.vertcat(0, thd, 0)
    return rd + a * beta * thd * d3, rd - a * (1 - beta) * thd * d3, w, w


def spatial_rates(x, xd, names, aux):
    """(v-, v+, w-, w+) of the spatial model (module doc); theta a state (a rigid glue, whose
    prescribed theta is no state, is refused: Kinetics.requires)."""
    i = {n: k for k, n in enumerate(names)}
    rd = ca.vertcat(*[xd[i[f"r{c}"]] for c in "xyz"])
    q = ca.vertcat(*[x[i[f"q{c}"]] for c in "wxyz"])
    qd = ca.vertcat(*[xd[i[f"q{c}"]] for c in "wxyz"])
    w0, v, wd, vd = q[0], q[1:4], qd[0], qd[1:4]
    Om = 2 * (w0 * vd - wd * v - ca.cross(v, vd)) / ca.dot(q, q)
    th, thd = x[i["theta"]], xd[i["theta"]]
    e1 = ca.DM([1, 0, 0])
    a, phim, phip = aux[2], aux[4], aux[5]
    wm = SK.rod_components_minus(Om, phim)
    wp = SK.rod_components_plus(SK.to_plus_frame(Om + thd * e1, th), phip)
    vp = rd + a * SK.quat_rotation(q) @ ca.cross(Om, e1)
    return rd, vp, wm, wp
