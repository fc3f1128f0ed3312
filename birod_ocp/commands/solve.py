"""`birod solve`: solve scenes as their solve blocks ask (strategy/settings.py), or list every
equilibrium (solve.branches: all, strategy/branches.py), and write the result files."""
from __future__ import annotations

import re
import sys
from pathlib import Path

from ..cli_common import (EXIT_BAD_INPUT, EXIT_OK, EXIT_SOLVE_FAILED, load_args_scenes as _load,
                          report_written as _report_written, reporter_of)
from ..models.registry import ModelNotAvailable
from ..post.branches import branch_names, save_branches
from ..post.guessfile import resolve_guess_path
from ..post.outdir import check_out_dir
from ..post.output import write_outputs
from ..post.rundir import RunDir
from ..post.safewrite import writing
from ..post.writers import registry as writers
from ..problem import Problem
from ..strategy import all_branches, solve_as_asked
from ..strategy.branches import ANALYTIC, completeness
from ..words import plural

__all__ = ["cmd_solve"]
FORMATS = writers.names("solution")  # post/writers/registry.py: every export is cheap (no extra solve)


def cmd_solve(args) -> int:
    try:  # the --format names against the writers' registry, before any work (exit 2)
        formats = writers.parse_formats(",".join(args.format)) if args.format else FORMATS
    except ValueError as exc:
        print(f"birod: argument --format: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if getattr(args, "branches", None):  # --branches all: as solve.branches in every scene
        args.set = [*args.set, f"solve.branches={args.branches}"]
    scenes = _load(args)
    out = check_out_dir(args.out)  # before any work (issue 17)
    code = EXIT_OK
    names = [sc.name for sc in scenes]
    for sc in scenes if len(scenes) > 1 else ():  # a name becomes DIR/<name>: never a path
        if not _safe_dir_name(sc.name):
            raise sc.error("name", "a plain name (letters, digits, '.', '_', '-'; not '.' or '..') for the "
                           "output subdirectory DIR/<name>", repr(sc.name))
    problems = []
    for sc in scenes:  # build every problem before writing anything
        try:
            problems.append(Problem(sc))
        except ModelNotAvailable as exc:
            print(f"birod: {sc.source}: model: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        problems[-1].spec.check_built(sc, problems[-1].model)  # as `birod validate` (SceneError: exit 2)
    targets = []
    for i, sc in enumerate(scenes):
        target = out / sc.name if len(scenes) > 1 and names.count(sc.name) == 1 else out
        if len(scenes) > 1 and names.count(sc.name) > 1:
            target = out / f"{sc.name}-{i}"
        targets.append(target)
    subdirs = [t.relative_to(out).as_posix() for t in targets if t != out]  # never written through a link
    subdirs += [(t / "branches").relative_to(out).as_posix() for t, sc, prob in zip(targets, scenes, problems)
                if sc.data["solve"]["branches"] == "all"]
    with RunDir(out, "solve", subdirs=subdirs, protect=_inputs(scenes)) as run:
        for sc, prob, target in zip(scenes, problems, targets):
            c = _solve_one(args, sc, prob, target, run, formats)
            if c is None:
                return EXIT_SOLVE_FAILED
            code = max(code, c)
    return code


def _inputs(scenes) -> list:
    """The files the scenes read: each scene file, its solve.guess and its solve.deflation starts
    guess files (never removed or overwritten)."""
    paths = []
    for sc in scenes:
        src = Path(str(sc.source))
        if src.is_file():
            paths.append(src)
        for text in [None] + [s for s in sc.data["solve"]["deflation"]["starts"] if isinstance(s, str)]:
            g = resolve_guess_path(sc, text)  # solve.guess, and the deflation's guess files
            if g is not None:
                paths.append(g)
    return paths


def _solve_one(args, sc, prob, target, run, fmt):
    """Solve one scene into `target` and report it, exported in the formats `fmt`; the exit code
    (None: no branch converged)."""
    code = EXIT_OK
    o = sc.data["outputs"]
    plots = o["plots"] and not args.no_plots
    popts = {"exaggerate": getattr(args, "exaggerate", None)}  # None: chosen by the figure
    written = []
    if sc.data["solve"]["branches"] == "all":
        res, code_b, written = _solve_branches(prob, sc, target, plots, o["samples"], fmt, popts, run.protect,
                                                   reporter_of(args))
        if res is None:
            return None
        code = max(code, code_b)
    else:
        res = solve_as_asked(prob, descend=getattr(args, "descend", False))  # solve.guess, target, descend
    written += write_outputs(prob, res, target, samples=o["samples"], plots=plots, formats=fmt,
                             plot_options=popts, eigenmodes=True, protect=run.protect)
    rep = reporter_of(args)
    rep.say(solve_line(sc, res))
    if res.stability is not None:
        rep.say(stability_line(res.stability, rep))
    if not res.success:
        rep.error(f"{sc.name}: solve failed: {res.message}")
        code = EXIT_SOLVE_FAILED
    with writing(target):
        _report_written(run, written, target, rep)
    return code


def solve_line(sc, res) -> str:
    """'<name>: <status> (how it was reached, residual, error estimate; NLP size; timings)'."""
    nlp = res.nlp
    t = res.timing
    return (f"{sc.name}: {res.status} ({solves_text(res)}, max residual {res.max_residual:.2e}, error estimate "
            f"{res.error_estimate:.2e} ({estimate_text(res, sc.data['solve'])}); NLP {nlp['variables']} unknowns x "
            f"{nlp['constraints']} constraints; build {t['build_s']:.2f} s, solve {t['solve_s']:.2f} s)")


def solves_text(res) -> str:
    """The solver's iterations, or for a result reached by load continuation or the homotopy
    (strategy/homotopy.py: res.homotopy) the solves and iterations of that path (its last solve,
    on the scene's own NLP, may need no iteration at all)."""
    own = plural(res.iterations, f"{res.method} iteration")
    h = res.homotopy or {}
    if not h.get("succeeded"):
        return own
    route = h.get("route", "homotopy")  # strategy/homotopy.py records which path reached it
    return (f"reached by {route} in {plural(h.get('steps', 0), 'solve')}, {plural(h.get('iterations', 0), 'iteration')}"
            f" in all; the last solve {own}")


def estimate_text(res, opts: dict) -> str:
    """The error estimate's method, and why when it is not the one solve.estimate asks for."""
    got = res.error_estimate_method
    asked = "halving" if opts.get("target_error") is not None else opts.get("estimate", got)
    if got == asked:
        return got
    if asked == "halving" and not res.success:
        why = "the halving estimate needs a converged solve, and this one failed"
    elif asked == "halving" and (res.stability or {}).get("descended", {}).get("descents"):
        why = "the equilibrium reached by --descend (solve.descend) is re-solved once, with the defect estimate"
    elif asked == "halving" and "branches" in (res.summary or {}):
        why = "each equilibrium of solve.branches: all is estimated by its defect, with no halved-mesh solve"
    elif asked == "halving":
        why = "no halved-mesh solve was made for this result"
    else:
        why = "solve.target_error refines the mesh by the halving estimate"
    return f"{got}, not {asked} as solve.estimate asks: {why}"


def stability_line(st: dict, rep=None) -> str:
    """The stability summary under the solve line; an unstable result names the remedy (--descend),
    a result not assessed says why once per run (the Reporter's note, explained)."""
    if st.get("index") is None:
        if rep is not None:
            rep.note(f"stability not assessed: {st.get('reason', '')}")
            return "  stability: not assessed (see the note on stderr)"
        return f"  stability: not assessed ({st.get('reason', '')})"
    kind = "stable" if st["index"] == 0 else "UNSTABLE"
    if not st["lowest_eigenvalues"]:
        return "  stability: index 0 (stable: no admissible variation, a rigid configuration)"
    d = st.get("descended")
    how = "" if not d else (f"; descended from index {d['from_index']}" if d["descents"] else
                             f"; --descend found no stable neighbour (index {d['from_index']} kept): sweep the load "
                             "from an easier state (birod sweep)")
    if st["index"] > 0 and not d:
        how = ("; a real birod would leave this state: rerun with --descend (solve.descend: true) to follow "
               "its unstable mode to a stable neighbour")
    return (f"  stability: index {st['index']} ({kind}{', marginal' if st['marginal'] else ''}); lowest "
            f"eigenvalues {', '.join(f'{v:.4g}' for v in st['lowest_eigenvalues'][:3])} ({st['time_s']:.2f} s){how}")


def _safe_dir_name(name: str) -> bool:
    return bool(re.fullmatch(r"[A-Za-z0-9._-]{1,100}", name)) and name not in (".", "..")


def _solve_branches(prob, sc, target, plots, samples=201, formats=("npz",), plot_options=None, protect=(),
                    rep=None):
    """solve.branches: all (strategy/branches.py): the analytic enumeration of a homogeneous 3D
    birod (Sec. 7), cross-checked by deflation where solve.branches_cross_check asks, or the
    deflated search of any other scene; print the table and the verdict (strategy/branches.py
    completeness), write branches.csv (+ branches.png for the analytic route) and every branch into
    branches/<kind>-<k>/ (post/branches.py); the lowest-energy branch is the result.
    Returns (result or None, exit code, paths written)."""
    rep = rep or reporter_of(None)
    bar = rep.progress(None, f"{sc.name}: branches", unit="branch")
    try:
        how, shape, branches, search = all_branches(
            prob, progress=lambda b: bar.update(f"{b.row()['branch']} {b.status}"))
    finally:
        bar.close()
    ok = [b for b in branches if b.result is not None and b.result.success]
    verdict = completeness(how, branches, search)
    for line in _branch_table(sc, how, shape, branches, search, ok):
        rep.say(line)
    rep.say(f"  completeness: {verdict}")
    if not ok:
        rep.error(f"{sc.name}: no branch converged")
        return None, EXIT_SOLVE_FAILED, []
    rows, written = save_branches(prob, branches, target, samples, plots, formats, plot_options, protect)
    if plots and shape is not None:
        from ..post.plots import plot_branches  # matplotlib only when figures are drawn (issue 26)

        written += [target / n for n in plot_branches(prob, branches, target)]
    best = min(ok, key=lambda b: b.energy)
    extra = {} if shape is None else {"potential_shape": shape}
    if search is not None:
        extra["deflation"] = search
    res = best.result.replace(summary={**best.result.summary, "branches": rows, "branches_route": how,
                                       "branches_complete": verdict, **extra})
    code = EXIT_OK if len(ok) == len(branches) else EXIT_SOLVE_FAILED  # a verdict "not confirmed" is no failure
    return res, code, written


def _branch_table(sc, how, shape, branches, search, ok) -> list[str]:
    """The lines printed for solve.branches: all: what was searched, then a row per branch (its
    route where both routes ran)."""
    lines, w = [], 16 if how == ANALYTIC else 20  # 20: '1-oscillating mirror'
    searched = None if search is None else (
        f"{plural(search['starts_tried'], 'start')}, {search['failed']} failed; {search['stopped_by']}; "
        f"{search['time_s']:.2f} s")
    if shape is not None:
        listed = [b for b in branches if b.analytic is not None]  # the enumeration's (then deflation's own rows)
        solved = sum(b.result is not None and b.result.success for b in listed)
        head = (f"{sc.name}: V(theta) is {shape['shape']}-shaped; {solved} of "
                f"{plural(len(listed), 'branch', 'branches')} converged")
        mirrors = sum(b.mirror_of is not None for b in branches)
        others = len(branches) - len(listed) - mirrors
        adds = [plural(mirrors, "mirror image") + " theta -> -theta"] if mirrors else []
        adds += [plural(others, "equilibrium", "equilibria") + " matching no branch"] if others else []
        lines.append(head if how == ANALYTIC else f"{head}; cross-checked by deflation ({searched})"
                     + (f", which adds {' and '.join(adds)}" if adds else ""))
        lines.append(f"  {'branch':{w}s} {'theta min':>10s} {'theta max':>10s} {'energy':>12s}  handedness  index  "
                     + ("" if how == ANALYTIC else "route      ") + "directory  status")
    else:
        lines.append(f"{sc.name}: {plural(len(ok), 'equilibrium', 'equilibria')} by deflation ({searched}). "
                     "Deflation finds the equilibria its starts reach: it cannot prove that none is left.")
        lines.append(f"  {'branch':16s} {'energy':>12s}  index  {'nearest':>8s}  directory  found by")
    for b, name in zip(branches, branch_names(branches)):
        r = b.row()
        where = f"branches/{name}" if b.result is not None and b.result.success else "-"
        idx = "-" if r.get("index") is None else int(r["index"])
        if shape is None:
            lines.append(f"  {r['branch']:16s} {r['energy']:12.6g}  {idx:>5}  {r['nearest_branch']:8.2g}  {where}  "
                         f"{r['found_by']}")
            continue
        col = "" if how == ANALYTIC else f"{r['route']:9s}  "
        lines.append(f"  {r['branch']:{w}s} {r['theta_min']:10.5f} {r['theta_max']:10.5f} {r['energy']:12.6g}  "
                     f"{r['handedness']:10s}  {idx:>5}  {col}{where}  {r['status']}")
    return lines
