"""The whole-graph route to the energy formulation's derivatives (before issue 26), kept as the
reference of tests/test_stability_assembly.py: gradient, Jacobian and Lagrangian Hessian in q by
symbolic differentiation (CasADi MX) of the transcription's whole NLP graph, V = S_q q + S_r r.
It shares nothing with birod_ocp.stability.assembly but the transcription's NLP expressions.
"""
import casadi as ca
import numpy as np
import scipy.sparse as sp

from birod_ocp.colloc.scheme import lagrange_basis
from birod_ocp.stability.formulation import EnergyFormulation


def _to_csc(m) -> sp.csc_matrix:
    m = ca.DM(m)
    colind, row = m.sparsity().get_ccs()
    return sp.csc_matrix((np.array(m.nonzeros(), float), np.array(row), np.array(colind)), shape=m.shape)


class WholeGraph(EnergyFormulation):
    """An EnergyFormulation whose gradient, jacobian and hessian are the whole-graph route's (the
    layout, metric and multipliers are the formulation's own: second_variation accepts it)."""

    def __init__(self, tr):
        super().__init__(tr)
        b = tr.bvp
        V, P = tr.nlp["x"], tr.nlp["p"]
        E = ca.sum1(tr.energy_fn(V, P)) / b.energy_scale
        g = tr.nlp["g"][self.rows.tolist()]
        lam = ca.MX.sym("lam", self.m)
        nv = V.numel()
        self._rest = rest = np.setdiff1d(np.arange(nv), self.index)
        q, r = ca.MX.sym("q", self.n), ca.MX.sym("r", rest.size)
        Sq = ca.DM(ca.Sparsity.triplet(nv, self.n, self.index.tolist(), list(range(self.n))), 1.0)
        Sr = ca.DM(ca.Sparsity.triplet(nv, rest.size, rest.tolist(), list(range(rest.size))), 1.0)
        Eq, gq = ca.Function("E_g", [V, P], [E, g])(ca.mtimes(Sq, q) + ca.mtimes(Sr, r), P)
        self._grad = ca.Function("grad_E", [q, r, P], [ca.gradient(Eq, q)])
        self._jac = ca.Function("jac_c", [q, r, P], [ca.jacobian(gq, q)])
        self._hess = ca.Function("hess_L", [q, r, P, lam], [ca.hessian(Eq + ca.dot(lam, gq), q)[0]])

    def _split(self, V):
        V = np.asarray(V, float).ravel()
        return V[self.index], V[self._rest]

    def gradient(self, V, p) -> np.ndarray:
        return np.array(self._grad(*self._split(V), p), float).ravel()

    def jacobian(self, V, p) -> sp.csc_matrix:
        return _to_csc(self._jac(*self._split(V), p))

    def hessian(self, V, p, lam) -> sp.csc_matrix:
        H = _to_csc(self._hess(*self._split(V), p, lam))
        return (0.5 * (H + H.T)).tocsc()


def metric_by_blocks(tr) -> sp.csc_matrix:
    """The metric as it was built before issue 26: one sparse block per interval (kron(Mloc, I) h_i
    for its configuration states, zeros for its strains), a zero block for X_N."""
    b, sc, N = tr.bvp, tr.scheme, tr.N
    d = sc.degree
    ix = [i for i, n in enumerate(b.x_names) if n in b.config_names]
    iz = [i for i, n in enumerate(b.z_names) if n in b.config_names]
    xg, wg = np.polynomial.legendre.leggauss(d + 1)
    L, _ = lagrange_basis(sc.nodes, 0.5 * (xg + 1))
    Mloc = (L * (0.5 * wg)) @ L.T
    h = np.diff(tr.mesh)
    blocks = []
    for i in range(N):
        blocks += [sp.kron(sp.csr_matrix(Mloc), sp.identity(len(ix))) * h[i], sp.csr_matrix((d * len(iz), d * len(iz)))]
    blocks.append(sp.csr_matrix((len(ix), len(ix))))
    return sp.block_diag(blocks, format="csc")
