"""Fitting growth to measured shapes, with uncertainty (issue 24): the design engine with data
terms (design/dataterm.py), then the covariance, identifiability and profile likelihood.

    from birod_ocp.design import fit
    res = fit(scene, "points.csv")        # FitResult
    res.values, res.se, res.intervals, res.correlation, res.warnings, res.fitted_yaml()

The estimate minimises chi^2 = sum_k |r_k / w_k|^2 over the design variables theta and the data
terms' extra unknowns a (unknown positions, rigid motion) on the equilibrium manifold g(V, theta) =
0. Two routes (cost.route in fit.json): `reduced` where no bound, row or rigid motion can be active
(design/reduced_fit.py: Levenberg-Marquardt on theta, the equilibrium by the forward Newton, the
positions by orthogonal projection; no NLP), else, or when its checks fail, `nlp`: one IPOPT NLP
(design/nlp.py) with objective chi^2 / n. Its uncertainty comes from the
residuals' total derivative along the manifold,

    J_theta = dr/dtheta + dr/dV dV/dtheta,   dV/dtheta = -G_V^-1 G_theta   (the implicit function:
    one sparse LU of the equilibrium Jacobian G_V, the forward Newton matrix, and one solve per
    design variable),       J_a = dr/da,

and Cov = s^2 (J^T J)^-1 (design/uncertainty.py) over (theta, a); s^2 = 1 with sigma given, else
RSS / (n - p) (one unknown sigma, estimated from the residuals). 95 % intervals: theta +- z se
(z the normal quantile, or Student's t with n - p degrees of freedom when sigma is estimated).
The profile likelihood of one variable re-optimises the others at each value of a grid:
Delta(v) = chi^2(v) - chi^2_min (sigma given) or n log(RSS(v) / RSS_min) (sigma estimated); the
95 % interval is Delta <= chi^2_1(0.95) = 3.84, asymmetric where the problem is nonlinear.

A fit's objective is its data terms only (a penalty would bias the estimate and its covariance:
such terms, and `smoothness`, are refused); several data terms are weighed by their given sigma.
"""
from __future__ import annotations

import copy
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.sparse as sp
import yaml
from scipy import stats

from ..errors import SceneError
from ..result import jsonable
from .data import DataError
from .assigned import CURVE_CHI2, EDGE, MAX_PASSES, STEP_SE, curve_chi2, gauss_newton_se, reassign
from .dataterm import DENSE, arc_length, moved, nearest, read_term_data, rigid_count, unknown_positions, weights
from .heldfit import PROJECTED, HeldStage, held_applicable
from .nlp import DesignNLP
from .reduced_fit import ReducedFit, ReducedResiduals, reduced_refusal
from .run import design_problem, designed_document
from .spec import parse_design
from .uncertainty import join_names, manifold_tangent, uncertainty, warnings

__all__ = ["fit", "FitResult", "Residuals"]
log = logging.getLogger(__name__)
CHI2_95 = float(stats.chi2.ppf(0.95, 1))   # 3.84: the profile likelihood's 95 % threshold
POOR_FIT = 1e-3    # chi^2's upper tail probability below which the fit is reported as not explaining the data
PROFILE_OK = ("success", "kkt_not_met", "stalled")  # a profile point's re-optimisation that reached its minimum
                   # (stalled: IPOPT's step too small at the optimum's objective, to rounding; its status is kept)
# IPOPT stops a fit at 1e-8 (the forward solves' 0.1 solve.tolerance is below what a chi^2 of ~n with
# unknowns of very different scales reaches: 200 positions sat at a dual infeasibility ~1e-9 for 480
# iterations); success is still the design engine's relative KKT check (kkt_tolerance, design/nlp.py)
# The barrier starts at 1e-4, not IPOPT's 0.1: a fit's start is near its optimum (the positions projected,
# the design variables off their start), and at 0.1 the 200-point benchmark spent 12 of its 16 iterations
# only lowering the barrier (9 in all at 1e-4, the same optimum to 1e-6 in chi^2 / n)
FIT_IPOPT = {"tol": 1e-8, "mu_init": 1e-4}
# with sigma estimated the residuals are in units of the data's extent and chi^2 / n ~ (noise / extent)^2 ~ 1e-6:
# tol 1e-8 left the 40-point rigid fit 0.24 SE short of its optimum. A fit NLP with unknown positions scales its
# objective by 1 / (chi^2 / n) at its start (IPOPT's obj_scaling_factor, never below 1: with sigma given chi^2 / n
# ~ 1 already): then 1e-5 SE (design/assigned.py's gauss_newton_se), in 14 iterations instead of 16
# without design/heldfit.py's first stage (a rigid motion, or a centreline that is not the states), the first
# stage of a fit with unknown positions is an NLP with the positions held at the data's chord length: it only moves
# the design variables off their start so that the points project near their final positions: 3 IPOPT iterations took
# the 200-point benchmark's chi^2 from 2e4 to 1e3 (its converged value, 33 iterations on, is 264 at the
# chord's wrong positions, and the projection after either lands the same: stage 2 took 16-17 iterations)
HELD_ITER = 3
# a re-assigned NLP (design/assigned.py) starts at the last optimum, its points' polynomials changed by their
# extrapolation error only: its barrier starts at 1e-9, not WARM's 1e-4 (which first moved it off the optimum:
# the 200-point rigid benchmark's passes took 11 + 20 iterations at 1e-4, 5 + 4 at 1e-9 with the re-assigned
# points windowed; pinned (assigned.py), one pass of 7); its tol 1e-10: at 1e-8 the 200-point rigid fit with sigma
# estimated stopped 6.6e-4 SE short of its optimum (assigned.py's STEP_SE 1e-3 barely met), at 1e-10 2.5e-8 SE
# (its three passes 17 -> 29 iterations; sigma given, the benchmark's one pass 7 -> 9)
REASSIGN = {"mu_init": 1e-9, "tol": 1e-10}


@dataclass
class FitResult:
    """A fit: status/success/message as a design's; values {variable: estimate}; names: the
    reported unknowns (design variables, then the rigid motions); se, intervals (95 %), covariance
    and correlation over those; singular: relative singular values of the equilibrated reduced
    Jacobian; warnings: what the data cannot fix, by name; sigma: given, or the estimate."""
    status: str
    success: bool
    message: str
    values: dict
    names: list
    labels: list
    estimate: np.ndarray
    se: np.ndarray
    intervals: np.ndarray
    covariance: np.ndarray
    correlation: np.ndarray
    singular: np.ndarray
    warnings: list
    sigma: dict
    chi2: float
    dof: int
    n_residuals: int
    positions: dict = field(default_factory=dict)
    profile: dict | None = None
    cost: dict = field(default_factory=dict)
    run: object = field(default=None, repr=False)
    nlp: DesignNLP | ReducedFit | None = field(default=None, repr=False)   # the fit NLP, or the reduced route's
    residuals: Residuals | ReducedResiduals | None = field(default=None, repr=False)
    jacobian: np.ndarray | None = field(default=None, repr=False)
    document: dict = field(default_factory=dict, repr=False)
    full_se: np.ndarray | None = field(default=None, repr=False)        # every unknown's, positions included
    full_names: list = field(default_factory=list, repr=False)
    full_estimate: np.ndarray | None = field(default=None, repr=False)
    covariance_s: float = field(default=0.0, repr=False)   # the reduced Jacobian's time (cost)
    step_se: float = field(default=float("nan"), repr=False)  # the NLP route: the Gauss-Newton step left, in SE

    def fitted_document(self) -> dict:
        """The scene with the fitted values written in, the design block removed: re-solvable."""
        return designed_document(self.document, self.values)

    def fitted_yaml(self) -> str:
        return yaml.safe_dump(self.fitted_document(), sort_keys=False, default_flow_style=None)

    def to_dict(self) -> dict:
        fin = lambda a: [None if not np.isfinite(x) else float(x) for x in np.ravel(a)]
        p = len(self.names)
        return jsonable({
            "status": self.status, "success": self.success, "message": self.message,
            "values": self.values,
            "parameters": [{"name": n, "label": lab, "estimate": float(e), "standard_error": fin([s])[0],
                            "interval_95": fin(iv)} for n, lab, e, s, iv in
                           zip(self.names, self.labels, self.estimate, self.se, self.intervals)],
            "covariance": [fin(r) for r in self.covariance.reshape(p, p)],
            "correlation": [fin(r) for r in self.correlation.reshape(p, p)],
            "singular_values": fin(self.singular), "warnings": self.warnings, "sigma": self.sigma,
            "chi2": self.chi2, "dof": self.dof, "residuals": self.n_residuals,
            "reduced_chi2": self.chi2 / self.dof if self.dof > 0 else None,
            "positions": self.positions, "profile": self.profile, "cost": self.cost,
            "run": self.run.to_dict() if self.run is not None else None})


def _objective(scene, data) -> list:
    """The fit's objective terms: the scene's, with --data's file in its one data term (or a new
    data term); refused: terms that are not data (located at design.objective[i])."""
    block = scene.data.get("design") or {}
    terms = copy.deepcopy(list(block.get("objective") or []))
    for i, t in enumerate(terms):
        if isinstance(t, dict) and t.get("term") != "data":
            raise scene.error(f"design.objective[{i}].term", "data terms only in a fit (a penalty would bias the "
                              "estimate and its covariance)", repr(t.get("term")))
    if data is not None:
        path = str(Path(data).resolve())
        if len(terms) > 1:
            raise scene.error("design.objective", "at most one data term with --data (give the files in the "
                              "scene's data terms instead)", f"{len(terms)} terms")
        terms = [dict(terms[0], file=path)] if terms else [{"term": "data", "file": path}]
    if not terms:
        raise scene.error("design.objective", "a data term {term: data, file: points.csv} (or --data)", "none")
    return terms


def _labels(dn) -> list:
    """Each design unknown's name for a person: 'segment 3 of growth.plus.stretch'."""
    out = []
    for name, v, _, _ in dn.slots:
        if v.segments:
            k = v.names.index(name)
            out.append(f"segment {k + 1} of {v.key}" if v.profile == "constant" else
                       f"node {k} (s0 = {k}/{v.segments} L0) of {v.key}")
        else:
            out.append(v.key)
    return out


class Residuals:
    """The weighted residuals of a fit NLP `dn` and their derivatives: x -> (r, dr/dx, d g_eq/dx),
    built once (a CasADi Function)."""

    def __init__(self, dn: DesignNLP):
        self.dn = dn
        X = dn.nlp["x"]
        self.fn = ca.Function("fit_jac", [X], [dn.residual, ca.jacobian(dn.residual, X),
                                               ca.jacobian(dn.nlp["g"][: dn.n_eq], X),
                                               ca.jacobian(dn.nlp["g"][dn.n_eq:], X)])

    def at(self, values, extra) -> np.ndarray:
        """The weighted residuals at design `values` on the equilibrium (a forward solve) with the
        data terms' extra unknowns `extra`: what reduced_jacobian differentiates (tests, finite
        differences)."""
        dn = self.dn
        fwd = dn.problem.solve(p=dn.p_of(values))
        if not fwd.success:
            raise RuntimeError(f"forward solve failed: {fwd.message}")
        x = np.concatenate([fwd.raw["x"], dn.to_scaled(values), np.zeros(dn.ne), np.asarray(extra, float)])
        return np.array(self.fn(x)[0]).ravel()

    def reduced_jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(r (n,), J (n, nq + na)): the weighted residuals at the NLP point x and their total
        derivative along the equilibrium manifold with respect to the design values (per unit of
        each value) and the data terms' extra unknowns (module doc)."""
        r, J, _ = self.reduced_with_rows(x)
        return r, J

    def reduced_with_rows(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """reduced_jacobian's (r, J) and the design rows' (g beyond the equilibrium) total
        derivative (n_design, nq + na) in the same unknowns: the active rows' of the optimum check."""
        dn = self.dn
        r, Jr, G, Jg = self.fn(x)
        Jr, G, Jg = (sp.csc_matrix(M.sparse()) for M in (Jr, G, Jg))
        nv, nq, ne = dn.tr.nv, dn.nq, dn.ne
        dVdq = manifold_tangent(G[:, :nv], G[:, nv:nv + nq])   # IPOPT's point: no Newton factor there
        vals = dn.from_scaled(x[nv:nv + nq])
        dq_dv = np.array([1.0 / v if kind == "log" else 1.0 / sc for v, (_, _, kind, sc) in zip(vals, dn.slots)])

        def reduce(M):
            Mq = M[:, :nv] @ dVdq + M[:, nv:nv + nq].toarray()
            return np.hstack([Mq * dq_dv, M[:, nv + nq + ne:].toarray()])
        return np.array(r).ravel(), reduce(Jr), reduce(Jg)


def _extra_count(objective, sets, prob) -> int:
    """The data terms' extra unknowns (design/dataterm.py): unknown positions, rigid motions."""
    n = 0
    for (_, t), d in zip(objective, sets):
        n += d.m if unknown_positions(t, d) else 0
        if t["rigid"] and t["quantity"] is None:
            n += rigid_count(len(prob.spec.centrelines[t["rod"]]))
    return n


def _position_indices(dn) -> tuple:
    """Indices, among the data terms' extra unknowns, of the unknown positions."""
    out, off = [], 0
    for d in dn.data:
        if d.unknown:
            out += range(off, off + d.data.m)
        off += d.extra.numel()
    return tuple(out)


def _ipopt(objective: float) -> dict:
    """FIT_IPOPT with the objective scaled by 1 / `objective` (chi^2 / n at the start), at least 1."""
    return {**FIT_IPOPT, "obj_scaling_factor": 1.0 / min(max(objective, 1e-12), 1.0)}


def _projected(dn, run) -> tuple[dict, np.ndarray, float]:
    """({term: positions}, extra unknowns, chi^2 / n there): every unknown-position term's points
    (moved by the run's rigid motion) projected on the run's fitted curve, the rigid motion kept;
    chi^2 / n of those terms at their projections (the other terms' at the run)."""
    x = run.raw["x"]
    a = x[dn.tr.nv + dn.nq + dn.ne:].copy()
    assign, off, rss, n_res = {}, 0, 0.0, 0
    for d in dn.data:
        n = d.extra.numel()
        if d.unknown:
            pts = moved(d.data.values, a[off + d.data.m: off + n]) if d.rigid else d.data.values
            dense = np.linspace(0.0, 1.0, DENSE)
            sig, d2 = nearest(pts, dn.curve(run.forward, d.comps)(dense).T, dense, monotone=True)
            assign[d.label.split(":")[0]] = sig
            a[off:off + d.data.m] = sig
            rss += float((d2 / weights(d.data)[0] ** 2).sum())
            n_res += d.residual.numel()
        off += n
    J = run.objective if not n_res else rss / n_res
    return assign, a, J


def fit(scene, data=None, *, profile: str | None = None, grid: int = 11, span: float = 3.0) -> FitResult:
    """Fit the scene's design variables to measured data (the module doc): `data` a CSV file
    (design/data.py) replacing the file of the scene's data term (or making one); `profile` a
    design variable (its parameter name or key) whose profile likelihood is computed on `grid`
    values within +- span standard errors. Bad input raises SceneError / DataError."""
    t0 = time.perf_counter()
    terms = _objective(scene, data)
    spec = parse_design(scene, {"objective": terms})
    for v in spec.variables:
        if v.smoothness:
            raise scene.error(f"design.variables.{v.key}.smoothness", "0 in a fit (a penalty would bias the "
                              "estimate and its covariance)", repr(v.smoothness))
    doc, prob, fail, cold_build = design_problem(scene, spec)
    names = tuple(prob.model.B.output_function().name_out())
    sets = [read_term_data(at, t, prob, prob.spec.centrelines, names, fail) for at, t in spec.objective]
    n_res = [d.residual_count() for d in sets]
    if len(sets) > 1:
        for d in sets:
            if d.sigma is None:
                d.fail(0, "sigma", "a column sigma (several data terms are weighed by their sigma)", "none")
    weighted = [dict(t, weight=n / sum(n_res)) for t, n in zip(terms, n_res)]
    spec = parse_design(scene, {"objective": weighted})
    t_build = time.perf_counter()
    unknown = any(unknown_positions(t, d) for (_, t), d in zip(spec.objective, sets))
    slots = [(n, v) for v in spec.variables for n in v.names]
    n_extra = _extra_count(spec.objective, sets, prob)   # positions, rigid motions
    p_total = len(slots) + n_extra + (1 if sets[0].sigma is None else 0)
    if sum(n_res) <= p_total:
        d = sets[0]
        raise DataError(d.source, d.lines[-1], 1, "", f"more residuals than unknowns: the fit has {p_total} "
                        f"(design variables, positions, rigid motion{', sigma' if d.sigma is None else ''}), so "
                        f"more than {p_total} residuals", f"{sum(n_res)} ({d.m} rows x {d.values.shape[1]})")
    if profile is not None:
        _variable_index(slots, scene, profile)  # a bad name fails before the fit (exit 2)
    passes, stages, build_s, held, start_s = 1, [], [], None, None
    applicable = held_applicable(prob, spec.objective, sets)
    refusal, reduced, lm = reduced_refusal(spec, profile, applicable), None, None   # the route (reduced_fit.py)
    if (unknown or refusal is None) and applicable:
        # the first stage: Gauss-Newton at held positions on the forward problem (design/heldfit.py), then the
        # reduced Levenberg-Marquardt (design/reduced_fit.py), or one NLP
        start = [x for v in spec.variables for x in v.starts[0]]
        tf = time.perf_counter()
        fwd = prob.solve(p={n: float(x) for (n, _), x in zip(slots, start)})
        start_s = time.perf_counter() - tf   # a cold forward solve of the fit's Problem (cost: forward_solve_s)
        if not fwd.success:  # a failed fit, not an exception: the run's status start_failed (DesignNLP.run)
            dn = DesignNLP(prob, spec, fail, cold_build, start_forward=fwd)
            res = _uncertainty(dn, dn.run(start, forward=fwd), sets, n_res, doc)
            res.cost = {"wall_s": time.perf_counter() - t0, "passes": 0, "forward_solve_s": start_s}
            return res
        tb = time.perf_counter()
        stage = HeldStage(prob, spec.objective, sets, [(n, v, None, None) for n, v in slots], fwd)
        vals = start
        if unknown:  # the reduced route projects the points itself: only the held steps (at the chord)
            vals, fwd, history, gn_s = stage.run(start, fwd, projected=PROJECTED if refusal else 0)
            held = {"stage": "positions held (Gauss-Newton)", "status": "done", "iterations": 0, "ipopt_s": 0.0,
                    "gauss_newton_steps": len(history) - 1, "chi2": history, "s": time.perf_counter() - tb}
            log.info("fit: %d Gauss-Newton step(s) at held positions, chi^2 %s", len(history) - 1,
                     " -> ".join(f"{c:.4g}" for c in history))
        if refusal is None:
            red = ReducedFit(stage, prob, spec.objective, sets, [(n, v, v.scale, max(abs(v.lower), abs(v.upper)))
                                                                 for n, v in slots])
            out = red.run(vals, fwd, sum(n_res) - len(slots) - n_extra, all(d.sigma is not None for d in sets))
            lm = {"stage": "reduced (Levenberg-Marquardt" + (", positions projected)" if unknown else ")"),
                  "status": "converged" if out.success else "fell back", "iterations": 0, "ipopt_s": 0.0,
                  "gauss_newton_steps": out.steps, "chi2": out.history, "step_se": out.step_se,
                  "gradient": out.gradient, "s": out.seconds}
            if out.success:
                reduced = out
            elif out.forward.success:  # the NLP from the last iterate (module doc of reduced_fit.py)
                refusal, vals, fwd = out.why, out.values, out.forward
            else:  # its last forward solve failed the physical check: the NLP from the point it started at
                refusal = out.why
        if reduced is None and unknown:
            assign, extra = stage.project(fwd)
            # IPOPT's objective scale (a scale only, not the start's exact chi^2): the last chi^2 known, the
            # reduced route's last step if it ran (the points projected), else the held stage's
            chi2 = (lm or held)["chi2"][-1]
            tb = time.perf_counter()
            dn = DesignNLP(prob, spec, fail, cold_build, assign=assign, ipopt=_ipopt(chi2 / sum(n_res)))
            build_s.append(time.perf_counter() - tb)
            passes += 1
            run = dn.run(list(vals), extra=extra, verify=False, forward=fwd)
            stages.append(("positions projected, then free", run))
        elif reduced is None:
            tb = time.perf_counter()
            dn = DesignNLP(prob, spec, fail, cold_build, ipopt=FIT_IPOPT)
            build_s.append(time.perf_counter() - tb)
            run = dn.run(list(vals), verify=False, forward=fwd)
            stages.append(("fit", run))
    else:
        # with unknown positions, the first NLP only starts the fit: HELD_ITER iterations, positions held
        dn = DesignNLP(prob, spec, fail, cold_build,
                       ipopt={**FIT_IPOPT, "max_iter": HELD_ITER} if unknown else FIT_IPOPT)
        build_s.append(time.perf_counter() - t_build)
        run = dn.run(dn.start_values(0), hold_extra=_position_indices(dn) if unknown else (), verify=False,
                     forward=dn.start_forward)
        stages.append(("positions held" if unknown else "fit", run))
        if unknown and run.raw is not None:  # the positions projected, their intervals assigned, then freed
            assign, extra, J_start = _projected(dn, run)
            tb = time.perf_counter()
            dn = DesignNLP(prob, spec, fail, cold_build, assign=assign, ipopt=_ipopt(J_start))
            build_s.append(time.perf_counter() - tb)
            passes += 1
            run = dn.run([run.values[n] for n, *_ in dn.slots], extra=extra, verify=False)
            stages.append(("positions projected, then free", run))
    if reduced is not None:  # the data terms built at the fitted positions, verified (fitted.yaml solved cold)
        red.build_terms(reduced, fail)
        dn = red
        run = red.result(reduced, dict(zip([n for n, _ in slots], map(float, start))),
                         [t["weight"] for _, t in spec.objective], cold_build)
    tried, settled = {}, None   # the points' intervals so far (design/assigned.py); the last pass's outcome
    while reduced is None and unknown and run.raw is not None:
        assign, moved = reassign(dn, run.raw["x"], tried)
        if not moved:
            settled = True
            break
        if passes >= MAX_PASSES:
            settled = moved
            break
        log.info("fit: %d point(s) outside their interval: re-assigned, the NLP re-solved warm", moved)
        tb = time.perf_counter()
        dn = DesignNLP(prob, spec, fail, cold_build, assign=assign, ipopt=_ipopt(run.objective), warm_ipopt=REASSIGN)
        build_s.append(time.perf_counter() - tb)
        run = dn.run([run.values[n] for n, *_ in dn.slots], warm=run.raw, verify=False)
        stages.append((f"intervals re-assigned ({moved} point{'s' if moved > 1 else ''})", run))
        passes += 1
    if reduced is None:
        run = dn.verify(run)  # the final optimum only: designed.yaml built and solved cold (design/nlp.py)
    chi2_nlp = chi2_curve = None
    if reduced is None and unknown and run.raw is not None:
        chi2_nlp, chi2_curve = curve_chi2(dn, run.raw["x"])
        if settled is not True and run.success:
            run.status, run.success = "assignment_unsettled", False
            run.message = (f"after {MAX_PASSES} passes {settled} unknown position(s) still end outside the "
                           "collocation interval whose polynomial they are evaluated on: the chi^2 is not the "
                           "model's. Try a finer mesh (solve.intervals) or given positions.")
        elif abs(chi2_curve - chi2_nlp) > CURVE_CHI2 * max(chi2_nlp, 1.0) and run.success:
            run.status, run.success = "curve_mismatch", False
            run.message = (f"the NLP's chi^2 {chi2_nlp:.8g} is not reproduced with every point on the fitted "
                           f"curve ({chi2_curve:.8g}). Try a finer mesh (solve.intervals).")
    solve_s = time.perf_counter() - t0
    res = _uncertainty(dn, run, sets, n_res, doc, reduced, unknown)
    stages = stages or ([] if reduced is not None else [("fit", run)])
    route = "nlp" if reduced is None else "reduced"
    res.cost = {"wall_s": solve_s, "route": route, "route_reason": refusal or "",
                "build_s": float(sum(build_s)), "passes": passes,
                "ipopt_iterations": sum(r.iterations for _, r in stages), "ipopt_s": sum(r.solve_s for _, r in stages),
                "stages": [st for st in (held, lm) if st] + [{"stage": k, "status": r.status,
                                                               "iterations": r.iterations, "ipopt_s": r.solve_s}
                                                              for k, r in stages]}
    if chi2_nlp is not None:
        res.cost.update(chi2_nlp=chi2_nlp, chi2_curve=chi2_curve, step_se=res.step_se)
    if res.residuals is not None:
        res.cost["covariance_s"] = res.covariance_s  # the reduced Jacobian's, its Function built
        if start_s is None:  # no cold forward solve of this Problem timed yet: one at the estimate
            tf = time.perf_counter()
            dn.problem.solve(p=dn.p_of([run.values[n] for n, *_ in dn.slots]))
            start_s = time.perf_counter() - tf
        res.cost["forward_solve_s"] = start_s
    if profile is not None and run.raw is not None:
        res.profile = _profile(dn, res, profile, grid, span, scene)
    return res


def _free_columns(dn, run) -> np.ndarray:
    """(nq + na,) bool: the reduced Jacobian's unknowns (design values, extra unknowns) off their
    bounds (within EDGE of the bound's span; an unbounded side is never reached)."""
    x, (lb, ub) = run.raw["x"], run.bounds
    nv, nq = dn.tr.nv, dn.nq
    idx = np.r_[nv:nv + nq, nv + nq + dn.ne:x.size]
    span = ub[idx] - lb[idx]
    tol = EDGE * np.where(np.isfinite(span), span, 1.0)
    return ~((x[idx] - lb[idx] <= tol) | (ub[idx] - x[idx] <= tol))


def _active_rows(dn, run, A) -> tuple[np.ndarray, np.ndarray, list]:
    """(rows (k, nq + na), equal (k,), indices): the design rows active at the run's optimum (slack
    <= sqrt(tolerance) max(1, |bound|), the KKT check's, design/nlp.py), their reduced Jacobian A's
    rows oriented so that the feasible side is >= 0 (gauss_newton_se)."""
    x = run.raw["x"]
    g = np.array(dn.fns(x)[1]).ravel()
    lb, ub = dn.lbg[dn.n_eq:], dn.ubg[dn.n_eq:]
    rtol = np.sqrt(dn.problem.tolerance)
    with np.errstate(invalid="ignore"):
        lo = np.isfinite(lb) & (g - lb <= rtol * np.maximum(1.0, np.abs(lb)))
        up = np.isfinite(ub) & (ub - g <= rtol * np.maximum(1.0, np.abs(ub)))
    idx = np.flatnonzero(lo | up)
    return np.where(up[idx, None] & ~lo[idx, None], -A[idx], A[idx]), lo[idx] & up[idx], idx.tolist()


def _uncertainty(dn, run, sets, n_res, doc, reduced=None, check_step=False) -> FitResult:
    """FitResult of a run: the covariance and what the data cannot fix (module doc); dn the fit's
    DesignNLP, or its ReducedFit with `reduced` its ReducedOutcome (the reduced route); check_step:
    a run that succeeded is not a success unless its Gauss-Newton step is <= STEP_SE (assigned.py)."""
    nq = dn.nq
    qnames = [n for n, *_ in dn.slots]
    labels = _labels(dn)
    extra_names, extra_labels = [], []
    for d in dn.data:
        at = d.label.split(":")[0]
        for n in d.extra_names:
            extra_names.append(f"{at}.{n}")
            if n.startswith("s["):
                i = int(n[2:-1])
                where = f"line {d.data.lines[i]} of {Path(d.data.source).name}"
                extra_labels.append(f"the position of point {i + 1} ({where})")
            else:
                extra_labels.append(f"the data's {n.replace('rigid.', 'rigid motion ')}")
    if run.raw is None:
        nan = np.full(nq, np.nan)
        return FitResult(run.status, False, run.message, {}, qnames, labels, nan, nan, np.full((nq, 2), np.nan),
                         np.full((nq, nq), np.nan), np.full((nq, nq), np.nan), np.zeros(0), [], {}, float("nan"), 0,
                         sum(n_res), run=run, nlp=dn, document=doc)
    x = run.raw["x"]
    if reduced is None:
        tc = time.perf_counter()
        resid = Residuals(dn)
        log.info("fit: residual derivatives built in %.2f s", time.perf_counter() - tc)
        tj = time.perf_counter()
        r, J, A = resid.reduced_with_rows(x)
        jac_s = time.perf_counter() - tj
    else:  # the reduced route's (design/reduced_fit.py): its last Jacobian, the positions' columns added
        tj = time.perf_counter()
        resid, (r, J) = dn.residuals, dn.covariance_jacobian(reduced)
        jac_s = time.perf_counter() - tj
    n, p = r.size, J.shape[1]
    rss = float(r @ r)
    given = all(d.sigma is not None for d in sets)
    dof = n - p  # sigma is no parameter of the mean: RSS / (n - p) is unbiased (module doc)
    s2 = 1.0 if given else rss / max(dof, 1)
    mags = [sc for _, _, _, sc in dn.slots]
    for d in dn.data:  # positions in sigma (O(1)), angles in radians, translations in the rod's length
        mags += [d.length if n.startswith("rigid.") and n[6:] in ("x", "y", "z") else 1.0 for n in d.extra_names]
    step_se, held, hold = float("nan"), np.zeros((0, p)), []
    if reduced is None:  # the optimum check (assigned.py) and the fit's covariance with its active rows held
        rows, equal, active = _active_rows(dn, run, A)
        step_se, kept = gauss_newton_se(r, J, s2, _free_columns(dn, run), rows, equal)
        held, hold = rows[kept], [active[i] for i in np.flatnonzero(kept)]
        if not kept.all():
            log.warning("fit: %d design row(s) within tolerance of their bound are not held by it (chi^2 falls "
                        "into their feasible side): the optimum check's step leaves them", int((~kept).sum()))
    u = uncertainty(J, s2, magnitudes=mags, held=held)
    all_labels = labels + extra_labels
    warn = warnings(u, all_labels)
    if hold:
        pinned = sorted(set(np.flatnonzero(np.abs(held).max(0) > 0)))
        warn.append(join_names([all_labels[i] for i in pinned]) + f" are held by {len(hold)} active constraint "
                    "row(s) at the optimum (the positions' order, or a bound on a jump): their error bars are the "
                    "fit's with the row(s) held as equalities, one-sided in truth")
    keep = [i for i, nm in enumerate(qnames + extra_names) if ".s[" not in nm]   # positions: listed apart
    est = np.concatenate([dn.from_scaled(x[dn.tr.nv:dn.tr.nv + nq]), x[dn.tr.nv + nq + dn.ne:]])
    z = stats.norm.ppf(0.975) if given else stats.t.ppf(0.975, max(dof, 1))
    se = u.se
    iv = np.stack([est - z * se, est + z * se], axis=1)
    cov = u.covariance[np.ix_(keep, keep)]
    corr = u.correlation[np.ix_(keep, keep)]
    sigma = {"given": True} if given else {"given": False, "estimate": float(np.sqrt(s2) * dn.data[0].scale),
                                             "dof": int(dof)}
    positions, off = {}, nq
    for d in dn.data:
        if d.unknown:
            # the data's arc length s = arc_length(sigma) (G0(L0- sigma) on the plus rod) and its SE by the
            # derivative ds/dsigma (central differences of a smooth map, h = 1e-6: error ~1e-12 of it; inside [0, 1])
            sig = est[off:off + d.data.m]
            s = arc_length(dn.problem, d.rod, sig)
            hi, lo = np.minimum(sig + 1e-6, 1.0), np.maximum(sig - 1e-6, 0.0)   # one-sided at the rod's ends
            ds = (arc_length(dn.problem, d.rod, hi) - arc_length(dn.problem, d.rod, lo)) / (hi - lo)
            positions[d.label.split(":")[0]] = {"s": s.tolist(), "standard_error": [
                None if not np.isfinite(v) else float(v * abs(g)) for v, g in zip(se[off:off + d.data.m], ds)]}
        off += d.extra.numel()
    status, success, message = run.status, run.success, run.message
    if check_step and success and step_se > STEP_SE:
        status, success = "optimum_not_reached", False
        message = (f"IPOPT stopped {step_se:.2g} standard errors (Gauss-Newton step) short of the optimum, more "
                   f"than {STEP_SE:g}. Try a tighter solve.ipopt tol.")
    if given and dof > 0 and stats.chi2.sf(rss, dof) < POOR_FIT:
        warn.append(f"the data are not explained within their sigma: chi^2 = {rss:.4g} on {dof} degrees of freedom "
                    f"(p = {stats.chi2.sf(rss, dof):.1e}); the model (or the sigma) is wrong, and the error bars "
                    "understate the error")
    if warn:
        message += " WARNING: " + "; ".join(warn) + "."
    names = [(qnames + extra_names)[i] for i in keep]
    return FitResult(status, success, message, dict(run.values), names, [all_labels[i] for i in keep],
                     est[keep], se[keep], iv[keep], cov, corr, u.singular, warn, sigma, float(rss if given else dof),
                     int(dof), int(n), positions, run=run, nlp=dn, residuals=resid, jacobian=J, document=doc,
                     full_se=se, full_names=qnames + extra_names, full_estimate=est, covariance_s=jac_s,
                     step_se=step_se)


def _variable_index(slots, scene, name: str) -> int:
    """The design unknown `name` names among `slots` ((name, variable, ...) per unknown, DesignNLP's):
    its parameter name, its key (a scalar), or key[k]."""
    qnames = [n for n, *_ in slots]
    if name in qnames:
        return qnames.index(name)
    for i, (n, v, *_) in enumerate(slots):
        if (not v.segments and v.key == name) or (v.segments and f"{v.key}[{v.names.index(n)}]" == name):
            return i
    choices = qnames + [f"{v.key}[{v.names.index(n)}]" for n, v, *_ in slots if v.segments]
    raise SceneError("<fit() arguments>", "profile", "a design variable: " + ", ".join(choices), repr(name))


def _profile(dn, res: FitResult, name: str, grid: int, span: float, scene) -> dict:
    """The profile likelihood of one design variable (module doc): the others re-optimised at
    each of `grid` values within +- span se (the bounds if se is infinite), outward from the
    estimate, each start the previous neighbour's optimum."""
    i = _variable_index(dn.slots, scene, name)
    run = res.run
    nq = dn.nq
    v_hat, se = float(res.estimate[i]), float(res.se[i])
    lo, hi = dn.slots[i][1].lower, dn.slots[i][1].upper
    if np.isfinite(se) and se > 0:
        vals = np.linspace(max(lo, v_hat - span * se), min(hi, v_hat + span * se), grid)
    else:
        vals = np.linspace(lo, hi, grid)
    vals = np.unique(np.append(vals, v_hat))
    given = res.sigma.get("given", True)
    n = res.n_residuals
    J_hat = run.objective
    delta = np.full(vals.size, np.nan)
    status = [None] * vals.size
    centre = int(np.argmin(np.abs(vals - v_hat)))
    qnames = [nm for nm, *_ in dn.slots]
    a_hat = run.raw["x"][dn.tr.nv + nq + dn.ne:]
    for side in (range(centre, vals.size), range(centre, -1, -1)):
        start, extra = [run.values[q] for q in qnames], a_hat
        for k in side:
            start = list(start)
            start[i] = float(vals[k])
            r = dn.run(start, fixed=(i,), extra=extra, verify=False)
            status[k] = r.status
            if r.raw is None or r.status not in PROFILE_OK:
                log.warning("profile of %s at %g: %s (the profile stops on this side)", name, vals[k], r.status)
                break
            J = r.objective
            delta[k] = n * (J - J_hat) if given else n * np.log(J / J_hat)
            start, extra = [r.values[q] for q in qnames], r.raw["x"][dn.tr.nv + nq + dn.ne:]
    delta = np.where(np.isfinite(delta), np.maximum(delta, 0.0), np.nan)
    return {"variable": qnames[i], "values": vals.tolist(), "delta_chi2": [None if not np.isfinite(d) else float(d)
                                                                          for d in delta],
            "status": status, "threshold": CHI2_95, "interval_95": _crossings(vals, delta, centre), "estimate": v_hat,
            "wald_95": [float(res.intervals[i][0]), float(res.intervals[i][1])]}


def _crossings(vals, delta, centre) -> list:
    """[low, high] where Delta crosses CHI2_95 on each side of the centre (linear interpolation;
    None: not within the grid)."""
    out = []
    for side in (range(centre, 0, -1), range(centre, len(vals) - 1)):
        hit = None
        for k in side:
            k2 = k - 1 if side.step < 0 else k + 1
            a, b = delta[k], delta[k2]
            if np.isfinite(a) and np.isfinite(b) and a <= CHI2_95 < b:
                hit = float(vals[k] + (CHI2_95 - a) / (b - a) * (vals[k2] - vals[k]))
                break
        out.append(hit)
    return out
