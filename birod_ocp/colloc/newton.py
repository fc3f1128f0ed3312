"""Damped Newton on the square collocation system g(V) = 0 of a `Transcription` (issue 5).

An equilibrium problem (no design objective, no inequalities) has as many equations as unknowns;
it needs no optimiser. The Jacobian dg/dV is assembled from the one-interval Jacobian (SX, mapped
over the mesh: the same interval Function as the NLP) and the known +-1 entries of the continuity
and constant-tying rows, in a sparsity fixed at build time; each step is one CasADi call
    dV = -J(V)^-1 g(V)     three factorisations, each kept only if its step passes the inexact-
                            Newton test |J dV + g| <= LU_ETA |g| (inf norms):
                            1. sparse LU in CasADi ('csparse', one compiled call with the residual);
                            2. SuperLU (scipy splu, partial pivoting) of the same J, its nonzeros
                               evaluated into a preallocated buffer -- csparse's pivoting is
                               unstable on the 3D Jacobians (relative residual 3e-8 .. 2 on the
                               Fig. 15 birod, N = 400 .. 3,200; SuperLU 1e-13 .. 1e-12, same cost);
                            3. sparse QR ('qr'), the last resort (4-5 LUs' cost).
damped by backtracking on ||g||^2 (Armijo), so poor guesses degrade gracefully. Failures return a
status of Newton's own space (NewtonStatus; what each means for a result: birod_ocp.result.classify);
the caller (colloc.solve.Solver) then falls back to IPOPT.

Measured (large-deflection cantilever, Legendre 4, N = 200, 8,206 unknowns): IPOPT + MUMPS
~65 ms per iteration (KKT factorisation), this ~10 ms per step.
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass
from enum import StrEnum
from functools import cached_property

import casadi as ca
import numpy as np

from .cache import STRUCTURES, structure_key
from .transcription import Transcription

__all__ = ["NewtonSystem", "NewtonStatus", "NewtonStats", "sumsq"]


class NewtonStatus(StrEnum):
    """What damped Newton can end with (the values are the raw statuses of result.json)."""
    CONVERGED = "Newton_Converged"
    MAX_ITER = "Newton_Max_Iter"
    LINE_SEARCH_FAILED = "Newton_Line_Search_Failed"
    SINGULAR = "Newton_Singular"
    INVALID_NUMBER = "Newton_Invalid_Number"
    OUT_OF_BOUNDS = "Newton_Out_Of_Bounds"


@dataclass(frozen=True)
class NewtonStats:
    """The outcome of NewtonSystem.solve: status, iterations, max |g| at the end (inf when not
    finite), wall time."""
    status: NewtonStatus
    iterations: int
    max_residual: float
    t_wall_s: float

    @property
    def success(self) -> bool:
        return self.status is NewtonStatus.CONVERGED
__all__ = ["NewtonSystem", "NewtonFunctions", "sumsq"]


def sumsq(r: np.ndarray) -> float:
    """||r||^2 without BLAS. numpy's r @ r calls OpenBLAS's threaded ddot above ~10^4 entries, and
    on busy cores its threads stall 1-30 ms per call (measured, 2 shared cores: a 16,406-entry
    dot product with median 3 us and maximum 33 ms; the planar cantilever at N = 400 took 312-348 ms
    per Newton solve against 61-63 ms with OPENBLAS_NUM_THREADS=1 -- benchmarks/results.md, item 6).
    numpy's own pairwise sum has no threads."""
    return float(np.square(r).sum())


class NewtonSystem:
    """Damped Newton for `tr` (must be square: `tr.is_square`)."""

    ARMIJO = 1e-4
    MIN_STEP = 1.0 / 2**14
    MAX_DAMPED = 6      # consecutive steps with t <= 1/4 before giving up (no quadratic phase)
    # solve(keep_factor=True): the trial is evaluated with SuperLU when its modelled residual is
    # below FINAL_MARGIN ftol. Measured on the bimetal sweep (2 iterations per step): the model
    # gives 1e-10 .. 1e-12 for a last residual of 1e-14 (early Newton beats its quadratic model),
    # so a margin of 1 misses the last step; a false alarm costs one SuperLU step for one csparse
    # step (~+0.5 ms at 666 unknowns), a miss one more factorisation in the caller (~1.5 ms)
    FINAL_MARGIN = 1e3
    LU_ETA = 1e-2       # a step is kept if |J dV + g| <= min(LU_ETA, |g|) |g| (inf norms), or below
    # ftol / 10: the inexact-Newton forcing term eta = min(1e-2, |g|) (Dembo, Eisenstat & Steihaug
    # 1982; Kelley 1995, Thm 6.1.4) keeps quadratic convergence, since the linear error is O(|g|^2)
    # like Newton's own remainder; the floor, because at |g| ~ ftol no factorisation's round-off
    # (eps |J| |dV|) meets a relative test (planar N = 200: 1.2e-15 at |g| = 4.5e-11), and a step
    # leaving a linear residual below ftol / 10 converges anyway. The previous
    # absolute test (1e-8 (1 + |g|)) rejected good LU steps when |g| ~ 1e-2 .. 1 (planar N = 200:
    # 1.5e-7 at |g| = 1.2e-2 sent the step to QR) and accepted useless ones once |g| < 1e-8.

    def __init__(self, tr: Transcription):
        if not tr.is_square:
            raise ValueError("Newton needs a square system (no objective-only unknowns, no inequalities)")
        self.tr = tr
        # the Functions, shared by the Newton systems of this structure (colloc.cache)
        self.parts = STRUCTURES.memory(structure_key("newton", tr.key), lambda: NewtonFunctions.build(tr), tr.nv)
        self._step_lu, self._g, self.jacobian_fn = self.parts.step_lu, self.parts.g, self.parts.jacobian
        self._sp = self.parts.layout
        self.factorisations = {"lu": 0, "splu": 0, "qr": 0}
        self.route = tr.bvp.lu  # the model's choice (BVP.lu); "splu" once a csparse step has failed (_eval)
        self._floor = 0.0       # ftol / 10 during solve (_kept)
        self.factor = None      # KeptFactor of the last solve(keep_factor=True) at its converged point

    @property
    def _step(self) -> ca.Function:
        """(V, P) -> (QR Newton direction, g): the fallback of the LU step, built once when needed."""
        return self.parts.step_qr

    @cached_property
    def _jnz(self) -> "_Buffered":
        """(V, P) -> (the nonzeros of J, g) into preallocated arrays (this system's own): SuperLU's input."""
        return _Buffered(self.parts.jnz)

    @cached_property
    def _gbuf(self) -> "_Buffered":
        """(V, P) -> g into a preallocated array (this system's own): 2x faster than a DM call."""
        return _Buffered(self.parts.g)

    def residual(self, V, p) -> np.ndarray:
        """g(V) at parameters p (a new array: the buffer's is overwritten by the next call)."""
        return self._gbuf(V, p)[0].copy()

    def _kept(self, dV, lin, res) -> bool:
        """The inexact-Newton test of a step: finite and |J dV + g| <= min(LU_ETA, |g|) |g|, or
        <= ftol / 10 (`_floor`, set by solve)."""
        gn = np.abs(res).max(initial=0.0)
        tol = max(min(self.LU_ETA, gn) * gn, self._floor)
        return bool(np.all(np.isfinite(dV)) and np.abs(lin).max(initial=0.0) <= tol)

    def jacobian(self, V, p, copy: bool = True) -> tuple:
        """(J as scipy CSC, g) at V, through the preallocated buffer (no DM conversion); with
        copy=False both share the buffer's arrays, valid until the next call (the Newton step's
        own use: one 3D Jacobian's nonzeros less in memory while SuperLU factorises)."""
        import scipy.sparse as sps  # here, not at import: `import birod_ocp` stays without scipy

        nz, g = self._jnz(V, p)
        shape, colind, row = self._sp
        if copy:
            nz, g = nz.copy(), g.copy()
        return sps.csc_matrix((nz, row, colind), shape=shape, copy=False), g

    def _eval(self, V, p, keep: bool = False):
        """(Newton direction, residual, SuperLU factor or None) at V: CasADi sparse LU, SuperLU if that
        step fails the inexact-Newton test, sparse QR if both do; the direction is NaN where all fail.
        The rule per problem: a model may start on SuperLU (BVP.lu: the spatial model does); once a
        csparse step has failed, this system goes straight to SuperLU (`route`)
        -- csparse's pivoting fails on every later step of such a Jacobian too (measured: 3 of 4
        steps on the Fig. 15 k = 5 birod, N = 400 .. 3,200), and each failed try costs an LU.
        keep=True: SuperLU first, and its factor (with J) is returned for the caller to keep."""
        res = None
        if self.route == "csparse" and not keep:
            try:
                dV, res, lin = (np.array(a).ravel() for a in self._step_lu(V, p))
                if self._kept(dV, lin, res):
                    self.factorisations["lu"] += 1
                    return dV, res, None
            except RuntimeError:
                pass
            self.route = "splu"
        from scipy.sparse.linalg import splu

        try:
            A, res = self.jacobian(V, p, copy=keep)
            if np.all(np.isfinite(A.data)) and np.all(np.isfinite(res)):
                lu = splu(A, permc_spec="NATURAL")  # block-banded as laid out:
                # COLAMD was within 2 % of the natural order's fill (benchmarks/notes.md)
                dV = -lu.solve(res)
                if self._kept(dV, A @ dV + res, res):
                    self.factorisations["splu"] += 1
                    # res is the buffer's unless copied: the next call overwrites it
                    return dV, (res if keep else res.copy()), ((A, lu) if keep else None)
        except (RuntimeError, ValueError):  # splu: "Factor is exactly singular"
            pass
        try:
            self.factorisations["qr"] += 1
            dV, res = (np.array(a).ravel() for a in self._step(V, p))
        except RuntimeError:  # CasADi's factorisation refuses a (numerically) singular Jacobian
            res, dV = np.array(self._g(V, p)).ravel(), np.full(V.shape, np.nan)
        return dV, res, None

    @contextmanager
    def route_kept(self):
        """Solves inside leave this system's LU route as it was: a search of many trial starts
        (strategy/deflation.py) must not move a later cold solve onto another factorisation."""
        route = self.route
        try:
            yield self
        finally:
            self.route = route

    def factor_at(self, V, p):
        """(J as scipy CSC, its SuperLU factor) kept by the last solve(keep_factor=True) if V (nv,) and
        p are exactly its converged point, else None."""
        f = self.factor
        if f is None or not (np.array_equal(f.V, V) and np.array_equal(f.p, np.ravel(p))):
            return None
        return f.A, f.lu

    def _decreases(self, r, t: float, phi0: float) -> bool:
        """Armijo's sufficient decrease of ||g||^2 for a step of length t (the Newton direction's
        slope is -2 phi0)."""
        return bool(np.all(np.isfinite(r)) and sumsq(r) <= (1.0 - 2 * self.ARMIJO * t) * phi0)

    def solve(self, V0, p, ftol: float, max_iter: int = 50, floor_tol: float | None = None,
              keep_factor: bool = False):
        """Damped Newton from V0 (scaled). Returns (V, NewtonStats): its status (a NewtonStatus;
        messages in birod_ocp.result), iterations, max_residual (of g), t_wall_s.

        keep_factor: keep the LU of the Jacobian at the converged V (`factor`, `factor_at`): the one
        the convergence test's last evaluation computes there anyway, which a continuation's
        determinant test then reuses instead of factorising again. That evaluation is made with
        SuperLU (whose factor is accessible; csparse's lives inside CasADi) -- every evaluation
        when the system is on SuperLU already (`route`), else the one likely to be the last: the
        quadratic model C |g|^2 of the trial's residual (C = |g| / |g_prev|^2 from the last
        step, 1 on the first) is below FINAL_MARGIN ftol; otherwise no factor is kept (the caller
        factorises).

        Converged: max |g| <= ftol, or max |g| <= floor_tol (default 10 ftol) when a full step no
        longer reduces ||g|| -- the rounding floor of an ill-conditioned system (measured: a
        k-oscillating 3D branch whose residual stalls at 5e-10 after quadratic convergence)."""
        floor_tol = 10 * ftol if floor_tol is None else floor_tol
        self._floor = 0.1 * ftol
        t0 = time.perf_counter()
        p = np.atleast_1d(np.asarray(p, float))
        V = np.asarray(V0, float)
        status, it, damped = NewtonStatus.MAX_ITER, 0, 0
        self.factor = None
        dV, res, fac = self._eval(V, p, keep_factor and self.route == "splu")
        fac_at, prev = V, None  # the point `fac` factorises; max |g| of the previous iterate
        for it in range(max_iter + 1):
            if not np.all(np.isfinite(res)):
                status = NewtonStatus.INVALID_NUMBER
                break
            if np.abs(res).max(initial=0.0) <= ftol:
                status = NewtonStatus.CONVERGED
                break
            if it == max_iter:
                break
            if not np.all(np.isfinite(dV)):
                status = NewtonStatus.SINGULAR
                break
            phi0 = sumsq(res)
            gn = np.abs(res).max()
            pred = gn * gn * (gn / (prev * prev) if prev else 1.0)  # C |g|^2, C from the last step (else 1)
            # the trial likely converges (on SuperLU anyway: every factor is at hand, keep each)
            last = keep_factor and (self.route == "splu" or pred <= self.FINAL_MARGIN * ftol)
            prev = gn
            trial = V + dV                       # full step: its own step is computed with its residual
            dV_t, rt, fac_t = self._eval(trial, p, last)
            t = 1.0
            if not self._decreases(rt, t, phi0) and np.abs(res).max() <= floor_tol:
                status = NewtonStatus.CONVERGED      # at the rounding floor, already within floor_tol
                break
            while not self._decreases(rt, t, phi0):
                t *= 0.5
                if t < self.MIN_STEP:
                    break
                trial = V + t * dV
                rt, dV_t, fac_t = self.residual(trial, p), None, None
            if t < self.MIN_STEP:
                status = NewtonStatus.LINE_SEARCH_FAILED
                break
            damped = damped + 1 if t <= 0.25 else 0
            if damped >= self.MAX_DAMPED:      # crawling: leave it to IPOPT (solve.method auto)
                status = NewtonStatus.LINE_SEARCH_FAILED
                break
            V, res = trial, rt
            if dV_t is None:
                dV, _, fac_t = self._eval(V, p)
            else:
                dV = dV_t
            fac, fac_at = fac_t, V
        if status is NewtonStatus.MAX_ITER and np.all(np.isfinite(res)) and np.abs(res).max() <= floor_tol:
            status = NewtonStatus.CONVERGED          # the cap reached within the tolerance
        if status is NewtonStatus.CONVERGED and (np.any(V < self.tr.lbx - 1e-12) or np.any(V > self.tr.ubx + 1e-12)):
            status = NewtonStatus.OUT_OF_BOUNDS
        finite = np.all(np.isfinite(res))
        if keep_factor and status is NewtonStatus.CONVERGED and fac is not None and fac_at is V:
            self.factor = KeptFactor(V, p.copy(), *fac)
        return V, NewtonStats(status, it, float(np.abs(res).max(initial=0.0)) if finite else float("inf"),
                              time.perf_counter() - t0)


class NewtonFunctions:
    """The Functions of the Newton system of a transcription, built once per structure and shared
    (colloc.cache): the LU step, the residual, the Jacobian, its CSC layout (shape, colind, row),
    and the fallbacks (the QR step, the Jacobian's nonzeros for SuperLU), built on first use --
    QR's symbolic set-up was most of the build's cost (28 ms of 92 at N = 400 planar) and
    csparse's step rarely fails."""

    def __init__(self, V, P, J, g, layout):
        self.symbols = (V, P, J, g)
        self.layout = layout
        dV_lu = -ca.solve(J, g, "csparse")
        self.step_lu = ca.Function("newton_step_lu", [V, P], [dV_lu, g, ca.mtimes(J, dV_lu) + g])
        self.g = ca.Function("newton_g", [V, P], [g])
        self.jacobian = ca.Function("newton_jacobian", [V, P], [J])

    @cached_property
    def step_qr(self) -> ca.Function:
        V, P, J, g = self.symbols
        return ca.Function("newton_step", [V, P], [-ca.solve(J, g, "qr"), g])

    @cached_property
    def jnz(self) -> ca.Function:
        V, P, J, g = self.symbols
        return ca.Function("newton_jnz", [V, P], [ca.sparsity_cast(J, ca.Sparsity.dense(J.nnz(), 1)), g])

    @classmethod
    def build(cls, tr: Transcription) -> "NewtonFunctions":
        """The Jacobian dg/dV of tr's square system assembled from the one-interval Jacobian (SX,
        mapped over the mesh), the +-1 entries of the continuity and constant-tying rows and the
        boundary rows' Jacobian, in a sparsity fixed here."""
        b, d, N, blk = tr.bvp, tr.scheme.degree, tr.N, tr.blk
        nx, nz, nw, nr = b.nx, b.nz, b.nw, b.nr
        ni, R, ow = nx * d + nz * d, nx * d + nz * d + nx, nx * (d + 1) + nz * d  # ow: offset of W_i
        # one interval: rows (col, alg, -xend) w.r.t. its own unknowns u_i = (vec X_i, vec Z_i, W_i)
        fns = tr.parts.interval
        loc = fns["interval_jacobian"].map(N)
        lr, lc = (np.asarray(v) for v in fns["interval_jacobian"].sparsity_out(0).get_triplet())
        i = np.repeat(np.arange(N), lr.size)
        rows, cols = [np.tile(lr, N) + i * R], [np.tile(lc, N) + i * blk]
        # continuity: +I on the next interval's first node (or X_N)
        k, i = np.tile(np.arange(nx), N), np.repeat(np.arange(N), nx)
        rows.append(i * R + ni + k)
        cols.append((i + 1) * blk + k)
        ones = [np.ones(N * nx)]
        # constants tied between intervals: W_i - W_(i-1)
        if N > 1 and nw:
            k, i = np.tile(np.arange(nw), N - 1), np.repeat(np.arange(1, N), nw)
            rows += [N * R + (i - 1) * nw + k] * 2
            cols += [i * blk + ow + k, (i - 1) * blk + ow + k]
            ones += [np.ones(k.size), -np.ones(k.size)]
        # boundary rows w.r.t. (X_00, X_N, W_0), with their structural sparsity (a dense block would
        # couple the first and last columns and fill the factorisation)
        r0 = N * R + (N - 1) * nw
        Jr = fns["boundary_jacobian"]
        br, bcn = (np.asarray(v) for v in Jr.sparsity_out(0).get_triplet())
        bc_cols = np.concatenate([np.arange(nx), N * blk + np.arange(nx), ow + np.arange(nw)])
        rows.append(r0 + br)
        cols.append(bc_cols[bcn])
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        nv = tr.nv
        # column-major order of the entries: one stable sort of col nv + row (runs of sorted entries:
        # timsort's best case), the same order as np.lexsort((rows, cols)) for distinct entries
        order = np.argsort(cols * nv + rows, kind="stable")
        if np.any((np.diff(cols[order]) == 0) & (np.diff(rows[order]) == 0)) or r0 + nr != tr.ng_eq:
            raise AssertionError("inconsistent Newton Jacobian layout")
        colind = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=nv))])
        row = rows[order]
        sp = ca.Sparsity(nv, nv, colind.tolist(), row.tolist())
        # the step as one MX Function of (V, P), built from the transcription's own symbols
        V, P = tr.nlp["x"], tr.nlp["p"]
        Xc, Zc, XN, _ = tr.unpack_fn(V)
        Wc = tr.w_blocks
        s0m, hm = ca.DM(tr.mesh[:-1]).T, ca.DM(np.diff(tr.mesh)).T
        Jl = loc(Xc, Zc, Wc, tr.P_intervals, s0m, hm)  # per-interval parameters (local ones: bvp.p_at)
        xa, xb, W0 = Xc[:, 0], XN, Wc[:, 0]
        vals = ca.vertcat(Jl.nz[:], ca.DM(np.concatenate(ones)), Jr(xa, xb, W0, P).nz[:])
        J = ca.sparsity_cast(vals[order.tolist()], sp)
        g = tr.nlp["g"][: tr.ng_eq]
        return cls(V, P, J, g, ((nv, nv), colind, row))


@dataclass(frozen=True)
class KeptFactor:
    """The SuperLU factor `lu` of the Jacobian A (scipy CSC) at the point (V, p) it was computed at."""

    V: np.ndarray
    p: np.ndarray
    A: object
    lu: object


class _Buffered:
    """A CasADi Function (dense outputs) evaluated into preallocated numpy arrays (Function.buffer):
    no DM -> numpy conversion, which costs ~10x the evaluation for a 3D Jacobian's nonzeros
    (N = 1,600: 16 ms evaluation against 120-230 ms through np.array(DM), measured). The buffer
    (with the Function's work memory: the MX graph's intermediate nonzero vectors, ~0.08 GB for
    a 3D Jacobian at 3,200 intervals) lives for one call only, so it is not held while SuperLU
    factorises (3D at 3,200 intervals: peak 0.65 -> 0.58 GB with the uncopied Jacobian, measured;
    no time cost within noise: 1.14-1.15 s against 1.16-1.18 s at N = 1,600)."""

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self.args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]

    def __call__(self, *args) -> list:
        for a, v in zip(self.args, args):
            a[:] = np.ravel(v)
        buf, call = self.fn.buffer()
        for i, a in enumerate(self.args):
            buf.set_arg(i, memoryview(a))
        for i, o in enumerate(self.outs):
            buf.set_res(i, memoryview(o))
        call()
        return self.outs
