"""`birod design SCENE [--starts N] [--out DIR]`: the CLI face of design optimisation.

Flags become overrides of the scene's `design:` block (validated the same way). Exit codes:
0 a verified optimum; 1 no start succeeded (infeasible, target_unreachable, not converged,
verification failed: what happened and the closest design are printed and written); 2 bad input
(nothing written).
"""
from __future__ import annotations

import sys

from ..post.outdir import check_out_dir
from ..post.rundir import RunDir
from ..post.safewrite import writing

__all__ = ["cmd_design"]
EXIT_OK, EXIT_FAILED = 0, 1


def cmd_design(args) -> int:
    out = check_out_dir(args.out)  # before any work (issue 17): not a file, creatable, writable
    with RunDir(out, "design"):  # held for the whole run: one run per directory
        return _design(args, out)


def _design(args, out) -> int:
    from ..cli_common import load_args_scenes as _load
    from .run import design
    from .report import write_design

    overrides = list(args.set)
    if args.starts is not None:
        overrides.append(f"design.starts={args.starts}")
    args.set = overrides
    scenes = _load(args)
    sc = scenes[0]

    def progress(k, run):
        vals = ", ".join(f"{n} = {v:.8g}" for n, v in run.values.items()) or "-"
        print(f"  start {k + 1}: {run.status}  objective {run.objective:.6g}  {vals}  ({run.iterations} IPOPT "
              f"iterations, KKT {run.kkt_residual:.1e})", flush=True)

    print(f"{sc.name}: design, {sc.data['design'] and len((sc.data['design'] or {}).get('variables') or {})} "
          "variable(s)", flush=True)
    res = design(sc, progress=progress)
    with writing(out):
        paths = write_design(res, out, plots=sc.data["outputs"]["plots"] and not args.no_plots)
    n = res.nlp
    print(f"{sc.name}: {res.status}: {res.message} (NLP {n['variables']} unknowns x {n['constraints']} "
          f"constraints, {n['design_variables']} design variables; {res.timing['wall_s']:.2f} s)")
    for r in res.optima:
        print("  optimum: " + ", ".join(f"{k} = {v:.10g}" for k, v in r.values.items())
              + f"  objective {r.objective:.6g}")
    if not res.success:
        print(f"birod: {sc.name}: design failed: {res.message}", file=sys.stderr)
    print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK if res.success else EXIT_FAILED
