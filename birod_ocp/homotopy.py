"""Homotopy from an easier scene when a cold solve fails (issue 6, item 4): the tool, not the
user, reaches stiffness contrasts E+/E- of 1e+-6 and large loads. Under large loads (load number
F L^2/K, M L/K, ... above LOAD_CONTINUATION) a cold solve is a load continuation from the start,
in bounded load steps: the answer is the equilibrium reached by loading (solve_by_load_continuation).

Scenes on the way, S(lam_k, lam_f), both lambdas in [0, 1], are the real scene with

* plus-rod moduli interpolated geometrically from the minus rod's typical values,
  k+(lam_k) = k+ (k-/k+)^(1 - lam_k), for stretch EA, bend, bend2, twist (and the ratios, so
  that (EI)2 and muJ follow), the coupling C (by sqrt(r_EA r_EI), which keeps C^2 < EA EI),
  the tension-law mu, or the material's moduli (``youngs_modulus``, ``shear_modulus``);
* applied loads (end forces and moments, distributed force and moment) times lam_f.

Positions, angles, growth and intrinsic curvature are never changed.  The path is S(0, 0) from
its model's own guess, then lam_k: 0 -> 1 at lam_f = 0, then lam_f: 0 -> 1 (a phase is skipped
when it has nothing to vary).  Each scene is built with ``Scene.with_overrides`` on the real
problem's mesh and started from the previous trajectory (physical values, matched by name:
scales may depend on the stiffnesses) with at most STEP_MAX_ITER solver iterations.  A failed
step is halved; a step that needed few iterations grows x2.  The last solve is the real problem's own solver, judged by its honest
success check.  Options: ``solve.homotopy`` (mode auto | off, max_steps, min_step).
"""
from __future__ import annotations

import json
import logging
import math
import time

import numpy as np

from .colloc.bvp import Guess
from .errors import SceneError

__all__ = ["ScenePath", "solve_by_homotopy", "guess_from"]
log = logging.getLogger(__name__)

MODULI = ("stretch", "bend", "bend2", "twist")
FIRST_STEP = 0.25
LOAD_STEP = 3.0         # largest load increment per step, in units of the load number (K / L^2 ...)
LOAD_CONTINUATION = 5.0  # load number above which a cold solve follows the loads from 0 (below)
EASY_ITERATIONS = 8     # a step this cheap doubles the next one
STEP_MAX_ITER = 60      # a continuation step needing more is too long: halve it instead


# ----------------------------------------------------------------------------- scene path
def _typical(expr, length: float, t: float) -> float | None:
    """Geometric mean of |expr| on the rod at growth time t (expr > 0 there: validated)."""
    if expr is None:
        return None
    with np.errstate(all="ignore"):
        v = np.abs(np.broadcast_to(expr.evaluate(s0=np.linspace(0.0, length, 33), t=t), (33,)))
    return float(np.exp(np.mean(np.log(v)))) if np.all(np.isfinite(v)) and np.all(v > 0) else None


def _ratio(m, p) -> float:
    return m / p if m is not None and p is not None and math.isfinite(m / p) else 1.0


def _scaled(value, f: float):
    """A raw scene value (number, expression string or list of them) times f."""
    if f == 1.0:
        return value
    if isinstance(value, list):
        return [_scaled(v, f) for v in value]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value) * f
    if isinstance(value, str):
        return f"({value})*{f!r}"
    return value  # None (e.g. a reference position): nothing to scale


def _yaml(value) -> str:
    """One override value as YAML flow text (JSON is YAML)."""
    return json.dumps(value)


class ScenePath:
    """The scenes S(lam_k, lam_f) between an easy scene and `scene` (see the module docstring).

    ``moduli``: {override key path: (raw value, minus/plus ratio)}; ``loads``: {key path: raw
    value}; ``phases``: the non-trivial ones among ('stiffness', 'loads')."""

    def __init__(self, scene):
        self.scene, raw, data = scene, scene.raw, scene.data
        self.moduli = self._moduli(raw["rods"]["plus"], data["rods"], data["growth"]["time"])
        self.loads = self._loads(raw)
        self.phases = tuple(n for n, v in (("stiffness", self.moduli), ("loads", self.loads)) if v)

    @staticmethod
    def _moduli(plus_raw: dict, rods: dict, t: float) -> dict:
        typ = {side: {k: _typical(rods[side]["stiffness"][k], rods[side]["length"], t) for k in MODULI}
               for side in ("minus", "plus")}
        r = {k: _ratio(typ["minus"][k], typ["plus"][k]) for k in MODULI}
        out = {}
        st = plus_raw.get("stiffness")
        if isinstance(st, dict):
            per_key = dict(r, coupling=math.sqrt(r["stretch"] * r["bend"]),
                           bend_ratio=r["bend2"] / r["bend"], twist_ratio=r["twist"] / r["bend"])
            out.update({f"rods.plus.stiffness.{k}": (v, per_key[k]) for k, v in st.items() if k in per_key})
        mat = plus_raw.get("material")
        if isinstance(mat, dict):
            f = r["bend"] if r["bend"] != 1.0 else r["stretch"]
            out.update({f"rods.plus.material.{k}": (mat[k], f) for k in ("youngs_modulus", "shear_modulus")
                        if k in mat})
        law = plus_raw.get("tension_law")
        if isinstance(law, dict):
            (kind, params), = law.items()
            if isinstance(params, dict) and "mu" in params:
                lm, lp = rods["minus"]["tension_law"], rods["plus"]["tension_law"]
                mu_m = lm["mu"] if lm["mu"] is not None else rods["minus"]["stiffness"]["stretch"]
                mu_m = _typical(mu_m, rods["minus"]["length"], t)
                if lm["mu"] is None and mu_m is not None:
                    mu_m /= 3.0  # a linear minus law: small-strain modulus EA = 3 mu
                out[f"rods.plus.tension_law.{kind}.mu"] = (
                    params["mu"], _ratio(mu_m, _typical(lp["mu"], rods["plus"]["length"], t)))
        return {k: v for k, v in out.items() if v[1] != 1.0}

    @staticmethod
    def _loads(raw: dict) -> dict:
        out = {}
        for key in ("force", "moment"):
            if isinstance(raw.get("loads"), dict) and raw["loads"].get(key) is not None:
                out[f"loads.{key}"] = raw["loads"][key]
        bnd = raw.get("boundary")
        for end in ("start", "end"):
            spec = bnd.get(end) if isinstance(bnd, dict) else None
            if isinstance(spec, dict):
                out.update({f"boundary.{end}.{k}": spec[k] for k in ("force", "moment") if spec.get(k) is not None})
        return {k: v for k, v in out.items() if _scaled(v, 0.0) != v}

    def overrides(self, lam_k: float, lam_f: float) -> list[str]:
        ov = [f"{k}={_yaml(_scaled(v, r ** (1.0 - lam_k)))}" for k, (v, r) in self.moduli.items()]
        return ov + [f"{k}={_yaml(_scaled(v, lam_f))}" for k, v in self.loads.items()]

    def scene_at(self, lam_k: float, lam_f: float, max_iter: int | None = None):
        extra = [] if max_iter is None else [f"solve.max_iter={max_iter}"]
        return self.scene.with_overrides(self.overrides(lam_k, lam_f) + extra)


# ----------------------------------------------------------------------------- guesses
def guess_from(res, bvp, default: Guess) -> Guess:
    """A Guess for `bvp` from a solved result's trajectory (physical values), unknowns matched
    by name; unknowns the result does not have come from `default`."""
    tr = res.trajectory

    def rows(names_from, values, names_to, spec):
        def fn(s):
            v, d = values(s), Guess.sample(spec, s, len(names_to))
            out = [v[names_from.index(n)] if n in names_from else d[i] for i, n in enumerate(names_to)]
            return np.vstack(out) if out else np.zeros((0, np.size(s)))
        return fn

    dw = np.broadcast_to(np.asarray(default.w, float), (bvp.nw,)) if bvp.nw else np.zeros(0)
    w = np.array([tr.w[tr.w_names.index(n)] if n in tr.w_names else dw[i] for i, n in enumerate(bvp.w_names)])
    return Guess(x=rows(tr.x_names, tr.x, bvp.x_names, default.x), z=rows(tr.z_names, tr.z, bvp.z_names, default.z),
                 w=w)


# ----------------------------------------------------------------------------- the driver
class _Walk:
    """Solves along the path, counting steps against the budget and recording each."""

    def __init__(self, problem, p, opts):
        self.problem, self.opts = problem, opts
        self.values = dict(zip(problem.bvp.p_names, problem.parameters(p)))
        self.path = ScenePath(problem.scene)
        self.mesh = problem.solver.tr.mesh
        self.record = {"steps": 0, "succeeded": False, "phases": list(self.path.phases), "path": [],
                       "iterations": 0}

    def solve(self, lam_k, lam_f, prev):
        if self.record["steps"] >= self.opts["max_steps"]:
            raise _Stop(f"solve.homotopy.max_steps = {self.opts['max_steps']} reached")
        final = lam_k == 1.0 and lam_f == 1.0
        cap = None if prev is None else min(STEP_MAX_ITER, self.problem.scene.data["solve"]["max_iter"])
        try:
            prob = self.problem if final else type(self.problem)(self.path.scene_at(lam_k, lam_f, cap),
                                                                  mesh=self.mesh)
        except (SceneError, ValueError) as exc:  # e.g. a continued scene outside the schema
            raise _Stop(f"the scene at stiffness lambda {lam_k:g}, loads lambda {lam_f:g} is not valid: {exc}")
        guess = prob.model.guess() if prev is None else guess_from(prev, prob.bvp, prob.model.guess())
        p = prob.parameters({n: v for n, v in self.values.items() if n in prob.bvp.p_names})
        res = prob.solver.solve(p, guess)
        self.record["steps"] += 1
        self.record["iterations"] += max(res.iterations, 0)
        self.record["path"].append({"stiffness": lam_k, "loads": lam_f, "status": res.status,
                                    "iterations": res.iterations})
        log.info("homotopy step %d: stiffness %.4g, loads %.4g: %s in %d iterations", self.record["steps"],
                 lam_k, lam_f, res.status, res.iterations)
        return res

    def march(self, phase, lam, prev, h_max=1.0):
        """lam[phase]: 0 -> 1 from the solved `prev` in steps <= h_max; the result at lam = 1."""
        at, h = 0.0, min(FIRST_STEP, h_max)
        while at < 1.0:
            h = min(h, h_max)
            target = min(1.0, at + h)
            lam_try = dict(lam, **{phase: target})
            res = self.solve(lam_try["stiffness"], lam_try["loads"], prev)
            if res.success:
                at, prev = target, res
                h = min(1.0, 2 * h) if res.iterations <= EASY_ITERATIONS else h
                continue
            h /= 2
            if h < self.opts["min_step"]:
                raise _Stop(f"the {phase} step fell below solve.homotopy.min_step = {self.opts['min_step']:g} "
                            f"at {phase} lambda = {at:.4g} ({res.status})")
        return prev


class _Stop(Exception):
    pass


def solve_by_load_continuation(problem, p, load_number: float):
    """A cold solve under large loads (load number > LOAD_CONTINUATION): the birod is loaded
    quasi-statically, the load growing by at most LOAD_STEP load units per step (after the
    stiffness phase, if any), so the result is the equilibrium reached by loading it from the
    unloaded state -- a direct start from the unloaded shape can converge to another equilibrium
    of the same equations (measured: a looped cantilever at F L^2/K = 28, end angle 3.65 rad
    instead of -1.54). Returns (result, record), or (None, record) if the continuation failed
    (the caller then solves directly and attaches the record)."""
    budget = problem.scene.data["solve"]["homotopy"]["max_steps"]
    h = min(1.0, max(LOAD_STEP / load_number, 1.0 / max(4, budget - 8)))  # keep within the budget
    out = _run(problem, p, None, h_loads=h)
    why = f"load continuation: load number {load_number:.3g} > {LOAD_CONTINUATION:g}"
    if isinstance(out, tuple):
        out[1]["reason"] = f"{why}; it failed: {out[1].get('reason', 'a step did not converge')}"
        return None, out[1]
    out = out.replace(homotopy={**out.homotopy, "reason": why})
    return out, out.homotopy


def solve_by_homotopy(problem, p, direct):
    """Retry a failed cold solve `direct` of `problem` at parameters `p` (dict or None) by
    continuation; returns the real problem's result (``.homotopy`` records the path) or, if the
    continuation fails too, `direct` with the attempt recorded and explained in its message."""
    return _run(problem, p, direct)


def _run(problem, p, direct, h_loads=1.0):
    t0 = time.perf_counter()
    walk = _Walk(problem, p, problem.scene.data["solve"]["homotopy"])
    rec = walk.record
    if not walk.path.phases:
        rec["reason"] = "nothing to continue: the plus rod's moduli equal the minus rod's and there are no loads"
        return direct.replace(homotopy=rec)
    lam = {"stiffness": 0.0 if "stiffness" in walk.path.phases else 1.0,
           "loads": 0.0 if "loads" in walk.path.phases else 1.0}
    try:
        prev = walk.solve(lam["stiffness"], lam["loads"], None)
        if not prev.success:
            raise _Stop(f"the easiest scene (stiffness lambda {lam['stiffness']:g}, loads lambda "
                        f"{lam['loads']:g}) did not solve either ({prev.status})")
        for phase in walk.path.phases:
            prev = walk.march(phase, lam, prev, h_loads if phase == "loads" else 1.0)
            lam[phase] = 1.0
        res = prev
    except _Stop as stop:
        rec["reason"] = str(stop)
        res = None
    rec["time_s"] = time.perf_counter() - t0
    phases = " then ".join(walk.path.phases)
    if res is None or not res.success:
        if direct is None:
            return None, rec       # load continuation failed: the caller solves directly
        return direct.replace(homotopy=rec, message=direct.message + (
            f" A homotopy from an easier scene ({phases}) failed too: {rec['reason']}. Try a finer "
            "mesh, or a sweep from a scene that solves."))
    rec["succeeded"] = True
    how = (f"loading quasi-statically ({phases}) in {rec['steps']} solves from the unloaded birod (load number "
           f"above {LOAD_CONTINUATION:g})" if direct is None else
           f"({phases}) in {rec['steps']} solves after the direct start failed ({direct.status})")
    return res.replace(homotopy=rec, timing={**res.timing, "homotopy_s": rec["time_s"]},
                       message=res.message + f" Reached by homotopy, {how}.")
