"""Index (number of unstable directions) and lowest eigenvalues of the second variation of the
energy on the constraint manifold, for a collocated equilibrium (birod_ocp.stability.formulation).

Second variation: Q(v) = v^T H v on the null space of J (the linearised kinematic constraints,
including the gauge-fixing boundary rows: clamped / pinned positions and frames, the quaternion
norm at a pinned start; so rigid motions and the quaternion's scaling are removed by the
constraints themselves, not left as spurious zero eigenvalues). Eigenvalues are those of the
pencil (Z^T H Z, Z^T M Z), M the L2 metric of the scaled configuration states on sigma in [0, 1]
(EnergyFormulation.metric), i.e. the finite eigenvalues of the KKT pencil
    [H  J^T] [v]       [M 0] [v]
    [J   0 ] [mu] = lam [0 0] [mu]                                          (1)
so they converge under mesh refinement to those of the continuous second variation.

Index (Sylvester's law of inertia + Debreu's lemma): for rho above a threshold,
    n_-(H + rho J^T J) = n_-(Z^T H Z)                                       (2)
counted exactly from the signs of D in a sparse LDL^T (CasADi's 'ldl'; H + rho J^T J has a
nonzero diagonal, so no pivoting is needed). For every rho >= 0

    n_neg(Lanczos) <= n_-(Z^T H Z) <= n_-(H + rho J^T J)                   (3)

(left: the negative eigenvalues found are eigenvalues of the pencil (1); right: Courant-Fischer,
the form restricted to the subspace null(J) = range(Z), where it is Z^T H Z, has at most as many
negative directions), so when the count at the first rho equals the number of negative
eigenvalues the shift-invert Lanczos run found, both equal the index: one factorisation suffices.
Otherwise (a marginal eigenvalue of uncertain sign, or rho below the threshold) the count is
repeated with rho 100x larger and must agree (else rho grows), so a rho below the threshold
cannot pass silently. Cost: one banded sparse factorisation (two or more when (3) does not
settle it) and one shift-invert Lanczos run (scipy.sparse.linalg.eigsh) for the eigenvalues; no
dense eigendecomposition.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..threads import single as single_thread

__all__ = ["second_variation", "inertia_count", "lowest_eigenpairs", "MARGINAL_FLOOR", "RHOS"]

# an eigenvalue (dimensionless: energy / BVP.energy_scale per unit squared L2 norm of the scaled
# configuration on sigma in [0, 1]) is 'marginal' below max(MARGINAL_FLOOR, 10 x the solution's
# error estimate): eigenvalues of well-resolved modes are O(1)-O(1e2) in these units and their
# discretisation error is of the order of the solution's own error.
MARGINAL_FLOOR = 1e-6
RHOS = (1e6, 1e8, 1e10, 1e12)
# at most this many finite eigenvalues (n - m): the dense reduced pencil, cheaper than Lanczos and
# robust where the Krylov space would exceed them (e.g. a line birod on 4 intervals: n - m = 8)
DENSE_BELOW = 60


_LDL = {}  # sparsity pattern -> CasADi Linsol with its symbolic factorisation (same per transcription)


def inertia_count(A: sp.spmatrix) -> int:
    """Number of negative pivots of a sparse LDL^T of the symmetric matrix A (CasADi 'ldl'); the
    symbolic analysis is kept per sparsity pattern (a sweep factorises the same pattern each step)."""
    A = sp.csc_matrix(A)
    A.sort_indices()
    key = (A.shape, A.indptr.tobytes(), A.indices.tobytes())
    entry = _LDL.get(key)
    if entry is None:
        spc = ca.Sparsity(A.shape[0], A.shape[1], A.indptr.tolist(), A.indices.tolist())
        L = ca.Linsol("stability_ldl", "ldl", spc)
        L.sfact(ca.DM(spc, A.data))
        if len(_LDL) >= 8:
            _LDL.pop(next(iter(_LDL)))
        entry = _LDL[key] = (spc, L)
    spc, L = entry
    Ad = ca.DM(spc, A.data)
    L.nfact(Ad)
    return int(L.neig(Ad))


def penalty_index(H, J, rhos=RHOS) -> tuple[int, float]:
    """(index, rho) by (2), with rho relative to |H| / |J|^2; two successive rho must agree
    (rhos of length 1: the count at that rho alone, to be confirmed otherwise: second_variation)."""
    s = max(abs(H).max(), 1e-300) / max(abs(J).max() ** 2, 1e-300)
    JtJ = (J.T @ J).tocsc()
    counts = []
    for rho in rhos:
        counts.append(inertia_count((H + (rho * s) * JtJ).tocsc()))
        if len(rhos) == 1 or (len(counts) >= 2 and counts[-1] == counts[-2]):
            return counts[-1], rho
    raise ArithmeticError(f"the penalty inertia did not settle: counts {counts} for rho {rhos}")


def lowest_eigenpairs(H, J, M, k: int, index: int, modes: bool = True, marginal: float = 0.0):
    """The k algebraically smallest finite eigenvalues of (1) found (k > index) and their modes
    (n, k), or None with modes=False (ARPACK's Ritz vectors of this semi-definite pencil cost ~10x
    the eigenvalues: measured 70 ms against 5 ms at 609 unknowns). Shift-invert Lanczos about
    sigma, which moves below the eigenvalues found until all `index` negative ones are among them
    (at most 8 shifts; then the values found are returned and the caller compares the counts: a
    marginal eigenvalue may carry either sign, so one with |lam| < `marginal` among the values
    found counts as a possible negative one and ends the shifting: farther shifts cannot change
    its sign)."""
    n, m = H.shape[0], J.shape[0]
    k = max(1, min(k, n - m - 1))
    # the pencil has only n - m finite eigenvalues; 2k + 1 >= 12 vectors: one Lanczos pass converges
    # the lowest k to 1e-10 in the configs (measured 15-21 solves; 20 vectors: 21-31 solves)
    ncv = min(max(2 * k + 1, 12), n - m)
    if ncv < k + 2 or n - m <= DENSE_BELOW:
        return _dense_eigenpairs(H, J, M, k, modes)
    KKT = sp.bmat([[H, J.T], [J, None]], format="csc")
    MB = sp.block_diag([M, sp.csc_matrix((m, m))], format="csc")
    sigma = -1e-3 * max(abs(H).max(), 1.0)  # an initial shift just below the spectrum's low end
    v0 = np.random.default_rng(0).standard_normal(n + m)  # fixed start: reproducible to the last bit
    with single_thread():  # ARPACK's BLAS-2 work on (size, ncv) blocks never gains from threads
        return _shifted_lanczos(KKT, MB, H, n, k, index, sigma, v0, ncv, modes, marginal)


def _shifted_lanczos(KKT, MB, H, n, k, index, sigma, v0, ncv, modes, marginal):
    for _ in range(8):
        lu = spla.splu((KKT - sigma * MB).tocsc())
        op = spla.LinearOperator(KKT.shape, matvec=lu.solve, dtype=float)
        out = spla.eigsh(KKT, k=k, M=MB, sigma=sigma, which="LM", OPinv=op, tol=1e-10, v0=v0, ncv=ncv,
                         maxiter=20 * KKT.shape[0], return_eigenvectors=modes)
        vals, vecs = out if modes else (out, None)
        order = np.argsort(vals)
        vals, vecs = vals[order], (vecs[:, order] if modes else None)
        if np.count_nonzero((vals < 0) | (np.abs(vals) < marginal)) >= index:
            break
        # some negative ones lie farther out: shift below what was found, by its spread
        sigma = min(vals.min(), sigma) - max(vals.max() - vals.min(), abs(vals).max())
    return vals, (vecs[:n] if modes else None)


def _dense_eigenpairs(H, J, M, k, modes):
    """Small problems (at most DENSE_BELOW finite eigenvalues): the reduced pencil (Z^T H Z,
    Z^T M Z) on an orthonormal null-space basis Z of J (SVD), solved densely."""
    from scipy.linalg import eigh, null_space

    Z = null_space(J.toarray())
    Hr, Mr = Z.T @ (H @ Z), Z.T @ (M @ Z)
    vals, vecs = eigh(0.5 * (Hr + Hr.T), 0.5 * (Mr + Mr.T))
    return vals[:k], ((Z @ vecs[:, :k]) if modes else None)


def second_variation(form, V, p, k: int = 4, error_estimate: float = 0.0, modes: bool = False) -> dict:
    """Stability of the equilibrium V (scaled NLP vector) at parameters p: the 'stability' block
    {index, stable, marginal, lowest_eigenvalues, method, ...} plus, with modes=True, the
    eigenmodes (n, k) of the configuration unknowns (scaled; not JSON)."""
    t0 = time.perf_counter()
    method = ("second variation on the kinematic constraint manifold: index n-(H + rho J^T J) (sparse LDL^T), "
              "eigenvalues of the KKT pencil (shift-invert Lanczos; dense reduced pencil when small)")
    if form.n <= form.m:  # e.g. a line birod with an inextensible rod: the constraints fix everything
        return {"index": 0, "stable": True, "marginal": False, "marginal_tolerance": MARGINAL_FLOOR,
                "lowest_eigenvalues": [], "method": method + "; no admissible variation (a rigid configuration)",
                "stationarity": 0.0, "unknowns": int(form.n), "constraints": int(form.m), "penalty_rho": None,
                "time_s": time.perf_counter() - t0, "_modes": None}
    J = form.jacobian(V, p)
    lam, stat = form.multipliers(V, p, J=J)
    H = form.hessian(V, p, lam)
    tol = max(MARGINAL_FLOOR, 10.0 * float(error_estimate or 0.0))
    # (3): one LDL^T at the first rho, confirmed by the negative eigenvalues Lanczos finds; the
    # two-rho check of (2) only when they disagree
    index, rho = penalty_index(H, J, rhos=RHOS[:1])
    vals, vecs = lowest_eigenpairs(H, J, form.metric, k + index, index, modes=modes, marginal=tol)
    if np.count_nonzero(vals < 0) != index:
        index2, rho = penalty_index(H, J)
        if index2 != index:
            index = index2
            vals, vecs = lowest_eigenpairs(H, J, form.metric, k + index, index, modes=modes, marginal=tol)
    marginal = bool(np.min(np.abs(vals)) < tol)
    return {
        "index": int(index), "stable": bool(index == 0), "marginal": marginal,
        "marginal_tolerance": tol, "lowest_eigenvalues": [float(v) for v in vals],
        "method": method,
        "stationarity": stat, "unknowns": int(form.n), "constraints": int(form.m),
        "penalty_rho": rho, "time_s": time.perf_counter() - t0,
        "_modes": vecs,
    }
