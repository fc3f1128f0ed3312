"""The energy formulation's derivatives assembled per interval (issue 26, item 2), as Newton's
Jacobian is (birod_ocp.colloc.newton): one interval Function, mapped over the mesh, one boundary
Function, and the sparse matrices put together by index arithmetic in a pattern fixed at build.

Interval i owns its block u_i = (vec X_i, vec Z_i, W_i) of the scaled NLP vector V (the layout of
birod_ocp.colloc.transcription) and q_i = u_i[per], its configuration entries; nothing else of V
enters its rows or its energy. Its Function (SX, from the transcription's own interval Functions)
gives, with e_i = sum_k h_i sum_j B_j e_k(X_ij, Z_ij, w, p, s_ij) / energy_scale:
    grad_i = de_i / dq_i                                             (nq_i,)
    Jc_i   = d (col_i[config], -xend_i[config]) / dq_i               nonzeros
    H_i    = d^2 (e_i + lam_i . col_i[config]) / dq_i^2              nonzeros
(xend is linear: the continuity rows carry no curvature, and their +I on the next interval's first
node is a constant). The boundary Function gives the same of the terminal energy and the kinematic
boundary rows in qb = (X_00[config], X_N[config]). Summed where an entry appears twice (X_00 in
interval 0 and in qb), these are exactly the derivatives of E(q) and c(q) of
birod_ocp.stability.formulation, the whole-graph route's, to round-off.

Cost at 8,206 NLP unknowns (planar cantilever, N = 200, Legendre 4): the build is SX derivatives of
one interval and one boundary (no MX graph of the whole NLP to differentiate): benchmarks/notes.md.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp

__all__ = ["IntervalAssembly"]


def _nonzeros(m) -> ca.SX:
    """The structural nonzeros of an SX matrix as a column (column-major, as get_triplet lists them)."""
    return ca.sparsity_cast(m, ca.Sparsity.dense(m.nnz(), 1))


class _Pattern:
    """A sparse (shape) matrix from values listed at (rows, cols) (k,), duplicates summed: the CSC
    pattern and each listed value's slot in it are computed once; `matrix(vals)` is one bincount."""

    def __init__(self, shape, rows, cols):
        rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
        if rows.size and (rows.min() < 0 or cols.min() < 0):
            raise AssertionError("an assembled entry outside the configuration / kinematic rows")
        key, self.slot = np.unique(cols * shape[0] + rows, return_inverse=True)  # column-major: CSC order
        self.indices = (key % shape[0]).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(key // shape[0], minlength=shape[1]))])
        self.shape, self.nnz = shape, key.size

    def matrix(self, vals) -> sp.csc_matrix:
        data = np.bincount(self.slot, weights=vals, minlength=self.nnz)
        return sp.csc_matrix((data, self.indices.copy(), self.indptr.copy()), shape=self.shape)


class IntervalAssembly:
    """Gradient (n,), constraint Jacobian (m, n) and Lagrangian Hessian (n, n) in q of the energy
    formulation of `tr`, assembled per interval. `per` (blk,) marks an interval block's
    configuration entries, `cx` (nx,) the configuration states, `kin_r` (nr,) the kinematic boundary
    rows; `index` (n,) and `rows` (m,) are q's entries in V and c's rows in g."""

    def __init__(self, tr, per, cx, kin_r, index, rows):
        b, N, blk = tr.bvp, tr.N, tr.blk
        nx, nz, nw, d = b.nx, b.nz, b.nw, tr.scheme.degree
        R, ni = nx * d + nz * d + nx, nx * d + nz * d
        n, m = index.size, rows.size
        qpos = np.full(tr.nv, -1)
        qpos[index] = np.arange(n)
        rpos = np.full(tr.ng, -1)
        rpos[rows] = np.arange(m)
        lq, ic = np.flatnonzero(per), np.flatnonzero(cx)
        lcol = np.flatnonzero(np.tile(cx, d))  # the configuration's collocation rows of an interval
        i = np.arange(N)
        # --- the interval Function, mapped ---------------------------------------------------------
        u, lam = ca.SX.sym("u", blk), ca.SX.sym("lam", lcol.size)
        p, s0, h = ca.SX.sym("p", b.np), ca.SX.sym("s0"), ca.SX.sym("h")
        X = ca.reshape(u[: nx * (d + 1)], nx, d + 1)
        Z = ca.reshape(u[nx * (d + 1): nx * (d + 1) + nz * d], nz, d)
        w = u[nx * (d + 1) + nz * d:]
        col, _, xend, _, _ = tr.interval_fn(X, Z, w, p, s0, h)
        e = ca.sum1(tr.energy_interval_fn(X, Z, w, p, s0, h)) / b.energy_scale
        q = u[lq.tolist()]
        ck = col[lcol.tolist()]
        Jc = ca.jacobian(ca.vertcat(ck, -xend[ic.tolist()]), q)
        H = ca.hessian(e + ca.dot(lam, ck), q)[0]
        args = [u, p, s0, h]
        self._interval_grad = ca.Function("stability_interval_gradient", args, [ca.gradient(e, q)]).map(N)
        self._interval_jac = ca.Function("stability_interval_jacobian", args, [_nonzeros(Jc)]).map(N)
        self._interval_hess = ca.Function("stability_interval_hessian", args + [lam], [_nonzeros(H)]).map(N)
        # V index of interval i's configuration entry k: i blk + lq[k]; as (entries, N) arrays
        vq = qpos[lq[:, None] + i[None, :] * blk]
        self._grad_pos = vq
        jr, jc = (np.asarray(v, np.int64) for v in Jc.sparsity().get_triplet())
        jrow = np.where(jr < lcol.size, lcol[np.minimum(jr, lcol.size - 1)],
                        ni + ic[np.maximum(jr - lcol.size, 0)])
        j_rows = [rpos[jrow[:, None] + i[None, :] * R].ravel("F")]
        j_cols = [vq[jc].ravel("F")]
        # continuity: +I on the next interval's first node (X_N after the last interval)
        j_rows.append(rpos[(ni + ic)[:, None] + i[None, :] * R].ravel("F"))
        j_cols.append(qpos[ic[:, None] + (i[None, :] + 1) * blk].ravel("F"))
        self._ones = np.ones(ic.size * N)
        hr, hc = (np.asarray(v, np.int64) for v in H.sparsity().get_triplet())
        h_rows, h_cols = [vq[hr].ravel("F")], [vq[hc].ravel("F")]
        # --- the boundary Function: terminal energy and kinematic boundary rows in (X_00, X_N) -------
        xa, xb, wb, pb = ca.SX.sym("xa", nx), ca.SX.sym("xb", nx), ca.SX.sym("w", nw), ca.SX.sym("p", b.np)
        kin = np.flatnonzero(kin_r)
        lamb = ca.SX.sym("lam", kin.size)
        xs = ca.DM(b.x_scale)
        W = ca.diag(ca.DM(b.w_scale)) @ wb if nw else wb
        et = ca.sum1(b.functions["energy_terminal"](ca.diag(xs) @ xa, ca.diag(xs) @ xb, W, pb)) / b.energy_scale
        rk = tr.boundary_fn(xa, xb, wb, pb)[kin.tolist()]
        qb = ca.vertcat(xa[ic.tolist()], xb[ic.tolist()])
        Jb, Hb = ca.jacobian(rk, qb), ca.hessian(et + ca.dot(lamb, rk), qb)[0]
        self._boundary_grad = ca.Function("stability_boundary_gradient", [xa, xb, wb, pb], [ca.gradient(et, qb)])
        self._boundary_jac = ca.Function("stability_boundary_jacobian", [xa, xb, wb, pb], [_nonzeros(Jb)])
        self._boundary_hess = ca.Function("stability_boundary_hessian", [xa, xb, wb, pb, lamb], [_nonzeros(Hb)])
        vb = qpos[np.concatenate([ic, N * blk + ic])]
        self._bq = vb
        br, bc = (np.asarray(v, np.int64) for v in Jb.sparsity().get_triplet())
        r0 = N * R + (N - 1) * nw
        j_rows.append(rpos[r0 + kin[br]])
        j_cols.append(vb[bc])
        br, bc = (np.asarray(v, np.int64) for v in Hb.sparsity().get_triplet())
        h_rows.append(vb[br])
        h_cols.append(vb[bc])
        self._J = _Pattern((m, n), np.concatenate(j_rows), np.concatenate(j_cols))
        # the Hessian symmetrised in the pattern: each value halved at (r, c) and at (c, r)
        h_rows, h_cols = np.concatenate(h_rows), np.concatenate(h_cols)
        self._H = _Pattern((n, n), np.concatenate([h_rows, h_cols]), np.concatenate([h_cols, h_rows]))
        # the multipliers of interval i's configuration collocation rows, and of the boundary rows
        self._lam_col = rpos[lcol[:, None] + i[None, :] * R]
        self._lam_b = rpos[r0 + kin]
        if self._lam_col.size and self._lam_col.min() < 0 or self._lam_b.size and self._lam_b.min() < 0:
            raise AssertionError("a configuration row outside the formulation's rows")
        # numeric inputs that do not change: interval starts and lengths, the layout
        self._s0, self._h = tr.mesh[None, :-1], np.diff(tr.mesh)[None, :]
        self._mid = 0.5 * (tr.mesh[:-1] + tr.mesh[1:])
        self._p_at = b.p_at
        self._N, self._blk, self._nx, self._nw, self._n = N, blk, nx, nw, n
        self._ow = nx * (d + 1) + nz * d  # offset of W_i in a block

    def _inputs(self, V, p):
        V = np.asarray(V, float).ravel()
        p = np.atleast_1d(np.asarray(p, float)).ravel()
        N, blk, nx, ow, nw = self._N, self._blk, self._nx, self._ow, self._nw
        U = V[: N * blk].reshape(N, blk).T  # (blk, N): one column per interval
        bnd = (U[:nx, 0], V[N * blk: N * blk + nx], U[ow: ow + nw, 0], p)
        return U, self._p_at(p, self._mid), bnd

    def gradient(self, V, p) -> np.ndarray:
        """grad E (n,) at V (nv,), p (np,)."""
        U, Pi, bnd = self._inputs(V, p)
        grad = np.zeros(self._n)
        grad[self._grad_pos.ravel("F")] = np.asarray(self._interval_grad(U, Pi, self._s0, self._h)).ravel("F")
        grad[self._bq] += np.asarray(self._boundary_grad(*bnd)).ravel()
        return grad

    def jacobian(self, V, p) -> sp.csc_matrix:
        """J = dc/dq (m, n) CSC at V, p."""
        U, Pi, bnd = self._inputs(V, p)
        ji = np.asarray(self._interval_jac(U, Pi, self._s0, self._h))
        return self._J.matrix(np.concatenate([ji.ravel("F"), self._ones, np.asarray(self._boundary_jac(*bnd)).ravel()]))

    def hessian(self, V, p, lam) -> sp.csc_matrix:
        """H (n, n) CSC, symmetric exactly, of E + lam . c at V, p; lam (m,) the multipliers of c's rows."""
        U, Pi, bnd = self._inputs(V, p)
        lam = np.asarray(lam, float).ravel()
        hi = np.asarray(self._interval_hess(U, Pi, self._s0, self._h, lam[self._lam_col]))
        hb = np.asarray(self._boundary_hess(*bnd, lam[self._lam_b])).ravel()
        hv = 0.5 * np.concatenate([hi.ravel("F"), hb])
        return self._H.matrix(np.concatenate([hv, hv]))
