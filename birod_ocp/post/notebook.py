"""What a notebook shows: a short HTML summary (`_repr_html_`) of a Problem, a SolveResult, a
sweep, an atlas and a design, and the view through which a result reaches its samples.

    problem_html(problem)     scene, model, units, NLP sizes, parameters
    result_html(result, scene)   status, message, solver, sizes, residual, energy, stability, key numbers
    sweep_html(res), atlas_html(res), design_html(res)

Every text that comes from a scene or a solver (names, messages, keys) is escaped. Numbers carry
the units of post/units.py in the scene's `units:`. A `ResultView` is what Problem.finish attaches
to a result (SolveResult.view): the build that solved it, which samples its solution for
to_pandas / to_xarray (post/dataframes.py, the optional pandas / xarray).
"""
from __future__ import annotations

import html
from collections import Counter
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from . import dataframes
from .units import parameter_unit, quantity_unit

__all__ = ["ResultView", "summary_html", "number", "problem_html", "result_html", "sweep_html", "atlas_html",
           "design_html"]

KEY_NUMBERS = 10  # summary quantities shown in a result's HTML (the rest: result.summary)
SHOWN_ELSEWHERE = ("elastic_energy", "total_energy", "energy_components", "stability")
BOX = "border:1px solid #bbb;border-radius:4px;padding:4px 8px;display:inline-block;font-size:90%"
VERDICT = {True: ("#1a7f37", "ok"), False: ("#cf222e", "failed"), None: ("#57606a", "")}


def number(v: Any, unit: str = "") -> str:
    """`v` to 6 significant digits with its unit ('-' and '' print no unit); None -> 'n/a'."""
    if v is None:
        return "n/a"
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        text = str(int(v))
    else:
        text = f"{float(v):.6g}"
    return f"{text} {unit}" if unit not in ("", "-", "?") else text


def summary_html(kind: str, title: str, rows: Iterable[tuple[str, str]], ok: bool | None = None) -> str:
    """A small box: `kind` (e.g. 'SolveResult') and `title`, a verdict badge (ok True / False /
    None: none), then one table row per (label, text); every text escaped."""
    colour, word = VERDICT[ok]
    badge = f' <span style="color:{colour};font-weight:bold">{word}</span>' if word else ""
    body = "".join(f'<tr><th style="text-align:left;padding-right:1em">{html.escape(str(k))}</th>'
                   f'<td style="text-align:left">{html.escape(str(v))}</td></tr>' for k, v in rows)
    return (f'<div class="birod-summary" style="{BOX}"><div><b>{html.escape(kind)}</b> '
            f'{html.escape(title)}{badge}</div><table>{body}</table></div>')


def _lengths(units: Mapping[str, str] | None) -> tuple[str, str]:
    u = units or {}
    return u.get("length", "m"), u.get("force", "N")


def _quantity(key: str, value: Any, units: Mapping[str, str] | None) -> str | None:
    """A summary value as text with its unit: a number, a (min, max, mean) block, a short vector;
    None for anything else (tables, matrices, text)."""
    unit = quantity_unit(key, *_lengths(units))
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        return number(value, unit)
    if isinstance(value, Mapping) and {"min", "max", "mean"} <= set(value):
        return f"mean {number(value['mean'], unit)} (min {number(value['min'])}, max {number(value['max'])})"
    if isinstance(value, (list, tuple)) and 0 < len(value) <= 3 and all(
            isinstance(v, (int, float, np.integer, np.floating)) for v in value):
        return "(" + ", ".join(number(v) for v in value) + ")" + (f" {unit}" if unit not in ("-", "?") else "")
    return None


def _energy(result: Any, units: Mapping[str, str] | None) -> str | None:
    E = result.energy
    if not E:
        return None
    unit = quantity_unit("elastic_energy", *_lengths(units))
    s = result.summary or {}
    parts = [f"elastic {number(s['elastic_energy'], unit)}"] if "elastic_energy" in s else []
    parts += [f"total {number(s['total_energy'], unit)}"] if "total_energy" in s else []
    parts.append(f"components ({unit}) " + ", ".join(f"{k} {number(v)}" for k, v in E.items()))
    return "; ".join(parts)


def _stability(st: Mapping | None) -> str | None:
    if not st:
        return None
    if st.get("index") is None:
        return f"not assessed: {st.get('reason', 'no index')}"
    word = "marginal" if st.get("marginal") else "stable" if st.get("stable") else "unstable"
    lam = st.get("lowest_eigenvalues") or []
    low = f", lowest eigenvalue {number(lam[0])}" if lam else ""
    return f"index {int(st['index'])} ({word}){low}"


def result_html(result: Any, scene: Any = None) -> str:
    """The HTML summary of a SolveResult of `scene` (its name, `units:` and parameters' units;
    None: SI names, no parameter units)."""
    units = scene.data["units"] if scene is not None else None
    punit = (lambda k: parameter_unit(k, scene)) if scene is not None else (lambda k: "")
    nlp = result.nlp or {}
    solver = f"{result.method}, {int(result.iterations)} iteration{'s' * (int(result.iterations) != 1)}"
    if result.fallback:
        solver += f" (after Newton: {result.fallback.get('status', '?')})"
    if result.homotopy:
        solver += f"; homotopy {'succeeded' if result.homotopy.get('succeeded') else 'tried'}"
    rows = [("status", f"{result.status} (solver: {result.solver_status})"), ("message", result.message),
            ("model", result.model + (f" ({', '.join(result.effects)})" if result.effects else "")),
            ("solver", solver)]
    if nlp:
        rows.append(("NLP", f"{nlp.get('variables', '?')} variables, {nlp.get('constraints', '?')} constraints; "
                            f"{nlp.get('intervals', '?')} intervals of degree {nlp.get('degree', '?')} "
                            f"({nlp.get('scheme', '?')})"))
    rows.append(("max residual", f"{result.max_residual:.2e} (dimensionless)"))
    rows.append(("error estimate", f"{result.error_estimate:.2e} ({result.error_estimate_method})"))
    if result.parameters:
        rows.append(("parameters", ", ".join(f"{k} = {number(v, punit(k))}" for k, v in result.parameters.items())))
    for label, text in (("energy", _energy(result, units)), ("stability", _stability(result.stability))):
        if text is not None:
            rows.append((label, text))
    shown = 0
    for key, value in (result.summary or {}).items():
        text = None if key in SHOWN_ELSEWHERE or shown >= KEY_NUMBERS else _quantity(key, value, units)
        if text is not None:
            rows.append((key, text))
            shown += 1
    rows.append(("time", ", ".join(f"{k.removesuffix('_s')} {v:.3g} s" for k, v in result.timing.items())))
    return summary_html("SolveResult", scene.name if scene is not None else "", rows, bool(result.success))


def problem_html(problem: Any) -> str:
    """The HTML summary of a Problem: scene, model, units, NLP sizes, NLP parameters."""
    scene, size = problem.scene, problem.solver.size
    u = scene.data["units"]
    values = dict(zip(problem.parameter_names, problem.parameters()))
    rows = [("scene", f"{scene.name} ({scene.source})"), ("model", scene.model),
            ("units", ", ".join(f"{k} {v}" for k, v in u.items())),
            ("NLP", f"{size['variables']} variables, {size['constraints']} constraints; {size['intervals']} "
                    f"intervals of degree {size['degree']} ({size['scheme']})"),
            ("parameters", ", ".join(f"{k} = {number(v, parameter_unit(k, scene))}" for k, v in values.items())
             or "none (every value is a number of the build)"),
            ("solve", f"method {scene.data['solve']['method']}, tolerance {scene.data['solve']['tolerance']:.1e}")]
    return summary_html("Problem", scene.name, rows)


def _events(events: list) -> str:
    if not events:
        return "none"
    counts = Counter(e["type"] for e in events)
    first = ", ".join(f"{e['type']} at {number(e['parameter'])}" for e in events[:4])
    more = f", ... ({len(events) - 4} more)" if len(events) > 4 else ""
    return f"{', '.join(f'{n} {t}' for t, n in counts.items())}: {first}{more}"


def sweep_html(res: Any) -> str:
    """The HTML summary of a SweepResult: status, range, steps, branches, events, cost."""
    spec, scene = res.spec, res.scene
    unit = dataframes.sweep_units(["parameter"], spec.over, scene)["parameter"]
    branches = sorted({s.branch for s in res.steps})
    reached = number(res.steps[-1].parameter, unit) if res.steps else "n/a"
    rows = [("status", res.status), ("message", res.message),
            ("over", f"{spec.over} from {number(spec.start)} to {number(spec.stop, unit)} ({spec.method})"),
            ("steps", f"{len(res.steps)} accepted, last at {reached}"),
            ("branches", f"{len(branches)} ({', '.join(map(str, branches))})" if branches else "none"),
            ("events", _events(res.events)),
            ("cost", f"{res.wall_s:.3g} s wall, {res.nlps_built} NLP{'s' * (res.nlps_built != 1)} built")]
    if res.out_dir is not None:
        rows.append(("checkpoint", str(res.out_dir)))
    return summary_html("SweepResult", scene.name if scene is not None else "", rows, res.success)


def atlas_html(res: Any) -> str:
    """The HTML summary of an AtlasResult: points, failures, the keys' ranges, engine, cost."""
    st, scene = res.stats, res.scene
    units = dataframes.atlas_units(res.keys, res.keys, scene)
    failed = sum(not r.get("success") for r in res.rows)
    points = len({r.get("point") for r in res.rows})
    rows = [("points", f"{points} ({len(res.rows)} row{'s' * (len(res.rows) != 1)}), {failed} failed")]
    for k in res.keys:
        v = res.column(k)
        v = v[np.isfinite(v)]
        rows.append((k, f"{number(v.min())} to {number(v.max(), units[k])}" if v.size else "n/a"))
    workers = st.get("workers") or []
    rows.append(("engine", f"{st.get('engine', '?')} ({len(workers)} worker{'s' * (len(workers) != 1)})"))
    built = st.get("nlps_built", 0)
    rows.append(("cost", f"{st.get('wall_s', float('nan')):.3g} s wall, {built} NLP{'s' * (built != 1)} built, "
                         f"{st.get('computed', 0)} points computed, {st.get('skipped', 0)} resumed"))
    if res.out_dir is not None:
        rows.append(("out", str(res.out_dir)))
    return summary_html("AtlasResult", scene.name if scene is not None else "", rows, res.success)


def design_html(res: Any) -> str:
    """The HTML summary of a DesignResult: status, objective, the designed values, starts, sizes."""
    scene = res.problem.scene if res.problem is not None else None
    unit = (lambda k: parameter_unit(k, scene)) if scene is not None else (lambda k: "")
    nlp = res.nlp
    rows = [("status", res.status), ("message", res.message), ("objective", number(res.objective))]
    rows += [(f"value {k}", number(v, unit(k))) for k, v in res.values.items()]
    n = len(res.runs)
    rows.append(("starts", f"{n} start{'s' * (n != 1)}, {len(res.optima)} distinct optim"
                           f"{'um' if len(res.optima) == 1 else 'a'}"))
    if nlp:
        rows.append(("NLP", f"{nlp.get('variables', '?')} variables ({nlp.get('design_variables', '?')} design), "
                            f"{nlp.get('constraints', '?')} constraints; {nlp.get('intervals', '?')} intervals"))
    if res.best is not None and res.best.stability:
        rows.append(("stability", _stability(res.best.stability) or "n/a"))
    rows.append(("time", ", ".join(f"{k.removesuffix('_s')} {v:.3g} s" for k, v in res.timing.items())))
    return summary_html("DesignResult", scene.name if scene is not None else "", rows, res.success)


class ResultView:
    """The build that finished a result (SolveResult.view): samples its solution along the rod
    (Problem.samples) as a DataFrame or Dataset, with the scene's units, and draws its HTML.

    Pickled (a result sent to another process, saved by a user) it travels as the Problem's
    ProblemSpec, plain data (the Problem's CasADi objects do not pickle); the Problem is built again
    from it on the first use in the receiving process, and that build kept by this view."""

    def __init__(self, problem: Any = None, spec: Any = None) -> None:
        if (problem is None) == (spec is None):
            raise ValueError("ResultView: give the problem or its spec")
        self._built, self._spec = problem, spec

    def __reduce__(self):
        return (ResultView, (None, self._spec if self._built is None else self._built.problem_spec))

    @property
    def problem(self) -> Any:
        if self._built is None:
            self._built = self._spec.build()
        return self._built

    @property
    def units(self) -> dict:
        return self.problem.scene.data["units"]

    def _samples(self, result: Any, samples: int | None) -> dict:
        if result.trajectory is None or not np.isfinite(result.max_residual):
            raise ValueError(f"this result has no solution to sample (status {result.status}: {result.message})")
        m = int(samples or self.problem.scene.data["outputs"]["samples"])
        if m < 2:
            raise ValueError(f"samples: expected at least 2 points along the rod, found {m}")
        return self.problem.samples(result, m)

    def meta(self, result: Any) -> dict:
        scene = self.problem.scene
        return {"scene": scene.name, "model": scene.model, "status": result.status, "success": bool(result.success),
                "parameters": dict(result.parameters)}

    def frame(self, result: Any, samples: int | None = None) -> Any:
        return dataframes.solution_frame(self._samples(result, samples), self.units, self.meta(result))

    def dataset(self, result: Any, samples: int | None = None) -> Any:
        meta = {k: (int(v) if isinstance(v, bool) else v) for k, v in self.meta(result).items() if k != "parameters"}
        meta.update({f"parameter {k}": v for k, v in result.parameters.items()})  # netCDF attrs: flat numbers
        return dataframes.solution_dataset(self._samples(result, samples), self.units, meta)

    def html(self, result: Any) -> str:
        return result_html(result, self.problem.scene)
