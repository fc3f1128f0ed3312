"""`birod` command line: solve and validate scenes.

Exit codes: 0 success, 1 solver failure (message and advice printed), 2 bad input (nothing written).
"""
from __future__ import annotations

import argparse
import logging
import sys
from importlib import resources
from pathlib import Path

__all__ = ["main"]

EXIT_OK, EXIT_SOLVE_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def default_scene_text() -> str:
    return resources.files("birod_ocp").joinpath("data/default.yaml").read_text()


def _load(args):
    from .scene import load_scene_text, load_scenes

    if args.scene is None:
        return load_scene_text(default_scene_text(), source="<default scene>", overrides=args.set)
    path = Path(args.scene)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such scene file")
    return load_scenes(path, overrides=args.set)


def cmd_validate(args) -> int:
    """The schema and the model's scene checks (at load), then the checks that need the built
    model (ModelSpec.built_checks): exactly what `birod solve` accepts."""
    from .models import registry

    scenes = _load(args)
    for sc in scenes:
        spec = registry.spec(sc.model)
        spec.check_built(sc, spec.model(sc))
        print(f"{sc.source}: scene {sc.name!r} (model {sc.model}) is valid")
    return EXIT_OK


def cmd_solve(args) -> int:
    from .post.output import write_outputs
    from .problem import ModelNotAvailable, Problem

    scenes = _load(args)
    out = Path(args.out)
    code = EXIT_OK
    names = [sc.name for sc in scenes]
    problems = []
    for sc in scenes:  # build every problem before writing anything
        try:
            problems.append(Problem(sc))
        except ModelNotAvailable as exc:
            print(f"birod: {sc.source}: model: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        problems[-1].spec.check_built(sc, problems[-1].model)  # as `birod validate` (SceneError: exit 2)
    for i, (sc, prob) in enumerate(zip(scenes, problems)):
        target = out / sc.name if len(scenes) > 1 and names.count(sc.name) == 1 else out
        if len(scenes) > 1 and names.count(sc.name) > 1:
            target = out / f"{sc.name}-{i}"
        o = sc.data["outputs"]
        plots = o["plots"] and not args.no_plots
        if prob.spec.branches is not None and sc.data["solve"]["branches"] == "all":
            res, code_b = _solve_branches(prob, sc, target, plots)
            if res is None:
                return code_b
            code = max(code, code_b)
        else:
            res = prob.solve_scene_settings()
        write_outputs(prob, res, target, samples=o["samples"], plots=plots)
        nlp = res.nlp
        print(f"{sc.name}: {res.status} ({res.iterations} {res.method} iterations, max residual "
              f"{res.max_residual:.2e}, error estimate {res.error_estimate:.2e} ({res.error_estimate_method}); NLP {nlp['variables']} "
              f"unknowns x {nlp['constraints']} constraints; build {res.timing['build_s']:.2f} s, "
              f"solve {res.timing['solve_s']:.2f} s)")
        if not res.success:
            print(f"birod: {sc.name}: solve failed: {res.message}", file=sys.stderr)
            code = EXIT_SOLVE_FAILED
        print(f"wrote {target / 'result.json'}")
    return code


def _solve_branches(prob, sc, target, plots):
    """solve.branches: all — enumerate every unloaded branch of a homogeneous birod (Sec. 7),
    print the table, write branches.csv (+ branches.png); the lowest-energy branch is the result."""
    import csv

    # what the enumeration does not cover was refused when the problem was built (spec.built_checks)
    shape = prob.spec.branches.classify(prob.model)
    branches = prob.spec.branches.enumerate(prob)
    ok = [b for b in branches if b.result is not None and b.result.success]
    print(f"{sc.name}: V(theta) is {shape['shape']}-shaped; {len(ok)} of {len(branches)} branches converged")
    print(f"  {'branch':16s} {'theta min':>10s} {'theta max':>10s} {'energy':>12s}  handedness  status")
    for b in branches:
        r = b.row()
        print(f"  {r['branch']:16s} {r['theta_min']:10.5f} {r['theta_max']:10.5f} {r['energy']:12.6g}  "
              f"{r['handedness']:10s}  {r['status']}")
    if not ok:
        print(f"birod: {sc.name}: no branch converged", file=sys.stderr)
        return None, EXIT_SOLVE_FAILED
    target.mkdir(parents=True, exist_ok=True)
    tmp = target / ".branches.csv.tmp"
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(branches[0].row()))
        w.writeheader()
        w.writerows(b.row() for b in branches)
    tmp.replace(target / "branches.csv")
    if plots:
        from .post.plots import plot_branches

        plot_branches(prob, branches, target)
    best = min(ok, key=lambda b: b.energy)
    res = best.result.replace(summary={**best.result.summary, "branches": [b.row() for b in branches],
                                       "potential_shape": shape})
    code = EXIT_OK if len(ok) == len(branches) else EXIT_SOLVE_FAILED
    return res, code


def _int_list(text: str) -> tuple:
    try:
        vals = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, found {text!r}") from None
    if not vals or min(vals) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers, found {text!r}")
    return vals


def cmd_accuracy(args) -> int:
    from .accuracy.study import accuracy_study, measured_orders, write_study
    from .problem import ModelNotAvailable, Problem

    scenes = _load(args)
    sc = scenes[0]
    if any(d > 9 for d in args.degrees):
        print("birod: --degrees: expected degrees 1..9", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        prob = Problem(sc)
    except ModelNotAvailable as exc:
        print(f"birod: {sc.source}: model: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    report = lambda p: print(f"  {p.scheme:8s} d={p.degree} N={p.intervals:5d}  error {p.error:.2e}  "
                             f"build {p.build_s:.3f} s  solve {p.solve_s:.3f} s  it {p.iterations} ({p.method})")
    guess, title = None, sc.name
    if args.branch is not None:
        guess = _branch_guess(prob, sc, args.branch)
        if guess is None:
            return EXIT_SOLVE_FAILED
        title = f"{sc.name}, {args.branch}-oscillating branch" if args.branch else f"{sc.name}, helix branch"
    try:
        points, meta = accuracy_study(prob, args.intervals, args.degrees, args.schemes, progress=report, guess=guess)
    except RuntimeError as exc:
        print(f"birod: {sc.name}: {exc}", file=sys.stderr)
        return EXIT_SOLVE_FAILED
    meta["branch"] = args.branch
    paths = write_study(points, meta, Path(args.out), title)
    for key, o in measured_orders(points, meta["tolerance"]).items():
        print(f"  order {key}: measured {o['measured']:.2f} (declared {o['declared']})")
    print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK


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
    acc = sub.add_parser("accuracy", help="refinement study: error vs wall time over schemes, degrees, meshes")
    acc.add_argument("scene", help="scene YAML file")
    acc.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    acc.add_argument("--out", default="birod-accuracy", help="output directory (default ./birod-accuracy)")
    acc.add_argument("--intervals", type=_int_list, default=(8, 16, 32, 64, 128), help="e.g. 8,16,32")
    acc.add_argument("--degrees", type=_int_list, default=(2, 3, 4, 5), help="e.g. 2,3,4")
    acc.add_argument("--schemes", type=lambda t: tuple(t.split(",")), default=("legendre", "radau"))
    acc.add_argument("--branch", type=int, metavar="K", help="spatial homogeneous birods: study the "
                     "k-oscillating unloaded branch (0: the lowest-energy helix), found as solve.branches all does")
    sw = sub.add_parser("sweep", help="continuation over one parameter (growth time or any numeric scene value)")
    sw.add_argument("scene", help="scene YAML file (its sweep: block gives the defaults)")
    sw.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    sw.add_argument("--over", help="NLP parameter or scene key path (default growth.time)")
    sw.add_argument("--from", dest="start", help="first parameter value")
    sw.add_argument("--to", dest="stop", help="last parameter value")
    grp = sw.add_mutually_exclusive_group()
    grp.add_argument("--steps", type=int, help="N equal steps (each end a milestone)")
    grp.add_argument("--milestones", help="comma-separated values to land on exactly, e.g. 1,2.5,4")
    sw.add_argument("--method", help="natural | arclength (passes folds)")
    sw.add_argument("--quantity", help="summary key for the diagram, e.g. reference_curvature_uhat2.mean")
    sw.add_argument("--max-step", dest="max_step")
    sw.add_argument("--min-step", dest="min_step")
    sw.add_argument("--switch-branches", nargs="?", const="true", metavar="N",
                    help="follow both branches at branch points (all, or the first N)")
    sw.add_argument("--frames", metavar="DIR", help="write one PNG of the shape per accepted step into DIR")
    sw.add_argument("--out", default="birod-sweep", help="output directory (default ./birod-sweep)")
    sw.add_argument("--resume", action="store_true", help="continue an interrupted sweep in --out")
    de = sub.add_parser("design", help="design optimisation: the scene's design: block (variables, objective, "
                        "constraints) solved all at once by IPOPT, every optimum verified")
    de.add_argument("scene", help="scene YAML file with a design: block")
    de.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                    help="override a scene value (validated like the file); repeatable")
    de.add_argument("--starts", type=int, help="multistart: number of starts (the given ones, then seeded "
                    "random ones)")
    de.add_argument("--out", default="birod-design", help="output directory (default ./birod-design)")
    de.add_argument("--no-plots", action="store_true", help="skip PNG figures")
    from .atlas.command import add_parser as add_atlas

    add_atlas(sub)
    return ap


def cmd_sweep(args) -> int:
    from .sweep.command import cmd_sweep as run

    return run(args)


def cmd_atlas(args) -> int:
    from .atlas.command import cmd_atlas as run

    return run(args)


def cmd_design(args) -> int:
    from .design.command import cmd_design as run

    return run(args)


def main(argv=None) -> int:
    from .errors import SceneError

    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s")
    try:
        return {"solve": cmd_solve, "validate": cmd_validate, "accuracy": cmd_accuracy,
                "sweep": cmd_sweep, "design": cmd_design, "atlas": cmd_atlas}[args.command](args)
    except SceneError as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (FileNotFoundError, IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        print(f"birod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
