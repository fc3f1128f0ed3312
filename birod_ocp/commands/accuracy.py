"""`birod accuracy`: a refinement study (accuracy/study.py) of a scene, or of one branch of a
homogeneous 3D birod (`--branch K`, strategy/branches.py), written by accuracy/report.py."""
from __future__ import annotations

import sys
from pathlib import Path

from ..accuracy.report import write_study
from ..accuracy.study import accuracy_study
from ..cli_common import (EXIT_BAD_INPUT, EXIT_OK, EXIT_SOLVE_FAILED, load_args_scenes as _load, report_written,
                          reporter_of)
from ..colloc.scheme import SCHEMES
from ..errors import hint_suffix
from ..models.registry import ModelNotAvailable
from ..post.outdir import check_out_dir
from ..post.rundir import RunDir
from ..post.safewrite import writing
from ..problem import Problem
from ..scene.sections import MAX_INTERVALS
from ..strategy import branch_guess
from ..words import plural

__all__ = ["cmd_accuracy"]


def cmd_accuracy(args) -> int:
    scenes = _load(args)
    sc = scenes[0]
    if any(d > 9 for d in args.degrees):
        print("birod: --degrees: expected degrees 1..9", file=sys.stderr)
        return EXIT_BAD_INPUT
    if max(args.intervals) > MAX_INTERVALS // 2:  # the reference solve doubles the finest mesh
        print(f"birod: --intervals: expected at most {MAX_INTERVALS // 2} intervals (the reference solve "
              f"uses twice the finest mesh), found {max(args.intervals)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    bad = [s for s in args.schemes if s not in SCHEMES]
    if bad:
        print(f"birod: --schemes: expected a comma-separated list of {' | '.join(sorted(SCHEMES))}, found "
              f"{bad[0]!r}{hint_suffix(bad[0], SCHEMES)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    check_out_dir(args.out)  # before any work (issue 17)
    with RunDir(args.out, "accuracy") as run:  # held for the whole study: one run per directory
        return _accuracy(args, sc, run)


def _accuracy(args, sc, run) -> int:
    try:
        prob = Problem(sc)
    except ModelNotAvailable as exc:
        print(f"birod: {sc.source}: model: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    total, done, rep = len(args.intervals) * len(args.degrees) * len(args.schemes), [], reporter_of(args)
    rep.say(f"{sc.name}: reference solve, then {plural(total, 'study point')}")

    def report(p):
        done.append(p)
        rep.say(f"  [{len(done)}/{total}] {p.scheme:8s} d={p.degree} N={p.intervals:5d}  error {p.error:.2e}  "
                f"build {p.build_s:.3f} s  solve {p.solve_s:.3f} s  it {p.iterations} ({p.method})")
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
    _print_orders(meta, rep.say)
    with writing(args.out):
        report_written(run, paths, reporter=rep)
    return EXIT_OK


def _print_orders(meta: dict, say) -> None:
    ref, floor = meta["reference"], meta["floor"]
    say(f"  reference legendre d={ref['degree']} N={ref['intervals']}: own error {ref['error_estimate']:.2e} "
          f"(by N={ref['halved_intervals']}); error floor {floor['value']:.2e} ({floor['set_by']})")
    for key, o in meta["orders"].items():
        say(f"  {key}: {o['status']}: {o['message']}")
    rec = meta.get("recommendation")
    if rec is not None:
        say(f"  recommend for {rec['target']:.2g}: {rec['message']}")
        if rec.get("check_failed"):
            say(f"    not checked: {rec['check_failed']}")
        elif rec["status"] == "ok":
            verdict = "met" if rec["met"] else "NOT met" + (f" ({rec['check_other_branch']})"
                                                             if rec["check_other_branch"] else "")
            say(f"    checked by a solve: achieved error {rec['achieved_error']:.2e} vs target "
                  f"{rec['target']:.2g}: {verdict} ({rec['check_cost_s']:.3f} s)")


def _branch_guess(prob, sc, k):
    """The k-oscillating branch's trajectory as the guess of an accuracy study (strategy/branches.py);
    None (reported) if no such branch converged."""
    if prob.spec.branches is None:
        raise sc.error("model", "spatial (--branch follows a branch of a homogeneous 3D birod, Sec. 7)", sc.model)
    try:
        return branch_guess(prob, k)
    except ValueError as exc:
        raise sc.error("solve.branches", "a homogeneous, inextensible, unloaded, free-free birod for --branch",
                       str(exc)) from None
    except LookupError as exc:
        print(f"birod: {sc.name}: {exc.args[0]}", file=sys.stderr)
        return None
