"""The `data` objective term (issue 24): measured points of a centreline, or a measured quantity
against arc length, as weighted residuals of the NLP unknowns.

Points (file columns x, y[, z][, s][, sigma], design/data.py), in the model's frame after an
optional rigid motion of the data frame (`rigid: true`; planar an angle phi and a translation,
R(phi) p + t; spatial the Cayley parameters w, R = I + 2 (W + W^2) / (1 + |w|^2), and t):

    r_k = (c(sigma_k) - (R p_k + t)) / w_k        c: the rod's centreline (`rod`)

with w_k the point's sigma (given) or the data's length scale (sigma estimated afterwards from
the residuals, design/fit.py). sigma_k = s_k / L0- when the file gives s (on the plus rod the
gluing map's preimage G0^-1(s_k) / L0-: reference_sigma), else an NLP
unknown in [0, 1] (`positions: unknown`, an orthogonal-distance fit) with sigma_k+1 >= sigma_k
(the points are ordered along the rod as in the file). At an unknown sigma the centreline is the
collocation polynomial of one interval, the point's own: the outputs at that interval's state
nodes (known sigma) times the Lagrange basis of (sigma - mesh_i) / h_i. A point's interval is
the one holding its start position (the data's chord length, `start_positions`),
and its sigma may leave it by EXTEND intervals each side (the polynomial extrapolated: still of
the scheme's order for a smooth centreline, its error magnified by the polynomial's growth off
its interval, ~10-100 for degree 3). The fit is the model's only where every point ends in (or on
the edge of) its interval: fit() re-builds with a point outside re-assigned to the interval that
holds it, pinned to it (window 0, an Assignment), and re-solves warm, until none is outside
(design/assigned.py). (A window of several intervals, each with its own polynomial, is not
smooth in sigma while IPOPT's iterates are off the equilibrium: the states jump across interval
ends until continuity holds, and IPOPT stalled on it.) One interval per point
keeps the Hessian sparse: a basis over all intervals couples each position to every node, and
IPOPT's Hessian took ~0.17 s per iteration at 40 points (16 intervals).

A quantity (file columns s, value[, sigma]): r_k = (q(sigma_k) - value_k) / w_k.

The term's objective is J = mean_k |r_k|^2 (a mean chi^2 with sigma given); its residuals,
their extra unknowns (positions, rigid motion; bounds, starts) and rows (monotone positions)
are returned as a DataBuilt for DesignNLP and the covariance.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..colloc.scheme import lagrange_basis

from .data import DataSet, read_data

__all__ = ["DataBuilt", "build_data_term", "arc_length", "read_term_data", "data_path", "rotation",
           "lagrange_function", "kabsch", "start_positions", "unknown_positions", "lagrange_weights", "node_values",
           "rod_length", "weights", "gluing_map", "reference_sigma",
           "Assignment", "intervals_of", "rigid_count", "moved", "nearest"]
EXTEND = 1.0            # an unknown position may leave its interval by this many intervals each side
DENSE = 2001            # start of unknown positions: the start curve sampled at this many sigma
GLUING_GRID = 4097      # the gluing map's inverse (reference_sigma): bracketed on this grid of s0-, finer than the
                        # scene check's, then BISECTIONS halvings: the cell (L0- / 4096) / 2^60, below rounding
BISECTIONS = 60
PREIMAGE = 1e-9         # |G0(s0) - s| left after the bisection, relative to L0+: more means G0 jumps over s


@dataclass
class Assignment:
    """The unknown positions' intervals of a re-build: each point's interval the one holding
    sigma (m,), its window `window` (m,) intervals each side (EXTEND, or 0: pinned to it)."""
    sigma: np.ndarray
    window: np.ndarray


def intervals_of(mesh: np.ndarray, sig) -> np.ndarray:
    """The interval index (m,) holding each sigma (a node: the interval to its right; 1: the last)."""
    return np.clip(np.searchsorted(mesh, np.asarray(sig, float), side="right") - 1, 0, len(mesh) - 2)


@dataclass
class DataBuilt:
    """One data term: residual (MX, n), its row labels; extra unknowns (MX, ne) with names,
    bounds and a start(curve) -> (ne,) given the start equilibrium's curve(sigma) -> (k, m);
    rows (g, lb, ub) it adds; the data set and the rod's reference length."""
    label: str
    data: DataSet
    residual: ca.MX
    weighted: bool                      # True: the residuals are divided by the given sigma
    scale: float                        # w when not weighted (the data's length scale)
    extra: ca.MX
    extra_names: list
    extra_lb: np.ndarray
    extra_ub: np.ndarray
    g: list = field(default_factory=list)
    lb: list = field(default_factory=list)
    ub: list = field(default_factory=list)
    start: object = None
    length: float = 1.0
    comps: tuple = ()
    rigid: bool = False
    unknown: bool = False
    rod: str = "minus"                  # whose arc length the data's s measures (rod_length, reference_sigma)
    intervals: np.ndarray | None = None  # unknown positions: each point's interval (its polynomial's)
    window: np.ndarray | None = None     # unknown positions: each point's window, intervals each side
    nodes: ca.MX | None = None           # the centreline at every interval's state nodes (node_values), (k, N (d+1))

    @property
    def J(self):
        return ca.sumsqr(self.residual) / self.residual.numel()


def lagrange_function(nodes: np.ndarray) -> ca.Function:
    """tau (scalar) -> (n,) the Lagrange polynomials through `nodes` (n,) (the scheme's state
    nodes in [0, 1]) at tau, in product form."""
    tau = ca.SX.sym("tau")
    n = len(nodes)
    out = []
    for k in range(n):
        L = 1
        for r in range(n):
            if r != k:
                L = L * (tau - nodes[r]) / (nodes[k] - nodes[r])
        out.append(L)
    return ca.Function("lagrange", [tau], [ca.vertcat(*out)])


def start_positions(pts: np.ndarray, curve, rigid: bool, given_sigma=None) -> tuple[np.ndarray, list]:
    """(sigma (m,), rigid parameters) at the start, curve(sigma) -> (k, m) the start equilibrium's
    curve: the data's chord length along the rod (the start's shape may be far from the data's,
    so projecting on it misplaces points; the chord is the arc length of a densely measured rod),
    from the first point's projection (without rigid: the frames agree) or 0 (with rigid); then
    the rigid motion aligning the points with the curve at those sigma (Kabsch). curve None (the
    start did not solve; its run reports it): the chord as a fraction of the data's, no motion."""
    if curve is None:
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        return (chord / chord[-1] if chord[-1] > 0 else np.linspace(0.0, 1.0, len(pts))), []
    if given_sigma is None:
        dense = np.linspace(0.0, 1.0, DENSE)
        cd = curve(dense).T                                       # (DENSE, k)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(cd, axis=0), axis=1))])
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        first = 0.0 if rigid else arc[int(np.argmin(((cd - pts[0]) ** 2).sum(-1)))]
        sig = np.interp(np.minimum(first + chord, arc[-1]), arc, dense)
    else:
        sig = np.asarray(given_sigma, float)
    params: list = []
    if rigid:
        R, tt = kabsch(pts, curve(sig).T)
        params = _rigid_params(R, tt)
    return sig, params


def rigid_count(k: int) -> int:
    """The rigid motion's parameters for points of k coordinates: planar the angle and t (3),
    spatial Cayley's w and t (6) (module doc)."""
    return 3 if k == 2 else 6


def moved(pts: np.ndarray, params) -> np.ndarray:
    """The points pts (m, k) moved by the rigid motion of `params` (rigid_count(k),): R p + t."""
    params = np.asarray(params, float)
    k = pts.shape[1]
    return pts @ np.array(ca.DM(rotation(ca.DM(params), k))).T + params[-k:]


def nearest(pts: np.ndarray, cd: np.ndarray, grid: np.ndarray, monotone: bool = False) -> tuple:
    """(sigma (m,), squared distance (m,)): each point of pts (m, k) at the nearest of the curve's
    samples cd (g, k) at sigma = grid (g,), the projection's start or (on a dense grid) the
    projection itself; monotone: sigma then made non-decreasing in file order (the distances stay the
    nearest samples')."""
    d2 = ((pts[:, None, :] - cd[None, :, :]) ** 2).sum(-1)
    i = np.argmin(d2, axis=1)
    sig = grid[i]
    return (np.maximum.accumulate(sig) if monotone else sig), d2[np.arange(len(pts)), i]


def rotation(params, k: int):
    """R (k, k) of the rigid-motion parameters: planar an angle, spatial Cayley's w (module doc)."""
    if k == 2:
        c, s = ca.cos(params[0]), ca.sin(params[0])
        return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))
    w = params[:3]
    W = ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]), ca.horzcat(-w[1], w[0], 0))
    return ca.DM.eye(3) + 2 * (W + W @ W) / (1 + ca.sumsqr(w))


def kabsch(P: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) minimising sum |R p_i + t - q_i|^2, P, Q (m, k); R a proper rotation."""
    pc, qc = P.mean(0), Q.mean(0)
    U, _, Vt = np.linalg.svd((P - pc).T @ (Q - qc))
    D = np.eye(P.shape[1])
    D[-1, -1] = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ D @ U.T
    return R, qc - R @ pc


def _rigid_params(R: np.ndarray, t: np.ndarray) -> list:
    """The rigid-motion parameters of (R, t): planar the angle, spatial Cayley's w (R not a half turn)."""
    if R.shape[0] == 2:
        return [float(np.arctan2(R[1, 0], R[0, 0])), *map(float, t)]
    I = np.eye(3)
    K = (R - I) @ np.linalg.inv(R + I)
    return [float(K[2, 1]), float(K[0, 2]), float(K[1, 0]), *map(float, t)]


def node_values(sampler, V, P, comps) -> ca.MX:
    """The outputs `comps` at every interval's state nodes, (k, N (d+1)): rows of the states
    themselves when they are states (a centreline's coordinates usually are: linear in V), else
    the model's outputs evaluated there (sampler.at)."""
    names = tuple(sampler.bvp.x_names)
    if all(c in names for c in comps):
        X = sampler.physical(V)[0]
        return ca.vertcat(*[X[names.index(c), :] for c in comps])
    Q = sampler.at(V, P, sampler.tr.node_points()[0])
    return ca.vertcat(*[Q[c] for c in comps])


def gluing_map(problem):
    """G0: s0- (array) -> s0+, the scene's gluing map (attachment.gluing; proportional: (L0+/L0-) s0)."""
    gluing = (problem.scene.data.get("attachment") or {}).get("gluing") or {}
    if gluing.get("map") is not None:
        return lambda s0: np.broadcast_to(np.asarray(gluing["map"].evaluate(s0=s0), float), np.shape(s0))
    rods = problem.scene.data["rods"]
    return lambda s0: rods["plus"]["length"] / rods["minus"]["length"] * np.asarray(s0, float)


def reference_sigma(problem, rod: str, data: DataSet) -> np.ndarray:
    """sigma (m,) of the data's reference arc lengths data.s along `rod`. The models are parametrised
    by the minus rod's s0- = L0- sigma (growth.py), and the plus rod's material point s0+ is paired
    with s0- = G0^-1(s0+) (the gluing map, paper sigma+ = G0(sigma-)): on the plus rod sigma =
    G0^-1(s) / L0- (proportional gluing: s / L0+), else s / L0-. G0 is strictly increasing
    (scene/attachment.py): its preimage by bisection in the cell of a fine grid that brackets s,
    to rounding. Refused (exit 2), as its points cannot be placed: a map the grid finds not
    increasing (a SceneError at attachment.gluing), an s the map jumps over (a DataError at its line)."""
    L0m = float(problem.model.L0m)
    s = np.asarray(data.s, float)
    if rod != "plus":
        return np.clip(s / L0m, 0.0, 1.0)
    G0 = gluing_map(problem)
    grid = np.linspace(0.0, L0m, GLUING_GRID)
    g = G0(grid)
    bad = np.flatnonzero(~(np.diff(g) > 0))
    if bad.size:
        raise problem.scene.error("attachment.gluing", "a strictly increasing gluing map G0 (a plus-rod data point "
                                  "at s is placed at G0^-1(s))", f"G0 not increasing near s0 = {grid[bad[0]]:g}")
    k = np.clip(np.searchsorted(g, s, side="left"), 1, len(grid) - 1)
    lo, hi = grid[k - 1].copy(), grid[k].copy()
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        below = G0(mid) < s
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    s0 = 0.5 * (lo + hi)
    miss = np.abs(G0(s0) - s) > PREIMAGE * max(1.0, float(np.max(np.abs(g))))
    if miss.any():
        i = int(np.argmax(miss))
        data.fail(i, "s", f"an arc length the gluing map G0 (attachment.gluing) reaches on [0, {L0m:g}]",
                  f"{s[i]:g} (G0 jumps over it)")
    return np.clip(s0 / L0m, 0.0, 1.0)


def arc_length(problem, rod: str, sigma) -> np.ndarray:
    """The data's arc length s at the model's sigma on `rod` (reference_sigma's inverse): G0(L0- sigma)
    on the plus rod, else L0- sigma."""
    s0 = float(problem.model.L0m) * np.asarray(sigma, float)
    return np.asarray(gluing_map(problem)(s0), float) if rod == "plus" else s0


def rod_length(problem, rod: str) -> float:
    """The reference length whose s the data's s column measures: the plus rod's own, else L0-."""
    return float(problem.scene.data["rods"]["plus"]["length"]) if rod == "plus" else float(problem.model.L0m)


def data_path(problem, file: str) -> Path:
    """A data file's path: as given if absolute, else relative to the scene file (or the working
    directory for a scene that is not a file)."""
    src = Path(str(problem.scene.source))
    return Path(file) if Path(file).is_absolute() else (src.parent if src.is_file() else Path.cwd()) / file


def read_term_data(at: str, t: dict, problem, centrelines: dict, names, fail) -> DataSet:
    """The checked data set of the data term `t` at key path `at` (design/data.py)."""
    rod = t["rod"]
    if rod not in centrelines:
        fail(f"{at}.rod", "a centreline of the model: " + " | ".join(centrelines), repr(rod))
    L = rod_length(problem, rod)
    if t["quantity"] is not None:
        if t["quantity"] not in names:
            fail(f"{at}.quantity", "an output of the model: " + ", ".join(names), repr(t["quantity"]))
        return read_data(data_path(problem, t["file"]), (), quantity=t["quantity"], length=L)
    return read_data(data_path(problem, t["file"]), ("x", "y", "z")[: len(centrelines[rod])], length=L)


def build_data_term(at: str, t: dict, sampler, V, P, problem, centrelines: dict, fail, curve0=None,
                    assign=None) -> DataBuilt:
    """The data term `t` (design/spec.py TERM_SPECS['data']) at key path `at`; curve0(rod's
    output names) -> curve(sigma) -> (k, m): the start equilibrium's curves (the unknown
    positions' intervals); assign: the points' sigma to assign intervals from (a re-build)."""
    names = sampler.names
    rod = t["rod"]
    L = rod_length(problem, rod)
    label = f"{at}:data"
    data = read_term_data(at, t, problem, centrelines, names, fail)
    if t["quantity"] is not None:
        q = t["quantity"]
        if data.s is None:
            data.fail(None, "s", "a column s (a measured quantity is compared at its arc lengths)", "none")
        if t["rigid"]:
            fail(f"{at}.rigid", "false for a quantity (a rigid motion moves points)", "true")
        vals = sampler.at(V, P, reference_sigma(problem, rod, data))[q]
        w, weighted, scale = weights(data)
        res = ca.vec((vals - ca.DM(data.values[:, 0]).T) / ca.DM(w).T)
        return DataBuilt(label + f":{q}", data, res, weighted, scale, ca.MX(0, 1), [], np.zeros(0), np.zeros(0),
                         start=lambda curve: np.zeros(0), length=L, comps=(q,), rod=rod)
    comps = centrelines[rod]
    coords = ("x", "y", "z")[: len(comps)]
    k, m = len(comps), data.m
    unknown = unknown_positions(t, data)
    if not unknown and data.s is None:
        data.fail(None, "s", "a column s (positions: given)", "none", "or positions: unknown")
    w, weighted, scale = weights(data)
    extra, extra_names, lb, ub, rows = [], [], [], [], ([], [], [])
    mesh = sampler.tr.mesh
    n = sampler.scheme.degree + 1
    Qm = node_values(sampler, V, P, comps)                              # (k, N (d+1))
    sig_given = None
    if unknown:
        sig = ca.MX.sym(f"{at}_sigma", m)
        extra.append(sig)
        extra_names += [f"s[{i}]" for i in range(m)]
        if isinstance(assign, Assignment):
            sig0, window = assign.sigma, np.asarray(assign.window, float)
        else:
            sig0 = assign if assign is not None else \
                start_positions(data.values, curve0(comps) if curve0 is not None else None, t["rigid"])[0]
            window = np.full(m, EXTEND)
        iv = intervals_of(mesh, sig0)
        h = np.diff(mesh)[iv]
        lb.append(np.maximum(mesh[iv] - window * h, 0.0))
        ub.append(np.minimum(mesh[iv + 1] + window * h, 1.0))
        if m > 1:
            rows[0].append(sig[1:] - sig[:-1])
            rows[1].append(np.zeros(m - 1))
            rows[2].append(np.full(m - 1, np.inf))
        tau = (sig.T - ca.DM(mesh[iv]).T) / ca.DM(h).T
        Lm = lagrange_function(sampler.scheme.nodes).map(m)(tau)          # (d+1, m)
        C = 0
        for j in range(n):
            C = C + Qm[:, list(iv * n + j)] * ca.repmat(Lm[j, :], k, 1)
    else:  # the same polynomials at the given sigma: a sparse matrix of Lagrange weights
        sig_given = reference_sigma(problem, rod, data)
        C = Qm @ ca.DM(lagrange_weights(sampler, sig_given))
    pts = data.values
    if t["rigid"]:
        nr = rigid_count(k)
        rp = ca.MX.sym(f"{at}_rigid", nr)
        extra.append(rp)
        extra_names += (["rigid.angle"] if k == 2 else ["rigid.w1", "rigid.w2", "rigid.w3"]) + \
            [f"rigid.{c}" for c in coords]
        lb.append(np.array([-np.pi] + [-np.inf] * k) if k == 2 else np.full(nr, -np.inf))
        ub.append(np.array([np.pi] + [np.inf] * k) if k == 2 else np.full(nr, np.inf))
        D = rotation(rp, k) @ ca.DM(pts.T) + ca.repmat(rp[-k:], 1, m)
    else:
        D = ca.DM(pts.T)
    res = ca.vec((C - D) / ca.repmat(ca.DM(w).T, k, 1))

    lo_sig, hi_sig = (lb[0], ub[0]) if unknown else (None, None)

    def start(curve) -> np.ndarray:
        """The extra unknowns' start from the start equilibrium's curve(sigma) -> (k, m): the
        positions (in their windows) and the rigid motion of start_positions."""
        sig0, params = start_positions(pts, curve, t["rigid"], None if unknown else sig_given)
        if unknown:
            sig0 = np.maximum.accumulate(np.clip(sig0, lo_sig, hi_sig))
        return np.concatenate(([sig0] if unknown else []) + [np.asarray(params, float)])

    return DataBuilt(label, data, res, weighted, scale, ca.vertcat(*extra) if extra else ca.MX(0, 1), extra_names,
                     np.concatenate(lb) if lb else np.zeros(0), np.concatenate(ub) if ub else np.zeros(0),
                     rows[0], rows[1], rows[2], start, L, tuple(comps), bool(t["rigid"]), unknown, rod,
                     iv if unknown else None, window if unknown else None, Qm)


def lagrange_weights(sampler, sig: np.ndarray) -> sp.csc_matrix:
    """W (N (d+1), m): the outputs at every interval's state nodes (node_values) times W are the
    collocation polynomials at the known positions sig (m,): each column the Lagrange weights of
    its point's interval."""
    mesh, n, m = sampler.tr.mesh, sampler.scheme.degree + 1, len(sig)
    iv = intervals_of(mesh, sig)
    tau = (sig - mesh[iv]) / np.diff(mesh)[iv]
    Lw = lagrange_basis(sampler.scheme.nodes, tau)[0]                # (d+1, m)
    return sp.csc_matrix((Lw.T.ravel(), ((iv[:, None] * n + np.arange(n)).ravel(), np.repeat(np.arange(m), n))),
                         shape=((len(mesh) - 1) * n, m))


def unknown_positions(t: dict, data: DataSet) -> bool:
    """Whether the data term `t` with the data set `data` fits its points' positions (module doc)."""
    return t["quantity"] is None and (t["positions"] == "unknown" or (t["positions"] == "auto" and data.s is None))


def weights(data: DataSet) -> tuple:
    """(w (m,), weighted, scale): the given sigma, or one scale (the data's extent, or 1)."""
    if data.sigma is not None:
        return data.sigma, True, 1.0
    ext = max(float(np.max(np.ptp(data.values, axis=0))), float(np.max(np.abs(data.values))))
    scale = ext if ext > 0 else 1.0
    return np.full(data.m, scale), False, scale
