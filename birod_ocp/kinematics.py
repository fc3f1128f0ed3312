"""Planar birod kinematics and stress resultants (paper (3.16), (3.26)-(3.27), (5.2)-(5.3)),
derived once and shared by the planar model and the 3D reduction checks.

Frame: d3 = (cos th, sin th), d2 = e_z, d1 = d2 x d3 = (-sin th, cos th) points from the minus
to the plus rod. r^- = r - a beta d1, r^+ = r + a (1 - beta) d1 (3.16), so with d1' = -u2 d3:
    alpha^- g^- = alpha + a beta u2,     alpha^+ g^+ = alpha - a (1 - beta) u2,     (5.3)
    u2^- = u2 / g^-,   u2^+ = u2 / g^+,  g^+ = g g^-                                 (5.2)
With n^+- = n3^+- d3 + (shear) and d1 x d3 = -d2, (3.26)-(3.27) give
    N3 = n3^+ + n3^-,   M2 = m2^+ + m2^- - a (1 - beta) n3^+ + a beta n3^-.
"""
from __future__ import annotations

__all__ = ["planar_substrains", "planar_resultants", "planar_reference"]


def planar_substrains(alpha, u2, g, g_minus, a, beta):
    """(alpha^-, alpha^+, u2^-, u2^+) of the sub-rods from the birod strains (alpha, u2)."""
    g_plus = g * g_minus
    return ((alpha + a * beta * u2) / g_minus, (alpha - a * (1 - beta) * u2) / g_plus,
            u2 / g_minus, u2 / g_plus)


def planar_resultants(n3m, n3p, m2m, m2p, a, beta):
    """(N3, M2) of the birod from the sub-rods' tensions and moments."""
    return n3p + n3m, m2p + m2m - a * (1 - beta) * n3p + a * beta * n3m


def planar_reference(ah_m, ah_p, g, a, beta):
    """(g^-, uhat2) of the birod from the sub-rods' reference stretches (beta-independent):
    alpha = 1 in (5.3) gives 1/g^- = (1 - beta) ah^- + beta g ah^+ and
    uhat2 = g^- (ah^- - g ah^+)/a."""
    g_minus = 1 / ((1 - beta) * ah_m + beta * g * ah_p)
    return g_minus, g_minus * (ah_m - g * ah_p) / a
