"""The model's named outputs as symbolic functions of the collocation NLP's unknowns: at every
collocation point (with the quadrature weights of the scheme, for integrals) and at any sigma
(the collocation polynomials of its interval). What design objectives and constraints are made
of; the physics stays in the model's output expressions (Builder.output).

Shapes: V (nv,) scaled NLP vector, P (np,) parameters; at_collocation -> {name: (1, N d)};
at(sigma (m,)) -> {name: (1, m)}.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..colloc.scheme import lagrange_basis

__all__ = ["OutputSampler"]


class OutputSampler:
    def __init__(self, problem):
        self.tr = tr = problem.solver.tr
        self.bvp, self.scheme = problem.bvp, problem.scheme
        self.out_fn = problem.model.B.output_function()
        self.names = tuple(self.out_fn.name_out())
        N, d = tr.N, self.scheme.degree
        h = np.diff(tr.mesh)
        self.sigma_col = tr.node_points()[1]                      # (N d,) collocation points
        self.weights = (h[:, None] * self.scheme.B[None, :]).ravel()  # int_0^1 f dsigma ~ sum w f
        self.col_index = [i * (d + 1) + j + 1 for i in range(N) for j in range(d)]  # X nodes at tau_j

    def physical(self, V):
        b = self.bvp
        Xc, Zc, XN, w = self.tr.unpack_fn(V)
        return (ca.diag(ca.DM(b.x_scale)) @ Xc, ca.diag(ca.DM(b.z_scale)) @ Zc if b.nz else Zc,
                ca.diag(ca.DM(b.x_scale)) @ XN, ca.diag(ca.DM(b.w_scale)) @ w if b.nw else w)

    def _call(self, X, Z, w, P, s, m):
        fn = self.out_fn.map(m) if m > 1 else self.out_fn
        out = fn(in_x=X, in_z=Z, in_w=ca.repmat(w, 1, m), in_p=self.bvp.p_at(P, s), in_s=ca.DM(s).T)
        return {k: out[k] for k in self.names}

    def at_collocation(self, V, P) -> dict:
        X, Z, _, w = self.physical(V)
        return self._call(X[:, self.col_index], Z, w, P, self.sigma_col, self.sigma_col.size)

    def at(self, V, P, sigma) -> dict:
        """Outputs at sigma (m,): the states' polynomial through the d+1 nodes of sigma's interval,
        the algebraic unknowns' through its d collocation points (extrapolated at the ends)."""
        sigma = np.atleast_1d(np.asarray(sigma, float))
        X, Z, _, w = self.physical(V)
        mesh, d = self.tr.mesh, self.scheme.degree
        xs, zs = [], []
        for s in sigma:
            i = int(min(max(np.searchsorted(mesh, s, side="right") - 1, 0), self.tr.N - 1))
            tau = (s - mesh[i]) / (mesh[i + 1] - mesh[i])
            Lx = lagrange_basis(self.scheme.nodes, [tau])[0]
            xs.append(X[:, i * (d + 1):(i + 1) * (d + 1)] @ ca.DM(Lx))
            if self.bvp.nz:
                Lz = lagrange_basis(self.scheme.tau, [tau])[0]
                zs.append(Z[:, i * d:(i + 1) * d] @ ca.DM(Lz))
        Zs = ca.horzcat(*zs) if zs else ca.MX(0, sigma.size)
        return self._call(ca.horzcat(*xs), Zs, w, P, sigma, sigma.size)
