"""Small numerical kernels without scipy (runtime dependencies are casadi, numpy, matplotlib, pyyaml)."""
from __future__ import annotations

import numpy as np

__all__ = ["bracketed_root", "tanh_sinh"]


def bracketed_root(f, a: float, b: float, xtol: float = 1e-14, maxiter: int = 200) -> float:
    """Root of f in [a, b] with f(a) f(b) <= 0 (Illinois regula falsi; ValueError if not bracketed)."""
    fa, fb = f(a), f(b)
    if fa == 0:
        return a
    if fb == 0:
        return b
    if fa * fb > 0:
        raise ValueError("f(a) and f(b) must have opposite signs")
    side = 0
    for _ in range(maxiter):
        c = (a * fb - b * fa) / (fb - fa)
        fc = f(c)
        if fc == 0 or abs(b - a) < xtol * (1 + abs(c)):
            return c
        if fc * fb > 0:
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return c


def tanh_sinh(f, a: float, b: float, level: int = 7) -> float:
    """int_a^b f by double-exponential (tanh-sinh) quadrature: exponentially convergent for analytic
    integrands, including integrable end singularities (nodes never touch the ends)."""
    h = 2.0**-level * 4.0
    t = np.arange(-int(6.0 / h), int(6.0 / h) + 1) * h
    u = 0.5 * np.pi * np.sinh(t)
    x = np.tanh(u)
    w = 0.5 * np.pi * np.cosh(t) / np.cosh(u) ** 2
    keep = (np.abs(x) < 1.0) & (w > 1e-300)
    x, w = x[keep], w[keep]
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    return float(h * half * np.sum(w * np.array([f(mid + half * xi) for xi in x])))
