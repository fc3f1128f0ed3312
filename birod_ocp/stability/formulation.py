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
space of J (birod_ocp.stability.index). Gradient, Jacobian and Hessian are assembled per interval
from the transcription's interval Functions (birod_ocp.stability.assembly), as Newton's Jacobian is.
Array shapes: V (nv,), q = V[config_index] (n,), rows (m,) indices into g.
"""
from __future__ import annotations

from functools import cached_property

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..colloc.scheme import lagrange_basis
from .assembly import IntervalAssembly

__all__ = ["EnergyFormulation", "NotVariational"]


class NotVariational(ValueError):
    """The model declares no energy formulation, or its kinematics depend on stresses."""


class EnergyFormulation:
    """Configuration indices, kinematic rows, and the energy, gradient, Jacobian and Lagrangian
    Hessian in q for a `Transcription` `tr`, assembled per interval (stability/assembly.py). Built
    once per transcription, on the first assessment (stability/cache.py)."""

    def __init__(self, tr):
        b, d, N = tr.bvp, tr.scheme.degree, tr.N
        if not b.ne or not b.config_names:
            raise NotVariational("this model declares no energy formulation")
        self.bvp = b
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
        block = np.array(list(b.x_names) * (d + 1) + list(b.z_names) * d + list(b.w_names))
        names = np.concatenate([np.tile(block, N), np.array(b.x_names)])
        where = np.concatenate([np.repeat(xs.reshape(N, d + 1), nx, axis=1), np.repeat(zs.reshape(N, d), nz, axis=1),
                                np.full((N, nw), np.nan)], axis=1).ravel()
        where = np.concatenate([where, np.ones(nx)])
        self.names, self.sigma = names[self.index], where[self.index]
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
        # --- derivatives in q, assembled per interval (stability/assembly.py) -------------------------
        self._assembly = IntervalAssembly(tr, per, cx, kin_r, self.index, self.rows)
        self._metric = self._metric_matrix(tr, cx, cz)
        # what the energy and the descent's minimiser need of the NLP (not the transcription: the
        # formulation cache holds transcriptions weakly, stability/cache.py)
        self._nlp, self._energy_fn, self._energy_scale = tr.nlp, tr.energy_fn, b.energy_scale

    # --- numeric ------------------------------------------------------------------------------------
    def energy(self, V, p) -> float:
        return float(np.sum(np.asarray(self._energy_fn(V, p)))) / self._energy_scale

    def gradient(self, V, p) -> np.ndarray:
        return self._assembly.gradient(V, p)

    def jacobian(self, V, p) -> sp.csc_matrix:
        return self._assembly.jacobian(V, p)

    def hessian(self, V, p, lam) -> sp.csc_matrix:
        """The Lagrangian Hessian (n, n), symmetric exactly."""
        return self._assembly.hessian(V, p, lam)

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
        b = self.bvp
        scale = dict(zip(b.x_names + b.z_names, np.concatenate([b.x_scale, b.z_scale])))
        out = {}
        for name in dict.fromkeys(self.names):
            sel = self.names == name
            order = np.argsort(self.sigma[sel], kind="stable")
            out[name] = (self.sigma[sel][order], np.asarray(vec)[sel][order] * scale[name])
        return out

    @cached_property
    def minimiser(self) -> ca.Function:
        """IPOPT for min E(V) s.t. the kinematic rows of g = 0 (stability/descend.py: the other
        unknowns are held by their bounds), built on first use."""
        V, P = self._nlp["x"], self._nlp["p"]
        nlp = {"x": V, "p": P, "f": ca.sum1(self._energy_fn(V, P)) / self._energy_scale,
               "g": self._nlp["g"][self.rows.tolist()]}
        opts = {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12, "max_iter": 500, "option_file_name": ""},
                "print_time": False, "error_on_fail": False}
        return ca.nlpsol("descend", "ipopt", nlp, opts)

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
        """Interval i's configuration states at its nodes (node-major, state-minor: the order of q)
        carry h_i Mloc (x) I, its strains nothing; X_N (fixed by continuity) nothing."""
        sc, N = tr.scheme, tr.N
        d, ncx, ncz = sc.degree, int(np.count_nonzero(cx)), int(np.count_nonzero(cz))
        xg, wg = np.polynomial.legendre.leggauss(d + 1)
        L, _ = lagrange_basis(sc.nodes, 0.5 * (xg + 1))
        Mloc = (L * (0.5 * wg)) @ L.T  # (d+1, d+1): int_0^1 l_k l_m
        # kron(Mloc, I): entry (k ncx + a, j ncx + a) = Mloc[k, j], node k, j, state a
        k, j, a = (v.ravel() for v in np.meshgrid(np.arange(d + 1), np.arange(d + 1), np.arange(ncx), indexing="ij"))
        keep = Mloc[k, j] != 0.0
        k, j, a = k[keep], j[keep], a[keep]
        per = (d + 1) * ncx + d * ncz  # configuration entries of an interval
        off = (np.arange(N) * per)[:, None]
        vals = Mloc[k, j][None, :] * np.diff(tr.mesh)[:, None]
        n = N * per + ncx
        return sp.csc_matrix((vals.ravel(), ((k * ncx + a + off).ravel(), (j * ncx + a + off).ravel())), shape=(n, n))
