"""Scene -> model -> transcription -> solver, built once; `Problem.solve` re-solves with new
parameters and warm starts (sweeps and design drive this object, not the physics).

A Problem is the build, `solve(p, guess)` and its results. Without a guess it asks its cold start
(strategy/cold.py: load continuation, the direct start, the homotopy); refinement to a target
error, the scene's solve settings, descend and branch listing are strategies above it
(birod_ocp.strategy), which the CLI and the Python API call."""
from __future__ import annotations

import dataclasses
import logging
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .models.balance import balance_probes, physical_check
from .errors import SceneError, top_section
from .colloc.scheme import make_scheme
from .accuracy.estimate import halving_estimate, trajectory_guess
from .colloc.solve import Solver
from .expr import Expr
from .models import registry
from .models.base import sample_outputs
from .models.registry import ModelNotAvailable
from .post.notebook import ResultView, problem_html
from .result import SolveResult, primal_guess
from .scene.parameters import canonical
from .stability import assess, message as stability_message
from .stability.modes import ModesReport, vibration_modes
from .strategy.cold import ColdStart, Start
from .strategy.deflation import DeflationSettings
from .strategy.equilibria import solve_all
from .strategy.settings import solve_as_asked

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from .colloc.bvp import Guess
    from .scene.loader import Scene

__all__ = ["Problem", "ProblemSpec", "solve_scene", "ModelNotAvailable", "RESCALE"]
log = logging.getLogger(__name__)
RESCALE = 10.0  # a scale further than this factor from the NLP's own: solve on a build at those values


def _snapped(v: float) -> float:
    """v rounded to the nearest power of ten (its sign kept; 0 stays 0): the values a rescaled
    build is made at (Problem._scaled_for), so one build serves a decade of values."""
    return 0.0 if v == 0 or not np.isfinite(v) else float(np.sign(v) * 10.0 ** np.round(np.log10(abs(v))))


class Problem:
    """A built birod problem.

    >>> prob = Problem(scene)            # builds the NLP once
    >>> res = prob.solve()               # scene parameter values, model's initial guess
    >>> res2 = prob.solve(p={"t": 2.0}, guess=res)   # new growth time, primal-dual warm start
    """

    def __init__(self, scene: Scene, mesh: ArrayLike | None = None, parameters: Iterable[str] = (),
                 local: Mapping[str, Sequence[str]] | None = None, *, family: dict | None = None,
                 start: type[Start] = ColdStart) -> None:
        """family: the rescaled builds shared with the problem this one is a rescaled build of
        (_scaled_for); None for a new problem. start: how a solve without a guess begins
        (strategy/cold.py: ColdStart, or DirectStart for the model's guess alone); one per problem."""
        self.spec = registry.spec(scene.model)  # the model's plug-in declaration (models/registry.py)
        keys = [k for k in map(canonical, parameters) if k != "t" and k not in scene.parameters]
        if keys:  # key paths a driver varies: NLP parameters of this build (scene/parameters.py)
            scene = scene.with_parameters(keys)
        self.scene = scene
        self._mesh_arg = mesh
        if local:  # piecewise-constant parameters (colloc/bvp.py): declared on the scene the model reads
            scene = dataclasses.replace(scene, local=tuple((n, tuple(v)) for n, v in dict(local).items()))
            self.scene = scene
        self.model = self.spec.model(scene)
        self.bvp = self.model.bvp_cached
        opts = scene.data["solve"]
        self.scheme = make_scheme(opts["scheme"], opts["degree"])
        if mesh is None:
            mesh = opts["mesh"] or np.linspace(0.0, 1.0, opts["intervals"] + 1)
        self.tolerance = opts["tolerance"]
        self.solver = Solver(self.bvp, self.scheme, mesh, tolerance=opts["tolerance"],
                             max_iter=opts["max_iter"], ipopt=opts["ipopt"],
                             method=opts["method"], threads=opts["threads"],
                             probes=self.model.probes() + balance_probes(self.model, self.spec.balance))
        self._checked: dict[tuple, dict] = {}  # explicit caches: domain margins by values (check_values)
        self._section_reads: dict[str, frozenset] = {}  # sections read per parameter (_reads)
        self._fine = None  # the halving estimate's solver
        # the scales this NLP was built with (Model.scale) and the rescaled builds of this
        # problem at values far from them (_scaled_for), shared by the family
        self.scales = self.model.scales_at(self.model.parameter_values)
        self._family = {} if family is None else family
        self._family[tuple(self.scales)] = self
        self.start = start(self)

    @property
    def parameter_names(self) -> tuple:
        return self.bvp.p_names

    @property
    def problem_spec(self) -> "ProblemSpec":
        """What rebuilds this problem in another process (picklable; see ProblemSpec)."""
        return ProblemSpec(self.scene, tuple(n for n in self.bvp.p_names if n != "t"),
                           None if self._mesh_arg is None else tuple(np.asarray(self._mesh_arg, float)),
                           tuple(self.scene.local))

    def parameters(self, p: Mapping[str, float] | None = None) -> np.ndarray:
        """The NLP parameter vector (ordered as parameter_names) at the scene's values updated by
        `p` ({name or key path: value}; 'growth.time' is 't'). A name this NLP does not have is a
        KeyError (use Problem(scene, parameters=[...]) or promote it in the scene)."""
        vals = dict(self.model.parameters)
        if p:
            p = {canonical(k): float(v) for k, v in p.items()}
            unknown = set(p) - set(vals)
            if unknown:
                raise KeyError(f"unknown parameter(s) {sorted(unknown)}; this problem has {sorted(vals)}: "
                               "build it with Problem(scene, parameters=[...]) or list the key in the "
                               "scene's parameters: block")
            vals.update(p)
        return np.array([vals[n] for n in self.bvp.p_names], float)

    def check_values(self, p: Mapping[str, float] | None) -> dict:
        """Raise SceneError if the scene at parameter values `p` is outside the scene format's
        domain (e.g. a negative stiffness): the scene re-validated with those values, cached.
        Returns the domain margins at p (Scene.check_values): a sweep stops at the domain's edge.
        Only the sections that read the changed values are re-validated (_reads): a sweep step
        re-checks e.g. the growth laws of t, not the rods, the solve block or the key structure."""
        if not p:
            return {}
        names = {canonical(k): float(v) for k, v in p.items()}
        key = tuple(sorted(names.items()))
        if key not in self._checked:  # the values go in as numbers (Scene.check_values), no text
            margins = self.scene.check_values(names, set().union(*(self._reads(n) for n in names)))
            if len(self._checked) > 4096:
                self._checked.clear()
            self._checked[key] = margins
        return self._checked[key]

    def _reads(self, name: str) -> frozenset:
        """The top-level scene sections whose validation reads parameter `name`: those holding an
        expression of it (a promoted key path is the symbol of its own value), the section of the
        key path itself, and for t the growth block (growth.time; growth laws such as thermal
        read t without writing it). Cached per name."""
        cache = self._section_reads
        if name not in cache:
            def uses(v):
                if isinstance(v, Expr):
                    return name in v.symbols
                if isinstance(v, dict):
                    return any(uses(w) for w in v.values())
                if isinstance(v, (list, tuple)):
                    return any(uses(w) for w in v)
                return not isinstance(v, (str, int, float, bool, type(None)))  # unknown: may read it

            data = self.scene.data
            secs = {k for k, v in data.items() if k not in ("parameters",) and uses(v)}
            secs.add("growth" if name == "t" else top_section(name))
            cache[name] = frozenset(secs)
        return cache[name]

    def solve(self, p: Mapping[str, float] | None = None, guess: SolveResult | Guess | None = None,
              estimate: str = "defect", keep_factor: bool = False, rescale: bool = True) -> SolveResult:
        """Solve at parameters `p` (dict; default the scene's) from `guess` (a previous result:
        warm start). estimate='halving' replaces the cheap defect-based error_estimate by the
        halved-mesh (Richardson) estimate of the mesh-point error (one extra solve on 2N intervals,
        whose NLP is built once and cached). Without a guess the problem's cold start solves
        (strategy/cold.py: load continuation under large loads, a failed direct start retried by
        homotopy unless solve.homotopy is off). keep_factor:
        a warm Newton solve keeps its Jacobian's LU at the answer (Solver.solve; sweeps' det test)."""
        self.check_values(p)
        target = self._scaled_for(self.parameters(p)) if rescale else self  # far from its scales: a build at p
        return target._solve(p, None if guess is None else self._converted(guess, target), estimate, keep_factor)

    def _solve(self, p: Mapping[str, float] | None, guess, estimate: str, keep_factor: bool = False) -> SolveResult:
        """solve() on this build (its scales suit p); keep_factor: Newton keeps the converged
        point's factorisation (a sweep's determinant test reuses it)."""
        res = (self.solver.solve(self.parameters(p), guess, keep_factor=keep_factor) if guess is not None
               else self.start.solve(p))
        res = res.replace(error_estimate_method="defect")
        if estimate == "halving" and res.success:
            est, _, self._fine = halving_estimate(self.solver, res, self._fine)
            res = res.replace(error_estimate=est, error_estimate_method="halving")
        return self._finish(res)

    def build_for(self, p: Mapping[str, float] | None = None) -> "Problem":
        """The build that solves at parameters p: this one, or a rescaled build of the family
        (_scaled_for) when p's scales are far from this build's."""
        return self._scaled_for(self.parameters(p))

    def _scaled_for(self, pvec) -> "Problem":
        """This problem, or when a scale of the model (Model.scale) at the parameter vector pvec
        differs from this build's by more than RESCALE, the same problem built at pvec's values
        rounded to the nearest power of ten (_snapped; kept): the NLP's scales follow the values,
        so its residuals are measured in a scaling that cannot hide an error (issue 31), and the
        build that solves a point depends on the point alone, never on which point came first
        (an atlas gives the same rows on any engine)."""
        now = self.model.scales_at(pvec)
        if now.size == 0 or np.all(np.abs(np.log(np.maximum(now, 1e-300) / np.maximum(self.scales, 1e-300)))
                                   <= np.log(RESCALE)):
            return self
        vals = dict(zip(self.bvp.p_names, map(float, pvec)))
        vals = {k: v for k, v in vals.items() if k in self.model.parameters}
        snapped = {k: _snapped(v) for k, v in vals.items()}
        key = ("values",) + tuple(sorted(snapped.items()))
        if key not in self._family:
            try:
                scene = self.scene.with_values(snapped)
            except SceneError:  # a rounded value outside the format's domain: the values themselves
                scene = self.scene.with_values(vals)
            ps = self.problem_spec
            self._family[key] = Problem(scene, mesh=self._mesh_arg, parameters=ps.parameters,
                                        local=dict(ps.local), family=self._family, start=type(self.start))
            log.info("parameters far from the NLP's scales: rebuilt at %s", snapped)
        return self._family[key]

    def _converted(self, guess, target: "Problem"):
        """`guess` for target's NLP: a result of another build of the family (other scales)
        becomes the same physical point in target's scaling; anything else is unchanged."""
        raw: dict | None = getattr(guess, "raw", None)
        if raw is None:
            return guess
        tag = raw.get("scales")
        if tag is None or np.array_equal(np.asarray(tag, float), target.scales):
            return guess
        src = self._family.get(tuple(np.asarray(tag, float)))
        if src is None or np.size(raw["x"]) != target.solver.tr.nv:
            return trajectory_guess(guess) if guess.trajectory is not None else None  # None: cold
        tr = target.solver.tr
        x = tr.pack(*src.solver.tr.unpack(np.asarray(raw["x"], float)))
        return primal_guess(x, tr.nv, tr.ng)

    def adopt(self, solver: Solver) -> None:
        """Solve from now on with `solver` (the same NLP on a refined mesh: strategy/refine.py);
        the halving estimate's solver belonged to the old mesh."""
        self.solver, self._fine = solver, None

    def solve_all(self, p: Mapping[str, float] | None = None, **settings: float) -> tuple[list, dict]:
        """Every equilibrium at parameters p that the deflated search reaches (strategy/deflation.py:
        deflated Newton on this NLP, the load path under loads), lowest energy first, and the
        search's report (starts, failures, budgets: deflation cannot prove that none is left).
        settings: solve.deflation keys (max_branches, max_starts, power, shift, load_steps, modes)."""
        conf = DeflationSettings.of(self, **settings)
        branches, report = solve_all(self, p, conf)
        return branches, report.to_dict(conf)

    def solve_scene_settings(self) -> SolveResult:
        """Solve as the scene's solve block asks (strategy/settings.py solve_as_asked)."""
        return solve_as_asked(self)

    def finish(self, res: SolveResult) -> SolveResult:
        """Attach model, effects, parameter values and the model's summary to a result of this
        problem's solver, e.g. a point solved by a driver's related NLP (pseudo-arclength sweeps)."""
        return self._finish(res)

    def _finish(self, res: SolveResult) -> SolveResult:
        """A new result with the model, its effects (labels of the typed Effects), parameter values
        and summary; the status stays the solver's classification (result.classify)."""
        if res.raw is not None:  # which scaling its NLP vector is in (_converted)
            res = res.replace(raw={**res.raw, "scales": self.scales})
        res = res.replace(model=self.scene.model, effects=self.model.effects.labels(), view=ResultView(self),
                          parameters=dict(zip(self.bvp.p_names, map(float, res.p if res.p is not None else []))))
        if res.trajectory is not None and np.isfinite(res.max_residual):
            try:
                summary = self.model.summary(res)
            except Exception as exc:  # a summary must never hide the solve status
                log.warning("summary failed: %s", exc)
                summary = {}
            res = res.replace(summary=summary)
        res = physical_check(self.model, res, self.spec.balance)  # issue 17: finite, balancing the loads
        if res.success and self.model.data["solve"]["stability"] == "on":  # (scene.data copies)
            res = self.assess_stability(res)
        return res

    def assess_stability(self, res: SolveResult, keep_modes: bool = False) -> SolveResult:
        """`res` with the stability block (birod_ocp.stability) of a successful result of this
        problem's solver (a new result: results are frozen); an unstable equilibrium keeps success
        but says so in its message."""
        if res.raw is None or np.size(res.raw["x"]) != self.solver.tr.nv:
            return res
        st = assess(self.solver, res, nonconservative=getattr(self.model, "nonconservative", ()),
                              keep_modes=keep_modes)
        summary = dict(res.summary)
        if st.get("index") is not None:  # compact, so sweep tables get an index column
            lam = st["lowest_eigenvalues"]
            summary["stability"] = {"index": st["index"], "lowest_eigenvalue": lam[0] if lam else float("nan")}
        return res.replace(stability=st, message=res.message + stability_message(st), summary=summary)

    def _repr_html_(self) -> str:
        """A short HTML summary for notebooks (post/notebook.problem_html)."""
        return problem_html(self)

    def modes(self, res: SolveResult, count: int = 10) -> ModesReport:
        """The `count` lowest natural frequencies and mode shapes of the successful result `res` of
        this problem's solver (birod_ocp.stability.modes; the scene gives rods.<r>.density or
        line_density, else stability.inertia.NoInertia; a count out of range: ModesError)."""
        return vibration_modes(self, res, count)

    def samples(self, res: SolveResult, m: int) -> dict:
        """Arc-length samples of every state and output (for solution.npz)."""
        sigma = np.linspace(0.0, 1.0, m)
        out = {"sigma": sigma}
        out.update(sample_outputs(self.model, res, sigma))
        return out


@dataclass(frozen=True)
class ProblemSpec:
    """A Problem as plain, picklable data (scene, NLP parameter key paths, mesh): what a process
    pool or a Dask worker receives to build the same NLP once and re-solve it.

    >>> spec = Problem(scene, parameters=["attachment.distance"]).problem_spec
    >>> prob = pickle.loads(pickle.dumps(spec)).build()"""

    scene: Scene
    parameters: tuple = ()
    mesh: tuple | None = None
    local: tuple = ()  # ((local parameter, (its segment parameters, ...)), ...)

    def build(self) -> "Problem":
        return Problem(self.scene, mesh=None if self.mesh is None else np.asarray(self.mesh, float),
                       parameters=self.parameters, local=dict(self.local))


def solve_scene(scene: Scene) -> tuple[Problem, SolveResult]:
    """Build the scene's Problem and solve it as its solve block asks (strategy/settings.py)."""
    prob = Problem(scene)
    return prob, solve_as_asked(prob)
