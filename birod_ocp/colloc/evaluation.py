"""One evaluation per solution (issue 31 item 4): everything a result's checks and reports read,
from one call of one CasADi Function of the NLP point (V, P).

    E(V, P) -> (collocation, algebraic, continuity, boundary, constants residuals,
                Xc, Zc, XN, w           scaled trajectories (Transcription.unpack_fn),
                objective, energy,
                delta (nx, N(d+1))      |x'(s) - f(x, z, w, p, s)| / x_scale at the error-estimate
                                        test points (Solver.error_estimate's defect),
                out_k (rows_k, m_k)     each probe's stacked outputs at its points)

A `Probe` is what a consumer of every result (the model's summary, the balance check) reads: a
Function (x, z, w, p, s) -> its outputs stacked in one column, evaluated at `points(mesh)` with
the states interpolated by the collocation polynomials and z made consistent with them (Newton
on h = 0 from the interpolated z, kept only where it converged near it: models.base.consistent_z).
The interpolation is a constant sparse matrix per point set,

    x(sigma_n) = sum_j Xc[:, i_n (d+1) + j] L_j(tau_n)     (Trajectory.x)

so the whole graph is one mapped evaluation and its outputs land in preallocated arrays
(newton._Buffered): no per-block DM conversion.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from .bvp import z_rootfinder
from .cache import STRUCTURES, structure_key
from .newton import _Buffered
from .trajectory import _located_basis

__all__ = ["Probe", "Evaluation", "interpolation_matrix", "defect_points", "z_rootfinder"]

RESIDUALS = ("collocation", "algebraic", "continuity", "boundary", "constants")


@dataclass(frozen=True)
class Probe:
    """name: the key of SolveResult.samples; points: sigma (m,), or points(mesh) -> sigma; outputs:
    Function (x, z, w, p, s) -> (k, 1), one point's outputs stacked; layout ((name, first row,
    rows), ...) of that column."""

    name: str
    points: Callable | np.ndarray
    outputs: ca.Function
    layout: tuple


def defect_points(mesh, degree: int) -> np.ndarray:
    """The error estimate's d+1 test points per interval, away from the collocation points,
    (N (d+1),) interval by interval."""
    h = np.diff(mesh)
    tau_t = (np.arange(degree + 1) + 0.5) / (degree + 1)
    return (mesh[:-1, None] + h[:, None] * tau_t[None, :]).ravel()


def interpolation_matrix(mesh, nodes, per: int, sigma, derivative: bool = False, side: str = "right") -> ca.DM:
    """(N per, m) sparse: column n holds the Lagrange basis through `nodes` (or its derivative in
    sigma) at sigma_n in rows i_n per + j of the interval i_n holding it, so that
    values (k, N per) @ matrix = the polynomials at sigma (Trajectory.x / .z). Every basis entry
    is stored, zeros included (a NaN node value stays visible, as in Trajectory)."""
    s = np.clip(np.asarray(sigma, float), 0.0, 1.0)
    i, h, L, dL = _located_basis(np.asarray(mesh, float), nodes, s, side)  # side: Trajectory.z's for z
    B = dL / h if derivative else L  # (len(nodes), m)
    k = len(nodes)
    rows = (i[None, :] * per + np.arange(k)[:, None]).T.ravel()
    cols = np.repeat(np.arange(s.size), k)
    sp = ca.Sparsity.triplet(int((np.asarray(mesh).size - 1) * per), int(s.size), rows.tolist(), cols.tolist())
    return ca.DM(sp, B.T.ravel().tolist())  # triplets in column order: column n's k entries


class Evaluation:
    """The one Function of a solver's transcription and probes, called into preallocated arrays.
    `__call__(V, p)` -> dict of numpy arrays (copies: the buffers are reused by the next call).
    The Function is built once per structure and probe set (colloc.cache: the transcription's key,
    each probe's name, points and outputs Function); the buffers are this evaluation's own."""

    def __init__(self, tr, fh: ca.Function, probes=()):
        self.probes = tuple(probes)
        points = {pr.name: np.asarray(pr.points(tr.mesh) if callable(pr.points) else pr.points, float)
                  for pr in self.probes}
        build = lambda: evaluation_function(tr, fh, self.probes, points)
        try:
            key = structure_key("evaluation", tr.key, [(pr.name, points[pr.name], pr.outputs, pr.layout)
                                                       for pr in self.probes])
        except TypeError:  # a probe the key cannot hold: this evaluation's own Function
            fn, self.names, self.shapes = build()
        else:
            fn, self.names, self.shapes = STRUCTURES.memory(key, build, tr.nv)
        self.points = points
        self.fn = _Buffered(fn)

    def __call__(self, V, p) -> dict:
        vals = self.fn(V, p)
        return {k: v.reshape(self.shapes[k], order="F").copy() for k, v in zip(self.names, vals)}


def evaluation_function(tr, fh: ca.Function, probes, points: dict) -> tuple:
    """(Function (V, P) -> every output densified, output names, {name: shape}) of the module doc,
    for the transcription tr, fh = (x, z, w, p, s) -> (f, h) and the probes at their points."""
    b, sc = tr.bvp, tr.scheme
    d, mesh = sc.degree, tr.mesh
    V, P = tr.nlp["x"], tr.nlp["p"]
    Xs, Zs, XNs, ws = tr.unpack_fn(V)
    X, Z = ca.diag(ca.DM(b.x_scale)) @ Xs, ca.diag(ca.DM(b.z_scale)) @ Zs  # physical, as unpack
    w = ca.diag(ca.DM(b.w_scale)) @ ws if b.nw else ws
    outs = dict(zip(RESIDUALS, tr.residual_fn(V, P)))
    outs.update(Xc=Xs, Zc=Zs, XN=XNs, w=ws, objective=tr.nlp["f"])
    if tr.energy_fn is not None:
        outs["energy"] = tr.energy_fn(V, P)
    # the error estimate's defect at the test points (interpolated z, as Solver.error_estimate)
    s = defect_points(mesh, d)
    Xt = ca.mtimes(X, interpolation_matrix(mesh, sc.nodes, d + 1, s))
    dXt = ca.mtimes(X, interpolation_matrix(mesh, sc.nodes, d + 1, s, derivative=True))
    Zt = ca.mtimes(Z, interpolation_matrix(mesh, sc.tau, d, s, side="left")) if b.nz else ca.MX(0, s.size)
    f, _ = fh.map(s.size)(Xt, Zt, ca.repmat(w, 1, s.size), b.p_at(P, s), ca.DM(s).T)
    outs["delta"] = ca.fabs(dXt - f) / ca.repmat(ca.DM(b.x_scale), 1, s.size)
    for pr in probes:
        sig = points[pr.name]
        m = sig.size
        Xp = ca.mtimes(X, interpolation_matrix(mesh, sc.nodes, d + 1, sig))
        Zp = ca.mtimes(Z, interpolation_matrix(mesh, sc.tau, d, sig, side="left")) if b.nz else ca.MX(0, m)
        Wp, Pp, Sp = ca.repmat(w, 1, m), b.p_at(P, sig), ca.DM(sig).T
        if b.nz and reads_z(pr.outputs, b.nz):  # else z is not read: no root-finding
            Zp = consistent_z_graph(b, m)(Zp, ca.vertcat(Xp, Wp, Pp, Sp))
        outs["probe:" + pr.name] = pr.outputs.map(m)(Xp, Zp, Wp, Pp, Sp)
    fn = ca.Function("evaluation", [V, P], [ca.densify(o) for o in outs.values()])
    return fn, tuple(outs), {k: (int(o.size1()), int(o.size2())) for k, o in outs.items()}


def reads_z(fn: ca.Function, nz: int) -> bool:
    """Does fn (x, z, w, p, s) depend on its z input?"""
    args = [ca.SX.sym(f"a{i}", fn.sparsity_in(i)) for i in range(fn.n_in())]
    return bool(ca.depends_on(ca.vertcat(*[ca.vec(o) for o in fn.call(args)]), args[1]))


def consistent_z_graph(bvp, m: int) -> ca.Function:
    """(Z0 (nz, m), R = [x; w; p; s] (., m)) -> Z: Newton on h(x, z, w, p, s) = 0 for z from Z0 at
    each point, kept where it is finite and within 1e-3 (1 + |Z0|) of Z0 (else Z0): the graph
    form of models.base.consistent_z (same root-finder, same acceptance)."""
    rf = z_rootfinder(bvp)
    z0, r = ca.MX.sym("z0", bvp.nz), ca.MX.sym("r", rf.nnz_in(1))
    z = rf(z0, r)
    finite = ca.mmin(z - z == 0)  # 0 if any entry is NaN or inf (mmax / mmin skip NaN)
    ok = ca.logic_and(finite, ca.mmax(ca.fabs(z - z0)) <= 1e-3 * (1 + ca.mmax(ca.fabs(z0))))
    one = ca.Function("z_consistent", [z0, r], [ca.if_else(ok, z, z0)])
    return one.map(m)
