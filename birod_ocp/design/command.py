"""`birod design SCENE [--starts N] [--out DIR]`: the CLI face of design optimisation.

Flags become overrides of the scene's `design:` block (validated the same way). Exit codes:
0 a verified optimum; 1 no start succeeded (infeasible, target_unreachable, not converged,
verification failed: what happened and the closest design are printed and written); 2 bad input
(nothing written).
"""
from __future__ import annotations

import argparse
import sys

from ..cli_common import EXIT_BAD_INPUT, load_args_scenes as _load, report_written, reporter_of
from ..post.outdir import check_out_dir
from ..post.rundir import RunDir
from ..post.safewrite import writing
from ..post.writers import registry as writers
from ..words import plural

__all__ = ["cmd_design"]
EXIT_OK, EXIT_FAILED = 0, 1


def cmd_design(args) -> int:
    try:  # the --format names against the writers' registry, before any work (exit 2)
        formats = writers.parse_formats(",".join(args.format)) if args.format else None
    except ValueError as exc:
        print(f"birod: argument --format: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    out = check_out_dir(args.out)  # before any work (issue 17): not a file, creatable, writable
    with RunDir(out, "design") as run:  # held for the whole run: one run per directory
        return _design(args, out, run, formats)


def _design(args, out, run, formats) -> int:
    from .run import design
    from .report import write_design

    starts = [f"design.starts={args.starts}"] if args.starts is not None else []
    scenes = _load(argparse.Namespace(**{**vars(args), "set": [*args.set, *starts]}))  # --starts: design.starts
    sc, rep = scenes[0], reporter_of(args)

    def progress(k, start):
        vals = ", ".join(f"{n} = {v:.8g}" for n, v in start.values.items()) or "-"
        rep.say(f"  start {k + 1}: {start.status}  objective {start.objective:.6g}  {vals}  "
                f"({plural(start.iterations, 'IPOPT iteration')}, KKT {start.kkt_residual:.1e})")

    variables = len((sc.data.get("design") or {}).get("variables") or {})
    rep.say(f"{sc.name}: design of {plural(variables, 'variable')} of the design: block")
    res = design(sc, progress=progress)
    with writing(out):
        paths = write_design(res, out, plots=sc.data["outputs"]["plots"] and not args.no_plots, formats=formats)
    n = res.nlp
    rep.say(f"{sc.name}: {res.status}: {res.message} (NLP {n['variables']} unknowns x {n['constraints']} "
            f"constraints, {plural(n['design_variables'], 'design variable')}; {res.timing['wall_s']:.2f} s)")
    for r in res.optima:  # 8 digits, as each start's line (no accuracy of the values is estimated)
        rep.say("  optimum: " + ", ".join(f"{k} = {v:.8g}" for k, v in r.values.items())
                + f"  objective {r.objective:.6g}")
    if not res.success:
        rep.error(f"{sc.name}: design failed: {res.message}")
    with writing(out):
        report_written(run, paths, reporter=rep)
    return EXIT_OK if res.success else EXIT_FAILED
