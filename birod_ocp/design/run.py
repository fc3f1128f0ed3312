"""Running a design (the package doc): which growth, material or intrinsic shape gives the birod I
want? The scene's ``design:`` block (spec.py) names the variables, the objective and the
constraints; the equilibrium NLP with the design variables as unknowns is solved by IPOPT
(nlp.py), from every start of a multistart, and each optimum is verified by a forward solve.

    from birod_ocp.design import design
    res = design(scene)                 # DesignResult
    res.success, res.status, res.values, res.objective, res.optima, res.designed_yaml()
"""
from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import yaml

from ..post.notebook import design_html
from ..problem import Problem
from ..result import jsonable
from ..scene.loader import build_scene
from ..scene.parameters import TIME, document_path, parse_keypath, set_value
from ..words import plural
from .nlp import DesignNLP, DesignRun
from .profiles import rewrite_document
from .spec import DesignSpec, parse_design

if TYPE_CHECKING:
    from ..scene.loader import Scene

__all__ = ["design", "design_problem", "DesignResult", "DesignRun", "parse_design"]
DISTINCT = 1e-5  # two optima are the same if every value agrees to this relative difference


@dataclass
class DesignResult:
    status: str
    success: bool
    message: str
    best: DesignRun | None
    runs: list[DesignRun]
    optima: list[DesignRun]
    nlp: dict[str, int]
    timing: dict[str, float]
    problem: Problem | None = field(repr=False, default=None)
    document: dict = field(repr=False, default_factory=dict)
    spec: DesignSpec | None = field(repr=False, default=None)
    targets: dict = field(repr=False, default_factory=dict)  # {term key path: its targets} (DesignNLP.compared)

    @property
    def values(self) -> dict:
        return dict(self.best.values) if self.best else {}

    @property
    def objective(self) -> float:
        return self.best.objective if self.best else float("nan")

    def designed_document(self, run: DesignRun | None = None) -> dict:
        """The scene document with the design values written in (design block removed): `birod
        solve` on it reproduces the designed equilibrium (the design's verification solves it)."""
        run = run or self.best
        return designed_document(self.document, run.values if run else {})

    def designed_yaml(self, run: DesignRun | None = None) -> str:
        return yaml.safe_dump(self.designed_document(run), sort_keys=False, default_flow_style=None)

    def _repr_html_(self) -> str:
        """A short HTML summary for notebooks (post/notebook.design_html)."""
        return design_html(self)

    def to_dict(self) -> dict:
        return jsonable({"status": self.status, "success": self.success, "message": self.message,
                          "values": self.values, "objective": self.objective,
                          "best": self.best.to_dict() if self.best else None,
                          "optima": [r.to_dict() for r in self.optima],
                          "runs": [{"start": r.start, "status": r.status, "objective": r.objective,
                                    "values": r.values, "iterations": r.iterations} for r in self.runs],
                          "nlp": self.nlp, "timing": self.timing,
                          "settings": self.spec.raw if self.spec else {}})


def designed_document(document: dict, values: dict) -> dict:
    """designed.yaml's document: `document` (profiles written as expressions, rewrite_document)
    with the design `values` written in as numbers and the design block removed."""
    doc = copy.deepcopy(document)
    doc.pop("design", None)
    symbols = {k for k, v in (doc.get("parameters") or {}).items() if v is not None}
    for name, value in values.items():
        set_value(doc, parse_keypath(document_path(name, symbols)), float(value))
    return doc


def _distinct(runs) -> list:
    out: list[DesignRun] = []
    for r in sorted(runs, key=lambda r: r.objective):
        same = lambda o: all(abs(r.values[k] - o.values[k])
                             <= DISTINCT * max(abs(r.values[k]), abs(o.values[k]), 1e-300) for k in r.values)
        if not any(same(o) for o in out):
            out.append(r)
    return out


def design_problem(scene: Scene, spec: DesignSpec) -> tuple:
    """(designed.yaml's document, the Problem with the design variables as NLP parameters,
    fail(key, expected, found, hint) raising a SceneError at design.<key>, cold_build(values) ->
    (Problem, SolveResult) of designed.yaml at the values: the verification's)."""
    doc, _ = rewrite_document(scene.raw, spec.variables)             # designed.yaml's form
    nlp_doc, local = rewrite_document(scene.raw, spec.variables, local=True)
    dscene = build_scene(nlp_doc, scene.source, dict(scene._lines), (), scene.promote)
    symbols = dscene.data["parameters"]["symbols"]
    keys = [n for v in spec.variables if not v.segments for n in v.names if n != "t" and n not in symbols]
    prob = Problem(dscene, parameters=keys, local=local)

    def fail(key, expected, found, hint=None):
        raise scene.error(f"design.{key}", expected, found, hint)

    for v in spec.variables:
        if TIME in v.names and TIME not in prob.parameter_names:
            fail(f"variables.{v.key}", "a value the physics depends on", "growth.time, but no expression of the "
                 "scene uses t (give a growth stretch in t or a thermal growth)")
    def cold_build(values):  # what `birod solve designed.yaml` builds and solves (the verification)
        cold = Problem(build_scene(designed_document(doc, values), scene.source, dict(scene._lines)))
        return cold, cold.solve()

    return doc, prob, fail, cold_build


def design(scene: Scene, *, starts: int | None = None, seed: int | None = None, hessian: str | None = None,
           progress: Callable[[int, DesignRun], object] | None = None) -> DesignResult:
    """Run the scene's design (see the module doc); `progress(k, run)` after each start."""
    t0 = time.perf_counter()
    spec = parse_design(scene, {"starts": starts, "seed": seed, "hessian": hessian})
    doc, prob, fail, cold_build = design_problem(scene, spec)
    dn = DesignNLP(prob, spec, fail, cold_build)
    rng = np.random.default_rng(spec.seed)
    runs = []
    for k in range(spec.starts):
        run = dn.run(dn.start_values(k, rng))
        runs.append(run)
        if progress is not None:
            progress(k, run)
    good = [r for r in runs if r.success]
    close = [r for r in runs if r.status in ("target_unreachable", "infeasible") and np.isfinite(r.objective)]
    optima = _distinct(good) if good else _distinct(close)
    best = optima[0] if optima else (runs[0] if runs else None)
    if good:
        status, success = "success", True
        message = (f"{len(optima)} distinct local optim{'um' if len(optima) == 1 else 'a'} from "
                   f"{plural(spec.starts, 'start')}; best objective {optima[0].objective:.6g}. {optima[0].message}")
    else:
        status, success = (best.status if best else "no_start"), False
        message = (best.message if best else "no start") + f" ({plural(spec.starts, 'start')}, none succeeded.)"
    size = {"variables": int(dn.lbx.size), "constraints": int(dn.lbg.size), "equilibrium_rows": int(dn.n_eq),
            "design_rows": int(dn.n_design), "design_variables": int(dn.nq), "intervals": int(dn.tr.N)}
    timing = {"build_s": dn.build_s + prob.solver.build_s, "wall_s": time.perf_counter() - t0,
              "ipopt_s": float(sum(r.solve_s for r in runs))}
    return DesignResult(status, success, message, best, runs, optima, size, timing, prob, doc, spec, dn.compared)
