"""Every equilibrium of a scene: deflated Newton on the problem's own NLP (issue 22).

Farrell, Birkisson & Funke, *Deflation techniques for finding distinct solutions of nonlinear
PDEs*, SIAM J. Sci. Comput. 37 (2015) A2026. Once roots x_1..x_m of the square equilibrium
system g(x) = 0 are known, Newton is run on the deflated system

    G(x) = M(x) g(x),    M(x) = prod_i m_i(x),    m_i(x) = ||x - x_i||^-p + sigma,

whose roots are the roots of g other than x_1..x_m (M -> inf at each of them, M -> sigma^m far
away, so G keeps g's other roots and, with sigma > 0, its behaviour far from them). The norm is
the RMS over the scaled NLP unknowns (O(1) each, so no unknown dominates by its units), taken
modulo the quaternion's sign (q and -q are one frame) where the model has one; the NLP's own end
conditions fix the rigid motions and the planar rotation gauge, so nothing else is free.

The Newton step of G is a rank-one update of g's (derivation, with d = -J^-1 g the undeflated
step and u = grad M / M = sum_i grad m_i / m_i):
    (M J + g (grad M)^T) d_G = -M g   =>   (J + g u^T) d_G = -g
    Sherman-Morrison: d_G = d - J^-1 g (u^T d_G) ... = d / (1 - u^T d),
so one sparse LU of g's Jacobian per iteration, as undeflated Newton, and a scalar
tau = 1 / (1 - u^T d). grad m_i = -p ||x - x_i||^(-p-2) (x - x_i) / n for the RMS norm.
Steps are damped by backtracking on ||G|| (the deflated residual). A converged point is then
re-solved by the problem's own solver from there (undeflated, honest success check: result.
classify), so a "branch" is always a result of the scene's NLP, never of the deflated system.

Under loads (_search_loaded) the search starts where the loads are (Farrell, Birkisson & Funke
find the buckled Euler states from the trivial one), and goes back along the load path only for
what it cannot reach there:
  1. the problem's cold start at the loads: the first root (reported as `first`, no deflated
     start), then the model's guess (unless it lies on that root) and the user's guess files;
  2. the pairs born from the first root (_births_at_loads): a root of index k had k eigenvalues
     cross zero as the loads grew (stable unloaded), each crossing a pitchfork of a pair; each
     unstable mode j, from the last born (the nearest), is started along (pitchfork: +- amplitude,
     deflated against all found) and a state found is matched to the mode its displacement
     projects on most;
  3. the load path (_load_path) for the crossings whose pair was not found (those far from the
     first root at the loads: the column's first pair, theta up to 3.09 at c = 10): the first
     root's branch continued at solve.deflation.load_steps values of the load factor, its index
     counted by the inertia alone (_path_index) where det J changed sign, and at its crossing the
     pair searched for along that mode, near its birth, then continued to the loads by secant
     steps. Where the Morse count (_parity) is off after it, the path runs again for every crossing;
  4. each root's unstable modes not searched yet, and of a stable root its softest
     solve.deflation.modes modes (not for a state born at a pitchfork once the count is consistent).
A symmetric planar scene has every root's mirror image y -> -y (_mirror_signs) as a root: it is
solved from R x (a start of its own, "mirror image"), and from a symmetric root along an odd mode
only one sign is started (the other is its mirror image). Mode starts give up when the deflated
residual stagnates (DeflationSettings.patience). The report says which route found each branch
(found_by: "... at the cold start", "loads x lam: ...", "mirror image ..."), and the count.

Without loads (_search_unloaded), starts in order (each one a budgeted deflated solve;
solve.deflation.max_starts):
  1. the problem's cold start (the model's guess, load continuation, homotopy): the first root;
  2. the model's guess again, deflated;
  3. a path (_path, the defcon idea): for a frustrated birod the frustration path (_frustration_path: intrinsic
     curvatures and growth stretches times lam_u, strategy/frustration.py), each from small lam
     to 1 in solve.deflation.load_steps values. Every known branch is continued to each value
     (a warm solve; on the frustration path also a deflated solve where it lands on another, and
     sub-steps), its index counted by the inertia alone (_path_index), and where a branch's index
     rises the branches born there are searched for: under loads along the modes that became
     unstable, at that load; on the frustration path next to each birth (_births: located by
     bisection on the index, small amplitudes along its mode, each born state carried on from the
     pitchfork's sqrt prediction).
     Without it the helices of Fig. 15 are not found: they lie far from the planar state (theta
     = +-1.27 against 0, a coiled centreline), beyond Newton from any mode start of it;
  4. for each root found, +- amplitude times each of its unstable modes (negative second
     variation, stability/index.py; normalised to max 1 over the states, as stability/descend.py;
     not again for the load path's branches), and for a stable root its solve.deflation.modes
     softest modes, at the amplitudes of smallest deflated residual (skipped for the frustration
     path's stable final states once the Morse count is consistent, as under loads).
The search stops when every start is spent, or at a budget (max_branches, max_starts): the
report says which, with every failed start and why. Deflation cannot prove that nothing is left.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse.linalg import splu

from ..continuation.linalg import Factor
from ..models import registry
from ..post.guessfile import read_guess
from ..result import primal_guess
from ..stability import formulation
from ..stability.formulation import NotVariational
from ..stability.index import RHOS, penalty_index
from .cold import ColdStart
from .frustration import FRUSTRATION, frustration_problem
from .homotopy import LAMBDA, homotopy_problem, homotopy_scene

__all__ = ["DeflationSettings", "Deflation", "Branch", "SearchReport", "solve_all", "search_at", "SAME_BRANCH"]
log = logging.getLogger(__name__)

# two converged points closer than this (RMS over the scaled unknowns, O(1) each) are one branch:
# the problem's solver converges a point to ~1e-9 in its scaled residuals, so a branch re-solved
# from two starts differs by ~1e-9 cond(J) << 1e-6, while distinct equilibria of the configs
# differ by >= 1e-2 (their shapes differ at O(1) in at least one state)
SAME_BRANCH = 1e-6
# ... and two converged points of equal energy (to 1e-8 relative: the solver's 1e-10 times a condition
# margin) closer than NEUTRAL_DISTANCE are one state converged along an almost free direction (measured:
# Fig. 17's 1-oscillating state, 7e-4 apart at 60 intervals and 20); distinct equilibria of equal energy
# (mirror images, the two helices) lie >= 0.3 apart in the configs, 30x this
NEUTRAL_ENERGY_RTOL, NEUTRAL_DISTANCE = 1e-8, 1e-2
MAX_STEP = 1.0       # largest RMS move of the scaled unknowns per deflated Newton step
GROWTH = 10.0        # largest growth of the deflated residual accepted per step
MODES_KEPT = 4        # stable modes computed per branch (stability.assess's k: no extra eigenpairs)
STALL = 8            # deflated Newton iterations without halving max|g|: the start is given up
DEFLATED_TOL = 1e-8  # max |g| (scaled rows) at which a deflated solve hands over to the real solver
PATIENCE_DROP = 0.9  # the decrease of M max|g| a deflated solve with a patience must show (DeflationSettings)
# a mirror image R x of a root x is a root where max |g(R x)| (scaled rows) is below this: R maps the
# residual rows of a symmetric scene onto each other (|g(R x)| = |g(x)| <= the solver's ~1e-10, to
# rounding); a scene that is not symmetric leaves O(1e-2..1) residuals there (measured: the tilted arch)
MIRROR_TOL = 1e-6


@dataclass(frozen=True)
class DeflationSettings:
    """solve.deflation (its keys and defaults: scene/sections.py DEFLATION): the budgets, the
    deflation operator's power p and shift sigma, the load path's steps and the stable modes
    perturbed along per equilibrium; and the search's own constants (not scene keys)."""

    max_branches: int
    max_starts: int
    power: float
    shift: float
    load_steps: int
    modes: int
    starts: tuple           # the user's: amplitudes (numbers, added to the grid) and guess.npz files
    amplitudes: tuple = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0)  # along a mode (max 1 over the states)
    tries: int = 2          # starts per mode and sign: the amplitudes of smallest deflated residual
    max_iter: int = 30      # deflated Newton iterations per start
    # solve_all's starts give up once the smallest M max|g| of the last `patience` iterations is not
    # PATIENCE_DROP times the smallest before them (measured on the columns and the arch, 146 starts:
    # no start that converged within 40 iterations is stopped by it -- they descend steadily, ~0.8
    # per iteration, and the slowest took 21 -- while a failed start ends after ~9 iterations
    # against ~14 by STALL alone: a failed start stagnates, its M max|g| oscillating at a plateau)
    patience: int = 3

    @classmethod
    def of(cls, problem, **changes) -> "DeflationSettings":
        """The problem's scene's solve.deflation, with `changes` (keyword: value) validated as the
        scene's own keys would be (a located SceneError: solve.deflation.<key>, expected, found)."""
        scene = problem.scene
        if changes:
            scene = scene.with_values({f"solve.deflation.{k}": v for k, v in changes.items()})
        data = dict(scene.data["solve"]["deflation"])
        data["starts"] = tuple(data["starts"])
        extra = tuple(float(a) for a in data["starts"] if not isinstance(a, str))
        return cls(**data, amplitudes=tuple(sorted(set(cls.amplitudes + extra))))


class Deflation:
    """The deflation operator over the known roots (module doc): M(x), grad M / M, distances."""

    def __init__(self, power: float, shift: float, sign_mask: np.ndarray | None = None):
        self.power, self.shift = float(power), float(shift)
        self.sign_mask = sign_mask  # the unknowns whose joint sign is a gauge (a quaternion field)
        self.roots: list[np.ndarray] = []

    def add(self, x) -> None:
        self.roots.append(np.asarray(x, float).copy())

    def _nearest_image(self, x: np.ndarray, root: np.ndarray) -> np.ndarray:
        """root, or root with the gauge unknowns' sign flipped, whichever is closer to x."""
        if self.sign_mask is None or not self.sign_mask.any():
            return root
        flipped = root.copy()
        flipped[self.sign_mask] *= -1.0
        return flipped if np.sum((x - flipped) ** 2) < np.sum((x - root) ** 2) else root

    def distance(self, x, root) -> float:
        x = np.asarray(x, float)
        return float(np.sqrt(np.mean((x - self._nearest_image(x, root)) ** 2)))

    def nearest(self, x) -> tuple[int | None, float]:
        """(index of the nearest known root, its distance), (None, inf) without roots."""
        if not self.roots:
            return None, np.inf
        d = [self.distance(x, r) for r in self.roots]
        i = int(np.argmin(d))
        return i, d[i]

    def factor(self, x) -> float:
        """M(x); inf at a known root."""
        x = np.asarray(x, float)
        dist = [self.distance(x, r) for r in self.roots]
        if any(d == 0.0 for d in dist):
            return np.inf
        return float(np.prod([d ** -self.power + self.shift for d in dist]))

    def log_gradient(self, x) -> np.ndarray:
        """grad M / M = sum_i grad m_i / m_i."""
        x = np.asarray(x, float)
        out = np.zeros_like(x)
        n = x.size
        for r in self.roots:
            diff = x - self._nearest_image(x, r)
            rho = np.sqrt(np.mean(diff ** 2))
            if rho == 0.0:  # at a known root: no direction (the caller ends the start there)
                return np.full_like(x, np.nan)
            m = rho ** -self.power + self.shift
            out += -self.power * rho ** (-self.power - 2) * diff / n / m
        return out


@dataclass
class Branch:
    """One equilibrium found: its result (the scene's own NLP), how it was found, its energy and
    stability index, and its distance to the nearest other branch."""

    result: object
    found_by: str
    deflations: int
    index: int | None = None
    energy: float = float("nan")
    nearest: float = float("inf")
    origin: int | None = None  # on the load path: the index up to which its births have been searched

    kind = "equilibrium"  # branch directories equilibrium-<k> (post/branches.py names)
    handedness = ""
    k: int = 0             # its rank by energy (0: the lowest), set when the search ends

    mode_cache: list | None = field(default=None, repr=False)  # mode_vectors, computed once

    @property
    def status(self) -> str:
        return self.result.status

    def mode_vectors(self, problem) -> list:
        """Its unstable modes, then the MODES_KEPT softest stable ones, as perturbations of the
        NLP vector (_modes): one eigen-solve per branch, whatever the starts drawn from it."""
        if self.mode_cache is None:
            self.mode_cache = _modes(problem, self.result, MODES_KEPT)
        return self.mode_cache

    def row(self) -> dict:
        return {"branch": f"{self.kind}-{self.k}", "energy": self.energy, "index": self.index,
                "found_by": self.found_by, "deflations": self.deflations, "nearest_branch": self.nearest,
                "route": "deflation", "status": self.result.status}


@dataclass
class SearchReport:
    """What the search did: every start, its outcome, and why it stopped (never silent)."""

    starts: list = field(default_factory=list)   # {start, outcome, iterations, reason}: the budgeted starts
    load_path: list = field(default_factory=list)  # {load, start, outcome, iterations}: continuation solves
    stopped_by: str = "starts exhausted"
    time_s: float = 0.0
    first: dict | None = None   # under loads: the cold start at the loads (the first root; no deflated start)
    count: dict | None = None   # the Morse count of the branches found (_parity): a check, never a proof

    @property
    def failed(self) -> list:
        return [s for s in self.starts if s["outcome"] not in ("new branch", "known branch")]

    def to_dict(self, settings: DeflationSettings) -> dict:
        return {"starts": self.starts, "starts_tried": len(self.starts), "failed": len(self.failed),
                "load_path": self.load_path, "first": self.first, "count": self.count,
                "lost_on_load_path": sum(s["outcome"] == "lost" for s in self.load_path),
                "stopped_by": self.stopped_by, "time_s": self.time_s,
                "budget": {"max_branches": settings.max_branches, "max_starts": settings.max_starts},
                "operator": {"power": settings.power, "shift": settings.shift},
                "complete": "not proven: deflation finds the equilibria its starts reach"}


class _DeflatedNewton:
    """Damped Newton on M(x) g(x) = 0 for one problem at parameters p (module doc)."""

    def __init__(self, problem, p):
        tr = problem.solver.tr
        if problem.solver.newton is None:  # refused before (strategy/branches.py); a Python caller is told
            raise ValueError("deflation runs Newton on the square equilibrium system: solve.method auto or "
                             "newton, and a scene without a design objective or inequality rows")
        self.problem, self.tr = problem, tr
        self.P = problem.parameters(p)
        self.g = problem.solver.newton.parts.g  # the Newton system's own residual Function
        self.system = problem.solver.newton     # its Jacobian through the preallocated buffer (SuperLU's input)

    def residual(self, x) -> np.ndarray:
        return np.asarray(self.g(x, self.P), float).ravel()

    def amplitudes(self, x, v, defl: Deflation, settings: DeflationSettings, grid=None) -> list[float]:
        """The settings.tries amplitudes a of the grid (settings.amplitudes unless given) at which
        x + a v has the smallest deflated residual M ||g||: the starts along a mode (residuals only,
        no factorisation)."""
        grid = settings.amplitudes if grid is None else grid
        merit = []
        for a in grid:
            xa = np.clip(x + a * v, self.tr.lbx, self.tr.ubx)
            g = self.residual(xa)
            merit.append(defl.factor(xa) * np.linalg.norm(g) if np.all(np.isfinite(g)) else np.inf)
        order = [i for i in np.argsort(merit) if np.isfinite(merit[i])]
        return [grid[i] for i in order[: settings.tries]]

    def solve(self, x0, defl: Deflation, max_iter: int, patience: int | None = None, stall: int = STALL
              ) -> tuple[np.ndarray | None, int, str]:
        """(root or None, iterations, reason). Given up after `stall` iterations without halving M
        max|g| (a sweep's budgeted probes take fewer: sweep/probes.py); patience k: also once the
        smallest M max|g| of the last k iterations is not PATIENCE_DROP times the smallest before
        them (None: the stall test alone)."""
        tr = self.tr
        x = np.clip(np.asarray(x0, float), tr.lbx, tr.ubx)
        g = self.residual(x)
        history = []  # M max|g| per iteration (the patience test)
        # progress is judged on the deflated residual M max|g| (what these steps reduce): from a start
        # next to a known root max|g| is tiny and must first grow as the iterate leaves the root, so a
        # test on max|g| alone gave up there (measured: Fig. 15 at 60 intervals, 118 of 131 starts)
        best, since = np.inf, 0  # the smallest M max|g| so far and the iterations since it halved
        for it in range(max_iter):
            if not np.all(np.isfinite(g)):
                return None, it, "non-finite residual"
            now = float(np.max(np.abs(g)))
            if now <= DEFLATED_TOL:
                return x, it, "converged"
            deflated = defl.factor(x) * now
            history.append(deflated)
            if patience and len(history) > patience and \
                    min(history[-patience:]) > PATIENCE_DROP * min(history[:-patience]):
                return None, it, (f"stalled: M max|g| did not fall by {1 - PATIENCE_DROP:.0%} in {patience} "
                                  "deflated Newton iterations")
            if deflated < 0.5 * best:
                best, since = deflated, 0
            else:
                since += 1
                if since >= stall:
                    return None, it, f"stalled: M max|g| did not halve in {stall} deflated Newton iterations"
            try:  # the natural order of the block-banded Jacobian, as the Newton system's own SuperLU
                # (colloc/newton.py: COLAMD within 2 % of its fill, and 3x the time: 0.34 ms against 1.0 ms
                # for Factor's default order and its determinant's bookkeeping, at 846 unknowns)
                d = -splu(self.system.jacobian(x, self.P)[0].tocsc(), permc_spec="NATURAL").solve(g)
            except (RuntimeError, ValueError) as exc:
                return None, it, f"singular Jacobian ({exc})"
            if not np.all(np.isfinite(d)):
                return None, it, "singular Jacobian"
            u = defl.log_gradient(x)
            if not np.all(np.isfinite(u)):
                return None, it, "reached a known root"
            denom = 1.0 - float(u @ d)
            step = d / denom if abs(denom) > 1e-12 else d  # the deflated step (Sherman-Morrison)
            merit = defl.factor(x) * np.linalg.norm(g)
            rms = np.sqrt(np.mean(step ** 2))
            t = min(1.0, MAX_STEP / rms) if rms > 0 else 1.0  # a trust radius on the scaled unknowns
            while t >= 2.0 ** -10:
                xn = np.clip(x + t * step, tr.lbx, tr.ubx)
                gn = self.residual(xn)
                # non-monotone: the deflated residual may grow by GROWTH per step (deflation lifts
                # the landscape near known roots; a monotone test stalls there, measured: 42 of 48
                # starts on the Euler column)
                if np.all(np.isfinite(gn)) and defl.factor(xn) * np.linalg.norm(gn) <= GROWTH * merit:
                    break
                t *= 0.5
            else:
                return None, it, "the step found no finite point of bounded deflated residual"
            x, g = xn, gn
        return None, max_iter, f"not converged in {max_iter} deflated Newton iterations"


def _sign_mask(problem) -> np.ndarray | None:
    """The unknowns of the quaternion field (its sign is a gauge), or None."""
    names = problem.bvp.x_names
    quat = [i for i, n in enumerate(names) if n in ("qw", "qx", "qy", "qz")]
    if len(quat) != 4:
        return None
    tr = problem.solver.tr
    Xc, Zc, XN, w = (np.zeros_like(a) for a in tr.unpack(np.zeros(tr.nv)))
    Xc[quat, :] = 1.0
    XN[quat] = 1.0
    return tr.pack(Xc, Zc, XN, w) != 0.0


def _mirror_signs(problem) -> np.ndarray | None:
    """The model's reflection on the NLP vector (-1 on the unknowns of the states its spec's
    mirror_odd lists, e.g. the planar y -> -y; +1 on the rest), or None for a model without one.
    Whether it maps a root onto a root (a symmetric scene) is checked at each root
    (_Search.mirror_point), never assumed."""
    odd_states = registry.spec(problem.scene.model).mirror_odd
    if not odd_states:
        return None
    b = problem.bvp
    tr = problem.solver.tr
    zero = tr.unpack(np.zeros(tr.nv))
    Xc, Zc, XN, w = (np.zeros_like(a) for a in zero)
    for i, n in enumerate(b.x_names):
        if n in odd_states:
            Xc[i, :] = 1.0
            XN[i] = 1.0
    for i, n in enumerate(getattr(b, "z_names", ())):
        if n in odd_states:
            Zc[i, :] = 1.0
    odd = tr.pack(Xc, Zc, XN, w) != tr.pack(*zero)  # the scaled unknowns of the odd fields
    return np.where(odd, -1.0, 1.0) if odd.any() else None


def _modes(problem, res, count: int) -> list[np.ndarray]:
    """The unstable modes of `res`, then `count` stable ones, as perturbations of the NLP vector
    (each normalised to max 1 over the states, as stability/descend.py)."""
    st = problem.assess_stability(res, keep_modes=True).stability or {}
    modes = st.get("modes")
    if modes is None:
        return []
    form = formulation(problem.solver.tr)
    states = np.isin(form.names, problem.bvp.x_names)
    n = min(modes.shape[1], (st.get("index") or 0) + count)
    out = []
    for j in range(n):
        v = np.zeros(problem.solver.tr.nv)
        mode = modes[:, j]
        scale = np.abs(mode[states]).max() if states.any() else np.abs(mode).max()
        if scale > 0:
            v[form.index] = mode / scale
            out.append(v)
    return out


class _Search:
    """The deflated search on one problem at one parameter vector: its branches, its deflation
    operator and the starts it spends (recorded in the shared report)."""

    def __init__(self, problem, p: dict | None, settings: DeflationSettings, report: SearchReport, where: str = "",
                 validated: bool = True, progress=None, patience: int | None = None, estimate: str = "defect",
                 raw: bool = False, index_rhos=RHOS[:1]):
        """validated: solves go through Problem.solve (values checked against the scene format);
        False for the homotopy NLP, whose load factor is no value of the scene (as its walk).
        patience: the deflated solves' (_DeflatedNewton.solve; None: STALL alone). estimate: the
        validated solves' error estimate (Problem.solve). raw: the unvalidated solves' results
        unfinished (no summary, no stability block: a path's points, indexed by _path_index at the
        penalties index_rhos)."""
        self.problem, self.p, self.settings, self.report, self.where = problem, p, settings, report, where
        self.index_rhos = index_rhos
        self.validated, self.progress = validated, progress  # progress(branch): each new branch
        self.patience, self.estimate, self.raw = patience, estimate, raw
        self.newton = _DeflatedNewton(problem, p)
        self.defl = Deflation(settings.power, settings.shift, _sign_mask(problem))
        self.signs = _mirror_signs(problem)
        self.branches: list[Branch] = []

    def solve(self, guess=None):
        """The problem's own solve at this search's parameters (cold without a guess)."""
        prob = self.problem
        if self.validated:  # on this build (solve_all chose the one for p: Problem.build_for)
            return prob.solve(self.p, guess=guess, estimate=self.estimate, rescale=False)
        pvec = prob.parameters(self.p)
        if guess is None:
            guess = prob.model.guess(dict(zip(prob.bvp.p_names, pvec)))
        res = prob.solver.solve(pvec, guess)
        return res if self.raw else prob.finish(res)

    def mirror_point(self, x) -> np.ndarray | None:
        """R x, the mirror image y -> -y of the root x (_mirror_signs), where it is a root of this
        search's equations (max |g(R x)| <= MIRROR_TOL) other than x itself; else None."""
        if self.signs is None:
            return None
        x = np.asarray(x, float)
        xr = self.signs * x
        if self.defl.distance(xr, x) <= SAME_BRANCH:  # a symmetric state: its own image
            return None
        g = self.newton.residual(xr)
        return xr if np.all(np.isfinite(g)) and float(np.max(np.abs(g))) <= MIRROR_TOL else None

    def mirror_closed(self) -> bool:
        """Whether the deflated roots are closed under the mirror image (each root's image, where
        it is a root, deflated too)."""
        return all(xr is None or self.defl.nearest(xr)[1] <= SAME_BRANCH
                   for xr in (self.mirror_point(r) for r in self.defl.roots))

    def mirror(self, b: Branch, searched: dict | None = None) -> str | None:
        """b's mirror image as a branch of its own (a start: the problem's own solve from R x,
        recorded in the report), where it is a root not known yet; its outcome, or None. searched:
        the modes below which b's were searched, given to its image too."""
        xr = self.mirror_point(b.result.raw["x"])
        if xr is None or self.defl.nearest(xr)[1] <= SAME_BRANCH or not self.budget_left():
            return None
        tr = self.problem.solver.tr
        res = self.solve(primal_guess(xr, tr.nv, tr.ng))
        name = f"mirror image (y -> -y) of {b.found_by}"
        outcome = self.accept(res, name, b.deflations)
        self.report.starts.append({"start": self.where + name, "outcome": outcome, "iterations": res.iterations,
                                   "reason": getattr(res, "status", "")})
        if outcome == "new branch" and searched is not None and id(b) in searched:
            searched[id(self.branches[-1])] = searched[id(b)]
        return outcome

    def accept(self, res, how: str, deflations: int, origin=None) -> str:
        """Add `res` as a branch if it is a success of the scene's own NLP and not a known one."""
        if res is None or not res.success:
            return f"the scene's solver did not confirm it ({getattr(res, 'status', 'no result')})"
        x = np.asarray(res.raw["x"], float)
        _, dist = self.defl.nearest(x)
        if dist <= SAME_BRANCH:
            return "known branch"
        if self._near_neutral_twin(res, x) is not None:
            return "known branch (a near-neutral state: the same energy, a little apart along its soft mode)"
        if self.validated:
            if res.stability is None:
                res = self.problem.assess_stability(res)
            idx = (res.stability or {}).get("index")
        else:  # a point of a path: its index by the inertia alone (_path_index), no eigen-solve
            idx = _path_index(self.problem, res, self.index_rhos)
        b = Branch(res, how, deflations, idx, float(res.summary.get("total_energy", np.nan)), origin=origin)
        self.branches.append(b)
        self.defl.add(x)
        if self.progress is not None:
            self.progress(b)
        return "new branch"

    def _near_neutral_twin(self, res, x):
        """The known branch `res` is a second solve of, along a near-neutral direction: the same energy
        (NEUTRAL_ENERGY_RTOL) within NEUTRAL_DISTANCE (module constants), or None. A state with an almost
        free mode (Fig. 17's 1-oscillating domain wall, eigenvalue ~1e-8) is converged by two starts at
        points up to ~1e-3 apart in the scaled unknowns, beyond SAME_BRANCH: one equilibrium, not two."""
        e = float((res.summary or {}).get("total_energy", np.nan))
        if not np.isfinite(e):
            return None
        for b in self.branches:
            if (abs(b.energy - e) <= NEUTRAL_ENERGY_RTOL * max(abs(e), 1.0)
                    and self.defl.distance(x, b.result.raw["x"]) <= NEUTRAL_DISTANCE):
                return b
        return None

    def budget_left(self) -> bool:
        s = self.settings
        if len(self.branches) >= s.max_branches:
            self.report.stopped_by = f"solve.deflation.max_branches = {s.max_branches} reached"
            return False
        if len(self.report.starts) >= s.max_starts:
            self.report.stopped_by = f"solve.deflation.max_starts = {s.max_starts} reached"
            return False
        return True

    def start(self, name: str, x0, patient: bool = True) -> str:
        """One deflated solve from x0, confirmed by the problem's own solver; its outcome. patient:
        with this search's patience (False: STALL alone, e.g. for a user's start)."""
        root, its, why = self.newton.solve(x0, self.defl, self.settings.max_iter, self.patience if patient else None)
        if root is None:
            self.report.starts.append({"start": self.where + name, "outcome": "failed", "iterations": its,
                                       "reason": why})
            return "failed"
        res = self.solve(primal_guess(root, self.problem.solver.tr.nv, self.problem.solver.tr.ng))
        outcome = self.accept(res, self.where + name, len(self.defl.roots))
        self.report.starts.append({"start": self.where + name, "outcome": outcome,
                                   "iterations": its + res.iterations,
                                   "reason": why if outcome in ("new branch", "known branch") else outcome})
        return outcome

    def follow(self, x, found_by: str, deflations: int, origin=None, closer=None):
        """(outcome, result): a branch continued to this search's parameters from its point x (of
        nearby parameters): a warm solve; where that lands on a branch already continued here or
        fails, a deflated solve from x (the known ones deflated: deflated continuation, as defcon),
        confirmed by the problem's own solver; where that fails too, both again from closer() (a
        point of the branch nearer these parameters, or None: the path's sub-steps)."""
        tr = self.problem.solver.tr
        out, res = "not tried", None
        for start in (x, None):
            if start is None:
                start = closer() if closer is not None else None
                if start is None:
                    break
            res = self.solve(primal_guess(start, tr.nv, tr.ng))
            out = self.accept(res, found_by, deflations, origin=origin)
            if out == "new branch" or not self.defl.roots:
                return out, res
            root, _, why = self.newton.solve(start, self.defl, self.settings.max_iter)
            if root is None:
                out = f"{out}; deflated: {why}"
                continue
            res = self.solve(primal_guess(root, tr.nv, tr.ng))
            out = self.accept(res, found_by, deflations, origin=origin)
            if out == "new branch":
                return out, res
        return out, res

    def perturb(self, b: Branch, which, label: str, ordered=None) -> int:
        """Deflated starts along the modes `which` (indices into the unstable-then-stable list of
        _modes) of branch b, both signs, at the amplitudes of smallest deflated residual on
        settings.amplitudes, or at the amplitudes `ordered` in their order; the number of new
        branches found (a sign's starts end at its first)."""
        found = len(self.branches)
        x = np.asarray(b.result.raw["x"], float)
        modes = b.mode_vectors(self.problem)
        for j in which:
            if j >= len(modes):
                continue
            for sign in (1, -1):
                for a in ordered or self.newton.amplitudes(x, sign * modes[j], self.defl, self.settings):
                    if not self.budget_left():
                        return len(self.branches) - found
                    if self.start(f"{label} mode {j} x {sign * a:+.3g}", x + sign * a * modes[j]) == "new branch":
                        break
        return len(self.branches) - found

    def pitchfork(self, b: Branch, which, label: str, searched: dict | None = None, born: bool = True) -> list:
        """perturb's starts along b's modes `which`, for the pairs born where they became unstable:
        each new branch's mirror image is solved (mirror; with searched=None, on a path, it only
        joins the deflated roots: mirror_point, a root), and where it is one, the mode's other sign
        is not started (from a symmetric b the mirror image of the first sign's start: the pair is
        complete). searched[id(new)]: the modes below which a new branch's are searched (born: its
        index, the pair born as b's modes became unstable; else 0). The new branches found by the
        starts, in order (not the images)."""
        found = []
        if not len(which):
            return found
        x = np.asarray(b.result.raw["x"], float)
        symmetric = self.signs is not None and self.defl.distance(self.signs * x, x) <= SAME_BRANCH
        modes = b.mode_vectors(self.problem)
        for j in which:
            if j >= len(modes):
                continue
            # from a symmetric b along an odd mode (R v = -v) with the deflated roots closed under R, the
            # other sign's start is the mirror image of the first's (R maps the deflated system onto itself)
            # (to 1e-6 of the mode's max: the eigen-solve's vectors; a mode of mixed parity is started both ways)
            odd = symmetric and np.allclose(self.signs * modes[j], -modes[j], rtol=0.0, atol=1e-6)
            for sign in (1, -1):
                if sign < 0 and odd and self.mirror_closed():
                    break
                paired = False
                for a in self.newton.amplitudes(x, sign * modes[j], self.defl, self.settings):
                    if not self.budget_left():
                        return found
                    if self.start(f"{label} mode {j} x {sign * a:+.3g}", x + sign * a * modes[j]) == "new branch":
                        new = self.branches[-1]
                        found.append(new)
                        if searched is not None:
                            searched[id(new)] = (new.index or 0) if born else 0
                            paired = self.mirror(new, searched) == "new branch"
                        else:
                            xr = self.mirror_point(new.result.raw["x"])
                            if xr is not None:
                                self.defl.add(xr)
                                paired = True
                        break
                if paired and symmetric:
                    break
        return found


def _load_path(problem, p, settings: DeflationSettings, report: SearchReport, search: "_Search", first: Branch,
               only: set | None = None) -> dict:
    """The branches born along the first root's load path (the loads times lam_f of the homotopy
    NLP, strategy/homotopy.py, at settings.load_steps values below 1), added to `search` at the
    scene's loads. Run where the first root (the cold start at the loads) has index k > 0: its
    branch, stable when unloaded, has had k eigenvalues cross zero on the way, and at each crossing
    (a Z2 pitchfork under a symmetric load) a pair was born (the 2k states a trivial state of index
    k has born from it), possibly far from it at the loads (the column's first pair: theta up to
    3.09 at c = 10, beyond Newton from any mode start of the straight state, measured).
    The first root's branch is continued (warm solves) and its index counted by the inertia alone
    (_path_index) at each value; where it rose, the pairs born are searched for there (_Search.
    pitchfork: along the modes that became unstable, small amplitudes reach them near their
    birth), and each born branch is continued from value to value (one of a mirror pair: the
    other is its image) and at the loads re-solved on the scene's NLP, its image solved there
    (_Search.mirror). only: the crossings (its j-th eigenvalue's) whose births are searched (None:
    all). Returns {id(branch): its index at its birth: the modes searched}."""
    hprob, phases = problem.start.homotopy if isinstance(problem.start, ColdStart) else homotopy_problem(problem)
    if hprob is None or "loads" not in phases or settings.load_steps < 1 or not first.index:
        return {}
    held = dict(zip(problem.bvp.p_names, problem.parameters(p)))
    if LAMBDA["stiffness"] in hprob.parameter_names:
        held[LAMBDA["stiffness"]] = 1.0  # the scene's own stiffnesses
    name, tr = LAMBDA["loads"], hprob.solver.tr
    base, index, born, lo = None, 0, [], 0.0  # born: _Born each; lo: the last value below the births there
    counted, last_sign = 0, 0  # the last inertia count, the last sign of det J
    for lam in np.linspace(0.0, 1.0, settings.load_steps + 1)[1:-1]:
        lam = float(lam)
        at = _Search(hprob, {**held, name: lam}, settings, report, f"loads x {lam:.3g}: ", validated=False,
                     patience=settings.patience, raw=True)
        if only is not None and index > max(only, default=-1):  # past the crossings searched: the born ones alone
            for item in born:
                item.branch = _continued(at, item, report, lam, base)
            born = [item for item in born if item.branch is not None]
            continue
        res = at.solve() if base is None else _warm(at, base.raw["x"], sign=True)
        report.load_path.append({"path": "loads", "load": lam, "start": "cold start" if base is None else
                                 "continue cold start", "outcome": "continued" if res.success else "lost",
                                 "iterations": res.iterations})
        if not res.success:  # the first root's branch lost: the births past here are searched at the loads
            break
        for item in born:  # every born branch continued to lam
            item.branch = _continued(at, item, report, lam, res)
        born = [item for item in born if item.branch is not None]
        # its index by the inertia (_path_index) at the first value, where det J changed sign since the
        # last (an odd number of eigenvalues crossed zero: a birth; an even number keeps it, and those
        # births are searched at the loads), and while a birth found no pair yet
        sign = getattr(res, "det_sign", 0)
        if base is None or not sign or sign != last_sign or counted > index:
            now = counted = _path_index(hprob, res)
        else:
            now = index
        base, last_sign = res, sign
        if now is None or now <= index:
            index, lo = (index, lo) if now is None else (now, lam)
            continue
        if isinstance(res, _Point):  # a result of the NLP there (its modes' input)
            res = at.solve(primal_guess(res.raw["x"], tr.nv, tr.ng))
        at.defl.add(res.raw["x"])
        for item in born:  # the branches born before are known here, with their images
            at.defl.add(item.branch.result.raw["x"])
            if item.mirrored:
                at.defl.add(at.signs * np.asarray(item.branch.result.raw["x"], float))
        which = [j for j in range(index, now) if only is None or j in only]
        found = at.pitchfork(Branch(res, "loads path: cold start", 0, now), which,
                             f"index {index} -> {now} on the cold start's branch:") if which else []
        for b in found:
            born.append(_Born(b, b.index, at.mirror_point(b.result.raw["x"]) is not None, lam, lo, res))
        if found or not which:  # else (a value right at the branch point: the pair not yet apart) again at the next
            index, lo = now, lam
        if not search.budget_left():
            break
    searched = {}
    ptr = problem.solver.tr
    for item in born:  # at the scene's loads, on its own NLP
        if not search.budget_left():
            break
        b = item.branch
        res = search.solve(primal_guess(item.predicted(1.0, first.result), ptr.nv, ptr.ng))
        out = search.accept(res, b.found_by, b.deflations)
        report.load_path.append({"path": "loads", "load": 1.0, "start": f"continue {b.found_by}",
                                 "outcome": "continued" if out == "new branch" else "lost",
                                 "iterations": res.iterations, "reason": out})
        if out == "new branch":
            searched[id(search.branches[-1])] = item.birth if item.birth is not None else 0
            if item.mirrored:
                search.mirror(search.branches[-1], searched)
    return searched


@dataclass(frozen=True)
class _Point:
    """A warm Newton solve's point on a path (_warm): what the path reads of a result, no more."""

    raw: dict
    p: np.ndarray
    success: bool
    iterations: int
    status: str
    det_sign: int = 0  # the sign of det J at the point (0: not computed)


def _warm(at: "_Search", x0, sign: bool = False) -> _Point:
    """A warm Newton solve of `at`'s NLP from the point x0: the solver's own Newton (its tolerance
    and iteration cap, Solver.solve) without the result it makes (its outputs, energy and error
    estimate: ~3 ms, half a path step) and without the IPOPT fallback (where it fails the branch
    is lost there, and recorded so). sign: with the sign of det J at the point, from the LU that
    Newton's convergence test made there (else one more)."""
    solver = at.problem.solver
    pvec = np.atleast_1d(np.asarray(at.problem.parameters(at.p), float))
    x0 = np.clip(np.asarray(x0, float), solver.tr.lbx, solver.tr.ubx)
    V, st = solver.newton.solve(x0, pvec, ftol=0.1 * solver.tolerance, max_iter=min(solver.max_iter, 30),
                                floor_tol=solver.tolerance, keep_factor=sign)
    det = 0
    if sign and st.success:
        kept = solver.newton.factor_at(V, pvec)
        try:
            if kept is None:
                A = solver.newton.jacobian(V, pvec)[0]
                kept = (A, splu(A, permc_spec="NATURAL"))
            det = Factor(*kept).sign
        except (RuntimeError, ValueError):  # singular: no sign (the index is counted instead)
            det = 0
    return _Point({"x": V}, pvec, st.success, st.iterations, st.status.value, det)


@dataclass
class _Born:
    """A branch born on the load path: its last point, its index at its birth, whether its mirror
    image is a root (then not continued: at the loads it is the image of this one's point), and
    what predicts its next point: at its first step the pitchfork's growth from the branch it was
    born from (born at lam* in (lo, lam], it leaves it as sqrt(lam - lam*) along the mode), then
    the secant through its last two points."""

    branch: Branch
    birth: int | None
    mirrored: bool
    lam: float                  # its last point's value
    lo: float                   # the value below its birth
    parent: object              # the branch it was born from, at its birth (a result)
    previous: tuple | None = None  # (value, point) before the last

    def predicted(self, lam: float, parent) -> np.ndarray:
        """Its point predicted at lam (parent: the branch it was born from, at lam; None: unknown)."""
        x = np.asarray(self.branch.result.raw["x"], float)
        if self.previous is not None:
            lam0, x0 = self.previous
            return x + (x - x0) * (lam - self.lam) / (self.lam - lam0)
        if parent is None:
            return x
        grow = np.sqrt((lam - self.lo) / (self.lam - self.lo))
        return np.asarray(parent.raw["x"], float) + grow * (x - np.asarray(self.parent.raw["x"], float))


def _continued(at: "_Search", item: _Born, report: SearchReport, lam: float, parent) -> Branch | None:
    """The born branch continued to `at`'s parameters lam (a warm solve from its predicted point,
    else from its last one), or None where it is lost (recorded); item's points move on."""
    b = item.branch
    res = _warm(at, item.predicted(lam, parent))
    if not res.success:
        res = _warm(at, b.result.raw["x"])
    report.load_path.append({"path": "loads", "load": lam, "start": f"continue {b.found_by}",
                             "outcome": "continued" if res.success else "lost", "iterations": res.iterations})
    if not res.success:
        return None
    item.previous, item.lam = (item.lam, np.asarray(b.result.raw["x"], float)), lam
    return Branch(res, b.found_by, b.deflations, b.index)


def _frustration_path(problem, p, settings, report):
    """Branches of an unloaded scene followed from the unfrustrated birod (_path on lam_u of
    strategy/frustration.py: intrinsic curvatures and growth stretches times lam_u), or None
    when the scene has neither."""
    if settings.load_steps < 1:
        return None
    fprob = frustration_problem(problem)
    if fprob is None:
        return None
    held = dict(zip(problem.bvp.p_names, problem.parameters(p)))
    return _path(fprob, FRUSTRATION, held, settings, report, "frustration", located=True)


# the births' amplitudes along a mode (max 1 over the states), tried from the smallest: a branch
# born at a pitchfork lam* lies ~ c sqrt(lam - lam*) from the one it leaves along the mode that
# became unstable, with a c no one knows beforehand; a sign's starts end at the first new branch
# whose index is the born one's. Measured at 20, 40, 60 and 80 intervals: every birth of Figs. 15 and
# 17 found at the first, 0.05, a little past it (_past_birth); each amplitude tried where none is
# born (a secondary crossing whose pair has died) is a failed start, so the grid is coarse
BIRTH_AMPLITUDES = (0.05, 0.2, 0.7)
BIRTH_REFINE = 6     # bisections locating a birth (a warm solve and an inertia count each): within 1/64 of a step
# the born pair is searched for this many brackets past the bracket's start (then just past it):
# there the birth lam* is known to 1/16 of the distance from it (the pitchfork's prediction then
# holds to ~3%: _walk's first step) and the pair lies ~sqrt(8) times farther from b than just past
# it (measured, Fig. 15 at 60 intervals: just past, 12 starts failed at 0.748 where 2 found it at 0.75)
BIRTH_FURTHER = 8.0
# the frustration path's index: n-(H + rho J^T J) counted until two successive penalties agree,
# from the second (two LDL^T where it settles there). The first alone over-counts on fine meshes
# (the threshold of stability/index.py's (2) grows as the mesh refines; measured on Fig. 15 at 60
# intervals, lam_u = 0.748: 2 at rho 1e6 against the index 1 of the eigenvalues -0.251, +0.091),
# and every spurious rise is a birth searched for in vain (12 failed starts each: the budget spent)
SETTLED = RHOS[1:]


def _path(hprob, lam_name, held, settings, report, label, located: bool = False):
    """Branches at lam = 1 of the NLP `hprob` followed from small lam (the defcon idea, Farrell,
    Beentjes & Birkisson 2016): at each of settings.load_steps values of lam every known branch
    is continued from its last point (a warm solve; `located`: a walk, _walk, then _Search.follow,
    _substeps); where a branch's stability index (_path_index; `located`: SETTLED) rose, the
    branches born there are searched for: along
    the modes that became unstable at that value (the load path: its births, e.g. the column's
    modes, lie there within the amplitudes' reach), or, `located`, next to each birth (_births:
    the frustration path, whose births crowd -- six within 0.21 of lam_u on Fig. 15 -- and whose
    born states grow fast from their birth).
    Returns the branches at lam = 1 as points of `hprob` (the same unknowns as the scene's); every
    continuation is recorded in report.load_path ({path, load: lam, start, outcome, iterations})."""
    known: list[Branch] = []
    trail: dict[int, tuple] = {}  # a branch's id -> (lam, x): its point before its last (_walk's secant)
    lam_prev = 0.0
    for k, lam in enumerate(np.linspace(0.0, 1.0, settings.load_steps + 1)[1:]):
        lam = float(lam)
        search = _Search(hprob, {**held, lam_name: lam}, settings, report, f"{label} x {lam:.3g}: ", validated=False,
                         index_rhos=SETTLED if located else RHOS[:1])
        if k == 0:
            first = search.solve()
            out = search.accept(first, f"{label} path: cold start", 0)
            report.load_path.append({"path": label, "load": lam, "start": "cold start", "outcome": out,
                                     "iterations": first.iterations})
        before: dict[int, Branch] = {}  # the new branch's id -> the branch it continues (its last point)
        for b in known:  # continue every branch from its last point
            n = len(search.branches)
            if located:  # a walk (_walk: the born states grow fast), then deflated continuation where it fails
                x = np.asarray(b.result.raw["x"], float)
                lam_p, x_p, h_p = trail.get(id(b), (None, None, None))
                res, kept = _walk(hprob, held, lam_name, b.result, lam_prev, lam,
                                  None if lam_p is None else (lam_p, x_p), step=h_p)
                out = "not walked" if res is None else search.accept(res, b.found_by, b.deflations, origin=b.origin)
                if out != "new branch":
                    closer = (lambda b=b: _substeps(hprob, held, lam_name, b.result, lam_prev, lam))
                    out, res = search.follow(x, b.found_by, b.deflations, origin=b.origin, closer=closer)
                if len(search.branches) > n:
                    walked = res is search.branches[-1].result  # by the walk (not by follow: no step known)
                    trail[id(search.branches[-1])] = (lam_prev, x, kept if walked else None)
            else:
                res = search.solve(primal_guess(b.result.raw["x"], hprob.solver.tr.nv, hprob.solver.tr.ng))
                out = search.accept(res, b.found_by, b.deflations, origin=b.origin)
            if len(search.branches) > n:
                before[id(search.branches[-1])] = b
            report.load_path.append({"path": label, "load": lam, "start": f"continue {b.found_by}",
                                     "outcome": "continued" if out in ("new branch", "known branch") else "lost",
                                     "iterations": res.iterations, "reason": out})
        for b in list(search.branches):  # where the index rose: the branches born there
            rose_from = b.origin if b.origin is not None else 0
            if b.index and b.index > rose_from and search.budget_left():
                if located:  # next to each birth (_births)
                    _births(search, b, before.get(id(b)), rose_from, (lam_prev, lam), (hprob, held, lam_name), trail)
                elif not search.perturb(b, range(rose_from, b.index),
                                        f"index {rose_from} -> {b.index} at {b.found_by}:"):  # at this value
                    b.origin = rose_from  # none found (e.g. a load right on the branch point): again at the next one
                    continue
            b.origin = b.index
        known = search.branches
        for b in known:  # the branches born at this value: their births are still to come
            if b.origin is None:
                b.origin = b.index
        lam_prev = lam
    return known


def _path_index(problem, res, rhos=RHOS[:1]) -> int | None:
    """The stability index of a path point by the inertia alone: stability/index.py's first count,
    n-(H + rho J^T J) by one sparse LDL^T at its first penalty rho, without the eigenvalues that
    confirm it there (measured on Fig. 15: the shift-invert Lanczos of a full assessment was 65% of
    the search's time, 165 of 255 cold solves; the path only compares indices). None where the
    energy criterion does not apply (loads without a potential) or the count fails. rhos: counted at
    each until two successive agree (penalty_index), the first alone by default."""
    if getattr(problem.model, "nonconservative", ()):
        return None
    form = formulation(problem.solver.tr)
    if form.n <= form.m:  # the constraints fix everything (second_variation: index 0)
        return 0
    V, p = np.asarray(res.raw["x"], float), res.p
    try:
        J = form.jacobian(V, p)
        lam, _ = form.multipliers(V, p, J=J)
        return int(penalty_index(form.hessian(V, p, lam), J, rhos=rhos)[0])
    except (NotVariational, ArithmeticError, RuntimeError):
        return None


def _birth_point(hprob, held, lam_name, j: int, points: list):
    """((lam_lo, result_lo), (lam_hi, result_hi)) bracketing the point where a branch's index passes
    j (its j-th eigenvalue crosses zero): index <= j at lam_lo, > j at lam_hi. `points` holds the
    branch's points [lam, result, index] known in the step (its ends first; a result None where
    not known): the tightest bracket among them, refined by bisection on the index (_path_index,
    at most BIRTH_REFINE warm solves, each point added to `points`: the next crossing's bisection
    starts from them)."""
    for _ in range(BIRTH_REFINE + 1):
        lo = max((q for q in points if q[2] is not None and q[2] <= j), key=lambda q: q[0])
        hi = min((q for q in points if q[2] is not None and q[2] > j), key=lambda q: q[0])
        if lo[1] is None or hi[0] - lo[0] <= (points[1][0] - points[0][0]) * 2.0 ** -BIRTH_REFINE * 1.0001:
            break
        lam = 0.5 * (lo[0] + hi[0])
        res = near_at(hprob, held, lam_name, lam, lo[1])
        idx = _path_index(hprob, res, SETTLED) if res.success else None
        if idx is None:
            break
        points.append([lam, res, idx])
    return (lo[0], lo[1]), (hi[0], hi[1])


def _past_birth(hprob, held, lam_name, j: int, points: list, bracket, lam: float):
    """The points (lam_b, result) of the branch where the pair born at its j-th crossing (in the
    bracket (lam_lo, lam_hi, result at lam_hi)) is searched for: BIRTH_FURTHER brackets past lam_lo
    (or 1/2, 1/4 .. as far) where the branch's index is j + 1 there (the next crossing not yet
    passed: its j-th mode is then the one that crossed, measured on Fig. 17 at 60 intervals: past the
    1-oscillating birth the helices' mode is the second), then lam_hi itself. Each point counted is
    added to `points`."""
    lam_lo, lam_hi, res_hi = bracket
    f = BIRTH_FURTHER
    while f > 1.0:
        far = min(lam, lam_lo + f * (lam_hi - lam_lo))
        f *= 0.5
        if far <= lam_hi:
            continue
        res = near_at(hprob, held, lam_name, far, res_hi)
        idx = _path_index(hprob, res, SETTLED) if res.success else None
        if idx is not None:
            points.append([far, res, idx])
        if idx == j + 1:
            yield far, res
            break
    yield lam_hi, res_hi


def _births(search: "_Search", b: Branch, prev: Branch | None, rose_from: int, span, nlp, trail: dict) -> None:
    """The branches born where b's index rose from `rose_from` between span[0] and span[1]: for
    each eigenvalue that crossed zero, the crossing is located along b (_birth_point) and the born
    pair searched for a little past it (BIRTH_FURTHER brackets where the index has risen by one only
    there, else just past it: _past_birth's first point), where it lies
    close to b along the mode that became unstable: deflated starts along that mode at small
    amplitudes (BIRTH_AMPLITUDES, _born) find them. Each is walked to span[1] (_walk, from the
    pitchfork's prediction) and added to `search` (the path's search there: _Search.follow), its
    point at the birth kept in `trail` (the next step's secant)."""
    hprob, held, lam_name = nlp
    lam = span[1]
    points = [[span[0], prev.result if prev is not None else None, rose_from], [lam, b.result, b.index]]
    for j in range(rose_from, b.index):
        (lam_lo, res_lo), (lam_hi, res_hi) = _birth_point(hprob, held, lam_name, j, points)
        lam_star = 0.5 * (lam_lo + lam_hi)  # the birth, to within half the bracket
        near = None
        for lam_b, res in _past_birth(hprob, held, lam_name, j, points, (lam_lo, lam_hi, res_hi), lam):
            near = _Search(hprob, {**held, lam_name: lam_b}, search.settings, search.report,
                           f"{search.where}born at {lam_name} = {lam_b:.4g}: ", validated=False,
                           index_rhos=search.index_rhos, patience=search.settings.patience)
            if near.accept(res, b.found_by, b.deflations) != "new branch":
                continue
            for other in search.branches:  # the branches known at lam are deflated at lam_b too
                if other is not b:
                    near.defl.add(other.result.raw["x"])
            _born(near, near.branches[0], j, f"index {rose_from} -> {b.index} at {b.found_by}:")
            # searched at one point: the far one where its index is j + 1, else just past. Measured (Figs. 15
            # and 17 at 60 intervals): every pair found at the first; where the far one found none (Fig. 15's
            # 1-oscillating states, index 0 -> 1 past 0.875: no pair there) just past found none either
            break
        if near is None or len(near.branches) < 2:
            continue
        base = np.asarray(near.branches[0].result.raw["x"], float)
        # b's own motion, by the secant through its points at lam_lo and lam_b (none where unknown)
        rate = (base - np.asarray(res_lo.raw["x"], float)) / (lam_b - lam_lo) if res_lo is not None else 0.0
        for born in near.branches[1:]:  # to lam, the branches there deflated (b's continuation among them)
            x = np.asarray(born.result.raw["x"], float)
            # a pitchfork's branch leaves the one it is born from as sqrt(lam - lam*)
            def pitchfork(at, x=x, base=base, rate=rate, lam_b=lam_b):
                return base + rate * (at - lam_b) + (x - base) * np.sqrt(max(at - lam_star, 0.0) / (lam_b - lam_star))
            walk = (lambda r=born.result, lo=lam_b: _substeps(hprob, held, lam_name, r, lo, lam))
            res, kept = _walk(hprob, held, lam_name, born.result, lam_b, lam, first=(pitchfork, lam_b - lam_star))
            n = len(search.branches)
            out = "not walked" if res is None else search.accept(res, born.found_by, born.deflations)
            if out != "new branch":
                out, res = search.follow(pitchfork(lam), born.found_by, born.deflations, closer=walk)
            if len(search.branches) > n:
                walked = res is search.branches[-1].result
                trail[id(search.branches[-1])] = (lam_b, x, kept if walked else None)
            search.report.load_path.append({"path": search.where.split(" x ")[0], "load": lam,
                                            "start": f"continue {born.found_by}",
                                            "outcome": "continued" if out in ("new branch", "known branch") else "lost",
                                            "iterations": res.iterations, "reason": out})


def _born(near: "_Search", base: Branch, j: int, label: str) -> None:
    """Deflated starts from `base` along its j-th mode, both signs, at BIRTH_AMPLITUDES from the
    smallest, until a new branch of index j or j + 1 is found on that side (the pair born as the
    j-th eigenvalue crosses zero: a supercritical pitchfork gives index j, a subcritical one j + 1).
    Every new branch met on the way is kept: each is an equilibrium of the NLP."""
    modes = base.mode_vectors(near.problem)
    if j >= len(modes):
        return
    x = np.asarray(base.result.raw["x"], float)
    for sign in (1, -1):
        for a in BIRTH_AMPLITUDES:
            if not near.budget_left():
                return
            n = len(near.branches)
            near.start(f"{label} mode {j} x {sign * a:+.3g}", x + sign * a * modes[j])
            if len(near.branches) > n and near.branches[-1].index in (j, j + 1):
                break


SUBSTEPS = 4  # a branch that a step lost is walked there again in this many warm solves


def _substeps(hprob, held, lam_name, res, lo: float, hi: float):
    """The point of the branch through `res` (at lo) walked towards hi in SUBSTEPS - 1 warm solves,
    at hi - (hi - lo) / SUBSTEPS (the step's last solve is the caller's); None where one failed."""
    for t in np.arange(1, SUBSTEPS) / SUBSTEPS:
        res = near_at(hprob, held, lam_name, lo + t * (hi - lo), res)
        if not res.success:
            return None
    return np.asarray(res.raw["x"], float)


# a walk's step is kept where its corrector moved the point from the predictor by at most WALK_REL
# of the predicted move plus WALK_ABS (RMS over the scaled unknowns): a step that lands on another
# branch moves by their distance (>= 1e-2 for distinct states of the configs, SAME_BRANCH), not by a
# fraction of the step's own. Measured without it (Fig. 15, 60 intervals): the 1-oscillating pair
# born at lam_u = 0.75, carried to 0.875 in one step, landed on the 3-oscillating one
WALK_REL, WALK_ABS = 0.5, 1e-3
WALK_HALVINGS = 8    # a walk gives up where its step fell below 2^-8 of the span
# a branch's next walk starts at this many times the largest step its walk kept (not at the whole span):
# a step refused costs a warm solve that is thrown away (measured, Fig. 15 at 60 intervals: the born
# branches' walks from the birth to the next value, 13-15 warm solves each from the whole span)
WALK_RESUME = 4.0


def _walk(hprob, held, lam_name, res, lo: float, hi: float, before=None, first=None, step=None):
    """(result at hi, the largest step kept) of the branch through `res` (at lo), walked there in warm
    solves whose steps double while they are kept and halve where not (WALK_REL, WALK_ABS); (None,
    None) where a step fell below 2^-WALK_HALVINGS of the span. Each step starts from a predictor: the
    secant through `before` = (lam_p, x_p), an earlier point of the branch; or, for the first step,
    first = (predict, step): predict(lam) the point at lam (a born branch: the pitchfork's sqrt) and
    the first step's length. Without either, from the last point, a step kept where it converges.
    step: the largest step the branch's previous walk kept (this one's first is WALK_RESUME times it)."""
    x = np.asarray(res.raw["x"], float)
    lam, span = lo, hi - lo
    if span <= 0.0:
        return res, None
    h = span if first is None else min(span, first[1])
    if step is not None:
        h = min(h, WALK_RESUME * step)
    if before is not None and before[0] >= lo:
        # no secant (a born branch whose point before is its birth search's, at lo itself): a drift test
        # against a zero predicted move refuses every step down to WALK_ABS (measured: 9 warm solves, then
        # lost); its steps are kept where they converge, as _Search.follow's warm solve from x would be
        before = None
    kept = None
    while hi - lam > 1e-12 * max(1.0, abs(hi)):
        h = min(h, hi - lam)
        nxt = hi if hi - (lam + h) <= 1e-12 * max(1.0, abs(hi)) else lam + h
        if first is not None:
            pred = first[0](nxt)
        elif before is not None and lam > before[0]:
            pred = x + (x - before[1]) * ((nxt - lam) / (lam - before[0]))
        else:
            pred = x
        out = _solve_from(hprob, held, lam_name, nxt, pred)
        if out.success:
            xn = np.asarray(out.raw["x"], float)
            drift = np.sqrt(np.mean((xn - pred) ** 2))
            allowed = WALK_REL * np.sqrt(np.mean((pred - x) ** 2)) + WALK_ABS
            if (first is None and before is None) or drift <= allowed:
                before, first, kept = (lam, x), None, max(kept or 0.0, nxt - lam)
                lam, x, h, res = nxt, xn, 2.0 * h, out
                continue
            log.debug("walk %.6g -> %.6g: the corrector moved %.3g from the predictor (kept up to %.3g)",
                      lam, nxt, drift, allowed)
        else:
            log.debug("walk %.6g -> %.6g: %s", lam, nxt, out.status)
        h *= 0.5
        if h < span * 2.0 ** -WALK_HALVINGS:
            return None, None
    return res, kept


def _solve_from(hprob, held, lam_name, lam, x):
    """`hprob` solved at lam from the primal point x (a warm solve on the path; the result)."""
    pvec = hprob.parameters({**held, lam_name: float(lam)})
    tr = hprob.solver.tr
    return hprob.finish(hprob.solver.solve(pvec, primal_guess(x, tr.nv, tr.ng)))


def near_at(hprob, held, lam_name, lam, res):
    """`hprob` solved at lam from the result `res` (a warm solve on the path; the result)."""
    return _solve_from(hprob, held, lam_name, lam, res.raw["x"])


def solve_all(problem, p=None, settings: DeflationSettings | None = None, progress=None):
    """(branches, report): every equilibrium of `problem` at parameters p the deflated search
    reaches (module doc), each a finished result of the scene's own NLP, sorted by energy."""
    settings = settings or DeflationSettings.of(problem)
    t0 = time.perf_counter()
    problem = problem.build_for(p)  # one build for the whole search: its scales suit p
    report = SearchReport()
    with problem.solver.newton.route_kept():  # a later cold solve factorises as it did before
        branches = _search_all(problem, p, settings, report, progress)
    report.time_s = time.perf_counter() - t0
    return branches, report


def search_at(problem, p: dict | None, settings: DeflationSettings, report: SearchReport, where: str = ""):
    """A deflated search on `problem`'s own NLP at parameters p with no start spent yet: its
    accept, start, perturb and budget_left (the sweep's deflated continuation, sweep/deflated.py)."""
    return _Search(problem, p, settings, report, where)


def _loaded(problem) -> bool:
    """Whether the scene has loads (its homotopy has a load phase: strategy/homotopy.py)."""
    return "loads" in homotopy_scene(problem.scene)[1]


def _search_all(problem, p, settings: DeflationSettings, report: SearchReport, progress) -> list:
    if _loaded(problem):
        branches = _search_loaded(problem, p, settings, report, progress)
    else:
        branches = _search_unloaded(problem, p, settings, report, progress)
    search_defl = Deflation(settings.power, settings.shift, _sign_mask(problem))
    for b in branches:
        others = [search_defl.distance(b.result.raw["x"], o.result.raw["x"]) for o in branches if o is not b]
        b.nearest = min(others) if others else float("inf")
    branches.sort(key=lambda b: b.energy if np.isfinite(b.energy) else np.inf)
    for k, b in enumerate(branches):
        b.k = k
    return branches


def _parity(branches) -> dict:
    """The Morse count of the branches: sum (-1)^index, 1 for the complete set of nondegenerate
    equilibria of an energy bounded below on a contractible space of states (the planar rod's
    theta(s): each mirror pair adds +-2, a fold pair 0). A check that something is missing where
    it differs, never a proof that nothing is where it is 1 (a fold pair leaves it unchanged);
    None where an index is unknown."""
    idx = [b.index for b in branches]
    if not idx or any(i is None for i in idx):
        return {"morse_sum": None, "expected": 1, "consistent": None}
    total = int(sum((-1) ** i for i in idx))
    return {"morse_sum": total, "expected": 1, "consistent": total == 1}


def _search_loaded(problem, p, settings: DeflationSettings, report: SearchReport, progress) -> list:
    """The search under loads, at the loads first (the cold start), then where the first root's
    index says states were born along its load path, there (_load_path); then each root's modes
    not searched yet (module doc), and while the Morse count is off each saddle's fold partner
    (_fold_partner). Every solve at the loads has the scene's own error estimate."""
    estimate = problem.scene.data["solve"]["estimate"]
    search = _Search(problem, p, settings, report, progress=progress, patience=settings.patience, estimate=estimate)
    first = problem.solve(p, estimate=estimate, rescale=False)
    outcome = search.accept(first, "cold start", 0)
    report.first = {"start": "cold start", "outcome": outcome, "iterations": first.iterations, "reason": first.status}
    _guesses(problem, p, settings, search)
    searched: dict = {}
    if search.branches:
        root = search.branches[0]
        missing = _births_at_loads(search, root, searched)
        if missing:  # the pairs not reached at the loads: where they were born, on the load path
            searched.update(_load_path(problem, p, settings, report, search, root, missing))
            if not _parity(search.branches)["consistent"] and len(missing) < (root.index or 0):
                # the count says something is missing: the births judged found at the loads too
                searched.update(_load_path(problem, p, settings, report, search, root, None))
        searched[id(root)] = root.index or 0
    born = set(searched) - {id(b) for b in search.branches[:1]}  # the states born at pitchforks (and images)
    done = 0
    while done < len(search.branches) and search.budget_left():  # each root's modes, in the order found
        b = search.branches[done]
        done += 1
        lo = searched.get(id(b), 0)
        if b.index:  # its unstable modes not searched yet (on the path: those that became unstable past its birth)
            which = range(lo, b.index)
        elif id(b) in born and _parity(search.branches)["consistent"]:
            continue  # stable, born at a pitchfork, and the count consistent: over its softest saddle lies its pair's
        else:  # stable: its softest settings.modes modes (over the saddle they climb towards lies its neighbour)
            which = range(0, settings.modes)
        search.pitchfork(b, which, f"branch {done - 1}", searched, born=False)  # their modes: all still to search
        if b.index and search.budget_left() and not _parity(search.branches)["consistent"]:
            _fold_partner(search, b, searched, f"branch {done - 1}")
    report.count = _parity(search.branches)
    return search.branches


def _fold_partner(search: "_Search", b: Branch, searched: dict, label: str) -> None:
    """The saddle b's fold partner, searched for along b's softest stable mode (index b.index in
    _modes' list) where the Morse count says a state is missing. A fold (limit point) of a load
    path bears a pair of indices k and k + 1 that share every mode but the one whose eigenvalue
    crossed zero there: the saddle's softest stable mode points to its partner (the snap-through
    arch at t = 1: its asymmetric index-1 state's partner of index 2, -0.00348 against -0.00398,
    4 starts measured; no mode start of the other states reaches it). The partner's other unstable
    modes are b's, searched from b: they are not started again."""
    modes = b.mode_vectors(search.problem)
    if len(modes) <= b.index:
        return
    x, v = np.asarray(b.result.raw["x"], float), modes[b.index]
    for sign in (1, -1):  # without the patience: the partner's start climbs for ~10 iterations first (measured)
        for a in search.newton.amplitudes(x, sign * v, search.defl, search.settings):
            if not search.budget_left():
                return
            if search.start(f"{label} its fold partner: mode {b.index} x {sign * a:+.3g}", x + sign * a * v,
                            patient=False) == "new branch":
                searched[id(search.branches[-1])] = search.branches[-1].index or 0
                return


def _births_at_loads(search: "_Search", root: Branch, searched: dict) -> set:
    """The pairs born from the first root, searched for at the loads (pitchfork along each of its
    unstable modes j, from the lowest): a branch found is the pair of the mode its displacement
    from the root projects on most (the k-th buckled column is the k-th mode's shape, however
    large), and a mode whose pair is found so is not started. The modes whose pair was not found
    (their pairs far from the root at the loads: the load path finds them near their births)."""
    if not root.index:
        return set()
    x0 = np.asarray(root.result.raw["x"], float)
    modes = root.mode_vectors(search.problem)[: root.index]
    if not modes:
        return set()
    unit = [v / np.linalg.norm(v) for v in modes]
    matched: set = set()
    for j in reversed(range(len(modes))):  # from the last born (nearest the root at the loads)
        if j in matched or not search.budget_left():
            continue
        for b in search.pitchfork(root, [j], f"index {root.index} at the cold start:", searched):
            d = np.asarray(b.result.raw["x"], float) - x0
            matched.add(int(np.argmax([abs(float(d @ u)) for u in unit])))
    return set(range(root.index)) - matched


def _guesses(problem, p, settings: DeflationSettings, search: "_Search") -> None:
    """The model's guess (unless it lies on a known root: nothing to deflate from) and the user's
    guess files (solve.deflation.starts; amplitudes joined the grid), each a deflated start."""
    vals = dict(zip(problem.bvp.p_names, problem.parameters(p)))
    guess = problem.solver.initial_vector(problem.model.guess(vals))
    if search.budget_left() and search.defl.nearest(guess)[1] > SAME_BRANCH:
        search.start("model guess", guess)
    for i, start in enumerate(settings.starts):  # (the patience was measured on the search's own starts, not these)
        if isinstance(start, str) and search.budget_left():
            guess = read_guess(problem.scene, problem, start, f"solve.deflation.starts[{i}]")
            search.start(f"solve.deflation.starts[{i}] ({start})", problem.solver.initial_vector(guess), patient=False)


def _search_unloaded(problem, p, settings: DeflationSettings, report: SearchReport, progress) -> list:
    path = _frustration_path(problem, p, settings, report)
    search = _Search(problem, p, settings, report, progress=progress)
    if path is not None:  # the branches followed from small loads, on the scene's own NLP
        for b in path:
            x = primal_guess(b.result.raw["x"], problem.solver.tr.nv, problem.solver.tr.ng)
            search.accept(problem.solve(p, guess=x, rescale=False), b.found_by, b.deflations)
    followed = len(search.branches)  # these came by the load path, which searched their unstable modes
    if search.budget_left():  # the cold start (load continuation, homotopy) counts as a start
        first = problem.solve(p, rescale=False)
        outcome = search.accept(first, "cold start", 0)
        report.starts.append({"start": "cold start", "outcome": outcome, "iterations": first.iterations,
                              "reason": first.status})
    vals = dict(zip(problem.bvp.p_names, problem.parameters(p)))
    if search.budget_left():
        search.start("model guess", problem.solver.initial_vector(problem.model.guess(vals)))
    for i, start in enumerate(settings.starts):  # the user's guess files (amplitudes joined the grid)
        if isinstance(start, str) and search.budget_left():
            guess = read_guess(problem.scene, problem, start, f"solve.deflation.starts[{i}]")
            search.start(f"solve.deflation.starts[{i}] ({start})", problem.solver.initial_vector(guess))
    done = 0
    while done < len(search.branches) and search.budget_left():  # each root's modes, in the order found
        b = search.branches[done]
        # unstable modes (unless the load path searched them), and of a stable branch its softest
        # settings.modes modes: over the saddle they climb towards lies its neighbour
        first = (b.index or 0) if done < followed else 0
        last = b.index if b.index else settings.modes
        if done < followed and not b.index and _parity(search.branches)["consistent"]:
            last = 0  # stable, followed along the path (which searched its births) and the count consistent
        search.perturb(b, range(first, last), f"branch {done}")
        done += 1
    estimate = problem.scene.data["solve"]["estimate"]
    for b in search.branches:  # each branch's result as a solve from it reports it (the scene's estimate)
        if estimate != "defect":
            again = problem.solve(p, guess=b.result, estimate=estimate, rescale=False)
            if again.success:
                b.result = again if again.stability is not None else problem.assess_stability(again)
    report.count = _parity(search.branches)
    return search.branches
