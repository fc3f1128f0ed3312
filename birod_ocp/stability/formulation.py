"""The energy formulation of a collocated equilibrium: the discrete energy on the discrete
constraint manifold of the configuration (the model's kinematics), built from the same
transcription the equilibrium was solved on.

Unknowns q (a subset of the scaled NLP vector V): the configuration, i.e. the states and algebraic
unknowns the model lists in `BVP.config_names` (positions, angles, the quaternion, strains), at
every node / collocation point. The other unknowns (stresses, reference state, constants) are held
at their solved values. Constraints c(q) = 0 (m rows of the NLP's own g):
    collocation rows of the configuration states  (the kinematic ODEs, e.g. r' = alpha J t)
    continuity rows of the configuration states
    boundary rows that involve configuration states and no stress state (positions, angles,
        clamped frames, the quaternion norm at a pinned start: the gauge-fixing rows)
The discrete energy is E(q) = Transcription.energy_fn / BVP.energy_scale (dimensionless).

An equilibrium of the full collocation system is a KKT point of  min E(q) s.t. c(q) = 0:
    grad E + J^T lam = 0,   J = dc/dq (m, n)
(the stresses are the multipliers; for Gauss-Legendre this holds to the scheme's accuracy, since
its direct transcription commutes with forming the optimality conditions up to the costate
interpolation). The multipliers lam are recovered by least squares from the augmented system
    [I  J^T] [r  ]   [-grad E]
    [J   0 ] [lam] = [   0   ],      r = -P_null grad E, the residual of stationarity,
and the second variation is the Hessian of the Lagrangian H = d^2 (E + lam . c)/dq^2 on the null
space of J (birod_ocp.stability.index).
Array shapes: V (nv,), q = V[config_index] (n,), rows (m,) indices into g.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..colloc.scheme import lagrange_basis

__all__ = ["EnergyFormulation", "NotVariational"]


class NotVariational(ValueError):
    """The model declares no energy formulation, or its kinematics depend on stresses."""


def _to_csc(m) -> sp.csc_matrix:
    m = ca.DM(m)
    colind, row = m.sparsity().get_ccs()
    return sp.csc_matrix((np.array(m.nonzeros(), float), np.array(row), np.array(colind)), shape=m.shape)


class EnergyFormulation:
    """Configuration indices, kinematic rows and the CasADi Functions of energy, gradient, Jacobian
    and Lagrangian Hessian for a `Transcription` `tr`. Built once per transcription (cache it)."""

    def __init__(self, tr):
        b, d, N = tr.bvp, tr.scheme.degree, tr.N
        if not b.ne or not b.config_names:
            raise NotVariational("this model declares no energy formulation")
        self.tr = tr
        nx, nz, nw = b.nx, b.nz, b.nw
        cx = np.array([n in b.config_names for n in b.x_names], bool)
        cz = np.array([n in b.config_names for n in b.z_names], bool)
        # the configuration's own ODEs must not involve the stresses (else they are no kinematics)
        stress = ca.vertcat(*([b.x[i] for i in np.flatnonzero(~cx)] + [b.z[i] for i in np.flatnonzero(~cz)]))
        if stress.numel() and cx.any():
            fk = ca.vertcat(*[b.f[i] for i in np.flatnonzero(cx)])
            if ca.depends_on(fk, stress):
                raise NotVariational("the configuration's ODEs depend on stress unknowns")
        # --- configuration unknowns in V --------------------------------------------------------
        per = np.concatenate([np.tile(cx, d + 1), np.tile(cz, d), np.zeros(nw, bool)])
        mask = np.concatenate([np.tile(per, N), cx])
        self.index = np.flatnonzero(mask)
        # names / sigma (n,): the unknown and the point of every configuration entry of q
        xs, zs = tr.node_points()
        names, where = [], []
        for i in range(N):
            for k in range(d + 1):
                names += list(b.x_names)
                where += [xs[i * (d + 1) + k]] * nx
            for j in range(d):
                names += list(b.z_names)
                where += [zs[i * d + j]] * nz
            names += list(b.w_names)
            where += [np.nan] * nw
        names += list(b.x_names)
        where += [1.0] * nx
        self.names, self.sigma = np.array(names)[self.index], np.array(where)[self.index]
        # --- kinematic rows of g -----------------------------------------------------------------
        R = nx * d + nz * d + nx
        per_r = np.concatenate([np.tile(cx, d), np.zeros(nz * d, bool), cx])
        rmask = [np.tile(per_r, N), np.zeros(nw * (N - 1), bool)]
        Jr = ca.jacobian(b.r, ca.vertcat(b.xa, b.xb))
        rr, rc = (np.asarray(v) for v in Jr.sparsity().get_triplet())
        on_config = np.concatenate([cx, cx])[rc]
        kin_r = np.zeros(b.nr, bool)
        for i in range(b.nr):
            cols = on_config[rr == i]
            kin_r[i] = cols.size > 0 and cols.all()
        rmask.append(kin_r)
        rmask.append(np.zeros(tr.ng - tr.ng_eq, bool))
        self.rows = np.flatnonzero(np.concatenate(rmask))
        assert R * N + nw * (N - 1) + b.nr == tr.ng_eq
        self.n, self.m = self.index.size, self.rows.size
        self.boundary_rows = [i for i in range(b.nr) if kin_r[i]]
        # --- Functions of (V, P); derivatives taken in q only ---------------------------------------
        # V = S_q q + S_r r (S the selection of the configuration entries and of the rest): the
        # gradient, Jacobian and Hessian come out in q directly (no (nv, nv) Hessian to slice:
        # half the assembly time at 8k unknowns)
        V, P = tr.nlp["x"], tr.nlp["p"]
        E = ca.sum1(tr.energy_fn(V, P)) / b.energy_scale
        g = tr.nlp["g"][self.rows.tolist()]
        lam = ca.MX.sym("lam", self.m)
        self._E = ca.Function("E", [V, P], [E])
        nv = V.numel()
        rest = np.setdiff1d(np.arange(nv), self.index)
        self._rest = rest
        q, r = ca.MX.sym("q", self.n), ca.MX.sym("r", rest.size)
        Sq = ca.DM(ca.Sparsity.triplet(nv, self.n, self.index.tolist(), list(range(self.n))), 1.0)
        Sr = ca.DM(ca.Sparsity.triplet(nv, rest.size, rest.tolist(), list(range(rest.size))), 1.0)
        Vq = ca.mtimes(Sq, q) + ca.mtimes(Sr, r)
        Fg = ca.Function("E_g", [V, P], [E, g])
        Eq, gq = Fg(Vq, P)
        self._grad = ca.Function("grad_E", [q, r, P], [ca.gradient(Eq, q)])
        self._jac = ca.Function("jac_c", [q, r, P], [ca.jacobian(gq, q)])
        self._hess = ca.Function("hess_L", [q, r, P, lam], [ca.hessian(Eq + ca.dot(lam, gq), q)[0]])
        self._metric = self._metric_matrix(tr, cx, cz)

    # --- numeric ------------------------------------------------------------------------------------
    def energy(self, V, p) -> float:
        return float(self._E(V, p))

    def _split(self, V):
        V = np.asarray(V, float).ravel()
        return V[self.index], V[self._rest]

    def gradient(self, V, p) -> np.ndarray:
        return np.array(self._grad(*self._split(V), p), float).ravel()

    def jacobian(self, V, p) -> sp.csc_matrix:
        return _to_csc(self._jac(*self._split(V), p))

    def hessian(self, V, p, lam) -> sp.csc_matrix:
        H = _to_csc(self._hess(*self._split(V), p, lam))
        return (0.5 * (H + H.T)).tocsc()  # symmetric to round-off; make it exactly so

    def multipliers(self, V, p, J=None):
        """(lam (m,), stationarity): least-squares multipliers of grad E + J^T lam = 0 and the
        residual max |P_null grad E| (dimensionless: energy / energy_scale per unit of the scaled
        unknowns; 0 at an exact discrete equilibrium, whatever the size of grad E, which vanishes
        itself at e.g. an unloaded helix)."""
        gE = self.gradient(V, p)
        J = self.jacobian(V, p) if J is None else J
        A = sp.bmat([[sp.identity(self.n), J.T], [J, None]], format="csc")
        sol = spla.splu(A).solve(np.concatenate([-gE, np.zeros(self.m)]))
        r, lam = sol[: self.n], sol[self.n:]
        return lam, float(np.abs(r).max(initial=0.0))

    def mode_fields(self, vec) -> dict:
        """A mode (n,) of the configuration unknowns (scaled) as physical fields of sigma: {name:
        (sigma (m,), values (m,))} for every configuration state and strain, sorted along the rod
        (an interval's first node and its predecessor's end are the same point)."""
        b = self.tr.bvp
        scale = dict(zip(b.x_names + b.z_names, np.concatenate([b.x_scale, b.z_scale])))
        out = {}
        for name in dict.fromkeys(self.names):
            sel = self.names == name
            order = np.argsort(self.sigma[sel], kind="stable")
            out[name] = (self.sigma[sel][order], np.asarray(vec)[sel][order] * scale[name])
        return out

    @property
    def metric(self) -> sp.csc_matrix:
        """(n, n) mass matrix, positive definite on the null space of J: the L2 inner product on
        sigma in [0, 1] of the scaled configuration states (positions / L0, angles, quaternion),
        sum_i h_i int_0^1 (state polynomial)^2, exact with the Lagrange basis' mass matrix. The
        strains carry no mass: they follow from the states on the constraint manifold (u2 = theta'
        / J), and a metric with them would bound the spectrum (an accumulation point at the
        bending stiffness, slow Lanczos convergence); without them the second variation's
        eigenvalues are discrete and unbounded above, as for -K phi'' - P phi = lam phi."""
        return self._metric

    @staticmethod
    def _metric_matrix(tr, cx, cz) -> sp.csc_matrix:
        b, sc, N = tr.bvp, tr.scheme, tr.N
        d, nx, nz, nw = sc.degree, b.nx, b.nz, b.nw
        xg, wg = np.polynomial.legendre.leggauss(d + 1)
        L, _ = lagrange_basis(sc.nodes, 0.5 * (xg + 1))
        Mloc = (L * (0.5 * wg)) @ L.T  # (d+1, d+1): int_0^1 l_k l_m
        h = np.diff(tr.mesh)
        blocks = []
        ix, iz = np.flatnonzero(cx), np.flatnonzero(cz)
        for i in range(N):
            # configuration unknowns of interval i in V order: nodes k (state-major inside a node), then Z
            Mx = sp.kron(sp.csr_matrix(Mloc), sp.identity(ix.size)) * h[i]
            Mz = sp.csr_matrix((d * iz.size, d * iz.size))
            blocks += [Mx, Mz]
        blocks.append(sp.csr_matrix((ix.size, ix.size)))  # X_N: fixed by continuity
        return sp.block_diag(blocks, format="csc")
