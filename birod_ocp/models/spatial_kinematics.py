"""3D birod kinematics in the orthonormal frame E^- = {c1, c^+, c_-} (App. I), with no 1/sin(theta).

E^- = (e1, e2, e3) = (d1, -d1 x d3^-, d3^-) is the minus rod's director frame turned by phi^- about
d3^-; E^+ = (e1, -c^-, c_+) = R(e1, theta) E^- belongs to the plus rod; theta is the angle from
d3^- to d3^+ about d1 (3.19). All components below are in E^- unless said otherwise; ' = d/ds0 with
s0 the minus rod's initial arc length (the birod parameter R of Sec. 6.1), so g^- = dS^-/ds0.

Darboux vector of E^- (derived from (r^+)' = (r^-)' + a e1' with (r^+-)' = alpha^+- g^+- e3^+-):
    q = (q1, (alpha^- g^- - alpha^+ g^+ cos th)/a, -alpha^+ g^+ sin th / a)        (= (I.2))
with q1 = U - th'/2 free; E^+ turns with q + th' e1. Sub-rod Darboux vectors (6.7):
    g^- u^- = q - phi^-' e3,        g^+ u^+ = q + th' e1 - phi^+' e3^+,
expressed in each rod's director frame D^+- (6.2)-(6.5):
    d1^- = cos phi^- e1 - sin phi^- e2,  d2^- = sin phi^- e1 + cos phi^- e2,  d3^- = e3;
    d1^+ = -cos phi^+ e1 + sin phi^+ e2^+, d2^+ = -sin phi^+ e1 - cos phi^+ e2^+, d3^+ = e3^+.
"""
from __future__ import annotations

import casadi as ca

__all__ = ["darboux_E", "to_plus_frame", "from_plus_frame", "rod_components_minus", "rod_vector_minus",
           "rod_components_plus", "rod_vector_plus", "quat_rotation", "quat_rate"]


def darboux_E(q1, th, am, ap, gm, gp, a):
    """Darboux vector (3,) of E^- per unit s0, in E^- components."""
    return ca.vertcat(q1, (am * gm - ap * gp * ca.cos(th)) / a, -ap * gp * ca.sin(th) / a)


def to_plus_frame(v, th):
    """E^- components -> E^+ components (E^+ = R(e1, th) E^-)."""
    c, s = ca.cos(th), ca.sin(th)
    return ca.vertcat(v[0], c * v[1] + s * v[2], -s * v[1] + c * v[2])


def from_plus_frame(v, th):
    c, s = ca.cos(th), ca.sin(th)
    return ca.vertcat(v[0], c * v[1] - s * v[2], s * v[1] + c * v[2])


def rod_components_minus(v, phi):
    """E^- components -> D^- components."""
    c, s = ca.cos(phi), ca.sin(phi)
    return ca.vertcat(c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def rod_vector_minus(w, phi):
    """D^- components -> E^- components."""
    c, s = ca.cos(phi), ca.sin(phi)
    return ca.vertcat(c * w[0] + s * w[1], -s * w[0] + c * w[1], w[2])


def rod_components_plus(v, phi):
    """E^+ components -> D^+ components."""
    c, s = ca.cos(phi), ca.sin(phi)
    return ca.vertcat(-c * v[0] + s * v[1], -s * v[0] - c * v[1], v[2])


def rod_vector_plus(w, phi):
    """D^+ components -> E^+ components."""
    c, s = ca.cos(phi), ca.sin(phi)
    return ca.vertcat(-c * w[0] - s * w[1], s * w[0] - c * w[1], w[2])


def quat_rotation(qt):
    """Rotation matrix (3, 3) of a quaternion (w, x, y, z): global = R @ body (no normalisation)."""
    w, x, y, z = qt[0], qt[1], qt[2], qt[3]
    return ca.vertcat(
        ca.horzcat(w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z))


def quat_rate(qt, omega):
    """dq/ds = q (x) (0, omega) / 2 for a body-frame angular rate omega (3,)."""
    w, v = qt[0], qt[1:4]
    return 0.5 * ca.vertcat(-ca.dot(v, omega), w * omega + ca.cross(v, omega))
