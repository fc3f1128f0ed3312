"""Linear algebra on the square equilibrium Jacobian G_V = dg/dV (continuation kernels).

All functions take the Jacobian as a scipy sparse matrix (path.jacobians' CSC), a CasADi DM
(sparse) or a numpy array of shape (n, n). With scipy the LU is sparse (SuperLU); without it a
dense LU (numpy) is used, which is fine up to a few thousand unknowns.

    sign(det A) = sign(P_r) sign(P_c) prod sign(U_ii)      for  P_r A P_c = L U,  L unit lower

`smallest_singular` estimates the few smallest singular values of A by subspace inverse iteration
on (A^T A)^{-1} = A^{-1} A^{-T} with the same LU (two triangular solves per vector and sweep),
then Rayleigh-Ritz: the singular values of A X (n, k) for the orthonormal iterate X, each an upper
bound of the true one, converging like (sigma_i / sigma_{k+1})^(2 m) after m sweeps.
"""
from __future__ import annotations

from types import MappingProxyType

import numpy as np

try:  # scipy is optional at run time (a test extra)
    import scipy.sparse as _sp
    from scipy.sparse.linalg import splu as _splu
except ImportError:  # pragma: no cover - exercised only without scipy
    _sp = _splu = None

__all__ = ["Factor", "superlu", "SUPERLU", "to_matrix", "permutation_sign", "null_vector", "bordered",
           "smallest_singular"]

# scipy's splu options for a collocation Jacobian, block-banded as laid out (superlu, Factor(natural=True)): the
# natural column order, as Newton's own (colloc/newton.py; COLAMD was within 2 % of its fill, benchmarks/notes.md),
# and panels of one column (against the default panel size on 20 Jacobians, 666 to 36,415 unknowns, planar and 3D,
# at guesses and roots: 1.17-1.75x faster, never slower, the relative residual of the solve the same to rounding).
# Newton keeps the default panel: with its rounding changed too, Fig. 17's frustration path converged two more
# copies of its near-neutral 1-oscillating state (19 equilibria against 17, tests/test_deflation_3d.py)
SUPERLU = MappingProxyType({"permc_spec": "NATURAL", "panel_size": 1})


def to_matrix(A):
    """CasADi DM, scipy sparse matrix or array (n, m) -> scipy CSC matrix (or a dense ndarray
    without scipy); a CSC matrix is returned as it is (shared, not copied)."""
    if hasattr(A, "sparsity"):
        if _sp is None:
            return np.array(A.full(), float)
        colind, row = A.sparsity().get_ccs()
        return _sp.csc_matrix((np.array(A.nonzeros(), float), row, colind), shape=A.shape)
    if _sp is not None and _sp.issparse(A) and A.format == "csc":
        return A
    return _sp.csc_matrix(A) if _sp is not None else np.asarray(A, float)


def superlu(A):
    """SuperLU of a square collocation Jacobian A (n, n; CasADi DM, array or scipy sparse) with SUPERLU's
    options (the natural order, panels of one column), for a caller that only solves with it (Factor
    adds the determinant's bookkeeping: Factor(A, natural=True))."""
    return _splu(to_matrix(A).tocsc(), **SUPERLU)


def permutation_sign(perm) -> int:
    """+1 for an even permutation (array of images), -1 for an odd one: (-1)^(n - cycles), the
    cycles counted by their smallest element, found by pointer doubling (log2 n vector steps:
    after k steps lab[i] is the least of i, perm(i), ..., perm^(2^k - 1)(i))."""
    p = np.asarray(perm, np.intp)
    n = p.size
    idx = np.arange(n)
    if np.array_equal(p, idx):
        return 1
    lab = idx.copy()
    for _ in range(max(1, int(np.ceil(np.log2(n))))):
        lab = np.minimum(lab, lab[p])
        p = p[p]
    cycles = int(np.count_nonzero(lab == idx))
    return 1 if (n - cycles) % 2 == 0 else -1


class Factor:
    """LU of a square matrix A (n, n): `sign` of det A, `solve(b)`, `min_pivot` (|U_ii| min,
    relative to max), all from one factorisation."""

    def __init__(self, A, lu=None, natural: bool = False):
        """lu: a SuperLU factorisation of A (scipy CSC) made already, e.g. Newton's at its converged
        point (colloc.newton.factor_at): used instead of factorising again. natural: factorised with
        SUPERLU's options (superlu: a collocation Jacobian, block-banded as laid out), else with
        scipy's defaults (COLAMD)."""
        A = to_matrix(A)
        if A.shape[0] != A.shape[1]:
            raise ValueError(f"a square matrix is needed, got {A.shape}")
        self.n, self.A = A.shape[0], A
        if _splu is not None and not isinstance(A, np.ndarray):
            self._lu = lu if lu is not None else (superlu(A) if natural else _splu(A.tocsc()))
            d = self._lu.U.diagonal()
            perm = permutation_sign(self._lu.perm_r) * permutation_sign(self._lu.perm_c)
            self._solve = self._lu.solve
        else:  # dense fallback: numpy's LU through slogdet and solve (the inverse, once, for many solves)
            self._A = A.toarray() if hasattr(A, "toarray") else np.asarray(A, float)
            self.A = self._A
            s, _ = np.linalg.slogdet(self._A)
            d, perm = np.array([s if s != 0 else 0.0]), 1
            self._inv = None
            self._solve = self._dense_solve
        self.sign = int(perm * np.prod(np.sign(d)))
        absd = np.abs(d)
        with np.errstate(divide="ignore"):
            self.logabsdet = float(np.sum(np.log(absd))) if _splu is not None and not isinstance(A, np.ndarray) \
                else float(np.linalg.slogdet(self._A)[1])
        self.min_pivot = float(absd.min() / absd.max()) if absd.size and absd.max() > 0 else 0.0

    def _dense_solve(self, b, trans="N"):
        if self._inv is None:
            self._inv = np.linalg.inv(self._A)
        return (self._inv.T if trans == "T" else self._inv) @ b

    def solve(self, b, transpose: bool = False) -> np.ndarray:
        """A^{-1} b, or A^{-T} b with transpose=True; b of shape (n,) or (n, k)."""
        return np.asarray(self._solve(np.asarray(b, float), trans="T" if transpose else "N"), float)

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


def smallest_singular(factor: Factor, k: int = 2, sweeps: int = 4, seed: int = 0) -> np.ndarray:
    """Estimates (k,) of the k smallest singular values of the factorised A (n, n), ascending, by
    subspace inverse iteration with its LU (module doc). inf where a solve is not finite (A
    singular to machine precision: the caller sees a zero crossing through the determinant)."""
    k = min(k, factor.n)
    X = np.linalg.qr(np.random.default_rng(seed).standard_normal((factor.n, k)))[0]
    for _ in range(sweeps):
        Y = factor.solve(factor.solve(X, transpose=True))  # A^{-1} A^{-T} X
        if not np.all(np.isfinite(Y)):
            return np.full(k, np.inf)
        X = np.linalg.qr(Y)[0]
    AX = factor.A @ X
    return np.sort(np.linalg.svd(np.asarray(AX), compute_uv=False))
