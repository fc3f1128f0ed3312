"""Direct collocation of a `BVP` into one NLP (built once, solved many times).

Unknowns, interval by interval (i = 0..N-1), all divided by their scales:
    [X_i0 .. X_id (nx each), Z_i1 .. Z_id (nz each)] ... X_N (nx), w (nw)
Constraints, interval by interval, then the boundary conditions:
    collocation  sum_k C[k,j] X_ik - h_i f(X_ij, Z_ij, w, p, s_ij) = 0   (nx d)
    algebraic    h(X_ij, Z_ij, w, p, s_ij) = 0                          (nz d)
    continuity   X_(i+1)0 - sum_k D[k] X_ik = 0                          (nx)
    boundary     r(X_00, X_N, w, p) = 0                                  (nr)
One interval Function is written symbolically once and mapped over the mesh (no Python loop over
intervals in the graph), then expanded to SX for IPOPT.
"""
from __future__ import annotations

import numpy as np
import casadi as ca

from .bvp import BVP
from .scheme import CollocationScheme

__all__ = ["Transcription"]


class Transcription:
    """Layout and symbolic NLP of `bvp` collocated by `scheme` on `mesh` (increasing, 0 -> 1)."""

    def __init__(self, bvp: BVP, scheme: CollocationScheme, mesh):
        mesh = np.asarray(mesh, float)
        if mesh.ndim != 1 or mesh.size < 2 or np.any(np.diff(mesh) <= 0) or mesh[0] != 0.0 or mesh[-1] != 1.0:
            raise ValueError("mesh must increase strictly from 0 to 1")
        self.bvp, self.scheme, self.mesh = bvp, scheme, mesh
        self.N = mesh.size - 1
        nx, nz, nw, d = bvp.nx, bvp.nz, bvp.nw, scheme.degree
        self.blk = nx * (d + 1) + nz * d
        self.nv = self.N * self.blk + nx + nw
        self._build()

    # --- symbolic --------------------------------------------------------------------------
    def _interval_function(self) -> ca.Function:
        b, sc = self.bvp, self.scheme
        nx, nz, d = b.nx, b.nz, sc.degree
        Xs = ca.SX.sym("X", nx, d + 1)
        Zs = ca.SX.sym("Z", nz, d)
        w, p = ca.SX.sym("w", b.nw), ca.SX.sym("p", b.np)
        s0, h = ca.SX.sym("s0"), ca.SX.sym("h")
        fn = b.functions()
        xs, zs = ca.DM(b.x_scale), ca.DM(b.z_scale)
        X = ca.diag(xs) @ Xs
        Z = ca.diag(zs) @ Zs
        W = ca.diag(ca.DM(b.w_scale)) @ w if b.nw else w
        col, alg, quad, cin = [], [], 0, []
        for j in range(d):
            sj = s0 + h * sc.tau[j]
            args = (X[:, j + 1], Z[:, j], W, p, sj)
            xp = X @ ca.DM(sc.C[:, j])
            col.append((xp - h * fn["f"](*args)) / xs)
            alg.append(fn["h"](*args) / ca.DM(b.h_scale))
            quad += h * sc.B[j] * fn["quad"](*args)
            if b.nc:
                cin.append(fn["c"](*args))
        xend = (X @ ca.DM(sc.D)) / xs
        outs = [ca.vertcat(*col), ca.vertcat(*alg) if nz else ca.SX(0, 1), xend, quad,
                ca.vertcat(*cin) if b.nc else ca.SX(0, 1)]
        return ca.Function("interval", [Xs, Zs, w, p, s0, h], outs,
                           ["X", "Z", "w", "p", "s0", "h"], ["col", "alg", "xend", "quad", "c"])

    def _build(self):
        b, d, N = self.bvp, self.scheme.degree, self.N
        nx, nz, nw = b.nx, b.nz, b.nw
        V = ca.MX.sym("V", self.nv)
        P = ca.MX.sym("P", b.np)
        body = ca.reshape(V[: N * self.blk], self.blk, N)
        Xc = ca.reshape(body[: nx * (d + 1), :], nx, (d + 1) * N)
        Zc = ca.reshape(body[nx * (d + 1):, :], nz, d * N)
        XN = V[N * self.blk: N * self.blk + nx]
        w = V[N * self.blk + nx:]
        F = self._interval_function().map(N)
        s0 = ca.DM(self.mesh[:-1]).T
        hh = ca.DM(np.diff(self.mesh)).T
        col, alg, xend, quad, cin = F(Xc, Zc, w, P, s0, hh)
        if N > 1:
            nxt = ca.horzcat(Xc[:, ca.Slice(d + 1, (d + 1) * N, d + 1)], XN)
        else:
            nxt = XN
        cont = nxt - xend
        fn = b.functions()
        xs, ws = ca.DM(b.x_scale), ca.DM(b.w_scale)
        xa, xb = ca.diag(xs) @ Xc[:, 0], ca.diag(xs) @ XN
        W = ca.diag(ws) @ w if nw else w
        r = fn["r"](xa, xb, W, P) / ca.DM(b.r_scale)
        per = ca.vertcat(ca.reshape(col, nx * d, N), ca.reshape(alg, nz * d, N), cont)
        self.ng_eq = per.numel() + b.nr
        g = ca.vertcat(ca.vec(per), r, ca.vec(cin))
        J = fn["terminal"](xa, xb, W, P) + ca.sum2(quad)
        self.nlp = {"x": V, "p": P, "f": J, "g": g}
        self.ng = g.numel()
        # residual blocks for the honest success check (dimensionless)
        self.residual_fn = ca.Function("residuals", [V, P], [col, alg, cont, r], ["V", "P"],
                                       ["collocation", "algebraic", "continuity", "boundary"])
        self.unpack_fn = ca.Function("trajectories", [V], [Xc, Zc, XN, w], ["V"], ["Xc", "Zc", "XN", "w"])
        # bounds
        self.lbg = np.concatenate([np.zeros(self.ng_eq), np.tile(b.c_lb, N * d) if b.nc else []])
        self.ubg = np.concatenate([np.zeros(self.ng_eq), np.tile(b.c_ub, N * d) if b.nc else []])
        blk_lb = np.concatenate([np.tile(b.x_lb / b.x_scale, d + 1), np.tile(b.z_lb / b.z_scale, d)])
        blk_ub = np.concatenate([np.tile(b.x_ub / b.x_scale, d + 1), np.tile(b.z_ub / b.z_scale, d)])
        self.lbx = np.concatenate([np.tile(blk_lb, N), b.x_lb / b.x_scale, b.w_lb / b.w_scale])
        self.ubx = np.concatenate([np.tile(blk_ub, N), b.x_ub / b.x_scale, b.w_ub / b.w_scale])

    # --- numeric layout ------------------------------------------------------------------------
    def node_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates of the state nodes (N(d+1),) and of the collocation points (N d,)."""
        h = np.diff(self.mesh)
        xs = (self.mesh[:-1, None] + h[:, None] * self.scheme.nodes[None, :]).ravel()
        zs = (self.mesh[:-1, None] + h[:, None] * self.scheme.tau[None, :]).ravel()
        return xs, zs

    def pack(self, Xc: np.ndarray, Zc: np.ndarray, XN: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Physical arrays -> scaled NLP vector. Xc (nx, N(d+1)), Zc (nz, N d), XN (nx,), w (nw,)."""
        b, d, N = self.bvp, self.scheme.degree, self.N
        Xc = np.asarray(Xc, float) / b.x_scale[:, None]
        Zc = np.asarray(Zc, float).reshape(b.nz, N * d) / b.z_scale[:, None]
        # column i of `body` = [vec(X_i) ; vec(Z_i)] (column-major, as in _build)
        body = np.concatenate([Xc.T.reshape(N, (d + 1) * b.nx).T, Zc.T.reshape(N, d * b.nz).T], axis=0)
        return np.concatenate([body.T.ravel(), np.asarray(XN, float) / b.x_scale,
                               np.asarray(w, float).reshape(-1) / b.w_scale])

    def unpack(self, V: np.ndarray):
        """Scaled NLP vector -> physical (Xc, Zc, XN, w)."""
        b = self.bvp
        Xc, Zc, XN, w = (np.array(a, float) for a in self.unpack_fn(V))
        return (Xc * b.x_scale[:, None], Zc * b.z_scale[:, None], XN.ravel() * b.x_scale,
                w.ravel() * b.w_scale)
