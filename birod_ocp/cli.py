"""`birod` command line: solve and validate scenes.

Exit codes: 0 success, 1 solver failure (message and advice printed), 2 bad input (nothing written),
3 the results could not be written (disk full, I/O error: the files already in place are kept).
"""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from . import threads
from .cli_common import add_cache_option, cache_setting, default_scene_text, load_args_scenes as _load, \
    report_written as _report_written

from .post.outdir import OutDirError, check_out_dir
from .post.rundir import RunDir
from .post.safewrite import WriteFailed, writing

__all__ = ["main", "default_scene_text"]

EXIT_OK, EXIT_SOLVE_FAILED, EXIT_BAD_INPUT, EXIT_WRITE_FAILED = 0, 1, 2, 3
FORMATS = ("npz", "csv", "vtk")  # post/export.py FORMATS: every export is cheap (no extra solve)


def cmd_validate(args) -> int:
    """The schema and the model's scene checks (at load), then the checks that need the built
    model (ModelSpec.built_checks): exactly what `birod solve` accepts; a design: block's own
    keys too (design/spec.py; its terms' quantities are checked by `birod design`)."""
    from .design.spec import parse_design
    from .models import registry

    scenes = _load(args)
    for sc in scenes:
        spec = registry.spec(sc.model)
        spec.check_built(sc, spec.model(sc))
        if sc.data.get("design"):
            parse_design(sc)
        print(f"{sc.source}: scene {sc.name!r} (model {sc.model}) is valid")
    return EXIT_OK


def cmd_solve(args) -> int:
    from .problem import ModelNotAvailable, Problem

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
                if prob.spec.branches is not None and sc.data["solve"]["branches"] == "all"]
    with RunDir(out, "solve", subdirs=subdirs, protect=_inputs(scenes)) as run:
        for sc, prob, target in zip(scenes, problems, targets):
            c = _solve_one(args, sc, prob, target, run)
            if c is None:
                return EXIT_SOLVE_FAILED
            code = max(code, c)
    return code


def _inputs(scenes) -> list:
    """The files the scenes read: each scene file and its solve.guess (never removed or overwritten)."""
    from .post.guessfile import resolve_guess_path

    paths = []
    for sc in scenes:
        src = Path(str(sc.source))
        if src.is_file():
            paths.append(src)
        g = resolve_guess_path(sc)
        if g is not None:
            paths.append(g)
    return paths


def _solve_one(args, sc, prob, target, run):
    """Solve one scene into `target` and report it; the exit code (None: no branch converged)."""
    from .post.output import write_outputs

    code = EXIT_OK
    o = sc.data["outputs"]
    plots = o["plots"] and not args.no_plots
    fmt = getattr(args, "format", None) or FORMATS
    popts = {"exaggerate": getattr(args, "exaggerate", None) or 1.0}
    written = []
    if prob.spec.branches is not None and sc.data["solve"]["branches"] == "all":
        res, code_b, written = _solve_branches(prob, sc, target, plots, o["samples"], fmt, popts, run.protect)
        if res is None:
            return None
        code = max(code, code_b)
    else:
        res = _solve_with_guess(prob, sc, descend=getattr(args, "descend", False))
    written += write_outputs(prob, res, target, samples=o["samples"], plots=plots, formats=fmt,
                             plot_options=popts, eigenmodes=True, protect=run.protect)
    nlp = res.nlp
    print(f"{sc.name}: {res.status} ({res.iterations} {res.method} iterations, max residual "
          f"{res.max_residual:.2e}, error estimate {res.error_estimate:.2e} ({res.error_estimate_method}); NLP {nlp['variables']} "
          f"unknowns x {nlp['constraints']} constraints; build {res.timing['build_s']:.2f} s, "
          f"solve {res.timing['solve_s']:.2f} s)")
    if res.stability is not None:
        print(_stability_line(res.stability))
    if not res.success:
        print(f"birod: {sc.name}: solve failed: {res.message}", file=sys.stderr)
        code = EXIT_SOLVE_FAILED
    with writing(target):
        _report_written(run, written, target)
    return code


def _stability_line(st: dict) -> str:
    if st.get("index") is None:
        return f"  stability: not assessed ({st.get('reason', '')})"
    kind = "stable" if st["index"] == 0 else "UNSTABLE"
    if not st["lowest_eigenvalues"]:
        return "  stability: index 0 (stable: no admissible variation, a rigid configuration)"
    d = st.get("descended")
    how = "" if not d else (f"; descended from index {d['from_index']}" if d["descents"] else
                             f"; descend found no neighbour (index {d['from_index']} kept)")
    return (f"  stability: index {st['index']} ({kind}{', marginal' if st['marginal'] else ''}); lowest "
            f"eigenvalues {', '.join(f'{v:.4g}' for v in st['lowest_eigenvalues'][:3])} ({st['time_s']:.2f} s){how}")


def _safe_dir_name(name: str) -> bool:
    import re

    return bool(re.fullmatch(r"[A-Za-z0-9._-]{1,100}", name)) and name not in (".", "..")


def _solve_with_guess(prob, sc, descend: bool = False):
    """The scene's solve settings, from solve.guess (a guess.npz, post/guessfile.py) if given;
    descend (--descend) or solve.descend: an unstable result is left for a stable neighbour."""
    from .post.guessfile import read_guess
    from .stability.descend import descend_result

    guess = read_guess(sc, prob)
    opts = sc.data["solve"]
    if guess is None:
        res = prob.solve_scene_settings()  # applies solve.descend itself
        return descend_result(prob, res) if descend and not opts.get("descend") else res
    if opts.get("target_error") is not None:
        res = prob.solve_to_target(opts["target_error"], guess=guess, max_intervals=opts.get("max_intervals", 4096))
    else:
        res = prob.solve(guess=guess, estimate=opts.get("estimate", "halving"))
    return descend_result(prob, res) if descend or opts.get("descend") else res


def _solve_branches(prob, sc, target, plots, samples=201, formats=("npz",), plot_options=None, protect=()):
    """solve.branches: all — enumerate every unloaded branch of a homogeneous birod (Sec. 7),
    print the table, write branches.csv (+ branches.png) and every branch into
    branches/<kind>-<k>/ (post/branches.py); the lowest-energy branch is the result.
    Returns (result or None, exit code, paths written)."""
    from .post.branches import save_branches
    from .progress import Progress

    bar = Progress(None, f"{sc.name}: branches", unit="branch")
    try:
        # what the enumeration does not cover was refused when the problem was built (spec.built_checks)
        shape = prob.spec.branches.classify(prob.model)
        branches = prob.spec.branches.enumerate(prob, progress=lambda b: bar.update(f"{b.row()['branch']} {b.status}"))
    finally:
        bar.close()
    ok = [b for b in branches if b.result is not None and b.result.success]
    print(f"{sc.name}: V(theta) is {shape['shape']}-shaped; {len(ok)} of {len(branches)} branches converged")
    print(f"  {'branch':16s} {'theta min':>10s} {'theta max':>10s} {'energy':>12s}  handedness  index  directory  status")
    from .post.branches import branch_names

    for b, name in zip(branches, branch_names(branches)):
        r = b.row()
        where = f"branches/{name}" if b.result is not None and b.result.success else "-"
        print(f"  {r['branch']:16s} {r['theta_min']:10.5f} {r['theta_max']:10.5f} {r['energy']:12.6g}  "
              f"{r['handedness']:10s}  {'-' if r.get('index') is None else r['index']:>5}  {where}  {r['status']}")
    if not ok:
        print(f"birod: {sc.name}: no branch converged", file=sys.stderr)
        return None, EXIT_SOLVE_FAILED, []
    rows, written = save_branches(prob, branches, target, samples, plots, formats, plot_options, protect)
    if plots:
        from .post.plots import plot_branches

        written += [target / n for n in plot_branches(prob, branches, target)]
    best = min(ok, key=lambda b: b.energy)
    res = best.result.replace(summary={**best.result.summary, "branches": rows, "potential_shape": shape})
    code = EXIT_OK if len(ok) == len(branches) else EXIT_SOLVE_FAILED
    return res, code, written


def _int_list(text: str) -> tuple:
    try:
        vals = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, found {text!r}") from None
    if not vals or min(vals) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers, found {text!r}")
    return vals


def cmd_accuracy(args) -> int:
    from .accuracy.report import write_study
    from .accuracy.study import accuracy_study
    from .problem import ModelNotAvailable, Problem

    from .colloc.scheme import SCHEMES

    scenes = _load(args)
    sc = scenes[0]
    if any(d > 9 for d in args.degrees):
        print("birod: --degrees: expected degrees 1..9", file=sys.stderr)
        return EXIT_BAD_INPUT
    from .scene.sections import MAX_INTERVALS

    if max(args.intervals) > MAX_INTERVALS // 2:  # the reference solve doubles the finest mesh
        print(f"birod: --intervals: expected at most {MAX_INTERVALS // 2} intervals (the reference solve "
              f"uses twice the finest mesh), found {max(args.intervals)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    bad = [s for s in args.schemes if s not in SCHEMES]
    if bad:
        print(f"birod: --schemes: expected a comma-separated list of {' | '.join(sorted(SCHEMES))}, found "
              f"{bad[0]!r}{_did_you_mean(bad[0], SCHEMES)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    check_out_dir(args.out)  # before any work (issue 17)
    with RunDir(args.out, "accuracy"):  # held for the whole study: one run per directory
        return _accuracy(args, sc)


def _accuracy(args, sc) -> int:
    from .accuracy.report import write_study
    from .accuracy.study import accuracy_study
    from .problem import ModelNotAvailable, Problem

    try:
        prob = Problem(sc)
    except ModelNotAvailable as exc:
        print(f"birod: {sc.source}: model: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    total, done = len(args.intervals) * len(args.degrees) * len(args.schemes), []
    print(f"{sc.name}: reference solve, then {total} study points", flush=True)

    def report(p):
        done.append(p)
        print(f"  [{len(done)}/{total}] {p.scheme:8s} d={p.degree} N={p.intervals:5d}  error {p.error:.2e}  "
              f"build {p.build_s:.3f} s  solve {p.solve_s:.3f} s  it {p.iterations} ({p.method})", flush=True)
    guess, title = None, sc.name
    if args.branch is not None:
        guess = _branch_guess(prob, sc, args.branch)
        if guess is None:
            return EXIT_SOLVE_FAILED
        title = f"{sc.name}, {args.branch}-oscillating branch" if args.branch else f"{sc.name}, helix branch"
    try:
        points, meta = accuracy_study(prob, args.intervals, args.degrees, args.schemes, progress=report, guess=guess,
                                      target=args.recommend)
    except RuntimeError as exc:
        print(f"birod: {sc.name}: {exc}", file=sys.stderr)
        return EXIT_SOLVE_FAILED
    meta["branch"] = args.branch
    with writing(args.out):
        paths = write_study(points, meta, Path(args.out), title)
    _print_orders(meta)
    print(f"wrote {len(paths)} files:")
    for p in paths:
        print(f"  {p}")
    return EXIT_OK


def _print_orders(meta: dict) -> None:
    ref, floor = meta["reference"], meta["floor"]
    print(f"  reference legendre d={ref['degree']} N={ref['intervals']}: own error {ref['error_estimate']:.2e} "
          f"(by N={ref['halved_intervals']}); error floor {floor['value']:.2e} ({floor['set_by']})")
    for key, o in meta["orders"].items():
        print(f"  {key}: {o['status']}: {o['message']}")
    rec = meta.get("recommendation")
    if rec is not None:
        print(f"  recommend for {rec['target']:.2g}: {rec['message']}")
        if rec.get("check_failed"):
            print(f"    not checked: {rec['check_failed']}")
        elif rec["status"] == "ok":
            verdict = "met" if rec["met"] else "NOT met" + (f" ({rec['check_other_branch']})"
                                                             if rec["check_other_branch"] else "")
            print(f"    checked by a solve: achieved error {rec['achieved_error']:.2e} vs target "
                  f"{rec['target']:.2g}: {verdict} ({rec['check_cost_s']:.3f} s)")


def _branch_guess(prob, sc, k):
    """The trajectory of the k-oscillating unloaded branch (k = 0: the lowest-energy helix / planar
    state) of a homogeneous spatial birod, as a guess for every point of an accuracy study."""
    import numpy as np

    from .accuracy.estimate import trajectory_guess

    if prob.spec.branches is None:
        raise sc.error("model", "spatial (--branch follows a branch of a homogeneous 3D birod, Sec. 7)", sc.model)
    try:
        branches = prob.spec.branches.enumerate(prob)
    except ValueError as exc:
        raise sc.error("solve.branches", "a homogeneous, inextensible, unloaded, free-free birod for --branch",
                       str(exc)) from None
    ok = [b for b in branches if b.k == k and b.result is not None and b.result.success]
    if not ok:
        have = sorted({b.k for b in branches if b.result is not None and b.result.success})
        print(f"birod: {sc.name}: no converged {k}-oscillating branch (converged: k = {have})", file=sys.stderr)
        return None
    best = min(ok, key=lambda b: b.energy if np.isfinite(b.energy) else np.inf)
    return trajectory_guess(best.result)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="birod", description="Growing birods as collocation NLPs (IPOPT).")
    ap.add_argument("-v", "--verbose", action="store_true", help="log progress")
    ap.add_argument("--version", action="version", version=_version(), help="print the version and exit")
    sub = ap.add_subparsers(dest="command", required=True)
    for name, helptext in (("solve", "solve a scene (the embedded default scene if none is given)"),
                           ("validate", "check a scene file and report the first error")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("scene", nargs="?" if name == "solve" else None, help="scene YAML file")
        p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                       help="override a scene value (validated like the file); repeatable")
        if name == "solve":
            p.add_argument("--out", default="birod-out", help="output directory (default ./birod-out)")
            p.add_argument("--no-plots", action="store_true", help="skip PNG figures")
            p.add_argument("--descend", action="store_true", help="if the equilibrium is unstable, leave it along "
                           "its unstable mode for a stable neighbour (as solve.descend: true)")
            _export_options(p)
            add_cache_option(p)
    acc = sub.add_parser("accuracy", help="refinement study: error vs wall time over schemes, degrees, meshes")
    acc.add_argument("scene", help="scene YAML file")
    acc.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                     help="override a scene value (validated like the file); repeatable")
    acc.add_argument("--out", default="birod-accuracy", help="output directory (default ./birod-accuracy)")
    acc.add_argument("--intervals", type=_int_list, default=(8, 16, 32, 64, 128),
                     help="mesh sizes, comma-separated (default 8,16,32,64,128)")
    acc.add_argument("--degrees", type=_int_list, default=(2, 3, 4, 5),
                     help="collocation degrees 1..9, comma-separated (default 2,3,4,5)")
    acc.add_argument("--schemes", type=_scheme_list, default=("legendre", "radau"),
                     help="collocation schemes, comma-separated: legendre, radau (default both)")
    acc.add_argument("--branch", type=int, metavar="K", help="spatial homogeneous birods: study the "
                     "k-oscillating unloaded branch (0: the lowest-energy helix), found as solve.branches all does")
    acc.add_argument("--recommend", type=_positive, metavar="ERROR", help="the cheapest measured scheme, degree "
                     "and intervals for this error (interpolated by the asymptotic order), checked by a solve")
    sw = sub.add_parser("sweep", help="continuation over one parameter (growth time or any numeric scene value)")
    sw.add_argument("scene", help="scene YAML file (its sweep: block gives the defaults)")
    sw.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                    help="override a scene value (validated like the file); repeatable")
    sw.add_argument("--over", help="NLP parameter or scene key path (default growth.time)")
    sw.add_argument("--from", dest="start", help="first parameter value")
    sw.add_argument("--to", dest="stop", help="last parameter value")
    grp = sw.add_mutually_exclusive_group()
    grp.add_argument("--steps", type=int, help="N equal steps (each end a milestone)")
    grp.add_argument("--milestones", help="comma-separated values to land on exactly, e.g. 1,2.5,4")
    sw.add_argument("--method", help="natural | arclength (passes folds)")
    sw.add_argument("--quantity", help="summary key for the diagram, e.g. reference_curvature_uhat2.mean")
    sw.add_argument("--max-step", dest="max_step", metavar="H",
                    help="largest step in the parameter (default span/10; arclength: in its scaled arc length)")
    sw.add_argument("--min-step", dest="min_step", metavar="H",
                    help="smallest step before the sweep gives up (default 1e-6 x span)")
    sw.add_argument("--switch-branches", nargs="?", const="true", metavar="N",
                    help="follow both branches at branch points (all, or the first N)")
    sw.add_argument("--frames", metavar="DIR", help="write one PNG of the shape per accepted step into DIR")
    sw.add_argument("--out", default="birod-sweep", help="output directory (default ./birod-sweep)")
    sw.add_argument("--resume", action="store_true", help="continue an interrupted sweep in --out")
    sw.add_argument("--force", action="store_true", help="write into a non-empty --out that holds no sweep of "
                    "birod (files of the sweep's names are replaced; no other file is touched)")
    _export_options(sw, sweep=True)
    add_cache_option(sw)
    sw.add_argument("--animate", action="store_true",
                    help="write DIR/sweep.gif: the shape at every step of branch 0 (planar, spatial)")
    new = sub.add_parser("new", help="print a commented scene template (redirect it into a file)")
    new.add_argument("model", choices=("line", "planar", "spatial"), help="birod model (paper Sec. 4, 5, 6-7)")
    new.add_argument("--example", metavar="NAME", help="which template: line strip|pulled, planar bimetal|ring, "
                     "spatial helix|cantilever (default the first)")
    de = sub.add_parser("design", help="design optimisation: the scene's design: block (variables, objective, "
                        "constraints) solved all at once by IPOPT, every optimum verified")
    de.add_argument("scene", help="scene YAML file with a design: block")
    de.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                    help="override a scene value (validated like the file); repeatable")
    de.add_argument("--starts", type=int, help="multistart: number of starts (the given ones, then seeded "
                    "random ones)")
    de.add_argument("--out", default="birod-design", help="output directory (default ./birod-design)")
    de.add_argument("--no-plots", action="store_true", help="skip PNG figures")
    add_cache_option(de)
    from .atlas.command import add_parser as add_atlas

    add_atlas(sub)
    return ap


def _version() -> str:
    from . import __version__

    try:
        import casadi

        return f"birod {__version__} (casadi {casadi.__version__}, Python {sys.version.split()[0]})"
    except ImportError:
        return f"birod {__version__}"


def _formats(text: str) -> tuple:
    from .post.export import parse_formats

    try:
        return parse_formats(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, found {text!r}")
    return v


def _scheme_list(text: str) -> tuple:
    vals = tuple(t.strip() for t in text.split(","))
    bad = [v for v in vals if v not in ("legendre", "radau")]
    if bad:
        raise argparse.ArgumentTypeError(f"expected legendre and/or radau, found {text!r}")
    return vals


def _export_options(p, sweep: bool = False) -> None:
    what = "per accepted step (vtk: vtk/step-NNNNN.vtu + sweep.pvd for ParaView)" if sweep else \
        "solution.npz, solution.csv (units in the header), solution.vtu (ParaView)"
    p.add_argument("--format", type=_formats, default=None if sweep else FORMATS, metavar="LIST",
                   help=f"exports, comma-separated subset of npz,csv,vtk or all: {what} "
                        f"(default {'npz only (steps.npz)' if sweep else 'all'})")
    if not sweep:
        p.add_argument("--exaggerate", type=_positive, default=1.0, metavar="K",
                       help="draw the sub-rods K times farther from the centreline in shape figures "
                            "(for a << L; default 1, the true geometry)")


def cmd_new(args) -> int:
    from .templates import template_text

    try:
        text = template_text(args.model, args.example)
    except ValueError as exc:
        print(f"birod: new: --example: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    sys.stdout.write(text)
    return EXIT_OK


def cmd_sweep(args) -> int:
    from .sweep.command import cmd_sweep as run

    return run(args)


def cmd_atlas(args) -> int:
    from .atlas.command import cmd_atlas as run

    return run(args)


def cmd_design(args) -> int:
    from .design.command import cmd_design as run

    return run(args)


def _did_you_mean(word, choices) -> str:
    import difflib

    close = difflib.get_close_matches(word, list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def main(argv=None) -> int:
    from .errors import SceneError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # argparse printed the option's error (exit 2) or --help/--version (0)
        return int(exc.code or 0)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s")
    try:
        threads.check_env()  # a malformed BIROD_THREADS fails here, before anything is written
    except threads.ThreadsError as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        with cache_setting(args):  # --no-cache
            return {"solve": cmd_solve, "validate": cmd_validate, "accuracy": cmd_accuracy,
                    "sweep": cmd_sweep, "design": cmd_design, "new": cmd_new, "atlas": cmd_atlas}[args.command](args)
    except (SceneError, OutDirError) as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except WriteFailed as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_WRITE_FAILED
    except (FileNotFoundError, IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
