"""Linear algebra on the square equilibrium Jacobian G_V = dg/dV (continuation kernels).

All functions take the Jacobian as a CasADi DM (sparse) or a numpy array of shape (n, n). With
scipy the LU is sparse (SuperLU); without it a dense LU (numpy) is used, which is fine up to a
few thousand unknowns.

    sign(det A) = sign(P_r) sign(P_c) prod sign(U_ii)      for  P_r A P_c = L U,  L unit lower
"""
from __future__ import annotations

import numpy as np

try:  # scipy is optional at run time (a test extra)
    import scipy.sparse as _sp
    from scipy.sparse.linalg import splu as _splu
except ImportError:  # pragma: no cover - exercised only without scipy
    _sp = _splu = None

__all__ = ["Factor", "to_matrix", "permutation_sign", "null_vector", "bordered"]


def to_matrix(A):
    """CasADi DM or array (n, m) -> scipy CSC matrix (or a dense ndarray without scipy)."""
    if hasattr(A, "sparsity"):
        if _sp is None:
            return np.array(A.full(), float)
        colind, row = A.sparsity().get_ccs()
        return _sp.csc_matrix((np.array(A.nonzeros(), float), row, colind), shape=A.shape)
    return _sp.csc_matrix(A) if _sp is not None else np.asarray(A, float)


def permutation_sign(perm) -> int:
    """+1 for an even permutation (array of images), -1 for an odd one; O(n) by cycles."""
    perm = np.asarray(perm)
    seen = np.zeros(perm.size, bool)
    sign = 1
    for i in range(perm.size):
        if seen[i]:
            continue
        j, length = i, 0
        while not seen[j]:
            seen[j], j, length = True, perm[j], length + 1
        if length % 2 == 0:
            sign = -sign
    return sign


class Factor:
    """LU of a square matrix A (n, n): `sign` of det A, `solve(b)`, `min_pivot` (|U_ii| min,
    relative to max), all from one factorisation."""

    def __init__(self, A):
        A = to_matrix(A)
        if A.shape[0] != A.shape[1]:
            raise ValueError(f"a square matrix is needed, got {A.shape}")
        self.n = A.shape[0]
        if _splu is not None and not isinstance(A, np.ndarray):
            self._lu = _splu(A.tocsc())
            d = self._lu.U.diagonal()
            perm = permutation_sign(self._lu.perm_r) * permutation_sign(self._lu.perm_c)
            self._solve = self._lu.solve
        else:  # dense fallback: numpy's LU through slogdet and solve
            self._A = np.asarray(A, float)
            s, _ = np.linalg.slogdet(self._A)
            d, perm = np.array([s if s != 0 else 0.0]), 1
            self._solve = lambda b: np.linalg.solve(self._A, b)
        self.sign = int(perm * np.prod(np.sign(d)))
        absd = np.abs(d)
        with np.errstate(divide="ignore"):
            self.logabsdet = float(np.sum(np.log(absd))) if _splu is not None and not isinstance(A, np.ndarray) \
                else float(np.linalg.slogdet(self._A)[1])
        self.min_pivot = float(absd.min() / absd.max()) if absd.size and absd.max() > 0 else 0.0

    def solve(self, b) -> np.ndarray:
        return np.asarray(self._solve(np.asarray(b, float)), float)

    def det_relative(self, ref: float) -> float:
        """det A / exp(ref): the determinant as a smooth test function, scaled to stay finite."""
        return self.sign * float(np.exp(np.clip(self.logabsdet - ref, -700.0, 700.0)))


def null_vector(factor: Factor, iterations: int = 4, seed: int = 0) -> np.ndarray:
    """Approximate null vector (unit, (n,)) of a nearly singular A by inverse iteration with its
    LU: x <- A^{-1} x / |A^{-1} x|. Deterministic start (seeded), so runs are reproducible."""
    x = np.random.default_rng(seed).standard_normal(factor.n)
    x /= np.linalg.norm(x)
    for _ in range(iterations):
        y = factor.solve(x)
        if not np.all(np.isfinite(y)):
            break
        x = y / np.linalg.norm(y)
    i = int(np.argmax(np.abs(x)))
    return x * np.sign(x[i])  # fixed orientation: largest entry positive


def bordered(A, col, row, corner: float):
    """The (n+1, n+1) matrix [[A, col], [row^T, corner]] (sparse with scipy, else dense)."""
    A = to_matrix(A)
    col = np.asarray(col, float).reshape(-1, 1)
    row = np.asarray(row, float).reshape(1, -1)
    if _sp is not None and not isinstance(A, np.ndarray):
        return _sp.bmat([[A, _sp.csc_matrix(col)], [_sp.csc_matrix(row), _sp.csc_matrix([[corner]])]],
                        format="csc")
    return np.block([[np.asarray(A), col], [row, np.array([[corner]])]])
