"""Collocation schemes as data (one frozen tableau per scheme, invariants checked).

A scheme of degree d on the unit interval has collocation points 0 < tau_1 < ... < tau_d <= 1
and the interpolation node tau_0 = 0. The state polynomial x(tau) = sum_k X_k l_k(tau) through
all d+1 nodes gives

    C[k, j] = l_k'(tau_j)     (d+1, d)  derivative of basis k at collocation point j
    D[k]    = l_k(1)          (d+1,)    value at the interval end (continuity)
    B[j]    = int_0^1 m_j     (d,)      quadrature weights of the degree d-1 basis m_j through
                                         the collocation points only (Gauss / Radau quadrature)

Order at mesh points: Gauss-Legendre 2d (superconvergent), Radau IIA 2d-1.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

__all__ = ["CollocationScheme", "Legendre", "Radau", "SCHEMES", "make_scheme", "lagrange_basis"]


def lagrange_basis(nodes: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values and derivatives of the Lagrange basis through `nodes` (n,) at points `at` (m,).

    Returns (L, dL), each (n, m): L[k, i] = l_k(at_i), dL[k, i] = l_k'(at_i).
    """
    nodes = np.asarray(nodes, float)
    at = np.atleast_1d(np.asarray(at, float))
    n = nodes.size
    L = np.ones((n, at.size))
    dL = np.zeros((n, at.size))
    for k in range(n):
        others = [r for r in range(n) if r != k]
        for r in others:  # product form: exact to rounding, no monomial coefficients
            L[k] *= (at - nodes[r]) / (nodes[k] - nodes[r])
            term = np.full(at.size, 1.0 / (nodes[k] - nodes[r]))
            for q in others:
                if q != r:
                    term *= (at - nodes[q]) / (nodes[k] - nodes[q])
            dL[k] += term
    return L, dL


@dataclass(frozen=True)
class CollocationScheme:
    """Tableau of a collocation scheme. Build with `Legendre(d)` or `Radau(d)`."""

    name: str
    degree: int
    order: int  # convergence order of the states at mesh points
    tau: np.ndarray = field(repr=False)  # (d,) collocation points in (0, 1]
    C: np.ndarray = field(repr=False)  # (d+1, d)
    D: np.ndarray = field(repr=False)  # (d+1,)
    B: np.ndarray = field(repr=False)  # (d,)

    def __post_init__(self):
        for arr in (self.tau, self.C, self.D, self.B):  # shared through make_scheme's cache
            arr.setflags(write=False)
        d = self.degree
        if not 1 <= d <= 9:
            raise ValueError(f"collocation degree must be 1..9, got {d}")
        tau = self.tau
        if tau.shape != (d,) or not (np.all(np.diff(tau) > 0) and tau[0] > 0 and tau[-1] <= 1):
            raise ValueError(f"{self.name}: collocation points must increase in (0, 1], got {tau}")
        if abs(self.B.sum() - 1.0) > 1e-12:
            raise ValueError(f"{self.name}: quadrature weights sum to {self.B.sum()}, not 1")
        if np.max(np.abs(self.C.sum(axis=0))) > 1e-10 or abs(self.D.sum() - 1.0) > 1e-12:
            raise ValueError(f"{self.name}: derivative/continuity rows inconsistent (constants)")

    @property
    def nodes(self) -> np.ndarray:
        """All d+1 interpolation nodes (0, tau_1, ..., tau_d)."""
        return np.concatenate([[0.0], self.tau])

    @property
    def end_is_node(self) -> bool:
        """True when tau_d = 1 (Radau): the interval end is a collocation point."""
        return bool(self.tau[-1] == 1.0)

    @classmethod
    def from_points(cls, name: str, tau: np.ndarray, order: int) -> "CollocationScheme":
        tau = np.asarray(tau, float)
        d = tau.size
        nodes = np.concatenate([[0.0], tau])
        _, dL = lagrange_basis(nodes, tau)
        L1, _ = lagrange_basis(nodes, np.array([1.0]))
        # quadrature weights: integrate the basis through tau only, exactly via Gauss-Legendre
        xg, wg = np.polynomial.legendre.leggauss(d + 1)
        Lq, _ = lagrange_basis(tau, 0.5 * (xg + 1.0))
        B = Lq @ (0.5 * wg)
        return cls(name=name, degree=d, order=order, tau=tau, C=dL, D=L1[:, 0], B=B)


def _points(kind: str, d: int) -> np.ndarray:
    if not (isinstance(d, (int, np.integer)) and 1 <= d <= 9):
        raise ValueError(f"collocation degree must be an integer 1..9, got {d!r}")
    return np.array(ca.collocation_points(d, kind), float)


def Legendre(degree: int) -> CollocationScheme:
    """Gauss-Legendre collocation: order 2d at mesh points."""
    return CollocationScheme.from_points("legendre", _points("legendre", degree), 2 * degree)


def Radau(degree: int) -> CollocationScheme:
    """Radau IIA collocation (end point collocated): order 2d-1 at mesh points."""
    return CollocationScheme.from_points("radau", _points("radau", degree), 2 * degree - 1)


SCHEMES = {"legendre": Legendre, "radau": Radau}


@lru_cache(maxsize=None)
def make_scheme(name: str, degree: int) -> CollocationScheme:
    """The (immutable, cached) tableau of `name` ('legendre' | 'radau') and `degree`."""
    try:
        return SCHEMES[name](degree)
    except KeyError:
        raise ValueError(f"unknown collocation scheme {name!r}; choose one of {sorted(SCHEMES)}") from None
