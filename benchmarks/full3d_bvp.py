"""The full 3D birod equations as a first-order ODE BVP for scipy's solve_bvp: the system a user
writes from the paper's Sec. 6 balances without the Sec. 7 reduction to one theta-equation.

Written from the paper, not from birod_ocp's model (used by benchmarks/run.py, and as a reference
others may reuse). Two inextensible sub-rods, polar angles phi+- = 0, constant growth ratio
g = dS+/dS-, free glue (l1 = 0), no distributed loads; parameter R = S- (the minus rod's
reference arc length, so g- = 1, g+ = g), R in [0, L].

Frame E = (e1, e2, e3) = (d1, d3- x d1, d3-): the minus rod's directors for phi- = 0 (6.2)-(6.5),
stored as a unit quaternion qt (global = Rot(qt) body). Components below are in E unless said.

Kinematics.
  d3+ = cos th e3 - sin th e2   (th: the angle from d3- to d3+ about d1, d3- x d3+ = sin th d1; 6.6)
  the plus frame D+ = E R(e1, th) R(e3, pi) (6.6 with phi+- = 0): d1+ = -e1, d2+ = -(R(e1,th) e2)
  Darboux vector of E per unit R, from d/dR (r+ - r-) = a d1' with (r+-)' = g+- d3+- (6.26)-(6.27):
      u- = (u1, (1 - g cos th)/a, -g sin th/a)       (u1 free: the bending about the chord)
  and of the plus rod (6.7): g u+ = u- + th' e1.
Constitutive laws (6.43): m+- = K+- (u+- - uhat+-) in each rod's own directors, K = diag(EI1, EI2, muJ).
Balances (6.29) summed (the glue's force f and moment l are internal and cancel):
      N' = 0,   A' = -(r-)' x N          (N = n+ + n-, A = m+ + m- + a d1 x n+: the moment about r-)
  and the plus rod's moment balance (6.29) projected on d1 (the glue force's moment c+ d1 x f has no
  d1 component; free glue: l . d1 = 0), with Q = m+ . d1:
      Q' = m+ . (u- x e1) - g n+ . (d1 x d3+)
  The definition of A and Q fix the unknown strains (u1, th') and the plus rod's force across the
  chord (n2, n3) pointwise: A_E = m- + m+ + a e1 x n+ (3 rows), Q = m+ . e1 (1 row) -- affine in
  (u1, th', n2, n3), solved by a 4 x 4 linear solve at every node (n+ . e1 does no work: dropped).
States y (15): r- (3), qt (4), N (3), A (3, global components), th, Q.
Ends: free-free (unloaded): N = A = 0 and Q = 0 at both ends (6.40)-(6.41), Q1 = 0 <=> th' = Uhat0
  (6.56); the rigid motion is fixed by r-(0) = 0 and qt(0) = q0 (a gauge). With N' = 0 and
  A' = -(r-)' x N the end conditions at R = L alone fix N = A = 0 everywhere, so the 15 conditions
  are r-(0) (3), qt(0) (4), Q(0), N(L) (3), A(L) (3), Q(L).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Birod3D", "reduced_theta"]


def _rot(qt):
    """Rotation matrices (n, 3, 3) of quaternions qt (4, n) = (w, x, y, z): global = R body."""
    w, x, y, z = qt
    return np.stack([
        np.stack([w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z], -1)], -2)


@dataclass
class Birod3D:
    """Identical-frame inextensible birod data: length L (of the minus rod), distance a, growth
    ratio g, stiffnesses (EI1, EI2, muJ) and intrinsic Darboux vectors (u1, u2, u3) per rod."""

    L: float
    a: float
    g: float
    K_minus: tuple
    K_plus: tuple
    uhat_minus: tuple
    uhat_plus: tuple
    q0: tuple = (1.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        self.Km, self.Kp = np.asarray(self.K_minus, float), np.asarray(self.K_plus, float)
        self.uhm, self.uhp = np.asarray(self.uhat_minus, float), np.asarray(self.uhat_plus, float)

    # -- kinematics and laws, vectorised over nodes (arrays of shape (n,)) --------------------
    def strains(self, th, u1, om):
        """u- (3, n) in E and u+ (3, n) in D+ (per unit of each rod's reference length)."""
        a, g = self.a, self.g
        um = np.stack([u1, (1 - g * np.cos(th)) / a, -g * np.sin(th) / a])
        v = um + np.stack([om, 0 * om, 0 * om])           # g u+ in E components
        c, s = np.cos(th), np.sin(th)
        vEp = np.stack([v[0], c * v[1] + s * v[2], -s * v[1] + c * v[2]])  # in E+ = E R(e1, th)
        up = np.stack([-vEp[0], -vEp[1], vEp[2]]) / g     # D+ = E+ R(e3, pi)
        return um, up

    def moments(self, th, u1, om):
        """m- and m+ (3, n), both in E components (6.43)."""
        um, up = self.strains(th, u1, om)
        mm = self.Km[:, None] * (um - self.uhm[:, None])
        wp = self.Kp[:, None] * (up - self.uhp[:, None])  # D+ components
        wEp = np.stack([-wp[0], -wp[1], wp[2]])            # -> E+
        c, s = np.cos(th), np.sin(th)
        mp = np.stack([wEp[0], c * wEp[1] - s * wEp[2], s * wEp[1] + c * wEp[2]])  # -> E
        return um, mm, mp

    def residual(self, X, th, AE, Q):
        """The 4 rows A_E - (m- + m+ + a e1 x n+), Q - m+ . e1 at unknowns X = (u1, th', n2, n3) (4, n)."""
        u1, om, n2, n3 = X
        _, mm, mp = self.moments(th, u1, om)
        rhs = mm + mp + self.a * np.stack([0 * n2, -n3, n2])
        return np.concatenate([AE - rhs, (Q - mp[0])[None]])

    def unknowns(self, th, AE, Q):
        """Solve the affine 4 x 4 system of `residual` at every node: (u1, th', n2, n3) (4, n)."""
        n = th.size
        r0 = self.residual(np.zeros((4, n)), th, AE, Q)
        M = np.empty((n, 4, 4))
        for j in range(4):
            e = np.zeros((4, n))
            e[j] = 1.0
            M[:, :, j] = (self.residual(e, th, AE, Q) - r0).T   # exact: the residual is affine
        return -np.linalg.solve(M, r0.T[:, :, None])[:, :, 0].T

    # -- solve_bvp's functions ------------------------------------------------------------------
    def rhs(self, R, y):
        qt, N, A, th, Q = y[3:7], y[7:10], y[10:13], y[13], y[14]  # y[0:3] = r: no right-hand side uses it
        Rot = _rot(qt)                                     # (n, 3, 3)
        AE = np.einsum("nji,jn->in", Rot, A)               # E components R^T A
        u1, om, n2, n3 = self.unknowns(th, AE, Q)
        um, mm, mp = self.moments(th, u1, om)
        dr = Rot[:, :, 2].T                                # (r-)' = d3- (inextensible, g- = 1)
        w, v = qt[0], qt[1:4]
        dq = 0.5 * np.concatenate([(-np.sum(v * um, 0))[None], w * um + np.cross(v.T, um.T).T])
        dN = np.zeros_like(N)
        dA = -np.cross(dr.T, N.T).T
        uxe1 = np.stack([0 * um[0], um[2], -um[1]])
        c, s = np.cos(th), np.sin(th)
        n_dot_cminus = -c * n2 - s * n3                    # d1 x d3+ = (0, -cos th, -sin th)
        dQ = np.sum(mp * uxe1, 0) - self.g * n_dot_cminus
        return np.concatenate([dr, dq, dN, dA, om[None], dQ[None]])

    def bc(self, ya, yb):
        return np.concatenate([ya[0:3], ya[3:7] - np.asarray(self.q0), [ya[14]], yb[7:10], yb[10:13], [yb[14]]])

    def theta_rate(self, y):
        """th' (n,) at states y (15, n): what the algebraic rows give."""
        Rot = _rot(y[3:7])
        AE = np.einsum("nji,jn->in", Rot, y[10:13])
        return self.unknowns(y[13], AE, y[14])[1]

    def guess(self, R, theta, q0=None):
        """An initial guess a user would write: a straight birod along the start frame's d3, theta
        from a profile, no forces or moments."""
        R = np.asarray(R, float)
        y = np.zeros((15, R.size))
        qt = np.asarray(self.q0 if q0 is None else q0, float)
        d3 = _rot(qt[:, None])[0, :, 2]
        y[0:3] = d3[:, None] * R[None]
        y[3:7] = qt[:, None]
        y[13] = theta
        return y


def reduced_theta(L, a, g, Gamma, U2hat):
    """The reduced problem (7.1) with the potential (7.6): identical isotropic inextensible rods,
    free glue, Uhat0 = Uhat3 = 0, on R = S-/a in [0, L/a]:
        theta'' = -V'(theta) / (E+ E-),   theta'(0) = theta'(L/a) = 0 (= Uhat0),
        V = (g - Uhat2) cos theta - (1 - Gamma)/4 (1 - g + g^2) cos 2 theta,
    with the normalised stiffnesses (H.2) of identical rods E+ = 1/(1 + g), E- = g/(1 + g) and
    Uhat2 = g a u2 (errata E9: (7.6) holds as printed with Uhat2 read so). Checked against the
    model and against Birod3D at g = 1 only (benchmarks/run.py, Fig. 15-16 scene: <= 1e-10).
    Returns (rhs, bc, jac, R_max) for solve_bvp."""
    Ep, Em = 1.0 / (1.0 + g), g / (1.0 + g)
    c = 1.0 / (Ep * Em)
    B, A = g - U2hat, (1 - Gamma) / 4 * (1 - g + g * g)

    def dV(th):  # V = B cos th - A cos 2 th (7.6)
        return -B * np.sin(th) + 2 * A * np.sin(2 * th)

    def rhs(R, y):
        return np.vstack([y[1], -c * dV(y[0])])

    def bc(ya, yb):
        return np.array([ya[1], yb[1]])

    def jac(R, y):
        J = np.zeros((2, 2, y.shape[1]))
        J[0, 1] = 1.0
        J[1, 0] = -c * (-B * np.cos(y[0]) + 4 * A * np.cos(2 * y[0]))
        return J

    return rhs, bc, jac, L / a
