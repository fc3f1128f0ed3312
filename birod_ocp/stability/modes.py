"""Natural frequencies and mode shapes of a computed equilibrium (issue 25): the linearised
dynamics  M qdd + E_s H q = 0  on the kinematic constraint manifold J q = 0, i.e. the pencil

    [H  J^T] [phi]           [M/m_s 0] [phi]
    [J   0 ] [mu ] = lam~    [0     0] [mu ],     omega^2 = lam~ E_s / m_s            (1)

with H, J the stability formulation's Lagrangian Hessian and constraint Jacobian at the
equilibrium (formulation.py: the same second variation as the stability index, multipliers
recovered by least squares), E_s = BVP.energy_scale (H is of E / E_s in the scaled unknowns), M
the consistent mass matrix of the kinetic energy (inertia.py) and m_s = max diag M (a scale, so
that lam~ is O(H)). The eigenvalues are found by index.lowest_eigenpairs (shift-invert Lanczos,
dense reduced pencil when small), the same solver the stability index uses with its metric.

Gauges: the stability formulation removes the rigid motions nothing holds by boundary rows (planar
'gauge x(0)', 'gauge y(0)', 'gauge theta(0)'; spatial 'rotation_gauge', and a free-free birod's
start position and frame). For the dynamics they are motions, not gauges: their rows are taken out
of J (a free-free 3D start frame keeps only its quaternion norm, q(0) . dq(0) = 0, the one true
gauge), so the rigid-body modes appear with omega^2 = 0: 3 in the plane, 6 in 3D. A closed ring's
gauge stays (its rigid motions are not reported). A mode is `rigid` when |omega^2| <= RIGID_TOL
omega_ref^2, omega_ref^2 = E_s / (m L0-^2) (m the birod's mass: omega_ref = sqrt(K / (rho A L^4))
for a beam of bending stiffness K = E_s L).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import eigh, null_space

from ..colloc.trajectory import Trajectory, _located_basis
from .cache import FORMULATIONS
from .formulation import NotVariational
from .index import MARGINAL_FLOOR, lowest_eigenpairs, penalty_index
from .inertia import KERNELS, kinetics, mass_matrices, pointwise_data, rod_inertia

__all__ = ["vibration_modes", "ModesReport", "sub_rod_displacements", "natural_modes", "max_count", "participation",
           "kinetic_shares", "mode_trajectory", "free_rows", "RIGID_TOL", "ModesError", "modes_refusal"]

# a rigid mode's omega^2 is zero up to the eigensolver's tolerance (1e-10 relative, index.py) on a
# spectrum whose lowest flexible value is >= 12 omega_ref^2 (a free-free beam: 4.73^4 / 41 at
# worst) and the equilibrium's residual (1e-9): 1e-6 leaves 3 decades either side
RIGID_TOL = 1e-6
_GAUGES = ("gauge x(0)", "gauge y(0)", "gauge theta(0)", "rotation_gauge")
_FREE_START = tuple(f"start.position.{c}" for c in "xyz")
_FREE_FRAME = tuple(f"start.frame.{c}" for c in "wxyz")


class ModesError(ValueError):
    """Modes cannot be computed as asked (a count out of range): the message says the range."""


def free_rows(model, form) -> tuple[np.ndarray, list]:
    """(J rows kept (positions into form.rows), names of the rows released as rigid motions)."""
    names = model.B.r_names
    nb = len(form.boundary_rows)
    keep = np.ones(form.m, bool)
    released = []
    free_free = getattr(model, "free_free", False)
    for j, i in enumerate(form.boundary_rows):
        n = names[i]
        if n in _GAUGES or (free_free and (n in _FREE_START or n in _FREE_FRAME)):
            keep[form.m - nb + j] = False
            released.append(n)
    return np.flatnonzero(keep), released


def _frame_norm_row(model, form, J, V) -> sp.csr_matrix | None:
    """A free-free 3D start: the quaternion norm's linearised row q(0) . dq(0) = 0 (q scaled by 1)."""
    if not getattr(model, "free_free", False):
        return None
    names = model.B.r_names
    nb = len(form.boundary_rows)
    rows = [form.m - nb + j for j, i in enumerate(form.boundary_rows) if names[i] in _FREE_FRAME]
    if len(rows) != 4:
        return None
    q0 = np.asarray(V)[form.index[np.asarray(J[rows].tocsr().indices)]]  # each frame row: one entry, dq_i(0)
    return sp.csr_matrix(q0 @ J[rows].toarray())


def reduced_jacobian(model, form, J, V):
    keep, released = free_rows(model, form)
    Jm = J[keep]
    extra = _frame_norm_row(model, form, J, V)
    if extra is not None:
        Jm = sp.vstack([Jm, extra])
    return Jm.tocsc(), released


def max_count(model, form) -> int:
    """The largest count of modes on this mesh: the admissible variations (n - m of the reduced
    constraints) - 1 (known before any solve: the rows depend on the structure only)."""
    keep, released = free_rows(model, form)
    extra = int(sum(n in _FREE_FRAME for n in released) == 4)
    return form.n - keep.size - extra - 1


def modes_refusal(problem, count: int) -> tuple[str, str] | None:
    """Why `count` modes of `problem`'s equilibria cannot be computed, known before any solve, as
    (what, message): ('model', ...) the model's Kinetics or its states, or no variational
    formulation; ('count', 'expected ..., found ...') the count against max_count. None: they can.
    `birod modes` and `birod sweep --modes` both ask it (exit 2, nothing written)."""
    try:
        kinetics(problem.model.name, tuple(problem.bvp.x_names))
        limit = max_count(problem.model, FORMULATIONS.get(problem.solver.tr))
    except (ValueError, NotVariational) as exc:
        return "model", str(exc)
    if not 1 <= count <= limit:
        return "count", (f"expected a mode count in [1, {limit}] (the admissible variations of this mesh, "
                         f"{problem.solver.tr.N} intervals, minus 1), found {count}")
    return None


def _released_positions(model, form) -> np.ndarray:
    """Positions in J's rows of the released gauge rows (free_rows)."""
    keep, _ = free_rows(model, form)
    return np.setdiff1d(np.arange(form.m), keep)


def rigid_modes(H, J, Jm, released) -> np.ndarray:
    """(n, r): the rigid motions the released rows (positions into J's rows) gauged: for each, the
    least-energy variation with that gauge row = 1 and every other row of J = 0,
        [H J^T] [d ]   [0  ]
        [J  0 ] [mu] = [e_i],
    which is the rigid motion itself (zero energy; unique where H is positive on null(J), a
    stable gauged equilibrium); then the combinations that satisfy the reduced rows Jm (a 3D
    free-free start keeps its quaternion norm row)."""
    n, m = H.shape[0], J.shape[0]
    K = sp.bmat([[H, J.T], [J, None]], format="csc")
    rhs = np.zeros((n + m, released.size))
    rhs[n + released, np.arange(released.size)] = 1.0
    D = spla.splu(K).solve(rhs)[:n]
    C = np.asarray(Jm @ D)
    keep = null_space(C) if np.abs(C).max(initial=0.0) > 1e-12 * max(np.abs(D).max(), 1.0) else np.eye(D.shape[1])
    return D @ keep


def natural_modes(problem, form, result, count: int) -> dict:
    """{omega2 (K,), vectors (n, K) scaled q, M-normalised; rigid (K,) bool; ...} of (1) at the
    successful equilibrium `result` of `problem` (its solver's transcription, formulation `form`).
    The rigid motions (rigid_modes) are found directly and the flexible modes of (1) under the
    extra rows R^T M phi = 0 (M-orthogonal to them, as every other eigenvector of (1) is): a
    Krylov solver resolves one vector per multiple eigenvalue only, and omega^2 = 0 is r-fold."""
    t0 = time.perf_counter()
    V, p = result.raw["x"], result.p
    J = form.jacobian(V, p)
    lam, stat = form.multipliers(V, p, J=J)
    H = form.hessian(V, p, lam)
    Jm, released = reduced_jacobian(problem.model, form, J, V)
    limit = max_count(problem.model, form)
    if not 1 <= count <= limit:
        raise ModesError(f"a mode count in [1, {limit}] (the admissible variations of this mesh - 1)")
    M, Mt, mtot = mass_matrices(problem, form, result)
    ms = float(M.diagonal().max())
    Es = float(problem.bvp.energy_scale)
    index = (result.stability or {}).get("index")  # a guide for the shifts only: signs come from (1)
    if index is None:
        index, _ = penalty_index(H, J, rhos=(1e6,))
    vals, vecs = np.zeros(0), np.zeros((form.n, 0))
    C = Jm
    if released:
        R = rigid_modes(H, J, Jm, _released_positions(problem.model, form))
        vals, w = eigh(0.5 * (R.T @ (H @ R) + (R.T @ (H @ R)).T), 0.5 * (R.T @ (M @ R) + (R.T @ (M @ R)).T) / ms)
        vecs = R @ w
        C = sp.vstack([Jm, sp.csr_matrix(np.asarray(M @ R).T / ms)]).tocsc()
    if count > vals.size:
        fv, fw = lowest_eigenpairs(H, C, M / ms, count - vals.size, index, modes=True, marginal=MARGINAL_FLOOR)
        vals, vecs = np.concatenate([vals, fv]), np.column_stack([vecs, fw])
    order = np.argsort(vals, kind="stable")[:count]
    omega2 = np.asarray(vals, float)[order] * Es / ms
    vecs = np.asarray(vecs, float)[:, order]
    vecs = vecs / np.sqrt(np.einsum("ik,ik->k", vecs, M @ vecs))
    ref2 = Es / (mtot * problem.model.L0m ** 2)
    return {"omega2": omega2, "vectors": vecs, "rigid": np.abs(omega2) <= RIGID_TOL * ref2,
            "omega_ref2": ref2, "mass": mtot, "M": M, "M_translation": Mt, "H": H * Es, "released": released,
            "index_guide": int(index), "stationarity": stat, "unknowns": int(form.n),
            "constraints": int(Jm.shape[0]), "time_s": time.perf_counter() - t0}


def participation(problem, form, M, vecs) -> dict:
    """{direction: effective mass fraction (K,)}: (phi^T M u_d)^2 / (u_d^T M u_d) for the unit rigid
    translation u_d along each axis (phi M-normalised; the fractions of all modes sum to 1)."""
    b = problem.bvp
    scale = dict(zip(b.x_names, b.x_scale))
    out = {}
    for state, axis in zip(kinetics(problem.model.name, tuple(b.x_names)).positions, "xyz"):
        u = np.where(form.names == state, 1.0 / scale[state], 0.0)
        Mu = M @ u
        out[axis] = (vecs.T @ Mu) ** 2 / float(u @ Mu)
    return out


def kinetic_shares(M, Mt, vecs) -> dict:
    """{'translation': (K,), 'rotation': (K,)}: the shares of each mode's kinetic energy carried by
    the sub-rods' centrelines (rho A |v|^2: M_translation) and by their sections' rotary inertia."""
    e = np.einsum("ik,ik->k", vecs, M @ vecs)
    et = np.einsum("ik,ik->k", vecs, Mt @ vecs) / e
    return {"translation": et, "rotation": 1.0 - et}


def mode_trajectory(problem, form, vec) -> Trajectory:
    """The mode (n,) as a Trajectory of physical state perturbations (zero outside the configuration)."""
    tr = problem.solver.tr
    dV = np.zeros(tr.nv)
    dV[form.index] = vec
    Xc, Zc, XN, w = tr.unpack(dV)
    b = problem.bvp
    return Trajectory(tr.scheme, tr.mesh, Xc, Zc, XN, w, b.x_names, b.z_names, b.w_names)


@dataclass(frozen=True, eq=False)
class ModesReport:
    """The K lowest modes of one equilibrium (Problem.modes). Arrays (K,) in mode order, omega^2
    ascending: omega2 (1/time^2; < 0: an unstable direction, its growth rate sqrt(-omega^2)),
    rigid (bool), participation {axis: (K,)} effective mass fractions, kinetic {'translation',
    'rotation': (K,)}, modal_mass and strain_energy at unit amplitude (the largest sub-rod
    displacement of the mode = 1 length unit); vectors (n, K) the modes in the scaled
    configuration unknowns of `form`, M-normalised (phi^T M phi = 1)."""

    omega2: np.ndarray
    rigid: np.ndarray
    participation: dict
    kinetic: dict
    modal_mass: np.ndarray
    strain_energy: np.ndarray
    vectors: np.ndarray
    mass: float
    omega_ref: float
    released: tuple
    unknowns: int
    constraints: int
    rayleigh_residual: float
    time_s: float
    form: object = field(repr=False)

    @property
    def count(self) -> int:
        return int(self.omega2.size)

    @property
    def omega(self) -> np.ndarray:
        """sqrt(omega^2), 0 for a rigid mode, NaN for an unstable one (omega^2 < 0)."""
        w = np.sqrt(np.where(self.omega2 > 0, self.omega2, np.nan))
        return np.where(self.rigid, 0.0, w)


def vibration_modes(problem, result, count: int) -> ModesReport:
    """The `count` lowest modes of `result` (a success of problem.solver): ModesError if the count
    is out of range or the result failed; inertia.NoInertia if a sub-rod has no mass."""
    if result is None or not result.success or result.raw is None:
        raise ModesError("a converged equilibrium (the solve failed: no modes of it)")
    form = FORMULATIONS.get(problem.solver.tr)
    rod_inertia(problem.model.data)  # NoInertia before any work
    out = natural_modes(problem, form, result, count)
    M, vecs = out["M"], out["vectors"]
    vm, vp = sub_rod_displacements(problem, form, result, vecs, np.linspace(0.0, 1.0, 201))
    amp = np.maximum(np.linalg.norm(vm, axis=1).max(axis=1), np.linalg.norm(vp, axis=1).max(axis=1))
    amp = np.where(amp > 0, amp, 1.0)
    modal_mass = 1.0 / amp**2  # phi^T M phi = 1 at amplitude amp: at amplitude 1 the mass scales by amp^-2
    HV = out["H"] @ vecs
    quotient = np.einsum("ik,ik->k", vecs, HV)  # = omega^2 (phi M-normalised)
    scale = max(float(np.max(np.abs(out["omega2"]))), out["omega_ref2"])
    return ModesReport(
        omega2=out["omega2"], rigid=out["rigid"], participation=participation(problem, form, M, vecs),
        kinetic=kinetic_shares(M, out["M_translation"], vecs), modal_mass=modal_mass,
        strain_energy=0.5 * out["omega2"] * modal_mass, vectors=vecs, mass=out["mass"],
        omega_ref=float(np.sqrt(out["omega_ref2"])), released=tuple(out["released"]), unknowns=out["unknowns"],
        constraints=out["constraints"], rayleigh_residual=float(np.max(np.abs(quotient - out["omega2"])) / scale),
        time_s=out["time_s"], form=form)


def _state_values(problem, form, vecs, sigma) -> np.ndarray:
    """(nx, K, m): the physical state perturbations of the modes vecs (n, K) at sigma, from their node
    values (the configuration states' entries of q; every other state 0) by the Lagrange basis."""
    tr, b = problem.solver.tr, problem.bvp
    d, N, nx = tr.scheme.degree, tr.N, b.nx
    blk = nx * (d + 1) + b.nz * d + b.nw
    v = form.index
    i, r = v // blk, v % blk
    on = (v < N * blk) & (r < nx * (d + 1))  # node states of an interval (X_N and strains: not drawn)
    a, j = r[on] % nx, r[on] // nx
    Xc = np.zeros((nx, N, d + 1, vecs.shape[1]))
    Xc[a, i[on], j] = vecs[on] * b.x_scale[a][:, None]
    ii, _, L, _ = _located_basis(tr.mesh, tr.scheme.nodes, np.clip(np.asarray(sigma, float), 0.0, 1.0))
    return np.einsum("anjk,jn->akn", Xc[:, ii], L)


def sub_rod_displacements(problem, form, res, vecs, sigma):
    """(dr^- (K, 3, m), dr^+ (K, 3, m)) of the modes `vecs` (n, K) at sigma (m,): the linearised
    sub-rod motion of each configuration perturbation about the equilibrium `res`
    (InertiaKernel.rates with the perturbation as the rates), in one mapped evaluation."""
    vecs = np.asarray(vecs, float).reshape(form.n, -1)
    K, m = vecs.shape[1], sigma.size
    X = res.trajectory.x(sigma)
    dX = _state_values(problem, form, vecs, sigma).reshape(problem.bvp.nx, K * m)  # (nx, K m), mode-major
    aux = pointwise_data(problem, res, sigma)
    vm, vp, _, _ = KERNELS.get(problem).map("rates", K * m)(
        np.tile(X, (1, K)), dX, np.tile(aux, (1, K)))
    shape = lambda v: np.asarray(v, float).reshape(3, K, m).transpose(1, 0, 2)
    return shape(vm), shape(vp)
