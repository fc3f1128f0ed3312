"""Uncertainty of a least-squares fit from its reduced Jacobian (issue 24): pure numpy kernels.

J (n, p): the total derivative of the n weighted residuals r / w with respect to the p fitted
unknowns along the equilibrium manifold (design/fit.py). Near the optimum the fit is Gauss-Newton
linear, so

    Cov = s^2 (J^T J)^-1,     s^2 = 1 (sigma given) or RSS / (n - p) (one unknown sigma),

standard errors sqrt(diag Cov), correlations Cov_ij / (se_i se_j). Identifiability: the singular
values of J D, D = diag(1 / |J e_j|) (each unknown's column equilibrated, so the spectrum does not
depend on the unknowns' units); a direction whose singular value is below IDENTIFIABLE times the
largest is one the data cannot fix: its unknowns get an infinite standard error (the inverse is
taken on the identifiable subspace only) and a sentence naming them.

J's equilibrium part is dr/dV dV/dv with dV/dv = -G_V^-1 G_v (the implicit function theorem on
g(V, v) = 0): `manifold_tangent`, the one solve of the held stage, the reduced route and the NLP
route's covariance (design/heldfit.py, reduced_fit.py, fitting.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import null_space
from scipy.sparse.linalg import splu

from ..continuation.linalg import to_matrix

__all__ = ["Uncertainty", "uncertainty", "describe_direction", "join_names", "warnings", "lm_step", "manifold_tangent",
           "IDENTIFIABLE"]
IDENTIFIABLE = 1e-6   # relative singular value below which a direction is not identifiable: its error
                      # bar would be > 1e6 times the best-determined one's (and at 1e-8 it is rounding)
ZERO_COLUMN = 1e-12   # an unknown whose column, times its typical magnitude, is below this times the largest
                      # such column moves no residual at all: rounding (1e-30 where exactly 0), not data
INVOLVED = 0.2        # an unknown is named in a direction when its share of it (|component|) exceeds this


def lm_step(J, r, lam: float) -> np.ndarray:
    """The Levenberg-Marquardt step -(J^T J + lam diag J^T J)^-1 J^T r, solved in the columns' own
    scale (each |J e_j| = 1) by least squares: a direction the data do not fix (relative singular
    value of J below IDENTIFIABLE) gets no step, and a column the data do not move at all no
    LinAlgError (design/reduced_fit.py and design/heldfit.py take their steps by it)."""
    norms = np.linalg.norm(J, axis=0)
    scale = np.where(norms > 0, norms, 1.0)
    Jd = J / scale
    A = Jd.T @ Jd
    A[np.diag_indices_from(A)] *= 1.0 + lam
    return -np.linalg.lstsq(A, Jd.T @ r, rcond=IDENTIFIABLE ** 2)[0] / scale


def manifold_tangent(GV, Gv, lu=None) -> np.ndarray:
    """dV/dv = -G_V^-1 G_v (nv, nq) on the equilibrium manifold g(V, v) = 0 (module doc): GV (nv,
    nv) and Gv (nv, nq) its derivatives (CasADi DM or scipy sparse); `lu` a SuperLU factor of G_V
    made already (the forward Newton's at its converged point, colloc.newton factor_at), else one
    sparse LU of GV here; nq solves. (Not continuation.linalg.Factor: its determinant's sign and
    pivots, unused here, cost a third of the LU again.)"""
    if lu is None:
        lu = splu(to_matrix(GV).tocsc())
    return -lu.solve(to_matrix(Gv).toarray())


@dataclass(frozen=True)
class Uncertainty:
    """covariance (p, p); se (p,) (inf: not identifiable); correlation (p, p) (nan where se is
    inf); singular (p,) relative singular values of J D, largest first; null: the directions
    (unit vectors in the equilibrated unknowns, (p,)) below IDENTIFIABLE."""
    covariance: np.ndarray
    se: np.ndarray
    correlation: np.ndarray
    singular: np.ndarray
    singular_raw: np.ndarray
    null: tuple
    s2: float


def uncertainty(J: np.ndarray, s2: float = 1.0, tol: float = IDENTIFIABLE, magnitudes=None,
                held=None) -> Uncertainty:
    """The covariance, standard errors, correlations and identifiability of J (module doc);
    magnitudes (p,): each unknown's typical size (its column times it below ZERO_COLUMN of the
    largest: a column of zeros, the unknown unseen; default 1); held (k, p): rows active at the
    optimum, taken as equalities (the fit with them held: Cov = s^2 N (N^T J^T J N)^-1 N^T, N
    their null space; singular then over its p - k directions)."""
    J = np.asarray(J, float)
    p = J.shape[1]
    norms = np.linalg.norm(J, axis=0)
    mag = np.ones(p) if magnitudes is None else np.asarray(magnitudes, float)
    reach = norms * mag
    norms = np.where(reach > ZERO_COLUMN * reach.max(initial=0.0), norms, 0.0)
    J = np.where(norms > 0, J, 0.0)
    scale = np.where(norms > 0, norms, 1.0)
    Jd = J / scale
    N = np.eye(p) if held is None or not len(held) else null_space(np.asarray(held, float) / scale)
    q = N.shape[1]
    _, sv, Vt = np.linalg.svd(Jd @ N, full_matrices=False)
    sv = np.concatenate([sv, np.zeros(q - sv.size)]) if sv.size < q else sv
    if Vt.shape[0] < q:  # fewer residuals than unknowns: the rest of the space is unseen
        _, _, Vfull = np.linalg.svd(np.vstack([Jd @ N, np.zeros((q - Jd.shape[0], q))]))
        Vt = Vfull
    Vt = Vt @ N.T       # the directions in the (equilibrated) unknowns
    top = sv[0] if sv.size and sv[0] > 0 else 1.0
    rel = sv / top
    keep = rel > tol
    Vk = Vt[keep]
    # (J^T J)^-1 on the identifiable subspace, in the unknowns' own units: D V S^-2 V^T D
    inv = (Vk.T / sv[keep] ** 2) @ Vk
    cov = s2 * inv / np.outer(scale, scale)
    null = tuple(Vt[~keep])
    lost = np.zeros(p, bool)
    for v in null:
        lost |= np.abs(v) > INVOLVED
    lost |= norms == 0
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    se[lost] = np.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    corr[lost, :] = np.nan
    corr[:, lost] = np.nan
    cov[lost, :] = np.nan  # a variable the data cannot fix has no covariance either (only its name)
    cov[:, lost] = np.nan
    np.fill_diagonal(corr, np.where(lost, np.nan, 1.0))
    return Uncertainty(cov, se, corr, rel, sv, null, float(s2))


def join_names(names: list) -> str:
    """'segment 3 of k', 'segment 4 of k' -> 'segments 3 and 4 of k'; else 'a, b and c'."""
    parts = [n.split(" of ", 1) for n in names]
    if len(names) > 1 and all(len(p) == 2 and p[0].startswith("segment ") for p in parts) and \
            len({p[1] for p in parts}) == 1:
        nums = [p[0].split()[1] for p in parts]
        return "segments " + ", ".join(nums[:-1]) + f" and {nums[-1]} of {parts[0][1]}"
    return ", ".join(names[:-1]) + f" and {names[-1]}" if len(names) > 1 else names[0]


def describe_direction(v: np.ndarray, labels: list, rel: float, dimension: int = 1) -> str:
    """A sentence naming the unknowns of a non-identifiable direction v (unit, (p,)): one unknown
    'X is not identifiable from the data', several 'X and Y are not separately identifiable
    (only ...; the data fix a combination)'; labels: each unknown's name for a person."""
    idx = [i for i in range(len(v)) if abs(v[i]) > INVOLVED] or [int(np.argmax(np.abs(v)))]
    names = [labels[i] for i in idx]
    if len(names) == 1:
        return f"{names[0]} is not identifiable from the data (relative singular value {rel:.1e})"
    listed = join_names(names)
    combo = " ".join(f"{'+' if v[i] >= 0 else '-'} {abs(v[i]):.2f} {labels[i]}" for i in idx).lstrip("+ ")
    return (f"{listed} are not separately identifiable: the data do not see the combination {combo} "
            f"(relative singular value {rel:.1e})")


def warnings(u: Uncertainty, labels: list) -> list:
    """The sentences naming what the data cannot fix (empty: every unknown identifiable). When as
    many unknowns as unseen directions span them, each is named unseen; else every direction
    is described (describe_direction)."""
    if not u.null:
        return []
    N = np.array(u.null)
    share = np.linalg.norm(N, axis=0)
    involved = [i for i in range(len(share)) if share[i] > INVOLVED]
    worst = float(np.min(u.singular[-len(u.null):]))
    if len(involved) == len(u.null) and len(involved) > 1:
        return [join_names([labels[i] for i in involved]) + " are not identifiable from the data, neither alone nor in "
                f"any combination ({len(u.null)} unseen directions; smallest relative singular value {worst:.1e})"]
    rels = u.singular[len(u.singular) - len(u.null):]
    return [describe_direction(v, labels, float(r)) for v, r in zip(u.null, rels)]
