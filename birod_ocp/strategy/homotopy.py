"""Homotopy from an easier problem when a cold solve fails (issue 6, item 4): the tool, not the
user, reaches stiffness contrasts E+/E- of 1e+-6 and large loads. Under large loads (load number
F L^2/K, M L/K, ... above LOAD_CONTINUATION) a cold solve is a load continuation from the start,
in bounded load steps: the answer is the equilibrium reached by loading (solve_by_load_continuation).

The homotopy is continuation in two NLP parameters of the scene's own equations (issue 11,
item 3): the scene's data is rewritten once (homotopy_scene) with

* plus-rod moduli interpolated geometrically towards the minus rod's typical values,
  k+(lam_k) = k+ (k-/k+)^(1 - lam_k), for stretch EA, bend, bend2 and twist (each by its own
  ratio), the coupling C (by sqrt(r_EA r_EI), which keeps C^2 < EA EI) and the tension-law mu;
* applied loads (end forces and moments, distributed force and moment) times lam_f,

where lam_k = ``homotopy.stiffness`` and lam_f = ``homotopy.loads`` are NLP parameters (scene
value 1, where the equations are exactly the scene's). Positions, angles, growth and intrinsic
curvature are never changed. That NLP is built once; the path lam_k: 0 -> 1 at lam_f = 0, then
lam_f: 0 -> 1 (a phase is skipped when it has nothing to vary) is walked by the sweep's natural
continuation stepper (continuation/natural.py, through the Stepper interface: secant predictor,
a failed step halved down to ``min_step``, a step that needed few iterations grown x2), each
solve capped at STEP_MAX_ITER solver iterations, at most ``max_steps`` solves. The end point
(1, 1) is re-solved by the real problem's own solver from there and judged by its honest success
check.
Options: ``solve.homotopy`` (mode auto | off, max_steps, min_step).
"""
from __future__ import annotations

import dataclasses
import logging
import math
import time

import numpy as np

from ..continuation.control import StepControl
from ..continuation.path import ParameterPath
from ..continuation.registry import stepper
from ..continuation.stepper import Walk
from ..expr import Expr, constant, parameter
from ..result import warm_guess
from ..scene.rods import MODULI

__all__ = ["homotopy_scene", "homotopy_problem", "solve_by_homotopy", "solve_by_load_continuation", "LAMBDA"]
log = logging.getLogger(__name__)

LAMBDA = {"stiffness": "homotopy.stiffness", "loads": "homotopy.loads"}  # the two NLP parameters
FIRST_STEP = 0.25
LOAD_STEP = 3.0         # largest load increment per step, in units of the load number (K / L^2 ...)
LOAD_CONTINUATION = 5.0  # load number above which a cold solve follows the loads from 0 (below)
EASY_ITERATIONS = 8     # a step this cheap doubles the next one
STEP_MAX_ITER = 60      # a continuation step needing more is too long: halve it instead


# ----------------------------------------------------------------------------- the rewritten scene
def _typical(expr, length: float, t: float) -> float | None:
    """Geometric mean of |expr| on the rod at growth time t (expr > 0 there: validated)."""
    if expr is None:
        return None
    with np.errstate(all="ignore"):
        v = np.abs(np.broadcast_to(expr.evaluate(s0=np.linspace(0.0, length, 33), t=t), (33,)))
    return float(np.exp(np.mean(np.log(v)))) if np.all(np.isfinite(v)) and np.all(v > 0) else None


def _ratio(m, p) -> float:
    return m / p if m is not None and p is not None and math.isfinite(m / p) else 1.0


def moduli_ratios(rods: dict, t: float) -> dict:
    """{plus-rod modulus: k-/k+ of the typical values} for the moduli the scene has, without the
    ones already equal (ratio 1). Keys: stiffness names and 'mu' (tension law)."""
    typ = {side: {k: _typical(rods[side]["stiffness"][k], rods[side]["length"], t) for k in MODULI}
           for side in ("minus", "plus")}
    r = {k: _ratio(typ["minus"][k], typ["plus"][k]) for k in MODULI}
    r["coupling"] = math.sqrt(r["stretch"] * r["bend"])
    lm, lp = rods["minus"]["tension_law"], rods["plus"]["tension_law"]
    if lp["mu"] is not None:
        mu_m = lm["mu"] if lm["mu"] is not None else rods["minus"]["stiffness"]["stretch"]
        mu_m = _typical(mu_m, rods["minus"]["length"], t)
        if lm["mu"] is None and mu_m is not None:
            mu_m /= 3.0  # a linear minus law: small-strain modulus EA = 3 mu
        r["mu"] = _ratio(mu_m, _typical(lp["mu"], rods["plus"]["length"], t))
    have = {k for k, v in rods["plus"]["stiffness"].items() if v is not None}
    have |= {"mu"} if lp["mu"] is not None else set()
    return {k: v for k, v in r.items() if k in have and v != 1.0}


def _times(value, lam: Expr):
    """A load (number, Expr or list) times lam; zeros stay zeros (nothing to continue)."""
    if isinstance(value, (list, tuple)):
        return [_times(v, lam) for v in value]
    if value is None or (not isinstance(value, Expr) and float(value) == 0.0):
        return value
    return lam * value


def homotopy_scene(scene):
    """(scene', phases): `scene` with its plus-rod moduli and loads written as functions of the NLP
    parameters LAMBDA (scene value 1 = the scene's own equations), and the non-trivial phases
    among ('stiffness', 'loads')."""
    data = scene.data
    lam_k, lam_f = (parameter(LAMBDA[n], 1.0) for n in ("stiffness", "loads"))
    ratios = moduli_ratios(data["rods"], data["growth"]["time"])
    plus = data["rods"]["plus"]
    for key, r in ratios.items():
        factor = constant(r) ** (1 - lam_k)  # k+(lam) = k+ (k-/k+)^(1 - lam)
        if key == "mu":
            plus["tension_law"]["mu"] = plus["tension_law"]["mu"] * factor
        else:
            plus["stiffness"][key] = plus["stiffness"][key] * factor
    loaded = False
    for key in ("force", "moment"):
        if data["loads"].get(key) is not None:
            data["loads"][key] = _times(data["loads"][key], lam_f)
            loaded = True
    for end in ("start", "end"):
        bc = data["boundary"].get(end) or {}
        for key in ("force", "moment"):
            if bc.get(key) is not None and np.any(np.asarray([v if isinstance(v, Expr) else float(v) != 0.0
                                                              for v in np.atleast_1d(np.asarray(bc[key], object))])):
                bc[key] = _times(bc[key], lam_f)
                loaded = True
    phases = tuple(n for n, on in (("stiffness", bool(ratios)), ("loads", loaded)) if on)
    data["parameters"]["symbols"].update({LAMBDA[n]: 1.0 for n in phases})
    return dataclasses.replace(scene, _data=data), phases


# ----------------------------------------------------------------------------- the walk
class _Stop(Exception):
    pass


class _LambdaPath(ParameterPath):
    """One homotopy parameter as the continuation parameter of the homotopy NLP (a ParameterPath
    whose other parameters are held); every solve is the walk's, recorded and counted."""

    def __init__(self, walk, phase: str, held: dict):
        super().__init__(walk.hprob, LAMBDA[phase])
        self.walk, self.phase, self.held = walk, phase, held

    def p_vector(self, lam: float) -> np.ndarray:
        return self.problem.parameters({**self.held, self.name: float(lam)})

    def solve(self, lam: float, guess=None, finish: bool = True):
        lam_k = float(lam) if self.phase == "stiffness" else self.held.get(LAMBDA["stiffness"], 1.0)
        lam_f = float(lam) if self.phase == "loads" else self.held.get(LAMBDA["loads"], 1.0)
        return self.walk.solve(lam_k, lam_f, self.p_vector(lam), guess), self.problem


class _Walk:
    """Solves along the path on the homotopy NLP, counting solves against the budget."""

    def __init__(self, problem, p, built: tuple):
        self.problem, self.opts = problem, problem.scene.data["solve"]["homotopy"]
        self.hprob, self.phases = built
        self.values = dict(zip(problem.bvp.p_names, problem.parameters(p)))
        self.record = {"steps": 0, "succeeded": False, "phases": list(self.phases), "path": [], "iterations": 0}

    def solve(self, lam_k, lam_f, pvec, guess):
        if self.record["steps"] >= self.opts["max_steps"]:
            raise _Stop(f"solve.homotopy.max_steps = {self.opts['max_steps']} reached")
        res = self.hprob.solver.solve(pvec, guess)
        self.record["steps"] += 1
        self.record["iterations"] += max(res.iterations, 0)
        self.record["path"].append({"stiffness": lam_k, "loads": lam_f, "status": res.status,
                                    "iterations": res.iterations})
        log.info("homotopy step %d: stiffness %.4g, loads %.4g: %s in %d iterations", self.record["steps"],
                 lam_k, lam_f, res.status, res.iterations)
        return res

    def first(self, lam: dict):
        """The easiest problem from the model's own guess."""
        held = {**self.values, **{LAMBDA[n]: v for n, v in lam.items() if n in self.phases}}
        pvec = self.hprob.parameters(held)
        return self.solve(lam["stiffness"], lam["loads"], pvec, self.hprob.model.guess())

    def march(self, phase: str, lam: dict, prev, h_max: float = 1.0):
        """lam[phase]: 0 -> 1 from the solved `prev` by natural continuation; the raw point at 1."""
        held = {**self.values, **{LAMBDA[n]: v for n, v in lam.items() if n != phase and n in self.phases}}
        path = _LambdaPath(self, phase, held)
        first = min(FIRST_STEP, h_max)
        ctl = StepControl(first=first, max_step=h_max, min_step=self.opts["min_step"], span=1.0,
                          grow_iter=EASY_ITERATIONS, shrink_iter=STEP_MAX_ITER + 1, grow=2.0,
                          max_change=np.inf, guard_min=0.0)
        walk = Walk(path, ctl, targets=(1.0,))  # towards lam = 1, no event detection, no tangent
        natural = stepper("natural")
        cur = natural.begin(walk, prev)
        while not cur.done:
            out = natural.step(walk, cur)  # secant predictor, no Jacobian
            if out.failure:
                last = self.record["path"][-1]["status"] if self.record["path"] else "not run"
                raise _Stop(f"the {phase} step fell below solve.homotopy.min_step = {self.opts['min_step']:g} "
                            f"at {phase} lambda = {cur.lam:.4g} ({last})")
            cur = out.cursor
            prev = out.accepted[-1].res
        return prev


def homotopy_problem(problem) -> tuple:
    """(the homotopy NLP of `problem`'s scene as a Problem like it, or None; its phases). The
    cold start that needs it builds it once and keeps it (strategy/cold.py ColdStart.homotopy)."""
    scene = problem.scene
    cap = min(STEP_MAX_ITER, scene.data["solve"]["max_iter"])
    hscene, phases = homotopy_scene(scene.with_values({"solve.max_iter": cap}))
    return (type(problem)(hscene, mesh=problem.solver.tr.mesh) if phases else None), phases


def solve_by_load_continuation(problem, p, load_number: float, built: tuple | None = None):
    """A cold solve under large loads (load number > LOAD_CONTINUATION): the birod is loaded
    quasi-statically, the load growing by at most LOAD_STEP load units per step (after the
    stiffness phase, if any), so the result is the equilibrium reached by loading it from the
    unloaded state -- a direct start from the unloaded shape can converge to another equilibrium
    of the same equations (measured: a looped cantilever at F L^2/K = 28, end angle 3.65 rad
    instead of -1.54). Returns (result, record), or (None, record) if the continuation failed
    (the caller then solves directly and attaches the record). built: homotopy_problem(problem)
    if the caller keeps it (else built here)."""
    budget = problem.scene.data["solve"]["homotopy"]["max_steps"]
    h = min(1.0, max(LOAD_STEP / load_number, 1.0 / max(4, budget - 8)))  # keep within the budget
    res, rec = _run(problem, p, built, h_loads=h)
    rec["route"] = "load continuation"
    why = f"load continuation: load number {load_number:.3g} > {LOAD_CONTINUATION:g}"
    if res is None:
        rec["reason"] = f"{why}; it failed: {rec.get('reason', 'a step did not converge')}"
        return None, rec
    rec["reason"] = why
    return _reached(res, rec, f"loading quasi-statically ({' then '.join(rec['phases'])}) in {rec['steps']} solves "
                    f"from the unloaded birod (load number above {LOAD_CONTINUATION:g})"), rec


def solve_by_homotopy(problem, p, direct, built: tuple | None = None):
    """Retry a failed cold solve `direct` of `problem` at parameters `p` (dict or None) by
    continuation; returns the real problem's result (``.homotopy`` records the path) or, if the
    continuation fails too, `direct` with the attempt recorded and explained in its message.
    built: homotopy_problem(problem) if the caller keeps it (else built here)."""
    res, rec = _run(problem, p, built)
    rec["route"] = "homotopy"
    if res is None:
        if not rec["phases"]:
            return direct.replace(homotopy=rec)
        return direct.replace(homotopy=rec, message=direct.message + (
            f" A homotopy from an easier scene ({' then '.join(rec['phases'])}) failed too: {rec['reason']}. Try a "
            "finer mesh, or a sweep from a scene that solves."))
    return _reached(res, rec, f"({' then '.join(rec['phases'])}) in {rec['steps']} solves after the direct start "
                    f"failed ({direct.status})")


def _reached(res, rec, how: str):
    rec["succeeded"] = True
    return res.replace(homotopy=rec, timing={**res.timing, "homotopy_s": rec["time_s"]},
                       message=res.message + f" Reached by homotopy, {how}.")


def _run(problem, p, built: tuple | None, h_loads: float = 1.0):
    """(result of the real problem, record), or (None, record) when the continuation failed."""
    t0 = time.perf_counter()
    walk = _Walk(problem, p, built if built is not None else homotopy_problem(problem))
    rec = walk.record
    if not walk.phases:
        rec["reason"] = "nothing to continue: the plus rod's moduli equal the minus rod's and there are no loads"
        rec["time_s"] = time.perf_counter() - t0
        return None, rec
    lam = {n: 0.0 if n in walk.phases else 1.0 for n in ("stiffness", "loads")}
    res = None
    try:
        prev = walk.first(lam)
        if not prev.success:
            raise _Stop(f"the easiest scene (stiffness lambda {lam['stiffness']:g}, loads lambda "
                        f"{lam['loads']:g}) did not solve either ({prev.status})")
        for phase in walk.phases:
            prev = walk.march(phase, lam, prev, h_loads if phase == "loads" else 1.0)
            lam[phase] = 1.0
        # lam = (1, 1) is the scene's own NLP: the real problem's solver, from that point, decides
        res = problem.solver.solve(problem.parameters(p), warm_guess(prev.raw))
        rec["steps"] += 1
        rec["iterations"] += max(res.iterations, 0)
        rec["path"].append({"stiffness": 1.0, "loads": 1.0, "status": res.status, "iterations": res.iterations})
        if not res.success:
            raise _Stop(f"the scene's own solve from the end of the path failed ({res.status})")
    except _Stop as stop:
        rec["reason"] = str(stop)
        res = None
    rec["time_s"] = time.perf_counter() - t0
    return res, rec
