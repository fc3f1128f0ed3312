"""Step control and the continuation state between accepted steps (all of it serialisable, so a
checkpointed sweep resumes exactly where it stopped).

Step rule (pacopy natural.py / euler_newton.py, BifurcationKit): halve the step on failure down
to `min_step`; after a success grow it by `grow` when IPOPT needed at most `grow_iter`
iterations, shrink it by `shrink` when it needed `shrink_iter` or more; never beyond `max_step`.
A step is accepted only if it converged (honest success) and did not jump: the corrector moved
the predicted point by at most `max_change` times the predicted step (natural: max-norm of the
scaled NLP vector; arclength: the weighted norm of (V, q)), and, along an arclength branch, the
tangent turned by less than arccos(min_cos). This bounds the change per step by what the
predictor foresaw: near a fold or a sharp turn the step is refined instead of jumping.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np

__all__ = ["StepControl", "Cursor", "BranchStart", "Accepted", "Outcome", "corrector_ratio"]


@dataclass(frozen=True)
class StepControl:
    first: float                 # first step (parameter units; arclength: ds = first / span)
    max_step: float
    min_step: float
    span: float                  # |to - from|
    grow_iter: int = 3
    shrink_iter: int = 10
    grow: float = 1.5
    shrink: float = 0.5
    max_change: float = 0.3
    min_cos: float = 0.9
    locate_tol: float = 1e-7     # bisection bracket, relative to the span (1e-7: far below any test tolerance)
    switch_rms: float = 0.05     # branch switching: RMS move of the scaled unknowns off the branch point
    # the smallest step the refinements halve to, relative to the span (0: off):
    guard_min: float = 1e-3      # even-crossing guard (guard.py)
    index_min: float = 1e-5      # index subdivision (crossings.py)

    def adapt(self, h: float, iterations: int) -> float:
        if iterations <= self.grow_iter:
            h *= self.grow
        elif iterations >= self.shrink_iter:
            h *= self.shrink
        return float(min(max(h, self.min_step), self.max_step))

    def scaled(self) -> "StepControl":
        """The same control in arclength units (the parameter measured in units of the span)."""
        s = self.span
        return replace(self, first=self.first / s, max_step=self.max_step / s, min_step=self.min_step / s, span=1.0)

    def guard_floor(self) -> float:
        """Steps at or below this are not halved by the even-crossing guard (inf: guard off); at
        least twice min_step, so that the guard's halving never ends a sweep."""
        return max(self.guard_min * self.span, 2 * self.min_step) if self.guard_min > 0 else np.inf

    def index_floor(self) -> float:
        """Steps at or below this are not subdivided by the index test (crossings.py; inf: off):
        crossings closer than it are reported as one event of their multiplicity. 1e-5 of the span
        costs at most log2(0.1 / 1e-5) ~ 13 halvings of a default step per unresolved group, and is
        far below the spacing of distinct branch points in the configs (>= 0.039 in the 3D
        pitchfork, 1e-2 of its span)."""
        return max(self.index_min * self.span, 2 * self.min_step) if self.index_min > 0 else np.inf


def corrector_ratio(x_new, x_pred, x_old, norm=None) -> float:
    """How far the corrector moved the predicted point, relative to the predicted step:
    |x_new - x_pred| / |x_pred - x_old| (max-norm unless `norm` is given). On a smooth branch this
    is O(h / curvature length) for a secant or tangent predictor; a jump to another branch makes it
    large. The predicted step is floored at STEP_FLOOR: where the solution hardly depends on lam
    (a predicted move at round-off level, e.g. a stiffness swept in an unloaded, ungrown birod)
    a corrector move of the same size is no jump to another branch (issue 11: an E+ sweep was
    rejected down to min_step for moves of 1e-14)."""
    norm = norm or (lambda v: float(np.max(np.abs(v))) if np.size(v) else 0.0)
    x_new, x_pred, x_old = np.asarray(x_new), np.asarray(x_pred), np.asarray(x_old)
    step = norm(x_pred - x_old)
    moved = norm(x_new - x_pred)
    return moved / max(step, STEP_FLOOR) if moved > 0 else 0.0


# scaled NLP unknowns are O(1); a branch jump moves them by O(1). A corrector move below
# max_change * STEP_FLOOR (3e-7 at the default) is far below that and far above the solver's
# tolerance (1e-9), so it cannot be mistaken for a jump.
STEP_FLOOR = 1e-6


_ARRAYS = ("prev_x", "tau")
_RAW = ("x", "lam_x", "lam_g")


@dataclass
class Cursor:
    """Where a branch stands: the last accepted point (lam, raw primal-dual vectors) and what the
    next step needs (step h; the previous point for the secant; tangent and test sign)."""
    branch: int
    method: str
    lam: float
    raw: dict
    h: float
    prev_lam: float | None = None
    prev_x: np.ndarray | None = None
    tau: np.ndarray | None = None
    test: int | None = None
    target: int = 0
    done: bool = False
    sigma: float | None = None        # signed smallest singular value of the test matrix (guard.py)
    sigma_slope: float | None = None  # its secant slope over the last step, per unit step length
    index: int | None = None          # stability index at the point (crossings.py; None: not assessed)
    eigs: list | None = None          # its lowest eigenvalues (sorted), for multiple-eigenvalue crossings

    def to_state(self, prefix: str) -> tuple[dict, dict]:
        meta = {k: v for k, v in asdict(self).items() if k not in _ARRAYS + ("raw",)}
        meta["lam_arc"] = float(self.raw.get("lam_arc", 0.0))
        arrays = {f"{prefix}{k}": getattr(self, k) for k in _ARRAYS if getattr(self, k) is not None}
        arrays.update({f"{prefix}raw.{k}": self.raw[k] for k in _RAW})
        return meta, arrays

    @classmethod
    def from_state(cls, meta: dict, arrays, prefix: str) -> "Cursor":
        meta = dict(meta)
        raw = {k: np.array(arrays[f"{prefix}raw.{k}"]) for k in _RAW}
        raw["lam_arc"] = meta.pop("lam_arc", 0.0)
        extra = {k: np.array(arrays[f"{prefix}{k}"]) for k in _ARRAYS if f"{prefix}{k}" in arrays}
        return cls(raw=raw, **meta, **extra)


@dataclass
class BranchStart:
    """A located branch point to leave along +-phi: the point (lam, raw) on the old branch and the
    old branch's unit tangent in the arclength space."""
    branch: int
    sign: int
    lam: float
    raw: dict
    tau_old: np.ndarray

    def to_state(self, prefix: str) -> tuple[dict, dict]:
        arrays = {f"{prefix}raw.{k}": self.raw[k] for k in _RAW}
        arrays[f"{prefix}tau_old"] = self.tau_old
        return {"branch": self.branch, "sign": self.sign, "lam": self.lam}, arrays

    @classmethod
    def from_state(cls, meta: dict, arrays, prefix: str) -> "BranchStart":
        raw = {k: np.array(arrays[f"{prefix}raw.{k}"]) for k in _RAW}
        return cls(meta["branch"], meta["sign"], meta["lam"], raw, np.array(arrays[f"{prefix}tau_old"]))


@dataclass
class Accepted:
    """One accepted point: parameter, result, the Problem that solved it, milestone flag."""
    lam: float
    res: object
    problem: object
    milestone: bool = False
    events: list = field(default_factory=list)


@dataclass
class Outcome:
    """What one continuation step produced."""
    cursor: Cursor
    accepted: list = field(default_factory=list)
    events: list = field(default_factory=list)
    branch_points: list = field(default_factory=list)   # (lam, raw, tau_old) to switch at
    failure: str | None = None
