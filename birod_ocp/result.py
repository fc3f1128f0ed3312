"""Result objects: status, message with a remedy, honest success, sizes, timings.

The status authority: `classify` alone decides status, message and success of a solve from the
solver's return status, the dimensionless residuals of the equations, the violation of the
inequality rows and (problems with an objective) the KKT stationarity residual;
`target_not_reached` is the one later verdict (mesh refinement). Each nonlinear solver has its
own status space (colloc/solvers.py lists them: colloc.newton.NewtonStatus,
colloc.ipopt_status.IpoptStatus), and this module's TERMINATION_MESSAGES is the one map from
those raw statuses to a result's status and message (`termination`; tests/test_solver_status.py
checks it covers every space and that no other module interprets a raw status). A `SolveResult`
is frozen: drivers derive a new one with extra fields (`result.replace(homotopy=...)`), never
mutate it. In a notebook a result shows an HTML summary and converts to tables
(`to_pandas`, `to_xarray`) through its `view`, which the Problem that finished it attaches
(post/notebook.ResultView: this floor imports nothing of the package).
"""
from __future__ import annotations

import dataclasses
import html
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["SolveResult", "classify", "termination", "target_not_reached", "warm_guess", "primal_guess", "jsonable",
           "TERMINATION_MESSAGES"]

# the raw statuses (IPOPT's, Newton's) of a converged solver: then classify checks the answer
CONVERGED = {"Solve_Succeeded", "Solved_To_Acceptable_Level", "Feasible_Point_Found", "Newton_Converged"}


def _solver_error(raw: str) -> tuple[str, str]:
    return "solver_error", f"IPOPT ended with {raw}. Try another initial guess or mesh."


# raw solver status -> (status, message with remedy): IPOPT's return_status, then Newton's
TERMINATION_MESSAGES = {
    "Solve_Succeeded": ("converged", "IPOPT converged."),
    "Solved_To_Acceptable_Level": ("converged_acceptable", "IPOPT stopped at its acceptable level."),
    "Feasible_Point_Found": ("converged_feasible", "IPOPT found a feasible point."),
    "Maximum_Iterations_Exceeded": ("max_iter", "IPOPT reached solve.max_iter without converging. "
                                    "Try a larger solve.max_iter, a better initial guess, or reach this "
                                    "state by continuation (a sweep from an easier scene)."),
    "Maximum_CpuTime_Exceeded": ("max_time", "IPOPT ran out of time. Try a coarser mesh or a warm start."),
    "Infeasible_Problem_Detected": ("infeasible", "IPOPT found the equations locally infeasible: the boundary "
                                    "conditions may contradict the birod (e.g. an inextensible birod held "
                                    "with its ends farther apart than its length). Check the boundary block."),
    "Restoration_Failed": ("restoration_failed", "IPOPT's restoration phase failed: the equations could not "
                           "be satisfied from this start. Check boundary conditions for compatibility, try a "
                           "better initial guess, or approach the state by continuation."),
    "Search_Direction_Becomes_Too_Small": ("stalled", "IPOPT's step became too small. Try tightening or "
                                           "loosening solve.tolerance, or a different initial guess."),
    "Invalid_Number_Detected": ("invalid_number", "NaN or inf appeared while evaluating the equations "
                                "(e.g. a stretch reaching 0 in a 1/alpha law, an exponential overflowing). "
                                "Try a closer initial guess or continuation."),
    "Error_In_Step_Computation": ("linear_solver", "IPOPT's linear solver failed. Try a finer or coarser mesh."),
    "Not_Enough_Degrees_Of_Freedom": ("overdetermined", "More equations than unknowns: check the boundary "
                                      "conditions (one per state)."),
    "Diverging_Iterates": ("diverging", "Iterates diverged: the problem may be unbounded or badly scaled."),
    "User_Requested_Stop": ("stopped", "The solve was stopped by the user."),
    "Maximum_WallTime_Exceeded": ("max_time", "IPOPT ran out of time. Try a coarser mesh or a warm start."),
    # IPOPT's own errors (options, memory, exceptions) and CasADi's `Unknown`: no remedy of ours
    **{raw: _solver_error(raw) for raw in ("Invalid_Problem_Definition", "Invalid_Option", "Unrecoverable_Exception",
                                           "NonIpopt_Exception_Thrown", "Insufficient_Memory", "Internal_Error",
                                           "Unknown")},
    # damped Newton on square equilibrium systems (colloc.newton; solve.method auto | newton)
    "Newton_Converged": ("converged", "Newton converged."),
    "Newton_Max_Iter": ("max_iter", "Newton reached solve.max_iter without converging. Try solve.method: auto "
                        "(IPOPT fallback), a better initial guess, or continuation (a sweep from an easier scene)."),
    "Newton_Line_Search_Failed": ("stalled", "Newton's line search could not reduce the residual (a poor start "
                                  "or no solution nearby). Try solve.method: auto or ipopt, or continuation."),
    "Newton_Singular": ("singular", "The Jacobian of the equations is singular here (a bifurcation point, or "
                        "an under-determined boundary block). Try solve.method: ipopt or another start."),
    "Newton_Invalid_Number": ("invalid_number", "NaN or inf appeared while evaluating the equations. Try a "
                              "closer initial guess, solve.method: auto, or continuation."),
    "Newton_Out_Of_Bounds": ("out_of_bounds", "Newton converged to a point outside the unknowns' bounds (e.g. a "
                             "negative stretch). Try solve.method: ipopt, which keeps to the bounds."),
}


def termination(solver_status: str) -> tuple[str, str, bool]:
    """(status, message, converged) of a solver's raw status (IPOPT's or Newton's; anything else,
    e.g. 'not_run': solver_error). The solvers' raw statuses are interpreted here and nowhere else."""
    status, message = TERMINATION_MESSAGES.get(solver_status) or _solver_error(solver_status)
    return status, message, solver_status in CONVERGED


def classify(solver_status: str, max_residual: float, tolerance: float, inequality: float | None = None,
             kkt: float | None = None):
    """(status, message, success) of a solve whose solver ended with `solver_status` (a
    NewtonStatus or IpoptStatus value): success needs the solver's convergence AND every check below
    `tolerance`: the max dimensionless residual of the equations; `inequality`, the largest
    violation of the inequality rows lb <= c <= ub (None: the NLP has none); `kkt`, the relative
    stationarity residual of the Lagrangian with the solver's multipliers (None: no objective;
    see colloc.solve.Solver.kkt_residual). A non-finite check fails."""
    status, message, converged = termination(solver_status)
    if not converged:
        return status, message, False
    ok = lambda v: v is None or (np.isfinite(v) and v <= tolerance)
    if not ok(max_residual):
        return ("residual_too_large", f"{message} But the max dimensionless residual {max_residual:.2e} exceeds "
                f"the tolerance {tolerance:.1e}: not trusted. Try a finer mesh, a larger solve.max_iter or "
                "a looser solve.tolerance.", False)
    if not ok(inequality):
        return ("inequality_violated", f"{message} But an inequality row is violated by {inequality:.2e} > "
                f"tolerance {tolerance:.1e}: not feasible. Try another start or a larger solve.max_iter; check "
                "that the bounds can be met together.", False)
    if not ok(kkt):
        return ("not_stationary", f"{message} But the Lagrangian's gradient with the solver's multipliers is "
                f"{kkt:.2e} (relative) > tolerance {tolerance:.1e}: not a KKT point of the objective, so not "
                "an optimum. Try a larger solve.max_iter, a tighter IPOPT tol, or another start.", False)
    checks = "".join(f", {n} {v:.2e}" for n, v in (("inequality violation", inequality), ("KKT residual", kkt))
                     if v is not None)
    return "success", f"{message} Max residual {max_residual:.2e}{checks} <= tolerance {tolerance:.1e}.", True


# the physical-consistency stage of the authority (models/balance.py: finite numbers, stresses balancing
# the loads): a converged solve whose answer fails it is not a success
PHYSICAL_STATUSES = ("non_finite", "unbalanced", "ill_conditioned")


def physically_inconsistent(res: "SolveResult", status: str, why: str) -> "SolveResult":
    """The verdict on a converged result whose numbers fail the physical-consistency check (a new
    result): `status` one of PHYSICAL_STATUSES, `why` the check's explanation and remedy."""
    if status not in PHYSICAL_STATUSES:
        raise ValueError(f"unknown physical-consistency status {status!r}")
    return res.replace(status=status, success=False, message=f"{res.message} {why}")


def warm_guess(raw: dict, x=None) -> "SolveResult":
    """A SolveResult carrying only a primal-dual point (raw x, lam_x, lam_g), usable as `guess`;
    `x` replaces the primal part (a predictor)."""
    g = SolveResult.failed("guess", "a warm start point", {}, 0.0)
    return g.replace(raw={"x": np.asarray(raw["x"] if x is None else x, float), "lam_x": raw["lam_x"],
                          "lam_g": raw["lam_g"]})


def primal_guess(x, nv: int, ng: int) -> "SolveResult":
    """warm_guess of a primal point x alone (nv unknowns, ng constraint rows): zero multipliers,
    e.g. a point converted from another build or found by another system (deflation)."""
    return warm_guess({"x": x, "lam_x": np.zeros(nv), "lam_g": np.zeros(ng)})


def target_not_reached(res: "SolveResult", intervals: int, achieved: float, target: float) -> "SolveResult":
    """The verdict of a mesh refinement that stopped above its target error (a new result)."""
    return res.replace(success=False, status="target_not_reached", message=(
        f"Mesh refinement stopped at {intervals} intervals with estimated error {achieved:.2e} > "
        f"solve.target_error {target:.1e}. Raise the interval limit, raise solve.degree, or loosen the target."))


@dataclass(frozen=True)
class SolveResult:
    status: str
    message: str
    success: bool
    solver_status: str             # the raw status of `method`'s solver (NewtonStatus or IpoptStatus value)
    iterations: int
    timing: dict
    nlp: dict
    max_residual: float
    residuals: dict
    error_estimate: float
    trajectory: object = None
    p: np.ndarray | None = None
    warm_started: bool = False
    raw: dict | None = field(default=None, repr=False)
    model: str = ""
    effects: tuple = ()            # the model's Effects.labels()
    parameters: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    error_estimate_method: str = "defect"
    refinement: dict | None = None
    method: str = "ipopt"          # the method that produced this result: newton | ipopt
    fallback: dict | None = None   # Newton's status when IPOPT had to take over (solve.method auto)
    homotopy: dict | None = None  # set when a failed cold solve was retried by continuation
    energy: dict | None = None    # the model's energy components (colloc quadrature): rods, glue, loads
    stability: dict | None = None  # birod_ocp.stability: index, lowest eigenvalues, marginal, method
    inequality_violation: float | None = None  # largest violation of lb <= c <= ub (None: no rows)
    kkt_residual: float | None = None          # relative Lagrangian stationarity (None: no objective)
    # the probes' outputs at their points ({probe: {output: array}}, colloc.evaluation), read by the
    # summary and the balance check (not part of result.json)
    samples: dict | None = field(default=None, repr=False)
    # what samples the solution and draws the HTML summary (post/notebook.ResultView of the build that
    # finished it, Problem.finish); None for a result no Problem finished (not part of result.json)
    view: Any = field(default=None, repr=False, compare=False)

    @property
    def ipopt_status(self) -> str:
        """solver_status under its former name (result.json's key): the raw status of `method`'s
        solver, Newton's too -- read `method` to know whose."""
        return self.solver_status

    def replace(self, **changes: Any) -> "SolveResult":
        """A new result with `changes` (dataclasses.replace): results are never mutated."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """The JSON-serialisable record written to result.json (keys documented in docs/guide/result-files.md)."""
        return {
            "status": self.status, "success": bool(self.success), "message": self.message,
            "model": self.model, "effects": list(self.effects), "nlp": dict(self.nlp),
            "timing": {k: float(v) for k, v in self.timing.items()}, "iterations": int(self.iterations),
            "ipopt_status": self.solver_status, "method": self.method, "fallback": jsonable(self.fallback),
            "max_residual": _num(self.max_residual),
            "residuals": {k: _num(v) for k, v in self.residuals.items()},
            "error_estimate": _num(self.error_estimate), "error_estimate_method": self.error_estimate_method,
            "parameters": dict(self.parameters), "refinement": jsonable(self.refinement),
            "warm_started": bool(self.warm_started), "summary": jsonable(self.summary),
            "homotopy": jsonable(self.homotopy),
            "inequality_violation": _opt(self.inequality_violation), "kkt_residual": _opt(self.kkt_residual),
            **({"stability": jsonable(self.stability)} if self.stability is not None else {}),
        }

    def to_pandas(self, samples: int | None = None) -> Any:
        """The solution along the rod as a pandas DataFrame: one row per sample (`samples` points,
        default the scene's outputs.samples), one column per array of solution.csv (sigma, s0,
        ..., the sub-rods' x_minus, n3_plus, ...); df.attrs["units"] = {column: unit} in the
        scene's units; df.attrs also holds scene, model, status, success, parameters. Needs
        pandas (pip install "birod_ocp[notebook]")."""
        return self._view().frame(self, samples)

    def to_xarray(self, samples: int | None = None) -> Any:
        """The solution as an xarray Dataset on the coordinate s0 (reference arc length S0-, with
        sigma and, where sampled, S as further coordinates): every array a variable with attrs
        units, long_name and rod ('minus', 'plus', 'birod'). Needs xarray (pip install
        "birod_ocp[notebook]")."""
        return self._view().dataset(self, samples)

    def _view(self) -> Any:
        if self.view is None:
            raise ValueError("this result was not finished by a Problem (e.g. a warm-start point): it has no "
                             "solution to sample; use the result of Problem.solve")
        return self.view

    def _repr_html_(self) -> str:
        """A short HTML summary for notebooks (post/notebook.result_html)."""
        if self.view is not None:
            return self.view.html(self)
        return f"<pre>SolveResult {html.escape(self.status)}: {html.escape(self.message)}</pre>"

    @classmethod
    def failed(cls, status: str, message: str, nlp: dict, build_s: float) -> SolveResult:
        """A result of a solve that did not run (e.g. an invalid guess): no trajectory, infinite residual."""
        return cls(status=status, message=message, success=False, solver_status="not_run", iterations=0,
                   timing={"build_s": build_s, "solve_s": 0.0}, nlp=nlp, max_residual=float("inf"),
                   residuals={}, error_estimate=float("inf"))


def _opt(v):
    return None if v is None else _num(v)


def _num(v):
    v = float(v)
    return v if np.isfinite(v) else None


def jsonable(obj):
    """`obj` with numpy scalars and arrays as Python numbers and lists (for result.json and the
    other JSON files)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return _num(obj)
    if isinstance(obj, (np.integer, int)) and not isinstance(obj, bool):
        return int(obj)
    return obj
