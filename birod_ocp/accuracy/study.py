"""`birod accuracy`: error against a much finer solve vs wall time, over schemes, degrees, meshes.

The reference is the scene solved with Gauss-Legendre of degree max(degrees)+1 on at least 2x the
largest mesh, a multiple of every study mesh (reference_intervals: the study's mesh points are the
reference's, where it is superconvergent; between them it is only O(h^(d+1))). Its own error is
estimated by its halved mesh (the same scheme on half the intervals): e_ref ~ |x_half - x_ref| /
(2^p - 1) at the coarse mesh points. The error of a study point is the
max over states and mesh points of |x - x_ref| / scale (mesh-point values, as in the orders the
schemes declare). Errors within 10x the reference's error or the solver tolerance are the floor;
a converged point O(1) away from the reference, or with other crossing counts of its
characteristic states (branch.py) or another stability index, is `other_branch`. Orders, their
asymptotic range and status: orders.py; the recommendation for a target error: recommend.py,
checked here by a solve. Build and solve times are measured separately in this one run.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from .. import stability
from ..colloc.scheme import make_scheme
from ..colloc.solve import Solver
from ..scene.sections import MAX_INTERVALS
from .branch import SAMPLES, characteristic, crossing_counts
from .estimate import trajectory_guess
from .orders import Series, assess, error_floor, other_branch_reason
from .recommend import recommend

__all__ = ["StudyPoint", "Reference", "accuracy_study", "measured_orders", "solve_reference", "study_point",
           "declared_order"]
log = logging.getLogger(__name__)


@dataclass
class StudyPoint:
    scheme: str
    degree: int
    intervals: int
    variables: int
    constraints: int
    build_s: float
    solve_s: float
    iterations: int
    error: float
    success: bool
    method: str = ""
    index: int | None = None  # stability index (None: not assessed)
    other_branch: str = ""  # why this converged solve is another solution ('' if on the reference's)


@dataclass(frozen=True)
class Reference:
    """The reference solve, its own error estimate, and its branch signature."""
    solver: Solver
    result: object
    error: float  # estimated by the halved mesh
    halved_intervals: int
    rows: np.ndarray  # characteristic states (branch.characteristic)
    mid: np.ndarray
    halfwidth: np.ndarray
    counts: np.ndarray
    index: int | None

    def to_dict(self, names) -> dict:
        return {"scheme": self.solver.scheme.name, "degree": self.solver.scheme.degree,
                "intervals": self.solver.tr.N, "error_estimate": self.error,
                "halved_intervals": self.halved_intervals, "index": self.index,
                "crossings": {names[r]: int(c) for r, c in zip(self.rows, self.counts)}}


def reference_intervals(intervals, cap: int = MAX_INTERVALS) -> int:
    """The fewest even intervals >= 2 max(intervals) that every study mesh divides (uniform meshes:
    their points are the reference's); 2 max(intervals) when that multiple exceeds cap."""
    lcm = int(np.lcm.reduce(np.asarray(list(intervals) + [2], np.int64)))
    n = lcm * -(-2 * max(intervals) // lcm)
    if n > cap:
        log.warning("no reference mesh within %d intervals contains every study mesh %s: the errors of "
                    "meshes that do not divide %d include the reference's interpolation error",
                    cap, list(intervals), 2 * max(intervals))
        return 2 * max(intervals)
    return n


def declared_order(scheme: str, degree: int) -> int:
    """The order at mesh points the scheme's tableau declares (2d Legendre, 2d - 1 Radau)."""
    return make_scheme(scheme, degree).order


def _settings(problem) -> dict:
    return {"tolerance": problem.tolerance, "method": problem.solver.method, "ipopt": problem.solver.user_ipopt,
            "threads": problem.solver.threads}


def _index(problem, solver, res):
    """The stability index of a converged solve when the scene assesses stability (solve.stability on)."""
    if problem.scene.data["solve"]["stability"] != "on":
        return None
    return stability.assess(solver, res, nonconservative=getattr(problem.model, "nonconservative", ())).get("index")


def solve_reference(problem, guess, degree: int, intervals: int, index: bool = True) -> Reference:
    """Legendre `degree` on `intervals` from `guess`, and its own error estimated by the halved mesh
    (intervals // 2, whose points are the reference's when intervals is even)."""
    bvp, p = problem.bvp, problem.parameters()
    solver = Solver(bvp, make_scheme("legendre", degree), np.linspace(0, 1, intervals + 1), **_settings(problem))
    ref = solver.solve(p, guess)
    if not ref.success:
        raise RuntimeError(f"reference solve failed: {ref.message}")
    half_mesh = np.linspace(0, 1, intervals // 2 + 1)
    half = solver.remeshed(half_mesh).solve(p, trajectory_guess(ref))
    err = float("inf")
    if half.success:
        diff = np.abs(half.trajectory.x(half_mesh) - ref.trajectory.x(half_mesh)) / bvp.x_scale[:, None]
        err = float(diff.max() / (2.0 ** solver.scheme.order - 1.0))
    X = ref.trajectory.x(np.linspace(0, 1, SAMPLES))
    rows, mid, hw = characteristic(X, bvp.x_scale)
    return Reference(solver, ref, err, intervals // 2, rows, mid, hw, crossing_counts(X[rows], mid, hw),
                     _index(problem, solver, ref) if index else None)


def study_point(problem, ref: Reference, scheme: str, degree: int, N: int, guess) -> StudyPoint:
    """Solve one (scheme, degree, N) from `guess`; error against the reference, branch check."""
    bvp, mesh = problem.bvp, np.linspace(0.0, 1.0, N + 1)
    t0 = time.perf_counter()
    solver = Solver(bvp, make_scheme(scheme, degree), mesh, **_settings(problem))
    build = time.perf_counter() - t0
    res = solver.solve(problem.parameters(), guess)
    err, index, other = float("inf"), None, ""
    if res.success:
        err = float((np.abs(res.trajectory.x(mesh) - ref.result.trajectory.x(mesh)) / bvp.x_scale[:, None]).max())
        counts = crossing_counts(res.trajectory.x(np.linspace(0, 1, SAMPLES))[ref.rows], ref.mid, ref.halfwidth)
        index = _index(problem, solver, res)
        names = [bvp.x_names[r] for r in ref.rows]
        other = other_branch_reason(err, counts, ref.counts, names, index, ref.index)
    return StudyPoint(scheme, degree, N, solver.size["variables"], solver.size["constraints"], build,
                      res.timing["solve_s"], res.iterations, err, res.success, res.method, index, other)


def check_recommendation(problem, ref: Reference, rec, guess) -> dict:
    """Solve at the recommendation; its error against a reference whose mesh contains it (the
    study's when N divides it, else the same degree on the next multiple of N)."""
    N_ref = ref.solver.tr.N
    if N_ref % rec.intervals:
        n = rec.intervals * -(-N_ref // rec.intervals)
        n += rec.intervals * (n % 2)  # even: the halved mesh's points are the reference's
        try:
            ref = solve_reference(problem, trajectory_guess(ref.result), ref.solver.scheme.degree, n, index=False)
        except RuntimeError as exc:
            return {"achieved_error": None, "met": False, "check_other_branch": "",
                    "check_failed": f"the check's reference on {n} intervals: {exc}"}
    chk = study_point(problem, ref, rec.scheme, rec.degree, rec.intervals, guess)
    return {"achieved_error": chk.error, "met": bool(chk.success and not chk.other_branch and chk.error <= rec.target),
            "check_cost_s": chk.build_s + chk.solve_s, "check_other_branch": chk.other_branch,
            "check_reference_intervals": ref.solver.tr.N, "check_reference_error": ref.error}


def series_of(points) -> list[Series]:
    """One Series per (scheme, degree), points sorted by N."""
    out = []
    for key in sorted({(p.scheme, p.degree) for p in points}):
        pts = sorted((p for p in points if (p.scheme, p.degree) == key), key=lambda p: p.intervals)
        out.append(Series(key[0], key[1], declared_order(*key), tuple(p.intervals for p in pts),
                          tuple(p.error for p in pts), tuple(p.build_s + p.solve_s for p in pts),
                          tuple("failed" if not p.success else p.other_branch for p in pts)))
    return out


def measured_orders(points, floor: float, floor_note: str = "") -> list:
    """[(Series, SeriesReport)] per (scheme, degree): orders.assess above the floor."""
    return [(s, assess(s, floor, floor_note)) for s in series_of(points)]


def accuracy_study(problem, intervals=(8, 16, 32, 64, 128), degrees=(2, 3, 4, 5),
                   schemes=("legendre", "radau"), progress=None, guess=None, target=None) -> tuple[list, dict]:
    """(points, meta): study points over schemes x degrees x intervals, all from `guess` (default
    the model's; e.g. a branch's trajectory) with the problem's solve settings (method, IPOPT
    options). meta: reference (with its own error), floor, orders per scheme-degree, and for a
    `target` error the recommendation, checked by a solve at it."""
    guess = problem.model.guess() if guess is None else guess
    ref = solve_reference(problem, guess, min(max(degrees) + 1, 9), reference_intervals(intervals))
    floor, note = error_floor(ref.error, problem.tolerance)
    log.info("reference error %.2g, floor %.2g (%s)", ref.error, floor, note)
    points = []
    for name in schemes:
        for d in degrees:
            for N in intervals:
                points.append(study_point(problem, ref, name, d, N, guess))
                if progress:
                    progress(points[-1])
    studied = measured_orders(points, floor, note)
    orders = {s.key: {**r.to_dict(), "regimes": dict(zip(map(str, s.N), r.regimes))} for s, r in studied}
    meta = {"reference": ref.to_dict(problem.bvp.x_names), "tolerance": problem.tolerance,
            "floor": {"value": floor, "set_by": note}, "orders": orders}
    if target is not None:
        rec = recommend(studied, target, floor)
        meta["recommendation"] = rec.to_dict()
        if rec.status == "ok":
            meta["recommendation"].update(check_recommendation(problem, ref, rec, guess))
    return points, meta
