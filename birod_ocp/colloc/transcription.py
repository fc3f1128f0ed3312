"""Direct collocation of a `BVP` into one NLP (built once, solved many times).

Unknowns, interval by interval (i = 0..N-1), all divided by their scales:
    [X_i0 .. X_id (nx each), Z_i1 .. Z_id (nz each), W_i (nw)] ... X_N (nx)
The unknown constants w have one copy W_i per interval, tied by W_i = W_(i-1): shared (broadcast)
decision variables made the Hessian construction superlinear in N and put dense columns in the
KKT matrix (measured: 40 s to build and 3 s per IPOPT iteration at N = 2000 for 3 constants).
Constraints, interval by interval, then the boundary conditions:
    collocation  sum_k C[k,j] X_ik - h_i f(X_ij, Z_ij, w, p, s_ij) = 0   (nx d)
    algebraic    h(X_ij, Z_ij, w, p, s_ij) = 0                          (nz d)
    continuity   X_(i+1)0 - sum_k D[k] X_ik = 0                          (nx)
    constants    W_i - W_(i-1) = 0, i >= 1                                (nw)
    boundary     r(X_00, X_N, W_0, p) = 0                                (nr)
One interval Function is written symbolically once and mapped over the mesh (no Python loop over
intervals in the graph), then expanded to SX for IPOPT.

Energy (when the BVP declares one): E_k = e_term_k(x(0), x(1), w, p) + sum_i h_i sum_j B_j
e_k(X_ij, Z_ij, w, p, s_ij), the collocation quadrature. It is the collocation of the augmented
ODE E' = e with E(0) = 0, so E(1) is a mesh-point value of the same scheme and converges at its
order (2d for Gauss-Legendre, 2d-1 for Radau), not at the interpolants' order.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import casadi as ca

from .bvp import BVP
from .cache import STRUCTURES, bvp_digest, structure_key
from .scheme import CollocationScheme

__all__ = ["Transcription", "CollocationNLP"]


class Transcription:
    """Layout and symbolic NLP of `bvp` collocated by `scheme` on `mesh` (increasing, 0 -> 1).

    `Transcription.built` counts the NLPs built in this process (sweep records report how many a
    sweep needed: one for a sweep over an NLP parameter); a transcription of a structure built
    before (colloc.cache: same BVP graph, scheme and mesh) counts too, but takes its Functions and
    symbolic NLP from the structure cache instead of building them (`key`)."""

    built = 0

    def __init__(self, bvp: BVP, scheme: CollocationScheme, mesh):
        Transcription.built += 1
        mesh = np.asarray(mesh, float)
        if mesh.ndim != 1 or mesh.size < 2 or np.any(np.diff(mesh) <= 0) or mesh[0] != 0.0 or mesh[-1] != 1.0:
            raise ValueError("mesh must increase strictly from 0 to 1")
        self.bvp, self.scheme, self.mesh = bvp, scheme, mesh
        self.N = mesh.size - 1
        nx, nz, nw, d = bvp.nx, bvp.nz, bvp.nw, scheme.degree
        self.blk = nx * (d + 1) + nz * d + nw
        self.nv = self.N * self.blk + nx
        tableau = (scheme.name, scheme.degree, scheme.tau, scheme.C, scheme.D, scheme.B)
        self.interval_key = structure_key("interval functions", bvp_digest(bvp), tableau)
        self.key = structure_key("transcription", self.interval_key, mesh)
        self._take(STRUCTURES.memory(self.key, self._build, self.nv))

    def _take(self, nlp: "CollocationNLP") -> None:
        """This transcription's symbolic NLP and Functions: `nlp`, built or shared (colloc.cache)."""
        self.parts = nlp
        self.nlp, self.w_blocks, self.P_intervals = nlp.nlp, nlp.w_blocks, nlp.P_intervals
        self.ng_eq, self.ng = nlp.ng_eq, nlp.ng
        self.interval_fn, self.boundary_fn = nlp.interval["interval"], nlp.interval["boundary"]
        # the energy's interval Function (with an energy): the stability formulation's per-interval
        # derivatives (stability/assembly.py)
        self.energy_interval_fn = nlp.interval.get("energy_interval")
        self.residual_fn, self.unpack_fn, self.energy_fn = nlp.residual_fn, nlp.unpack_fn, nlp.energy_fn
        self.lbg, self.ubg, self.lbx, self.ubx = nlp.lbg, nlp.ubg, nlp.lbx, nlp.ubx

    # --- symbolic --------------------------------------------------------------------------
    def _interval_function(self) -> ca.Function:
        b, sc = self.bvp, self.scheme
        nx, nz, d = b.nx, b.nz, sc.degree
        Xs = ca.SX.sym("X", nx, d + 1)
        Zs = ca.SX.sym("Z", nz, d)
        w, p = ca.SX.sym("w", b.nw), ca.SX.sym("p", b.np)
        s0, h = ca.SX.sym("s0"), ca.SX.sym("h")
        fn = b.functions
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

    def _energy_interval_function(self) -> ca.Function:
        """(X (nx, d+1) scaled, Z (nz, d) scaled, w, p, s0, h) -> h sum_j B_j e(X_j, Z_j, w, p, s_j), (ne,)."""
        b, sc = self.bvp, self.scheme
        d = sc.degree
        Xs, Zs = ca.SX.sym("X", b.nx, d + 1), ca.SX.sym("Z", b.nz, d)
        w, p = ca.SX.sym("w", b.nw), ca.SX.sym("p", b.np)
        s0, h = ca.SX.sym("s0"), ca.SX.sym("h")
        X, Z = ca.diag(ca.DM(b.x_scale)) @ Xs, ca.diag(ca.DM(b.z_scale)) @ Zs
        W = ca.diag(ca.DM(b.w_scale)) @ w if b.nw else w
        e = b.functions["energy"]
        quad = sum(h * sc.B[j] * e(X[:, j + 1], Z[:, j], W, p, s0 + h * sc.tau[j]) for j in range(d))
        return ca.Function("energy_interval", [Xs, Zs, w, p, s0, h], [quad], ["X", "Z", "w", "p", "s0", "h"], ["e"])

    def _boundary_function(self) -> ca.Function:
        """Boundary residuals r / r_scale of the scaled (X_00, X_N, W_0, p), SX."""
        b = self.bvp
        xa, xb, w, p = ca.SX.sym("xa", b.nx), ca.SX.sym("xb", b.nx), ca.SX.sym("w", b.nw), ca.SX.sym("p", b.np)
        xs = ca.DM(b.x_scale)
        W = ca.diag(ca.DM(b.w_scale)) @ w if b.nw else w
        r = b.functions["r"](ca.diag(xs) @ xa, ca.diag(xs) @ xb, W, p) / ca.DM(b.r_scale)
        return ca.Function("boundary", [xa, xb, w, p], [r], ["xa", "xb", "w", "p"], ["r"])

    def _interval_functions(self) -> dict:
        """The per-interval SX Functions (independent of the mesh; the structure cache keeps them
        on disk): interval, boundary, energy_interval (with an energy), and the Newton system's
        one-interval and boundary Jacobians (colloc.newton)."""
        b, d = self.bvp, self.scheme.degree
        fns = {"interval": self._interval_function(), "boundary": self._boundary_function()}
        if b.ne:
            fns["energy_interval"] = self._energy_interval_function()
        # one interval: rows (col, alg, -xend) w.r.t. its own unknowns u_i = (vec X_i, vec Z_i, W_i)
        X, Z = ca.SX.sym("X", b.nx, d + 1), ca.SX.sym("Z", b.nz, d)
        w, p, s0, h = ca.SX.sym("w", b.nw), ca.SX.sym("p", b.np), ca.SX.sym("s0"), ca.SX.sym("h")
        col, alg, xend, _, _ = fns["interval"](X, Z, w, p, s0, h)
        Jloc = ca.jacobian(ca.vertcat(col, alg, -xend), ca.vertcat(ca.vec(X), ca.vec(Z), w))
        fns["interval_jacobian"] = ca.Function("newton_interval", [X, Z, w, p, s0, h], [Jloc])
        # boundary rows w.r.t. (X_00, X_N, W_0), with their structural sparsity
        ra = ca.SX.sym("xa", b.nx), ca.SX.sym("xb", b.nx), ca.SX.sym("w", b.nw), ca.SX.sym("p", b.np)
        Jr = ca.jacobian(fns["boundary"](*ra), ca.vertcat(*ra[:3]))  # the NLP's own scaled r
        fns["boundary_jacobian"] = ca.Function("newton_bc", list(ra), [Jr])
        return fns

    def _build(self) -> "CollocationNLP":
        b, d, N = self.bvp, self.scheme.degree, self.N
        nx, nz, nw = b.nx, b.nz, b.nw
        if b.local and ca.depends_on(b.r, b.p[[j for j, _ in b.local]]):
            raise ValueError("a local (piecewise-constant) parameter cannot enter the boundary conditions")
        fns = STRUCTURES.functions(self.interval_key, self._interval_functions)
        V = ca.MX.sym("V", self.nv)
        P = ca.MX.sym("P", b.np)
        body = ca.reshape(V[: N * self.blk], self.blk, N)
        Xc = ca.reshape(body[: nx * (d + 1), :], nx, (d + 1) * N)
        Zc = ca.reshape(body[nx * (d + 1): nx * (d + 1) + nz * d, :], nz, d * N)
        Wc = body[nx * (d + 1) + nz * d:, :]  # (nw, N): one copy of the constants per interval
        XN = V[N * self.blk: N * self.blk + nx]
        w = Wc[:, 0]
        F = fns["interval"].map(N)
        s0 = ca.DM(self.mesh[:-1]).T
        hh = ca.DM(np.diff(self.mesh)).T
        P_intervals = b.p_at(P, 0.5 * (self.mesh[:-1] + self.mesh[1:]))  # (np, N): local parameters
        col, alg, xend, quad, cin = F(Xc, Zc, Wc, P_intervals, s0, hh)
        if N > 1:
            nxt = ca.horzcat(Xc[:, ca.Slice(d + 1, (d + 1) * N, d + 1)], XN)
        else:
            nxt = XN
        cont = nxt - xend
        fn = b.functions
        xs, ws = ca.DM(b.x_scale), ca.DM(b.w_scale)
        xa, xb = ca.diag(xs) @ Xc[:, 0], ca.diag(xs) @ XN
        W = ca.diag(ws) @ w if nw else w
        r = fns["boundary"](Xc[:, 0], XN, w, P)
        per = ca.vertcat(ca.reshape(col, nx * d, N), ca.reshape(alg, nz * d, N), cont)
        wcon = Wc[:, 1:] - Wc[:, :-1] if N > 1 else ca.MX(nw, 0)
        ng_eq = per.numel() + wcon.numel() + b.nr
        g = ca.vertcat(ca.vec(per), ca.vec(wcon), r, ca.vec(cin))
        J = fn["terminal"](xa, xb, W, P) + ca.sum2(quad)
        # residual blocks for the honest success check (dimensionless)
        residual_fn = ca.Function("residuals", [V, P], [col, alg, cont, r, wcon], ["V", "P"],
                                  ["collocation", "algebraic", "continuity", "boundary", "constants"])
        unpack_fn = ca.Function("trajectories", [V], [Xc, Zc, XN, w], ["V"], ["Xc", "Zc", "XN", "w"])
        energy_fn = None
        if b.ne:  # the energy functional (not the objective): collocation quadrature + terminal part
            Eq = fns["energy_interval"].map(N)(Xc, Zc, Wc, P_intervals, s0, hh)
            E = ca.sum2(Eq) + fn["energy_terminal"](xa, xb, W, P)
            energy_fn = ca.Function("energy", [V, P], [E], ["V", "P"], ["E"])
        # bounds
        lbg = np.concatenate([np.zeros(ng_eq), np.tile(b.c_lb, N * d) if b.nc else []])
        ubg = np.concatenate([np.zeros(ng_eq), np.tile(b.c_ub, N * d) if b.nc else []])
        blk_lb = np.concatenate([np.tile(b.x_lb / b.x_scale, d + 1), np.tile(b.z_lb / b.z_scale, d),
                                 b.w_lb / b.w_scale])
        blk_ub = np.concatenate([np.tile(b.x_ub / b.x_scale, d + 1), np.tile(b.z_ub / b.z_scale, d),
                                 b.w_ub / b.w_scale])
        lbx = np.concatenate([np.tile(blk_lb, N), b.x_lb / b.x_scale])
        ubx = np.concatenate([np.tile(blk_ub, N), b.x_ub / b.x_scale])
        for a in (lbg, ubg, lbx, ubx):
            a.setflags(write=False)  # shared by every transcription of this structure
        return CollocationNLP(nlp={"x": V, "p": P, "f": J, "g": g}, ng_eq=ng_eq, ng=g.numel(), w_blocks=Wc,
                              P_intervals=P_intervals, interval=fns, residual_fn=residual_fn,
                              unpack_fn=unpack_fn, energy_fn=energy_fn, lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx)

    @property
    def is_square(self) -> bool:
        """Only equality constraints, as many as unknowns (an equilibrium system, no design)."""
        return self.ng == self.ng_eq == self.nv

    def equality_jacobian(self) -> ca.Function:
        """Function (V, P) -> (dg/dV (ng_eq, nv), dg/dP (ng_eq, np)) of the equality rows, built on
        first use and shared by the transcriptions of this structure (continuation: tangents,
        determinant signs, null vectors)."""
        return self.parts.equality_jacobian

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
        # column i of `body` = [vec(X_i) ; vec(Z_i) ; W_i] (column-major, as in _build)
        W = np.tile((np.asarray(w, float).reshape(-1) / b.w_scale)[:, None], (1, N))
        body = np.concatenate([Xc.T.reshape(N, (d + 1) * b.nx).T, Zc.T.reshape(N, d * b.nz).T, W], axis=0)
        return np.concatenate([body.T.ravel(), np.asarray(XN, float) / b.x_scale])

    def unpack(self, V: np.ndarray):
        """Scaled NLP vector -> physical (Xc, Zc, XN, w)."""
        b = self.bvp
        Xc, Zc, XN, w = (np.array(a, float) for a in self.unpack_fn(V))
        return (Xc * b.x_scale[:, None], Zc * b.z_scale[:, None], XN.ravel() * b.x_scale,
                w.ravel() * b.w_scale)


@dataclass(frozen=True, eq=False)
class CollocationNLP:
    """What a Transcription builds, shared by the transcriptions of one structure (colloc.cache):
    the symbolic NLP {x: V, p: P, f, g} (MX), its constant copies W_i and per-interval parameters,
    the per-interval SX Functions (`interval`: Transcription._interval_functions), the residual,
    unpack and energy Functions, and the bounds (read-only arrays)."""

    nlp: dict
    ng_eq: int
    ng: int
    w_blocks: ca.MX
    P_intervals: ca.MX
    interval: dict
    residual_fn: ca.Function
    unpack_fn: ca.Function
    energy_fn: ca.Function | None
    lbg: np.ndarray
    ubg: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray

    @cached_property
    def equality_jacobian(self) -> ca.Function:
        V, P = self.nlp["x"], self.nlp["p"]
        g = self.nlp["g"][: self.ng_eq]
        return ca.Function("jac_g_equality", [V, P], [ca.jacobian(g, V), ca.jacobian(g, P)],
                           ["V", "P"], ["dg_dV", "dg_dP"])
