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

The modules: this one holds the operator, the deflated Newton and the search (Search); the routes
are strategy/loaded.py (under loads: search_loaded) and strategy/frustration_path.py (a frustrated
birod without loads: search_unloaded); strategy/equilibria.solve_all picks one.

Under loads (search_loaded) the search starts where the loads are (Farrell, Birkisson & Funke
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
     counted by the inertia alone (path_index) where det J changed sign, and at its crossing the
     pair searched for along that mode, near its birth, then continued to the loads by secant
     steps. Where the Morse count (morse_count) is off after it, the path runs again for the other
     crossings, on the first run's points (each value of the first root's branch solved once);
  4. each root's unstable modes not searched yet, and of a stable root its softest
     solve.deflation.modes modes (not for a state born at a pitchfork once the count is consistent).
A symmetric planar scene has every root's mirror image y -> -y (mirror_signs) as a root: it is
solved from R x (a start of its own, "mirror image"), and from a symmetric root along an odd mode
only one sign is started (the other is its mirror image). Mode starts give up when the deflated
residual stagnates (DeflationSettings.patience). The report says which route found each branch
(found_by: "... at the cold start", "loads x lam: ...", "mirror image ..."), and the count.

Without loads (search_unloaded), starts in order (each one a budgeted deflated solve;
solve.deflation.max_starts):
  1. the problem's cold start (the model's guess, load continuation, homotopy): the first root;
  2. the model's guess again, deflated;
  3. a path (_path, the defcon idea): for a frustrated birod the frustration path (_frustration_path: intrinsic
     curvatures and growth stretches times lam_u, strategy/frustration.py), each from small lam
     to 1 in solve.deflation.load_steps values. Every known branch is continued to each value
     (a warm solve; on the frustration path also a deflated solve where it lands on another, and
     sub-steps), its index counted by the inertia alone (path_index), and where a branch's index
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

from dataclasses import dataclass, field

import numpy as np
from ..continuation.linalg import superlu
from ..models import registry
from ..result import primal_guess
from ..stability import formulation
from ..stability.formulation import NotVariational
from ..stability.index import RHOS, penalty_index

__all__ = ["DeflationSettings", "Deflation", "DeflatedNewton", "Branch", "SearchReport", "Search", "SAME_BRANCH",
           "path_index", "morse_count", "sign_mask", "mirror_signs", "modes_of", "normalised_modes"]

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

    def _offset(self, x: np.ndarray, root: np.ndarray) -> np.ndarray:
        """x - root, or x - root with the gauge unknowns' sign flipped, whichever is shorter (n,)."""
        diff = x - root
        if self.sign_mask is None or not self.sign_mask.any():
            return diff
        flipped = root.copy()
        flipped[self.sign_mask] *= -1.0
        other = x - flipped
        return other if np.sum(other ** 2) < np.sum(diff ** 2) else diff

    def distance(self, x, root) -> float:
        x = np.asarray(x, float)
        return float(np.sqrt(np.mean(self._offset(x, root) ** 2)))

    def nearest(self, x) -> tuple[int | None, float]:
        """(index of the nearest known root, its distance), (None, inf) without roots."""
        if not self.roots:
            return None, np.inf
        d = [self.distance(x, r) for r in self.roots]
        i = int(np.argmin(d))
        return i, d[i]

    def at(self, x) -> "Deflated":
        """The operator at x (n,): its offsets to the known roots, taken once (M and grad M / M from them)."""
        x = np.asarray(x, float)
        offsets = tuple(self._offset(x, r) for r in self.roots)
        rho = tuple(float(np.sqrt(np.mean(d ** 2))) for d in offsets)
        M = np.inf if any(d == 0.0 for d in rho) else float(np.prod([d ** -self.power + self.shift for d in rho]))
        return Deflated(self.power, self.shift, x.size, offsets, rho, M)

    def factor(self, x) -> float:
        """M(x); inf at a known root."""
        return self.at(x).factor

    def log_gradient(self, x) -> np.ndarray:
        """grad M / M = sum_i grad m_i / m_i."""
        return self.at(x).log_gradient()


@dataclass(frozen=True)
class Deflated:
    """The deflation operator at one point x (n,) (Deflation.at): the offsets x - x_i to the known
    roots (each root's nearest gauge image) and their RMS rho_i, M(x) = `factor` (inf at a root)."""

    power: float
    shift: float
    n: int
    offsets: tuple  # (n,) each
    rho: tuple
    factor: float

    def log_gradient(self) -> np.ndarray:
        """grad M / M = sum_i grad m_i / m_i, grad m_i = -p rho_i^(-p-2) (x - x_i) / n (n,); NaN at a root."""
        out = np.zeros(self.n)
        for diff, rho in zip(self.offsets, self.rho):
            if rho == 0.0:  # at a known root: no direction (the caller ends the start there)
                return np.full(self.n, np.nan)
            m = rho ** -self.power + self.shift
            out += -self.power * rho ** (-self.power - 2) * diff / self.n / m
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
        NLP vector (modes_of): one eigen-solve per branch, whatever the starts drawn from it."""
        if self.mode_cache is None:
            self.mode_cache = modes_of(problem, self.result, MODES_KEPT)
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
    count: dict | None = None   # the Morse count of the branches found (morse_count): a check, never a proof
    born: dict | None = None    # without loads: the born route's grid and switches (strategy/born.py)

    @property
    def failed(self) -> list:
        return [s for s in self.starts if s["outcome"] not in ("new branch", "known branch")]

    def to_dict(self, settings: DeflationSettings) -> dict:
        return {"starts": self.starts, "starts_tried": len(self.starts), "failed": len(self.failed),
                "load_path": self.load_path, "first": self.first, "count": self.count, "born": self.born,
                "lost_on_load_path": sum(s["outcome"] == "lost" for s in self.load_path),
                "stopped_by": self.stopped_by, "time_s": self.time_s,
                "budget": {"max_branches": settings.max_branches, "max_starts": settings.max_starts},
                "operator": {"power": settings.power, "shift": settings.shift},
                "complete": "not proven: deflation finds the equilibria its starts reach"}


class DeflatedNewton:
    """Damped Newton on M(x) g(x) = 0 for one problem at parameters p (module doc)."""

    def __init__(self, problem, p):
        tr = problem.solver.tr
        if problem.solver.newton is None:  # refused before (strategy/branches.py); a Python caller is told
            raise ValueError("deflation runs Newton on the square equilibrium system: solve.method auto or "
                             "newton, and a scene without a design objective or inequality rows")
        self.problem, self.tr = problem, tr
        self.P = problem.parameters(p)
        self.system = problem.solver.newton     # its Jacobian through the preallocated buffer (SuperLU's input)

    def residual(self, x) -> np.ndarray:
        return self.system.residual(x, self.P)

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
        g, at = self.residual(x), defl.at(x)  # the residual and the deflation at the iterate, once each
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
            deflated = at.factor * now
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
            try:  # SuperLU in the natural order of the block-banded Jacobian, panels of one column (linalg.
                # SUPERLU; COLAMD was within 2 % of its fill, and 3x the time: 0.34 ms against 1.0 ms for
                # Factor's default order and its determinant's bookkeeping, at 846 unknowns)
                d = -superlu(self.system.jacobian(x, self.P)[0]).solve(g)
            except (RuntimeError, ValueError) as exc:
                return None, it, f"singular Jacobian ({exc})"
            if not np.all(np.isfinite(d)):
                return None, it, "singular Jacobian"
            u = at.log_gradient()
            if not np.all(np.isfinite(u)):
                return None, it, "reached a known root"
            denom = 1.0 - float(u @ d)
            step = d / denom if abs(denom) > 1e-12 else d  # the deflated step (Sherman-Morrison)
            merit = at.factor * np.linalg.norm(g)
            rms = np.sqrt(np.mean(step ** 2))
            t = min(1.0, MAX_STEP / rms) if rms > 0 else 1.0  # a trust radius on the scaled unknowns
            while t >= 2.0 ** -10:
                xn = np.clip(x + t * step, tr.lbx, tr.ubx)
                gn = self.residual(xn)
                # non-monotone: the deflated residual may grow by GROWTH per step (deflation lifts
                # the landscape near known roots; a monotone test stalls there, measured: 42 of 48
                # starts on the Euler column)
                if np.all(np.isfinite(gn)):
                    at_n = defl.at(xn)
                    if at_n.factor * np.linalg.norm(gn) <= GROWTH * merit:
                        break
                t *= 0.5
            else:
                return None, it, "the step found no finite point of bounded deflated residual"
            x, g, at = xn, gn, at_n
        return None, max_iter, f"not converged in {max_iter} deflated Newton iterations"


def sign_mask(problem) -> np.ndarray | None:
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


def mirror_signs(problem) -> np.ndarray | None:
    """The model's reflection on the NLP vector (-1 on the unknowns of the states its spec's
    mirror_odd lists, e.g. the planar y -> -y; +1 on the rest), or None for a model without one.
    Whether it maps a root onto a root (a symmetric scene) is checked at each root
    (Search.mirror_point), never assumed."""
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


def modes_of(problem, res, count: int) -> list[np.ndarray]:
    """The unstable modes of `res`, then `count` stable ones, as perturbations of the NLP vector
    (each normalised to max 1 over the states, as stability/descend.py)."""
    return normalised_modes(problem, problem.assess_stability(res, keep_modes=True).stability or {}, count)


def normalised_modes(problem, st: dict, count: int) -> list[np.ndarray]:
    """modes_of of a stability block `st` with its modes (stability.assess(keep_modes=True))."""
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


class Search:
    """The deflated search on one problem at one parameter vector: its branches, its deflation
    operator and the starts it spends (recorded in the shared report). The routes' (loaded.py,
    frustration_path.py) and, with no start spent yet, the sweep's deflated continuation's at each
    of its values (sweep/deflated.py: its accept, start, perturb and budget_left)."""

    def __init__(self, problem, p: dict | None, settings: DeflationSettings, report: SearchReport, where: str = "",
                 validated: bool = True, progress=None, patience: int | None = None, estimate: str = "defect",
                 raw: bool = False, index_rhos=RHOS[:1]):
        """validated: solves go through Problem.solve (values checked against the scene format);
        False for the homotopy NLP, whose load factor is no value of the scene (as its walk).
        patience: the deflated solves' (DeflatedNewton.solve; None: STALL alone). estimate: the
        validated solves' error estimate (Problem.solve). raw: the unvalidated solves' results
        unfinished (no summary, no stability block: a path's points, indexed by path_index at the
        penalties index_rhos)."""
        self.problem, self.p, self.settings, self.report, self.where = problem, p, settings, report, where
        self.index_rhos = index_rhos
        self.validated, self.progress = validated, progress  # progress(branch): each new branch
        self.patience, self.estimate, self.raw = patience, estimate, raw
        self.newton = DeflatedNewton(problem, p)
        self.defl = Deflation(settings.power, settings.shift, sign_mask(problem))
        self.signs = mirror_signs(problem)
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
        """R x, the mirror image y -> -y of the root x (mirror_signs), where it is a root of this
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
        else:  # a point of a path: its index by the inertia alone (path_index), no eigen-solve
            idx = path_index(self.problem, res, self.index_rhos)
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

    def start(self, name: str, x0, patient: bool = True, stall: int = STALL, max_iter: int | None = None) -> str:
        """One deflated solve from x0, confirmed by the problem's own solver; its outcome. patient:
        with this search's patience (False: the stall test alone, e.g. for a user's start); stall and
        max_iter: its budget (a sweep's probes take less: sweep/probes.py; default STALL and
        solve.deflation's max_iter)."""
        root, its, why = self.newton.solve(x0, self.defl, self.settings.max_iter if max_iter is None else max_iter,
                                           self.patience if patient else None, stall=stall)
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

    def along(self, x, v, name: str, sign: int = 1, ordered=None, patient: bool = True) -> bool | None:
        """Deflated starts x + sign a v (start) at the amplitudes a of smallest deflated residual on
        settings.amplitudes, or at the amplitudes `ordered` in their order, each named
        f"{name} x {sign a}", up to the first new branch: True at one (self.branches[-1]), False
        where none was found, None where the budget ran out first. patient: start's."""
        for a in ordered or self.newton.amplitudes(x, sign * v, self.defl, self.settings):
            if not self.budget_left():
                return None
            if self.start(f"{name} x {sign * a:+.3g}", x + sign * a * v, patient=patient) == "new branch":
                return True
        return False

    def perturb(self, b: Branch, which, label: str, ordered=None) -> int:
        """Deflated starts along the modes `which` (indices into the unstable-then-stable list of
        modes_of) of branch b, both signs (along, with `ordered`); the number of new branches found
        (a sign's starts end at its first)."""
        found = len(self.branches)
        x = np.asarray(b.result.raw["x"], float)
        modes = b.mode_vectors(self.problem)
        for j in which:
            if j >= len(modes):
                continue
            for sign in (1, -1):
                if self.along(x, modes[j], f"{label} mode {j}", sign, ordered) is None:
                    return len(self.branches) - found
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
                hit = self.along(x, modes[j], f"{label} mode {j}", sign)
                if hit is None:
                    return found
                paired = False
                if hit:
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
                if paired and symmetric:
                    break
        return found


def path_index(problem, res, rhos=RHOS[:1]) -> int | None:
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


def morse_count(branches) -> dict:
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
